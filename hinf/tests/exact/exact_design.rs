//! The exact design (`scenario = "exact"`): the dispatch of
//! `hinf::synthesis::designed`, and the analysis of its real loop
//! (`hinf::analysis::exact_loop`): true cost against γ_exact, the exact
//! Nyquist test, the delay margin and range, the margins and the
//! delay-error certificates.

use std::sync::OnceLock;

use hinf::analysis::exact_loop::{ExactAnalysis, analyze_exact, exact_gain_series, loop_at};
use hinf::design::m_weight::MWeightForm;
use hinf::design::{Problem, Scenario};
use hinf::exact::ExactError;
use hinf::exact::nyquist::loop_count;
use hinf::model::poly::Poly;
use hinf::synthesis::designed::{Designed, DesignedError, ExactSynthesis, design, exact_synthesis};
use hinf::synthesis::{SynthError, synthesize};

use crate::common::load;

/// The target: the true cost equals γ_exact to 1e-6 relative.
const COST_REL: f64 = 1e-6;

/// Delays this fraction inside and outside the delay margin are checked by
/// the argument-principle count to be stable and unstable.
const RANGE_PROBE_REL: f64 = 0.01;

/// The certificates' sup against a dense grid of this many points a decade
/// over the decades around the loop's bandwidth: the certificate's refined
/// sup is at least the grid's largest value, less rounding.
const DENSE_POINTS_PER_DECADE: usize = 2000;

/// Rounding allowance of the sup comparison (values of order 1e-2…1).
const SUP_ROUNDING: f64 = 1e-12;

/// The exact designs the tests analyse: designs/fig5-exact.toml, and the
/// paper's design (ii) weights (fig6-k10) with scenario exact.
fn designs() -> &'static [(String, ExactSynthesis, ExactAnalysis)] {
    static DESIGNS: OnceLock<Vec<(String, ExactSynthesis, ExactAnalysis)>> = OnceLock::new();
    DESIGNS.get_or_init(|| {
        let fig5 = load("fig5-exact").problem;
        let mut fig6 = load("fig6-k10").problem;
        fig6.scenario = Scenario::Exact { delay_bound: 0.15 };
        [("fig5-exact", fig5), ("fig6-k10 as exact", fig6)]
            .into_iter()
            .map(|(name, p)| {
                let Designed::Exact(e) = design(&p).expect("exact design") else {
                    panic!("{name}: not dispatched to the exact synthesis")
                };
                let a = analyze_exact(&e).expect("analysis");
                (name.to_string(), *e, a)
            })
            .collect()
    })
}

#[test]
fn the_exact_design_attains_gamma_exact_on_the_real_plant() {
    for (name, e, a) in designs() {
        let cost = a.true_cost.expect("stable, so a true cost").value;
        assert!(
            (cost / e.gamma.value - 1.0).abs() <= COST_REL,
            "{name}: true cost {cost} vs γ_exact {}",
            e.gamma.value
        );
        let r = a.suboptimality.unwrap();
        assert!((r - 1.0).abs() <= COST_REL, "{name}: suboptimality {r}");
        assert_eq!(a.gamma_exact, e.gamma.value);
    }
}

#[test]
fn the_exact_loop_passes_the_nyquist_test_with_the_true_delay() {
    for (name, _, a) in designs() {
        let n = &a.nyquist;
        assert!(a.stable_with_true_delay && n.stable, "{name}: {n:?}");
        assert_eq!(n.unstable_roots, 0, "{name}");
        // The argument principle's three counts agree: Z = P + N (N clockwise).
        assert_eq!(
            n.unstable_roots,
            n.open_loop_rhp_poles as i64 + n.clockwise_encirclements,
            "{name}: {n:?}"
        );
        // Wq = 1/s: K's integrator is the one pole on the axis.
        assert_eq!(n.axis_poles, 1, "{name}");
    }
}

#[test]
fn the_delay_margin_is_where_the_loop_loses_stability() {
    for (name, e, a) in designs() {
        let margin = a.delay_margin.expect("stable");
        assert!(margin.is_finite() && margin > 0.0, "{name}: {margin}");
        // The smallest PM/ω over the gain crossings.
        let least = a
            .gain_crossings
            .iter()
            .map(|c| c.delay_margin)
            .fold(f64::INFINITY, f64::min);
        assert_eq!(margin, least, "{name}");
        let range = a.true_delay_range.expect("stable");
        let t = e.problem.plant.delay;
        assert_eq!(range.hi, t + margin, "{name}");
        assert!(range.lo <= t && range.lo >= 0.0, "{name}: {range:?}");
        // An independent decision: the argument principle on the closed
        // loop's characteristic function with the longer delay.
        let count = |tau: f64| {
            loop_count(&e.controller, &e.g0, tau)
                .expect("count")
                .closed_loop_rhp_poles
        };
        assert_eq!(
            count(t + (1.0 - RANGE_PROBE_REL) * margin),
            0,
            "{name}: unstable inside the margin {margin}"
        );
        assert!(
            count(t + (1.0 + RANGE_PROBE_REL) * margin) > 0,
            "{name}: still stable past the margin {margin}"
        );
    }
}

