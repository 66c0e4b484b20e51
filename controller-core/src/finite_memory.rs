//! The exact dead-time law K = M·D⁻¹, `D = 1 + Π + z^(−N)·R`: a finite-memory block as an
//! FIR, in feedback with a delayed rational part (hinf's `deploy::exact_law`,
//! docs/exact-dead-time.md §9), run in the "feedback of the saturated output" form (§10):
//!
//! ```text
//! v[k] = (M·(g·e))[k] − Σ_{i=1}^{L−1} g·w_i·ū[k−i] − (g·R·ū)[k−N] + c,   g = 1/(1 + w_0)
//! u[k] = clamp(v[k], u_min, u_max)
//! ū[k] = u[k] − c   (anti-windup on, u clamped),   ū[k] = v[k] − c   (otherwise)
//! ```
//!
//! with `e = r − y`, M(z) the set's `controller` cascade and the FIR taps `w`, R(z) and N ≥ 1
//! from its [`ExactModel`](crate::coefficients::ExactModel); c is 0 until a bumpless swap
//! or an overflow restart sets it. Unsaturated, `g·D·v̄ = g·M·e` with v̄ = v − c: the law
//! K = M/D exactly (its integrator is the positive feedback loop through the FIR and R,
//! whose DC gain `−g·(Σ_{i≥1} w_i + R(1)) = 1` because D(1) = 0). Saturated with
//! anti-windup, the loop is opened at the limit: v is M (stable) applied to e minus the FIR
//! and R (stable) applied to the bounded ū, so every state stays bounded and the law leaves
//! the limit as soon as the error asks for it. With anti-windup off, v̄ runs on through the
//! loop: the classic windup. Per sample, in this order: g·e, M, ū\[k−N\] from the delay line
//! through R, the FIR sum over ū\[k−1\] … ū\[k−L+1\] (newest first, a fixed order), v̄, the
//! clamp, the delay line pushed.
//!
//! The floats fold g into R's first section and into the taps once, when the law is built;
//! Q31 reads the folded integers of [`ExactQ31`](crate::coefficients::ExactQ31): `g·e` is
//! `e_gain·e` shifted by the taps' fractional bits (in x's scale, M's input), and v̄ an `i64`
//! accumulator with the taps' own fractional bits over `m − ρ` (saturated to Q31 first, so
//! the validated bound `|e_gain| + Σ|taps| + 2^f < 2^32` keeps the sum below 2^63) and the
//! taps, saturated to Q31 (never wrapped). Both roundings feed their low bits back to the next
//! sample (no DC bias, which the law's integrator would turn into a drift).
//!
//! # Bumpless swap and preset
//!
//! [`ExactLaw::step_swap`] installs another exact law in the running state: the delay line
//! holds ū, the actuation history, and the sections' DF1 histories stay meaningful under the
//! new coefficients (as for the other laws). In the swap step e goes to both laws; c is
//! offset by the difference of their outputs, so u equals what the old law would have given
//! (exactly up to one rounding in f64/f32, saturating in Q31) and the new law continues from
//! there: a constant c is an initial condition of the integrator. The runtime façade's
//! preset rests the law at (r, y) with the limits pinned to u and swaps the real limits in,
//! as for the other laws. A swap to a plain controller or a Smith predictor is not
//! supported (another state).
//!
//! Bad samples are handled as by the other laws: a NaN or infinite r or y holds the previous
//! u, leaves the state untouched and counts [`Status::rejected`]; a float overflow inside
//! the law restarts it from zero with c = the held u, so the next u continues from it.

use core::fmt::Debug;

use heapless::Vec;

