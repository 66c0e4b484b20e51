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

/// Thresholds outside (0, 1] are refused as invalid input: a margin of 1 or
/// more certifies nothing (`--margin 1.5` used to return an unstable loop).
#[test]
fn thresholds_outside_zero_to_one_are_refused() {
    for bad in [0.0, -0.5, 1.0 + 1e-12, 1.5, f64::NAN, f64::INFINITY] {
        let e = tune(&builtin::design_i(), Form::Paper, bad).unwrap_err();
        assert!(matches!(e, TuneError::Threshold(_)), "{bad}: {e:?}");
        assert!(e.is_invalid_design(), "{bad}");
        assert!(e.to_string().contains("(0, 1]"), "{e}");
    }
    assert!(tune(&builtin::design_i(), Form::Paper, 1.0).is_ok());
}

/// K = 0 (a Smith predictor whose model delay is the plant's, no
/// delay_bound): every margin is 0, so the tuner says there is nothing to
/// tune and why, instead of searching k down to 1e-18.
#[test]
fn a_zero_delay_bound_needs_no_tuning() {
    let text = builtin::DESIGN_FILES
        .iter()
        .find(|(f, _)| f.contains("smith-k0.5"))
        .unwrap()
        .1
        .replace("model_delay = 3.5", "model_delay = 3.0")
        .replace("delay_bound = 1.5", "");
    let d = Design::from_toml_str(&text).unwrap();
    assert_eq!(d.problem.delay_bound(), 0.0);
    let e = tune(&d, Form::Paper, 1.0).unwrap_err();
    assert!(
        matches!(
            e,
            TuneError::NoDelayUncertainty {
                scenario: "smith",
                ..
            }
        ),
        "{e:?}"
    );
    assert!(!e.is_invalid_design());
    let msg = e.to_string();
    assert!(
        msg.contains("no tuning is needed") && msg.contains("delay_bound"),
        "{msg}"
    );
}

/// The tuned design's Ms is the peak of |S| of its real loop, computed here
/// independently: the Smith controller C = C0/(1 + C0·G0·(1 − e^(−sT2)))
/// (or C0) in the loop 1/(1 + C·G·e^(−sT1)), on a dense linear grid.
#[test]
fn tuned_ms_is_the_sensitivity_peak_of_the_real_loop() {
    use num_complex::Complex64;
    /// The dense grid: 1e-3 to 20 rad/s (past every crossover of these
    /// loops; |S| tends to 1 above) in steps of 1e-4 rad/s.
    const OMEGA_MAX: f64 = 20.0;
    const OMEGA_STEP: f64 = 1e-4;
    /// The refined sup sits between the grid maximum and the grid maximum
    /// plus the grid's error: a quadratic peak sampled every 1e-4 rad/s is
    /// missed by (Δω/2)²·|S''|/2, below 1e-6 relative for these peaks.
    const GRID_REL_TOL: f64 = 1e-6;
    for (d, form) in [
        (builtin::design("smith-k0.5").unwrap().unwrap(), Form::Paper),
        (builtin::design_i(), Form::Paper),
        (builtin::design_ii(), Form::Paper),
    ] {
        let r = tune(&d, form, 1.0).unwrap();
        assert!(r.stable_with_true_delay, "{}", d.name);
        let ms = r.ms.unwrap();
        let syn = synthesize(&r.design.problem).unwrap();
        let p = &syn.problem;
        let eval = |num: &hinf::model::poly::Poly, s: Complex64| num.eval_c(s);
        let jw = |w: f64| Complex64::new(0.0, w);
        let c0 = |w: f64| eval(&syn.controller.num, jw(w)) / eval(&syn.controller.den, jw(w));
        let g = |w: f64| eval(&p.plant.num, jw(w)) / eval(&p.plant.den, jw(w));
        let e = |w: f64, t: f64| (-jw(w) * t).exp();
        let t1 = p.plant.delay;
        let s_mag = |w: f64| {
            let c = match p.smith_model_delay() {
                Some(t2) => c0(w) / (1.0 + c0(w) * g(w) * (1.0 - e(w, t2))),
                None => c0(w),
            };
            1.0 / (1.0 + c * g(w) * e(w, t1)).norm()
        };
        let steps = (OMEGA_MAX / OMEGA_STEP) as usize;
        let grid_max = (1..=steps)
            .map(|i| s_mag(i as f64 * OMEGA_STEP))
            .fold(0.0, f64::max);
        assert!(
            ms >= grid_max * (1.0 - 1e-12) && ms <= grid_max * (1.0 + GRID_REL_TOL),
            "{}: Ms {ms} against the dense grid's {grid_max}",
            d.name
        );
        assert!(ms > 1.0, "a loop with integral action has Ms > 1");
        // The step metrics are the tuned design's own.
        let step = hinf::analysis::simulate::simulate(&syn, &r.design.sim)
            .unwrap()
            .metrics;
        assert_eq!(step, r.step, "{}", d.name);
    }
}
