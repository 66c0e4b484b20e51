//! The coefficient set: the plain data that describes one discretised control law.
//!
//! A [`CoefficientSet`] is what hinf emits (as const items in generated source or as a
//! postcard blob, see [`crate::blob`]) and what the runtime types in [`crate::controller`] are
//! built from. It is plain data: every field is public and every type here can be built in a
//! `const` item (`heapless::Vec::from_array` is `const`).
//!
//! # Section sign convention (the one place it is defined)
//!
//! Every second-order section, float ([`Section`]) or integer ([`SectionQ31`]), is
//!
//! ```text
//!          b0 + b1 z⁻¹ + b2 z⁻²
//! H(z) = ------------------------      y[k] = b0·x[k] + b1·x[k−1] + b2·x[k−2]
//!          1 + a1 z⁻¹ + a2 z⁻²                      − a1·y[k−1] − a2·y[k−2]
//! ```
//!
//! A first-order section has `b2 = a2 = 0`; a pure FIR section has `a1 = a2 = 0`. A cascade is
//! `gain · H₁(z) · H₂(z) · …` with the sections applied in list order.
//!
//! ```
//! use controller_core::coefficients::Section;
//! // H(z) = (1 + z⁻¹) / (1 − 0.5 z⁻¹): DC gain (1 + 1) / (1 − 0.5) = 4.
//! let s = Section::new(1.0, 1.0, 0.0, -0.5, 0.0);
//! assert_eq!(s.dc_gain(), 4.0);
//! assert!(s.poles_inside_unit_circle());
//! ```
//!
//! # Const construction
//!
//! Generated code builds sets as `const` items:
//!
//! ```
//! use controller_core::coefficients::*;
//! use controller_core::heapless::Vec;
//! const SET: CoefficientSet = CoefficientSet {
//!     exact: None,
//!     version: FORMAT_VERSION,
//!     design_hash: 0x0123_4567_89AB_CDEF,
//!     plant_identity: 0,
//!     ts: 0.05,
//!     format: NumberFormat::Q31,
//!     controller: Cascade::from_array(0.5, [Section::new(1.0, 0.0, 0.0, -1.0, 0.0)]),
//!     smith: None,
//!     u_min: -1.0,
//!     u_max: 1.0,
//!     q31: Some(Q31Tables {
//!         exact: None,
//!         coeff_frac_bits: 29,
//!         input_full_scale: 2.0,
//!         output_full_scale: 2.0,
//!         // 0.5/(1 − z⁻¹) in Q2.29, the integrator exact: 2^29 + a1 + a2 = 0.
//!         controller: Vec::from_array([SectionQ31 { b0: 1 << 28, b1: 0, b2: 0, a1: -(1 << 29), a2: 0 }]),
//!         model: Vec::new(),
//!         delayed_model: None,
//!     }),
//! };
//! assert_eq!(SET.validate(), Ok(()));
//! ```
//!
//! # Stability and the integrator
//!
//! A section's poles are the roots of `z² + a1 z + a2`. They lie strictly inside the unit
//! circle iff `|a2| < 1` and `|a1| < 1 + a2` (Jury). The controller cascade may in addition
//! contain **one** pole at exactly `z = 1` (the integrator of the H∞ law): a section whose
//! denominator vanishes at `z = 1` *exactly in f64 arithmetic*, `(1.0 + a1) + a2 == 0.0`, and
//! whose other pole `a2` satisfies `|a2| < 1`. Code generators make this exact by choosing `a1`
//! and then `a2 = -(1.0 + a1)`. In Q31 the condition is the integer identity
//! `2^f + a1 + a2 == 0` (see [`Q31Tables`]).
//!
//! # The Q31 number format
//!
//! Signals (r, y, ŷ, u and every node between sections) are Q31: an `i32` `q` stands for
//! `q / 2^31` of a full-scale value, so the range is `[−1, 1 − 2⁻³¹]`. Physical signals map to
//! Q31 through [`Q31Tables::input_full_scale`] (r, y and the model outputs) and
//! [`Q31Tables::output_full_scale`] (u); physical values are `f32`, so both full scales must
//! lie in [`Q31_FULL_SCALE_MIN`]`..=`[`Q31_FULL_SCALE_MAX`] (validated), which keeps every
//! conversion finite: a Q31 output never becomes ±∞ or NaN. Coefficients are `i32` with
//! [`Q31Tables::coeff_frac_bits`] = `f` fractional bits: Q(31−f).f, e.g. `f = 29` is Q2.29 with
//! range `[−4, 4)`, enough for `a1 ≈ −2`.
//!
//! The Q31 kernel is DF1: the five products are summed in an `i64` accumulator together with the
//! low `f` bits discarded at the previous sample of the same section (first-order error
//! feedback); the output is the accumulator shifted right by `f` (an arithmetic shift: floor),
//! **saturated** to the `i32` range (never wrapped), and the bits shifted out are kept for the
//! next sample. Error feedback makes the rounding error high-pass (no DC bias, which matters with
//! an integrator). The accumulator itself cannot overflow because validation requires
//! `|b0|+|b1|+|b2|+|a1|+|a2| < 2^32` for every Q31 section (so `|acc| < 2^63`).
//!
//! ```
//! use controller_core::q31::{Q31Section, Q31State};
//! use controller_core::coefficients::SectionQ31;
//! // Q2.29: y = 0.5·x + 0.5·y1 (one pole at z = 0.5, DC gain 1).
//! const F: u32 = 29;
//! let half = 1 << (F - 1);
//! let c = Q31Section::new(&SectionQ31 { b0: half, b1: 0, b2: 0, a1: -half, a2: 0 }, F);
//! let mut s = Q31State::default();
//! let x = 1 << 30; // 0.5 full scale
//! let mut y = 0;
//! for _ in 0..64 { y = c.update(&mut s, x); }
//! assert_eq!(y, x); // converges exactly: the discarded bits are fed back
//! // Saturation, not wrap-around: a gain of 3 on a 0.5 input stays at i32::MAX.
//! let g3 = Q31Section::new(&SectionQ31 { b0: 3 << F, b1: 0, b2: 0, a1: 0, a2: 0 }, F);
//! assert_eq!(g3.update(&mut Q31State::default(), x), i32::MAX);
//! assert_eq!(g3.update(&mut Q31State::default(), -x), i32::MIN);
//! ```

