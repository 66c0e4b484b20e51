//! Q31 quantisation and the quantisation report.
//!
//! The law is realised once, in full-scale units (controller-core's Q31
//! convention: a signal of `1.0` is full scale): the controller maps
//! `e/input_full_scale` to `u/output_full_scale`, the Smith model maps
//! `u/output_full_scale` to `ŷ/input_full_scale`. The same scaled sections
//! serve both number formats: the float cascade is those sections with
//! the full-scale ratio as its gain, the Q31 tables are those sections rounded.
//!
//! - **Full scales**: `output_full_scale = FULL_SCALE_HEADROOM·max(|u_min|, |u_max|)`;
//!   `input_full_scale = FULL_SCALE_HEADROOM·` the largest signal the law
//!   carries in input units in the deployed closed loop (r, y, e, the Smith
//!   model's outputs) for the design's reference and any input disturbance
//!   the actuator can cancel ([`scaling`]: closed-loop ℓ1 norms, finite for
//!   integrating and unstable plants alike, never an open-loop norm).
//! - **Resolution** ([`Resolution`]): before anything is built, the full scales
//!   are checked against what the Q31 law must carry, with the scale factors
//!   controller-core's Q31 runtime computes from them (`f32`, its physical
//!   type). A full scale outside controller-core's
//!   [`Q31_FULL_SCALE_MIN`]`..=`[`Q31_FULL_SCALE_MAX`] overflows those `f32`
//!   units (∓1e50 limits: `output_full_scale / 2^31` is 9.3e40, infinite in
//!   `f32`, so every u would be `0·∞` = NaN); and one LSB, in physical units,
//!   may be at most [`MAX_LSB_FRACTION`] of each range the law must resolve:
//!   the actuator span `u_max − u_min` (for u), the signal range of the
//!   deployed loop (for r and y: the design's reference step, or the load
//!   step through the plant's DC gain) and the loop's steady-state |u| (for
//!   u). The span alone cannot catch absurd limits: the full scales are sized
//!   from the limits, so for limits symmetric about 0 the u LSB is 2^-31 of the
//!   span whatever their size, and it is the signal range that ∓1e10 limits
//!   fail (an input LSB of 9.3 against a reference of 1: r and y quantise to
//!   0, and so does every u). A design in the Q31 format is refused
//!   ([`QuantiseError::FullScale`], [`QuantiseError::Resolution`]); for another
//!   format the set is deployed without Q31 tables and the report says why.
//! - **Q format**: one per set, `Q(31−f).f` with the largest `f` for which
//!   every coefficient keeps one guard bit (`|c|·2^f ≤ 2^30`; a1 ≈ −2 gives
//!   Q2.29) and controller-core's accumulator bound holds.
//! - **Rounding**: to nearest (half away from zero). In a section with the
//!   integrator, `a2 = −(2^f + a1)`: z = 1 stays an exact pole.
//! - **The report** is computed from the rounded integers: the poles, the
//!   largest deviation of the frequency response from the exact discrete law,
//!   the discrete Nyquist test of the quantised loop with the true delay, and
//!   an output-error bound ([`ErrorBound`]).

use controller_core::NumberFormat;
use controller_core::coefficients::{
    Q31_COEFF_ABS_SUM_LIMIT, Q31_FRAC_BITS_RANGE, Q31_FULL_SCALE_MAX, Q31_FULL_SCALE_MIN, Section,
    SectionQ31,
};
use controller_core::kernel::Q31Scale;
use num_complex::Complex64;
use serde::Serialize;

use crate::analysis::metrics::SETTLING_BAND;

use crate::deploy::discretise::{
    Discrete, DiscretiseError, Lagged, LoopCheck, SampledSmith, ZTf, loop_terms, sampled_nyquist,
};
use crate::deploy::scaling::{self, LoopRanges, ScalingError};
use crate::deploy::sections::{self, SectionsError};
use crate::design::Design;

/// Headroom of the full-scale values over the largest expected signal.
pub const FULL_SCALE_HEADROOM: f64 = 2.0;

/// Horizon of the output-error bound, samples (the integrator makes a
/// coefficient error grow with time, so the bound is stated for a horizon).
pub const DEFAULT_HORIZON: usize = 20_000;

/// Frequency grid of the response comparison: log-spaced θ from this fraction
/// of π …
const FREQ_GRID_LOW: f64 = 1e-5;
/// … up to π, with this many points.
const FREQ_GRID_POINTS: usize = 2000;

/// Relative size of `b0 − b1 + b2` below which a section's numerator has its
/// zero at z = −1 (a few f64 roundings of the product of the scaled roots).
const ZERO_AT_MINUS_ONE_TOL: f64 = 1e-12;

/// Points where the exact response is below this fraction of its largest
/// value on the grid (next to an exact zero, e.g. Tustin's z = −1) are left
/// out of the dB / degree comparison, where a ratio means nothing.
const RESPONSE_FLOOR: f64 = 1e-6;

/// One Q31 LSB in full-scale units.
pub const Q31_LSB: f64 = 1.0 / 2_147_483_648.0;

/// LSBs of a Q31 signal per settling band: see [`MAX_LSB_FRACTION`].
pub const LSBS_PER_SETTLING_BAND: f64 = 20.0;

/// The largest Q31 LSB, in physical units, as a fraction of a range the law
/// must resolve (the actuator span, the loop's signal range, its steady-state
/// |u|; see [`Resolution`]): 1e-3.
///
/// Origin: the step metrics' settling band ([`SETTLING_BAND`], 2 % of the
/// reference) split into [`LSBS_PER_SETTLING_BAND`] = 20 LSBs, so that
/// quantising r, y or u moves the settled output by at most 1/20 of the band
/// the loop is judged by. The paper's designs (±10 limits, reference 1) have
/// LSBs of 9.3e-9, five orders of magnitude inside it.
pub const MAX_LSB_FRACTION: f64 = SETTLING_BAND / LSBS_PER_SETTLING_BAND;

