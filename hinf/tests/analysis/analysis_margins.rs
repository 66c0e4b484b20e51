//! Ms, gain and phase margins and the Smith true-delay range against closed
//! forms, brute force and the exact test.

use std::f64::consts::{FRAC_PI_2, PI};

use hinf::analysis::analyze;
use hinf::analysis::delay_nyquist::{
    DelayLoop, TRUE_DELAY_TOL, delay_margin, nyquist, true_delay_range,
};
use hinf::analysis::margins::{MARGIN_GAIN_FLOOR, margins};
use hinf::analysis::metrics::step_metrics;
use hinf::analysis::simulate::{LoopSpec, SimOptions, simulate_loop};
use hinf::design::Design;
use hinf::model::poly::Poly;
use hinf::model::rational::Rational;
use hinf::synthesis::synthesize;
use num_complex::Complex64;

fn tf(num: &[f64], den: &[f64]) -> Rational {
    Rational::new(Poly::from_desc(num), Poly::from_desc(den))
}

/// Crossings are bisected to 1e-13 relative; closed forms agree to that
/// plus the round-off of atan, sqrt and a few complex products.
const MARGIN_AGREEMENT: f64 = 1e-9;
/// Distance from an edge of the true-delay range at which the exact test
/// must already give the other answer, s (the range is bisected to 1e-6 s).
const EDGE_PROBE: f64 = 1e-4;

/// Root of `f` on [lo, hi] by bisection (f(lo), f(hi) of opposite signs), to f64 resolution.
fn root(f: impl Fn(f64) -> f64, mut lo: f64, mut hi: f64) -> f64 {
    let s_lo = f(lo) > 0.0;
    for _ in 0..200 {
        let m = 0.5 * (lo + hi);
        if (f(m) > 0.0) == s_lo {
            lo = m;
        } else {
            hi = m;
        }
    }
    0.5 * (lo + hi)
}

/// k/s·e^(−sT): gain crossing at ω = k with PM = 90° − kT·180/π; the first
/// phase crossing at ω = π/(2T) with GM = π/(2kT) (the worst: the later ones
/// at ω = (π/2 + 2πn)/T have GM = (π/2 + 2πn)/(kT)).
#[test]
fn integrator_with_delay_has_the_closed_form_margins() {
    for (k, t) in [(0.5, 1.0), (0.8, 0.5), (1.0, 1.2), (2.0, 0.1)] {
        let m = margins(&DelayLoop::plain(tf(&[k], &[1.0, 0.0]), t)).unwrap();
        let pm = 90.0 - (k * t).to_degrees();
        let gm = PI / (2.0 * k * t);
        let close = |a: f64, b: f64| (a - b).abs() <= MARGIN_AGREEMENT * b.abs().max(1.0);
        assert!(
            close(m.phase_margin.unwrap(), pm),
            "k = {k}, T = {t}: {m:?}"
        );
        assert!(close(m.phase_margin_omega.unwrap(), k), "{m:?}");
        assert!(close(m.gain_margin.unwrap(), gm), "k = {k}, T = {t}: {m:?}");
        assert!(close(m.gain_margin_db.unwrap(), 20.0 * gm.log10()), "{m:?}");
        assert!(close(m.gain_margin_omega.unwrap(), FRAC_PI_2 / t), "{m:?}");
        // Every phase crossing below the search end is found, in order.
        for (n, c) in m.phase_crossings.iter().enumerate() {
            let w = (FRAC_PI_2 + 2.0 * PI * n as f64) / t;
            assert!(close(c.omega, w), "crossing {n}: {c:?} vs {w}");
        }
        let last = (FRAC_PI_2 + 2.0 * PI * m.phase_crossings.len() as f64) / t;
        assert!(
            k / last < MARGIN_GAIN_FLOOR || last > m.phase_crossings_searched_to,
            "a crossing at {last} rad/s with |L| = {} was missed",
            k / last
        );
    }
}

/// k·e^(−sT)/(s + 1): the gain crossing at ω = sqrt(k² − 1), PM = 180° −
/// atan ω − ωT; the phase crossing where atan ω + ωT = π, GM = sqrt(1 + ω²)/k.
#[test]
fn first_order_lag_with_delay_has_the_closed_form_margins() {
    for (k, t) in [(2.0, 0.3), (5.0, 0.1), (1.5, 1.0)] {
        let m = margins(&DelayLoop::plain(tf(&[k], &[1.0, 1.0]), t)).unwrap();
        let wc = (k * k - 1.0_f64).sqrt();
        let pm = 180.0 - (wc.atan() + wc * t).to_degrees();
        let wp = root(|w| w.atan() + w * t - PI, 1e-9, PI / t);
        let gm = (1.0 + wp * wp).sqrt() / k;
        let rel = |a: f64, b: f64| (a - b).abs() / b.abs();
        assert!(
            rel(m.phase_margin.unwrap(), pm) < MARGIN_AGREEMENT,
            "{m:?} vs {pm}"
        );
        assert!(
            rel(m.gain_margin.unwrap(), gm) < MARGIN_AGREEMENT,
            "{m:?} vs {gm}"
        );
        assert!(
            rel(m.gain_margin_omega.unwrap(), wp) < MARGIN_AGREEMENT,
            "{m:?}"
        );
    }
}

