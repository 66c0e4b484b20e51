//! The number formats the runtime runs in: [`F32`], [`F64`] and [`Q31`].
//!
//! A [`Kernel`] bundles a signal type, its section kernel and the conversions from physical
//! units. The controller types in [`crate::controller`] are generic over it, so the float and
//! fixed-point paths are the same code.
//!
//! Where the Q31 conversion happens: in [`Kernel::input`] and [`Kernel::output`], i.e. at the
//! edges of [`crate::controller::SmithPredictor::step`] and
//! [`crate::controller::Controller::step`]. r and y are multiplied by
//! `2^31 / input_full_scale`, rounded half away from zero and saturated; u is multiplied by
//! `output_full_scale / 2^31`. Everything between runs in Q31. Set validation bounds both
//! full scales ([`Q31_FULL_SCALE_MAX`](crate::coefficients::Q31_FULL_SCALE_MAX)), so the
//! factors are finite normal `f32`s and u in physical units is always finite; without the
//! bound, a full scale above `f32::MAX·2^31` made `output_full_scale / 2^31` infinite and
//! every u ±∞ or NaN (0·∞).

use core::fmt::Debug;

use heapless::Vec;

use crate::coefficients::{Cascade, CoefficientSet, MAX_SECTIONS, Section, SectionQ31, SetError};
use crate::float::{Biquad, Df1, Float};
use crate::q31::{self, Q31Section, Q31State};

mod sealed {
    pub trait Sealed {}
}

/// A list of runtime sections, as built from a set.
pub type Sections<K> = Vec<<K as Kernel>::Section, MAX_SECTIONS>;

/// What a kernel builds from a [`CoefficientSet`]: every cascade in runtime form.
#[derive(Clone, Debug)]
pub struct Tables<K: Kernel> {
    /// The controller with its integrator pole (if any) moved to the tracking pole ρ, gain
    /// folded in: C0'(z) = C0(z)·(1 − z⁻¹)/(1 − ρz⁻¹).
    pub controller: Sections<K>,
    /// The tracking lag F(z) = (1 − ρ)/(1 − ρz⁻¹), evaluated one sample ahead; zero when the
    /// controller has no integrator.
    pub tracking: K::Section,
    /// z·G0(z), gain folded in (empty for a plain controller).
    pub model: Sections<K>,
    /// The delayed model, shifted by one sample if it was strictly proper.
    pub delayed_model: Option<Sections<K>>,
    /// Delay-line lag read for ŷ_delayed (integer case) or for the delayed model's input.
    pub delay_lag: usize,
    /// Delay-line entries needed.
    pub delay_len: u32,
    /// Lower actuator limit in signal units.
    pub u_min: K::Signal,
    /// Upper actuator limit in signal units.
    pub u_max: K::Signal,
    /// Physical ↔ signal conversion.
    pub scale: K::Scale,
    /// The controller's direct feedthrough D = C0(z = ∞) in physical units (u per unit e).
    pub feedthrough: f64,
}