use core::fmt;

use heapless::Vec;
use serde::{Deserialize, Serialize};

/// The coefficient-set format version this crate writes and accepts.
///
/// Version 2 added [`CoefficientSet::plant_identity`]; version 3 the exact dead-time law
/// ([`CoefficientSet::exact`], [`Q31Tables::exact`]).
pub const FORMAT_VERSION: u16 = 3;

/// Maximum number of FIR taps of the exact law's finite-memory block ([`ExactModel::taps`]).
///
/// Sized for the paper's designs: a model delay T of 3 to 10 s at ts = 0.05 s needs
/// ⌈T/ts + ½⌉ = 61 to 201 taps (centred rule); 256, a power of two, is also the delay line's
/// capacity in the runtime.
pub const MAX_FIR_TAPS: usize = 256;

/// Maximum number of sections in one cascade (controller, model or delayed model).
///
/// Eight second-order sections hold a 16th-order law; the paper's laws are of order 4.
pub const MAX_SECTIONS: usize = 8;

/// Largest model delay in samples accepted when the caller gives no delay-line capacity
/// (60 s at 1 ms; the paper's design needs 60 samples at ts = 0.05 s).
pub const MAX_DELAY_SAMPLES: u32 = 60_000;

/// Smallest and largest accepted number of fractional coefficient bits in Q31 tables.
///
/// At least one integer bit is needed (|a1| up to 2 for poles near z = 1 needs two), and
/// `f ≤ 30` keeps `2^f` an `i32`.
pub const Q31_FRAC_BITS_RANGE: core::ops::RangeInclusive<u8> = 1..=30;

/// Bound on `|b0|+|b1|+|b2|+|a1|+|a2|` of a Q31 section (exclusive), so that the `i64`
/// accumulator `Σ cᵢ·xᵢ` with `|xᵢ| ≤ 2^31` plus the fed-back error `< 2^f` stays below `2^63`.
pub const Q31_COEFF_ABS_SUM_LIMIT: i64 = 1 << 32;

/// 2^31, the Q31 full scale as an integer count, as a float.
const Q31_COUNTS: f64 = 2_147_483_648.0;

/// The largest accepted Q31 full-scale value ([`Q31Tables::input_full_scale`],
/// [`Q31Tables::output_full_scale`]): `f32::MAX`.
///
/// The Q31 runtime's physical type is `f32`, so a full-scale signal must be a finite `f32`;
/// then the scale factors `full_scale / 2^31` and `2^31 / full_scale` are finite normal
/// `f32`s too, and every Q31 value converts back to a finite physical value (the largest,
/// `±2^31 · (full_scale / 2^31)`, is at most `f32::MAX`). A larger full scale makes
/// `full_scale / 2^31` overflow to infinity in `f32`, and the output conversion turns every
/// u into ±∞ or, for u = 0, NaN.
pub const Q31_FULL_SCALE_MAX: f64 = f32::MAX as f64;

