//! The certificates against the exact tests with the true delay, and the
//! Padé residual against the phase error.

use hinf::analysis::certificate::{
    Bound, Form, certificate, complementary_sensitivity, pade_phase_error,
};
use hinf::analysis::delay_nyquist::{DelayLoop, nyquist};
use hinf::analysis::simulate::{LoopSpec, SimOptions, simulate_loop};
use hinf::design::builtin;
use hinf::design::{Design, Scenario};
use hinf::synthesis::synthesize;

/// Relative slack between two margins computed on the same grid with the
/// same refinement (round-off of the products |T|·b, ~1e-15, and the
/// golden-section end point; 1e-9 is far above both).
const MARGIN_REL_SLACK: f64 = 1e-9;
/// Agreement of two closed forms of the same quantity evaluated in f64
/// (a few hundred ulp of numbers of order 1..100).
const CLOSED_FORM_TOL: f64 = 1e-9;
/// The refined sup may exceed a dense grid's maximum by round-off only.
const ROUND_OFF: f64 = 1e-12;
/// Below the dense grid maximum by at most its resolution: the peak is
/// quadratic, |f''| ≈ 10 here, (2e-5)²·10/8 ≈ 5e-10.
const DENSE_GRID_GAP: f64 = 1e-8;

/// Delays at which each certified design is checked, as fractions of K:
/// the certificates cover every delay (error) in [0, K].
const COVERED_FRACTIONS: [f64; 5] = [0.0, 0.25, 0.5, 0.75, 1.0];

fn smith_k05() -> Design {
    builtin::design("smith-k0.5").unwrap().unwrap()
}

fn smith_robust() -> Design {
    Design::from_toml_str(hinf::design::builtin::SMITH_ROBUST_TOML).unwrap()
}

fn with_delay(d: &Design, delay: f64) -> Design {
    let mut d = d.clone();
    d.problem.plant.delay = delay;
    match &mut d.problem.scenario {
        Scenario::Neglect { delay_bound } | Scenario::Pade { delay_bound, .. } => {
            *delay_bound = delay
        }
        Scenario::Smith { .. } | Scenario::Exact { .. } => {}
    }
    d
}

/// Sweep design (i)'s weight and the delay: whenever a neglect certificate
/// (paper or tight) holds, the real loop is stable for every delay in [0, K].
#[test]
fn neglect_certificate_implies_exact_stability() {
    let (mut held, mut failed) = (0, 0);
    for scale in [0.02, 0.1, 0.3, 1.0, 2.0] {
        for delay in [0.5, 1.0, 3.0, 6.0] {
            let d = with_delay(&builtin::design_i().with_m_scale(scale), delay);
            let syn = synthesize(&d.problem).unwrap();
            for form in [Form::Paper, Form::Tight] {
                let c = certificate(&syn, form).unwrap();
                if !c.holds {
                    failed += 1;
                    continue;
                }
                held += 1;
                for f in COVERED_FRACTIONS {
                    let mut l = DelayLoop::from_synthesis(&syn);
                    l.terms[0].delay = f * delay;
                    assert!(
                        nyquist(&l).unwrap().stable,
                        "scale {scale}, K {delay}, {form:?}, τ = {}",
                        f * delay
                    );
                }
            }
        }
    }
    assert!(
        held > 0 && failed > 0,
        "the sweep must see both outcomes: {held} held, {failed} failed"
    );
}

/// The same for the Padé design (ii) family: the certificates cover the true delay.
#[test]
fn pade_certificate_implies_exact_stability() {
    let (mut held, mut failed) = (0, 0);
    for scale in [0.05, 0.2, 1.0, 2.0] {
        for delay in [1.0, 3.0, 5.0] {
            let d = with_delay(&builtin::design_ii().with_m_scale(scale), delay);
            let syn = synthesize(&d.problem).unwrap();
            for form in [Form::Paper, Form::Tight] {
                let c = certificate(&syn, form).unwrap();
                if c.holds {
                    held += 1;
                    let rep = nyquist(&DelayLoop::from_synthesis(&syn)).unwrap();
                    assert!(rep.stable, "scale {scale}, T {delay}, {form:?}: {rep:?}");
                } else {
                    failed += 1;
                }
            }
        }
    }
    assert!(held > 0 && failed > 0, "{held} held, {failed} failed");
}

