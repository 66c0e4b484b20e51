//! The cost a design really achieves: the synthesis' functional evaluated
//! for the deployed controller on the real plant, delay exact.
//!
//! # The functional
//!
//! The synthesis minimises ([`crate::synthesis`], the note on the
//! algorithm) the sup over ω of
//!
//! ```text
//! X(ω) = |Wq(jω)·S(jω)·N(jω)|² + |Wr(jω)·M(jω)·N(jω)|²,   N = C/A,
//! ```
//!
//! with `Wq = Bq/Aq` on S, `Wr = Br/Ar` on M and the noise model `N = C/A`
//! exactly as the synthesis used it: `syn.c/syn.g0.den` (C/A of the
//! process; C·P over A·P for pade, the same function; without `[noise]`
//! C = A, N = 1, and `X = |Wq·S|² + |Wr·M|²`). λ is `sqrt(sup X)` on the
//! synthesis *model*. The **true cost** is
//!
//! ```text
//! true_cost = sup_ω sqrt(X(ω))   with S, M of the real loop,
//! ```
//!
//! S and M being those of [`crate::analysis::response::loop_at`]: the
//! deployed continuous controller (C0 for neglect and pade; the Smith
//! predictor `C0/(1 + C0·G0·(1 − e^(−jωT2)))` with the design's model delay
//! T2) on the true process `B/A·e^(−jωT1)`. It is `None` when that loop is
//! unstable (the exact Nyquist test, [`crate::analysis::delay_nyquist`]):
//! a cost of an unstable loop means nothing.
//!
//! It is bounded below by the exact dead-time optimum for the same
//! weights. λ is the optimum of a different plant and no bound in general;
//! but an equalised design's X tends to λ² as ω → ∞ on the model and the
//! plant alike (S → 1 on both), so its true cost is at least λ. A design
//! without delay (T1 = 0) gets λ back: its X is flat at λ².
//!
//! # How the supremum is found
//!
//! - **Range.** From [`LOW_DECADES`] decades below the slowest time scale
//!   of the data (the smallest nonzero root magnitude of the plant, the
//!   controller, the model, the weights and the noise, and 1/T for the
//!   longest delay T of the loop) to [`HIGH_DECADES`] decades above the
//!   fastest. X is an even smooth function of ω (real coefficients, and
//!   `e^(−jωT)` is real-analytic in s), so at both ends it is within about
//!   `10^(−2·decades)` = 1e-8 relative of its limits.
//! - **The limit ω → ∞** is included exactly: the loop gain is strictly
//!   proper, so S → 1 and M → C0(∞) (the predictor's correction
//!   `C0·G0` → 0 too), and `X → lim |Wq·N|² + lim |Wr·C0·N|²`, a ratio of
//!   leading coefficients (for the improper `Wr = k·s` and a strictly
//!   proper C0, `|Wr·M|` tends to a nonzero constant). If it is the
//!   largest value, `omega` is `f64::INFINITY`. The limit ω → 0 comes from
//!   the grid's first point by one Richardson step in ω² (X is even in ω);
//!   a supremum there is reported at `omega = 0`, and a divergence there
//!   (X growing like a power of 1/ω) as an infinite value.
//! - **Grid.** Log spaced, [`POINTS_PER_DECADE`] a decade, and where the
//!   delay makes X ripple, also at most `Δφ/T` apart in ω: the ripple's
//!   relative amplitude is bounded by `r(ω) = |R(jω)|·Σ|cₖ|` (the loop's
//!   rational part times its delay terms, [`DelayLoop`]), and a sample
//!   spacing of Δφ in phase misses a cosine ripple's peak by at most
//!   `r·Δφ²/8`. Δφ = `min(MAX_PHASE_STEP, sqrt(8·GRID_MARGIN/r))` keeps
//!   that below [`GRID_MARGIN`]; once `2·r ≤ GRID_MARGIN` the ripple cannot
//!   hide a peak above the margin and the log spacing alone is used.
//! - **Refinement.** Every local maximum of the grid within
//!   [`GRID_MARGIN`] (relative) of the largest, at most
//!   [`MAX_REFINED_PEAKS`] of them by value, is refined by golden-section
//!   search on its two neighbouring intervals ([`REFINE_ITERATIONS`]).

