//! The true cost: the synthesis' functional on the real plant with the
//! exact delay, against an independent sweep, the issue's measured values,
//! the delay-free case and an unstable loop.

use num_complex::Complex64;

use hinf::analysis::delay_nyquist::{DelayLoop, is_stable};
use hinf::analysis::true_cost::{high_frequency_limit, supremum, true_cost, weight_gain_sweep};
use hinf::design::{Design, Scenario};
use hinf::synthesis::{EQUALIZING_TOL, Synthesis, synthesize};

/// The library's supremum and the independent sweep's maximum agree to this
/// (relative). The sweep samples ω every [`SWEEP_STEP`] without refinement:
/// a peak of relative curvature c is missed by at most c·(step/2)², and the
/// delay's ripple has c ≲ T² ≈ 10 here, so 10·(5e-5)² = 2.5e-8; three
/// orders above the library's own refinement error leaves room for both.
const SWEEP_AGREEMENT: f64 = 1e-6;
/// The sweep is a set of samples of the same function: no sample may exceed
/// the supremum by more than the rounding of two evaluation orders.
const SAME_VALUE: f64 = 1e-12;
/// The sweep's linear step where the delay ripples X, rad/s.
const SWEEP_STEP: f64 = 1e-4;
/// The sweep's linear part ends here, rad/s: the loop gain |P·K| of the
/// paper's designs is below 1e-3 beyond, so the ripple is too.
const SWEEP_LINEAR_END: f64 = 30.0;
/// The sweep's log part: up to here, rad/s, then the ω → ∞ limit is read at
/// [`SWEEP_FAR`].
const SWEEP_LOG_END: f64 = 1e5;
/// Log density of the sweep above [`SWEEP_LINEAR_END`], points per decade.
const SWEEP_LOG_DENSITY: f64 = 2000.0;
/// The lowest frequency of the sweep, rad/s (X is even in ω: its value here
/// is its ω → 0 limit to about 1e-14).
const SWEEP_LOW: f64 = 1e-7;
/// A frequency standing for ω → ∞, rad/s: the rational parts are within
/// (10/1e9)² of their limits there.
const SWEEP_FAR: f64 = 1e9;
/// The issue's values are given to two decimals: half a unit of the last.
const TWO_DECIMALS: f64 = 0.005;
/// A design without delay has X flat at λ² to the synthesis' equalizing
/// check (1e-8 relative on 1e-4…1e4 rad/s); beyond that range X has reached
/// its limits to 1e-8. Ten times the certificate's tolerance.
const DELAY_FREE_AGREEMENT: f64 = 10.0 * EQUALIZING_TOL;

fn load(name: &str) -> Design {
    Design::load(std::path::Path::new(&format!(
        "{}/../designs/{name}.toml",
        env!("CARGO_MANIFEST_DIR")
    )))
    .unwrap()
}

fn with_pade_order(mut d: Design, n: usize) -> Design {
    match &mut d.problem.scenario {
        Scenario::Pade { order, .. } => *order = n,
        _ => panic!("{} is not a Padé design", d.name),
    }
    d
}

/// A polynomial from ascending coefficients at s = jω, by Horner.
fn horner(ascending: &[f64], s: Complex64) -> Complex64 {
    ascending
        .iter()
        .rev()
        .fold(Complex64::new(0.0, 0.0), |acc, &c| acc * s + c)
}

/// sqrt(|Wq·S·N|² + |Wr·M·N|²) built here from the design's coefficients
/// and the controller's, the predictor written out for smith, N = C/A of
/// the design's `[noise]` (1 without).
fn independent_cost(syn: &Synthesis, w: f64) -> f64 {
    let p = &syn.problem;
    let s = Complex64::new(0.0, w);
    let ratio = |num: &hinf::model::poly::Poly, den: &hinf::model::poly::Poly| {
        horner(num.coeffs(), s) / horner(den.coeffs(), s)
    };
    let noise = p
        .noise
        .as_ref()
        .map_or(Complex64::new(1.0, 0.0), |c| ratio(c, &p.plant.den));
    let process = ratio(&p.plant.num, &p.plant.den);
    let plant = process * (-s * p.plant.delay).exp();
    let c0 = ratio(&syn.controller.num, &syn.controller.den);
    let k = match p.scenario {
        // The Smith predictor: u = C0·(e − G0·(1 − e^(−sT2))·u), G0 = B/A.
        Scenario::Smith { model_delay, .. } => {
            c0 / (1.0 + c0 * process * (1.0 - (-s * model_delay).exp()))
        }
        _ => c0,
    };
    let sens = 1.0 / (1.0 + plant * k);
    let m = k * sens;
    let wq = ratio(&p.weights.s_num, &p.weights.s_den);
    let wr = ratio(&p.weights.m_num, &p.weights.m_den);
    ((wq * sens * noise).norm_sqr() + (wr * m * noise).norm_sqr()).sqrt()
}

