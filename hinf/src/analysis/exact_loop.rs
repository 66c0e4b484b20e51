//! The analysis of an exact design ([`ExactSynthesis`]): the loop of the
//! real plant `G0·e^(−sT)` with the exact controller
//! `K = M̃/(1 + Π + e^(−sT)·R_d)`, evaluated from its structure.
//!
//! - **True cost**: the synthesis functional `sup_ω sqrt(|Wq·S·N|² +
//!   |Wr·M·N|²)` (N = C/A) with S, M of that loop: γ_exact for the optimum
//!   (the theory's controller is equalising, X = γ² at every ω).
//! - **Exact Nyquist test** with the true delay ([`loop_count`]), its counts
//!   in the shape of [`NyquistReport`].
//! - **Delay margin and true-delay range** from the gain crossings
//!   ([`delay_range`]): the loop stays stable for true delays in
//!   `[max(0, T − margin_down), T + margin_up]`.
//! - **Margins** (Ms, gain and phase margins) of the real loop, with the
//!   conventions of [`crate::analysis::margins`].
//! - **Certificates**: the delay error `delay_bound` K as multiplicative
//!   uncertainty `e^(−jωδ) − 1`, |δ| ≤ K, of the real loop (delay included):
//!   `sup |T|·ωK < 1` (paper form) and `sup |T|·2 sin(min(ωK, π)/2) < 1`
//!   (tight), the neglect certificate's shapes on the delayed loop's T.
//!
//! - **Step response** ([`analyze_exact_with_step`]): the continuous loop
//!   with Π by [`crate::analysis::exact_step`]; [`analyze_exact`] leaves it
//!   out (`step` is `None`, [`STEP_NOT_SIMULATED`] says where it is).
//!
//! Frequencies are in rad/s, delays in s.

use num_complex::Complex64;
use serde::Serialize;

use crate::analysis::certificate::{
    Bound, Certificate, CertificateError, Certificates, Form, Kind, certificate_grid,
    sup_over_omega,
};
use crate::analysis::delay_nyquist::{DelayRange, GainCrossing, NyquistReport};
use crate::analysis::margins::{MARGIN_GAIN_FLOOR, Margins, stable_margins};
use crate::analysis::metrics::StepMetrics;
use crate::analysis::response::{FrequencyRange, LoopResponse, ResponsePoint};
use crate::analysis::true_cost::TrueCost;
use crate::exact::ExactError;
use crate::exact::nyquist::{delay_range, loop_count};
use crate::synthesis::designed::ExactSynthesis;

/// Why [`analyze_exact`] has no step response (the `step` field is `null`):
/// it takes no `[sim]` settings; [`analyze_exact_with_step`] and
/// `hinf simulate` run it.
pub const STEP_NOT_SIMULATED: &str = "not simulated by this analysis: `hinf simulate FILE` gives the exact loop's continuous step response";

