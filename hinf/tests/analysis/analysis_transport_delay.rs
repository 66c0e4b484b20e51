//! `[plant] transport_delay`: a delay the loop adds outside the process (a
//! network link) enters every analysis of the real loop and leaves the
//! synthesis alone. Checked against properties that follow from the loop's
//! algebra, not from the code: an extra delay τ keeps |L(jω)| and so the
//! gain crossings, and lowers each crossing's delay margin by exactly τ;
//! the one-block problem's exact optimum is 2(T + τ)/π.

use std::path::Path;

use hinf::analysis::{Analysis, analyze};
use hinf::design::{Design, DesignError, Overrides, Scenario};
use hinf::exact::gamma_exact;
use hinf::synthesis::synthesize;

/// The gain crossings are roots found to ~1e-12 relative and the delay
/// margin is PM/ω at each; an exact shift by τ survives that to well below
/// 1e-9 s (three orders above the crossings' rounding).
const MARGIN_SHIFT_TOL: f64 = 1e-9;

/// The γ search stops at 1e-12 relative (exact/mod.rs GAMMA_REL_TOL) and
/// the closed form is exact: 1e-9 as in the exact closed-form tests.
const CLOSED_FORM_REL: f64 = 1e-9;

/// The extra delays tried, s: small against the paper's 3 s delay and
/// inside every paper design's delay margin.
const TAUS: [f64; 3] = [0.05, 0.2, 0.5];

fn text(name: &str) -> String {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("../designs/{name}.toml"));
    std::fs::read_to_string(path).expect("design file")
}

fn design(name: &str, tau: Option<f64>) -> Design {
    let o = Overrides {
        transport_delay: tau,
    };
    Design::from_toml_str_with(&text(name), &o).expect("design")
}

fn analysis(d: &Design) -> Analysis {
    let syn = synthesize(&d.problem).expect("synthesis");
    analyze(&syn, &d.sim).expect("analysis")
}

#[test]
fn the_synthesis_is_the_same_with_a_transport_delay() {
    for name in ["fig5-k50", "fig6-k10", "smith-robust"] {
        let a = synthesize(&design(name, None).problem).expect("synthesis");
        let b = synthesize(&design(name, Some(0.5)).problem).expect("synthesis");
        assert_eq!(a.lambda.to_bits(), b.lambda.to_bits(), "{name}: λ moved");
        assert_eq!(a.controller, b.controller, "{name}: the controller moved");
    }
}

#[test]
fn every_delay_margin_shrinks_by_the_transport_delay() {
    for name in ["fig5-k50", "fig6-k10", "smith-robust"] {
        let base = analysis(&design(name, None));
        let dm0 = base.delay_margin.expect("stable without transport delay");
        for tau in TAUS {
            let a = analysis(&design(name, Some(tau)));
            assert_eq!(a.transport_delay, tau);
            assert_eq!(a.loop_delay, 3.0 + tau);
            assert_eq!(
                a.gain_crossings.len(),
                base.gain_crossings.len(),
                "{name}: τ = {tau} changed the gain crossings"
            );
            for (c, c0) in a.gain_crossings.iter().zip(&base.gain_crossings) {
                assert!(
                    (c.omega - c0.omega).abs() <= MARGIN_SHIFT_TOL * c0.omega,
                    "{name}: τ = {tau}: crossing moved {} → {}",
                    c0.omega,
                    c.omega
                );
            }
            let dm = a.delay_margin.expect("stable inside the margin");
            assert!(
                (dm - (dm0 - tau)).abs() <= MARGIN_SHIFT_TOL,
                "{name}: τ = {tau}: delay margin {dm} vs {dm0} − τ"
            );
        }
    }
}

#[test]
fn a_transport_delay_past_the_margin_destabilises_the_real_loop() {
    for name in ["fig5-k50", "fig6-k10"] {
        let dm0 = analysis(&design(name, None)).delay_margin.expect("stable");
        let inside = analysis(&design(name, Some(0.99 * dm0)));
        assert!(inside.stable_with_true_delay && inside.true_cost.is_some());
        let outside = analysis(&design(name, Some(1.01 * dm0)));
        assert!(
            !outside.stable_with_true_delay,
            "{name}: stable past its margin"
        );
        assert!(outside.true_cost.is_none() && outside.suboptimality.is_none());
        assert!(outside.delay_margin.is_none());
    }
}