/// The smallest accepted Q31 full-scale value: `2^31 · f32::MIN_POSITIVE` (≈ 2.5e-29), so
/// that one LSB, `full_scale / 2^31`, is a normal `f32` (a subnormal scale factor keeps only
/// a few significant bits) and `2^31 / full_scale` is finite.
pub const Q31_FULL_SCALE_MIN: f64 = Q31_COUNTS * f32::MIN_POSITIVE as f64;

/// The number format the runtime should execute the set in.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum NumberFormat {
    /// IEEE single precision: [`Section`] values rounded to f32.
    F32,
    /// IEEE double precision: [`Section`] values as they are.
    F64,
    /// Fixed point: the integer tables in [`CoefficientSet::q31`].
    Q31,
}

impl fmt::Display for NumberFormat {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            NumberFormat::F32 => "f32",
            NumberFormat::F64 => "f64",
            NumberFormat::Q31 => "q31",
        })
    }
}

/// One float section in the crate's sign convention (see the [module docs](self)).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Section {
    /// Numerator coefficient of z⁰.
    pub b0: f64,
    /// Numerator coefficient of z⁻¹.
    pub b1: f64,
    /// Numerator coefficient of z⁻².
    pub b2: f64,
    /// Denominator coefficient of z⁻¹ (the z⁰ coefficient is 1).
    pub a1: f64,
    /// Denominator coefficient of z⁻².
    pub a2: f64,
}

impl Section {
    /// The pass-through section H(z) = 1.
    pub const IDENTITY: Section = Section::new(1.0, 0.0, 0.0, 0.0, 0.0);

    /// A section from its five coefficients, in the crate's sign convention.
    pub const fn new(b0: f64, b1: f64, b2: f64, a1: f64, a2: f64) -> Self {
        Section { b0, b1, b2, a1, a2 }
    }

    /// The five coefficients `[b0, b1, b2, a1, a2]`.
    pub const fn to_array(&self) -> [f64; 5] {
        [self.b0, self.b1, self.b2, self.a1, self.a2]
    }

    /// H(1) = (b0 + b1 + b2) / (1 + a1 + a2); infinite for an integrator section.
    pub fn dc_gain(&self) -> f64 {
        (self.b0 + self.b1 + self.b2) / ((1.0 + self.a1) + self.a2)
    }

    /// Both poles strictly inside the unit circle (Jury: `|a2| < 1`, `|a1| < 1 + a2`).
    pub fn poles_inside_unit_circle(&self) -> bool {
        self.a2.abs() < 1.0 && self.a1.abs() < 1.0 + self.a2
    }

    /// One pole exactly at z = 1 (`(1 + a1) + a2 == 0` in f64) and the other, `a2`, strictly
    /// inside the unit circle.
    pub fn is_integrator(&self) -> bool {
        (1.0 + self.a1) + self.a2 == 0.0 && self.a2.abs() < 1.0
    }

    fn is_finite(&self) -> bool {
        self.to_array().iter().all(|c| c.is_finite())
    }
}

/// A float cascade `gain · H₁(z) · H₂(z) · …`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Cascade {
    /// Overall gain multiplying the product of the sections.
    pub gain: f64,
    /// The sections, applied in list order (the first one sees the cascade's input).
    pub sections: Vec<Section, MAX_SECTIONS>,
}

impl Cascade {
    /// A cascade from a gain and an array of sections; fails to compile in a const item (or
    /// panics at run time) if `M > MAX_SECTIONS`.
    pub const fn from_array<const M: usize>(gain: f64, sections: [Section; M]) -> Self {
        Cascade {
            gain,
            sections: Vec::from_array(sections),
        }
    }

    /// The system is strictly proper in z⁻¹ (no direct feedthrough): the gain or some `b0` is
    /// exactly zero.
    pub fn is_strictly_proper(&self) -> bool {
        self.gain == 0.0 || self.sections.iter().any(|s| s.b0 == 0.0)
    }
}

/// The Smith predictor's internal model (paper, Figure 3).
///
/// `model` is G0(z), the exact ZOH discretisation of the delay-free process B/A; it must be
/// strictly proper (one section with `b0 = 0`, as ZOH gives) and strictly stable. The runtime
/// evaluates it one sample ahead (z·G0) so that ŷ\[k\] is known before u\[k\] is computed.
///
/// The delayed model output is
/// * `delayed_model == None` (T2/ts is an integer): ŷ_delayed\[k\] = ŷ\[k − delay_samples\]; the
///   delay line holds ŷ and needs `delay_samples` entries.
/// * `delayed_model == Some(D)` (fractional T2/ts): ŷ_delayed\[k\] = (D·u)[k − delay_samples],
///   i.e. D is fed with u delayed by `delay_samples` samples; D is the modified z-transform of
///   the fractional part (same poles as G0, one more numerator term). The delay line holds u.
///   If D is strictly proper it needs `delay_samples + 1` entries, otherwise `delay_samples`
///   entries and `delay_samples ≥ 1` (see [`SmithModel::delay_line_len`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SmithModel {
    /// G0(z): the delay-free process model.
    pub model: Cascade,
    /// The model delay T2 in whole samples (floor of T2/ts in the fractional case).
    pub delay_samples: u32,
    /// The fractional-delay model, if T2/ts is not an integer.
    pub delayed_model: Option<Cascade>,
}