/// The sweep's frequencies: a linear part, a log part and the far point.
fn sweep() -> Vec<f64> {
    let linear = (1..)
        .map(|i| i as f64 * SWEEP_STEP)
        .take_while(|w| *w <= SWEEP_LINEAR_END);
    let decades = (SWEEP_LOG_END / SWEEP_LINEAR_END).log10();
    let n = (decades * SWEEP_LOG_DENSITY) as usize;
    let log = (0..=n).map(move |i| SWEEP_LINEAR_END * 10f64.powf(decades * i as f64 / n as f64));
    std::iter::once(SWEEP_LOW)
        .chain(linear)
        .chain(log)
        .chain(std::iter::once(SWEEP_FAR))
        .collect()
}

/// A lightly damped resonance (ζ = 0.05) with delay, the delay neglected:
/// a narrow peak for the grid to find.
const OSC_NEGLECT: &str = r#"
name = "osc-neglect"
plant = { num = [1.0], den = [1.0, 0.1, 1.0], delay = 1.0 }
weights = { s_num = [1.0], s_den = [1.0, 0.0], m_num = [1.0, 0.0], m_den = [1.0] }
design = { scenario = "neglect", delay_bound = 1.0 }
"#;

/// A second-order lag with delay and a second-order Padé model.
const LAG2_PADE: &str = r#"
name = "lag2-pade"
plant = { num = [1.0], den = [10.0, 7.0, 1.0], delay = 2.0 }
weights = { s_num = [1.0], s_den = [1.0, 0.0], m_num = [1.0, 1.0], m_den = [1.0] }
design = { scenario = "pade", pade_order = 2 }
"#;

/// An integrating plant with the integrating disturbance C/A = (s+1)/s
/// that `[noise]` proposes for it.
fn integrating(scenario: &str) -> String {
    format!(
        r#"
name = "integrating-{scenario}"
plant = {{ num = [1.0], den = [1.0, 1.0, 0.0], delay = 1.0 }}
noise = {{ num = [1.0, 2.0, 1.0] }}
weights = {{ s_num = [1.0], s_den = [1.0, 0.0], m_num = [3.0, 0.0], m_den = [1.0] }}
design = {{ scenario = "{scenario}", delay_bound = 1.0{extra} }}
"#,
        extra = if scenario == "smith" {
            ", model_delay = 1.0"
        } else {
            ""
        }
    )
}

/// The supremum agrees with a dense sweep of S and M built independently
/// (the controller's coefficients, the plant with e^(−jωT), the predictor
/// written out), and no sample lies above it. Fails if true_cost evaluated
/// the model instead of the real plant (fig5-k50: 7.84 against 12.42), left
/// out the predictor (smith), or missed the ω → 0 end (the smith designs'
/// supremum is there).
#[test]
fn true_cost_agrees_with_an_independent_sweep() {
    let designs = [
        Design::from_toml_str(OSC_NEGLECT).unwrap(),
        Design::from_toml_str(LAG2_PADE).unwrap(),
        load("fig5-k50"),
        load("fig6-k10"),
        with_pade_order(load("fig6-k10"), 4),
        load("smith-k0.5"),
        load("smith-robust"),
    ];
    let omegas = sweep();
    for d in designs {
        let syn = synthesize(&d.problem).unwrap();
        let tc = true_cost(&syn)
            .unwrap()
            .expect("stable with the true delay");
        let (w_max, v_max) = omegas.iter().map(|&w| (w, independent_cost(&syn, w))).fold(
            (0.0, f64::NEG_INFINITY),
            |a, b| if b.1 > a.1 { b } else { a },
        );
        assert!(
            v_max <= tc.value * (1.0 + SAME_VALUE),
            "{}: the sweep finds {v_max} at ω = {w_max} above the supremum {tc:?}",
            d.name
        );
        assert!(
            tc.value <= v_max * (1.0 + SWEEP_AGREEMENT),
            "{}: supremum {tc:?} vs the sweep's {v_max} at ω = {w_max}",
            d.name
        );
        // Where: the same peak (the sweep's ω within its own resolution).
        if tc.omega > 0.0 && tc.omega.is_finite() {
            assert!(
                (tc.omega - w_max).abs() <= 2.0 * SWEEP_STEP.max(w_max * 2e-3),
                "{}: peak at {} vs the sweep's {w_max}",
                d.name,
                tc.omega
            );
        }
    }
}

