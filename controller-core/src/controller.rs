//! The control laws: a plain feedback [`Controller`] and the [`SmithPredictor`].
//!
//! Configuration is split from state, as in idsp: [`Controller`] and [`SmithPredictor`] hold
//! only coefficients and limits (plain `Copy` data, shareable across channels, swappable);
//! [`ControllerState`] and [`SmithState`] hold the section histories, the delay line and the
//! [`Status`] counters. Every type is generic over the number format [`Kernel`]
//! ([`F32`](crate::kernel::F32), [`F64`](crate::kernel::F64), [`Q31`](crate::kernel::Q31))
//! and over the number of sections (`NC` controller, `NM` model, `ND` delayed model); a set
//! with fewer sections is padded with pass-through sections, more is an error.
//!
//! # The law and its anti-windup
//!
//! The controller C0(z) has (at most) one pole at z = 1. It is run in the "feedback of the
//! saturated output" form (Åström & Wittenmark's anti-windup for a general linear controller,
//! with the observer polynomial equal to C0's denominator with its integrator pole moved to a
//! tracking pole ρ):
//!
//! ```text
//! v[k] = C0'(z)·e[k] + w[k],    C0'(z) = C0(z)·(1 − z⁻¹)/(1 − ρz⁻¹)   (stable: no pole at 1)
//! u[k] = clamp(v[k], u_min, u_max)
//! w[k+1] = ρ·w[k] + (1 − ρ)·u[k]                                       (anti-windup on)
//! w[k+1] = ρ·w[k] + (1 − ρ)·v[k]                                       (anti-windup off)
//! ```
//!
//! Unsaturated, both give v = C0'e/(1 − (1 − ρ)z⁻¹/(1 − ρz⁻¹)) = C0(z)·e exactly: the
//! integrator is the positive feedback loop around the lag. Saturated, the loop is opened at
//! the limit, so with anti-windup every state stays bounded (C0' and the lag are stable) and
//! the law leaves the limit as soon as the error asks for it. With anti-windup off, the loop
//! keeps integrating v: the classic windup. In Q31, ρ and 1 − ρ are quantised to sum to exactly
//! 2^f, so the integrator stays exact. ρ = 0 is the velocity form
//! u\[k\] = clamp(u\[k−1\] + C0(z)(1 − z⁻¹)e\[k\]).
//!
//! # The Smith predictor (paper, Figure 3)
//!
//! `u = C0(r − y − (ŷ − ŷ_delayed))`, with ŷ = G0(z)·u (the saturated u the actuator gets) and
//! ŷ_delayed as documented on [`SmithModel`](crate::coefficients::SmithModel). Per sample, in
//! this order: ŷ\[k\] (computed one step ahead), ŷ_delayed\[k\] from the delay line (integer delay)
//! or from the delayed model fed with the delay line (fractional), `e = (r − y) − (ŷ − ŷ_d)`,
//! the law above, then the model is advanced with u\[k\] to give ŷ\[k+1\].
//!
//! # The specialised step
//!
//! A Smith predictor with an integer delay and the default anti-windup (ρ = 0, on) takes a
//! step without run-time choices: w is the held u (the tracking lag's state is not written;
//! the general step and the swap set it from u before they read it), the delay line is read
//! and written in one go with a masked index (power-of-two capacities), the coefficient shift
//! is a constant. One compare selects it: the configuration holds the delay-line lag when it
//! qualifies (and the shift is Q2.29) and `u32::MAX` otherwise, checked against the state's
//! capacity. Clamping and the saturation count run out of line behind the two compares the
//! clamp needs anyway. It is the same arithmetic as the general step, so the results are
//! identical bit for bit; any other configuration, and a rejected sample, takes the general
//! step. In every cascade, section i + 1 reads its input history from section i's output
//! history (as idsp's cascades do) instead of keeping a copy.
//!
//! On the Cortex-M7 the Q31 step of the paper's design (2 controller sections + 1 model
//! section, 128-entry delay line) takes 92.6 instructions (`tests/tests/qemu.rs`, which
//! asserts the budget of 100).
//!
//! # Bad samples
//!
//! A NaN or infinite r or y is rejected: the previous u is returned again, the controller and
//! tracking states are not touched, the Smith model and delay line advance with the held u (the
//! actuator really holds it), and [`Status::rejected`] counts it. No input panics.
//!
//! # Bumpless coefficient change
//!
//! [`SmithPredictor::step_swap`] / [`Controller::step_swap`] are a step that installs a new
//! configuration (built from a validated [`CoefficientSet`], e.g. from a blob) into the running
//! state. DF1 keeps only past inputs and outputs, so the section histories stay meaningful under
//! the new coefficients. In the swap step the error e is fed to both laws; the tracking state w
//! (the integrator) is offset by the difference of their outputs, so u equals what the old law
//! would have given, exactly in f64/f32 up to one rounding and within 1 LSB in Q31 (tested), and
//! the new law continues from there without a jump. Between Smith models of different kinds
//! (integer ↔ fractional delay) the delay line is refilled with the current value.
//!
//! # Example
//!
//! ```
//! use controller_core::coefficients::*;
//! use controller_core::controller::{Controller, ControllerState, Options};
//! use controller_core::kernel::F64;
//! // C0(z) = 0.1 / (1 − z⁻¹): a pure integrator.
//! let set = CoefficientSet {
//!     exact: None,
//!     version: FORMAT_VERSION, design_hash: 0, plant_identity: 0, ts: 0.1, format: NumberFormat::F64,
//!     controller: Cascade::from_array(0.1, [Section::new(1.0, 0.0, 0.0, -1.0, 0.0)]),
//!     smith: None, u_min: -1.0, u_max: 1.0, q31: None,
//! };
//! let c = Controller::<F64, 1>::new(&set, Options::default()).unwrap();
//! let mut s = ControllerState::new(&c);
//! assert!((c.step(&mut s, 1.0, 0.0) - 0.1).abs() < 1e-15);
//! assert!((c.step(&mut s, 1.0, 0.0) - 0.2).abs() < 1e-15);
//! assert_eq!(c.step(&mut s, f64::NAN, 0.0), c.step(&mut s, 1.0, 1.0)); // held, then e = 0
//! assert_eq!(s.status().rejected, 1);
//! ```