/// A number format for the runtime. Sealed: [`F32`], [`F64`], [`Q31`].
pub trait Kernel: sealed::Sealed + Copy + Debug + 'static {
    /// The signal type inside the controller.
    type Signal: Copy + Default + PartialEq + PartialOrd + Debug;
    /// The physical type `step` takes and returns.
    type Phys: Copy + Default + PartialEq + Debug;
    /// One section's coefficients (plain data).
    type Section: Copy + Debug + PartialEq;
    /// One section's history.
    type State: Copy + Default + Debug + PartialEq;
    /// Physical ↔ signal conversion constants.
    type Scale: Copy + Debug + PartialEq;

    /// The sections carry a coefficient shift (Q31), so a step compiled for a fixed shift pays.
    const SHIFTED: bool;
    /// One section sample.
    fn section(c: &Self::Section, s: &mut Self::State, x: Self::Signal) -> Self::Signal;
    /// One section sample with the coefficient shift `F` known at compile time (`F = 0`: the
    /// section's own shift); the same result as [`Kernel::section`] when `F` is the section's
    /// shift. Floats ignore `F`.
    #[inline]
    fn section_fixed<const F: u32>(
        c: &Self::Section,
        s: &mut Self::State,
        x: Self::Signal,
    ) -> Self::Signal {
        Self::section(c, s, x)
    }
    /// One section sample of a cascade's second or later section, whose input history is the
    /// previous section's output history `xh` (as idsp's cascades share it; in the state's own
    /// coordinates: x\[k−1\], x\[k−2\] in Q31, x\[k−1\] and its last increment for floats, see
    /// [`Df1`]): the same result as [`Kernel::section_fixed`] with `xh` for the state's x,
    /// which is neither read nor written.
    fn section_chained<const F: u32>(
        c: &Self::Section,
        s: &mut Self::State,
        xh: [Self::Signal; 2],
        x: Self::Signal,
    ) -> Self::Signal;
    /// A cascade of `N` sections with the coefficient shift `F` as in
    /// [`Kernel::section_fixed`]: section i + 1 reads its input history from section i's
    /// output history (the x half of the later sections' states is not kept).
    #[inline(always)]
    fn cascade<const N: usize, const F: u32>(
        c: &[Self::Section; N],
        s: &mut [Self::State; N],
        x: Self::Signal,
    ) -> Self::Signal {
        let (Some((c0, c_rest)), Some((s0, s_rest))) = (c.split_first(), s.split_first_mut())
        else {
            return x;
        };
        let mut xh = Self::output_history(s0);
        let mut x = Self::section_fixed::<F>(c0, s0, x);
        for (c, s) in c_rest.iter().zip(s_rest.iter_mut()) {
            let h = Self::output_history(s);
            x = Self::section_chained::<F>(c, s, xh, x);
            xh = h;
        }
        x
    }
    /// The section's output history: y\[k−1\], y\[k−2\] in Q31; y\[k−1\] and its last
    /// increment for floats ([`Df1`]).
    fn output_history(s: &Self::State) -> [Self::Signal; 2];
    /// One sample of a first-order lag y = b0·x − a1·y1 held in a section (only `b0`, `a1`,
    /// `y[0]` and the error feedback are used): the tracking loop, at less than half the cost
    /// of a section.
    fn lag(c: &Self::Section, s: &mut Self::State, x: Self::Signal) -> Self::Signal;
    /// The tracking lag is a pure one-sample delay, y\[k\] = x\[k−1\] exactly (ρ = 0 with an
    /// integrator).
    fn tracking_is_delay(c: &Self::Section) -> bool;
    /// Sets the section's last output y\[k−1\].
    fn set_last_output(s: &mut Self::State, y: Self::Signal);
    /// a + b (saturating in Q31).
    fn add(a: Self::Signal, b: Self::Signal) -> Self::Signal;
    /// a − b (saturating in Q31).
    fn sub(a: Self::Signal, b: Self::Signal) -> Self::Signal;
    /// The signal is a valid sample (finite for floats; every Q31 value is).
    fn valid(x: Self::Signal) -> bool;
    /// The section's last output y\[k−1\].
    fn last_output(s: &Self::State) -> Self::Signal;
    /// Adds `delta` to the section's last output y\[k−1\] (used by the bumpless swap).
    fn offset_output(s: &mut Self::State, delta: Self::Signal);
    /// (r − y) − (ŷ − ŷ_delayed) (each difference saturated in Q31).
    fn smith_error(
        r: Self::Signal,
        y: Self::Signal,
        yhat: Self::Signal,
        yhat_delayed: Self::Signal,
    ) -> Self::Signal;
    /// What [`Kernel::within`] needs besides the limits, computed once from them: for Q31 the
    /// span `hi − lo` as an unsigned number (one compare instead of two); 0 for floats.
    fn limit_span(lo: Self::Signal, hi: Self::Signal) -> u32;
    /// `lo ≤ v ≤ hi`, for limits `lo ≤ hi` with `span = limit_span(lo, hi)` and a `v` that is
    /// not NaN.
    fn within(v: Self::Signal, lo: Self::Signal, hi: Self::Signal, span: u32) -> bool;
    /// Clamp to `[lo, hi]`; the flag is true when the value was outside.
    fn clamp(v: Self::Signal, lo: Self::Signal, hi: Self::Signal) -> (Self::Signal, bool);
    /// Physical sample to signal; `None` for NaN or infinity.
    fn input(scale: &Self::Scale, x: Self::Phys) -> Option<Self::Signal>;
    /// Signal to physical (finite for every signal of a validated set: float signals are
    /// finite after the clamp, Q31 scales are bounded by validation).
    fn output(scale: &Self::Scale, s: Self::Signal) -> Self::Phys;
    /// The pass-through section.
    fn identity(tables_frac_bits: u32) -> Self::Section;
    /// The section coefficients' fractional bits (0 for floats): needed for padding.
    fn frac_bits(t: &Tables<Self>) -> u32;
    /// Builds the runtime tables from a set validated with `capacity` delay-line entries, with
    /// tracking pole `rho` (0 ≤ ρ < 1).
    fn tables(set: &CoefficientSet, capacity: u32, rho: f64) -> Result<Tables<Self>, SetError>;
}

