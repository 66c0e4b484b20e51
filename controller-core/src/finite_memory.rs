//! The exact dead-time law: a finite-memory block as an FIR over the delay line of x, in
//! feedback with a delayed rational part (hinf's `deploy::exact_law`, docs/exact-dead-time.md
//! §9):
//!
//! ```text
//! x[k] = g·(e[k] − Σ_{i=1}^{L−1} w_i·x[k−i] − (R·x)[k−N]),   g = 1/(1 + w_0)
//! u[k] = clamp((M·x)[k], u_min, u_max)
//! ```
//!
//! with `e = r − y`, M(z) the set's `controller` cascade and the FIR taps `w`, R(z) and N ≥ 1
//! from its [`ExactModel`](crate::coefficients::ExactModel). The current sample's tap `w_0`
//! is the algebraic loop through Π; it is solved exactly by the factor g (N ≥ 1: R never sees
//! the current x). Per sample, in this order: x\[k−N\] from the delay line through R, the
//! FIR sum over x\[k−1\] … x\[k−L+1\] (newest first, a fixed order), x\[k\], the delay line
//! pushed, M, the clamp.
//!
//! The floats fold g into R's first section and into the taps once, when the law is built;
//! Q31 reads the folded integers of [`ExactQ31`](crate::coefficients::ExactQ31): an `i64`
//! accumulator with the taps' own fractional bits, saturated to Q31 (never wrapped; the
//! validated bound `|e_gain| + Σ|taps| + 2^f < 2^32` keeps the sum below 2^63), the low bits
//! fed back to the next sample (no DC bias, which the law's integrator would turn into a
//! drift of x).
//!
//! # What is not supported
//!
//! - **Anti-windup.** u is clamped and [`Status::saturated`] counts it, but x carries the
//!   law's integrator (the zero of `1 + Π + z^(−N)·R` at z = 1) and keeps integrating while
//!   u is at a limit: the classic windup. The feedback-of-the-saturated-output form of the
//!   other laws needs C0's integrator as a section, which this structure does not have.
//! - **Bumpless swap** and **preset**: there is no `step_swap`; the runtime façade's preset
//!   of an exact law only resets it.
//!
//! Bad samples are handled as by the other laws: a NaN or infinite r or y holds the previous
//! u, leaves the state untouched and counts [`Status::rejected`]; a float overflow inside
//! the law restarts it from zero and holds u.

use core::fmt::Debug;

use heapless::Vec;

use crate::coefficients::{CoefficientSet, MAX_FIR_TAPS, MAX_SECTIONS, NumberFormat, SetError};
use crate::controller::{ConfigError, Status};
use crate::delay::DelayLine;
use crate::float::{Biquad, Float};
use crate::kernel::{F32, F64, Kernel, Q31, Q31Scale, Sections};
use crate::q31::{self, Q31Section};

/// The exact law's runtime tables, as a kernel builds them from a set.
#[derive(Clone, Debug)]
pub struct ExactTables<K: ExactKernel> {
    /// M(z), gain folded in.
    pub forward: Sections<K>,
    /// g·R(z), gain folded in.
    pub feedback: Sections<K>,
    /// `g·w_i` for i = 1 … L−1 (taps\[j\] multiplies x\[k−1−j\]).
    pub taps: Vec<K::Tap, MAX_FIR_TAPS>,
    /// g (floats) or `g·input/x_full_scale` in Q(31−f).f (Q31).
    pub e_gain: K::Tap,
    /// N − 1: the lag at which the delay line holds x\[k−N\].
    pub delay_lag: usize,
    /// Delay-line entries needed.
    pub delay_len: u32,
    /// Lower actuator limit in signal units.
    pub u_min: K::Signal,
    /// Upper actuator limit in signal units.
    pub u_max: K::Signal,
    /// Physical ↔ signal conversion.
    pub scale: K::Scale,
    /// The sections' fractional bits (0 for floats).
    pub section_shift: u32,
    /// The taps' fractional bits (0 for floats).
    pub tap_shift: u32,
}