use core::fmt;

use crate::coefficients::{CoefficientSet, MAX_DELAY_SAMPLES, SetError};
use crate::delay::DelayLine;
use crate::kernel::{Kernel, Tables};

/// Default tracking pole ρ of the anti-windup loop: 0, the velocity form
/// `u[k] = clamp(u[k−1] + C0(z)(1 − z⁻¹)e[k])`. It released fastest in the windup test
/// (tests/windup.rs; ρ = 0.5 and 0.9 were within a few per cent, ρ → 1 approaches windup) and
/// the tracking loop then costs no arithmetic.
pub const DEFAULT_TRACKING_POLE: f64 = 0.0;

/// Runtime options not carried by the coefficient set.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Options {
    /// Feed the saturated u (true) or the unsaturated v (false: windup) to the tracking loop.
    pub anti_windup: bool,
    /// The tracking pole ρ, `0 ≤ ρ < 1`.
    pub tracking_pole: f64,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            anti_windup: true,
            tracking_pole: DEFAULT_TRACKING_POLE,
        }
    }
}

/// Why a runtime configuration or state could not be built.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ConfigError {
    /// The coefficient set violates a condition.
    Set(SetError),
    /// The set has more sections than the type holds.
    TooManySections {
        /// Sections in the set.
        needed: usize,
        /// Sections the type holds.
        capacity: usize,
    },
    /// The set has no Smith model but a [`SmithPredictor`] was asked for (or vice versa for
    /// a swap).
    NoSmithModel,
    /// The delay line the model needs is longer than the state's.
    DelayExceedsCapacity {
        /// Entries needed.
        needed: u32,
        /// Entries the state holds.
        capacity: usize,
    },
    /// The tracking pole is not in `[0, 1)`.
    InvalidTrackingPole,
    /// A swap between Q31 laws with different full-scale values (the state would be
    /// reinterpreted).
    ScaleMismatch,
}

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ConfigError::Set(e) => write!(f, "invalid coefficient set: {e}"),
            ConfigError::TooManySections { needed, capacity } => {
                write!(
                    f,
                    "{needed} sections do not fit the runtime type's {capacity}"
                )
            }
            ConfigError::NoSmithModel => f.write_str("the set has no Smith model"),
            ConfigError::DelayExceedsCapacity { needed, capacity } => write!(
                f,
                "the model needs {needed} delay-line entries, the state holds {capacity}"
            ),
            ConfigError::InvalidTrackingPole => f.write_str("the tracking pole must be in [0, 1)"),
            ConfigError::ScaleMismatch => {
                f.write_str("a Q31 swap needs the same full-scale values")
            }
        }
    }
}

impl core::error::Error for ConfigError {}

impl From<SetError> for ConfigError {
    fn from(e: SetError) -> Self {
        ConfigError::Set(e)
    }
}

