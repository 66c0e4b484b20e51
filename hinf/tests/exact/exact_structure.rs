//! The exact controller in the theory's structure (rational parts in
//! feedback with a finite-memory block): its response against the
//! frequency formula of §6, its true cost, the exact Nyquist test with the
//! true delay, and the delay errors it tolerates.

use hinf::design::Problem;
use hinf::exact::controller::{OptimalController, optimal_controller};
use hinf::exact::nyquist::{delay_range, loop_count};
use hinf::exact::structure::ExactController;
use hinf::model::rational::Rational;
use num_complex::Complex64;

use crate::common::load;

/// The structure (eq. (27)) against the frequency formula (22), relative:
/// the two share only the boundary-value solution; measured 7e-12
/// (fig5-k50) and 9e-13 (fig6-k10) on 1e-4…1e4 rad/s, so 1e-8 leaves
/// rounding of the polynomial products three orders of room.
const STRUCTURE_REL: f64 = 1e-8;

/// The target: the true cost equals γ_exact to 1e-6 relative.
const COST_REL: f64 = 1e-6;

/// At an imaginary eigenvalue of 𝓗 the resolvent forms are 0/0; the
/// structure's mean-value evaluation there is compared with the formula a
/// relative 1e-6 off in frequency, where K moves by ~1e-6 relative.
const EIGEN_OFFSET_REL: f64 = 1e-6;
const EIGEN_REL: f64 = 1e-4;

/// An eigenvalue of 𝓗 with |Re| below this (relative to its modulus) is on
/// the axis (the measured ones have Re ≈ 5e-16).
const AXIS_EIG_REL: f64 = 1e-9;

/// Delays this fraction inside and outside the computed range are checked
/// by the Nyquist count to be stable and unstable.
const RANGE_PROBE_REL: f64 = 0.01;

fn grid() -> impl Iterator<Item = f64> {
    (0..=800).map(|i| 10f64.powf(-4.0 + 8.0 * i as f64 / 800.0))
}

fn g0(problem: &Problem) -> Rational {
    Rational::new(problem.plant.num.clone(), problem.plant.den.clone())
}

/// sqrt(|Wq·S|² + |Wr·K·S|²)·|C/A| on the real plant, e^(−jωT) exact.
fn true_cost(problem: &Problem, k: Complex64, omega: f64) -> f64 {
    let w = &problem.weights;
    let s = Complex64::new(0.0, omega);
    let c = problem
        .noise
        .clone()
        .unwrap_or_else(|| problem.plant.den.clone());
    let noise = Rational::new(c, problem.plant.den.clone()).eval_c(s).norm();
    let wq = Rational::new(w.s_num.clone(), w.s_den.clone()).eval_c(s);
    let wr = Rational::new(w.m_num.clone(), w.m_den.clone()).eval_c(s);
    let sens = 1.0 / (1.0 + g0(problem).eval_c(s) * (-s * problem.plant.delay).exp() * k);
    ((wq * sens).norm_sqr() + (wr * k * sens).norm_sqr()).sqrt() * noise
}

fn designs() -> Vec<(&'static str, Problem, OptimalController, ExactController)> {
    ["fig5-k50", "fig6-k10", "fig5-k100", "fig6-k5"]
        .into_iter()
        .map(|name| {
            let p = load(name).problem;
            let opt = optimal_controller(&p).expect("optimal controller");
            let k = opt.structure().expect("structure");
            (name, p, opt, k)
        })
        .collect()
}

#[test]
fn the_structure_has_the_response_of_the_frequency_formula() {
    for (name, _, opt, k) in designs() {
        let mut worst = 0.0_f64;
        for omega in grid() {
            let (a, b) = (k.response(omega), opt.controller_jw(omega));
            worst = worst.max((a - b).norm() / b.norm());
        }
        println!("{name}: sup |K_structure − K_formula|/|K| = {worst:e}");
        assert!(worst <= STRUCTURE_REL, "{name}: {worst}");
        let eigs = k.finite_memory.a.clone().complex_eigenvalues();
        let on_axis: Vec<f64> = eigs
            .iter()
            .filter(|e| e.im > 0.0 && e.re.abs() <= AXIS_EIG_REL * e.norm())
            .map(|e| e.im)
            .collect();
        for omega in on_axis {
            let a = k.response(omega);
            let b = opt.controller_jw(omega * (1.0 + EIGEN_OFFSET_REL));
            let rel = (a - b).norm() / b.norm();
            println!("{name}: at the axis eigenvalue ω = {omega}: {rel:e}");
            assert!(a.is_finite() && rel <= EIGEN_REL, "{name}: {a} vs {b}");
        }
    }
}