impl SmithModel {
    /// The number of delay-line entries the runtime needs for this model, or `None` if the
    /// model needs the current sample's u (a fractional model with feedthrough and zero delay).
    pub fn delay_line_len(&self) -> Option<u32> {
        match &self.delayed_model {
            None => Some(self.delay_samples),
            Some(d) if d.is_strictly_proper() => self.delay_samples.checked_add(1),
            Some(_) if self.delay_samples >= 1 => Some(self.delay_samples),
            Some(_) => None,
        }
    }
}

/// The exact dead-time law's feedback parts (`crate::finite_memory`): with the set's
/// `controller` cascade as M(z),
///
/// ```text
/// x[k] = e[k] − Σ_{i<L} taps[i]·x[k−i] − (R·x)[k − delay_samples],    u[k] = (M·x)[k]
/// ```
///
/// solved for x\[k\] exactly (`taps[0]` multiplies the current x, so the runtime divides by
/// `1 + taps[0]`, which must not vanish; `delay_samples ≥ 1`, so R never sees the current x).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ExactModel {
    /// Π's weights: `taps[i]` multiplies x\[k−i\] (dimensionless, the integrals of the
    /// block's impulse response over the samples' parts of its window).
    pub taps: Vec<f64, MAX_FIR_TAPS>,
    /// R(z): the delayed feedback part with the fractional-delay all-pass folded in.
    pub delayed_feedback: Cascade,
    /// The whole samples N of the model delay before R (≥ 1).
    pub delay_samples: u32,
}

impl ExactModel {
    /// Delay-line entries of x the runtime needs: x\[k−1\] … x\[k−max(L−1, N)\].
    pub fn delay_line_len(&self) -> u32 {
        (self.taps.len().saturating_sub(1) as u32).max(self.delay_samples)
    }
}

/// The exact law's Q31 tables, in the runtime's form (all gains folded in):
///
/// ```text
/// acc = e_gain·e − Σ_{i≥1} taps[i−1]·x[k−i] − 2^f·ρ + err,    x = sat(acc >> f)
/// ```
///
/// with `f = tap_frac_bits`, e in Q31 of the input full scale, x in Q31 of
/// [`ExactQ31::x_full_scale`], `ρ = (R'·x)[k − N]` from the `delayed_feedback` sections
/// (R·g: from x to ρ, both in x's scale) and `g = 1/(1 + w_0)`: `e_gain = g·input/x_full
/// scale`, `taps[i−1] = g·w_i`, in Q(31−f).f. The i64 accumulator keeps the low `f` bits
/// as `err` for the next sample (first-order error feedback, no DC bias), and its bound
/// `|e_gain| + Σ|taps| + 2^f < 2^32` is validated. M runs on x as the Q31 `controller`
/// sections (x/x_full_scale → u/output_full_scale).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ExactQ31 {
    /// Fractional bits f of `e_gain` and `taps`.
    pub tap_frac_bits: u8,
    /// The physical value of x that maps to Q31 full scale (x is in e's unit).
    pub x_full_scale: f64,
    /// `g·input_full_scale/x_full_scale` in Q(31−f).f.
    pub e_gain: i32,
    /// `g·w_i` for i = 1 … L−1, in Q(31−f).f (one fewer than [`ExactModel::taps`]).
    pub taps: Vec<i32, MAX_FIR_TAPS>,
    /// R·g, gain folded in, in the set's `coeff_frac_bits`.
    pub delayed_feedback: Vec<SectionQ31, MAX_SECTIONS>,
}

/// One Q31 section: the same convention as [`Section`], coefficients in Q(31−f).f with
/// `f = Q31Tables::coeff_frac_bits`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct SectionQ31 {
    /// Numerator coefficient of z⁰.
    pub b0: i32,
    /// Numerator coefficient of z⁻¹.
    pub b1: i32,
    /// Numerator coefficient of z⁻².
    pub b2: i32,
    /// Denominator coefficient of z⁻¹.
    pub a1: i32,
    /// Denominator coefficient of z⁻².
    pub a2: i32,
}

impl SectionQ31 {
    /// The five coefficients `[b0, b1, b2, a1, a2]`.
    pub const fn to_array(&self) -> [i32; 5] {
        [self.b0, self.b1, self.b2, self.a1, self.a2]
    }