/// A problem quantising a law.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum QuantiseError {
    /// Sections could not be built.
    #[error(transparent)]
    Sections(#[from] SectionsError),
    /// The loop check failed to evaluate.
    #[error(transparent)]
    Discretise(#[from] DiscretiseError),
    /// The deployed loop's signal ranges could not be computed.
    #[error(transparent)]
    Scaling(#[from] ScalingError),
    /// No Q format in range holds the coefficients.
    #[error("no Q format with 1..=30 fractional bits holds coefficient {0}")]
    NoFormat(f64),
    /// A cascade's sections could not be built (the error names the cascade).
    #[error("{cascade}: {source}")]
    CascadeSections {
        /// Which cascade, e.g. [`CONTROLLER`].
        cascade: &'static str,
        /// The problem.
        source: SectionsError,
    },
    /// A requested number of fractional bits outside the supported range.
    #[error("frac_bits = {0} is outside 1..=30")]
    FracBits(u8),
    /// Actuator limits that give no full scale.
    #[error("u_min = {u_min}, u_max = {u_max}: need finite limits with u_min < u_max")]
    Limits {
        /// Lower limit.
        u_min: f64,
        /// Upper limit.
        u_max: f64,
    },
    /// A rounded section lost stability (a pole on or outside the unit circle).
    #[error(
        "quantised {cascade} section {index} (Q{int}.{frac}) has a pole on or outside the unit circle"
    )]
    UnstableSection {
        /// Which cascade.
        cascade: &'static str,
        /// Section index.
        index: usize,
        /// Integer bits.
        int: u8,
        /// Fractional bits.
        frac: u8,
    },
    /// A rounded controller numerator vanishes at z = 1 and cancels the integrator.
    #[error(
        "quantised controller section {index} (Q{int}.{frac}) has a zero at z = 1: integral action is lost"
    )]
    LostIntegralAction {
        /// Section index.
        index: usize,
        /// Integer bits.
        int: u8,
        /// Fractional bits.
        frac: u8,
    },
    /// A full scale that controller-core's Q31 runtime cannot carry in its
    /// `f32` physical units.
    #[error(transparent)]
    FullScale(Box<FullScaleError>),
    /// A Q31 LSB coarser than [`MAX_LSB_FRACTION`] of a range the law must resolve.
    #[error(transparent)]
    Resolution(Box<ResolutionError>),
    /// The quantised loop with the true delay is unstable.
    #[error(
        "the quantised loop (Q{int}.{frac}) with the true delay is unstable: {unstable} closed-loop pole(s) outside the unit circle"
    )]
    UnstableLoop {
        /// Integer bits.
        int: u8,
        /// Fractional bits.
        frac: u8,
        /// Closed-loop poles outside the unit circle.
        unstable: i64,
    },
}

/// The controller cascade, as errors name it.
pub const CONTROLLER: &str = "the controller C0(z)";
/// The Smith model cascade, as errors name it.
pub const MODEL: &str = "the Smith model G0(z) of the plant";
/// The Smith predictor's fractional-delay model, as errors name it.
pub const DELAYED_MODEL: &str = "the Smith predictor's delayed model z⁻¹·H_f(z) of the plant";

/// A full scale outside controller-core's
/// [`Q31_FULL_SCALE_MIN`]`..=`[`Q31_FULL_SCALE_MAX`] ([`QuantiseError::FullScale`]).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error(
    "u_min = {u_min:e}, u_max = {u_max:e} give {field} = {value:.3e}, {limit}: one LSB of \
     {signal} would be {lsb:.3e} ({field} / 2^31){consequence}; {hint}",
    limit = full_scale_limit(*.value),
    consequence = full_scale_consequence(.field, *.value),
    hint = if *.value > Q31_FULL_SCALE_MAX {
        "narrow the actuator limits"
    } else {
        "rescale the units of u and y"
    }
)]
pub struct FullScaleError {
    /// `input_full_scale` or `output_full_scale`.
    pub field: &'static str,
    /// Its value.
    pub value: f64,
    /// The signal it scales.
    pub signal: &'static str,
    /// One LSB of that signal, physical units (`value / 2^31`).
    pub lsb: f64,
    /// Lower actuator limit.
    pub u_min: f64,
    /// Upper actuator limit.
    pub u_max: f64,
}

/// A Q31 LSB coarser than [`MAX_LSB_FRACTION`] of a range the law must
/// resolve ([`QuantiseError::Resolution`]).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error(
    "the Q31 law cannot carry u_min = {u_min:e}, u_max = {u_max:e}: one LSB of {signal} is \
     {lsb:.3e} ({field} {full_scale:.3e} / 2^31), {relative:.3e} of {range_name} = \
     {range:.3e}, above the limit of {MAX_LSB_FRACTION:e}; {hint}"
)]
pub struct ResolutionError {
    /// The signal: u, or the law's input r, y.
    pub signal: &'static str,
    /// One LSB of it, physical units, as the runtime's `f32` scale resolves it.
    pub lsb: f64,
    /// The full scale that sets it.
    pub field: &'static str,
    /// Its value.
    pub full_scale: f64,
    /// The range checked against.
    pub range_name: &'static str,
    /// Its value, physical units.
    pub range: f64,
    /// `lsb / range`.
    pub relative: f64,
    /// What to change.
    pub hint: &'static str,
    /// Lower actuator limit.
    pub u_min: f64,
    /// Upper actuator limit.
    pub u_max: f64,
}

/// Which of controller-core's full-scale bounds `value` is beyond (for [`QuantiseError::FullScale`]).
fn full_scale_limit(value: f64) -> String {
    if value > Q31_FULL_SCALE_MAX {
        format!(
            "above {Q31_FULL_SCALE_MAX:.3e} (f32::MAX), the largest full scale the Q31 runtime's \
             f32 physical units carry"
        )
    } else {
        format!("below {Q31_FULL_SCALE_MIN:.3e}, the smallest full scale whose LSB is a normal f32")
    }
}

