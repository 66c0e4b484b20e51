//! The exact Nyquist test of the loop `G0·e^(−sτ)·K` with K in the
//! structure of eq. (27) and a true plant delay τ, and the range of τ the
//! loop tolerates (docs/exact-dead-time.md, §8). K is not rational: its
//! finite-memory block is entire and its rational parts are stable, so the
//! open-loop right-half-plane poles are the zeros of `1 + Π + e^(−sT)R_d`,
//! counted by the argument principle like the closed-loop ones.

use num_complex::Complex64;

use super::ExactError;
use super::structure::{BlockEvaluator, ExactController};
use crate::model::rational::Rational;

/// The radius of the half-circle that takes the contour round K's
/// integrator at s = 0 into the right half-plane, rad/s: far below every
/// other pole and zero of the paper's loops (the smallest is ~0.1 rad/s),
/// far above rounding.
pub const INDENT_RADIUS: f64 = 1e-6;

/// On the large arc |s| = R, Re s ≥ 0, the contour is closed once
/// `|f(s) − 1|` is bounded by this for every f counted (eq. (31)): then f has
/// no zero outside the disc and the arc adds no turn.
pub const TAIL_BOUND: f64 = 0.5;

/// Points on the circle |z| = R where the rational parts' excess over their
/// value at ∞ is sampled for eq. (31) (their poles are inside |z| ≤ R/2, so
/// they are smooth there).
pub const CIRCLE_SAMPLES: usize = 512;

/// Largest contour radius tried, rad/s.
pub const MAX_RADIUS: f64 = 1e7;

/// A segment of the contour is halved while the phase of f steps by more
/// than this across it (a quarter turn per step cannot be aliased).
pub const MAX_PHASE_STEP: f64 = std::f64::consts::FRAC_PI_4;

/// Halvings allowed per initial segment.
pub const MAX_DEPTH: usize = 40;

/// Log-spaced points on each straight part of the contour (more are added
/// where a delay demands them, see `contour`).
pub const AXIS_POINTS: usize = 4000;

/// A winding number further than this from an integer means the contour
/// passes through a zero (or the refinement failed).
pub const INTEGER_TOL: f64 = 0.05;

/// The counts of the Nyquist test with the true delay (eq. (30)).
#[derive(Clone, Debug, PartialEq)]
pub struct LoopCount {
    /// Zeros of `1 + Π + e^(−sT)R_d` in Re s > 0 (s = 0, the integrator,
    /// excluded): K's right-half-plane poles, the open loop's.
    pub open_loop_rhp_poles: i64,
    /// Counterclockwise encirclements of −1 by `L = G0·e^(−sτ)·K` along the
    /// indented contour.
    pub encirclements: i64,
    /// Zeros of `1 + Π + e^(−sT)R_d + G0·e^(−sτ)·M̃` in Re s ≥ 0: the closed
    /// loop's unstable poles (0 means stable).
    pub closed_loop_rhp_poles: i64,
    /// The contour's radius, rad/s.
    pub radius: f64,
}

/// The true-delay range of the exact loop (eq. (32)).
#[derive(Clone, Debug, PartialEq)]
pub struct DelayRange {
    /// The largest delay error δ > 0 (true delay T + δ) below which the
    /// loop stays stable, s.
    pub margin_up: f64,
    /// The largest |δ| for δ < 0 below which it stays stable, s (the true
    /// delay cannot go below 0: the range's lower end is
    /// `max(0, T − margin_down)`).
    pub margin_down: f64,
    /// The gain-crossover frequencies |L(jω)| = 1 found, rad/s.
    pub crossings: Vec<f64>,
}

/// `Σ` of the phase steps of each of the three components of f along the
/// polyline `path`, in turns, each refined on its own where its step
/// exceeds [`MAX_PHASE_STEP`] (the path's points are evaluated once for
/// all three).
fn winding(f: &dyn Fn(Complex64) -> [Complex64; 3], path: &[Complex64]) -> [f64; 3] {
    let values: Vec<[Complex64; 3]> = path.iter().map(|&s| f(s)).collect();
    let mut totals = [0.0; 3];
    for (c, total) in totals.iter_mut().enumerate() {
        for (w, v) in path.windows(2).zip(values.windows(2)) {
            let mut stack = vec![(w[0], v[0][c], w[1], v[1][c], 0)];
            while let Some((a, fa, b, fb, depth)) = stack.pop() {
                let step = (fb / fa).arg();
                if step.abs() > MAX_PHASE_STEP && depth < MAX_DEPTH {
                    let mid = (a + b) * 0.5;
                    let fm = f(mid)[c];
                    stack.push((mid, fm, b, fb, depth + 1));
                    stack.push((a, fa, mid, fm, depth + 1));
                } else {
                    *total += step;
                }
            }
        }
    }
    totals.map(|t| t / std::f64::consts::TAU)
}