/// Counters for the loop, readable without allocation.
///
/// The counters wrap at 2^32 (about 50 days at 1 kHz).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[repr(C)]
pub struct Status {
    /// Steps taken (including rejected ones).
    pub steps: u32,
    /// Steps whose u was clamped to u_min or u_max.
    pub saturated: u32,
    /// Steps with a NaN or infinite r or y, or (floats only) an internal overflow from huge
    /// finite inputs; u was held.
    pub rejected: u32,
}

/// The controller part shared by both laws: C0' sections, the tracking lag and limits.
///
/// `repr(C)`: u_min and its span sit side by side (one double-word load).
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C)]
struct Law<K: Kernel, const NC: usize> {
    sections: [K::Section; NC],
    tracking: K::Section,
    u_min: K::Signal,
    /// [`Kernel::limit_span`] of the limits.
    u_span: u32,
    u_max: K::Signal,
    anti_windup: bool,
    feedthrough: f64,
    /// The Q31 coefficient shift (0 for floats): selects a step compiled for it.
    shift: u32,
}

/// The state of [`Law`].
#[derive(Clone, Copy, Debug, PartialEq)]
struct LawState<K: Kernel, const NC: usize> {
    sections: [K::State; NC],
    /// The tracking lag's history; its last output is w\[k\] (computed one step ahead).
    tracking: K::State,
}

impl<K: Kernel, const NC: usize> LawState<K, NC> {
    fn new() -> Self {
        LawState {
            sections: [K::State::default(); NC],
            tracking: K::State::default(),
        }
    }
}

fn fill<K: Kernel, const N: usize>(
    list: &[K::Section],
    frac_bits: u32,
) -> Result<[K::Section; N], ConfigError> {
    if list.len() > N {
        return Err(ConfigError::TooManySections {
            needed: list.len(),
            capacity: N,
        });
    }
    let mut out = [K::identity(frac_bits); N];
    for (o, s) in out.iter_mut().zip(list) {
        *o = *s;
    }
    Ok(out)
}

pub(crate) fn check_options(o: &Options) -> Result<(), ConfigError> {
    if o.tracking_pole.is_finite() && (0.0..1.0).contains(&o.tracking_pole) {
        Ok(())
    } else {
        Err(ConfigError::InvalidTrackingPole)
    }
}

#[inline(always)]
fn cascade<K: Kernel, const N: usize, const F: u32>(
    c: &[K::Section; N],
    s: &mut [K::State; N],
    x: K::Signal,
) -> K::Signal {
    K::cascade::<N, F>(c, s, x)
}

impl<K: Kernel, const NC: usize> Law<K, NC> {
    fn new(t: &Tables<K>, o: &Options) -> Result<Self, ConfigError> {
        Ok(Law {
            sections: fill::<K, NC>(&t.controller, K::frac_bits(t))?,
            tracking: t.tracking,
            u_min: t.u_min,
            u_span: K::limit_span(t.u_min, t.u_max),
            u_max: t.u_max,
            anti_windup: o.anti_windup,
            feedthrough: t.feedthrough,
            shift: K::frac_bits(t),
        })
    }

    /// v = C0'e + w, u = clamp(v), advance the tracking lag.
    #[inline]
    fn step<const F: u32>(
        &self,
        s: &mut LawState<K, NC>,
        e: K::Signal,
        u_prev: K::Signal,
    ) -> Outcome<K> {
        let x = cascade::<K, NC, F>(&self.sections, &mut s.sections, e);
        self.finish(s, K::add(x, K::last_output(&s.tracking)), u_prev)
    }

    /// Clamps v and advances the tracking lag with u (anti-windup) or v. A non-finite v (a
    /// float overflow from huge but finite inputs) restarts the law from u_prev: the
    /// sections are cleared and w set to u_prev, so the next u continues from the held value.
    #[inline]
    fn finish(&self, s: &mut LawState<K, NC>, v: K::Signal, u_prev: K::Signal) -> Outcome<K> {
        if !K::valid(v) {
            *s = LawState::new();
            K::offset_output(&mut s.tracking, u_prev);
            return Outcome {
                u: u_prev,
                saturated: false,
                fault: true,
            };
        }
        let (u, saturated) = K::clamp(v, self.u_min, self.u_max);
        let fed_back = if self.anti_windup { u } else { v };
        K::lag(&self.tracking, &mut s.tracking, fed_back);
        Outcome {
            u,
            saturated,
            fault: false,
        }
    }