/// What the Q31 runtime's `f32` conversions make of a full scale outside
/// controller-core's bounds (for [`QuantiseError::FullScale`]).
fn full_scale_consequence(field: &str, value: f64) -> &'static str {
    let output = field == "output_full_scale";
    let lsb = value * Q31_LSB;
    let f32_max = f64::from(f32::MAX);
    let f32_min = f64::from(f32::MIN_POSITIVE);
    if output && lsb > f32_max {
        ", so the f32 scale is infinite and every u would be ±∞ or NaN (0·∞)"
    } else if output && value > f32_max {
        ", so a u near full scale would be ±∞ in f32"
    } else if !output && 1.0 / lsb < f32_min {
        ", so the f32 scale 2^31/input_full_scale is subnormal or 0 and r, y would quantise to 0"
    } else if value > f32_max {
        ", so r or y near full scale would be ±∞ in f32"
    } else {
        ", a subnormal f32"
    }
}

/// Options of [`realise`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct QuantiseOptions {
    /// Force this many fractional bits (default: the largest that fits).
    pub frac_bits: Option<u8>,
    /// Horizon of the output-error bound, samples.
    pub horizon: usize,
}

impl Default for QuantiseOptions {
    fn default() -> Self {
        QuantiseOptions {
            frac_bits: None,
            horizon: DEFAULT_HORIZON,
        }
    }
}

/// A cascade in full-scale units: float sections and their Q31 rounding.
#[derive(Clone, Debug, PartialEq)]
pub struct ScaledCascade {
    /// The scaled float sections (full-scale units, whole gain inside).
    pub sections: Vec<Section>,
    /// The physical gain that turns full-scale units back into physical ones
    /// (`output_full_scale/input_full_scale` for the controller).
    pub physical_gain: f64,
    /// The Q31 sections.
    pub q31: Vec<SectionQ31>,
    /// The same law in physical units (no full scales, the whole gain in the
    /// sections): the float cascade of an f32 or f64 set, which takes no Q
    /// scaling.
    pub physical_sections: Vec<Section>,
}

impl ScaledCascade {
    /// The Q31 sections as float sections (integers / 2^f).
    pub fn q31_as_float(&self, frac_bits: u8) -> Vec<Section> {
        let s = (-(frac_bits as f64)).exp2();
        self.q31
            .iter()
            .map(|q| {
                Section::new(
                    q.b0 as f64 * s,
                    q.b1 as f64 * s,
                    q.b2 as f64 * s,
                    q.a1 as f64 * s,
                    q.a2 as f64 * s,
                )
            })
            .collect()
    }
}

/// The realised law: scaled float sections, Q31 tables and the report.
#[derive(Clone, Debug, PartialEq)]
pub struct Realisation {
    /// Fractional coefficient bits f (Q(31−f).f).
    pub frac_bits: u8,
    /// Physical value of r, y, ŷ at full scale.
    pub input_full_scale: f64,
    /// Physical value of u at full scale.
    pub output_full_scale: f64,
    /// C0(z).
    pub controller: ScaledCascade,
    /// G0(z) (Smith only).
    pub model: Option<ScaledCascade>,
    /// D(z) = z⁻¹·H_f(z), the fractional-delay model (Smith with a fractional delay only).
    pub delayed_model: Option<ScaledCascade>,
    /// d: whole samples of the model delay (Smith only).
    pub delay_samples: usize,
    /// The report.
    pub report: Report,
}

/// Largest frequency-response deviation of a quantised cascade from the exact law.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Deviation {
    /// max |20·log10|H_q/H|| over the grid, dB.
    pub max_db: f64,
    /// max |arg(H_q/H)| over the grid, degrees.
    pub max_deg: f64,
    /// Where the magnitude deviation peaks, rad/sample.
    pub theta_db: f64,
}

/// The quantised poles of one cascade.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CascadeReport {
    /// Which cascade.
    pub name: &'static str,
    /// Poles of the rounded sections.
    #[serde(serialize_with = "crate::deploy::discretise::serialize_roots")]
    pub poles: Vec<Complex64>,
    /// Largest distance of a quantised pole from the nearest exact pole.
    pub max_pole_shift: f64,
    /// Largest pole radius (< 1, or exactly 1 for the integrator).
    pub max_pole_radius: f64,
    /// Frequency-response deviation from the exact discrete law.
    pub deviation: Deviation,
    /// ℓ1 norms from the cascade input to each section output (full-scale units).
    pub node_l1: Vec<f64>,
}

/// A bound on `|u_q31[k] − u_exact[k]|` for `k < horizon`, valid while nothing
/// saturates: `coefficient_gain·e_max + input_gain·input_error + rounding`.
///
/// - `coefficient_gain`: `Σ_{k<horizon} |h_q[k] − h[k]|`, the ℓ1 norm of the
///   difference of the impulse responses (r − y → u, physical units) of the
///   rounded and the exact law;
/// - `input_gain`: `Σ_{k<horizon} |h_q[k]|`, what an error on the input sample
///   (its Q31 rounding, or an f32 conversion) can do;
/// - `rounding`: Σ over every rounding node of the ℓ1 norm of the response to
///   `(1 − z⁻¹)·δ` (first-order error feedback injects `ε[k−1] − ε[k]`,
///   `0 ≤ ε < 1 LSB`), times one LSB, in physical units of u.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct ErrorBound {
    /// Samples the bound holds for.
    pub horizon: usize,
    /// Physical u per physical unit of max |r − y|.
    pub coefficient_gain: f64,
    /// Physical u per physical unit of input error.
    pub input_gain: f64,
    /// Physical u from the rounding of every node.
    pub rounding: f64,
}

impl ErrorBound {
    /// The bound for inputs with `|r − y| ≤ e_max` and an error of at most
    /// `input_error` on every input sample (physical units).
    pub fn bound(&self, e_max: f64, input_error: f64) -> f64 {
        self.coefficient_gain * e_max + self.input_gain * input_error + self.rounding
    }
}

