//! Rational transfer functions `num(s)/den(s)` and the loop algebra on them.

use num_complex::Complex64;
use serde::{Deserialize, Serialize};

use crate::model::poly::Poly;

/// A SISO transfer function `num(s)/den(s)`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Rational {
    /// Numerator polynomial.
    pub num: Poly,
    /// Denominator polynomial.
    pub den: Poly,
}

impl Rational {
    /// `num/den`.
    pub fn new(num: Poly, den: Poly) -> Self {
        Rational { num, den }
    }

    /// The constant `k`.
    pub fn constant(k: f64) -> Self {
        Rational::new(Poly::constant(k), Poly::one())
    }

    /// Evaluate at a complex point.
    pub fn eval_c(&self, s: Complex64) -> Complex64 {
        self.num.eval_c(s) / self.den.eval_c(s)
    }

    /// Evaluate at `s = jω`.
    pub fn eval_jw(&self, omega: f64) -> Complex64 {
        self.eval_c(Complex64::new(0.0, omega))
    }

    /// The product `self·o` (no cancellation).
    pub fn mul(&self, o: &Rational) -> Rational {
        Rational::new(&self.num * &o.num, &self.den * &o.den)
    }

    /// The sum `self + o` (no cancellation).
    pub fn add(&self, o: &Rational) -> Rational {
        Rational::new(
            &(&self.num * &o.den) + &(&o.num * &self.den),
            &self.den * &o.den,
        )
    }

    /// The closed loop `self/(1 + self)` of a unity negative-feedback loop.
    pub fn complementary(&self) -> Rational {
        Rational::new(self.num.clone(), &self.den + &self.num)
    }

    /// The sensitivity `1/(1 + self)`.
    pub fn sensitivity(&self) -> Rational {
        Rational::new(self.den.clone(), &self.den + &self.num)
    }

    /// The relative degree `deg den − deg num` (negative when improper).
    pub fn relative_degree(&self) -> i64 {
        self.den.degree() as i64 - self.num.degree() as i64
    }

    /// The poles (roots of the denominator).
    pub fn poles(&self) -> Vec<Complex64> {
        self.den.roots()
    }

    /// The zeros (roots of the numerator).
    pub fn zeros(&self) -> Vec<Complex64> {
        self.num.roots()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sensitivities_add_to_one() {
        let l = Rational::new(
            Poly::from_desc(&[2.0]),
            Poly::from_desc(&[1.0, 3.0, 2.0, 0.0]),
        );
        for w in [0.01, 0.5, 3.0] {
            let s = l.sensitivity().eval_jw(w);
            let t = l.complementary().eval_jw(w);
            assert!((s + t - 1.0).norm() < 1e-14);
        }
    }
}