    /// One step that installs `new`: v is what the old law gives for this e, the new law's
    /// sections take e into their history, and w (the lag's last output) is offset by the
    /// difference, so u is continuous and the new law continues from there.
    fn step_swap(
        &mut self,
        s: &mut LawState<K, NC>,
        new: &Self,
        e: K::Signal,
        u_prev: K::Signal,
    ) -> Outcome<K> {
        let w = K::last_output(&s.tracking);
        let mut probe = s.sections;
        let v_old = K::add(cascade::<K, NC, 0>(&self.sections, &mut probe, e), w);
        *self = *new;
        let v_new = K::add(cascade::<K, NC, 0>(&self.sections, &mut s.sections, e), w);
        let delta = K::sub(v_old, v_new);
        K::offset_output(&mut s.tracking, delta);
        self.finish(s, K::add(v_new, delta), u_prev)
    }
}

/// What one step of the law gave.
struct Outcome<K: Kernel> {
    u: K::Signal,
    saturated: bool,
    /// The sample was unusable (non-finite input or internal float overflow); u is held.
    fault: bool,
}

/// Clamps a `v` outside `[lo, hi]` and counts the saturated step: out of line, so the
/// common path pays only the compares.
#[cold]
#[inline(never)]
fn saturate<T: PartialOrd>(status: &mut Status, v: T, lo: T, hi: T) -> T {
    status.saturated = status.saturated.wrapping_add(1);
    if v > hi { hi } else { lo }
}

/// Clamps v to `[lo, hi]` (`span` = [`Kernel::limit_span`] of them, v not NaN): one range
/// test inline, the clamp and the saturation count out of line; the flag says it clamped.
/// Shared by the Smith step and the exact law.
#[inline(always)]
pub(crate) fn limit<K: Kernel>(
    status: &mut Status,
    v: K::Signal,
    lo: K::Signal,
    hi: K::Signal,
    span: u32,
) -> (K::Signal, bool) {
    if K::within(v, lo, hi, span) {
        (v, false)
    } else {
        (saturate(status, v, lo, hi), true)
    }
}

impl Status {
    #[inline]
    fn count<K: Kernel>(&mut self, o: &Outcome<K>) {
        self.steps = self.steps.wrapping_add(1);
        self.saturated = self.saturated.wrapping_add(u32::from(o.saturated));
        self.rejected = self.rejected.wrapping_add(u32::from(o.fault));
    }
}

/// A plain feedback controller u = C0(r − y), saturated, with anti-windup.
///
/// Configuration only (plain `Copy` data); the history is in [`ControllerState`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Controller<K: Kernel, const NC: usize> {
    law: Law<K, NC>,
    scale: K::Scale,
}

/// The history of a [`Controller`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ControllerState<K: Kernel, const NC: usize> {
    law: LawState<K, NC>,
    u_prev: K::Signal,
    status: Status,
}

impl<K: Kernel, const NC: usize> ControllerState<K, NC> {
    /// A zero state (all histories 0, u = 0) for `c`.
    pub fn new(_c: &Controller<K, NC>) -> Self {
        ControllerState {
            law: LawState::new(),
            u_prev: K::Signal::default(),
            status: Status::default(),
        }
    }

    /// The counters.
    pub fn status(&self) -> &Status {
        &self.status
    }

    /// The last output u, in signal units.
    pub fn last_output(&self) -> K::Signal {
        self.u_prev
    }
}

impl<K: Kernel, const NC: usize> Controller<K, NC> {
    /// Validates `set` and builds the configuration (a Smith model in the set is ignored).
    pub fn new(set: &CoefficientSet, options: Options) -> Result<Self, ConfigError> {
        check_options(&options)?;
        let t = K::tables(set, MAX_DELAY_SAMPLES, options.tracking_pole)?;
        Ok(Controller {
            law: Law::new(&t, &options)?,
            scale: t.scale,
        })
    }

    /// One step in physical units: r and y in, u out.
    #[inline]
    pub fn step(&self, s: &mut ControllerState<K, NC>, r: K::Phys, y: K::Phys) -> K::Phys {
        let u = match (K::input(&self.scale, r), K::input(&self.scale, y)) {
            (Some(r), Some(y)) => self.step_valid(s, r, y),
            _ => self.reject(s),
        };
        K::output(&self.scale, u)
    }

    /// One step in signal units (Q31 integers for [`Q31`](crate::kernel::Q31)); non-finite
    /// float signals are rejected as in [`Controller::step`].
    #[inline]
    pub fn step_signal(
        &self,
        s: &mut ControllerState<K, NC>,
        r: K::Signal,
        y: K::Signal,
    ) -> K::Signal {
        if K::valid(r) && K::valid(y) {
            self.step_valid(s, r, y)
        } else {
            self.reject(s)
        }
    }

