//! The Q31 section kernel: DF1, `i64` accumulator, first-order error feedback, saturation.
//!
//! The number format, rounding and overflow behaviour are documented once, in
//! [`crate::coefficients`] ("The Q31 number format"), with doctests.

use crate::coefficients::SectionQ31;

/// One Q31 section ready to run: coefficients with the feedback terms negated, and the shift.
///
/// Plain `Copy` data, shareable across channels; the history lives in [`Q31State`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Q31Section {
    /// `[b0, b1, b2, −a1, −a2]` (negation saturates, so `i32::MIN` becomes `i32::MAX`).
    pub ba: [i32; 5],
    /// Fractional bits `f` of the coefficients (the right shift of the accumulator).
    pub shift: u32,
}

/// The history of one Q31 section: inputs, outputs, and the fed-back low bits.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Q31State {
    /// x\[k−1\], x\[k−2\].
    pub x: [i32; 2],
    /// y\[k−1\], y\[k−2\].
    pub y: [i32; 2],
    /// The low `f` bits of the last accumulator (`0 ≤ err < 2^f`), added back next sample
    /// (as an `i32`: a hand-set value of 2^31 or more counts as `err − 2^32`).
    pub err: u32,
}

impl Q31Section {
    /// The pass-through section (b0 = 1).
    pub const fn identity(shift: u32) -> Self {
        let one = if shift < 31 { 1i32 << shift } else { i32::MAX };
        Q31Section {
            ba: [one, 0, 0, 0, 0],
            shift,
        }
    }

    /// A runtime section from table coefficients with `frac_bits` fractional bits.
    pub const fn new(s: &SectionQ31, frac_bits: u32) -> Self {
        Q31Section {
            ba: [
                s.b0,
                s.b1,
                s.b2,
                s.a1.saturating_neg(),
                s.a2.saturating_neg(),
            ],
            shift: frac_bits,
        }
    }

    /// One sample: y = sat((err + b0·x + b1·x1 + b2·x2 − a1·y1 − a2·y2) >> f).
    ///
    /// Every i32·i32 product fits an i64; the sums wrap only for sections violating the
    /// validated bound [`Q31_COEFF_ABS_SUM_LIMIT`](crate::coefficients::Q31_COEFF_ABS_SUM_LIMIT)
    /// (never a panic, whatever the coefficients). The shift is taken modulo 32 (validated sets
    /// have 1 ≤ f ≤ 30), which keeps it a 32-bit funnel shift on the Cortex-M.
    #[inline]
    pub fn update(&self, s: &mut Q31State, x: i32) -> i32 {
        self.update_with(s, x, self.shift, false)
    }

    /// [`Q31Section::update`] with the shift a compile-time constant `F` (which must equal
    /// `self.shift` for the same result): the shift folds into the instructions.
    #[inline(always)]
    pub fn update_fixed<const F: u32>(&self, s: &mut Q31State, x: i32) -> i32 {
        self.update_with(s, x, F, true)
    }

    /// [`Q31Section::update`] with the input history `xh` in place of the state's x, which
    /// is neither read nor written: for a cascade section whose input history is the previous
    /// section's output history.
    #[inline]
    pub fn update_chained(&self, s: &mut Q31State, xh: [i32; 2], x: i32) -> i32 {
        self.chained_with(s, xh, x, self.shift, false)
    }

    /// [`Q31Section::update_chained`] with the shift a compile-time constant `F`.
    #[inline(always)]
    pub fn update_chained_fixed<const F: u32>(
        &self,
        s: &mut Q31State,
        xh: [i32; 2],
        x: i32,
    ) -> i32 {
        self.chained_with(s, xh, x, F, true)
    }

    #[inline(always)]
    fn update_with(&self, s: &mut Q31State, x: i32, shift: u32, fixed: bool) -> i32 {
        let xh = s.x;
        s.x = [x, xh[0]];
        self.chained_with(s, xh, x, shift, fixed)
    }

    #[inline(always)]
    fn chained_with(&self, s: &mut Q31State, xh: [i32; 2], x: i32, shift: u32, fixed: bool) -> i32 {
        let [b0, b1, b2, a1, a2] = self.ba;
        let acc = i64::from(err_feedback(s))
            .wrapping_add(i64::from(b0) * i64::from(x))
            .wrapping_add(i64::from(b1) * i64::from(xh[0]))
            .wrapping_add(i64::from(b2) * i64::from(xh[1]))
            .wrapping_add(i64::from(a1) * i64::from(s.y[0]))
            .wrapping_add(i64::from(a2) * i64::from(s.y[1]));
        let (y, err) = quantise(acc, shift, fixed);
        s.err = err;
        s.y = [y, s.y[0]];
        y
    }