/// The Smith family: a certificate with bound K implies stability for every
/// model delay T2 within K of the real delay.
#[test]
fn smith_certificate_implies_exact_stability() {
    let (mut held, mut failed) = (0, 0);
    for scale in [0.5, 1.0, 2.0, 3.0, 6.0] {
        for k in [0.5, 1.5, 2.5] {
            let mut d = smith_k05().with_m_scale(scale);
            d.problem.scenario = Scenario::Smith {
                model_delay: d.problem.plant.delay,
                delay_bound: k,
            };
            let syn = synthesize(&d.problem).unwrap();
            for form in [Form::Paper, Form::Tight] {
                if !certificate(&syn, form).unwrap().holds {
                    failed += 1;
                    continue;
                }
                held += 1;
                for f in COVERED_FRACTIONS {
                    for sign in [-1.0, 1.0] {
                        let t2 = (d.problem.plant.delay + sign * f * k).max(0.0);
                        let l = DelayLoop::from_synthesis_with_model_delay(&syn, Some(t2));
                        assert!(
                            nyquist(&l).unwrap().stable,
                            "scale {scale}, K {k}, {form:?}, T2 {t2}"
                        );
                    }
                }
            }
        }
    }
    assert!(held > 0 && failed > 0, "{held} held, {failed} failed");
}

/// The tight bound is never above the paper's, so it certifies whenever the paper's does.
#[test]
fn tight_margin_never_exceeds_paper_margin() {
    for d in [
        builtin::design_i(),
        builtin::design_ii(),
        smith_k05(),
        smith_robust(),
    ] {
        let syn = synthesize(&d.problem).unwrap();
        let p = certificate(&syn, Form::Paper).unwrap();
        let t = certificate(&syn, Form::Tight).unwrap();
        assert!(
            t.margin <= p.margin * (1.0 + MARGIN_REL_SLACK),
            "{}: tight {} paper {}",
            d.name,
            t.margin,
            p.margin
        );
    }
}

/// The margin with its refinement equals the maximum on an independent,
/// uniformly dense grid (to that grid's resolution), and the worst frequency sits at it.
#[test]
fn margin_matches_dense_grid_maximum() {
    const DENSE_STEP: f64 = 2e-5; // rad/s
    let syn = synthesize(&builtin::design_i().problem).unwrap();
    let c = certificate(&syn, Form::Paper).unwrap();
    let t = complementary_sensitivity(&syn);
    let f = |w: f64| t.eval_jw(w).norm() * w * 3.0;
    let dense = (1..=100_000)
        .map(|i| f(i as f64 * DENSE_STEP))
        .fold(0.0, f64::max);
    assert!(c.margin >= dense - ROUND_OFF, "{} < {dense}", c.margin);
    assert!(c.margin - dense < DENSE_GRID_GAP, "{} vs {dense}", c.margin);
    assert!((f(c.worst_omega) - c.margin).abs() < ROUND_OFF);
}

/// The Padé residual |e^(−jωT)P(jω)/P(−jω) − 1| (complex arithmetic) equals
/// the chord 2|sin(φ/2)| of the phase error φ (summed root angles); the
/// fitted lines lie above what they bound, and for order 1 φ is the paper's
/// ωT − 2·atan(ωT/2).
#[test]
fn pade_residual_and_lines_are_consistent() {
    let big_t = 3.0;
    let w: Vec<f64> = (1..=4_000).map(|i| i as f64 * 5e-3).collect();
    for order in [1, 2, 3, 5, 8] {
        let res = Bound::PadeResidual {
            order,
            delay: big_t,
        };
        for &x in &w {
            let phi = pade_phase_error(order, big_t, x);
            let chord = 2.0 * (phi / 2.0).sin().abs();
            assert!(
                (res.eval(x) - chord).abs() < CLOSED_FORM_TOL,
                "n = {order}, ω = {x}"
            );
            if order == 1 {
                let paper = x * big_t - 2.0 * (x * big_t / 2.0).atan();
                assert!(
                    (phi.abs() - paper).abs() < CLOSED_FORM_TOL,
                    "ω = {x}: {phi} vs {paper}"
                );
            }
        }
    }
    for d in [
        builtin::design_ii(),
        builtin::design("fig6-k5").unwrap().unwrap(),
    ] {
        let syn = synthesize(&d.problem).unwrap();
        let c = certificate(&syn, Form::Paper).unwrap();
        let l = c.pade_lines.unwrap();
        for &x in &w {
            let phi = pade_phase_error(1, big_t, x).abs();
            assert!(
                l.phase.k1 + l.phase.k2 * x >= phi - CLOSED_FORM_TOL,
                "phase line below |φ| at {x}"
            );
            let chord = 2.0 * (phi / 2.0).sin().abs();
            assert!(
                l.chord.k1 + l.chord.k2 * x >= chord - CLOSED_FORM_TOL,
                "chord line below the chord at {x}"
            );
        }
        // A line above |φ| for all ω needs k2 ≥ T (φ grows like ωT − π).
        assert!(l.phase.k2 >= big_t - ROUND_OFF);
        // The residual is below the chord line pointwise, so the tight margin is smaller.
        let tight = certificate(&syn, Form::Tight).unwrap();
        assert!(tight.margin <= l.chord.margin * (1.0 + MARGIN_REL_SLACK));
        assert_eq!(
            l.certifying, "chord",
            "{}: the paper's phase line certifies nothing here",
            d.name
        );
    }
}