    #[inline]
    fn step_valid(&self, s: &mut ControllerState<K, NC>, r: K::Signal, y: K::Signal) -> K::Signal {
        if !K::SHIFTED {
            return self.step_fixed::<0>(s, r, y);
        }
        match self.law.shift {
            28 => self.step_fixed::<28>(s, r, y),
            29 => self.step_fixed::<29>(s, r, y),
            30 => self.step_fixed::<30>(s, r, y),
            _ => self.step_fixed::<0>(s, r, y),
        }
    }

    /// A step compiled for coefficient shift `F` (0: the sections' own shift).
    #[inline]
    fn step_fixed<const F: u32>(
        &self,
        s: &mut ControllerState<K, NC>,
        r: K::Signal,
        y: K::Signal,
    ) -> K::Signal {
        let e = K::smith_error(r, y, K::Signal::default(), K::Signal::default());
        let o = self.law.step::<F>(&mut s.law, e, s.u_prev);
        s.status.count(&o);
        s.u_prev = o.u;
        o.u
    }

    #[cold]
    fn reject(&self, s: &mut ControllerState<K, NC>) -> K::Signal {
        s.status.steps = s.status.steps.wrapping_add(1);
        s.status.rejected = s.status.rejected.wrapping_add(1);
        s.u_prev
    }

    /// The direct feedthrough D = C0(∞) in physical units: the bound on the first-sample jump
    /// of a swap is `|D_new − D_old|·|e|`.
    pub fn feedthrough(&self) -> f64 {
        self.law.feedthrough
    }

    /// One step in physical units that installs `new` bumplessly (see the module docs); on a
    /// rejected sample the swap still happens and u is held.
    pub fn step_swap(
        &mut self,
        s: &mut ControllerState<K, NC>,
        new: &Self,
        r: K::Phys,
        y: K::Phys,
    ) -> Result<K::Phys, ConfigError> {
        if self.scale != new.scale {
            return Err(ConfigError::ScaleMismatch);
        }
        let u = match (K::input(&self.scale, r), K::input(&self.scale, y)) {
            (Some(r), Some(y)) => {
                let e = K::smith_error(r, y, K::Signal::default(), K::Signal::default());
                let o = self.law.step_swap(&mut s.law, &new.law, e, s.u_prev);
                s.status.count(&o);
                s.u_prev = o.u;
                o.u
            }
            _ => {
                *self = *new;
                self.reject(s)
            }
        };
        Ok(K::output(&self.scale, u))
    }
}

/// The Smith predictor per the paper's Figure 3: u = C0(r − y − (ŷ − ŷ_delayed)).
///
/// `NC` controller sections, `NM` model sections, `ND` delayed-model sections (0 unless the
/// model delay is fractional). Configuration only; the history is in [`SmithState`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SmithPredictor<K: Kernel, const NC: usize, const NM: usize, const ND: usize = 0> {
    law: Law<K, NC>,
    model: [K::Section; NM],
    delayed_model: [K::Section; ND],
    fractional: bool,
    delay_len: u32,
    delay_lag: usize,
    scale: K::Scale,
    /// The delay-line lag (delay − 1) of the specialised step (integer delay of at least one
    /// sample, tracking pole 0 with anti-windup, an integrator) when its coefficient shift is
    /// [`COMMON_SHIFT`] (any shift for floats), else [`NO_FAST_STEP`]: one compare against
    /// the state's capacity selects the step.
    common_lag: u32,
    /// The lag of the specialised step for any shift, or [`NO_FAST_STEP`].
    fast_lag: u32,
    /// The coefficient shift of the specialised step (meaningful when `fast_lag` is).
    fast_shift: u32,
}

/// The Q31 coefficient shift whose specialised step is inlined first (Q2.29).
const COMMON_SHIFT: u32 = 29;

/// [`SmithPredictor::fast_lag`] when the general step must be taken.
const NO_FAST_STEP: u32 = u32::MAX;

/// The history of a [`SmithPredictor`] with a delay line of `D` entries.
///
/// `repr(C)`: the delay line's samples start at the state's address (indexed without an
/// offset), u and the step counter sit side by side (one double-word load and store).
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C)]
pub struct SmithState<K: Kernel, const NC: usize, const NM: usize, const ND: usize, const D: usize>
{
    /// ŷ history (integer delay) or u history (fractional delay). First, so that its
    /// samples are indexed from the state's own address.
    line: DelayLine<K::Signal, D>,
    law: LawState<K, NC>,
    model: [K::State; NM],
    delayed_model: [K::State; ND],
    /// ŷ\[k\], computed at the end of the previous step.
    yhat: K::Signal,
    u_prev: K::Signal,
    status: Status,
}