    /// The part of the accumulator that does not depend on the new input x: the fed-back
    /// error plus `b1·xh[0] + b2·xh[1] − a1·y1 − a2·y2` (`xh` the input history).
    ///
    /// With [`Q31Section::finish_fixed`] it splits [`Q31Section::update_chained_fixed`] in
    /// two: a cascade computes every section's partial sum from the old histories first,
    /// leaving only one multiply-accumulate and the quantisation per section on the path
    /// from the cascade's input to its output.
    #[inline(always)]
    pub fn partial(&self, s: &Q31State, xh: [i32; 2]) -> i64 {
        // The error is read first: LLVM's reassociation then keeps it at the start of the
        // sum, where the Cortex-M folds it into the first multiply-accumulate.
        let err = i64::from(err_feedback(s));
        let [_, b1, b2, a1, a2] = self.ba;
        err.wrapping_add(i64::from(b1) * i64::from(xh[0]))
            .wrapping_add(i64::from(b2) * i64::from(xh[1]))
            .wrapping_add(i64::from(a1) * i64::from(s.y[0]))
            .wrapping_add(i64::from(a2) * i64::from(s.y[1]))
    }

    /// The rest of the sample after [`Q31Section::partial`]: adds `b0·x`, quantises with the
    /// compile-time shift `F` (which must equal `self.shift`; `F = 0`: the section's own
    /// shift) and updates the output history and the error. The input history is not
    /// written.
    #[inline(always)]
    pub fn finish_fixed<const F: u32>(&self, s: &mut Q31State, partial: i64, x: i32) -> i32 {
        let acc = partial.wrapping_add(i64::from(self.ba[0]) * i64::from(x));
        let (y, err) = if F == 0 {
            quantise(acc, self.shift, false)
        } else {
            quantise(acc, F, true)
        };
        s.err = err;
        s.y = [y, s.y[0]];
        y
    }

    /// [`Q31Section::finish_fixed`] with the input and output as sign-extended `i64` (`x`
    /// must be an `i32` value).
    #[cfg(not(target_arch = "arm"))]
    #[inline(always)]
    fn finish_wide<const F: u32>(&self, s: &mut Q31State, partial: i64, x: i64) -> i64 {
        if F == 0 {
            return i64::from(self.finish_fixed::<0>(s, partial, x as i32));
        }
        let acc = partial.wrapping_add(i64::from(self.ba[0]).wrapping_mul(x));
        let wide = acc >> F;
        let y = wide as i32;
        // In range iff the low word sign-extends to the whole (as in `quantise`).
        let (y, wide) = if i64::from(y) == wide {
            (y, wide)
        } else {
            let r = rail((acc >> 32) as i32);
            (r, i64::from(r))
        };
        s.err = (acc as u32) & !(u32::MAX << F);
        s.y = [y, s.y[0]];
        wide
    }

    /// y = sat((err + b0·x − a1·y1) >> f): [`Q31Section::update`] for a first-order lag whose
    /// `b1 = b2 = a2 = 0`; only `y[0]` and `err` of the state are kept.
    #[inline]
    pub fn update_first_order_lag(&self, s: &mut Q31State, x: i32) -> i32 {
        let acc = i64::from(err_feedback(s))
            .wrapping_add(i64::from(self.ba[0]) * i64::from(x))
            .wrapping_add(i64::from(self.ba[3]) * i64::from(s.y[0]));
        let (y, err) = quantise(acc, self.shift, false);
        s.err = err;
        s.y[0] = y;
        y
    }
}

/// The fed-back error of `s` as it enters the accumulator.
///
/// The kernels leave `err < 2^(f mod 32) ≤ 2^31`, which reads the same as an `i32`; its sign
/// extension folds into the Cortex-M's multiply-accumulate chain (a zero extension costs an
/// extra add with carry). A hand-set `err ≥ 2^31` counts as `err − 2^32`.
#[inline(always)]
fn err_feedback(s: &Q31State) -> i32 {
    s.err as i32
}

/// A cascade of `N` sections with the shift `F` fixed at compile time (`F = 0`: each
/// section's own shift), section i + 1 taking its input history from section i's output
/// history (its own `x` is neither read nor written; only the first section keeps one).
///
/// The same result, bit for bit, as chaining [`Q31Section::update_fixed`] and
/// [`Q31Section::update_chained_fixed`]; the partial sums of all sections are formed first
/// (see [`Q31Section::partial`]).
#[inline(always)]
pub fn cascade_fixed<const N: usize, const F: u32>(
    c: &[Q31Section; N],
    s: &mut [Q31State; N],
    x: i32,
) -> i32 {
    let mut xh = match s.first_mut() {
        Some(s0) => {
            let h = s0.x;
            s0.x = [x, h[0]];
            h
        }
        None => return x,
    };
    #[cfg(target_arch = "arm")]
    {
        let mut x = x;
        for (c, s) in c.iter().zip(s.iter_mut()) {
            let p = c.partial(s, xh);
            xh = s.y;
            x = c.finish_fixed::<F>(s, p, x);
        }
        x
    }
    #[cfg(not(target_arch = "arm"))]
    {
        // Between sections the signal travels as its sign extension, which on a 64-bit
        // target is the shifted accumulator itself: no extension on the path from input to
        // output (what bounds a Smith step, whose loop u → ŷ → e → u runs through every
        // section).
        let mut x = i64::from(x);
        for (c, s) in c.iter().zip(s.iter_mut()) {
            let p = c.partial(s, xh);
            xh = s.y;
            x = c.finish_wide::<F>(s, p, x);
        }
        x as i32
    }
}

