//! Float section kernels, f32 and f64: DF1 (the one the runtime uses) and DF2T.
//!
//! Both evaluate the convention of [`crate::coefficients`]. The runtime's DF1 runs in increment
//! form ([`Biquad::update`]): `y = y1 + d` with `d` summed in a fixed order from the numerator's
//! DC sum, the denominator's distance to an integrator and the last increments, with no fused
//! multiply-add, so the result is the same bit for bit on every IEEE target (host and
//! Cortex-M). At 20 Hz the paper's sections have poles and zeros within 0.1 of z = 1, where the
//! textbook DF1 sum `b0·x + b1·x1 + b2·x2 − a1·y1 − a2·y2` loses a factor 1/(1 + a1 + a2) ≈ 200
//! of f32's precision to cancellation (1.2e-5…3.9e-5 of max |u| on the paper's designs against
//! the f64 law); the increment form keeps most of it (1.1e-6…7.9e-6).
//!
//! DF1 and DF2T cost about the same in the bare-cascade benchmark (`cascade_4_sections` in
//! benches/step.rs); DF1's state holds only past inputs and outputs, so the bumpless swap and
//! the anti-windup's integrator-as-feedback form stay exact when coefficients change, and in
//! Q31 DF1 quantises only once per section.
//!
//! ```
//! use controller_core::float::{Biquad, Df1};
//! // y = x + y1: a discrete integrator.
//! let c = Biquad::<f64>::new([1.0, 0.0, 0.0, -1.0, 0.0]);
//! let mut s = Df1::default();
//! for _ in 0..3 { c.update(&mut s, 0.5); }
//! assert_eq!(s.y[0], 1.5);
//! ```

use core::ops::{Add, Mul, Neg, Sub};

/// The arithmetic the float kernels need; implemented for `f32` and `f64`.
pub trait Float:
    Copy
    + Default
    + PartialOrd
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Neg<Output = Self>
{
    /// 1.
    const ONE: Self;
    /// 0.
    const ZERO: Self;
    /// From an f64 coefficient (rounds to nearest for f32).
    fn from_f64(x: f64) -> Self;
    /// To f64 (exact).
    fn to_f64(self) -> f64;
    /// Neither NaN nor infinite.
    fn is_finite(self) -> bool;
}

impl Float for f32 {
    const ONE: Self = 1.0;
    const ZERO: Self = 0.0;
    #[inline]
    fn from_f64(x: f64) -> Self {
        x as f32
    }
    #[inline]
    fn to_f64(self) -> f64 {
        f64::from(self)
    }
    #[inline]
    fn is_finite(self) -> bool {
        f32::is_finite(self)
    }
}

impl Float for f64 {
    const ONE: Self = 1.0;
    const ZERO: Self = 0.0;
    #[inline]
    fn from_f64(x: f64) -> Self {
        x
    }
    #[inline]
    fn to_f64(self) -> f64 {
        self
    }
    #[inline]
    fn is_finite(self) -> bool {
        f64::is_finite(self)
    }
}

/// One float section ready to run, in two forms of the same coefficients.
///
/// `ba` is the DF1 form `[b0, b1, b2, −a1, −a2]` (feedback terms negated): the tracking lag and
/// DF2T read it. `inc` is the increment form the DF1 kernels run,
/// `[s, b0, −b2, −g, a2]` with `s = b0 + b1 + b2` (the numerator's DC sum) and
/// `g = 1 + a1 + a2` (the denominator's), both formed in f64 before rounding to `T`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Biquad<T> {
    /// `[b0, b1, b2, −a1, −a2]`.
    pub ba: [T; 5],
    /// `[b0 + b1 + b2, b0, −b2, −(1 + a1 + a2), a2]`.
    pub inc: [T; 5],
}

/// DF1 history in increment form: the last input and output and their last increments.
///
/// `x = [x[k−1], x[k−1] − x[k−2]]`, `y = [y[k−1], y[k−1] − y[k−2]]` (the output increment as
/// computed, before the rounding of `y[k−1]` itself). The same history of past inputs and
/// outputs as `[x1, x2]`, `[y1, y2]`, in the coordinates that keep a slow signal's precision.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Df1<T> {
    /// x\[k−1\] and x\[k−1\] − x\[k−2\].
    pub x: [T; 2],
    /// y\[k−1\] and y\[k−1\] − y\[k−2\].
    pub y: [T; 2],
}

