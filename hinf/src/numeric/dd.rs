//! Double-double arithmetic: a value as an unevaluated sum `hi + lo` of two
//! f64, about 106 bits of precision, for reference computations whose own
//! rounding must be far below what they check.

/// A double-double number `hi + lo` (|lo| ≤ ulp(hi)/2): the reference law's
/// signals, so that its own rounding (≈1e-32 relative) is far below the f64
/// runtime's. A high-order direct form with poles near z = 1 amplifies the
/// rounding of each output by up to 1/|A(1)|; in plain f64 that alone made
/// the reference err by ≈1e-12 on the Padé designs.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Dd {
    /// The leading part.
    pub hi: f64,
    /// The trailing part, |lo| ≤ ulp(hi)/2.
    pub lo: f64,
}

impl Dd {
    /// Knuth's TwoSum: a + b exactly as hi + lo.
    pub fn two_sum(a: f64, b: f64) -> Self {
        let hi = a + b;
        let bb = hi - a;
        Dd {
            hi,
            lo: (a - (hi - bb)) + (b - bb),
        }
    }

    /// self + o.
    pub fn plus(self, o: Dd) -> Dd {
        let s = Dd::two_sum(self.hi, o.hi);
        let lo = s.lo + self.lo + o.lo;
        Dd::two_sum(s.hi, lo)
    }

    /// x exactly.
    pub fn from_f64(x: f64) -> Self {
        Dd { hi: x, lo: 0.0 }
    }

    /// −self.
    pub fn negated(self) -> Dd {
        Dd {
            hi: -self.hi,
            lo: -self.lo,
        }
    }

    /// self·o (the leading product's error from a fused multiply-add).
    pub fn times(self, o: Dd) -> Dd {
        let p = self.hi * o.hi;
        let e = self.hi.mul_add(o.hi, -p) + (self.hi * o.lo + self.lo * o.hi);
        Dd::two_sum(p, e)
    }
}