use serde::{Serialize, Serializer};

use crate::analysis::delay_nyquist::{DelayLoop, NyquistError, nyquist};
use crate::analysis::response::loop_at;
use crate::design::Scenario;
use crate::model::poly::Poly;
use crate::numeric::optimize::golden_max_log;
use crate::synthesis::Synthesis;

/// Decades of the grid below the slowest time scale of the data: X is even
/// in ω, so it has reached its ω → 0 limit to about (10^−4)² = 1e-8
/// relative there (the synthesis' equalizing check grid starts as low).
pub const LOW_DECADES: f64 = 4.0;
/// sqrt(X) rising by more than this (relative) from 2·lo down to lo, the
/// grid's first frequency, diverges as ω → 0: a finite limit varies there by
/// about 1e-8 (`c·ω²`, [`LOW_DECADES`] below the slowest time scale), a
/// divergence like 1/ω^p by 2^p − 1 ≥ 1 for p ≥ 1 (the classic Smith
/// predictor on an integrating plant, against the integrating disturbance
/// its noise model C/A carries, gives p = 1).
pub const LOW_FREQUENCY_GROWTH: f64 = 1e-3;
/// Decades of the grid above the fastest time scale: X is within about
/// 1e-8 relative of its ω → ∞ limit there, and the ripple is
/// `r ≈ (10^−4)^(relative degree)`.
pub const HIGH_DECADES: f64 = 4.0;
/// Log density of the grid, points per decade: resolves a resonance of
/// damping ζ ≥ 1e-2 with several points in its half-power width (2ζ
/// relative); the refinement does the rest.
pub const POINTS_PER_DECADE: f64 = 200.0;
/// Relative amount by which a grid sample may underestimate a nearby peak:
/// sets the phase spacing where the delay ripples X, and which grid maxima
/// are refined (every one within it of the largest).
pub const GRID_MARGIN: f64 = 1e-3;
/// The coarsest phase step of the fastest delay term between grid points
/// where the ripple is large, rad: 0.05 as the exact Nyquist test's
/// `DELAY_PHASE_STEP`, 125 points a turn.
pub const MAX_PHASE_STEP: f64 = 0.05;
/// The most grid maxima refined: a flat X (an equalised design without
/// delay) makes every sample a maximum within the margin, and any of them
/// gives the value.
pub const MAX_REFINED_PEAKS: usize = 16;
/// Golden-section steps per refinement: the bracket of two grid intervals
/// (≤ 2.3 % at 200 a decade) shrinks by 0.618^40 ≈ 4e-9, where a smooth
/// peak's value is exact to (4e-9·2.3e-2)² ≈ 1e-20 relative.
pub const REFINE_ITERATIONS: usize = 40;
/// The most grid points one evaluation may use (time: a point costs about
/// 0.2 µs, so 0.2 s at the limit; the paper's designs use about 3000).
pub const MAX_GRID_POINTS: usize = 1 << 20;

/// The supremum of `sqrt(X(ω))` on the real loop and where it is.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct TrueCost {
    /// sup_ω sqrt(X(ω)), the same units as λ; `f64::INFINITY` (`null` in
    /// JSON, with `omega` 0) when X diverges as ω → 0: the real loop does
    /// not reject what the weights and the noise model ask at steady state.
    #[serde(serialize_with = "finite_or_null")]
    pub value: f64,
    /// Where the supremum is, rad/s: `0` for the limit ω → 0,
    /// `f64::INFINITY` for the limit ω → ∞ (`null` in JSON).
    #[serde(serialize_with = "finite_or_null")]
    pub omega: f64,
}