impl<K: Kernel, const NC: usize, const NM: usize, const ND: usize, const D: usize>
    SmithState<K, NC, NM, ND, D>
{
    /// A zero state for `c`; fails if `c`'s model needs more than `D` delay-line entries.
    pub fn new(c: &SmithPredictor<K, NC, NM, ND>) -> Result<Self, ConfigError> {
        if c.delay_len as usize > D {
            return Err(ConfigError::DelayExceedsCapacity {
                needed: c.delay_len,
                capacity: D,
            });
        }
        Ok(SmithState {
            law: LawState::new(),
            model: [K::State::default(); NM],
            delayed_model: [K::State::default(); ND],
            yhat: K::Signal::default(),
            u_prev: K::Signal::default(),
            status: Status::default(),
            line: DelayLine::new(K::Signal::default()),
        })
    }

    /// The counters.
    pub fn status(&self) -> &Status {
        &self.status
    }

    /// The last output u, in signal units.
    pub fn last_output(&self) -> K::Signal {
        self.u_prev
    }

    /// The model prediction ŷ for the next step, in signal units.
    pub fn prediction(&self) -> K::Signal {
        self.yhat
    }
}

impl<K: Kernel, const NC: usize, const NM: usize, const ND: usize> SmithPredictor<K, NC, NM, ND> {
    /// Validates `set` (with [`MAX_DELAY_SAMPLES`]) and builds the configuration.
    pub fn new(set: &CoefficientSet, options: Options) -> Result<Self, ConfigError> {
        check_options(&options)?;
        if set.smith.is_none() {
            return Err(ConfigError::NoSmithModel);
        }
        let t = K::tables(set, MAX_DELAY_SAMPLES, options.tracking_pole)?;
        let fb = K::frac_bits(&t);
        let (fractional, delayed_model) = match &t.delayed_model {
            Some(d) => (true, fill::<K, ND>(d, fb)?),
            None => (false, [K::identity(fb); ND]),
        };
        let law = Law::new(&t, &options)?;
        // ρ = 0 with anti-windup makes the tracking lag w[k+1] = u[k] exactly (in every
        // kernel), so w is the held u and the lag costs nothing.
        let fast = t.delayed_model.is_none()
            && options.anti_windup
            && options.tracking_pole == 0.0
            && K::tracking_is_delay(&t.tracking)
            && t.delay_len >= 1;
        let fast_lag = if fast { t.delay_len - 1 } else { NO_FAST_STEP };
        let common = if K::SHIFTED { COMMON_SHIFT } else { 0 };
        Ok(SmithPredictor {
            common_lag: if law.shift == common {
                fast_lag
            } else {
                NO_FAST_STEP
            },
            fast_lag,
            fast_shift: law.shift,
            law,
            model: fill::<K, NM>(&t.model, fb)?,
            delayed_model,
            fractional,
            delay_len: t.delay_len,
            delay_lag: t.delay_lag,
            scale: t.scale,
        })
    }

    /// Delay-line entries this configuration needs (a [`SmithState`] needs `D` at least this).
    pub fn delay_len(&self) -> u32 {
        self.delay_len
    }

    /// The direct feedthrough D = C0(∞) in physical units (see [`Controller::feedthrough`]).
    pub fn feedthrough(&self) -> f64 {
        self.law.feedthrough
    }

    /// One step in physical units: r and y in, u out.
    #[inline]
    pub fn step<const D: usize>(
        &self,
        s: &mut SmithState<K, NC, NM, ND, D>,
        r: K::Phys,
        y: K::Phys,
    ) -> K::Phys {
        let r = K::input(&self.scale, r);
        let y = K::input(&self.scale, y);
        let u = self.step_inner(s, r.zip(y));
        K::output(&self.scale, u)
    }

    /// One step in signal units (Q31 integers for [`Q31`](crate::kernel::Q31)); non-finite
    /// float signals are rejected as in [`SmithPredictor::step`].
    #[inline]
    pub fn step_signal<const D: usize>(
        &self,
        s: &mut SmithState<K, NC, NM, ND, D>,
        r: K::Signal,
        y: K::Signal,
    ) -> K::Signal {
        let ry = if K::valid(r) && K::valid(y) {
            Some((r, y))
        } else {
            None
        };
        self.step_inner(s, ry)
    }

