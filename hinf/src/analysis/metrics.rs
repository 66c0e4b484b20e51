//! The step metrics of a run: one implementation, one divergence rule and one
//! settling rule for the continuous simulation ([`mod@crate::analysis::simulate`]),
//! the discrete one ([`crate::sim::stepper`]) and the loop across processes
//! (`hinf run`), so the same samples give the same metrics whichever command
//! computes them.
//!
//! # Conventions and units
//!
//! - A run is a list of samples: time `t[i]` (s, non-decreasing), the
//!   reference `r[i]`, the process output `y[i]` and the controller output
//!   `u[i]` (the units of the design's process). The continuous simulation's
//!   samples are its integration grid `t = k·dt`, `k = 0..=round(t_end/dt)`
//!   (both ends). A discrete run — `hinf simulate --discrete`, `hinf run` —
//!   has `steps = round(t_end/ts)` samples, record `k` at `t = k·ts`,
//!   `k = 0..steps−1` (the plant's `y[k]` and the law's answer `u[k]`).
//! - `reference` is the amplitude of the reference step applied at `t = 0`;
//!   overshoot, the settling band and the growth test are relative to it.
//! - The **setpoint window** is the samples before the load step
//!   (`t < load.time`), or the whole run without one. Overshoot, settling and
//!   the growth test are judged there only: the load step's own transient is
//!   neither the reference step's overshoot nor a sign of instability.
//!   IAE, the steady-state error, the peak control and the divergence bound
//!   cover the whole run.
//! - **Diverged** ([`StepMetrics::diverged`]): some sample is non-finite or
//!   has `|y|` above [`divergence_limit`], or the setpoint window's error
//!   grows ([`GROWTH_FACTOR`]). A diverged run has no settling time.
//! - **Settling** ([`StepMetrics::settling_time_2pct`]): the time of the first
//!   sample after the last one outside the band `|y − reference| ≤
//!   SETTLING_BAND·|reference|` in the setpoint window; `None` when the
//!   window's last sample is outside it, when the window is empty, or when
//!   the run diverged.
//! - **Settled** ([`StepMetrics::settled`]): the settling time exists. A run
//!   whose setpoint window ends (its `--steps`, `[sim] t_end`, or the load
//!   step) before y stays in the band has not settled: its overshoot, IAE
//!   and final error describe a truncated response, and the commands flag it.
//! - IAE is the trapezoidal rule over the samples, `Σ ½(|e[i]| + |e[i−1]|)·
//!   (t[i] − t[i−1])` with `e = r − y`: it covers `[t[0], t[n−1]]`.

use serde::{Deserialize, Serialize};

use crate::design::SimSpec;

/// |y| beyond this many times the largest input amplitude,
/// `max(|reference|, |load step|, 1)`, counts as diverged (the continuous
/// simulation stops integrating there).
///
/// Where the value comes from: it is a bound chosen by order of magnitude,
/// not a tuned figure. The output of a stable linear loop stays below its
/// input amplitude times the L1 norm of the closed-loop impulse response,
/// which is of order 1 for the designs this tool produces (the designs in
/// `designs/` overshoot by about 12 % at most); 10³ (60 dB) is far outside any
/// stable response, while an exponentially growing one crosses it within
/// ln(10³) ≈ 7 of its growth time constants, long before f64 overflows. The
/// floor 1 keeps the bound meaningful for a zero or tiny reference.
///
/// Why one value serves both runs: the bound is on the loop's output relative
/// to its inputs, not on the integrator. The discrete plant is the same
/// continuous process sampled exactly (ZOH), so a loop that diverges crosses
/// the bound in both simulations at the same time up to a sample. 10³ was the
/// continuous simulation's value; the discrete stepper's former 10⁶ had no
/// reason of its own and only flagged the same runs ≈7 growth time constants
/// later (its runs are not cut short, so the two values only differ for a run
/// whose |y| ends between 10³ and 10⁶ times its inputs).
pub const DIVERGENCE_FACTOR: f64 = 1e3;

/// The settling band, relative to the reference step: the "2 %" of
/// [`StepMetrics::settling_time_2pct`] (the usual 2 % settling criterion of
/// control textbooks).
pub const SETTLING_BAND: f64 = 0.02;

/// A growing oscillation: the mean |reference − y| over the last
/// 1/[`GROWTH_WINDOWS`] of the setpoint window is larger than this times the
/// mean over the part just before it, and larger by more than the settling band.
///
/// Origin: an engineering margin, not derived. A stable loop's error decays,
/// so the ratio is below 1; 5 % leaves room for a lightly damped oscillation
/// whose samples happen to fall unevenly in the two windows. The extra
/// condition (growth by more than [`SETTLING_BAND`]) keeps measurement noise
/// out: the means of |noise| over two windows of m samples differ by about
/// 0.85·σ/√m (≈ 0.055·σ for 240 samples), far below the band unless the noise
/// is many times the band. The mean, not the peak, is compared for the same
/// reason (the peaks of two noisy windows differ by a good part of σ).
pub const GROWTH_FACTOR: f64 = 1.05;

/// The growth test compares the last two 1/`GROWTH_WINDOWS` parts of the
/// setpoint window (the continuous simulation's original fifths). Origin: a
/// part must hold a good share of the slowest oscillation; with the default
/// 60 s run it is 12 s, a quarter period of the slowest crossover of the
/// paper's designs (0.13 rad/s), and 240 samples at ts = 50 ms.
pub const GROWTH_WINDOWS: usize = 5;