#[test]
fn the_structure_attains_gamma_exact_on_the_real_plant() {
    for (name, problem, _, k) in designs() {
        let mut worst = 0.0_f64;
        for omega in grid() {
            let cost = true_cost(&problem, k.response(omega), omega);
            worst = worst.max((cost / k.gamma - 1.0).abs());
        }
        println!("{name}: sup |cost/γ_exact − 1| = {worst:e}");
        assert!(worst <= COST_REL, "{name}: {worst}");
    }
}

#[test]
fn the_exact_loop_with_the_true_delay_passes_the_nyquist_test() {
    for (name, problem, _, k) in designs() {
        let g = g0(&problem);
        // The rational parts are stable (the finite-memory block is entire):
        // K's unstable poles can only come from the feedback of eq. (28).
        assert!(k.forward.den.is_hurwitz(), "{name}: M̃ unstable");
        assert!(k.delayed_feedback.den.is_hurwitz(), "{name}: R_d unstable");
        assert!(k.neutral_ratio.abs() < 1.0, "{name}: neutral loop");
        let count = loop_count(&k, &g, problem.plant.delay).expect("count");
        println!("{name}: {count:?}");
        assert_eq!(count.closed_loop_rhp_poles, 0, "{name}: {count:?}");
        assert_eq!(
            count.encirclements + count.open_loop_rhp_poles,
            count.closed_loop_rhp_poles,
            "{name}: the argument principle's three counts disagree: {count:?}"
        );
        // The forward part or the finite-memory block negated: the count
        // sees the unstable loop.
        for (what, flipped) in [
            ("finite-memory block", {
                let mut f = k.clone();
                f.finite_memory.c = -f.finite_memory.c;
                f
            }),
            ("forward part", {
                let mut f = k.clone();
                f.forward.num = -&f.forward.num;
                f
            }),
        ] {
            let bad = loop_count(&flipped, &g, problem.plant.delay);
            println!("{name}: {what} negated: {bad:?}");
            assert!(
                bad.map_or(true, |c| c.closed_loop_rhp_poles != 0),
                "{name}: {what} negated still passes"
            );
        }
        // The delayed feedback negated leaves a stable loop (measured) but
        // not the optimum: the cost moves off γ_exact.
        let mut flipped = k.clone();
        flipped.delayed_feedback.num = -&flipped.delayed_feedback.num;
        let off = grid()
            .map(|w| (true_cost(&problem, flipped.response(w), w) / k.gamma - 1.0).abs())
            .fold(0.0, f64::max);
        println!("{name}: delayed feedback negated: cost off γ_exact by {off:e}");
        assert!(off > COST_REL, "{name}: the delayed feedback has no effect");
    }
}