use crate::coefficients::{CoefficientSet, MAX_FIR_TAPS, MAX_SECTIONS, NumberFormat, SetError};
use crate::controller::{ConfigError, Options, Status, check_options, limit};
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
    /// What the roundings carry from one sample to the next (Q31: the low bits of g·e and of
    /// the accumulator; nothing for floats).
    type Carry: Copy + Debug + PartialEq + Default;
    /// The runtime tables of a set validated with `capacity` delay-line entries.
    fn exact_tables(set: &CoefficientSet, capacity: u32) -> Result<ExactTables<Self>, SetError>;
    /// M's input `g·e` (Q31: `e_gain·e` shifted right by `tap_shift`, saturated, the low
    /// bits carried).
    fn error_gain(t: &ExactTables<Self>, carry: &mut Self::Carry, e: Self::Signal) -> Self::Signal;
    /// `v̄ = m − ρ − Σ_j taps[j]·ū[k−1−j]`, with `line` holding ū\[k−1\], ū\[k−2\], …
    /// newest first (Q31: `m − ρ` saturated, the accumulator shifted right by `tap_shift`,
    /// saturated, the low bits carried).
    fn solve<const D: usize>(
        t: &ExactTables<Self>,
        carry: &mut Self::Carry,
        m: Self::Signal,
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
            fn error_gain(t: &ExactTables<Self>, _: &mut (), e: $t) -> $t {
                t.e_gain * e
            }
            #[inline]
            fn solve<const D: usize>(
                t: &ExactTables<Self>,
                _: &mut (),
                m: $t,
                rho: $t,
                line: &DelayLine<$t, D>,
            ) -> $t {
                let mut acc = m - rho;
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

/// `acc >> f` saturated to Q31, and the low `f` bits (0 ≤ low < 2^f) that go back into the
/// next sample's sum; a saturated sample keeps none.
#[inline(always)]
fn shift_saturate_carry(acc: i64, f: u32) -> (i32, u32) {
    let wide = acc >> f;
    let x = q31::saturate_i32(wide);
    let low = if i64::from(x) == wide {
        (acc - (wide << f)) as u32
    } else {
        0
    };
    (x, low)
}

impl ExactKernel for Q31 {
    type Tap = i32;
    type Carry = [u32; 2];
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
    fn error_gain(t: &ExactTables<Self>, carry: &mut [u32; 2], e: i32) -> i32 {
        let f = t.tap_shift & 31;
        let acc = i64::from(carry[0]) + i64::from(t.e_gain) * i64::from(e);
        let (x, low) = shift_saturate_carry(acc, f);
        carry[0] = low;
        x
    }
    #[inline]
    fn solve<const D: usize>(
        t: &ExactTables<Self>,
        carry: &mut [u32; 2],
        m: i32,
        rho: i32,
        line: &DelayLine<i32, D>,
    ) -> i32 {
        let f = t.tap_shift & 31;
        // m − ρ saturated to Q31 first: the accumulator then stays within the validated bound.
        let d = m.saturating_sub(rho);
        let mut acc = i64::from(carry[1]).wrapping_add(i64::from(d) << f);
        for (w, x) in t.taps.iter().zip(line.newest_first()) {
            acc = acc.wrapping_sub(i64::from(*w) * i64::from(*x));
        }
        let (v, low) = shift_saturate_carry(acc, f);
        carry[1] = low;
        v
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
    /// [`Kernel::limit_span`] of the limits.
    u_span: u32,
    /// Feed the clamped u (true) or the unclamped v (false: windup) back into the loop.
    anti_windup: bool,
}

/// The history of an [`ExactLaw`] with a delay line of `D` entries of ū.
#[derive(Clone, Debug)]
pub struct ExactState<K: ExactKernel, const NF: usize, const NR: usize, const D: usize> {
    forward: [K::State; NF],
    feedback: [K::State; NR],
    line: DelayLine<K::Signal, D>,
    carry: K::Carry,
    /// c: the output offset a swap or an overflow restart leaves (the integrator's share).
    offset: K::Signal,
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
    /// A zero state (ū, u and every history 0) for `law`; the delay line must hold the
    /// law's `max(L − 1, N)` entries of ū.
    pub fn new(law: &ExactLaw<K, NF, NR>) -> Result<Self, ConfigError> {
        law.check_capacity::<D>()?;
        Ok(Self::zero(K::Signal::default(), Status::default()))
    }

    fn zero(offset: K::Signal, status: Status) -> Self {
        ExactState {
            forward: [K::State::default(); NF],
            feedback: [K::State::default(); NR],
            line: DelayLine::new(K::Signal::default()),
            carry: K::Carry::default(),
            offset,
            u_prev: offset,
            status,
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

impl<K: ExactKernel, const NF: usize, const NR: usize> ExactLaw<K, NF, NR> {
    /// Validates `set` (which must carry the exact law, and Q31 tables for [`Q31`]) and
    /// builds the configuration with the default options (anti-windup on).
    pub fn new(set: &CoefficientSet) -> Result<Self, ConfigError> {
        Self::with_options(set, Options::default())
    }

    /// [`ExactLaw::new`] with `options`: [`Options::anti_windup`] feeds the clamped u back
    /// (the default) or the unclamped v (windup). The tracking pole is validated but not
    /// used: the form tracks the limit within the sample (the other laws' ρ = 0).
    pub fn with_options(set: &CoefficientSet, options: Options) -> Result<Self, ConfigError> {
        check_options(&options)?;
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
            u_span: K::limit_span(tables.u_min, tables.u_max),
            anti_windup: options.anti_windup,
            tables,
        })
    }

    /// Delay-line entries of ū the state needs.
    pub fn delay_len(&self) -> u32 {
        self.tables.delay_len
    }

    fn check_capacity<const D: usize>(&self) -> Result<(), ConfigError> {
        if self.tables.delay_len as usize > D {
            return Err(ConfigError::DelayExceedsCapacity {
                needed: self.tables.delay_len,
                capacity: D,
            });
        }
        Ok(())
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
        let vbar = self.loop_output(&mut s.forward, &mut s.feedback, &mut s.carry, &s.line, e);
        self.finish(s, vbar)
    }

    /// v̄ = M·(g·e) − FIR·ū − (g·R·ū)\[k−N\] on the given histories (the delay line is read,
    /// not pushed).
    #[inline(always)]
    fn loop_output<const D: usize>(
        &self,
        forward: &mut [K::State; NF],
        feedback: &mut [K::State; NR],
        carry: &mut K::Carry,
        line: &DelayLine<K::Signal, D>,
        e: K::Signal,
    ) -> K::Signal {
        let zero = K::Signal::default();
        let ex = K::error_gain(&self.tables, carry, e);
        let m = K::cascade::<NF, 0>(&self.forward, forward, ex);
        let ud = line.at(self.tables.delay_lag).unwrap_or(zero);
        let rho = K::cascade::<NR, 0>(&self.feedback, feedback, ud);
        // A float overflow in m or ρ makes v̄ non-finite: one check, in `finish`.
        K::solve(&self.tables, carry, m, rho, line)
    }

    /// v = v̄ + c, clamp and count, push ū, remember u. A non-finite v̄ (a float overflow
    /// from huge finite inputs) restarts the law from zero with c = the held u.
    #[inline(always)]
    fn finish<const D: usize>(
        &self,
        s: &mut ExactState<K, NF, NR, D>,
        vbar: K::Signal,
    ) -> K::Signal {
        s.status.steps = s.status.steps.wrapping_add(1);
        if !K::valid(vbar) {
            return Self::restart(s);
        }
        let v = K::add(vbar, s.offset);
        let (lo, hi) = (self.tables.u_min, self.tables.u_max);
        let (u, saturated) = limit::<K>(&mut s.status, v, lo, hi, self.u_span);
        // Unsaturated (or windup), v̄ itself: u − c would round in floats when c ≠ 0.
        let fed = if saturated && self.anti_windup {
            K::sub(u, s.offset)
        } else {
            vbar
        };
        s.line.push(fed);
        s.u_prev = u;
        u
    }

    #[cold]
    #[inline(never)]
    fn restart<const D: usize>(s: &mut ExactState<K, NF, NR, D>) -> K::Signal {
        let (u, mut status) = (s.u_prev, s.status);
        status.rejected = status.rejected.wrapping_add(1);
        *s = ExactState::zero(u, status);
        u
    }

    #[cold]
    fn reject<const D: usize>(s: &mut ExactState<K, NF, NR, D>) -> K::Signal {
        s.status.steps = s.status.steps.wrapping_add(1);
        s.status.rejected = s.status.rejected.wrapping_add(1);
        s.u_prev
    }

    /// One step in physical units that installs `new` bumplessly (see the module docs): u is
    /// what this law gives for (r, y), and `new` continues from there. On a rejected sample
    /// the swap still happens and u is held. `new` must have the same scales
    /// ([`ConfigError::ScaleMismatch`]) and fit the state's delay line
    /// ([`ConfigError::DelayExceedsCapacity`]); then nothing is changed.
    pub fn step_swap<const D: usize>(
        &mut self,
        s: &mut ExactState<K, NF, NR, D>,
        new: &Self,
        r: K::Phys,
        y: K::Phys,
    ) -> Result<K::Phys, ConfigError> {
        if self.tables.scale != new.tables.scale {
            return Err(ConfigError::ScaleMismatch);
        }
        new.check_capacity::<D>()?;
        let sc = self.tables.scale;
        let u = match (K::input(&sc, r), K::input(&sc, y)) {
            (Some(r), Some(y)) => {
                let zero = K::Signal::default();
                let e = K::smith_error(r, y, zero, zero);
                // The old law's v on a copy of the histories.
                let (mut f, mut b, mut c) = (s.forward, s.feedback, s.carry);
                let old = self.loop_output(&mut f, &mut b, &mut c, &s.line, e);
                *self = new.clone();
                let vbar =
                    self.loop_output(&mut s.forward, &mut s.feedback, &mut s.carry, &s.line, e);
                if K::valid(old) && K::valid(vbar) {
                    // c' = v_old − v̄_new: this step's v is the old law's.
                    s.offset = K::sub(K::add(old, s.offset), vbar);
                }
                self.finish(s, vbar)
            }
            _ => {
                *self = new.clone();
                Self::reject(s)
            }
        };
        Ok(K::output(&sc, u))
    }
}
