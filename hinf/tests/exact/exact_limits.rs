//! Limits and bounds: the delay-free limit, monotonicity in the delay, and
//! γ_exact below the true cost of controllers evaluated here on the real
//! plant with e^(−jωT).

use hinf::analysis::delay_nyquist::{DelayLoop, is_stable};
use hinf::design::{Problem, Scenario};
use hinf::exact::gamma_exact;
use hinf::model::rational::Rational;
use hinf::synthesis::synthesize;
use num_complex::Complex64;

use crate::common::{close, load, pade};

/// The delay-free exact optimum against the polynomial synthesis' λ with
/// the delay neglected (the same problem, computed by a different method):
/// both stop at 1e-12 relative; 1e-9 covers their conditioning.
const DELAY_FREE_REL: f64 = 1e-9;

/// γ_exact is nondecreasing in T (a controller for delay T2 > T1 gives the
/// same loop for T1 with the extra delay T2 − T1 in the controller); two
/// values computed to 1e-12 relative may invert by a few times that.
const MONOTONE_SLACK: f64 = 1e-10;

/// The two difference quotients (γ(T) − λ0)/T at T = 1e-6 and 1e-4 s:
/// equal up to the curvature term, measured ~1e-4 relative at 1e-4 s;
/// rounding in γ (1e-12·γ/1e-6 ≈ 1e-5) is below it. 1e-2 leaves margin.
const SLOPE_REL: f64 = 1e-2;

/// The delay-free problem of a design (scenario neglect, true delay T).
fn neglect(problem: &Problem, delay: f64) -> Problem {
    let mut p = problem.clone();
    p.plant.delay = delay;
    p.scenario = Scenario::Neglect { delay_bound: delay };
    p
}

#[test]
fn zero_delay_is_the_delay_free_optimum() {
    for name in ["fig5-k50", "fig6-k10", "fig5-k100", "fig6-k5"] {
        let problem = neglect(&load(name).problem, 0.0);
        let exact = gamma_exact(&problem).expect("gamma_exact").value;
        let lambda = synthesize(&problem).expect("synthesis").lambda;
        assert!(
            close(exact, lambda, DELAY_FREE_REL),
            "{name}: γ_exact(T = 0) = {exact:.12} vs λ = {lambda:.12}"
        );
    }
}

#[test]
fn gamma_exact_tends_to_the_delay_free_optimum_and_grows_with_the_delay() {
    for name in ["fig5-k50", "fig6-k10"] {
        let base = load(name).problem;
        let lambda0 = synthesize(&neglect(&base, 0.0)).unwrap().lambda;
        let at = |delay| {
            gamma_exact(&neglect(&base, delay))
                .expect("gamma_exact")
                .value
        };
        // Linear convergence to the delay-free λ: the difference quotients
        // at T = 1e-6 and 1e-4 agree (second-order term ~1e-4 relative).
        let slope = |delay: f64| (at(delay) - lambda0) / delay;
        let (s1, s2) = (slope(1e-6), slope(1e-4));
        assert!(
            s1 > 0.0 && close(s1, s2, SLOPE_REL),
            "{name}: dγ/dT near 0: {s1} at 1e-6 s, {s2} at 1e-4 s"
        );
        let mut last = lambda0;
        for delay in [1e-6, 1e-4, 1e-2, 0.1, 0.5, 1.0, 2.0, 3.0, 5.0] {
            let g = at(delay);
            assert!(
                g >= last * (1.0 - MONOTONE_SLACK),
                "{name}: γ_exact({delay}) = {g} below {last}"
            );
            last = g;
        }
        assert!(
            last > 1.1 * lambda0,
            "{name}: a 5 s delay must cost something"
        );
    }
}

/// sup over a dense log grid of sqrt(|Wq·S|² + |Wr·M|²)·|C/A| with the true
/// delay: a lower estimate of the controller's true cost (a grid misses
/// only the peak's top).
fn true_cost_on_grid(problem: &Problem, k: &Rational) -> f64 {
    let w = &problem.weights;
    let g0 = Rational::new(problem.plant.num.clone(), problem.plant.den.clone());
    let c = problem
        .noise
        .clone()
        .unwrap_or_else(|| problem.plant.den.clone());
    let noise = Rational::new(c, problem.plant.den.clone());
    let wq = Rational::new(w.s_num.clone(), w.s_den.clone());
    let wr = Rational::new(w.m_num.clone(), w.m_den.clone());
    let points = 40_000;
    let (lo, hi) = (1e-4_f64.ln(), 1e3_f64.ln());
    (0..points)
        .map(|i| {
            let omega = (lo + (hi - lo) * i as f64 / (points - 1) as f64).exp();
            let s = Complex64::new(0.0, omega);
            let delay = (-s * problem.plant.delay).exp();
            let kv = k.eval_c(s);
            let sens = 1.0 / (1.0 + g0.eval_c(s) * delay * kv);
            let n = noise.eval_c(s).norm_sqr();
            ((wq.eval_c(s) * sens).norm_sqr() * n + (wr.eval_c(s) * kv * sens).norm_sqr() * n)
                .sqrt()
        })
        .fold(0.0, f64::max)
}

#[test]
fn gamma_exact_is_below_the_true_cost_of_pade_controllers() {
    for name in ["fig5-k50", "fig6-k10"] {
        let problem = load(name).problem;
        let exact = gamma_exact(&problem).unwrap().value;
        for order in [1, 2, 4, 8] {
            let syn = synthesize(&pade(&problem, order)).unwrap();
            let real = DelayLoop::plain(
                Rational::new(problem.plant.num.clone(), problem.plant.den.clone())
                    .mul(&syn.controller),
                problem.plant.delay,
            );
            if !is_stable(&real).unwrap() {
                continue;
            }
            let cost = true_cost_on_grid(&problem, &syn.controller);
            println!("{name} Padé {order}: true cost {cost:.6}, γ_exact {exact:.6}");
            assert!(
                exact <= cost,
                "{name} Padé {order}: cost {cost} below γ_exact {exact}"
            );
        }
    }
}
