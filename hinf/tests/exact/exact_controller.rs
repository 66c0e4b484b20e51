//! The optimal controller at γ_exact: its true cost on the real plant, its
//! stability (no right-half-plane zero of the Schmidt vector's transform)
//! and its agreement with the Padé-N optimal Youla parameters.

use hinf::design::Problem;
use hinf::exact::controller::{OptimalController, optimal_controller};
use hinf::model::rational::Rational;
use hinf::synthesis::{Synthesis, synthesize};
use num_complex::Complex64;

use crate::common::{load, pade};

/// The target: the true cost equals γ_exact to 1e-6 relative.
const COST_REL: f64 = 1e-6;

/// Q of the Padé-8 design against the exact Q, sup over the grid relative
/// to sup |Q|: measured 5.6e-9…1.9e-6 on the four designs tested (2e-5…2e-3
/// at N = 2), so 1e-5 leaves a factor 5 of margin.
const PADE8_Q_REL: f64 = 1e-5;

fn grid() -> impl Iterator<Item = f64> {
    (0..=600).map(|i| 10f64.powf(-3.0 + 6.0 * i as f64 / 600.0))
}

/// sqrt(|Wq·S|² + |Wr·M|²)·|C/A| of K(jω) on the real plant, e^(−jωT) exact.
fn true_cost(problem: &Problem, k: Complex64, omega: f64) -> f64 {
    let w = &problem.weights;
    let s = Complex64::new(0.0, omega);
    let g0 = Rational::new(problem.plant.num.clone(), problem.plant.den.clone()).eval_c(s);
    let c = problem
        .noise
        .clone()
        .unwrap_or_else(|| problem.plant.den.clone());
    let noise = Rational::new(c, problem.plant.den.clone()).eval_c(s).norm();
    let wq = Rational::new(w.s_num.clone(), w.s_den.clone()).eval_c(s);
    let wr = Rational::new(w.m_num.clone(), w.m_den.clone()).eval_c(s);
    let sens = 1.0 / (1.0 + g0 * (-s * problem.plant.delay).exp() * k);
    ((wq * sens).norm_sqr() + (wr * k * sens).norm_sqr()).sqrt() * noise
}

fn designs() -> Vec<(&'static str, Problem, OptimalController)> {
    ["fig5-k50", "fig6-k10", "fig5-k100", "fig6-k5"]
        .into_iter()
        .map(|name| {
            let p = load(name).problem;
            let opt = optimal_controller(&p).expect("optimal controller");
            (name, p, opt)
        })
        .collect()
}

#[test]
fn the_optimal_controller_attains_gamma_exact_on_the_real_plant() {
    for (name, problem, opt) in designs() {
        let g = opt.gamma.value;
        for omega in grid() {
            let cost = true_cost(&problem, opt.controller_jw(omega), omega);
            assert!(
                (cost / g - 1.0).abs() <= COST_REL,
                "{name}: cost {cost} at ω = {omega} vs γ_exact {g}"
            );
        }
    }
}

/// Q = K/(1 + G·K) of a synthesis on its own model.
fn youla(syn: &Synthesis, omega: f64) -> Complex64 {
    let s = Complex64::new(0.0, omega);
    let k = syn.controller.eval_c(s);
    k / (1.0 + syn.g0.eval_c(s) * k)
}

#[test]
fn the_optimal_parameter_is_the_limit_of_the_pade_optima() {
    for (name, problem, opt) in designs() {
        let mut errors = Vec::new();
        for order in [2, 4, 8] {
            let syn = synthesize(&pade(&problem, order)).unwrap();
            let (mut err, mut size) = (0.0_f64, 0.0_f64);
            for omega in grid() {
                let q = opt.parameter_jw(omega);
                err = err.max((q - youla(&syn, omega)).norm());
                size = size.max(q.norm());
            }
            errors.push(err / size);
        }
        println!("{name}: sup |Q − Q_N|/sup |Q| for N = 2, 4, 8: {errors:?}");
        assert!(errors[0] > errors[2], "{name}: no convergence {errors:?}");
        assert!(
            errors[2] <= PADE8_Q_REL,
            "{name}: Padé-8 Q off by {}",
            errors[2]
        );
    }
}