/// What one Q31 LSB is in physical units, for the full scales of a set, and
/// the ranges it must resolve (see the module docs and [`MAX_LSB_FRACTION`]).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Resolution {
    /// Physical value of r, y, ŷ at full scale.
    pub input_full_scale: f64,
    /// Physical value of u at full scale.
    pub output_full_scale: f64,
    /// One LSB of r and y, physical units, as the Q31 runtime's `f32` scale
    /// resolves them (∞ when the scale underflows).
    pub input_lsb: f64,
    /// One LSB of u, physical units, as the runtime converts it (∞ when the
    /// scale overflows `f32`).
    pub output_lsb: f64,
    /// Lower actuator limit.
    pub u_min: f64,
    /// Upper actuator limit.
    pub u_max: f64,
    /// The signal range of the law's input in the deployed loop:
    /// `max(|reference|, |G(0)·load_step|)` (the design's `[sim]`, which the
    /// plant process runs; G(0) the plant's DC gain, a term left out when not
    /// finite); 0 when the loop has neither.
    pub input_range: f64,
    /// The loop's steady-state |u|: `max(|reference/G(0)|, |load_step|)` (with
    /// integral action y settles at the reference, u at what holds it there
    /// against the load).
    pub steady_u: f64,
    /// [`MAX_LSB_FRACTION`].
    pub max_fraction: f64,
    /// Why the Q31 tables were left out of a set whose format is not Q31
    /// (for a Q31 design this is an error instead); `None` when they are carried.
    pub q31_refused: Option<String>,
}

impl Resolution {
    /// The resolution of full scales `inp`, `out` in `design`'s loop; `dc_gain`
    /// is |G(0)| of the sampled delay-free plant.
    pub fn of(design: &Design, inp: f64, out: f64, dc_gain: f64) -> Resolution {
        let rt = &design.deploy.runtime;
        let sim = &design.sim;
        let finite_or_zero = |x: f64| if x.is_finite() { x.abs() } else { 0.0 };
        let scale = Q31Scale::new(inp, out);
        Resolution {
            input_full_scale: inp,
            output_full_scale: out,
            input_lsb: scale.input_lsb(),
            output_lsb: scale.output_lsb(),
            u_min: rt.u_min,
            u_max: rt.u_max,
            input_range: sim
                .reference
                .abs()
                .max(finite_or_zero(dc_gain * sim.load_step)),
            steady_u: finite_or_zero(sim.reference / dc_gain).max(sim.load_step.abs()),
            max_fraction: MAX_LSB_FRACTION,
            q31_refused: None,
        }
    }

    /// Whether the Q31 law carries these scales: the full scales within
    /// controller-core's bounds, then each LSB at most [`MAX_LSB_FRACTION`] of
    /// the actuator span (u), the input range (r, y) and the steady-state |u|
    /// (u); a range of 0 (no reference, no load) asks for nothing.
    pub fn check(&self) -> Result<(), QuantiseError> {
        for (field, value, signal) in [
            ("output_full_scale", self.output_full_scale, "u"),
            ("input_full_scale", self.input_full_scale, "r and y"),
        ] {
            if !(Q31_FULL_SCALE_MIN..=Q31_FULL_SCALE_MAX).contains(&value) {
                return Err(QuantiseError::FullScale(Box::new(FullScaleError {
                    field,
                    value,
                    signal,
                    lsb: value * Q31_LSB,
                    u_min: self.u_min,
                    u_max: self.u_max,
                })));
            }
        }
        let u = "u";
        let input = "the law's input (r, y)";
        let narrow = "narrow the actuator limits (the full scales are sized from them)";
        let checks = [
            (
                u,
                self.output_lsb,
                "output_full_scale",
                self.output_full_scale,
                "the actuator span u_max − u_min",
                self.u_max - self.u_min,
                "the full scale is sized from max(|u_min|, |u_max|): express u relative to an \
                 operating point so the limits lie around 0",
            ),
            (
                input,
                self.input_lsb,
                "input_full_scale",
                self.input_full_scale,
                "the loop's input range max(|reference|, |G(0)·load_step|)",
                self.input_range,
                narrow,
            ),
            (
                u,
                self.output_lsb,
                "output_full_scale",
                self.output_full_scale,
                "the loop's steady-state |u| = max(|reference/G(0)|, |load_step|)",
                self.steady_u,
                narrow,
            ),
        ];
        for (signal, lsb, field, full_scale, range_name, range, hint) in checks {
            // `lsb` is never NaN (positive full scales): > is the whole test.
            if range > 0.0 && lsb > MAX_LSB_FRACTION * range {
                return Err(QuantiseError::Resolution(Box::new(ResolutionError {
                    signal,
                    lsb,
                    field,
                    full_scale,
                    range_name,
                    range,
                    relative: lsb / range,
                    hint,
                    u_min: self.u_min,
                    u_max: self.u_max,
                })));
            }
        }
        Ok(())
    }
}

/// The quantisation report.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Report {
    /// `"Q2.29"` etc.
    pub q_format: String,
    /// Fractional bits.
    pub frac_bits: u8,
    /// Physical value of r, y, ŷ at full scale.
    pub input_full_scale: f64,
    /// Physical value of u at full scale.
    pub output_full_scale: f64,
    /// What one LSB is in physical units against the ranges it must resolve.
    pub resolution: Resolution,
    /// The deployed loop's signal ranges the input full scale is sized from.
    pub loop_ranges: LoopRanges,
    /// Per cascade: controller, then model and delayed model for Smith.
    pub cascades: Vec<CascadeReport>,
    /// The discrete Nyquist test of the quantised loop with the true delay.
    pub loop_check: LoopCheck,
    /// The exact discrete loop's test, for comparison.
    pub exact_loop_check: LoopCheck,
    /// The output-error bound of the Q31 law against the exact discrete law.
    pub error_bound: ErrorBound,
}

/// Full scales for a design's law (see the module docs): the output from the
/// actuator limits, the input from the deployed loop's signal ranges
/// ([`scaling::loop_ranges`]).
pub fn full_scales(design: &Design, law: &Discrete) -> Result<FullScales, QuantiseError> {
    let (lo, hi) = (design.deploy.runtime.u_min, design.deploy.runtime.u_max);
    if !(lo.is_finite() && hi.is_finite() && lo < hi) {
        return Err(QuantiseError::Limits {
            u_min: lo,
            u_max: hi,
        });
    }
    let u_abs = lo.abs().max(hi.abs());
    let ranges = scaling::loop_ranges(design, law)?;
    Ok(FullScales {
        input: FULL_SCALE_HEADROOM * ranges.input_peak.max(f64::MIN_POSITIVE),
        output: FULL_SCALE_HEADROOM * u_abs,
        ranges,
    })
}

