//! Float section kernels, f32 and f64: DF1 (the one the runtime uses) and DF2T.
//!
//! Both evaluate the convention of [`crate::coefficients`]. DF1 sums in a fixed order,
//! `(((b1·x1 + b2·x2) − a2·y2) − a1·y1) + b0·x`, with no fused multiply-add, so the result is
//! the same bit for bit on every IEEE target (host and Cortex-M).
//!
//! The runtime uses DF1. With the current input summed last (so that through a cascade the
//! latency is one multiply-add a section) DF1 and DF2T cost the same within noise in the
//! bare-cascade benchmark (`cascade_4_sections` in benches/step.rs, both at about 0.9× idsp's
//! f32 DF1 cascade); DF1's state holds only past inputs and outputs, so the bumpless swap and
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

use core::ops::{Add, Mul, Neg};

/// The arithmetic the float kernels need; implemented for `f32` and `f64`.
pub trait Float:
    Copy + Default + PartialOrd + Add<Output = Self> + Mul<Output = Self> + Neg<Output = Self>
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

/// One float section ready to run: `[b0, b1, b2, −a1, −a2]` (feedback terms negated).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Biquad<T> {
    /// `[b0, b1, b2, −a1, −a2]`.
    pub ba: [T; 5],
}

/// DF1 history: x\[k−1\], x\[k−2\] and y\[k−1\], y\[k−2\].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Df1<T> {
    /// x\[k−1\], x\[k−2\].
    pub x: [T; 2],
    /// y\[k−1\], y\[k−2\].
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
        let [b0, b1, b2, a1, a2] = c;
        Biquad {
            ba: [b0, b1, b2, -a1, -a2],
        }
    }

    /// From an f64 [`Section`](crate::coefficients::Section), numerator scaled by `gain`.
    pub fn from_section(s: &crate::coefficients::Section, gain: f64) -> Self {
        Self::new([
            T::from_f64(gain * s.b0),
            T::from_f64(gain * s.b1),
            T::from_f64(gain * s.b2),
            T::from_f64(s.a1),
            T::from_f64(s.a2),
        ])
    }

    /// The pass-through section.
    pub fn identity() -> Self {
        Biquad {
            ba: [T::ONE, T::ZERO, T::ZERO, T::ZERO, T::ZERO],
        }
    }

    /// One DF1 sample.
    #[inline]
    pub fn update(&self, s: &mut Df1<T>, x: T) -> T {
        let [b0, b1, b2, na1, na2] = self.ba;
        // The current input enters last: through a cascade the latency is one multiply-add a
        // section, as in DF2T (the history terms are ready early).
        let y = b1 * s.x[0] + b2 * s.x[1] + na2 * s.y[1] + na1 * s.y[0] + b0 * x;
        s.x = [x, s.x[0]];
        s.y = [y, s.y[0]];
        y
    }

    /// [`Biquad::update`] with the input history `xh` in place of the state's x, which is
    /// neither read nor written (a cascade section fed by the previous section's output).
    #[inline]
    pub fn update_chained(&self, s: &mut Df1<T>, xh: [T; 2], x: T) -> T {
        let [b0, b1, b2, na1, na2] = self.ba;
        let y = b1 * xh[0] + b2 * xh[1] + na2 * s.y[1] + na1 * s.y[0] + b0 * x;
        s.y = [y, s.y[0]];
        y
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