/// A non-finite number (the limit ω → ∞, an infinite cost) as JSON `null`.
fn finite_or_null<S: Serializer>(x: &f64, s: S) -> Result<S::Ok, S::Error> {
    if x.is_finite() {
        s.serialize_f64(*x)
    } else {
        s.serialize_none()
    }
}

/// Why the true cost could not be computed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TrueCostError {
    /// The exact stability test failed.
    #[error(transparent)]
    Nyquist(#[from] NyquistError),
    /// The delay is too long for the grid to resolve its ripple.
    #[error(
        "the true-cost grid for a delay of {delay:?} s needs more than {max} points (MAX_GRID_POINTS) to resolve the ripple up to ω = {omega:.4} rad/s: shorten the delay or roll the controller off faster"
    )]
    GridTooLarge {
        /// The longest delay of the loop, s.
        delay: f64,
        /// How far the grid got, rad/s.
        omega: f64,
        /// [`MAX_GRID_POINTS`].
        max: usize,
    },
}

impl TrueCostError {
    /// True for the design's fault (a delay beyond the grid's limit), not a numerical failure.
    pub fn is_invalid_input(&self) -> bool {
        match self {
            TrueCostError::Nyquist(n) => n.is_invalid_input(),
            TrueCostError::GridTooLarge { .. } => true,
        }
    }
}

/// sqrt(X(ω)) of the real loop at one frequency (see the module docs).
pub fn cost_at(syn: &Synthesis, omega: f64) -> f64 {
    let w = &syn.problem.weights;
    let l = loop_at(syn, omega);
    let n = syn.c.eval_jw(omega) / syn.g0.den.eval_jw(omega);
    let wq = w.s_num.eval_jw(omega) / w.s_den.eval_jw(omega);
    let wr = w.m_num.eval_jw(omega) / w.m_den.eval_jw(omega);
    ((wq * l.s * n).norm_sqr() + (wr * l.m * n).norm_sqr()).sqrt()
}

/// `lim |Π numᵢ(jω)/Π denⱼ(jω)|` as ω → ∞: a ratio of leading coefficients,
/// 0 or ∞ by the degrees.
fn limit_abs(num: &[&Poly], den: &[&Poly]) -> f64 {
    let deg = |ps: &[&Poly]| ps.iter().map(|p| p.degree()).sum::<usize>();
    let lead = |ps: &[&Poly]| ps.iter().map(|p| p.leading()).product::<f64>();
    match deg(num).cmp(&deg(den)) {
        std::cmp::Ordering::Greater => f64::INFINITY,
        std::cmp::Ordering::Less => 0.0,
        std::cmp::Ordering::Equal => (lead(num) / lead(den)).abs(),
    }
}

/// sqrt(X) in the limit ω → ∞: S → 1, M → C0 (see the module docs).
pub fn high_frequency_limit(syn: &Synthesis) -> f64 {
    let w = &syn.problem.weights;
    let (c, a) = (&syn.c, &syn.g0.den);
    let (k_num, k_den) = (&syn.controller.num, &syn.controller.den);
    let s_term = limit_abs(&[&w.s_num, c], &[&w.s_den, a]);
    let m_term = limit_abs(&[&w.m_num, k_num, c], &[&w.m_den, k_den, a]);
    (s_term * s_term + m_term * m_term).sqrt()
}

/// sqrt(X) in the limit ω → 0 from the grid's first frequency `lo`. A
/// finite limit: sqrt(X) is even and smooth in ω there, `f0 + c·ω² + O(ω⁴)`,
/// so one Richardson step in ω² on `lo` and `2·lo` removes the ω² term (for
/// the smith designs it is 3e-9 relative at `lo`, and going lower instead
/// loses digits in the predictor's `1 − e^(−jωT2)`). An infinite one: sqrt(X)
/// grows like a power of 1/ω (a factor 2^p from `2·lo` to `lo`, see
/// [`LOW_FREQUENCY_GROWTH`]), and the limit is `f64::INFINITY`.
fn low_frequency_limit<F: Fn(f64) -> f64>(f: &F, lo: f64) -> f64 {
    let (at_lo, at_2lo) = (f(lo), f(2.0 * lo));
    if at_lo > at_2lo * (1.0 + LOW_FREQUENCY_GROWTH) {
        f64::INFINITY
    } else {
        (4.0 * at_lo - at_2lo) / 3.0
    }
}