/// The full scales of a set and the loop ranges they come from.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FullScales {
    /// Physical value of r, y, ŷ at full scale.
    pub input: f64,
    /// Physical value of u at full scale.
    pub output: f64,
    /// The deployed loop's signal ranges.
    pub ranges: LoopRanges,
}

/// |G(0)| of the sampled delay-free plant B/A (ZOH keeps the DC gain; ∞ for
/// a pole at z = 1).
pub fn plant_dc_gain(design: &Design) -> Result<f64, QuantiseError> {
    let plant = crate::deploy::discretise::plant_term(design, 0.0)?;
    Ok(plant.tf.dc_gain().norm())
}

/// The largest `f` for which every coefficient keeps a guard bit and the
/// accumulator bound holds.
pub fn choose_frac_bits(cascades: &[&[Section]]) -> Result<u8, QuantiseError> {
    let coeffs = || {
        cascades
            .iter()
            .flat_map(|c| c.iter())
            .flat_map(|s| s.to_array())
    };
    let max = coeffs().fold(0.0f64, |m, c| m.max(c.abs()));
    for f in (*Q31_FRAC_BITS_RANGE.start()..=*Q31_FRAC_BITS_RANGE.end()).rev() {
        let scale = (f as f64).exp2();
        let guard_ok = max * scale <= (1u64 << 30) as f64;
        let sum_ok = cascades.iter().flat_map(|c| c.iter()).all(|s| {
            s.to_array()
                .iter()
                .map(|c| (c * scale).round().abs())
                .sum::<f64>()
                < Q31_COEFF_ABS_SUM_LIMIT as f64
        });
        if guard_ok && sum_ok {
            return Ok(f);
        }
    }
    Err(QuantiseError::NoFormat(max))
}

/// Round one section to Q(31−f).f, keeping an integrator exact.
pub fn round_section(s: &Section, frac_bits: u8) -> SectionQ31 {
    let scale = (frac_bits as f64).exp2();
    let r = |c: f64| (c * scale).round().clamp(i32::MIN as f64, i32::MAX as f64) as i32;
    let a1 = r(s.a1);
    let a2 = if s.is_integrator() {
        // 2^f + a1 + a2 == 0 exactly.
        (-(1i64 << frac_bits) - i64::from(a1)).clamp(i64::from(i32::MIN), i64::from(i32::MAX))
            as i32
    } else {
        r(s.a2)
    };
    let (b0, b2) = (r(s.b0), r(s.b2));
    let b1 = if has_zero_at_minus_one(s) {
        // b0 − b1 + b2 == 0 exactly: Tustin's zero at z = −1 stays exact.
        (i64::from(b0) + i64::from(b2)).clamp(i64::from(i32::MIN), i64::from(i32::MAX)) as i32
    } else {
        r(s.b1)
    };
    SectionQ31 { b0, b1, b2, a1, a2 }
}

/// The numerator vanishes at z = −1 up to f64 rounding (Tustin's zeros at −1
/// are exact in the root form; the section's coefficients carry only rounding).
fn has_zero_at_minus_one(s: &Section) -> bool {
    let scale = s.b0.abs() + s.b1.abs() + s.b2.abs();
    scale > 0.0 && (s.b0 - s.b1 + s.b2).abs() <= ZERO_AT_MINUS_ONE_TOL * scale
}

/// `z⁻¹·H_f`: the delayed model in the runtime's form (fed with u delayed by d).
fn delayed_runtime_form(m: &SampledSmith) -> ZTf {
    let mut tf = m.delayed.clone();
    tf.poles.push(Complex64::new(0.0, 0.0));
    tf
}

fn grid() -> impl Iterator<Item = f64> {
    let pi = std::f64::consts::PI;
    (0..FREQ_GRID_POINTS).map(move |i| {
        let x = i as f64 / (FREQ_GRID_POINTS - 1) as f64;
        pi * FREQ_GRID_LOW.powf(1.0 - x)
    })
}

fn deviation(exact: &ZTf, q: &ZTf) -> Deviation {
    let mut d = Deviation {
        max_db: 0.0,
        max_deg: 0.0,
        theta_db: 0.0,
    };
    let peak = grid().map(|th| exact.freq(th).norm()).fold(0.0, f64::max);
    for th in grid() {
        let z = Complex64::from_polar(1.0, th);
        let h = exact.eval(z);
        if h.norm() < RESPONSE_FLOOR * peak {
            continue;
        }
        let r = q.eval(z) / h;
        let db = 20.0 * r.norm().log10();
        if db.abs() > d.max_db {
            d.max_db = db.abs();
            d.theta_db = th;
        }
        d.max_deg = d.max_deg.max(r.arg().to_degrees().abs());
    }
    d
}

fn cascade_report(name: &'static str, exact: &ZTf, c: &ScaledCascade, f: u8) -> CascadeReport {
    let qs = c.q31_as_float(f);
    let q = sections::to_ztf(&qs, c.physical_gain);
    let max_pole_shift = q
        .poles
        .iter()
        .map(|p| {
            exact
                .poles
                .iter()
                .map(|e| (p - e).norm())
                .fold(f64::INFINITY, f64::min)
        })
        .fold(0.0, f64::max);
    // A pole at exactly 0 in the runtime form has no exact counterpart in the
    // delayed model's exact poles list unless added: compare against q itself then.
    CascadeReport {
        name,
        max_pole_radius: q.poles.iter().map(|p| p.norm()).fold(0.0, f64::max),
        poles: q.poles.clone(),
        max_pole_shift,
        deviation: deviation(exact, &q),
        node_l1: sections::node_l1_norms(&qs),
    }
}

