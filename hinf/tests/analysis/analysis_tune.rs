//! The tuner returns the edge of the certified set: k passes, 0.99·k fails.

use hinf::analysis::certificate::{Form, certificate};
use hinf::analysis::delay_nyquist::{DelayLoop, delay_margin};
use hinf::analysis::tune::{TuneError, tune};
use hinf::design::Design;
use hinf::design::builtin;
use hinf::synthesis::synthesize;

/// The tuner's k is within 1e-4 of the edge, so 1 % below it is outside.
const BELOW: f64 = 0.99;

fn margin(d: &Design, form: Form) -> f64 {
    certificate(&synthesize(&d.problem).unwrap(), form)
        .unwrap()
        .margin
}

fn check_edge(d: &Design, form: Form, threshold: f64) {
    let r = tune(d, form, threshold).unwrap();
    let pass = margin(&d.with_m_scale(r.k), form);
    let fail = margin(&d.with_m_scale(BELOW * r.k), form);
    assert!(
        pass < threshold,
        "{} {form:?}: k = {} has margin {pass}",
        d.name,
        r.k
    );
    assert!(
        fail >= threshold,
        "{} {form:?}: 0.99·k = {} has margin {fail}",
        d.name,
        BELOW * r.k
    );
    assert!(r.monotone, "{}: {:?}", d.name, r.scan);
    assert_eq!(r.margin, pass, "the same design gives the same margin");
    // The reported delay margin is that of the tuned design.
    let syn = synthesize(&r.design.problem).unwrap();
    let dm = delay_margin(&DelayLoop::from_synthesis(&syn)).unwrap();
    assert_eq!(dm, r.delay_margin);
    assert_eq!(syn.lambda, r.lambda);
}

#[test]
fn tune_design_i_family() {
    check_edge(&builtin::design_i(), Form::Paper, 1.0);
    check_edge(&builtin::design_i(), Form::Tight, 1.0);
}

#[test]
fn tune_smith_family() {
    let d = builtin::design("smith-k0.5").unwrap().unwrap();
    check_edge(&d, Form::Paper, 1.0);
    check_edge(&d, Form::Tight, 0.8);
}

#[test]
fn tune_pade_family() {
    check_edge(&builtin::design_ii(), Form::Paper, 1.0);
}

/// A margin threshold must be positive.
#[test]
fn bad_threshold_is_a_typed_error() {
    let e = tune(&builtin::design_i(), Form::Paper, -1.0).unwrap_err();
    assert!(matches!(e, TuneError::Threshold(_)) && e.is_invalid_design());
}