/// The boundary of `{Re s > 0, INDENT_RADIUS < |s| < radius}`,
/// counterclockwise: the arc from −jR through R to jR, down the axis to
/// jε, round 0 through ε, down to −jR. Besides the log-spaced points, the
/// spacing is at most `MAX_PHASE_STEP/(2·longest)` everywhere (`longest`
/// the largest delay, s), so a delay factor `e^(−sτ)` turns by at most
/// π/8 between neighbours and no full turn can hide between two samples.
fn contour(radius: f64, longest: f64) -> Vec<Complex64> {
    let spacing = if longest > 0.0 {
        MAX_PHASE_STEP / (2.0 * longest)
    } else {
        f64::INFINITY
    };
    let by_spacing = |length: f64| (length / spacing).ceil() as usize;
    let arc = (AXIS_POINTS / 2).max(by_spacing(std::f64::consts::PI * radius));
    let mut path: Vec<Complex64> = (0..=arc)
        .map(|i| {
            let theta = -std::f64::consts::FRAC_PI_2 + std::f64::consts::PI * i as f64 / arc as f64;
            Complex64::from_polar(radius, theta)
        })
        .collect();
    let log_span = (radius / INDENT_RADIUS).ln();
    let mut axis: Vec<f64> = (0..=AXIS_POINTS)
        .map(|i| INDENT_RADIUS * (log_span * i as f64 / AXIS_POINTS as f64).exp())
        .collect();
    let linear = by_spacing(radius);
    axis.extend((1..linear).map(|i| radius * i as f64 / linear as f64));
    axis.retain(|w| (INDENT_RADIUS..=radius).contains(w));
    axis.sort_by(f64::total_cmp);
    path.extend(axis.iter().rev().map(|&w| Complex64::new(0.0, w)));
    path.extend((1..64).map(|i| {
        let theta = std::f64::consts::FRAC_PI_2 - std::f64::consts::PI * i as f64 / 64.0;
        Complex64::from_polar(INDENT_RADIUS, theta)
    }));
    path.extend(axis.iter().map(|&w| Complex64::new(0.0, -w)));
    path
}

fn rounded(x: f64, what: &'static str) -> Result<i64, ExactError> {
    let r = x.round();
    if (x - r).abs() <= INTEGER_TOL {
        Ok(r as i64)
    } else {
        Err(ExactError::Numerical { what })
    }
}

/// `|g(s) − g(∞)|` bounded for |s| ≥ R by its maximum on |z| = R (the
/// maximum principle for s·(g(s) − g(∞)), analytic outside the poles and
/// at ∞ for proper g), with `|g(∞)|`: eq. (31).
fn rational_tail(g: &Rational, radius: f64) -> f64 {
    let at_inf = if g.num.degree() == g.den.degree() {
        g.num.leading() / g.den.leading()
    } else {
        0.0
    };
    let excess = (0..CIRCLE_SAMPLES)
        .map(|k| {
            let theta = std::f64::consts::TAU * k as f64 / CIRCLE_SAMPLES as f64;
            (g.eval_c(Complex64::from_polar(radius, theta)) - at_inf).norm()
        })
        .fold(0.0, f64::max);
    excess + at_inf.abs()
}

fn pole_radius(g: &Rational) -> f64 {
    g.den.roots().iter().map(|r| r.norm()).fold(0.0, f64::max)
}

/// The contour radius of eq. (31): every f counted differs from 1 by less
/// than [`TAIL_BOUND`] on `{Re s ≥ 0, |s| ≥ R}`.
fn tail_radius(k: &ExactController, g0: &Rational) -> Result<f64, ExactError> {
    let fm = &k.finite_memory;
    let a_norm = fm.a.norm();
    let reach = fm.c.norm() * (fm.b.norm() + fm.b_start.norm());
    let loop_gain = g0.mul(&k.forward);
    let inner = [
        a_norm,
        pole_radius(&k.delayed_feedback),
        pole_radius(&loop_gain),
        1.0,
    ]
    .into_iter()
    .fold(0.0, f64::max);
    let mut radius = 2.0 * inner;
    while radius <= MAX_RADIUS {
        // |Π(s)| ≤ ‖c‖·(‖b‖ + ‖e^(−AT)b‖)/(|s| − ‖A‖) by the Neumann series.
        let block = reach / (radius - a_norm);
        let bound =
            block + rational_tail(&k.delayed_feedback, radius) + rational_tail(&loop_gain, radius);
        if bound < TAIL_BOUND {
            return Ok(radius);
        }
        radius *= 2.0;
    }
    Err(ExactError::Numerical {
        what: "the Nyquist contour radius (31): |κ₁/κ₀| or a feedthrough too large",
    })
}

/// The loop's parts prepared for evaluation along a contour or a frequency
/// scan: the finite-memory block through its [`BlockEvaluator`] (one
/// Hessenberg reduction instead of a dense LU per point), the values the
/// same as [`ExactController::eval`]'s.
struct Parts<'a> {
    k: &'a ExactController,
    g0: &'a Rational,
    block: BlockEvaluator,
}