/// The small-gain bound on the delay error of the loop (sufficient only):
/// stable while `sup_ω |G0·Q|·min(2, ω|δ|) < 1`, Q = K/(1 + G0·e^(−sT)K).
fn small_gain_bound(problem: &Problem, k: &ExactController) -> f64 {
    let g = g0(problem);
    let gq: Vec<(f64, f64)> = (0..=6000)
        .map(|i| {
            let omega = 10f64.powf(-3.0 + 6.0 * i as f64 / 6000.0);
            let s = Complex64::new(0.0, omega);
            let kk = k.response(omega);
            let q = kk / (1.0 + g.eval_c(s) * (-s * problem.plant.delay).exp() * kk);
            (omega, (g.eval_c(s) * q).norm())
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

#[test]
fn the_exact_loop_tolerates_the_delay_errors_its_crossings_give() {
    for (name, problem, _, k) in designs() {
        let g = g0(&problem);
        let t = problem.plant.delay;
        let range = delay_range(&k, &g);
        let sg = small_gain_bound(&problem, &k);
        println!(
            "{name}: delay margin +{:.4} s / −{:.4} s ({:.1} % / {:.1} % of T = {t} s), true delay in [{:.4}, {:.4}] s; crossovers {:?} rad/s; small-gain bound {sg:.4} s",
            range.margin_up,
            range.margin_down,
            100.0 * range.margin_up / t,
            100.0 * range.margin_down / t,
            (t - range.margin_down).max(0.0),
            t + range.margin_up,
            range.crossings
        );
        assert!(!range.crossings.is_empty(), "{name}: no crossover");
        // The exact margin cannot be below a sufficient bound.
        assert!(
            range.margin_up >= sg && range.margin_down.min(t) >= sg.min(t),
            "{name}"
        );
        let stable = |tau: f64| {
            loop_count(&k, &g, tau)
                .expect("count")
                .closed_loop_rhp_poles
                == 0
        };
        assert!(
            stable(t + (1.0 - RANGE_PROBE_REL) * range.margin_up),
            "{name}"
        );
        assert!(
            !stable(t + (1.0 + RANGE_PROBE_REL) * range.margin_up),
            "{name}"
        );
        let below = t - (1.0 + RANGE_PROBE_REL) * range.margin_down;
        if below > 0.0 {
            assert!(
                stable(t - (1.0 - RANGE_PROBE_REL) * range.margin_down),
                "{name}"
            );
            assert!(!stable(below), "{name}");
        } else {
            assert!(stable(0.0), "{name}: unstable without delay");
        }
    }
}

/// Simpson intervals on the block's window for its Laplace transform.
const QUADRATURE_INTERVALS: usize = 1000;

/// The block's transform by quadrature of its kernel against eq. (24),
/// relative to sup |Π| on the frequencies probed: Simpson's error
/// h⁴·|f⁗|/180 at h = T/1000 on a kernel whose modes are below ~2.3 rad/s
/// is ~1e-11 (measured 6e-11 at T/600); 1e-8 leaves a factor 100.
const QUADRATURE_REL: f64 = 1e-8;

#[test]
fn the_finite_memory_block_is_the_transform_of_its_kernel_on_the_window() {
    for (name, _, _, k) in designs().into_iter().take(2) {
        let fm = &k.finite_memory;
        let h = fm.delay / QUADRATURE_INTERVALS as f64;
        let kernel: Vec<f64> = (0..=QUADRATURE_INTERVALS)
            .map(|i| fm.impulse(fm.delay * i as f64 / QUADRATURE_INTERVALS as f64))
            .collect();
        let mut worst = 0.0_f64;
        let mut size = 0.0_f64;
        for omega in [0.0, 0.03, 0.3, 1.0, 3.0] {
            let s = Complex64::new(0.0, omega);
            let sum: Complex64 = kernel
                .iter()
                .enumerate()
                .map(|(i, &v)| {
                    let w = if i == 0 || i == QUADRATURE_INTERVALS {
                        1.0
                    } else if i % 2 == 1 {
                        4.0
                    } else {
                        2.0
                    };
                    (-s * (i as f64 * h)).exp() * v * w
                })
                .sum::<Complex64>()
                * (h / 3.0);
            let direct = fm.eval(s);
            worst = worst.max((sum - direct).norm());
            size = size.max(direct.norm());
        }
        println!("{name}: sup |∫kernel − Π|/sup |Π| = {:e}", worst / size);
        assert!(worst <= QUADRATURE_REL * size, "{name}: {worst} vs {size}");
        assert_eq!(fm.impulse(-1e-9), 0.0);
        assert_eq!(fm.impulse(fm.delay * (1.0 + 1e-9)), 0.0);
    }
}

/// At γ_exact the matrix of eq. (17) (orthonormal columns, entries ≤ 1) is
/// singular to the search's tolerance: Brent stops within 1e-12 relative
/// in γ, and the smallest singular value moves by about that times its
/// slope of order 1 (measured ≤ 1.2e-14)...
const NULL_MAX: f64 = 1e-8;

/// ...and its next singular value stays away from 0 (a double singular
/// value 1 of the Hankel operator would make it vanish too; measured
/// 0.43…0.71 on the four designs), so δ = 0 is not degenerate.
const GAP_MIN: f64 = 1e-3;

#[test]
fn the_singular_value_one_is_simple_at_gamma_exact() {
    for (name, _, opt, _) in designs() {
        let (null, gap) = opt.null_gap().expect("gap");
        println!("{name}: smallest singular values of (17) at γ_exact: {null:e}, {gap:e}");
        assert!(null <= NULL_MAX && gap >= GAP_MIN, "{name}: {null}, {gap}");
    }
}