/// The magnitudes of the nonzero roots of every polynomial of the loop and the cost.
fn time_scales(syn: &Synthesis) -> Vec<f64> {
    let p = &syn.problem;
    let w = &p.weights;
    [
        &p.plant.num,
        &p.plant.den,
        &syn.g0.num,
        &syn.g0.den,
        &syn.controller.num,
        &syn.controller.den,
        &syn.c,
        &w.s_num,
        &w.s_den,
        &w.m_num,
        &w.m_den,
    ]
    .into_iter()
    .filter(|q| q.degree() > 0)
    .flat_map(|q| q.roots())
    .map(|r| r.norm())
    .filter(|m| m.is_finite() && *m > 0.0)
    .collect()
}

/// The longest delay of the real loop, s (T1, and T2 for smith).
fn longest_delay(syn: &Synthesis) -> f64 {
    let t1 = syn.problem.plant.loop_delay();
    match syn.problem.scenario {
        Scenario::Smith { model_delay, .. } => t1.max(model_delay),
        _ => t1,
    }
}

/// The grid of the supremum (see the module docs).
pub fn grid(syn: &Synthesis) -> Result<Vec<f64>, TrueCostError> {
    let t_max = longest_delay(syn);
    let mut scales = time_scales(syn);
    if t_max > 0.0 {
        scales.push(1.0 / t_max);
    }
    let slow = scales.iter().copied().fold(f64::INFINITY, f64::min);
    let fast = scales.iter().copied().fold(0.0, f64::max);
    // No root and no delay: X is constant; any unit range shows it.
    let (slow, fast) = if slow.is_finite() {
        (slow, fast)
    } else {
        (1.0, 1.0)
    };
    let lo = slow * 10f64.powf(-LOW_DECADES);
    let hi = fast * 10f64.powf(HIGH_DECADES);
    let log_ratio = 10f64.powf(1.0 / POINTS_PER_DECADE) - 1.0;
    let real = DelayLoop::from_synthesis(syn);
    let delay_weight: f64 = real
        .terms
        .iter()
        .filter(|t| t.delay > 0.0)
        .map(|t| t.coeff.abs())
        .sum();
    let mut out = Vec::new();
    let mut w = lo;
    loop {
        out.push(w);
        if w >= hi {
            break;
        }
        if out.len() >= MAX_GRID_POINTS {
            return Err(TrueCostError::GridTooLarge {
                delay: t_max,
                omega: w,
                max: MAX_GRID_POINTS,
            });
        }
        let mut step = w * log_ratio;
        if t_max > 0.0 {
            let ripple = real.rational.eval_jw(w).norm() * delay_weight;
            if 2.0 * ripple > GRID_MARGIN {
                let phase_step = MAX_PHASE_STEP.min((8.0 * GRID_MARGIN / ripple).sqrt());
                step = step.min(phase_step / t_max);
            }
        }
        w = (w + step).min(hi);
    }
    Ok(out)
}