#[test]
fn the_margins_obey_the_inequalities_of_the_sensitivity_peak() {
    for (name, _, a) in designs() {
        let m = &a.margins;
        let ms = m.ms.unwrap();
        // S → 1 as ω → ∞, so Ms ≥ 1.
        assert!(ms >= 1.0, "{name}: Ms {ms}");
        // At a phase crossing |S| = 1/|1 − 1/GM|; at a gain crossing
        // |S| = 1/(2 sin(PM/2)): neither exceeds the peak.
        let gm = m.gain_margin.unwrap();
        assert!(
            ms >= 1.0 / (1.0 - 1.0 / gm).abs() * (1.0 - SUP_ROUNDING),
            "{name}"
        );
        let pm = m.phase_margin.unwrap().to_radians();
        assert!(
            ms >= 1.0 / (2.0 * (pm / 2.0).sin()) * (1.0 - SUP_ROUNDING),
            "{name}"
        );
    }
}

#[test]
fn the_certificates_bound_the_delay_error_on_the_real_loop() {
    for (name, e, a) in designs() {
        let (paper, tight) = (&a.certificates.paper, &a.certificates.tight);
        let k = e.problem.delay_bound();
        assert_eq!((paper.delay_bound, tight.delay_bound), (k, k));
        // The chord is never longer than the arc.
        assert!(
            tight.margin <= paper.margin * (1.0 + SUP_ROUNDING),
            "{name}"
        );
        // The refined sup is at least a dense grid's largest |T|·ωK.
        let dense = (0..=6 * DENSE_POINTS_PER_DECADE)
            .map(|i| 10f64.powf(-3.0 + i as f64 / DENSE_POINTS_PER_DECADE as f64));
        let grid_max = dense
            .map(|w| loop_at(e, w).t.norm() * w * k)
            .fold(0.0, f64::max);
        assert!(
            paper.margin >= grid_max * (1.0 - SUP_ROUNDING),
            "{name}: {} below the dense grid's {grid_max}",
            paper.margin
        );
        // What a certificate that holds claims: stable for every true delay
        // within K of the design's; the argument principle at both ends.
        assert!(tight.holds, "{name}: margin {}", tight.margin);
        let t = e.problem.plant.delay;
        for tau in [t - k, t + k] {
            let c = loop_count(&e.controller, &e.g0, tau).expect("count");
            assert_eq!(c.closed_loop_rhp_poles, 0, "{name}: unstable at τ = {tau}");
        }
    }
}

#[test]
fn the_polynomial_synthesis_refuses_an_exact_problem() {
    let p = load("fig5-exact").problem;
    let e = synthesize(&p).unwrap_err();
    assert!(matches!(e, SynthError::ExactScenario), "{e:?}");
    assert!(e.is_invalid_design());
    assert!(e.to_string().contains("scenario = \"exact\""), "{e}");
    // A polynomial scenario goes through design() to the same synthesis.
    let neglect = load("fig5-k50").problem;
    let Designed::Polynomial(s) = design(&neglect).unwrap() else {
        panic!("neglect dispatched to the exact synthesis")
    };
    assert_eq!(*s, synthesize(&neglect).unwrap());
}

/// An integrating plant: the exact theory's typed refusal, as an invalid design.
#[test]
fn an_integrating_plant_is_refused_as_an_invalid_design() {
    let mut p: Problem = load("fig5-exact").problem;
    p.plant.den = Poly::from_desc(&[1.0, 1.0, 0.0]);
    let e = design(&p).unwrap_err();
    assert!(
        matches!(e, DesignedError::Exact(ExactError::PlantNotStable { root }) if root.norm() == 0.0),
        "{e:?}"
    );
    assert!(e.is_invalid_design());
    assert!(e.to_string().contains("needs a stable plant"), "{e}");
    assert!(exact_synthesis(&p).is_err());
}

/// The figure's exact series sits on γ_exact: its cost at each gain is
/// the optimum of that gain's weights, computed by the γ search alone.
#[test]
fn the_exact_gain_series_sits_on_gamma_exact() {
    let base = load("fig5-k50").problem;
    let ks = [20.0, 50.0, 200.0];
    let series = exact_gain_series(&base, MWeightForm::Ks, &ks).unwrap();
    assert_eq!(series.scenario, "exact");
    let reference =
        hinf::analysis::true_cost::exact_gain_sweep(&base, MWeightForm::Ks, &ks).unwrap();
    for (p, (k, gamma)) in series.points.iter().zip(reference) {
        assert_eq!(p.k, k);
        let cost = p.true_cost.unwrap().value;
        assert!(
            (cost / gamma - 1.0).abs() <= COST_REL,
            "k = {k}: {cost} vs γ_exact {gamma}"
        );
    }
}