/// Realise, quantise and report on a discrete law (see the module docs).
/// A rounded section or a quantised loop that is unstable is an error.
pub fn realise(
    design: &Design,
    law: &Discrete,
    opts: &QuantiseOptions,
) -> Result<Realisation, QuantiseError> {
    if let Some(f) = opts.frac_bits
        && !Q31_FRAC_BITS_RANGE.contains(&f)
    {
        return Err(QuantiseError::FracBits(f));
    }
    let scales = full_scales(design, law)?;
    let (inp, out) = (scales.input, scales.output);
    // Checked on the full scales the set carries (coefficient_set copies them).
    let mut resolution = Resolution::of(design, inp, out, plant_dc_gain(design)?);
    if let Err(e) = resolution.check() {
        if design.deploy.runtime.format == NumberFormat::Q31 {
            return Err(e);
        }
        resolution.q31_refused = Some(e.to_string());
    }
    let build = |tf: &ZTf,
                 gain_in: f64,
                 physical: f64,
                 cascade: &'static str|
     -> Result<ScaledCascade, QuantiseError> {
        let named = |source| QuantiseError::CascadeSections { cascade, source };
        let s = sections::build(tf, gain_in).map_err(named)?;
        Ok(ScaledCascade {
            sections: s.sections,
            physical_gain: physical,
            q31: Vec::new(),
            physical_sections: sections::build(tf, 1.0).map_err(named)?.sections,
        })
    };
    let mut controller = build(&law.controller, inp / out, out / inp, CONTROLLER)?;
    let mut model = match &law.smith {
        Some(m) => Some(build(&m.g0, out / inp, inp / out, MODEL)?),
        None => None,
    };
    let mut delayed = match &law.smith {
        Some(m) if m.delay_fraction != 0.0 => Some(build(
            &delayed_runtime_form(m),
            out / inp,
            inp / out,
            DELAYED_MODEL,
        )?),
        _ => None,
    };
    let mut all: Vec<&[Section]> = vec![&controller.sections];
    if let Some(m) = &model {
        all.push(&m.sections);
    }
    if let Some(d) = &delayed {
        all.push(&d.sections);
    }
    let f = match opts.frac_bits {
        Some(f) => f,
        None => choose_frac_bits(&all)?,
    };
    let int = 31 - f;
    let round_all = |c: &mut ScaledCascade,
                     name: &'static str,
                     allow_integrator: bool|
     -> Result<(), QuantiseError> {
        c.q31 = c.sections.iter().map(|s| round_section(s, f)).collect();
        for (index, q) in c.q31.iter().enumerate() {
            let ok = q.poles_inside_unit_circle(f) || (allow_integrator && q.is_integrator(f));
            if !ok {
                return Err(QuantiseError::UnstableSection {
                    cascade: name,
                    index,
                    int,
                    frac: f,
                });
            }
        }
        Ok(())
    };
    round_all(&mut controller, "controller", true)?;
    if let Some(m) = model.as_mut() {
        round_all(m, "model", false)?;
    }
    if let Some(d) = delayed.as_mut() {
        round_all(d, "delayed model", false)?;
    }

    // The quantised loop with the true delay.
    let cq = sections::to_ztf(&controller.q31_as_float(f), controller.physical_gain);
    let mut terms = loop_terms(design, None, design.problem.plant.loop_delay())?;
    let d = law.smith.as_ref().map_or(0, |m| m.delay_samples);
    if let (Some(m), Some(sm)) = (&model, &law.smith) {
        let g0q = sections::to_ztf(&m.q31_as_float(f), m.physical_gain);
        terms.push(Lagged {
            tf: g0q.clone(),
            lag: 0,
            sign: 1.0,
        });
        match &delayed {
            Some(dm) => terms.push(Lagged {
                tf: sections::to_ztf(&dm.q31_as_float(f), dm.physical_gain),
                lag: sm.delay_samples,
                sign: -1.0,
            }),
            None => terms.push(Lagged {
                tf: g0q,
                lag: sm.delay_samples,
                sign: -1.0,
            }),
        }
    }
    let loop_check = sampled_nyquist(&cq, &terms)?;
    if !loop_check.stable() {
        return Err(QuantiseError::UnstableLoop {
            int,
            frac: f,
            unstable: loop_check.closed_loop_unstable,
        });
    }

    // Integral action must survive: no rounded numerator may vanish at z = 1
    // (it would cancel the integrator) unless the exact law has a zero there.
    let exact_zero_at_one = law
        .controller
        .zeros
        .iter()
        .any(|z| *z == Complex64::new(1.0, 0.0));
    if !exact_zero_at_one
        && controller.q31.iter().any(|s| s.is_integrator(f))
        && let Some(index) = controller
            .q31
            .iter()
            .position(|s| i64::from(s.b0) + i64::from(s.b1) + i64::from(s.b2) == 0)
    {
        return Err(QuantiseError::LostIntegralAction {
            index,
            int,
            frac: f,
        });
    }

    let mut cascades = vec![cascade_report(
        "controller",
        &law.controller,
        &controller,
        f,
    )];
    if let (Some(m), Some(sm)) = (&model, &law.smith) {
        cascades.push(cascade_report("model", &sm.g0, m, f));
    }
    if let (Some(dm), Some(sm)) = (&delayed, &law.smith) {
        cascades.push(cascade_report(
            "delayed model",
            &delayed_runtime_form(sm),
            dm,
            f,
        ));
    }
    let mut r = Realisation {
        frac_bits: f,
        input_full_scale: inp,
        output_full_scale: out,
        controller,
        model,
        delayed_model: delayed,
        delay_samples: d,
        report: Report {
            q_format: format!("Q{int}.{f}"),
            frac_bits: f,
            input_full_scale: inp,
            output_full_scale: out,
            resolution,
            loop_ranges: scales.ranges,
            cascades,
            loop_check,
            exact_loop_check: law.check,
            error_bound: ErrorBound {
                horizon: opts.horizon,
                coefficient_gain: 0.0,
                input_gain: 0.0,
                rounding: 0.0,
            },
        },
    };
    r.report.error_bound = error_bound(&r, opts.horizon);
    Ok(r)
}

/// Which coefficients a [`ErrorSim`] runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Coefficients {
    /// The scaled float sections.
    Exact,
    /// The Q31 integers as floats.
    Rounded,
}