    /// Both poles strictly inside the unit circle for `f` fractional bits (exact integer Jury
    /// test: `|a2| < 2^f`, `|a1| < 2^f + a2`).
    pub fn poles_inside_unit_circle(&self, frac_bits: u8) -> bool {
        let one = 1i64 << (frac_bits & 31);
        let (a1, a2) = (i64::from(self.a1), i64::from(self.a2));
        a2.abs() < one && a1.abs() < one + a2
    }

    /// One pole exactly at z = 1 (`2^f + a1 + a2 == 0`) and the other strictly inside.
    pub fn is_integrator(&self, frac_bits: u8) -> bool {
        let one = 1i64 << (frac_bits & 31);
        let (a1, a2) = (i64::from(self.a1), i64::from(self.a2));
        one + a1 + a2 == 0 && a2.abs() < one
    }

    fn abs_sum(&self) -> i64 {
        self.to_array().iter().map(|&c| i64::from(c).abs()).sum()
    }
}

/// The fixed-point form of the law.
///
/// The Q31 sections carry the whole gain, including the full-scale ratio: the controller maps
/// e/`input_full_scale` to u/`output_full_scale`, the model maps u/`output_full_scale` to
/// ŷ/`input_full_scale`. There is no separate Q31 gain. The code generator scales the sections
/// so that no node between sections overflows for the stated input range.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Q31Tables {
    /// Fractional bits `f` of every Q31 coefficient in this set: Q(31−f).f (29 = Q2.29).
    pub coeff_frac_bits: u8,
    /// The physical value of r, y (and ŷ) that maps to Q31 full scale (`2^31`), in the
    /// measurement's unit. Physical values beyond ±full scale saturate.
    pub input_full_scale: f64,
    /// The physical value of u that maps to Q31 full scale, in the actuator's unit.
    pub output_full_scale: f64,
    /// The controller C0(z), gain folded in.
    pub controller: Vec<SectionQ31, MAX_SECTIONS>,
    /// G0(z), gain folded in; empty for a plain controller.
    pub model: Vec<SectionQ31, MAX_SECTIONS>,
    /// The fractional-delay model, present iff [`SmithModel::delayed_model`] is.
    pub delayed_model: Option<Vec<SectionQ31, MAX_SECTIONS>>,
    /// The exact law's tables, present iff [`CoefficientSet::exact`] is.
    pub exact: Option<ExactQ31>,
}

/// One discretised law, ready for the runtime.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CoefficientSet {
    /// The format version; [`FORMAT_VERSION`] for sets this crate writes.
    pub version: u16,
    /// A hash of the design the set came from (chosen by hinf), to tell sets apart.
    pub design_hash: u64,
    /// The [plant identity](crate::identity) the set was designed for;
    /// [`NO_IDENTITY`](crate::identity::NO_IDENTITY) when unknown.
    pub plant_identity: u64,
    /// Sample period in seconds.
    pub ts: f64,
    /// The number format the set is meant to run in.
    pub format: NumberFormat,
    /// The controller C0(z) in float form (always present; the reference for every format).
    pub controller: Cascade,
    /// The Smith predictor's model; `None` for a plain feedback controller u = C0(r − y).
    pub smith: Option<SmithModel>,
    /// Lower actuator limit, in the actuator's unit.
    pub u_min: f64,
    /// Upper actuator limit, in the actuator's unit.
    pub u_max: f64,
    /// The integer tables; required when `format` is [`NumberFormat::Q31`].
    pub q31: Option<Q31Tables>,
    /// The exact dead-time law's feedback parts (`controller` is then its M(z)); `None`
    /// for the other laws. Excludes `smith`.
    pub exact: Option<ExactModel>,
}

/// Which cascade of a set a [`SetError`] refers to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CascadeKind {
    /// The controller C0(z).
    Controller,
    /// The Smith model G0(z).
    Model,
    /// The fractional-delay model.
    DelayedModel,
    /// The exact law's delayed feedback R(z).
    DelayedFeedback,
}

impl fmt::Display for CascadeKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            CascadeKind::Controller => "controller",
            CascadeKind::Model => "model",
            CascadeKind::DelayedModel => "delayed model",
            CascadeKind::DelayedFeedback => "exact law's delayed feedback",
        })
    }
}