/// A number format that runs the exact law: [`F32`], [`F64`], [`Q31`].
pub trait ExactKernel: Kernel {
    /// One FIR tap.
    type Tap: Copy + Debug + PartialEq + Default;
    /// What the loop solve carries from one sample to the next (Q31: the low bits of the
    /// accumulator; nothing for floats).
    type Carry: Copy + Debug + PartialEq + Default;
    /// The runtime tables of a set validated with `capacity` delay-line entries.
    fn exact_tables(set: &CoefficientSet, capacity: u32) -> Result<ExactTables<Self>, SetError>;
    /// `x = e_gain·e − ρ − Σ_j taps[j]·x[k−1−j]`, with `line` holding x\[k−1\], x\[k−2\], …
    /// newest first (Q31: the accumulator shifted right by `shift`, saturated, the low bits
    /// carried).
    fn solve<const D: usize>(
        t: &ExactTables<Self>,
        carry: &mut Self::Carry,
        e: Self::Signal,
        rho: Self::Signal,
        line: &DelayLine<Self::Signal, D>,
    ) -> Self::Signal;
}

fn float_sections<T: Float>(
    c: &crate::coefficients::Cascade,
    gain: f64,
) -> Vec<Biquad<T>, MAX_SECTIONS> {
    c.sections
        .iter()
        .enumerate()
        .map(|(i, s)| Biquad::from_section(s, if i == 0 { gain * c.gain } else { 1.0 }))
        .collect()
}

fn float_exact_tables<T: Float>(
    set: &CoefficientSet,
    capacity: u32,
) -> Result<FloatExact<T>, SetError> {
    set.validate_with_capacity(capacity)?;
    let x = set.exact.as_ref().ok_or(SetError::ExactNoTaps)?;
    let w0 = x.taps.first().copied().unwrap_or(0.0);
    let g = 1.0 / (1.0 + w0);
    Ok(FloatExact {
        forward: float_sections(&set.controller, 1.0),
        feedback: float_sections(&x.delayed_feedback, g),
        taps: x.taps.iter().skip(1).map(|&w| T::from_f64(g * w)).collect(),
        e_gain: T::from_f64(g),
        delay_lag: (x.delay_samples as usize).saturating_sub(1),
        delay_len: x.delay_line_len(),
        u_min: T::from_f64(set.u_min),
        u_max: T::from_f64(set.u_max),
    })
}

struct FloatExact<T> {
    forward: Vec<Biquad<T>, MAX_SECTIONS>,
    feedback: Vec<Biquad<T>, MAX_SECTIONS>,
    taps: Vec<T, MAX_FIR_TAPS>,
    e_gain: T,
    delay_lag: usize,
    delay_len: u32,
    u_min: T,
    u_max: T,
}

macro_rules! float_exact {
    ($k:ty, $t:ty) => {
        impl ExactKernel for $k {
            type Tap = $t;
            type Carry = ();
            fn exact_tables(
                set: &CoefficientSet,
                capacity: u32,
            ) -> Result<ExactTables<Self>, SetError> {
                let t = float_exact_tables::<$t>(set, capacity)?;
                Ok(ExactTables {
                    forward: t.forward,
                    feedback: t.feedback,
                    taps: t.taps,
                    e_gain: t.e_gain,
                    delay_lag: t.delay_lag,
                    delay_len: t.delay_len,
                    u_min: t.u_min,
                    u_max: t.u_max,
                    scale: (),
                    section_shift: 0,
                    tap_shift: 0,
                })
            }
            #[inline]
            fn solve<const D: usize>(
                t: &ExactTables<Self>,
                _: &mut (),
                e: $t,
                rho: $t,
                line: &DelayLine<$t, D>,
            ) -> $t {
                let mut acc = t.e_gain * e - rho;
                for (w, x) in t.taps.iter().zip(line.newest_first()) {
                    acc -= w * x;
                }
                acc
            }
        }
    };
}