/// A linear f64 model of the runtime's structure in full-scale units (no
/// saturation, no rounding), with a hook to inject a signal at any section
/// output; used for the error bound. Smith: `e = r − y − ŷ[k] + ŷ_d[k]`, the
/// model run one sample ahead (`z·G0` fed with `u[k]` gives `ŷ[k+1]`),
/// `ŷ_d[k] = ŷ[k−d]` (whole samples) or `(D·u)[k−d]` (fractional, D also one ahead).
#[derive(Clone, Debug)]
pub struct ErrorSim {
    ctrl: Vec<Section>,
    model: Vec<Section>,
    delayed: Vec<Section>,
    d: usize,
    smith: bool,
    st: [Vec<[f64; 4]>; 3],
    /// ŷ history (whole-sample delay) or u history (fractional), newest at the back.
    line: std::collections::VecDeque<f64>,
    yhat_next: f64,
    yd_next: f64,
    out_fs: f64,
    in_fs: f64,
}

/// A node of a [`ErrorSim`]: (cascade 0 = controller, 1 = model, 2 = delayed model; section index).
pub type Node = (usize, usize);

fn df1(s: &Section, st: &mut [f64; 4], x: f64) -> f64 {
    let y = s.b0 * x + s.b1 * st[0] + s.b2 * st[1] - s.a1 * st[2] - s.a2 * st[3];
    *st = [x, st[0], y, st[2]];
    y
}

fn run_cascade(
    secs: &[Section],
    st: &mut [[f64; 4]],
    x: f64,
    which: usize,
    inject: Option<(Node, f64)>,
) -> f64 {
    let mut v = x;
    for (i, s) in secs.iter().enumerate() {
        v = df1(s, &mut st[i], v);
        if let Some(((c, n), a)) = inject
            && c == which
            && n == i
        {
            v += a;
            // The runtime keeps the rounded output as the section's y history.
            st[i][2] = v;
        }
    }
    v
}

/// `z·G` of a strictly proper cascade: the first section with `b0 = 0` moved one sample ahead.
pub fn one_ahead(secs: &[Section]) -> Vec<Section> {
    let mut out = secs.to_vec();
    if let Some(s) = out.iter_mut().find(|s| s.b0 == 0.0) {
        *s = Section::new(s.b1, s.b2, 0.0, s.a1, s.a2);
    }
    out
}

impl ErrorSim {
    /// The structure of a realisation with exact or rounded coefficients.
    pub fn new(r: &Realisation, which: Coefficients) -> ErrorSim {
        let pick = |c: &ScaledCascade| match which {
            Coefficients::Exact => c.sections.clone(),
            Coefficients::Rounded => c.q31_as_float(r.frac_bits),
        };
        let ctrl = pick(&r.controller);
        let model = r
            .model
            .as_ref()
            .map(|m| one_ahead(&pick(m)))
            .unwrap_or_default();
        let delayed = r
            .delayed_model
            .as_ref()
            .map(|m| one_ahead(&pick(m)))
            .unwrap_or_default();
        ErrorSim {
            st: [
                vec![[0.0; 4]; ctrl.len()],
                vec![[0.0; 4]; model.len()],
                vec![[0.0; 4]; delayed.len()],
            ],
            ctrl,
            smith: r.model.is_some(),
            model,
            delayed,
            d: r.delay_samples,
            line: std::collections::VecDeque::from(vec![0.0; r.delay_samples + 1]),
            yhat_next: 0.0,
            yd_next: 0.0,
            out_fs: r.output_full_scale,
            in_fs: r.input_full_scale,
        }
    }

    /// Every node: (cascade, section).
    pub fn nodes(&self) -> Vec<Node> {
        let mut v: Vec<Node> = (0..self.ctrl.len()).map(|i| (0, i)).collect();
        v.extend((0..self.model.len()).map(|i| (1, i)));
        v.extend((0..self.delayed.len()).map(|i| (2, i)));
        v
    }

    /// One sample: physical `e = r − y` in, physical u out, with an optional
    /// injection (full-scale units) at a node.
    pub fn step(&mut self, e: f64, inject: Option<(Node, f64)>) -> f64 {
        let mut x = e / self.in_fs;
        if self.smith {
            let yhat = self.yhat_next;
            let yd = if self.delayed.is_empty() {
                self.line.push_back(yhat);
                self.line.pop_front();
                self.line[self.line.len() - 1 - self.d]
            } else {
                self.yd_next
            };
            x += yd - yhat;
        }
        let [st_c, st_m, st_d] = &mut self.st;
        let u = run_cascade(&self.ctrl, st_c, x, 0, inject);
        if self.smith {
            self.yhat_next = run_cascade(&self.model, st_m, u, 1, inject);
            if !self.delayed.is_empty() {
                self.line.push_back(u);
                self.line.pop_front();
                let ud = self.line[self.line.len() - 1 - self.d];
                self.yd_next = run_cascade(&self.delayed, st_d, ud, 2, inject);
            }
        }
        u * self.out_fs
    }
}