/// The supremum of sqrt(X(ω)) on the real loop, whether or not the loop is
/// stable (see [`true_cost`] for the meaningful one).
pub fn supremum(syn: &Synthesis) -> Result<TrueCost, TrueCostError> {
    let omegas = grid(syn)?;
    let f = |w: f64| cost_at(syn, w);
    let values: Vec<f64> = omegas.iter().map(|&w| f(w)).collect();
    let last = values.len() - 1;
    let is_peak = |i: usize| {
        (i == 0 || values[i] >= values[i - 1]) && (i == last || values[i] >= values[i + 1])
    };
    let best_grid = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let mut peaks: Vec<usize> = (0..=last)
        .filter(|&i| is_peak(i) && values[i] >= best_grid * (1.0 - GRID_MARGIN))
        .collect();
    peaks.sort_by(|&i, &j| values[j].total_cmp(&values[i]));
    peaks.truncate(MAX_REFINED_PEAKS);
    let mut best = TrueCost {
        value: f64::NEG_INFINITY,
        omega: f64::NAN,
    };
    for i in peaks {
        let (w, v) = if i == 0 {
            (0.0, low_frequency_limit(&f, omegas[0]))
        } else if i == last {
            (omegas[last], values[last])
        } else {
            let (w, v) = golden_max_log(&f, omegas[i - 1], omegas[i + 1], REFINE_ITERATIONS);
            if v >= values[i] {
                (w, v)
            } else {
                (omegas[i], values[i])
            }
        };
        if v > best.value {
            best = TrueCost { value: v, omega: w };
        }
    }
    let limit = high_frequency_limit(syn);
    // Strict: an infinite ω → 0 limit stays where it is.
    if limit > best.value {
        best = TrueCost {
            value: limit,
            omega: f64::INFINITY,
        };
    }
    Ok(best)
}

/// The true cost of a synthesis: [`supremum`] when the real loop with the
/// true delay is stable (the exact Nyquist test), `None` when it is not.
pub fn true_cost(syn: &Synthesis) -> Result<Option<TrueCost>, TrueCostError> {
    if !nyquist(&DelayLoop::from_synthesis(syn))?.stable {
        return Ok(None);
    }
    supremum(syn).map(Some)
}

/// One design of a weight-gain sweep.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct GainPoint {
    /// The M weight's gain k.
    pub k: f64,
    /// λ of the design (the optimum on its synthesis model).
    pub lambda: f64,
    /// Its true cost; `None` when the real loop is unstable.
    pub true_cost: Option<TrueCost>,
}

/// The designs of one scenario along the gain k.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct GainSeries {
    /// "neglect", "pade" (order 1) or "smith" (model delay = the plant's delay).
    pub scenario: &'static str,
    /// The designs, in the order of the gains given.
    pub points: Vec<GainPoint>,
}

/// Why a weight-gain sweep failed.
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    /// The weight could not be formed at this gain.
    #[error("M weight at k = {k}: {source}")]
    Weight {
        /// The gain.
        k: f64,
        /// Why.
        source: crate::design::m_weight::MWeightError,
    },
    /// A design of the sweep did not synthesise.
    #[error("{scenario} at k = {k}: {source}")]
    Synth {
        /// The scenario.
        scenario: &'static str,
        /// The gain.
        k: f64,
        /// Why.
        source: Box<crate::synthesis::SynthError>,
    },
    /// A true cost could not be computed.
    #[error("{scenario} at k = {k}: {source}")]
    TrueCost {
        /// The scenario.
        scenario: &'static str,
        /// The gain.
        k: f64,
        /// Why.
        source: Box<TrueCostError>,
    },
    /// The exact optimum could not be computed.
    #[error("exact optimum at k = {k}: {source}")]
    Exact {
        /// The gain.
        k: f64,
        /// Why.
        source: Box<crate::exact::ExactError>,
    },
}

/// γ_exact of `base`'s plant, noise and S weight with the M weight `form` at
/// each gain of `ks`: the reference line of the achieved-cost figure, (k, γ_exact).
pub fn exact_gain_sweep(
    base: &crate::design::Problem,
    form: crate::design::m_weight::MWeightForm,
    ks: &[f64],
) -> Result<Vec<(f64, f64)>, SweepError> {
    let delay = base.plant.delay;
    let mut problem = base.clone();
    ks.iter()
        .map(|&k| {
            let m = crate::design::m_weight::MWeight { form, k };
            let (num, den) = m
                .expand(delay)
                .map_err(|source| SweepError::Weight { k, source })?;
            let w = &mut problem.weights;
            (w.m_num, w.m_den, w.m_shorthand) = (num, den, Some(m));
            let g = crate::exact::gamma_exact(&problem.with_loop_delay()).map_err(|source| {
                SweepError::Exact {
                    k,
                    source: Box::new(source),
                }
            })?;
            Ok((k, g.value))
        })
        .collect()
}