float_exact!(F32, f32);
float_exact!(F64, f64);

impl ExactKernel for Q31 {
    type Tap = i32;
    type Carry = u32;
    fn exact_tables(set: &CoefficientSet, capacity: u32) -> Result<ExactTables<Self>, SetError> {
        set.validate_with_capacity(capacity)?;
        let x = set.exact.as_ref().ok_or(SetError::ExactNoTaps)?;
        let q = set.q31.as_ref().ok_or(SetError::MissingQ31Tables)?;
        let xq = q.exact.as_ref().ok_or(SetError::Q31StructureMismatch)?;
        let f = u32::from(q.coeff_frac_bits);
        let conv = |c: &[crate::coefficients::SectionQ31]| -> Sections<Q31> {
            c.iter().map(|s| Q31Section::new(s, f)).collect()
        };
        // r and y in the input full scale, u in the output's; x has its own.
        let scale = Q31Scale::new(q.input_full_scale, q.output_full_scale);
        Ok(ExactTables {
            forward: conv(&q.controller),
            feedback: conv(&xq.delayed_feedback),
            taps: xq.taps.clone(),
            e_gain: xq.e_gain,
            delay_lag: (x.delay_samples as usize).saturating_sub(1),
            delay_len: x.delay_line_len(),
            u_min: q31::from_phys(set.u_min as f32, scale.output_inv),
            u_max: q31::from_phys(set.u_max as f32, scale.output_inv),
            scale,
            section_shift: f,
            tap_shift: u32::from(xq.tap_frac_bits),
        })
    }
    #[inline]
    fn solve<const D: usize>(
        t: &ExactTables<Self>,
        carry: &mut u32,
        e: i32,
        rho: i32,
        line: &DelayLine<i32, D>,
    ) -> i32 {
        let f = t.tap_shift & 31;
        let mut acc = i64::from(*carry)
            .wrapping_add(i64::from(t.e_gain) * i64::from(e))
            .wrapping_sub(i64::from(rho) << f);
        for (w, x) in t.taps.iter().zip(line.newest_first()) {
            acc = acc.wrapping_sub(i64::from(*w) * i64::from(*x));
        }
        let wide = acc >> f;
        let x = q31::saturate_i32(wide);
        // The low f bits (0 ≤ err < 2^f) go back into the next sample's sum; a saturated
        // sample keeps none.
        *carry = if i64::from(x) == wide {
            (acc - (wide << f)) as u32
        } else {
            0
        };
        x
    }
}

/// The exact law's configuration: `NF` forward (M) sections, `NR` delayed-feedback (R)
/// sections, the FIR taps (up to [`MAX_FIR_TAPS`]). Plain data; the history is in
/// [`ExactState`].
#[derive(Clone, Debug)]
pub struct ExactLaw<K: ExactKernel, const NF: usize, const NR: usize> {
    forward: [K::Section; NF],
    feedback: [K::Section; NR],
    tables: ExactTables<K>,
}