impl<'a> Parts<'a> {
    fn new(k: &'a ExactController, g0: &'a Rational) -> Parts<'a> {
        Parts {
            k,
            g0,
            block: k.finite_memory.evaluator(),
        }
    }

    /// `1 + Π(s) + e^(−sT)·R_d(s)`, as [`ExactController::loop_denominator`].
    fn loop_denominator(&self, s: Complex64) -> Complex64 {
        1.0 + self.block.eval(s) + (-s * self.k.delay).exp() * self.k.delayed_feedback.eval_c(s)
    }

    /// `G0(s)·e^(−sτ)·M̃(s)`.
    fn plant_forward(&self, s: Complex64, delay: f64) -> Complex64 {
        self.g0.eval_c(s) * (-s * delay).exp() * self.k.forward.eval_c(s)
    }

    /// The loop gain `G0·e^(−sτ)·K`.
    fn loop_gain(&self, s: Complex64, delay: f64) -> Complex64 {
        self.plant_forward(s, delay) / self.loop_denominator(s)
    }
}

/// The exact Nyquist test of the loop with the true plant delay
/// `true_delay` (s): K's right-half-plane poles by the argument principle
/// on `1 + Π + e^(−sT)R_d`, the encirclements of −1 by `G0·e^(−sτ)·K`, and
/// the closed loop's right-half-plane poles (eq. (30)).
pub fn loop_count(
    k: &ExactController,
    g0: &Rational,
    true_delay: f64,
) -> Result<LoopCount, ExactError> {
    let radius = tail_radius(k, g0)?;
    let path = contour(radius, k.delay.max(true_delay));
    let parts = Parts::new(k, g0);
    // [1 + Π + e^(−sT)R_d, that + G0·e^(−sτ)·M̃, 1 + G0·e^(−sτ)·K].
    let counted = |s: Complex64| {
        let open = parts.loop_denominator(s);
        let forward = parts.plant_forward(s, true_delay);
        [open, open + forward, 1.0 + forward / open]
    };
    let [open, closed, nyquist] = winding(&counted, &path);
    let p = rounded(open, "the count of K's unstable poles")?;
    let n = rounded(nyquist, "the encirclements of −1")?;
    let z = rounded(closed, "the count of closed-loop poles")?;
    Ok(LoopCount {
        open_loop_rhp_poles: p,
        encirclements: n,
        closed_loop_rhp_poles: z,
        radius,
    })
}

/// Points per decade of the gain-crossover scan.
pub const CROSSING_POINTS_PER_DECADE: usize = 2000;

/// The scan's frequency range, rad/s: below it |L| is dominated by the
/// integrator (≫ 1), above it by G0's roll-off (≪ 1).
pub const CROSSING_RANGE: (f64, f64) = (1e-4, 1e4);

/// Bisection steps on each bracketed crossing (2⁻⁶⁰ of a grid cell).
pub const CROSSING_BISECTIONS: usize = 60;

/// The delay errors the loop `G0·e^(−s(T+δ))·K` tolerates (eq. (32)): at a
/// crossover ω_c of the nominal loop the extra phase `ω_c·δ` reaches −1 at
/// `δ = ((arg L(jω_c) − π) mod 2π)/ω_c` (and that minus `2π/ω_c`); the
/// smallest positive and the largest negative over all crossovers.
pub fn delay_range(k: &ExactController, g0: &Rational) -> DelayRange {
    let parts = Parts::new(k, g0);
    let l = |w: f64| parts.loop_gain(Complex64::new(0.0, w), k.delay);
    let (lo, hi) = CROSSING_RANGE;
    let decades = (hi / lo).log10();
    let count = (decades * CROSSING_POINTS_PER_DECADE as f64) as usize;
    let omega = |i: usize| lo * 10f64.powf(decades * i as f64 / count as f64);
    let excess = |w: f64| l(w).norm().ln();
    let mut crossings = Vec::new();
    let (mut w0, mut f0) = (omega(0), excess(omega(0)));
    for i in 1..=count {
        let w1 = omega(i);
        let f1 = excess(w1);
        if (f0 > 0.0) != (f1 > 0.0) {
            let (mut a, mut b, fa) = (w0, w1, f0);
            for _ in 0..CROSSING_BISECTIONS {
                let m = (a * b).sqrt();
                if (excess(m) > 0.0) == (fa > 0.0) {
                    a = m;
                } else {
                    b = m;
                }
            }
            crossings.push((a * b).sqrt());
        }
        (w0, f0) = (w1, f1);
    }
    let tau = std::f64::consts::TAU;
    let mut up = f64::INFINITY;
    let mut down = f64::INFINITY;
    for &w in &crossings {
        let lag = (l(w).arg() - std::f64::consts::PI).rem_euclid(tau);
        up = up.min(lag / w);
        down = down.min((tau - lag) / w);
    }
    DelayRange {
        margin_up: up,
        margin_down: down,
        crossings,
    }
}