/// f32 signals and coefficients, DF1 sections.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct F32;
/// f64 signals and coefficients, DF1 sections.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct F64;
/// Q31 signals, Q(31−f).f coefficients, DF1 with error feedback; f32 physical units.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Q31;

impl sealed::Sealed for F32 {}
impl sealed::Sealed for F64 {}
impl sealed::Sealed for Q31 {}

/// Q31 physical ↔ signal scale factors.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Q31Scale {
    /// `2^31 / input_full_scale`: r, y in physical units → Q31.
    pub input: f32,
    /// `output_full_scale / 2^31`: Q31 → u in physical units.
    pub output: f32,
    /// `2^31 / output_full_scale`: u limits → Q31.
    pub output_inv: f32,
}

/// 2^31 as a float.
const Q31_ONE: f64 = 2_147_483_648.0;

impl Q31Scale {
    /// The scale factors of the full scales `input_full_scale` (r, y) and
    /// `output_full_scale` (u), as [`Q31`]'s [`Kernel::tables`] computes them for a set.
    ///
    /// For full scales within [`Q31_FULL_SCALE_MIN`](crate::coefficients::Q31_FULL_SCALE_MIN)
    /// `..=` [`Q31_FULL_SCALE_MAX`](crate::coefficients::Q31_FULL_SCALE_MAX) (what set
    /// validation accepts) every factor is a finite normal `f32` and every Q31 value converts
    /// to a finite physical one.
    pub fn new(input_full_scale: f64, output_full_scale: f64) -> Q31Scale {
        Q31Scale {
            input: (Q31_ONE / input_full_scale) as f32,
            output: (output_full_scale / Q31_ONE) as f32,
            output_inv: (Q31_ONE / output_full_scale) as f32,
        }
    }

    /// One Q31 LSB of r and y in physical units, as the runtime resolves them (`1/input`).
    pub fn input_lsb(&self) -> f64 {
        1.0 / f64::from(self.input)
    }

    /// One Q31 LSB of u in physical units, as the runtime converts it (`output`).
    pub fn output_lsb(&self) -> f64 {
        f64::from(self.output)
    }
}

/// The controller with the integrator pole moved to ρ (f64 sections), and whether one was found.
fn float_controller(c: &Cascade, rho: f64) -> (Vec<Section, MAX_SECTIONS>, bool) {
    let mut found = false;
    let mut out = Vec::new();
    for s in &c.sections {
        let mut s = *s;
        if !found && !s.poles_inside_unit_circle() && s.is_integrator() {
            // (1 − z⁻¹)(1 − p z⁻¹) with p = a2 becomes (1 − ρz⁻¹)(1 − p z⁻¹).
            found = true;
            let p = s.a2;
            s.a1 = -(rho + p);
            s.a2 = rho * p;
        }
        // Capacity equals the source's, so this cannot fail.
        let _ = out.push(s);
    }
    (out, found)
}

/// z·G for a strictly proper cascade: the first section with b0 = 0 loses its z⁻¹ factor.
fn advance_float(c: &Cascade) -> Vec<Section, MAX_SECTIONS> {
    let mut done = false;
    let mut out = Vec::new();
    for s in &c.sections {
        let mut s = *s;
        if !done && s.b0 == 0.0 {
            done = true;
            s = Section::new(s.b1, s.b2, 0.0, s.a1, s.a2);
        }
        let _ = out.push(s);
    }
    out
}

fn advance_q31(c: &[SectionQ31]) -> Vec<SectionQ31, MAX_SECTIONS> {
    let mut done = false;
    let mut out = Vec::new();
    for s in c {
        let mut s = *s;
        if !done && s.b0 == 0 {
            done = true;
            s = SectionQ31 {
                b0: s.b1,
                b1: s.b2,
                b2: 0,
                a1: s.a1,
                a2: s.a2,
            };
        }
        let _ = out.push(s);
    }
    out
}

fn to_float<T: Float>(sections: &[Section], gain: f64) -> Vec<Biquad<T>, MAX_SECTIONS> {
    sections
        .iter()
        .enumerate()
        .map(|(i, s)| Biquad::from_section(s, if i == 0 { gain } else { 1.0 }))
        .collect()
}

