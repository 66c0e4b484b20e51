//! Ms, the gain margin and the phase margin of the real loop with the true delay.
//!
//! # Conventions and units
//!
//! The loop is the real one, as the exact Nyquist test sees it
//! ([`DelayLoop::split`]): `1 + L = A + B` with B the terms through the real
//! process, and the loop seen through the plant `L = B/A`. For a plain loop
//! `L = P·e^(−jωT1)·C0`; for `smith`, `L = P·e^(−jωT1)·K` with the whole
//! controller `K = C0/(1 + C0·G0·(1 − e^(−jωT2)))` (the predictor with the
//! design's model delay T2). The sensitivity is `S = A/(A + B) = 1/(1 + L)`.
//! The margins follow python-control's `stability_margins` (margins.py):
//!
//! - **Ms** = sup over ω > 0 of |S(jω)| (a factor), with the frequency where it
//!   is reached: the grid maximum refined by golden section
//!   ([`sup_over_omega`]). Beyond the grid's end the bound g of |L| is below
//!   [`MARGIN_GAIN_FLOOR`], so there `|S| ≤ (1 + g)/(1 − g) ≈ 1.02`: an Ms
//!   below that may be missed by at most this much.
//! - **Gain margin**: at each phase crossing ω_pc (L on the negative real
//!   axis), `GMᵢ = 1/|L(jω_pc)|`, a factor on the process gain (`gain_margin`;
//!   `gain_margin_db = 20·log10 GMᵢ`). A GM below 1 says that *reducing* the
//!   gain by that factor destabilises (a conditionally stable loop). With
//!   several crossings the worst one is reported: the one nearest to 0 dB
//!   (smallest |log GMᵢ|), as python-control does. Phase crossings are searched
//!   up to [`Margins::phase_crossings_searched_to`], beyond which |L| <
//!   [`MARGIN_GAIN_FLOOR`] (so any crossing there has GM > 100, 40 dB); none
//!   found gives `None` (an infinite margin: `null` in JSON).
//! - **Phase margin**: at each gain crossing ω_gc (|L| = 1),
//!   `PMᵢ = 180° + arg L(jω_gc)`, wrapped into [−180°, 180°), in degrees. With
//!   several crossings the worst one is reported: the smallest |PMᵢ|. No gain
//!   crossing gives `None`.
//! - A loop that is not closed-loop stable (the exact Nyquist test,
//!   [`nyquist`]) has no margins: every value is `None`, `null` in JSON.
//!
//! Frequencies are in rad/s.

use serde::Serialize;

use crate::analysis::certificate::sup_over_omega;
use crate::analysis::delay_nyquist::{
    DelayLoop, GainCrossing, NyquistError, NyquistReport, bisect, gain_crossings, nyquist,
};
use num_complex::Complex64;

/// The phase-crossing search (and the Ms grid) ends where the bound of |L|
/// falls below this: crossings beyond have a gain margin above 1/0.01 = 100
/// (40 dB), far beyond any margin that matters in design, and |S| there is
/// within 1/(1 − 0.01) − 1 ≈ 1 % (2 % for smith) of 1.
pub const MARGIN_GAIN_FLOOR: f64 = 0.01;

/// Only sign changes of arg(−L) between two grid points whose phases are both
/// within this of the negative real axis count as a phase crossing, rad: a
/// sign change near ±π is L passing the *positive* real axis. The grid
/// resolves the phase far finer (delay steps of 0.05 rad, see
/// [`crate::analysis::delay_nyquist::DELAY_PHASE_STEP`]).
pub const PHASE_CROSSING_WINDOW: f64 = std::f64::consts::FRAC_PI_2;

/// A phase crossing: L on the negative real axis.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct PhaseCrossing {
    /// ω_pc, rad/s.
    pub omega: f64,
    /// 1/|L(jω_pc)| (a factor).
    pub gain_margin: f64,
}

/// The margins of a loop (see the module docs for the conventions).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Margins {
    /// sup |S(jω)| (`None`: unstable).
    pub ms: Option<f64>,
    /// Where it is reached, rad/s.
    pub ms_omega: Option<f64>,
    /// The worst gain margin, a factor (`None`: unstable, or no phase crossing).
    pub gain_margin: Option<f64>,
    /// The same in dB, `20·log10(gain_margin)`.
    pub gain_margin_db: Option<f64>,
    /// Its phase crossover frequency, rad/s.
    pub gain_margin_omega: Option<f64>,
    /// The worst phase margin, degrees (`None`: unstable, or no gain crossing).
    pub phase_margin: Option<f64>,
    /// Its gain crossover frequency, rad/s.
    pub phase_margin_omega: Option<f64>,
    /// Every phase crossing found (empty when unstable).
    pub phase_crossings: Vec<PhaseCrossing>,
    /// The phase-crossing search covered (0, this], rad/s; beyond, |L| < [`MARGIN_GAIN_FLOOR`].
    pub phase_crossings_searched_to: f64,
}

impl Margins {
    /// The margins of a loop that is not closed-loop stable: none.
    pub(crate) fn unstable(searched_to: f64) -> Margins {
        Margins {
            ms: None,
            ms_omega: None,
            gain_margin: None,
            gain_margin_db: None,
            gain_margin_omega: None,
            phase_margin: None,
            phase_margin_omega: None,
            phase_crossings: Vec::new(),
            phase_crossings_searched_to: searched_to,
        }
    }
}

/// The phase margin of a gain crossing in degrees, wrapped into [−180°, 180°):
/// [`GainCrossing::phase_margin`] is the same angle in [0, 2π).
pub fn phase_margin_deg(c: &GainCrossing) -> f64 {
    let pm = c.phase_margin.to_degrees();
    if pm >= 180.0 { pm - 360.0 } else { pm }
}