/// The history of an [`ExactLaw`] with a delay line of `D` entries of x.
#[derive(Clone, Debug)]
pub struct ExactState<K: ExactKernel, const NF: usize, const NR: usize, const D: usize> {
    forward: [K::State; NF],
    feedback: [K::State; NR],
    line: DelayLine<K::Signal, D>,
    carry: K::Carry,
    u_prev: K::Signal,
    status: Status,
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

impl<K: ExactKernel, const NF: usize, const NR: usize, const D: usize> ExactState<K, NF, NR, D> {
    /// A zero state (x, u and every history 0) for `law`; the delay line must hold the
    /// law's `max(L − 1, N)` entries of x.
    pub fn new(law: &ExactLaw<K, NF, NR>) -> Result<Self, ConfigError> {
        if law.tables.delay_len as usize > D {
            return Err(ConfigError::DelayExceedsCapacity {
                needed: law.tables.delay_len,
                capacity: D,
            });
        }
        Ok(ExactState {
            forward: [K::State::default(); NF],
            feedback: [K::State::default(); NR],
            line: DelayLine::new(K::Signal::default()),
            carry: K::Carry::default(),
            u_prev: K::Signal::default(),
            status: Status::default(),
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
}

impl<K: ExactKernel, const NF: usize, const NR: usize> ExactLaw<K, NF, NR> {
    /// Validates `set` (which must carry the exact law, and Q31 tables for [`Q31`]) and
    /// builds the configuration.
    pub fn new(set: &CoefficientSet) -> Result<Self, ConfigError> {
        if set.exact.is_none() {
            return Err(ConfigError::Set(SetError::ExactNoTaps));
        }
        if matches!(set.format, NumberFormat::Q31) && set.q31.is_none() {
            return Err(ConfigError::Set(SetError::MissingQ31Tables));
        }
        let tables = K::exact_tables(set, MAX_FIR_TAPS as u32)?;
        Ok(ExactLaw {
            forward: fill::<K, NF>(&tables.forward, tables.section_shift)?,
            feedback: fill::<K, NR>(&tables.feedback, tables.section_shift)?,
            tables,
        })
    }

    /// Delay-line entries of x the state needs.
    pub fn delay_len(&self) -> u32 {
        self.tables.delay_len
    }

    /// One step in physical units: r and y in, u out.
    #[inline]
    pub fn step<const D: usize>(
        &self,
        s: &mut ExactState<K, NF, NR, D>,
        r: K::Phys,
        y: K::Phys,
    ) -> K::Phys {
        let sc = &self.tables.scale;
        let u = match (K::input(sc, r), K::input(sc, y)) {
            (Some(r), Some(y)) => self.step_valid(s, r, y),
            _ => Self::reject(s),
        };
        K::output(sc, u)
    }

    /// One step in signal units (Q31 integers for [`Q31`]); non-finite float signals are
    /// rejected as in [`ExactLaw::step`].
    #[inline]
    pub fn step_signal<const D: usize>(
        &self,
        s: &mut ExactState<K, NF, NR, D>,
        r: K::Signal,
        y: K::Signal,
    ) -> K::Signal {
        if K::valid(r) && K::valid(y) {
            self.step_valid(s, r, y)
        } else {
            Self::reject(s)
        }
    }

    #[inline]
    fn step_valid<const D: usize>(
        &self,
        s: &mut ExactState<K, NF, NR, D>,
        r: K::Signal,
        y: K::Signal,
    ) -> K::Signal {
        let zero = K::Signal::default();
        let e = K::smith_error(r, y, zero, zero);
        let xd = s.line.at(self.tables.delay_lag).unwrap_or(zero);
        let rho = K::cascade::<NR, 0>(&self.feedback, &mut s.feedback, xd);
        let x = K::solve(&self.tables, &mut s.carry, e, rho, &s.line);
        s.line.push(x);
        let v = K::cascade::<NF, 0>(&self.forward, &mut s.forward, x);
        s.status.steps = s.status.steps.wrapping_add(1);
        if !(K::valid(x) && K::valid(v)) {
            // A float overflow from huge finite inputs: restart from zero, hold u.
            let (u, status) = (s.u_prev, s.status);
            s.forward = [K::State::default(); NF];
            s.feedback = [K::State::default(); NR];
            s.line.fill(zero);
            s.carry = K::Carry::default();
            s.u_prev = u;
            s.status = status;
            s.status.rejected = s.status.rejected.wrapping_add(1);
            return u;
        }
        let (u, saturated) = K::clamp(v, self.tables.u_min, self.tables.u_max);
        s.status.saturated = s.status.saturated.wrapping_add(u32::from(saturated));
        s.u_prev = u;
        u
    }

    #[cold]
    fn reject<const D: usize>(s: &mut ExactState<K, NF, NR, D>) -> K::Signal {
        s.status.steps = s.status.steps.wrapping_add(1);
        s.status.rejected = s.status.rejected.wrapping_add(1);
        s.u_prev
    }
}