/// A violated condition in a coefficient set's contents.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SetError {
    /// `version` is not [`FORMAT_VERSION`].
    UnsupportedVersion(u16),
    /// A float field is NaN or infinite.
    NonFinite(&'static str),
    /// `ts` is not positive.
    NonPositiveSampleTime,
    /// `u_min < u_max` does not hold.
    InvalidLimits,
    /// A cascade has no sections.
    EmptyCascade(CascadeKind),
    /// A section has a pole on or outside the unit circle (other than the allowed integrator).
    UnstableSection {
        /// The cascade.
        cascade: CascadeKind,
        /// The section's index in the cascade.
        index: usize,
    },
    /// More than one controller pole at z = 1.
    MultipleIntegrators,
    /// The model G0(z) has direct feedthrough (ZOH models are strictly proper).
    ModelNotStrictlyProper(CascadeKind),
    /// The fractional model needs the current u (feedthrough with zero delay).
    AlgebraicLoop,
    /// The delay line the model needs exceeds the capacity.
    DelayExceedsCapacity {
        /// Entries the model needs.
        needed: u32,
        /// Entries available.
        capacity: u32,
    },
    /// `format` is Q31 but `q31` is `None`.
    MissingQ31Tables,
    /// `coeff_frac_bits` outside [`Q31_FRAC_BITS_RANGE`].
    FracBitsOutOfRange(u8),
    /// A full-scale value is not positive.
    NonPositiveFullScale,
    /// A full-scale value (the field named) is outside
    /// [`Q31_FULL_SCALE_MIN`]`..=`[`Q31_FULL_SCALE_MAX`]: the Q31 runtime's `f32` physical
    /// units cannot carry it.
    FullScaleOutOfRange(&'static str),
    /// A Q31 section's coefficient magnitudes sum to [`Q31_COEFF_ABS_SUM_LIMIT`] or more.
    Q31AccumulatorOverflow {
        /// The cascade.
        cascade: CascadeKind,
        /// The section's index in the cascade.
        index: usize,
    },
    /// The Q31 tables' structure (model present, delayed model present) differs from the
    /// float form.
    Q31StructureMismatch,
    /// A set carries both a Smith model and the exact law.
    ExactWithSmith,
    /// The exact law has no FIR taps.
    ExactNoTaps,
    /// The exact law's loop cannot be solved for x\[k\]: `1 + taps[0] == 0`, or
    /// `delay_samples == 0` (R would need the current x).
    ExactAlgebraicLoop,
    /// The exact law's Q31 accumulator bound `|e_gain| + Σ|taps| + 2^f < 2^32` fails.
    ExactQ31AccumulatorOverflow,
}

impl fmt::Display for SetError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SetError::UnsupportedVersion(v) => {
                write!(
                    f,
                    "format version {v} is not the supported {FORMAT_VERSION}"
                )
            }
            SetError::NonFinite(field) => write!(f, "{field} is not finite"),
            SetError::NonPositiveSampleTime => f.write_str("ts must be positive"),
            SetError::InvalidLimits => f.write_str("u_min must be less than u_max"),
            SetError::EmptyCascade(c) => write!(f, "the {c} has no sections"),
            SetError::UnstableSection { cascade, index } => write!(
                f,
                "{cascade} section {index} has a pole on or outside the unit circle"
            ),
            SetError::MultipleIntegrators => {
                f.write_str("the controller has more than one pole at z = 1")
            }
            SetError::ModelNotStrictlyProper(c) => {
                write!(
                    f,
                    "the {c} must be strictly proper (some section with b0 = 0)"
                )
            }
            SetError::AlgebraicLoop => f.write_str(
                "the delayed model has feedthrough and the delay is zero (algebraic loop)",
            ),
            SetError::DelayExceedsCapacity { needed, capacity } => write!(
                f,
                "the model needs {needed} delay-line entries, capacity is {capacity}"
            ),
            SetError::MissingQ31Tables => {
                f.write_str("format is q31 but the Q31 tables are missing")
            }
            SetError::FracBitsOutOfRange(b) => write!(
                f,
                "coeff_frac_bits {b} outside {}..={}",
                Q31_FRAC_BITS_RANGE.start(),
                Q31_FRAC_BITS_RANGE.end()
            ),
            SetError::NonPositiveFullScale => f.write_str("Q31 full-scale values must be positive"),
            SetError::FullScaleOutOfRange(field) => write!(
                f,
                "{field} is outside {Q31_FULL_SCALE_MIN:.3e}..={Q31_FULL_SCALE_MAX:.3e}: the Q31 \
                 runtime's physical type is f32, so a full-scale value must be a finite f32 and \
                 one LSB (full scale / 2^31) a normal one"
            ),
            SetError::Q31AccumulatorOverflow { cascade, index } => write!(
                f,
                "{cascade} Q31 section {index}: coefficient magnitudes sum to 2^32 or more"
            ),
            SetError::Q31StructureMismatch => {
                f.write_str("the Q31 tables' structure differs from the float form")
            }
            SetError::ExactWithSmith => {
                f.write_str("a set cannot carry both a Smith model and the exact law")
            }
            SetError::ExactNoTaps => f.write_str("the exact law has no FIR taps"),
            SetError::ExactAlgebraicLoop => f.write_str(
                "the exact law's loop has no solution for x[k]: 1 + taps[0] = 0 or delay_samples = 0",
            ),
            SetError::ExactQ31AccumulatorOverflow => f.write_str(
                "the exact law's Q31 taps: |e_gain| + Σ|taps| + 2^f must be below 2^32",
            ),
        }
    }
}