/// The output-error bound of a realisation over `horizon` samples (see [`ErrorBound`]).
pub fn error_bound(r: &Realisation, horizon: usize) -> ErrorBound {
    let mut exact = ErrorSim::new(r, Coefficients::Exact);
    let mut rounded = ErrorSim::new(r, Coefficients::Rounded);
    let (mut coefficient_gain, mut input_gain) = (0.0, 0.0);
    for k in 0..horizon {
        let e = if k == 0 { 1.0 } else { 0.0 };
        let (a, b) = (exact.step(e, None), rounded.step(e, None));
        coefficient_gain += (b - a).abs();
        input_gain += b.abs();
    }
    let mut rounding = 0.0;
    for node in rounded.nodes() {
        let mut sim = ErrorSim::new(r, Coefficients::Rounded);
        let mut sum = 0.0;
        for k in 0..horizon {
            let inj = match k {
                0 => Some((node, 1.0)),
                1 => Some((node, -1.0)),
                _ => None,
            };
            sum += sim.step(0.0, inj).abs();
        }
        rounding += sum * Q31_LSB;
    }
    ErrorBound {
        horizon,
        coefficient_gain,
        input_gain,
        rounding,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// designs/fig5-k50.toml with its `[runtime]` limits (and format) replaced.
    fn fig5_with(format: &str, u_min: &str, u_max: &str) -> Design {
        let path =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../designs/fig5-k50.toml");
        let text = std::fs::read_to_string(path).unwrap();
        let text = text
            .replace("format = \"q31\"", &format!("format = \"{format}\""))
            .replace("u_min = -10.0", &format!("u_min = {u_min}"))
            .replace("u_max = 10.0", &format!("u_max = {u_max}"));
        Design::from_toml_str(&text).unwrap()
    }

    fn quantise_error(design: &Design) -> QuantiseError {
        match crate::deploy::generate_design(design) {
            Err(crate::deploy::DeployError::Quantise { source, .. }) => source,
            other => panic!("expected a quantisation error, got {other:?}"),
        }
    }

    #[test]
    fn limits_of_1e50_overflow_the_f32_units_of_u_and_name_the_lsb() {
        let e = quantise_error(&fig5_with("q31", "-1e50", "1e50"));
        let QuantiseError::FullScale(f) = &e else {
            panic!("{e}")
        };
        let FullScaleError {
            field, value, lsb, ..
        } = **f;
        assert_eq!(field, "output_full_scale");
        assert_eq!(value, 2e50);
        assert_eq!(lsb, 2e50 * Q31_LSB);
        let msg = e.to_string();
        assert!(
            msg.contains("one LSB of u would be 9.313e40") && msg.contains("NaN"),
            "{msg}"
        );
    }

    #[test]
    fn limits_of_1e10_cannot_resolve_the_reference_and_name_the_lsb() {
        let design = fig5_with("q31", "-1e10", "1e10");
        let e = quantise_error(&design);
        let QuantiseError::Resolution(r) = &e else {
            panic!("{e}")
        };
        let ResolutionError {
            signal,
            lsb,
            range,
            relative,
            ..
        } = **r;
        assert_eq!(signal, "the law's input (r, y)");
        // input_full_scale = 2·(the loop's largest input-unit signal): e, at
        // most |r| + ‖g‖₁·1e10 (fig5's ‖g‖₁ = G(0) = 1), about 2e10: 9.31 a count.
        let syn = crate::synthesis::synthesize(&design.problem).unwrap();
        let law = Discrete::from_synthesis(&design, &syn).unwrap();
        let ranges = scaling::loop_ranges(&design, &law).unwrap();
        let expected = FULL_SCALE_HEADROOM * ranges.input_peak * Q31_LSB;
        assert!((lsb - expected).abs() < 1e-6 * lsb, "{lsb} vs {expected}");
        /// The open-loop bound is 1e10 to the ℓ1 sum's accuracy.
        const SUM_REL_TOL: f64 = 1e-9;
        assert!((ranges.input_peak - (1.0 + 1e10)).abs() <= SUM_REL_TOL * 1e10);
        assert_eq!(range, 1.0);
        assert!(relative > MAX_LSB_FRACTION);
        let msg = e.to_string();
        assert!(msg.contains(&format!("is {expected:.3e}")), "{msg}");
    }

    #[test]
    fn a_narrow_span_far_from_zero_is_refused_against_the_span() {
        let e = quantise_error(&fig5_with("q31", "1e10", "1.000000001e10"));
        let QuantiseError::Resolution(r) = &e else {
            panic!("{e}")
        };
        let (signal, range_name) = (r.signal, r.range_name);
        assert_eq!(
            (signal, range_name),
            ("u", "the actuator span u_max − u_min")
        );
    }

    /// The paper's LSBs (2.1e-8 for r and y against a reference of 1, 9.3e-9
    /// for u) are at most 2.2e-5 of [`MAX_LSB_FRACTION`]: below this share of it.
    const PAPER_SHARE_OF_LIMIT: f64 = 1e-4;

    #[test]
    fn the_paper_limits_resolve_far_inside_the_limit() {
        let g = crate::deploy::generate_design(&fig5_with("q31", "-10.0", "10.0")).unwrap();
        let r = &g.realisation.report.resolution;
        assert_eq!(r.q31_refused, None);
        let limit = PAPER_SHARE_OF_LIMIT * MAX_LSB_FRACTION;
        assert!(r.input_lsb <= limit * r.input_range, "{r:?}");
        assert!(r.output_lsb <= limit * r.steady_u, "{r:?}");
        assert!(g.set.q31.is_some());
    }

    #[test]
    fn a_float_design_with_limits_q31_cannot_carry_deploys_without_q31_tables() {
        let g = crate::deploy::generate_design(&fig5_with("f64", "-1e50", "1e50")).unwrap();
        assert_eq!(g.set.q31, None);
        let why = g.realisation.report.resolution.q31_refused.as_deref();
        assert!(
            why.is_some_and(|w| w.contains("output_full_scale")),
            "{why:?}"
        );
    }

    #[test]
    fn guard_bits_follow_the_largest_coefficient() {
        // a1 ≈ −1.95 needs two integer bits with a guard bit: Q2.29.
        let near_two = [Section::new(0.1, 0.0, 0.0, -1.95, 0.951)];
        assert_eq!(choose_frac_bits(&[&near_two]).unwrap(), 29);
        // Everything below 1 in magnitude: Q1.30.
        let small = [Section::new(0.1, 0.2, 0.0, -0.9, 0.2)];
        assert_eq!(choose_frac_bits(&[&small]).unwrap(), 30);
    }

    #[test]
    fn rounding_keeps_the_integrator_and_the_zero_at_minus_one() {
        let p = 0.9371234567;
        let a1 = -(1.0 + p);
        let s = Section::new(0.3, 0.3 + 0.1234567, 0.1234567, a1, -(1.0 + a1));
        assert!(s.is_integrator());
        let q = round_section(&s, 29);
        assert!(q.is_integrator(29));
        assert_eq!(q.b0 - q.b1 + q.b2, 0);
    }
}