/// Why an exact design's analysis failed.
#[derive(Debug, thiserror::Error)]
pub enum ExactAnalysisError {
    /// The analysis grid for the delay (or the delay bound) is too large.
    #[error("certificate: {0}")]
    Certificate(#[from] CertificateError),
    /// The exact Nyquist test could not be decided.
    #[error("exact test: {0}")]
    Nyquist(#[from] ExactError),
    /// The step response could not be simulated.
    #[error("step response: {0}")]
    Step(#[from] crate::analysis::exact_step::ExactStepError),
}

impl ExactAnalysisError {
    /// True for the design's fault (a delay beyond the grid's limit).
    pub fn is_invalid_input(&self) -> bool {
        match self {
            ExactAnalysisError::Certificate(c) => c.is_invalid_input(),
            ExactAnalysisError::Nyquist(_) => false,
            ExactAnalysisError::Step(e) => e.is_invalid_input(),
        }
    }
}

/// The analysis of an exact design: the fields of [`crate::analysis::Analysis`]
/// that mean the same (same names in JSON), and the exact design's own.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ExactAnalysis {
    /// "exact".
    pub scenario: &'static str,
    /// γ_exact: the least cost of any controller on the real loop, which
    /// this controller attains when there is no transport delay (with one,
    /// γ_exact is of the loop's delay and the controller of the plant's).
    pub gamma_exact: f64,
    /// `[plant] transport_delay`, s (0 without a link).
    pub transport_delay: f64,
    /// The real loop's delay every field is computed with, s: the plant's
    /// delay plus `transport_delay`.
    pub loop_delay: f64,
    /// λ_lo: the part of the cost no controller affects.
    pub lambda_lo: f64,
    /// The delay-error certificates (paper: arc ωK, tight: chord) of the
    /// real loop's T.
    pub certificates: Certificates,
    /// The exact Nyquist test of the real loop with the true delay.
    pub stable_with_true_delay: bool,
    /// Its counts (P: K's right-half-plane poles, N clockwise, Z = P + N).
    pub nyquist: NyquistReport,
    /// The extra plant delay the loop tolerates, s (`None`: unstable;
    /// infinite, `null` in JSON, without a gain crossing).
    pub delay_margin: Option<f64>,
    /// Ms, the gain and the phase margin of the real loop.
    #[serde(flatten)]
    pub margins: Margins,
    /// Every gain crossing of the real loop.
    pub gain_crossings: Vec<GainCrossing>,
    /// The stable interval of the true plant delay with the controller's
    /// model delay (`None` when the loop is unstable).
    pub true_delay_range: Option<DelayRange>,
    /// The controller's model delay T, s (the plant's delay of the design).
    pub model_delay: f64,
    /// The functional on the real plant (`None` when unstable).
    pub true_cost: Option<TrueCost>,
    /// true_cost / γ_exact (1 up to the search's tolerance).
    pub suboptimality: Option<f64>,
    /// κ₁/κ₀: the neutral feedthrough of the controller's delayed feedback
    /// (|·| < 1: its high-frequency poles are at Re s = ln|κ₁/κ₀|/T).
    pub neutral_ratio: f64,
    /// The continuous step response with the design's `[sim]` settings
    /// ([`analyze_exact_with_step`]); `None` from [`analyze_exact`].
    pub step: Option<StepMetrics>,
    /// Why `step` is absent ([`STEP_NOT_SIMULATED`]; empty, and left out of
    /// JSON, when it is there).
    #[serde(skip_serializing_if = "str::is_empty")]
    pub step_unavailable: &'static str,
}

/// The whole loop at ω: K from the structure, the true plant
/// `G0(jω)·e^(−jωT)`, L = P·K, S = 1/(1 + L), T = L·S, M = K·S.
pub fn loop_at(syn: &ExactSynthesis, omega: f64) -> LoopResponse {
    let k = syn.controller.response(omega);
    let jw = Complex64::new(0.0, omega);
    let plant = syn.g0.eval_c(jw) * (-jw * syn.problem.plant.loop_delay()).exp();
    let l = plant * k;
    let s = 1.0 / (1.0 + l);
    LoopResponse {
        omega,
        controller: k,
        plant,
        loop_gain: l,
        s,
        t: l * s,
        m: k * s,
    }
}

/// The frequency response of the exact loop on `range` (the columns of
/// `hinf response`).
pub fn continuous_response(syn: &ExactSynthesis, range: &FrequencyRange) -> Vec<ResponsePoint> {
    range
        .omegas()
        .into_iter()
        .map(|w| {
            let l = loop_at(syn, w);
            ResponsePoint::of(w, l.controller, l.plant)
        })
        .collect()
}

/// sqrt(X(ω)) of the exact loop on the real plant.
pub fn cost_at(syn: &ExactSynthesis, omega: f64) -> f64 {
    let p = &syn.problem;
    let w = &p.weights;
    let l = loop_at(syn, omega);
    let c = p.noise.as_ref().unwrap_or(&p.plant.den);
    let n = c.eval_jw(omega) / p.plant.den.eval_jw(omega);
    let wq = w.s_num.eval_jw(omega) / w.s_den.eval_jw(omega);
    let wr = w.m_num.eval_jw(omega) / w.m_den.eval_jw(omega);
    ((wq * l.s * n).norm_sqr() + (wr * l.m * n).norm_sqr()).sqrt()
}

/// The analysis grid: the certificate grid (log 1e-4…1e6 rad/s and a
/// linear part resolving the longer of the plant delay and the delay
/// bound), with the chord's kink at π/K.
pub fn analysis_grid(syn: &ExactSynthesis) -> Result<Vec<f64>, CertificateError> {
    let k = syn.problem.delay_bound();
    let kink = if k > 0.0 {
        std::f64::consts::PI / k
    } else {
        0.0
    };
    certificate_grid(syn.problem.plant.loop_delay().max(k), &[kink])
}

/// The supremum of sqrt(X) over the grid, refined at its largest maxima
/// (whether or not the loop is stable).
pub fn supremum(syn: &ExactSynthesis, grid: &[f64]) -> TrueCost {
    let (value, omega) = sup_over_omega(&|w: f64| cost_at(syn, w), grid);
    TrueCost { value, omega }
}

/// The delay-error certificates of the real loop on `grid` (see the module docs).
pub fn certificates(syn: &ExactSynthesis, grid: &[f64]) -> Certificates {
    let k = syn.problem.delay_bound();
    let t_mag: Vec<f64> = grid.iter().map(|&w| loop_at(syn, w).t.norm()).collect();
    let one = |form: Form, bound: Bound| {
        let f = |w: f64| loop_at(syn, w).t.norm() * bound.eval(w);
        let vals: Vec<f64> = grid
            .iter()
            .zip(&t_mag)
            .map(|(&w, t)| t * bound.eval(w))
            .collect();
        let (margin, worst_omega) = sup_with_values(&f, grid, &vals);
        Certificate {
            kind: Kind::Exact,
            form,
            holds: margin < 1.0,
            margin,
            worst_omega,
            delay_bound: k,
            // The certified set, true delays in [T − K, T + K], holds the
            // real loop (δ = 0) whatever K.
            covers_true_delay: true,
            k1: None,
            k2: None,
            pade_lines: None,
            bound,
        }
    };
    Certificates {
        paper: one(Form::Paper, Bound::Arc { k }),
        tight: one(Form::Tight, Bound::Chord { k }),
    }
}

/// [`sup_over_omega`] with the grid values already computed.
fn sup_with_values<F: Fn(f64) -> f64>(f: &F, grid: &[f64], vals: &[f64]) -> (f64, f64) {
    // The grid values are reused by evaluating through a lookup first.
    let lookup = |w: f64| match grid.binary_search_by(|g| g.total_cmp(&w)) {
        Ok(i) => vals[i],
        Err(_) => f(w),
    };
    sup_over_omega(&lookup, grid)
}

/// The gain crossings of the loop (|L(jω)| = 1, from [`delay_range`]'s
/// scan), each with its phase margin in [0, 2π) and PM/ω.
fn gain_crossings(syn: &ExactSynthesis, omegas: &[f64]) -> Vec<GainCrossing> {
    omegas
        .iter()
        .map(|&w| {
            let pm = (loop_at(syn, w).loop_gain.arg() + std::f64::consts::PI)
                .rem_euclid(std::f64::consts::TAU);
            GainCrossing {
                omega: w,
                phase_margin: pm,
                delay_margin: pm / w,
            }
        })
        .collect()
}

/// Ms, the gain and phase margins of the loop (`None` everywhere when unstable).
fn margins(
    syn: &ExactSynthesis,
    grid: &[f64],
    stable: bool,
    crossings: &[GainCrossing],
) -> Margins {
    // Phase crossings are searched where |L| ≥ MARGIN_GAIN_FLOOR on the grid
    // (beyond, any crossing has a gain margin above 100, as in `margins`).
    let last_loud = grid
        .iter()
        .rposition(|&w| loop_at(syn, w).loop_gain.norm() >= MARGIN_GAIN_FLOOR)
        .map_or(0, |i| (i + 1).min(grid.len() - 1));
    let searched = &grid[..=last_loud];
    let searched_to = searched.last().copied().unwrap_or(0.0);
    if !stable {
        return Margins::unstable(searched_to);
    }
    stable_margins(
        |w| loop_at(syn, w).s.norm(),
        |w| loop_at(syn, w).loop_gain,
        grid,
        searched,
        searched_to,
        crossings,
    )
}

/// The exact Nyquist test of the loop with the true delay, as a [`NyquistReport`].
pub fn nyquist(syn: &ExactSynthesis) -> Result<NyquistReport, ExactError> {
    let c = loop_count(&syn.controller, &syn.g0, syn.problem.plant.loop_delay())?;
    // K's poles at s = 0 (Aq's, the integrator of Wq = 1/s) are indented.
    let axis_poles = syn
        .problem
        .weights
        .s_den
        .coeffs()
        .iter()
        .take_while(|c| **c == 0.0)
        .count();
    Ok(NyquistReport {
        stable: c.closed_loop_rhp_poles == 0,
        open_loop_rhp_poles: c.open_loop_rhp_poles.max(0) as usize,
        axis_poles,
        clockwise_encirclements: -c.encirclements,
        unstable_roots: c.closed_loop_rhp_poles,
    })
}

/// The true cost of an exact design: the supremum on [`analysis_grid`] when
/// the loop with the true delay is stable, `None` when it is not.
pub fn true_cost(syn: &ExactSynthesis) -> Result<Option<TrueCost>, ExactAnalysisError> {
    if !nyquist(syn)?.stable {
        return Ok(None);
    }
    Ok(Some(supremum(syn, &analysis_grid(syn)?)))
}

/// Analyse an exact design (see the module docs).
pub fn analyze_exact(syn: &ExactSynthesis) -> Result<ExactAnalysis, ExactAnalysisError> {
    let grid = analysis_grid(syn)?;
    let ny = nyquist(syn)?;
    let range = delay_range(&syn.controller, &syn.g0);
    let crossings = gain_crossings(syn, &range.crossings);
    // The smallest PM/ω, as `analyze` has it (equal to `range.margin_up` up
    // to the rounding of the phase's wrap).
    let margin_up = crossings
        .iter()
        .map(|c| c.delay_margin)
        .fold(f64::INFINITY, f64::min);
    // The range is of the loop's delay: the controller's model delay T
    // less its margin below, up to the loop's delay (T plus any transport
    // delay) plus the margin left above it.
    let t = syn.problem.plant.loop_delay();
    let lo = syn.controller.delay - range.margin_down;
    let true_cost = ny.stable.then(|| supremum(syn, &grid));
    let gamma = if syn.problem.plant.transport_delay > 0.0 {
        crate::exact::gamma_exact(&syn.problem.with_loop_delay())?.value
    } else {
        syn.gamma.value
    };
    Ok(ExactAnalysis {
        scenario: syn.problem.scenario_name(),
        gamma_exact: gamma,
        transport_delay: syn.problem.plant.transport_delay,
        loop_delay: t,
        lambda_lo: syn.gamma.lambda_lo,
        certificates: certificates(syn, &grid),
        stable_with_true_delay: ny.stable,
        nyquist: ny,
        delay_margin: ny.stable.then_some(margin_up),
        margins: margins(syn, &grid, ny.stable, &crossings),
        gain_crossings: crossings,
        true_delay_range: ny.stable.then(|| DelayRange {
            lo: lo.max(0.0),
            hi: t + margin_up,
            lo_at_zero: lo <= 0.0,
            hi_at_scan_end: !margin_up.is_finite(),
            scan_end: t + margin_up,
        }),
        model_delay: syn.controller.delay,
        true_cost,
        suboptimality: true_cost
            .filter(|c| c.value.is_finite())
            .map(|c| c.value / gamma),
        neutral_ratio: syn.controller.neutral_ratio,
        step: None,
        step_unavailable: STEP_NOT_SIMULATED,
    })
}

/// [`analyze_exact`] with the continuous step response of the loop
/// ([`crate::analysis::exact_step::exact_step`]) at the design's `[sim]`
/// settings, as [`crate::analysis::analyze`] has it for the other scenarios.
pub fn analyze_exact_with_step(
    syn: &ExactSynthesis,
    sim: &crate::design::SimSpec,
) -> Result<ExactAnalysis, ExactAnalysisError> {
    let mut a = analyze_exact(syn)?;
    a.step = Some(crate::analysis::exact_step::exact_step(syn, sim)?.metrics);
    a.step_unavailable = "";
    Ok(a)
}

/// The log part of [`analysis_grid`], points a decade: the sweep's grid.
/// The exact optimum's X is flat (to 1e-8 on the paper's designs), so the
/// delay's ripple that the linear part resolves is absent.
pub const SWEEP_POINTS_PER_DECADE: f64 = 200.0;

/// The exact design of `base`'s plant, noise and S weight with the M weight
/// `form` at each gain of `ks`, and its true cost: the `exact` series of the
/// achieved-cost figure (its λ is γ_exact, the optimum on the real plant).
/// The true cost is the supremum on the log grid 1e-4…1e6 rad/s
/// ([`SWEEP_POINTS_PER_DECADE`]); the exact Nyquist test is not repeated at
/// each gain (about a second each): `hinf analyze` runs it on a design.
pub fn exact_gain_series(
    base: &crate::design::Problem,
    form: crate::design::m_weight::MWeightForm,
    ks: &[f64],
) -> Result<crate::analysis::true_cost::GainSeries, crate::analysis::true_cost::SweepError> {
    use crate::analysis::true_cost::{GainPoint, GainSeries, SweepError};
    let delay = base.plant.delay;
    let mut problem = base.clone();
    problem.scenario = crate::design::Scenario::Exact {
        delay_bound: base.delay_bound(),
    };
    let grid = crate::numeric::grid::log_grid(
        crate::analysis::certificate::GRID_OMEGA_MIN,
        crate::analysis::certificate::GRID_OMEGA_MAX,
        SWEEP_POINTS_PER_DECADE,
    );
    let points = ks
        .iter()
        .map(|&k| {
            let m = crate::design::m_weight::MWeight { form, k };
            let (num, den) = m
                .expand(delay)
                .map_err(|source| SweepError::Weight { k, source })?;
            let w = &mut problem.weights;
            (w.m_num, w.m_den, w.m_shorthand) = (num, den, Some(m));
            let syn = crate::synthesis::designed::exact_synthesis(&problem).map_err(|source| {
                SweepError::Exact {
                    k,
                    source: Box::new(source),
                }
            })?;
            Ok(GainPoint {
                k,
                lambda: syn.gamma.value,
                true_cost: Some(supremum(&syn, &grid)),
            })
        })
        .collect::<Result<Vec<_>, SweepError>>()?;
    Ok(GainSeries {
        scenario: "exact",
        points,
    })
}