/// A loop that is not closed-loop stable has no margins: k/s·e^(−sT) with
/// kT > π/2, and k/(s − 1) with k < 1.
#[test]
fn an_unstable_loop_has_no_margins() {
    for l in [
        DelayLoop::plain(tf(&[1.0], &[1.0, 0.0]), 2.0),
        DelayLoop::plain(tf(&[0.5], &[1.0, -1.0]), 0.0),
    ] {
        assert!(!nyquist(&l).unwrap().stable);
        let m = margins(&l).unwrap();
        assert!(m.ms.is_none() && m.ms_omega.is_none(), "{m:?}");
        assert!(
            m.gain_margin.is_none() && m.gain_margin_db.is_none(),
            "{m:?}"
        );
        assert!(
            m.phase_margin.is_none() && m.phase_margin_omega.is_none(),
            "{m:?}"
        );
    }
}

/// Points of the brute-force Ms grid: linear, fine against every loop's
/// peak width below.
const BRUTE_FORCE_POINTS: usize = 2_000_000;
/// The brute-force grid's top frequency, rad/s: well past the peaks.
const BRUTE_FORCE_TOP: f64 = 20.0;
/// Ms refined against a grid of step 1e-5 rad/s: the grid's maximum is
/// below the sup by |S''|·(Δω/2)²/2 ≈ 1e-10 relative for these loops;
/// allow the refinement's own stopping point too.
const MS_AGREEMENT: f64 = 1e-7;

/// A lightly damped plant with its delay neglected in the design (the
/// newcomer trial's third plant): 1/(s² + 0.2s + 1)·e^(−s).
const OSC_NEGLECT: &str = r#"
name = "osc-neglect"
plant = { num = [1.0], den = [1.0, 0.2, 1.0], delay = 1.0 }
weights = { s_num = [1.0], s_den = [1.0, 0.0], m_num = [1.0, 0.0], m_den = [1.0] }
design = { scenario = "neglect", delay_bound = 1.0 }
discrete = { ts = 0.02 }
"#;

/// A second-order lag with delay, designed with a second-order Padé model:
/// 1/((5s + 1)(2s + 1))·e^(−2s).
const LAG2_PADE: &str = r#"
name = "lag2-pade"
plant = { num = [1.0], den = [10.0, 7.0, 1.0], delay = 2.0 }
weights = { s_num = [1.0], s_den = [1.0, 0.0], m_num = [1.0, 1.0], m_den = [1.0] }
design = { scenario = "pade", pade_order = 2 }
discrete = { ts = 0.05 }
"#;

/// Ms = sup |1/(1 + R(jω)·e^(−jωT))|, the refined value against a dense
/// brute-force grid computed here from the rational parts alone: the
/// paper's design (i), a lag with delay, and the synthesised designs of two
/// plants not in the repository.
#[test]
fn ms_agrees_with_a_dense_brute_force_grid() {
    let design_i = tf(&[2.0], &[1.0, 3.0, 2.0]).mul(&tf(
        &[0.156899, 0.470697, 0.313798],
        &[1.0, 3.152733, 2.461738, 0.0],
    ));
    let mut cases = vec![(design_i, 3.0), (tf(&[2.0], &[1.0, 1.0]), 0.3)];
    for text in [OSC_NEGLECT, LAG2_PADE] {
        let d = design(text);
        let syn = synthesize(&d.problem).unwrap();
        let p = &d.problem.plant;
        let plant = Rational::new(p.num.clone(), p.den.clone());
        cases.push((plant.mul(&syn.controller), p.delay));
    }
    for (r, t) in cases {
        let m = margins(&DelayLoop::plain(r.clone(), t)).unwrap();
        let brute = (1..=BRUTE_FORCE_POINTS)
            .map(|i| {
                let w = BRUTE_FORCE_TOP * i as f64 / BRUTE_FORCE_POINTS as f64;
                let l = r.eval_jw(w) * Complex64::new(0.0, -w * t).exp();
                (1.0 / (1.0 + l)).norm()
            })
            .fold(0.0, f64::max);
        let ms = m.ms.expect("a stable loop");
        assert!(
            (ms - brute).abs() <= MS_AGREEMENT * brute,
            "T = {t}: refined {ms} vs brute force {brute}"
        );
    }
}

fn design(toml: &str) -> Design {
    Design::from_toml_str(toml).unwrap()
}

const SMITH_K05: &str = include_str!("../../../designs/smith-k0.5.toml");
const SMITH_ROBUST: &str = include_str!("../../../designs/smith-robust.toml");
/// A FOPDT plant with a Smith predictor (the newcomer trial's first plant).
const FOPDT_SMITH: &str = r#"
name = "fopdt-smith"
plant = { num = [1.5], den = [10.0, 1.0], delay = 4.0 }
weights = { s_num = [1.0], s_den = [1.0, 0.0], m_num = [1.0, 0.0], m_den = [1.0] }
design = { scenario = "smith", model_delay = 4.0, delay_bound = 1.0 }
discrete = { ts = 0.1 }
sim = { t_end = 150.0 }
"#;