impl core::error::Error for SetError {}

fn check_finite(x: f64, field: &'static str) -> Result<(), SetError> {
    if x.is_finite() {
        Ok(())
    } else {
        Err(SetError::NonFinite(field))
    }
}

fn check_full_scale(x: f64, field: &'static str) -> Result<(), SetError> {
    if (Q31_FULL_SCALE_MIN..=Q31_FULL_SCALE_MAX).contains(&x) {
        Ok(())
    } else {
        Err(SetError::FullScaleOutOfRange(field))
    }
}

fn check_cascade(c: &Cascade, kind: CascadeKind, field: &'static str) -> Result<(), SetError> {
    check_finite(c.gain, field)?;
    if c.sections.is_empty() {
        return Err(SetError::EmptyCascade(kind));
    }
    let mut integrators = 0usize;
    for (index, s) in c.sections.iter().enumerate() {
        if !s.is_finite() {
            return Err(SetError::NonFinite(field));
        }
        if s.poles_inside_unit_circle() {
            continue;
        }
        if kind == CascadeKind::Controller && s.is_integrator() {
            integrators += 1;
            continue;
        }
        return Err(SetError::UnstableSection {
            cascade: kind,
            index,
        });
    }
    if integrators > 1 {
        return Err(SetError::MultipleIntegrators);
    }
    Ok(())
}

fn check_q31_cascade(c: &[SectionQ31], kind: CascadeKind, frac_bits: u8) -> Result<(), SetError> {
    if c.is_empty() {
        return Err(SetError::EmptyCascade(kind));
    }
    let mut integrators = 0usize;
    for (index, s) in c.iter().enumerate() {
        if s.abs_sum() >= Q31_COEFF_ABS_SUM_LIMIT {
            return Err(SetError::Q31AccumulatorOverflow {
                cascade: kind,
                index,
            });
        }
        if s.poles_inside_unit_circle(frac_bits) {
            continue;
        }
        if kind == CascadeKind::Controller && s.is_integrator(frac_bits) {
            integrators += 1;
            continue;
        }
        return Err(SetError::UnstableSection {
            cascade: kind,
            index,
        });
    }
    if integrators > 1 {
        return Err(SetError::MultipleIntegrators);
    }
    Ok(())
}

/// Delay-line entries a Q31 model needs (the same rule as [`SmithModel::delay_line_len`]).
fn q31_delay_line_len(delay: u32, delayed: Option<&[SectionQ31]>) -> Option<u32> {
    match delayed {
        None => Some(delay),
        Some(d) if d.iter().any(|s| s.b0 == 0) => delay.checked_add(1),
        Some(_) if delay >= 1 => Some(delay),
        Some(_) => None,
    }
}

impl CoefficientSet {
    /// Checks every condition the runtime relies on, with the documented
    /// [`MAX_DELAY_SAMPLES`] as the delay-line capacity.
    pub fn validate(&self) -> Result<(), SetError> {
        self.validate_with_capacity(MAX_DELAY_SAMPLES)
    }