/// The phase error of [n/n] at ωT < 1 shrinks with the order (it is
/// O((ωT)^(2n+1))).
#[test]
fn pade_phase_error_shrinks_with_order() {
    let big_t = 3.0;
    for x in [0.05, 0.1, 0.2, 0.3] {
        let errs: Vec<f64> = (1..=6)
            .map(|n| pade_phase_error(n, big_t, x).abs())
            .collect();
        for e in errs.windows(2) {
            assert!(e[1] < e[0] || e[0] < ROUND_OFF, "ω = {x}: {errs:?}");
        }
    }
}

/// Figs 7 and 8: the weight 0.5·s goes unstable with T2 = 4.5 s against the
/// real 3 s delay; the tuned weight is stable for T2 = 3, 3.5, 4, 4.5 s. The
/// continuous simulation agrees with the exact test.
#[test]
fn smith_non_robust_fails_at_4_5_and_tuned_is_stable() {
    let (weak_design, robust_design) = (smith_k05(), smith_robust());
    let weak = synthesize(&weak_design.problem).unwrap();
    let robust = synthesize(&robust_design.problem).unwrap();
    assert!(!certificate(&weak, Form::Paper).unwrap().holds);
    assert!(certificate(&robust, Form::Paper).unwrap().holds);
    for t2 in hinf::design::builtin::SMITH_MODEL_DELAYS {
        for (design, syn, expect_stable) in [
            (&weak_design, &weak, t2 < 4.5),
            (&robust_design, &robust, true),
        ] {
            let l = DelayLoop::from_synthesis_with_model_delay(syn, Some(t2));
            let stable = nyquist(&l).unwrap().stable;
            assert_eq!(stable, expect_stable, "{} T2 = {t2}", design.name);
            let mut spec = LoopSpec::from_synthesis(syn);
            spec.smith = Some((syn.g0.clone(), t2));
            let run = simulate_loop(&spec, &SimOptions::from(&design.sim)).unwrap();
            assert_eq!(
                run.metrics.diverged, !stable,
                "{} T2 = {t2}: {:?}",
                design.name, run.metrics
            );
        }
    }
}

/// Cases of the random-design property below (a fixed seed, so the counts repeat; about
/// 0.2 s in release).
const RANDOM_CASES: u32 = 96;

/// Least number of the [`RANDOM_CASES`] draws whose certificate (paper or tight) held, so the
/// implication is tested on certified designs and not only vacuously (a certificate that
/// never holds, or a synthesis that refuses everything, passes "certificate implies stable").
/// Measured: 47 of 96 held (the weight scale spans aggressive designs that no certificate
/// covers); 35 leaves room for small numerical changes.
const MIN_RANDOM_HELD: usize = 35;

/// Most draws the synthesis may refuse: none are refused today (second-order plants with
/// the paper's weights are all regular problems).
const MAX_RANDOM_REFUSED: usize = 5;

