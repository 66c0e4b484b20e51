//! The checks of a design's plant and noise model that depend on the
//! scenario, with what to change when they fail.
//!
//! - **The noise model C** ([`noise_numerator`]): C/A is the real process's
//!   disturbance model everywhere (the synthesis, the analysis, the plant
//!   process). Without `[noise]`, C = A (C/A = 1: white measurement noise).
//!   C's roots become closed-loop poles of the optimal loop, so C must be
//!   strictly stable; the default therefore keeps the plant's own poles in
//!   the closed loop (a slow or lightly damped plant stays slow or ringing
//!   under load) and is refused for a plant with a pole in Re s ≥ 0, with a
//!   proposal ([`proposed_noise`]).
//! - **Smith around an unstable plant**: the predictor's internal model
//!   G0·u runs open loop, so a pole in the open right half-plane makes it
//!   diverge whatever the controller: refused, naming the scenarios that can.

use num_complex::Complex64;

use crate::design::{Problem, Scenario};
use crate::model::poly::Poly;

/// A root whose real part is within this much of 0 (relative to its size,
/// and absolutely for the origin) is on the imaginary axis: the roots of
/// `s` or `s² + 1` come out of the root finder within rounding of it.
pub const AXIS_TOL: f64 = 1e-9;

/// Where a proposed C puts a root of A that lies on the imaginary axis:
/// at `Re s = −1/T` (T the plant's delay), since a delay T limits the
/// loop's bandwidth to about 1/T, so a closed-loop pole there is about as
/// fast as the loop can be; without a delay, at `Re s = −1 rad/s`
/// ([`NO_DELAY_AXIS_SHIFT`]).
pub fn axis_shift(problem: &Problem) -> f64 {
    let t = problem.plant.delay;
    if t > 0.0 {
        1.0 / t
    } else {
        NO_DELAY_AXIS_SHIFT
    }
}

/// [`axis_shift`] of a delay-free plant, rad/s (rescale to the loop's bandwidth).
pub const NO_DELAY_AXIS_SHIFT: f64 = 1.0;

/// Re s ≥ 0 (to [`AXIS_TOL`]).
fn not_stable(r: &Complex64) -> bool {
    r.re >= -AXIS_TOL * r.norm().max(1.0)
}

/// Re s > 0 beyond [`AXIS_TOL`]: in the open right half-plane.
fn in_rhp(r: &Complex64) -> bool {
    r.re > AXIS_TOL * r.norm().max(1.0)
}

/// The C a design's `[noise]` stands for (over the plant's A): as given, or A.
pub fn user_noise(problem: &Problem) -> Poly {
    problem
        .noise
        .clone()
        .unwrap_or_else(|| problem.plant.den.clone())
}

/// The noise numerator the synthesis uses, over its model's denominator:
/// C for neglect and smith (over A), C·P(s) for pade (over A·P), so that
/// C/A is the same transfer function in every scenario and in the plant
/// process.
pub fn noise_numerator(problem: &Problem) -> Poly {
    let c = user_noise(problem);
    match problem.scenario {
        Scenario::Pade { order, .. } => {
            &c * &crate::model::pade::pade_denominator(order, problem.plant.delay)
        }
        _ => c,
    }
}

/// A strictly stable C close to `c`: roots in the open right half-plane
/// mirrored into the left (`r → −r̄`, which keeps |C(jω)|, so C/A keeps the
/// default's flat spectrum), roots on the axis moved to `Re s = −shift`;
/// the leading coefficient kept. Descending coefficients, as a design file
/// writes them.
pub fn proposed_noise(c: &Poly, shift: f64) -> Vec<f64> {
    let roots: Vec<Complex64> = c
        .roots()
        .into_iter()
        .map(|r| {
            if in_rhp(&r) {
                -r.conj()
            } else if not_stable(&r) {
                Complex64::new(-shift, r.im)
            } else {
                r
            }
        })
        .collect();
    Poly::from_roots(&roots)
        .scale(c.leading())
        .to_desc()
        .into_iter()
        .map(tidy)
        .collect()
}

/// A coefficient rounded to 12 significant digits (so 0.1 prints as 0.1).
fn tidy(x: f64) -> f64 {
    /// Digits kept.
    const DIGITS: i32 = 12;
    if x == 0.0 || !x.is_finite() {
        return x;
    }
    let e = DIGITS - 1 - x.abs().log10().floor() as i32;
    let k = 10f64.powi(e);
    (x * k).round() / k
}

/// What the noise model is called where its degree is checked.
pub const NOISE_OVER_A: &str = "the noise model C/A of `[noise] num` over the plant's A (the same in every scenario; pade carries it as C·P over A·P)";

/// C/A must be proper: deg C ≤ deg A (plant-sim realises C/A).
pub fn improper_noise(problem: &Problem) -> Option<(usize, usize)> {
    let c = problem.noise.as_ref()?;
    let (m, n) = (c.degree(), problem.plant.den.degree());
    (m > n).then_some((m, n))
}

/// The first root of `c` with Re s ≥ 0, if any.
pub fn unstable_root(c: &Poly) -> Option<Complex64> {
    c.roots().into_iter().find(not_stable)
}

/// The first pole of the plant in the open right half-plane, if any.
pub fn rhp_plant_pole(problem: &Problem) -> Option<Complex64> {
    problem.plant.den.roots().into_iter().find(in_rhp)
}

/// A list of coefficients as a design file writes it.
pub fn toml_list(c: &[f64]) -> String {
    let items: Vec<String> = c.iter().map(|x| format!("{x:?}")).collect();
    format!("[{}]", items.join(", "))
}