#[test]
fn the_exact_optimum_is_of_the_loop_delay() {
    // The one-block problem (Wq = 1/s, no M weight): 2h/π with h the loop delay.
    let mut p = design("fig5-k50", Some(0.4)).problem;
    p.weights.m_num = hinf::model::poly::Poly::new(vec![0.0]);
    p.weights.m_den = hinf::model::poly::Poly::new(vec![1.0]);
    p.weights.m_shorthand = None;
    let g = gamma_exact(&p.with_loop_delay()).expect("gamma_exact");
    let want = 2.0 * 3.4 / std::f64::consts::PI;
    assert!(
        (g.value / want - 1.0).abs() <= CLOSED_FORM_REL,
        "{} vs {want}",
        g.value
    );
    // The analysis reports the optimum of the loop, which only more delay can raise.
    let mut last = analysis(&design("fig5-k50", None))
        .gamma_exact
        .expect("γ_exact");
    for tau in TAUS {
        let g = analysis(&design("fig5-k50", Some(tau)))
            .gamma_exact
            .expect("γ_exact");
        assert!(g > last, "τ = {tau}: γ_exact {g} not above {last}");
        last = g;
    }
}

#[test]
fn default_delay_bounds_follow_the_loop_delay() {
    let file = |extra: &str, scenario: &str| {
        format!(
            "name = \"t\"\n[plant]\nnum = [2.0]\nden = [1.0, 3.0, 2.0]\ndelay = 3.0\n{extra}\n\
             [weights]\ns_num = [1.0]\ns_den = [1.0, 0.0]\nm_num = [1.17, 0.0]\nm_den = [1.0]\n\
             [design]\n{scenario}\n"
        )
    };
    let d = Design::from_toml_str(&file("transport_delay = 0.25", "scenario = \"neglect\""))
        .expect("design");
    assert_eq!(d.problem.delay_bound(), 3.25);
    let d = Design::from_toml_str(&file(
        "transport_delay = 0.25",
        "scenario = \"smith\"\nmodel_delay = 3.5",
    ))
    .expect("design");
    assert!(
        matches!(d.problem.scenario, Scenario::Smith { model_delay, .. } if model_delay == 3.5)
    );
    assert_eq!(d.problem.delay_bound(), 0.25);
    // An explicit K is the user's and stays; it then no longer covers the loop.
    let d = design("fig5-k50", Some(0.5));
    assert_eq!(d.problem.delay_bound(), 3.0);
    let a = analysis(&d);
    assert!(!a.certificates.paper.covers_true_delay);
    assert!(
        analysis(&design("fig5-k50", None))
            .certificates
            .paper
            .covers_true_delay
    );
    // The override replaces the file's value.
    let d = Design::from_toml_str_with(
        &file("transport_delay = 0.25", "scenario = \"neglect\""),
        &Overrides {
            transport_delay: Some(1.0),
        },
    )
    .expect("design");
    assert_eq!(d.problem.plant.transport_delay, 1.0);
    assert_eq!(d.problem.delay_bound(), 4.0);
}

#[test]
fn a_negative_transport_delay_is_refused_by_name() {
    let negative = text("fig5-k50").replace("delay = 3.0 ", "delay = 3.0\ntransport_delay = -0.1 ");
    let e = Design::from_toml_str(&negative).expect_err("refused");
    assert!(
        matches!(
            e,
            DesignError::Delay {
                field: "plant.transport_delay",
                ..
            }
        ),
        "{e}"
    );
    for bad in [f64::NAN, f64::INFINITY, -1.0] {
        let o = Overrides {
            transport_delay: Some(bad),
        };
        let e = Design::from_toml_str_with(&text("fig5-k50"), &o).expect_err("refused");
        assert!(e.to_string().contains("plant.transport_delay"), "{e}");
    }
}

#[test]
fn the_design_file_keeps_its_transport_delay() {
    let d = design("fig5-k50", Some(0.3));
    let back = Design::from_toml_str(&d.to_toml()).expect("round trip");
    assert_eq!(back.problem.plant.transport_delay, 0.3);
    assert_eq!(back, d);
}