/// DF2T state: the two delayed partial sums.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Df2t<T> {
    /// s1, s2.
    pub s: [T; 2],
}

impl<T: Float> Biquad<T> {
    /// A section from `[b0, b1, b2, a1, a2]` in the crate's sign convention.
    pub fn new(c: [T; 5]) -> Self {
        Self::from_f64(c.map(T::to_f64))
    }

    /// A section from f64 `[b0, b1, b2, a1, a2]`: each coefficient, and the sums of the
    /// increment form, rounded once to `T`.
    pub fn from_f64(c: [f64; 5]) -> Self {
        let [b0, b1, b2, a1, a2] = c;
        let t = T::from_f64;
        Biquad {
            ba: [t(b0), t(b1), t(b2), t(-a1), t(-a2)],
            inc: [t(b0 + b1 + b2), t(b0), t(-b2), t(-(1.0 + a1 + a2)), t(a2)],
        }
    }

    /// From an f64 [`Section`](crate::coefficients::Section), numerator scaled by `gain`.
    pub fn from_section(s: &crate::coefficients::Section, gain: f64) -> Self {
        Self::from_f64([gain * s.b0, gain * s.b1, gain * s.b2, s.a1, s.a2])
    }

    /// The pass-through section.
    pub fn identity() -> Self {
        Self::from_f64([1.0, 0.0, 0.0, 0.0, 0.0])
    }

    /// One DF1 sample, in increment form.
    ///
    /// `y = y1 + d`, `d = s·x1 − b2·dx1 − g·y1 + a2·dy1 + b0·(x − x1)`: the same law as
    /// `b0·x + b1·x1 + b2·x2 − a1·y1 − a2·y2`, but with poles or zeros near z = 1 (slow
    /// sections at a fast sample rate) the large, nearly cancelling coefficient sums of DF1 are
    /// never formed: `s` and `g` carry the DC gain and the poles' distance to 1 to full relative
    /// precision, and the history terms are of the size of the increment, not of |y| (in DF1
    /// each product and partial sum of size |y| is rounded, each error then amplified by up to
    /// the DC gain 1/g ≈ 200 here). For f32 this takes the error of the paper's designs from
    /// 1.2e-5…3.9e-5 to 1.1e-6…7.9e-6 of max |u| (tests/tests/runtime_vs_host.rs); the critical
    /// path through a cascade stays one multiply-add a section, and the Smith step costs ≈15 %
    /// more than in DF1 (benches/step.rs).
    #[inline]
    pub fn update(&self, s: &mut Df1<T>, x: T) -> T {
        let (y, dx, d) = self.increment(s, s.x, x);
        s.x = [x, dx];
        s.y = [y, d];
        y
    }

    /// [`Biquad::update`] with the input history `xh` (`[x1, dx1]`) in place of the state's x,
    /// which is neither read nor written (a cascade section fed by the previous section's
    /// output, whose [`Df1::y`] is this history).
    #[inline]
    pub fn update_chained(&self, s: &mut Df1<T>, xh: [T; 2], x: T) -> T {
        let (y, _, d) = self.increment(s, xh, x);
        s.y = [y, d];
        y
    }

    /// (y, x − x1, d) for input `x` with input history `xh`.
    #[inline(always)]
    fn increment(&self, s: &Df1<T>, xh: [T; 2], x: T) -> (T, T, T) {
        let [c_s, b0, nb2, ng, a2] = self.inc;
        // b0·(x − x1) as b0·x − b0·x1, the history terms summed first: through a cascade the
        // latency is one multiply-add a section, as in DF1 (the same rounded b0 in both
        // products keeps the DC gain s/g exact).
        let h = c_s * xh[0] + nb2 * xh[1] + ng * s.y[0] + a2 * s.y[1] - b0 * xh[0];
        let p = b0 * x;
        ((s.y[0] + h) + p, x - xh[0], h + p)
    }

    /// One DF2T sample (for comparison; the runtime uses DF1).
    #[inline]
    pub fn update_df2t(&self, s: &mut Df2t<T>, x: T) -> T {
        let [b0, b1, b2, na1, na2] = self.ba;
        let y = b0 * x + s.s[0];
        s.s = [b1 * x + na1 * y + s.s[1], b2 * x + na2 * y];
        y
    }
}