/// The three scenarios of the paper for a plant with delay T: the delay
/// neglected, a first-order Padé model, and the Smith predictor with the
/// exact model delay T (a model-delay error is a separate question:
/// `analyze`'s ranges). The delay bounds are T; they only matter to the
/// certificates, which the sweep does not use.
pub fn sweep_scenarios(delay: f64) -> [Scenario; 3] {
    [
        Scenario::Neglect { delay_bound: delay },
        Scenario::Pade {
            order: 1,
            delay_bound: delay,
        },
        Scenario::Smith {
            model_delay: delay,
            delay_bound: delay,
        },
    ]
}

/// λ and the true cost of `base`'s plant, noise and S weight with the M
/// weight `form` at each gain of `ks`, for each of [`sweep_scenarios`]:
/// the seam of the achieved-cost figure (the paper's Figs 5–6 weights are
/// `MWeightForm::Ks` and `MWeightForm::Pade`).
pub fn weight_gain_sweep(
    base: &crate::design::Problem,
    form: crate::design::m_weight::MWeightForm,
    ks: &[f64],
) -> Result<Vec<GainSeries>, SweepError> {
    let delay = base.plant.delay;
    sweep_scenarios(delay)
        .into_iter()
        .map(|scenario| {
            let mut problem = base.clone();
            problem.scenario = scenario;
            let name = problem.scenario_name();
            let points = ks
                .iter()
                .map(|&k| {
                    let m = crate::design::m_weight::MWeight { form, k };
                    let (num, den) = m
                        .expand(delay)
                        .map_err(|source| SweepError::Weight { k, source })?;
                    let w = &mut problem.weights;
                    (w.m_num, w.m_den, w.m_shorthand) = (num, den, Some(m));
                    let syn = crate::synthesis::synthesize(&problem).map_err(|source| {
                        SweepError::Synth {
                            scenario: name,
                            k,
                            source: Box::new(source),
                        }
                    })?;
                    let true_cost = true_cost(&syn).map_err(|source| SweepError::TrueCost {
                        scenario: name,
                        k,
                        source: Box::new(source),
                    })?;
                    Ok(GainPoint {
                        k,
                        lambda: syn.lambda,
                        true_cost,
                    })
                })
                .collect::<Result<Vec<_>, SweepError>>()?;
            Ok(GainSeries {
                scenario: name,
                points,
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The limit ω → ∞ is `null` in JSON (valid JSON, not a string), a finite ω a number.
    #[test]
    fn an_infinite_omega_is_null_in_json() {
        let at_limit = TrueCost {
            value: 2.5,
            omega: f64::INFINITY,
        };
        assert_eq!(
            serde_json::to_string(&at_limit).unwrap(),
            r#"{"value":2.5,"omega":null}"#
        );
        let finite = TrueCost {
            value: 2.5,
            omega: 0.25,
        };
        assert_eq!(
            serde_json::to_string(&finite).unwrap(),
            r#"{"value":2.5,"omega":0.25}"#
        );
    }

    /// The limit of a ratio of polynomials by degrees and leading coefficients.
    #[test]
    fn limits_follow_the_degrees() {
        let s = Poly::from_desc(&[2.0, 0.0]);
        let lag = Poly::from_desc(&[4.0, 1.0]);
        assert_eq!(limit_abs(&[&s], &[&lag]), 0.5);
        assert_eq!(limit_abs(&[&s, &s], &[&lag]), f64::INFINITY);
        assert_eq!(limit_abs(&[&Poly::one()], &[&lag]), 0.0);
    }
}