/// The edges of `true_delay_range` flip the exact test, and the upper edge
/// is the design's T1 plus its delay margin (the gain-crossing computation,
/// independent of the scan).
#[test]
fn true_delay_range_edges_flip_the_exact_test() {
    for text in [SMITH_K05, SMITH_ROBUST, FOPDT_SMITH] {
        let d = design(text);
        let syn = synthesize(&d.problem).unwrap();
        let l0 = syn.g0.mul(&syn.controller);
        let t1 = d.problem.plant.delay;
        let t2 = d.problem.smith_model_delay().unwrap();
        let r = true_delay_range(&l0, t1, t2).unwrap().unwrap();
        let stable = |t: f64| {
            nyquist(&DelayLoop::smith(l0.clone(), t, t2))
                .unwrap()
                .stable
        };
        assert!(r.lo <= t1 && t1 <= r.hi, "{}: {r:?}", d.name);
        assert!(
            stable(r.hi - EDGE_PROBE) && stable(r.lo + EDGE_PROBE),
            "{r:?}"
        );
        if !r.hi_at_scan_end {
            assert!(!stable(r.hi + EDGE_PROBE), "{}: {r:?}", d.name);
            let dm = delay_margin(&DelayLoop::from_synthesis(&syn)).unwrap();
            assert!(
                (r.hi - (t1 + dm)).abs() <= 2.0 * TRUE_DELAY_TOL,
                "{}: hi {} vs T1 + delay margin {}",
                d.name,
                r.hi,
                t1 + dm
            );
        }
        if r.lo_at_zero {
            assert_eq!(r.lo, 0.0);
        } else {
            assert!(!stable(r.lo - EDGE_PROBE), "{}: {r:?}", d.name);
        }
        // analyze reports the same range.
        let a = analyze(&syn, &d.sim).unwrap();
        assert_eq!(a.true_delay_range, Some(r));
    }
}

/// Distance from the upper edge of smith-k0.5's true-delay range at which
/// the time simulation must already show the answer, s: the closed-loop
/// root crosses the axis there and moves about 0.1/s per second of delay,
/// so ±0.2 s leaves a growth or decay of e^(±0.02·t), visible over 400 s.
const SIMULATION_PROBE: f64 = 0.2;
/// Horizon of those runs, s.
const SIMULATION_HORIZON: f64 = 400.0;
/// Their integration step, s (the delays are multiples of it).
const SIMULATION_STEP: f64 = 0.01;

/// A time simulation with the exact delay across the upper edge of
/// smith-k0.5's true-delay range: the error decays just inside and grows
/// just outside (an independent check of the Nyquist scan).
#[test]
fn true_delay_range_upper_edge_shows_in_a_time_simulation() {
    let d = design(SMITH_K05);
    let syn = synthesize(&d.problem).unwrap();
    let t2 = d.problem.smith_model_delay().unwrap();
    let r = true_delay_range(&syn.g0.mul(&syn.controller), d.problem.plant.delay, t2)
        .unwrap()
        .unwrap();
    assert!(!r.hi_at_scan_end);
    let o = SimOptions {
        t_end: SIMULATION_HORIZON,
        dt: SIMULATION_STEP,
        reference: 1.0,
        load_step: 0.0,
        load_time: 0.0,
    };
    let run = |t1: f64| {
        let mut spec = LoopSpec::from_synthesis(&syn);
        spec.delay = (t1 / SIMULATION_STEP).round() * SIMULATION_STEP;
        let res = simulate_loop(&spec, &o).unwrap();
        step_metrics(&res.t, &res.r, &res.y, &res.u, 1.0, None)
    };
    let inside = run(r.hi - SIMULATION_PROBE);
    let outside = run(r.hi + SIMULATION_PROBE);
    assert!(
        !inside.diverged,
        "T1 = {}: {inside:?}",
        r.hi - SIMULATION_PROBE
    );
    assert!(
        outside.diverged,
        "T1 = {}: {outside:?}",
        r.hi + SIMULATION_PROBE
    );
}

/// smith-k0.5 with the model delay 4.5 s is unstable (the paper's Figure 7):
/// analyze gives no margins, no delay margin and no true-delay range.
#[test]
fn an_unstable_design_has_no_margins_in_its_analysis() {
    let text = SMITH_K05.replace("model_delay = 3.5", "model_delay = 4.5");
    let d = design(&text);
    let syn = synthesize(&d.problem).unwrap();
    let a = analyze(&syn, &d.sim).unwrap();
    assert!(!a.stable_with_true_delay);
    assert_eq!(a.delay_margin, None);
    assert_eq!(a.margins.ms, None);
    assert_eq!(a.margins.gain_margin, None);
    assert_eq!(a.margins.phase_margin, None);
    assert_eq!(a.true_delay_range, None);
}