/// The values measured outside this code (issue 16): the paper's
/// controllers on the real plant, and the fig6-k10 weights with Padé 4 and 8.
#[test]
fn true_cost_matches_the_issues_measured_values() {
    let cases = [
        (load("fig5-k50"), 12.42),
        (load("fig6-k10"), 14.86),
        (with_pade_order(load("fig6-k10"), 4), 12.03),
        (with_pade_order(load("fig6-k10"), 8), 11.44),
    ];
    for (d, expected) in cases {
        let syn = synthesize(&d.problem).unwrap();
        let tc = true_cost(&syn).unwrap().unwrap();
        assert!(
            (tc.value - expected).abs() <= TWO_DECIMALS,
            "{} (Padé order {:?}): {} vs {expected}",
            d.name,
            d.problem.scenario,
            tc.value
        );
    }
}

/// Without a delay the real plant is the model, the equalised design's X is
/// flat at λ², and the true cost is λ (neglect, and smith with T1 = T2 = 0).
/// Fails if the noise model, a weight or the predictor entered differently
/// from the synthesis' X.
#[test]
fn without_delay_the_true_cost_is_lambda() {
    for name in ["fig5-k50", "fig6-k10", "smith-k0.5"] {
        let mut d = load(name);
        d.problem.plant.delay = 0.0;
        d.problem.scenario = match d.problem.scenario {
            Scenario::Smith { delay_bound, .. } => Scenario::Smith {
                model_delay: 0.0,
                delay_bound,
            },
            _ => Scenario::Neglect { delay_bound: 1.0 },
        };
        let syn = synthesize(&d.problem).unwrap();
        let tc = true_cost(&syn).unwrap().unwrap();
        assert!(
            (tc.value / syn.lambda - 1.0).abs() <= DELAY_FREE_AGREEMENT,
            "{name} without delay: {tc:?} vs λ = {}",
            syn.lambda
        );
    }
}

/// The ω → ∞ limit does not see the plant (S → 1, M → C0), so it is the
/// model's limit, and an equalised design's X is flat at λ² up to it: the
/// limit is λ for every shipped design, delay or not, and the supremum is
/// at least the limit. Fails if a weight's, the controller's or the noise
/// model's leading coefficient or degree entered wrongly.
#[test]
fn the_high_frequency_limit_is_lambda() {
    for (file, text) in hinf::design::builtin::DESIGN_FILES {
        let d = Design::from_toml_str(text).unwrap();
        // An exact design has no λ of a model (its true cost is tested in
        // the exact tests: equal to γ_exact).
        if let Scenario::Exact { .. } = d.problem.scenario {
            continue;
        }
        let syn = synthesize(&d.problem).unwrap();
        let limit = high_frequency_limit(&syn);
        assert!(
            (limit / syn.lambda - 1.0).abs() <= DELAY_FREE_AGREEMENT,
            "{file}: limit {limit} vs λ = {}",
            syn.lambda
        );
        assert!(supremum(&syn).unwrap().value >= limit, "{file}");
    }
}

/// With a noise model C/A ≠ 1 the weighting follows the synthesis: delay
/// free, the true cost is still λ (it would not be with N left out).
#[test]
fn the_noise_model_enters_as_in_the_synthesis() {
    let mut d = load("fig5-k50");
    d.problem.plant.delay = 0.0;
    // C = (s + 3)(s + 0.5): C/A far from 1 at low and high frequency.
    d.problem.noise = Some(hinf::model::poly::Poly::from_desc(&[1.0, 3.5, 1.5]));
    let syn = synthesize(&d.problem).unwrap();
    let tc = true_cost(&syn).unwrap().unwrap();
    assert!(
        (tc.value / syn.lambda - 1.0).abs() <= DELAY_FREE_AGREEMENT,
        "{tc:?} vs λ = {}",
        syn.lambda
    );
}

/// A loop unstable with the true delay has no true cost (`None`), though
/// the supremum itself is computable; the same weights' stable design has one.
#[test]
fn an_unstable_real_loop_has_no_true_cost() {
    // Smith with the model delay far from the real 3 s: unstable (Fig 7's
    // T2 = 4.5 s is already past the edge for this weight).
    let mut d = load("smith-k0.5");
    d.problem.scenario = Scenario::Smith {
        model_delay: 4.5,
        delay_bound: 1.5,
    };
    let syn = synthesize(&d.problem).unwrap();
    assert!(!is_stable(&DelayLoop::from_synthesis(&syn)).unwrap());
    assert_eq!(true_cost(&syn).unwrap(), None);
    assert!(supremum(&syn).unwrap().value.is_finite());
    let stable = synthesize(&load("smith-k0.5").problem).unwrap();
    assert!(true_cost(&stable).unwrap().is_some());
}