/// The loop seen through the plant, `L = B/A`, at ω.
pub fn loop_gain(l: &DelayLoop, omega: f64) -> Complex64 {
    let (a, b) = l.split(Complex64::new(0.0, omega));
    b / a
}

/// The sensitivity `S = A/(A + B)` of the real loop at ω.
pub fn sensitivity(l: &DelayLoop, omega: f64) -> Complex64 {
    let (a, b) = l.split(Complex64::new(0.0, omega));
    a / (a + b)
}

/// The grid of the margins: the Nyquist test's base grid (log part, the
/// linear part that resolves the delays, the resonances) carried on to where
/// the bound of |L| is below [`MARGIN_GAIN_FLOOR`], or to where the grid
/// would exceed [`crate::analysis::delay_nyquist::MAX_NYQUIST_GRID_POINTS`]
/// (never below the Nyquist test's own end). Returns the grid and its end.
pub fn margin_grid(l: &DelayLoop) -> Result<(Vec<f64>, f64), NyquistError> {
    l.check()?;
    let w_tail = l.frequency_below(crate::analysis::delay_nyquist::TAIL_LOOP_GAIN)?;
    let w_floor = match l.frequency_below(MARGIN_GAIN_FLOOR) {
        Ok(w) => w,
        Err(NyquistError::NoRollOff) => crate::analysis::delay_nyquist::OMEGA_CEILING,
        Err(e) => return Err(e),
    };
    let w_end = w_floor.min(l.grid_frequency_limit()).max(w_tail);
    Ok((l.base_grid(w_end)?, w_end))
}

/// The phase crossings of `L` on `grid`, each bisected to
/// [`CROSSING_REL_TOL`](crate::analysis::delay_nyquist::CROSSING_REL_TOL)
/// on the sign of arg(−L).
pub fn phase_crossings(l: &DelayLoop, grid: &[f64]) -> Vec<PhaseCrossing> {
    phase_crossings_of(|w| loop_gain(l, w), grid)
}

/// [`phase_crossings`] of any loop gain `L(jω)` (the exact design's loop too).
pub(crate) fn phase_crossings_of(
    loop_gain: impl Fn(f64) -> Complex64,
    grid: &[f64],
) -> Vec<PhaseCrossing> {
    let h = |w: f64| (-loop_gain(w)).arg();
    let mut out = Vec::new();
    let Some(&first) = grid.first() else {
        return out;
    };
    let mut prev = (first, h(first));
    for &w in &grid[1..] {
        let hw = h(w);
        let near = |x: f64| x.is_finite() && x.abs() < PHASE_CROSSING_WINDOW;
        if near(prev.1) && near(hw) && (prev.1 > 0.0) != (hw > 0.0) {
            let wc = bisect(&h, prev.0, w);
            out.push(PhaseCrossing {
                omega: wc,
                gain_margin: 1.0 / loop_gain(wc).norm(),
            });
        }
        prev = (w, hw);
    }
    out
}

/// The margins of a loop given its Nyquist test and its gain crossings (as
/// [`crate::analysis::analyze`] has them); every value `None` when unstable.
pub fn margins_of(
    l: &DelayLoop,
    report: &NyquistReport,
    crossings: &[GainCrossing],
) -> Result<Margins, NyquistError> {
    let (grid, w_end) = margin_grid(l)?;
    if !report.stable {
        return Ok(Margins::unstable(w_end));
    }
    Ok(stable_margins(
        |w| sensitivity(l, w).norm(),
        |w| loop_gain(l, w),
        &grid,
        &grid,
        w_end,
        crossings,
    ))
}

/// The margins of a closed-loop stable loop given |S(jω)| and L(jω): Ms on
/// `grid`, the worst gain margin of the phase crossings on `searched` (which
/// covers (0, `searched_to`]), the worst phase margin of `crossings`.
pub(crate) fn stable_margins(
    sensitivity_norm: impl Fn(f64) -> f64,
    loop_gain: impl Fn(f64) -> Complex64,
    grid: &[f64],
    searched: &[f64],
    searched_to: f64,
    crossings: &[GainCrossing],
) -> Margins {
    let (ms, ms_omega) = sup_over_omega(&sensitivity_norm, grid);
    let pcs = phase_crossings_of(loop_gain, searched);
    let worst_gm = pcs.iter().min_by(|a, b| {
        a.gain_margin
            .ln()
            .abs()
            .total_cmp(&b.gain_margin.ln().abs())
    });
    let worst_pm = crossings.iter().min_by(|a, b| {
        phase_margin_deg(a)
            .abs()
            .total_cmp(&phase_margin_deg(b).abs())
    });
    Margins {
        ms: Some(ms),
        ms_omega: Some(ms_omega),
        gain_margin: worst_gm.map(|c| c.gain_margin),
        gain_margin_db: worst_gm.map(|c| 20.0 * c.gain_margin.log10()),
        gain_margin_omega: worst_gm.map(|c| c.omega),
        phase_margin: worst_pm.map(phase_margin_deg),
        phase_margin_omega: worst_pm.map(|c| c.omega),
        phase_crossings: pcs,
        phase_crossings_searched_to: searched_to,
    }
}

/// The margins of a loop: its exact Nyquist test, its gain crossings, then
/// [`margins_of`].
pub fn margins(l: &DelayLoop) -> Result<Margins, NyquistError> {
    let report = nyquist(l)?;
    let crossings = gain_crossings(l)?;
    margins_of(l, &report, &crossings)
}