/// The step metrics of a run (see the module docs for the rules).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct StepMetrics {
    /// Overshoot of the reference step in the setpoint window, % of the step
    /// (0 when y never passes the reference, or the reference is 0).
    pub overshoot_pct: f64,
    /// Time after which y stays within 2 % of the reference in the setpoint
    /// window (before any load step), s; `None` when it never settles there
    /// or the run diverged.
    pub settling_time_2pct: Option<f64>,
    /// ∫|r − y| dt over the run (trapezoidal over the samples).
    pub iae: f64,
    /// r − y at the last sample (NaN without samples).
    pub steady_state_error: f64,
    /// max |u| over the run.
    pub peak_control: f64,
    /// Non-finite, beyond [`divergence_limit`] or a growing oscillation.
    pub diverged: bool,
    /// y entered the 2 % band and stayed in it before the setpoint window
    /// ended (`settling_time_2pct` is a time). False for a run too short to
    /// settle (or whose load step comes first), whose metrics then describe
    /// a truncated response — the growth test of `diverged` included, which
    /// can take a transient cut short for growth — and for an unstable loop.
    pub settled: bool,
}

/// A load step at the process input.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LoadStep {
    /// Its amplitude (units of the process input).
    pub amplitude: f64,
    /// When it starts, s.
    pub time: f64,
}

impl LoadStep {
    /// A load step of `amplitude` at `time`; `None` when the amplitude is 0
    /// (no load step: the setpoint window is the whole run).
    pub fn new(amplitude: f64, time: f64) -> Option<Self> {
        (amplitude != 0.0).then_some(LoadStep { amplitude, time })
    }

    /// The load step of a design's `[sim]` section (`load_step`, `load_time`).
    pub fn of(sim: &SimSpec) -> Option<Self> {
        LoadStep::new(sim.load_step, sim.load_time)
    }
}

/// The divergence bound on |y|: [`DIVERGENCE_FACTOR`] times the largest input
/// amplitude, `max(|reference|, |load amplitude|, 1)`.
pub fn divergence_limit(reference: f64, load: Option<LoadStep>) -> f64 {
    let load = load.map_or(0.0, |l| l.amplitude.abs());
    DIVERGENCE_FACTOR * reference.abs().max(load).max(1.0)
}

/// One sample's part of the divergence rule: y or u non-finite, or |y| above
/// `limit` (from [`divergence_limit`]).
pub fn sample_diverged(y: f64, u: f64, limit: f64) -> bool {
    !y.is_finite() || !u.is_finite() || y.abs() > limit
}

/// The step metrics of the samples `(t[i], r[i], y[i], u[i])` of a run with a
/// reference step of `reference` at t = 0 and an optional load step (see the
/// module docs for the conventions and the rules).
///
/// # Panics
///
/// When the four slices differ in length.
pub fn step_metrics(
    t: &[f64],
    r: &[f64],
    y: &[f64],
    u: &[f64],
    reference: f64,
    load: Option<LoadStep>,
) -> StepMetrics {
    let n = t.len();
    assert!(
        r.len() == n && y.len() == n && u.len() == n,
        "step_metrics: t, r, y, u have {n}, {}, {}, {} samples",
        r.len(),
        y.len(),
        u.len()
    );
    // The setpoint window: the samples before the load step (t is sorted).
    let window = match load {
        Some(l) => t.partition_point(|&ti| ti < l.time),
        None => n,
    };
    let err = |i: usize| (reference - y[i]).abs();
    let band = SETTLING_BAND * reference.abs();

    let limit = divergence_limit(reference, load);
    let out_of_bounds = (0..n).any(|i| sample_diverged(y[i], u[i], limit));
    let part = window / GROWTH_WINDOWS;
    let growing = part > 0 && {
        let mean = |from: usize| (from..from + part).map(err).sum::<f64>() / part as f64;
        let late = mean(window - part);
        let before = mean(window - 2 * part);
        late > GROWTH_FACTOR * before && late - before > band
    };
    let diverged = out_of_bounds || growing;

    let overshoot_pct = if reference != 0.0 {
        (0..window)
            .map(|i| (y[i] - reference) * reference.signum() / reference.abs() * 100.0)
            .fold(0.0, f64::max)
    } else {
        0.0
    };
    let settling_time_2pct = if diverged || window == 0 {
        None
    } else {
        match (0..window).rev().find(|&i| err(i) > band) {
            None => Some(t[0]),
            Some(i) if i + 1 < window => Some(t[i + 1]),
            Some(_) => None,
        }
    };
    let iae = (1..n)
        .map(|i| 0.5 * ((r[i] - y[i]).abs() + (r[i - 1] - y[i - 1]).abs()) * (t[i] - t[i - 1]))
        .sum();
    StepMetrics {
        overshoot_pct,
        settling_time_2pct,
        iae,
        steady_state_error: n.checked_sub(1).map_or(f64::NAN, |l| r[l] - y[l]),
        peak_control: u.iter().map(|v| v.abs()).fold(0.0, f64::max),
        diverged,
        settled: settling_time_2pct.is_some(),
    }
}