/// The accumulator's output (floor of acc / 2^f, saturated to i32) and the bits shifted out,
/// `acc mod 2^f`, for `f = shift mod 32`.
///
/// `fixed`: the shift is a compile-time constant, which selects the range test that is
/// cheaper then (both give the same answer).
#[inline(always)]
fn quantise(acc: i64, shift: u32, fixed: bool) -> (i32, u32) {
    let shift = shift & 31;
    let y = (acc >> shift) as i32;
    let hi = (acc >> 32) as i32;
    // acc >> f fits an i32 iff the bits of acc above bit 31 + f all equal bit 31 + f. For a
    // constant f ≥ 1: iff y (bits f..f+31) shifted back down by 32 − f, sign extending bit
    // 31 + f, is the high word (one compare with a shifted operand on the Cortex-M; on 64-bit
    // targets the same as y sign-extending to acc >> f). For any f: iff hi >> f equals y's
    // sign.
    let in_range = if fixed && shift != 0 {
        if cfg!(target_arch = "arm") {
            y >> (32 - shift) == hi
        } else {
            // The same test on the 64-bit shifted value: its low word sign-extends to it.
            i64::from(y) == acc >> shift
        }
    } else {
        hi >> shift == y >> 31
    };
    let y = if in_range { y } else { rail(hi) };
    let err = (acc as u32) & !(u32::MAX << shift);
    (y, err)
}

/// The rail of the accumulator's sign (high word `hi`): −1 ^ MAX = MIN, 0 ^ MAX = MAX.
#[cold]
#[inline(never)]
fn rail(hi: i32) -> i32 {
    (hi >> 31) ^ i32::MAX
}

/// a + b saturated, the same as [`i32::saturating_add`].
///
/// On the Cortex-M it is `qadd`. Elsewhere the overflow is a branch to an out-of-line rail,
/// which leaves a single add on the data path (the usual expansion derives the rail from the
/// sum, three dependent steps); in a Smith step, whose loop u → ŷ → e → u is bound by
/// latency, that matters.
#[inline(always)]
pub fn sat_add(a: i32, b: i32) -> i32 {
    #[cfg(target_arch = "arm")]
    {
        a.saturating_add(b)
    }
    #[cfg(not(target_arch = "arm"))]
    {
        match a.checked_add(b) {
            Some(sum) => sum,
            // An overflowing sum has b's sign.
            None => sign_rail(b),
        }
    }
}

/// a − b saturated, the same as [`i32::saturating_sub`]: `qsub` on the Cortex-M, elsewhere
/// a branch to the rail as in [`sat_add`].
#[inline(always)]
pub fn sat_sub(a: i32, b: i32) -> i32 {
    #[cfg(target_arch = "arm")]
    {
        a.saturating_sub(b)
    }
    #[cfg(not(target_arch = "arm"))]
    {
        match a.checked_sub(b) {
            Some(diff) => diff,
            // An overflowing difference has a's sign.
            None => sign_rail(a),
        }
    }
}

/// The rail of `x`'s sign: `i32::MIN` for negative `x`, else `i32::MAX`.
#[cfg(not(target_arch = "arm"))]
#[cold]
#[inline(never)]
fn sign_rail(x: i32) -> i32 {
    (x >> 31) ^ i32::MAX
}

/// Saturates an `i64` to the `i32` range.
#[inline]
pub fn saturate_i32(x: i64) -> i32 {
    if x > i64::from(i32::MAX) {
        i32::MAX
    } else if x < i64::from(i32::MIN) {
        i32::MIN
    } else {
        x as i32
    }
}

/// Physical value → Q31 with full scale `scale = 2^31 / full_scale`: round half away from
/// zero, saturate (NaN maps to 0; callers reject non-finite samples before).
///
/// ```
/// use controller_core::q31::from_phys;
/// assert_eq!(from_phys(2.5, 1.0), 3);
/// assert_eq!(from_phys(-2.5, 1.0), -3);
/// assert_eq!(from_phys(0.49999997, 1.0), 0);
/// assert_eq!(from_phys(1e10, 1.0), i32::MAX);
/// assert_eq!(from_phys(-1.0, 2_147_483_648.0), i32::MIN);
/// ```
#[inline]
pub fn from_phys(x: f32, scale: f32) -> i32 {
    let v = x * scale;
    // `as` truncates toward zero, saturates, and maps NaN to 0; v − trunc(v) is exact.
    let t = v as i32;
    let frac = v - t as f32;
    if frac >= 0.5 {
        t.saturating_add(1)
    } else if frac <= -0.5 {
        t.saturating_sub(1)
    } else {
        t
    }
}

/// Q31 → physical value with `inv_scale = full_scale / 2^31`.
#[inline]
pub fn to_phys(q: i32, inv_scale: f32) -> f32 {
    q as f32 * inv_scale
}