/// Random stable second-order plants, delays and weight scales: whenever the neglect
/// certificate holds (paper or tight), the real loop is stable for every sampled delay in
/// [0, K]; and it holds often enough.
#[test]
fn random_designs_certificate_implies_exact() {
    use proptest::test_runner::{Config, RngAlgorithm, TestRng, TestRunner};
    use std::cell::Cell;
    let held = Cell::new(0usize);
    let degenerate = Cell::new(0usize);
    let mut runner = TestRunner::new_with_rng(
        Config {
            cases: RANDOM_CASES,
            failure_persistence: None,
            ..Config::default()
        },
        TestRng::deterministic_rng(RngAlgorithm::ChaCha),
    );
    let strategy = (
        0.2f64..5.0,
        0.2f64..5.0,
        0.2f64..10.0,
        0.1f64..6.0,
        -9.0f64..0.5,
    );
    let result = runner.run(&strategy, |(p1, p2, gain, delay, log_scale)| {
        // M weight 50·e^(log_scale)·s: from 6e-3·s (aggressive) to 80·s.
        let mut d = with_delay(&builtin::design_i().with_m_scale(log_scale.exp()), delay);
        d.problem.plant.num = hinf::model::poly::Poly::from_desc(&[gain]);
        d.problem.plant.den = hinf::model::poly::Poly::from_desc(&[1.0, p1 + p2, p1 * p2]);
        let Ok(syn) = synthesize(&d.problem) else {
            // A numerically degenerate draw is not what this property is about.
            degenerate.set(degenerate.get() + 1);
            return Ok(());
        };
        let mut any = false;
        for form in [Form::Paper, Form::Tight] {
            if certificate(&syn, form).unwrap().holds {
                any = true;
                for f in COVERED_FRACTIONS {
                    let mut l = DelayLoop::from_synthesis(&syn);
                    l.terms[0].delay = f * delay;
                    proptest::prop_assert!(
                        nyquist(&l).unwrap().stable,
                        "{form:?}, τ = {}",
                        f * delay
                    );
                }
            }
        }
        held.set(held.get() + usize::from(any));
        Ok(())
    });
    if let Err(e) = result {
        panic!("{e}");
    }
    eprintln!(
        "{} of {RANDOM_CASES} certified, {} refused by the synthesis",
        held.get(),
        degenerate.get()
    );
    assert!(
        degenerate.get() <= MAX_RANDOM_REFUSED,
        "the synthesis refused {} of {RANDOM_CASES} regular designs",
        degenerate.get()
    );
    assert!(
        held.get() >= MIN_RANDOM_HELD,
        "a certificate held in only {} of {RANDOM_CASES} cases ({} refused by the synthesis)",
        held.get(),
        degenerate.get()
    );
}

/// The certificate grid is sized by the delay it resolves and checked before
/// it is built: the longest delay within `MAX_CERTIFICATE_GRID_POINTS` is
/// accepted, a longer one is refused naming the limit (1e300 panicked).
#[test]
fn the_certificate_grid_is_bounded_by_the_delay() {
    use hinf::analysis::certificate::{
        CertificateError, GRID_DELAY_PHASE_STEP, GRID_LINEAR_MAX, GRID_OMEGA_MAX, GRID_OMEGA_MIN,
        GRID_POINTS_PER_DECADE, MAX_CERTIFICATE_GRID_POINTS, certificate_grid,
    };
    let k_max = MAX_CERTIFICATE_GRID_POINTS as f64 * GRID_DELAY_PHASE_STEP / GRID_LINEAR_MAX;
    // 0.1 % below the limit: the f64 rounding of the point count is far smaller.
    let k = 0.999 * k_max;
    let grid = certificate_grid(k, &[]).unwrap();
    // The whole linear part is there (not cut at the limit), plus the log part.
    let linear = (GRID_LINEAR_MAX * k / GRID_DELAY_PHASE_STEP).floor() as usize;
    let log = ((GRID_OMEGA_MAX / GRID_OMEGA_MIN).log10() * GRID_POINTS_PER_DECADE) as usize + 1;
    assert!(linear <= MAX_CERTIFICATE_GRID_POINTS);
    assert!(
        grid.len() >= linear && grid.len() <= linear + log + 1,
        "{} points, {linear} linear",
        grid.len()
    );
    for k in [1.001 * k_max, 1e6, 1e300, f64::MAX] {
        let e = certificate_grid(k, &[]).unwrap_err();
        assert!(matches!(e, CertificateError::GridTooLarge { .. }), "{e}");
        assert!(e.is_invalid_input());
        assert!(e.to_string().contains("MAX_CERTIFICATE_GRID_POINTS"), "{e}");
    }
}