/// Delay-line lag and length from the number of entries needed.
fn lag_of(len: u32) -> usize {
    (len as usize).saturating_sub(1)
}

fn float_tables<T: Float>(
    set: &CoefficientSet,
    capacity: u32,
    rho: f64,
) -> Result<FloatTables<T>, SetError> {
    set.validate_with_capacity(capacity)?;
    let (controller, integrator) = float_controller(&set.controller, rho);
    let tracking = if integrator {
        Biquad::new([
            T::from_f64(1.0 - rho),
            T::ZERO,
            T::ZERO,
            T::from_f64(-rho),
            T::ZERO,
        ])
    } else {
        Biquad::new([T::ZERO; 5])
    };
    let feedthrough = set.controller.gain
        * set
            .controller
            .sections
            .iter()
            .map(|s| s.b0)
            .product::<f64>();
    let (model, delayed_model, delay_len) = match &set.smith {
        None => (Vec::new(), None, 0),
        Some(sm) => {
            let model = to_float(&advance_float(&sm.model), sm.model.gain);
            let delayed = sm.delayed_model.as_ref().map(|d| {
                if d.is_strictly_proper() {
                    to_float(&advance_float(d), d.gain)
                } else {
                    to_float(&d.sections, d.gain)
                }
            });
            let len = sm.delay_line_len().ok_or(SetError::AlgebraicLoop)?;
            (model, delayed, len)
        }
    };
    Ok(FloatTables {
        controller: to_float(&controller, set.controller.gain),
        tracking,
        model,
        delayed_model,
        delay_lag: lag_of(delay_len),
        delay_len,
        u_min: T::from_f64(set.u_min),
        u_max: T::from_f64(set.u_max),
        feedthrough,
    })
}

struct FloatTables<T> {
    controller: Vec<Biquad<T>, MAX_SECTIONS>,
    tracking: Biquad<T>,
    model: Vec<Biquad<T>, MAX_SECTIONS>,
    delayed_model: Option<Vec<Biquad<T>, MAX_SECTIONS>>,
    delay_lag: usize,
    delay_len: u32,
    u_min: T,
    u_max: T,
    feedthrough: f64,
}

macro_rules! float_kernel {
    ($k:ty, $t:ty) => {
        impl Kernel for $k {
            type Signal = $t;
            type Phys = $t;
            type Section = Biquad<$t>;
            type State = Df1<$t>;
            type Scale = ();
            const SHIFTED: bool = false;

            #[inline]
            fn section(c: &Self::Section, s: &mut Self::State, x: $t) -> $t {
                c.update(s, x)
            }
            #[inline(always)]
            fn section_chained<const F: u32>(
                c: &Self::Section,
                s: &mut Self::State,
                xh: [$t; 2],
                x: $t,
            ) -> $t {
                c.update_chained(s, xh, x)
            }
            #[inline(always)]
            fn output_history(s: &Self::State) -> [$t; 2] {
                s.y
            }
            #[inline]
            fn lag(c: &Self::Section, s: &mut Self::State, x: $t) -> $t {
                // ρ = 0 (the default) is a pure one-sample delay: no arithmetic.
                let y = if c.ba[3] == 0.0 {
                    c.ba[0] * x
                } else {
                    c.ba[0] * x + c.ba[3] * s.y[0]
                };
                s.y[0] = y;
                y
            }
            fn tracking_is_delay(c: &Self::Section) -> bool {
                c.ba[0] == 1.0 && c.ba[3] == 0.0
            }
            #[inline]
            fn set_last_output(s: &mut Df1<$t>, y: $t) {
                s.y[0] = y;
            }
            #[inline]
            fn add(a: $t, b: $t) -> $t {
                a + b
            }
            #[inline]
            fn sub(a: $t, b: $t) -> $t {
                a - b
            }
            #[inline]
            fn valid(x: $t) -> bool {
                x.is_finite()
            }
            #[inline]
            fn last_output(s: &Df1<$t>) -> $t {
                s.y[0]
            }
            fn offset_output(s: &mut Df1<$t>, delta: $t) {
                s.y[0] += delta;
            }
            #[inline]
            fn smith_error(r: $t, y: $t, yhat: $t, yhat_delayed: $t) -> $t {
                (r - y) - (yhat - yhat_delayed)
            }
            fn limit_span(_: $t, _: $t) -> u32 {
                0
            }
            #[inline(always)]
            fn within(v: $t, lo: $t, hi: $t, _: u32) -> bool {
                lo <= v && v <= hi
            }
            #[inline]
            fn clamp(v: $t, lo: $t, hi: $t) -> ($t, bool) {
                if v > hi {
                    (hi, true)
                } else if v < lo {
                    (lo, true)
                } else {
                    (v, false)
                }
            }
            #[inline]
            fn input(_: &(), x: $t) -> Option<$t> {
                if x.is_finite() { Some(x) } else { None }
            }
            #[inline]
            fn output(_: &(), s: $t) -> $t {
                s
            }
            fn identity(_: u32) -> Self::Section {
                Biquad::identity()
            }
            fn frac_bits(_: &Tables<Self>) -> u32 {
                0
            }
            fn tables(
                set: &CoefficientSet,
                capacity: u32,
                rho: f64,
            ) -> Result<Tables<Self>, SetError> {
                let t = float_tables::<$t>(set, capacity, rho)?;
                Ok(Tables {
                    controller: t.controller,
                    tracking: t.tracking,
                    model: t.model,
                    delayed_model: t.delayed_model,
                    delay_lag: t.delay_lag,
                    delay_len: t.delay_len,
                    u_min: t.u_min,
                    u_max: t.u_max,
                    scale: (),
                    feedthrough: t.feedthrough,
                })
            }
        }
    };
}