/// The sweep's expanded weight `k·π/T` and the file's decimal may differ in
/// the last bit (1e-16); the synthesis' λ bisection (1e-12) and the
/// cancellations (1e-7 on roots, quadratically less on the cost) move λ and
/// the cost by far less than this.
const WEIGHT_ROUNDING: f64 = 1e-9;

/// Gains of the sweep test: around the paper's k of each weight.
const SWEEP_KS: [f64; 4] = [5.0, 10.0, 50.0, 100.0];

/// The weight-gain sweep is the designs themselves: its neglect point at
/// k = 50 with the k·s weight is fig5-k50, its Padé point at k = 10 with
/// the Padé-form weight is fig6-k10 (the same true cost), and λ does not
/// fall as k grows (X grows pointwise with |Wr| for every controller).
#[test]
fn the_weight_gain_sweep_is_the_designs() {
    use hinf::design::m_weight::MWeightForm;
    let base = load("fig5-k50").problem;
    for (form, k, file, scenario) in [
        (MWeightForm::Ks, 50.0, "fig5-k50", "neglect"),
        (MWeightForm::Pade, 10.0, "fig6-k10", "pade"),
    ] {
        let sweep = weight_gain_sweep(&base, form, &SWEEP_KS).unwrap();
        assert_eq!(
            sweep.iter().map(|s| s.scenario).collect::<Vec<_>>(),
            ["neglect", "pade", "smith"]
        );
        let series = sweep.iter().find(|s| s.scenario == scenario).unwrap();
        let point = series.points.iter().find(|p| p.k == k).unwrap();
        let syn = synthesize(&load(file).problem).unwrap();
        let tc = true_cost(&syn).unwrap().unwrap();
        let got = point.true_cost.unwrap();
        assert!(
            (got.value / tc.value - 1.0).abs() <= WEIGHT_ROUNDING,
            "{file}: {got:?} vs {tc:?}"
        );
        assert!(
            (point.lambda / syn.lambda - 1.0).abs() <= WEIGHT_ROUNDING,
            "{file}: λ"
        );
        for s in &sweep {
            for w in s.points.windows(2) {
                assert!(
                    w[1].lambda >= w[0].lambda * (1.0 - SAME_VALUE),
                    "{form:?} {}: λ falls from {:?} to {:?}",
                    s.scenario,
                    w[0],
                    w[1]
                );
            }
        }
    }
}

/// Decades of ω over which the divergence is measured in
/// [`classic_smith_on_an_integrating_plant_costs_infinity`].
const DIVERGENCE_DECADES: f64 = 1.0;
/// sqrt(X) growing like 1/ω rises tenfold over [`DIVERGENCE_DECADES`]; a
/// finite limit would not move at all there. Half of it separates the two.
const DIVERGENCE_RATIO: f64 = 5.0;

/// The classic Smith predictor on an integrating plant leaves a steady
/// error under a load (analyze's `smith_load_offset`), so against the
/// integrating disturbance of its noise model X grows like 1/ω² as ω → 0:
/// the true cost is infinite, at ω = 0 (the independent formula grows
/// tenfold a decade). The same weights with the delay neglected reject it
/// and have a finite true cost.
#[test]
fn classic_smith_on_an_integrating_plant_costs_infinity() {
    let smith = synthesize(
        &Design::from_toml_str(&integrating("smith"))
            .unwrap()
            .problem,
    )
    .unwrap();
    let (w_lo, w_hi) = (1e-7, 1e-7 * 10f64.powf(DIVERGENCE_DECADES));
    assert!(
        independent_cost(&smith, w_lo) > DIVERGENCE_RATIO * independent_cost(&smith, w_hi),
        "the independent formula does not diverge"
    );
    let tc = true_cost(&smith)
        .unwrap()
        .expect("stable with the true delay");
    assert!(tc.value.is_infinite() && tc.omega == 0.0, "{tc:?}");
    let neglect = synthesize(
        &Design::from_toml_str(&integrating("neglect"))
            .unwrap()
            .problem,
    )
    .unwrap();
    let tc = true_cost(&neglect)
        .unwrap()
        .expect("stable with the true delay");
    assert!(tc.value.is_finite(), "{tc:?}");
}