    /// Dispatches to a step compiled for the Q31 coefficient shift (the common Q1.30, Q2.29,
    /// Q3.28 formats; anything else and floats use the sections' own shift).
    #[inline(always)]
    fn step_inner<const D: usize>(
        &self,
        s: &mut SmithState<K, NC, NM, ND, D>,
        ry: Option<(K::Signal, K::Signal)>,
    ) -> K::Signal {
        let Some((r, y)) = ry else {
            return self.step_rejected(s);
        };
        // Q2.29, the codegen's format whenever the coefficients fit it (|a1| ≤ 2 always
        // does), is tested first and inline, together with the delay fitting the state (one
        // compare); the other shifts take an out-of-line call. (Floats ignore the shift
        // parameter.)
        let lag = self.common_lag as usize;
        if lag < D {
            return self.step_fast::<D, COMMON_SHIFT>(s, r, y, lag);
        }
        self.step_other(r, y, s)
    }

    /// [`SmithPredictor::step_inner`] for a valid sample in all but the common configuration.
    /// (r and y before the state: they stay in the argument registers they came in.)
    #[inline(never)]
    fn step_other<const D: usize>(
        &self,
        r: K::Signal,
        y: K::Signal,
        s: &mut SmithState<K, NC, NM, ND, D>,
    ) -> K::Signal {
        let lag = self.fast_lag as usize;
        if K::SHIFTED && lag < D {
            match self.fast_shift {
                28 => return self.step_fast::<D, 28>(s, r, y, lag),
                30 => return self.step_fast::<D, 30>(s, r, y, lag),
                _ => {}
            }
        }
        self.step_general(s, true, r, y)
    }

    /// [`SmithPredictor::step_inner`] for a rejected sample.
    #[inline(never)]
    fn step_rejected<const D: usize>(&self, s: &mut SmithState<K, NC, NM, ND, D>) -> K::Signal {
        let zero = K::Signal::default();
        self.step_general(s, false, zero, zero)
    }

    /// The general step: any delay model, tracking pole and shift, rejected samples (`valid`
    /// false: r and y are ignored).
    #[inline(never)]
    fn step_general<const D: usize>(
        &self,
        s: &mut SmithState<K, NC, NM, ND, D>,
        valid: bool,
        r: K::Signal,
        y: K::Signal,
    ) -> K::Signal {
        self.sync_tracking(s);
        let ry = if valid { Some((r, y)) } else { None };
        if !K::SHIFTED {
            return self.step_fixed::<D, 0>(s, ry);
        }
        match self.law.shift {
            28 => self.step_fixed::<D, 28>(s, ry),
            29 => self.step_fixed::<D, 29>(s, ry),
            30 => self.step_fixed::<D, 30>(s, ry),
            _ => self.step_fixed::<D, 0>(s, ry),
        }
    }

    /// The specialised step does not write the tracking lag's state (w is u\[k−1\] there):
    /// before anything else reads it, it is set to what the general step would hold.
    #[inline]
    fn sync_tracking<const D: usize>(&self, s: &mut SmithState<K, NC, NM, ND, D>) {
        if self.fast_lag != NO_FAST_STEP {
            K::set_last_output(&mut s.law.tracking, s.u_prev);
        }
    }

    #[inline]
    fn step_fixed<const D: usize, const F: u32>(
        &self,
        s: &mut SmithState<K, NC, NM, ND, D>,
        ry: Option<(K::Signal, K::Signal)>,
    ) -> K::Signal {
        let o = match self.predict::<D, F>(s, ry) {
            Some(e) => self.law.step::<F>(&mut s.law, e, s.u_prev),
            None => Outcome {
                u: s.u_prev,
                saturated: false,
                fault: true,
            },
        };
        s.status.count(&o);
        self.advance::<D, F>(s, o.u);
        o.u
    }

    /// The specialised step (see [`SmithPredictor::common_lag`]) for a valid sample and a
    /// delay-line lag `lag < D`: the same arithmetic as [`SmithPredictor::step_fixed`] in the
    /// same order, with w = u\[k−1\] and none of the general step's run-time choices.
    #[inline(always)]
    fn step_fast<const D: usize, const F: u32>(
        &self,
        s: &mut SmithState<K, NC, NM, ND, D>,
        r: K::Signal,
        y: K::Signal,
        lag: usize,
    ) -> K::Signal {
        let yhat = s.yhat;
        let yhat_delayed = s.line.delay_lag(yhat, lag);
        let e = K::smith_error(r, y, yhat, yhat_delayed);
        let x = cascade::<K, NC, F>(&self.law.sections, &mut s.law.sections, e);
        let (u_prev, steps) = (s.u_prev, s.status.steps);
        let v = K::add(x, u_prev);
        if !K::valid(v) {
            return self.fast_fault(s);
        }
        // The range test is one compare and an untaken branch in Q31 (v is not NaN here);
        // clamping and counting happen out of line.
        let (lo, hi) = (self.law.u_min, self.law.u_max);
        let (u, _) = limit::<K>(&mut s.status, v, lo, hi, self.law.u_span);
        s.u_prev = u;
        s.status.steps = steps.wrapping_add(1);
        s.yhat = cascade::<K, NM, F>(&self.model, &mut s.model, u);
        if !K::valid(s.yhat) {
            self.reset_model(s);
        }
        u
    }