/// Winding number of `f` around 0 along the closed polyline through `pts`,
/// refined where the phase steps by more than a quarter turn.
fn winding(f: &dyn Fn(Complex64) -> Complex64, path: &[Complex64]) -> f64 {
    let mut total = 0.0;
    for w in path.windows(2) {
        let mut stack = vec![(w[0], w[1], 0)];
        while let Some((a, b, depth)) = stack.pop() {
            let step = (f(b) / f(a)).arg();
            if step.abs() > std::f64::consts::FRAC_PI_4 && depth < 40 {
                let mid = (a + b) * 0.5;
                stack.push((mid, b, depth + 1));
                stack.push((a, mid, depth + 1));
            } else {
                total += step;
            }
        }
    }
    total / std::f64::consts::TAU
}

#[test]
fn the_optimal_parameter_is_stable() {
    for (name, _problem, opt) in designs() {
        let (k0, k1) = opt.neutral_coefficients();
        assert!(
            k1.abs() < k0.abs(),
            "{name}: neutral chain may reach the RHP: {k0}, {k1}"
        );
        // The boundary of the right half-disc of radius 200 rad/s,
        // counterclockwise: down the axis, then the arc.
        let radius = 200.0;
        let mut path: Vec<Complex64> = (0..=4000)
            .map(|i| Complex64::new(0.0, radius * (1.0 - 2.0 * i as f64 / 4000.0)))
            .collect();
        path.extend((1..=2000).map(|i| {
            let theta = -std::f64::consts::FRAC_PI_2 + std::f64::consts::PI * i as f64 / 2000.0;
            Complex64::from_polar(radius, theta)
        }));
        let zeros = winding(&|s| opt.schmidt_transform(s), &path);
        assert!(
            zeros.abs() < 0.1,
            "{name}: {zeros} right-half-plane zeros of v̂"
        );
        // The count sees a zero put in at s = 1: the test can fail.
        let one = Complex64::new(1.0, 0.0);
        let moved = winding(&|s| opt.schmidt_transform(s) * (s - one) / (s + one), &path);
        assert!(
            (moved - 1.0).abs() < 0.1,
            "{name}: the zero at s = 1 counted as {moved}"
        );
    }
}

/// With the plant delay T + δ instead of T, the loop of K = Q/(1 − G0·e^(−sT)Q)
/// has the sensitivity `S·(1 + G0·(e^(−s(T+δ)) − e^(−sT))·Q)⁻¹`; Q, G0 stable,
/// so by the small-gain theorem it stays stable while
/// `sup_ω |G0·Q|·min(2, ω·|δ|) < 1` (|e^(−jωδ) − 1| ≤ min(2, ω|δ|)). The
/// largest such |δ|, by bisection, on a 6001-point grid 1e-3…1e3 rad/s.
fn small_gain_delay_bound(problem: &Problem, opt: &OptimalController) -> f64 {
    let g0 = Rational::new(problem.plant.num.clone(), problem.plant.den.clone());
    let gq: Vec<(f64, f64)> = (0..=6000)
        .map(|i| {
            let omega = 10f64.powf(-3.0 + 6.0 * i as f64 / 6000.0);
            let s = Complex64::new(0.0, omega);
            (omega, (g0.eval_c(s) * opt.parameter_jw(omega)).norm())
        })
        .collect();
    let passes = |d: f64| gq.iter().all(|&(w, m)| m * (w * d).min(2.0) < 1.0);
    let (mut lo, mut hi) = (0.0, 10.0 * problem.plant.delay);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if passes(mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    lo
}

/// The robustness question: an optimum that a 5 % delay error
/// destabilises is not a recommendation. The small-gain bound is only
/// sufficient, so this can fail only towards caution.
const DELAY_ERROR_MIN_REL: f64 = 0.05;

#[test]
fn the_optimal_loop_is_certified_for_a_delay_error_of_five_percent() {
    for (name, problem, opt) in designs() {
        let bound = small_gain_delay_bound(&problem, &opt);
        println!(
            "{name}: stable for |δT| ≤ {bound:.4} s ({:.1} % of T) by small gain",
            100.0 * bound / problem.plant.delay
        );
        assert!(
            bound >= DELAY_ERROR_MIN_REL * problem.plant.delay,
            "{name}: {bound}"
        );
    }
}