float_kernel!(F32, f32);
float_kernel!(F64, f64);

/// Rounds `x · 2^f` to the nearest integer, saturated to `i32`.
fn quantise(x: f64, frac_bits: u32) -> i32 {
    let scaled = x * f64::from(1u32 << (frac_bits & 31));
    q31::saturate_i32(libm::round(scaled) as i64)
}

impl Kernel for Q31 {
    type Signal = i32;
    type Phys = f32;
    type Section = Q31Section;
    type State = Q31State;
    type Scale = Q31Scale;
    const SHIFTED: bool = true;

    #[inline]
    fn section(c: &Q31Section, s: &mut Q31State, x: i32) -> i32 {
        c.update(s, x)
    }
    #[inline(always)]
    fn section_fixed<const F: u32>(c: &Q31Section, s: &mut Q31State, x: i32) -> i32 {
        if F == 0 {
            c.update(s, x)
        } else {
            c.update_fixed::<F>(s, x)
        }
    }
    #[inline(always)]
    fn section_chained<const F: u32>(
        c: &Q31Section,
        s: &mut Q31State,
        xh: [i32; 2],
        x: i32,
    ) -> i32 {
        if F == 0 {
            c.update_chained(s, xh, x)
        } else {
            c.update_chained_fixed::<F>(s, xh, x)
        }
    }
    #[inline(always)]
    fn cascade<const N: usize, const F: u32>(
        c: &[Q31Section; N],
        s: &mut [Q31State; N],
        x: i32,
    ) -> i32 {
        q31::cascade_fixed::<N, F>(c, s, x)
    }
    #[inline(always)]
    fn output_history(s: &Q31State) -> [i32; 2] {
        s.y
    }
    #[inline]
    fn lag(c: &Q31Section, s: &mut Q31State, x: i32) -> i32 {
        // ρ = 0 (the default, b0 = 2^f, a1 = 0) is a pure one-sample delay: exact, no
        // arithmetic. A plain controller without integrator has b0 = 0: w stays 0.
        if c.ba[3] == 0 {
            let y = if c.ba[0] == 0 { 0 } else { x };
            s.y[0] = y;
            return y;
        }
        c.update_first_order_lag(s, x)
    }
    fn tracking_is_delay(c: &Q31Section) -> bool {
        c.ba[0] == 1i32 << (c.shift & 31) && c.ba[3] == 0
    }
    #[inline]
    fn set_last_output(s: &mut Q31State, y: i32) {
        s.y[0] = y;
    }
    #[inline]
    fn add(a: i32, b: i32) -> i32 {
        q31::sat_add(a, b)
    }
    #[inline]
    fn sub(a: i32, b: i32) -> i32 {
        a.saturating_sub(b)
    }
    #[inline]
    fn valid(_: i32) -> bool {
        true
    }
    #[inline]
    fn last_output(s: &Q31State) -> i32 {
        s.y[0]
    }
    fn offset_output(s: &mut Q31State, delta: i32) {
        s.y[0] = s.y[0].saturating_add(delta);
    }
    #[inline]
    fn smith_error(r: i32, y: i32, yhat: i32, yhat_delayed: i32) -> i32 {
        // Saturating i32 steps (one instruction each on the Cortex-M7):
        // (r − y) − (ŷ − ŷ_delayed), each difference saturated.
        q31::sat_sub(q31::sat_sub(r, y), q31::sat_sub(yhat, yhat_delayed))
    }
    fn limit_span(lo: i32, hi: i32) -> u32 {
        hi.wrapping_sub(lo) as u32
    }
    #[inline(always)]
    fn within(v: i32, lo: i32, _: i32, span: u32) -> bool {
        // v − lo in [0, hi − lo], unsigned: one subtraction and one compare.
        (v.wrapping_sub(lo) as u32) <= span
    }
    #[inline]
    fn clamp(v: i32, lo: i32, hi: i32) -> (i32, bool) {
        if v > hi {
            (hi, true)
        } else if v < lo {
            (lo, true)
        } else {
            (v, false)
        }
    }
    #[inline]
    fn input(scale: &Q31Scale, x: f32) -> Option<i32> {
        if x.is_finite() {
            Some(q31::from_phys(x, scale.input))
        } else {
            None
        }
    }
    #[inline]
    fn output(scale: &Q31Scale, s: i32) -> f32 {
        q31::to_phys(s, scale.output)
    }
    fn identity(frac_bits: u32) -> Q31Section {
        Q31Section::identity(frac_bits)
    }
    fn frac_bits(t: &Tables<Self>) -> u32 {
        t.tracking.shift
    }
    fn tables(set: &CoefficientSet, capacity: u32, rho: f64) -> Result<Tables<Self>, SetError> {
        set.validate_with_capacity(capacity)?;
        let q = set.q31.as_ref().ok_or(SetError::MissingQ31Tables)?;
        let f = u32::from(q.coeff_frac_bits);
        let one = 1i32 << (f & 31);
        let rho_q = quantise(rho, f);
        let mut integrator = false;
        let mut controller = Vec::new();
        for s in &q.controller {
            let mut s = *s;
            if !integrator
                && !s.poles_inside_unit_circle(q.coeff_frac_bits)
                && s.is_integrator(q.coeff_frac_bits)
            {
                integrator = true;
                let p = s.a2;
                s.a1 = rho_q.saturating_add(p).saturating_neg();
                s.a2 = quantise(rho * (f64::from(p) / f64::from(one)), f);
            }
            let _ = controller.push(Q31Section::new(&s, f));
        }
        // ρ and 1 − ρ sum to exactly 2^f: the tracking loop's DC gain is exactly 1, so the
        // integral action stays exact.
        let tracking = if integrator {
            Q31Section::new(
                &SectionQ31 {
                    b0: one - rho_q,
                    b1: 0,
                    b2: 0,
                    a1: -rho_q,
                    a2: 0,
                },
                f,
            )
        } else {
            Q31Section::new(
                &SectionQ31 {
                    b0: 0,
                    b1: 0,
                    b2: 0,
                    a1: 0,
                    a2: 0,
                },
                f,
            )
        };
        let conv = |c: &[SectionQ31]| -> Sections<Q31> {
            c.iter().map(|s| Q31Section::new(s, f)).collect()
        };
        let (model, delayed_model, delay_len) = match &set.smith {
            None => (Vec::new(), None, 0),
            Some(sm) => {
                let delayed = q.delayed_model.as_ref().map(|d| {
                    if d.iter().any(|s| s.b0 == 0) {
                        conv(&advance_q31(d))
                    } else {
                        conv(d)
                    }
                });
                let len = match &q.delayed_model {
                    None => sm.delay_samples,
                    Some(d) if d.iter().any(|s| s.b0 == 0) => sm.delay_samples.saturating_add(1),
                    Some(_) => sm.delay_samples,
                };
                (conv(&advance_q31(&q.model)), delayed, len)
            }
        };
        let scale = Q31Scale::new(q.input_full_scale, q.output_full_scale);
        let feedthrough = q
            .controller
            .iter()
            .map(|s| f64::from(s.b0) / f64::from(one))
            .product::<f64>()
            * q.output_full_scale
            / q.input_full_scale;
        Ok(Tables {
            controller,
            tracking,
            model,
            delayed_model,
            delay_lag: lag_of(delay_len),
            delay_len,
            u_min: q31::from_phys(set.u_min as f32, scale.output_inv),
            u_max: q31::from_phys(set.u_max as f32, scale.output_inv),
            scale,
            feedthrough,
        })
    }
}