    /// Restarts a model whose output overflowed (floats with absurd limits only).
    #[cold]
    #[inline(never)]
    fn reset_model<const D: usize>(&self, s: &mut SmithState<K, NC, NM, ND, D>) {
        s.model = [K::State::default(); NM];
        s.yhat = K::Signal::default();
    }

    /// The rest of a fast step whose v overflowed (floats only): the law restarts from u_prev.
    #[cold]
    #[inline(never)]
    fn fast_fault<const D: usize>(&self, s: &mut SmithState<K, NC, NM, ND, D>) -> K::Signal {
        let u = s.u_prev;
        s.law = LawState::new();
        K::offset_output(&mut s.law.tracking, u);
        s.status.count(&Outcome::<K> {
            u,
            saturated: false,
            fault: true,
        });
        self.advance::<D, 0>(s, u);
        u
    }

    /// The first half of a step: ŷ, ŷ_delayed, the delay line, and the Smith error (`None`
    /// for a rejected sample).
    #[inline]
    fn predict<const D: usize, const F: u32>(
        &self,
        s: &mut SmithState<K, NC, NM, ND, D>,
        ry: Option<(K::Signal, K::Signal)>,
    ) -> Option<K::Signal> {
        let yhat = s.yhat;
        let yhat_delayed = if self.fractional {
            let u_old = s.line.at(self.delay_lag).unwrap_or_default();
            cascade::<K, ND, F>(&self.delayed_model, &mut s.delayed_model, u_old)
        } else {
            s.line.delay(yhat, self.delay_len as usize).unwrap_or(yhat)
        };
        ry.map(|(r, y)| K::smith_error(r, y, yhat, yhat_delayed))
    }

    /// The second half of a step: remember u, advance the model (and the u delay line).
    #[inline]
    fn advance<const D: usize, const F: u32>(
        &self,
        s: &mut SmithState<K, NC, NM, ND, D>,
        u: K::Signal,
    ) {
        s.u_prev = u;
        s.yhat = cascade::<K, NM, F>(&self.model, &mut s.model, u);
        if !K::valid(s.yhat) {
            // Only reachable with absurd limits (|u| near f32::MAX): restart the model.
            s.model = [K::State::default(); NM];
            s.yhat = K::Signal::default();
        }
        if self.fractional {
            s.line.push(u);
        }
    }

    /// One step in physical units that installs `new` bumplessly (see the module docs): this
    /// step's ŷ and ŷ_delayed come from the old model, u equals what the old law gives, the new
    /// law and model continue from there. On a rejected sample the swap still happens and u is
    /// held.
    pub fn step_swap<const D: usize>(
        &mut self,
        s: &mut SmithState<K, NC, NM, ND, D>,
        new: &Self,
        r: K::Phys,
        y: K::Phys,
    ) -> Result<K::Phys, ConfigError> {
        if self.scale != new.scale {
            return Err(ConfigError::ScaleMismatch);
        }
        if new.delay_len as usize > D {
            return Err(ConfigError::DelayExceedsCapacity {
                needed: new.delay_len,
                capacity: D,
            });
        }
        self.sync_tracking(s);
        let ry = K::input(&self.scale, r).zip(K::input(&self.scale, y));
        let e = self.predict::<D, 0>(s, ry);
        let refill = self.fractional != new.fractional;
        let old_law = self.law;
        *self = *new;
        let o = match e {
            Some(e) => {
                let mut law = old_law;
                law.step_swap(&mut s.law, &new.law, e, s.u_prev)
            }
            None => Outcome {
                u: s.u_prev,
                saturated: false,
                fault: true,
            },
        };
        s.status.count(&o);
        let u = o.u;
        if refill {
            s.line.fill(if self.fractional { u } else { s.yhat });
        }
        self.advance::<D, 0>(s, u);
        Ok(K::output(&self.scale, u))
    }
}