    /// Checks every condition the runtime relies on: version; all floats finite; `ts > 0`;
    /// `u_min < u_max`; non-empty cascades; every section stable except one controller
    /// integrator at exactly z = 1; the model strictly proper; the delay line the model needs
    /// (see [`SmithModel::delay_line_len`]) at most `capacity` entries; and, when the Q31 tables
    /// are present (required for [`NumberFormat::Q31`]), their frac bits, full scales
    /// (positive, within [`Q31_FULL_SCALE_MIN`]`..=`[`Q31_FULL_SCALE_MAX`]), accumulator
    /// bound, stability and structure.
    pub fn validate_with_capacity(&self, capacity: u32) -> Result<(), SetError> {
        if self.version != FORMAT_VERSION {
            return Err(SetError::UnsupportedVersion(self.version));
        }
        check_finite(self.ts, "ts")?;
        if self.ts <= 0.0 {
            return Err(SetError::NonPositiveSampleTime);
        }
        check_finite(self.u_min, "u_min")?;
        check_finite(self.u_max, "u_max")?;
        if self.u_min >= self.u_max {
            return Err(SetError::InvalidLimits);
        }
        check_cascade(&self.controller, CascadeKind::Controller, "controller")?;
        if let Some(smith) = &self.smith {
            check_cascade(&smith.model, CascadeKind::Model, "model")?;
            if !smith.model.is_strictly_proper() {
                return Err(SetError::ModelNotStrictlyProper(CascadeKind::Model));
            }
            if let Some(d) = &smith.delayed_model {
                check_cascade(d, CascadeKind::DelayedModel, "delayed model")?;
            }
            let needed = smith.delay_line_len().ok_or(SetError::AlgebraicLoop)?;
            if needed > capacity {
                return Err(SetError::DelayExceedsCapacity { needed, capacity });
            }
        }
        if let Some(x) = &self.exact {
            if self.smith.is_some() {
                return Err(SetError::ExactWithSmith);
            }
            let w0 = *x.taps.first().ok_or(SetError::ExactNoTaps)?;
            if !x.taps.iter().all(|w| w.is_finite()) {
                return Err(SetError::NonFinite("taps"));
            }
            if 1.0 + w0 == 0.0 || x.delay_samples == 0 {
                return Err(SetError::ExactAlgebraicLoop);
            }
            check_cascade(
                &x.delayed_feedback,
                CascadeKind::DelayedFeedback,
                "delayed feedback",
            )?;
            let needed = x.delay_line_len();
            if needed > capacity {
                return Err(SetError::DelayExceedsCapacity { needed, capacity });
            }
        }
        match (&self.q31, self.format) {
            (None, NumberFormat::Q31) => Err(SetError::MissingQ31Tables),
            (None, _) => Ok(()),
            (Some(q), _) => self.validate_q31(q, capacity),
        }
    }

    fn validate_q31(&self, q: &Q31Tables, capacity: u32) -> Result<(), SetError> {
        if !Q31_FRAC_BITS_RANGE.contains(&q.coeff_frac_bits) {
            return Err(SetError::FracBitsOutOfRange(q.coeff_frac_bits));
        }
        check_finite(q.input_full_scale, "input_full_scale")?;
        check_finite(q.output_full_scale, "output_full_scale")?;
        if q.input_full_scale <= 0.0 || q.output_full_scale <= 0.0 {
            return Err(SetError::NonPositiveFullScale);
        }
        check_full_scale(q.input_full_scale, "input_full_scale")?;
        check_full_scale(q.output_full_scale, "output_full_scale")?;
        let f = q.coeff_frac_bits;
        check_q31_cascade(&q.controller, CascadeKind::Controller, f)?;
        match (&self.exact, &q.exact) {
            (None, None) => {}
            (Some(x), Some(xq)) => {
                if !Q31_FRAC_BITS_RANGE.contains(&xq.tap_frac_bits) {
                    return Err(SetError::FracBitsOutOfRange(xq.tap_frac_bits));
                }
                check_finite(xq.x_full_scale, "x_full_scale")?;
                if xq.x_full_scale <= 0.0 {
                    return Err(SetError::NonPositiveFullScale);
                }
                check_full_scale(xq.x_full_scale, "x_full_scale")?;
                if xq.taps.len() + 1 != x.taps.len() {
                    return Err(SetError::Q31StructureMismatch);
                }
                let sum = xq
                    .taps
                    .iter()
                    .chain(core::iter::once(&xq.e_gain))
                    .map(|&c| i64::from(c).abs())
                    .sum::<i64>()
                    + (1i64 << xq.tap_frac_bits);
                if sum >= Q31_COEFF_ABS_SUM_LIMIT {
                    return Err(SetError::ExactQ31AccumulatorOverflow);
                }
                check_q31_cascade(&xq.delayed_feedback, CascadeKind::DelayedFeedback, f)?;
            }
            _ => return Err(SetError::Q31StructureMismatch),
        }
        match &self.smith {
            None => {
                if !q.model.is_empty() || q.delayed_model.is_some() {
                    return Err(SetError::Q31StructureMismatch);
                }
            }
            Some(smith) => {
                if smith.delayed_model.is_some() != q.delayed_model.is_some() {
                    return Err(SetError::Q31StructureMismatch);
                }
                check_q31_cascade(&q.model, CascadeKind::Model, f)?;
                if !q.model.iter().any(|s| s.b0 == 0) {
                    return Err(SetError::ModelNotStrictlyProper(CascadeKind::Model));
                }
                if let Some(d) = &q.delayed_model {
                    check_q31_cascade(d, CascadeKind::DelayedModel, f)?;
                }
                let needed = q31_delay_line_len(smith.delay_samples, q.delayed_model.as_deref())
                    .ok_or(SetError::AlgebraicLoop)?;
                if needed > capacity {
                    return Err(SetError::DelayExceedsCapacity { needed, capacity });
                }
            }
        }
        Ok(())
    }
}
