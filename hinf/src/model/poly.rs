//! Real polynomials in s: arithmetic, the adjoint `P*(s) = P(−s)`, division,
//! evaluation and the substitution `x = s²` for even polynomials.
//!
//! Coefficients are stored **lowest power first** (`coeffs()[i]` multiplies
//! `sᶦ`). Design files and exported controllers use the MATLAB /
//! python-control convention, highest power first: convert with
//! [`Poly::from_desc`] and [`Poly::to_desc`].
//!
//! ```
//! use hinf::model::poly::Poly;
//! let a = Poly::from_desc(&[1.0, 3.0, 2.0]); // s² + 3s + 2
//! assert_eq!(a.coeffs(), &[2.0, 3.0, 1.0]);
//! assert_eq!(a.eval(1.0), 6.0);
//! assert_eq!(a.adjoint().to_desc(), vec![1.0, -3.0, 2.0]);
//! ```

use std::fmt;
use std::ops::{Add, Mul, Neg, Sub};

use num_complex::Complex64;
use serde::{Deserialize, Serialize};

/// A real polynomial in s, lowest power first, with no zero leading coefficient
/// (the zero polynomial has no coefficients).
#[derive(Clone, Debug, PartialEq, Default, Serialize, Deserialize)]
#[serde(into = "Vec<f64>", from = "Vec<f64>")]
pub struct Poly {
    coef: Vec<f64>,
}

impl From<Vec<f64>> for Poly {
    fn from(v: Vec<f64>) -> Self {
        Poly::new(v)
    }
}

impl From<Poly> for Vec<f64> {
    fn from(p: Poly) -> Self {
        p.coef
    }
}

impl Poly {
    /// A polynomial from coefficients lowest power first; exact zero leading
    /// coefficients are dropped.
    pub fn new(mut ascending: Vec<f64>) -> Self {
        while ascending.last() == Some(&0.0) {
            ascending.pop();
        }
        Poly { coef: ascending }
    }

    /// A polynomial from coefficients highest power first (MATLAB convention).
    pub fn from_desc(descending: &[f64]) -> Self {
        Poly::new(descending.iter().rev().copied().collect())
    }

    /// The coefficients highest power first (MATLAB convention); `[0.0]` for
    /// the zero polynomial.
    pub fn to_desc(&self) -> Vec<f64> {
        if self.coef.is_empty() {
            return vec![0.0];
        }
        self.coef.iter().rev().copied().collect()
    }

    /// The zero polynomial.
    pub fn zero() -> Self {
        Poly { coef: Vec::new() }
    }

    /// The constant polynomial `c`.
    pub fn constant(c: f64) -> Self {
        Poly::new(vec![c])
    }

    /// The constant polynomial 1.
    pub fn one() -> Self {
        Poly::constant(1.0)
    }

    /// `c·sᵏ`.
    pub fn monomial(k: usize, c: f64) -> Self {
        let mut v = vec![0.0; k + 1];
        v[k] = c;
        Poly::new(v)
    }

    /// The monic real polynomial with the given roots. Complex roots must come
    /// in conjugate pairs; the imaginary residue of the product is dropped.
    pub fn from_roots(roots: &[Complex64]) -> Self {
        let mut c = vec![Complex64::new(1.0, 0.0)];
        for &r in roots {
            let mut next = vec![Complex64::new(0.0, 0.0); c.len() + 1];
            for (i, &ci) in c.iter().enumerate() {
                next[i + 1] += ci;
                next[i] -= ci * r;
            }
            c = next;
        }
        Poly::new(c.into_iter().map(|z| z.re).collect())
    }

    /// The coefficients, lowest power first.
    pub fn coeffs(&self) -> &[f64] {
        &self.coef
    }

    /// The coefficient of `sᶦ` (zero beyond the degree).
    pub fn coeff(&self, i: usize) -> f64 {
        self.coef.get(i).copied().unwrap_or(0.0)
    }

    /// True for the zero polynomial.
    pub fn is_zero(&self) -> bool {
        self.coef.is_empty()
    }

    /// The degree; 0 for constants and for the zero polynomial.
    pub fn degree(&self) -> usize {
        self.coef.len().saturating_sub(1)
    }

    /// The leading coefficient (0 for the zero polynomial).
    pub fn leading(&self) -> f64 {
        self.coef.last().copied().unwrap_or(0.0)
    }

    /// True when every coefficient is finite.
    pub fn is_finite(&self) -> bool {
        self.coef.iter().all(|c| c.is_finite())
    }

    /// The largest coefficient magnitude.
    pub fn norm_inf(&self) -> f64 {
        self.coef.iter().fold(0.0, |m, c| m.max(c.abs()))
    }

    /// Evaluate at a real point (Horner).
    pub fn eval(&self, x: f64) -> f64 {
        self.coef.iter().rev().fold(0.0, |acc, &c| acc * x + c)
    }

    /// Evaluate at a complex point (Horner).
    pub fn eval_c(&self, z: Complex64) -> Complex64 {
        self.coef
            .iter()
            .rev()
            .fold(Complex64::new(0.0, 0.0), |acc, &c| acc * z + c)
    }

    /// Evaluate on the imaginary axis, at `s = jω`.
    pub fn eval_jw(&self, omega: f64) -> Complex64 {
        self.eval_c(Complex64::new(0.0, omega))
    }

    /// `|P(jω)|²` in real arithmetic: `P(jω) = E(−ω²) + jω·O(−ω²)` with E
    /// and O the even- and odd-power coefficients, each by Horner (the
    /// same sums as complex Horner at `jω`, at a quarter of the work).
    pub fn abs2_jw(&self, omega: f64) -> f64 {
        let y = -omega * omega;
        let (mut even, mut odd) = (0.0, 0.0);
        for pair in self.coef.chunks(2).rev() {
            even = even * y + pair[0];
            odd = odd * y + pair.get(1).copied().unwrap_or(0.0);
        }
        let im = omega * odd;
        even * even + im * im
    }

    /// The adjoint `P*(s) = P(−s)`.
    pub fn adjoint(&self) -> Self {
        Poly::new(
            self.coef
                .iter()
                .enumerate()
                .map(|(i, &c)| if i % 2 == 1 { -c } else { c })
                .collect(),
        )
    }

    /// The derivative dP/ds.
    pub fn derivative(&self) -> Self {
        Poly::new(
            self.coef
                .iter()
                .enumerate()
                .skip(1)
                .map(|(i, &c)| c * i as f64)
                .collect(),
        )
    }

    /// `c·P`.
    pub fn scale(&self, c: f64) -> Self {
        Poly::new(self.coef.iter().map(|&x| x * c).collect())
    }

    /// `P` divided by its leading coefficient.
    pub fn monic(&self) -> Self {
        let l = self.leading();
        if l == 0.0 {
            self.clone()
        } else {
            self.scale(1.0 / l)
        }
    }

    /// Drop leading coefficients whose magnitude is at most `rel_tol` times the
    /// largest coefficient (for results of cancelling arithmetic).
    pub fn trim_relative(&self, rel_tol: f64) -> Self {
        let tol = self.norm_inf() * rel_tol;
        let mut v = self.coef.clone();
        while v.last().is_some_and(|c| c.abs() <= tol) {
            v.pop();
        }
        Poly { coef: v }
    }

    /// Set to exactly zero every coefficient at most `rel_tol` times the
    /// largest one.
    pub fn chop(&self, rel_tol: f64) -> Self {
        let tol = self.norm_inf() * rel_tol;
        Poly::new(
            self.coef
                .iter()
                .map(|&c| if c.abs() <= tol { 0.0 } else { c })
                .collect(),
        )
    }

    /// The even part in `x = s²`: `Q` with `Q(s²)` equal to the even-power
    /// terms of `P` (odd-power terms are ignored; for an even polynomial such
    /// as `P·P*` they are rounding noise).
    pub fn even_in_x(&self) -> Self {
        Poly::new(self.coef.iter().step_by(2).copied().collect())
    }

    /// `Q(s²)` from `Q(x)`: the inverse of [`Poly::even_in_x`].
    pub fn x_to_s_squared(&self) -> Self {
        let mut v = vec![0.0; 2 * self.coef.len()];
        for (i, &c) in self.coef.iter().enumerate() {
            v[2 * i] = c;
        }
        Poly::new(v)
    }

    /// Polynomial division: `(q, r)` with `self = q·d + r`, `deg r < deg d`.
    /// Returns `None` when `d` is the zero polynomial.
    pub fn div_rem(&self, d: &Poly) -> Option<(Poly, Poly)> {
        if d.is_zero() {
            return None;
        }
        let n = self.coef.len();
        let m = d.coef.len();
        if n < m {
            return Some((Poly::zero(), self.clone()));
        }
        let mut r = self.coef.clone();
        let mut q = vec![0.0; n - m + 1];
        let lead = d.leading();
        for k in (0..q.len()).rev() {
            let c = r[k + m - 1] / lead;
            q[k] = c;
            for j in 0..m {
                r[k + j] -= c * d.coef[j];
            }
            r[k + m - 1] = 0.0;
        }
        r.truncate(m - 1);
        Some((Poly::new(q), Poly::new(r)))
    }

    /// The roots (with multiplicity) from the eigenvalues of the balanced
    /// companion matrix, each polished by Newton's method on `P` itself.
    /// Exact zero low-order coefficients give exact roots at 0.
    pub fn roots(&self) -> Vec<Complex64> {
        crate::model::roots::roots(self)
    }

    /// True when every root has a strictly negative real part.
    pub fn is_hurwitz(&self) -> bool {
        !self.is_zero() && self.roots().iter().all(|r| r.re < 0.0)
    }
}

impl Add for &Poly {
    type Output = Poly;
    fn add(self, o: &Poly) -> Poly {
        let n = self.coef.len().max(o.coef.len());
        Poly::new((0..n).map(|i| self.coeff(i) + o.coeff(i)).collect())
    }
}

impl Sub for &Poly {
    type Output = Poly;
    fn sub(self, o: &Poly) -> Poly {
        let n = self.coef.len().max(o.coef.len());
        Poly::new((0..n).map(|i| self.coeff(i) - o.coeff(i)).collect())
    }
}

impl Mul for &Poly {
    type Output = Poly;
    fn mul(self, o: &Poly) -> Poly {
        if self.is_zero() || o.is_zero() {
            return Poly::zero();
        }
        let mut v = vec![0.0; self.coef.len() + o.coef.len() - 1];
        for (i, &a) in self.coef.iter().enumerate() {
            for (j, &b) in o.coef.iter().enumerate() {
                v[i + j] += a * b;
            }
        }
        Poly::new(v)
    }
}

impl Neg for &Poly {
    type Output = Poly;
    fn neg(self) -> Poly {
        self.scale(-1.0)
    }
}

macro_rules! forward_owned {
    ($tr:ident, $f:ident) => {
        impl $tr for Poly {
            type Output = Poly;
            fn $f(self, o: Poly) -> Poly {
                (&self).$f(&o)
            }
        }
        impl $tr<&Poly> for Poly {
            type Output = Poly;
            fn $f(self, o: &Poly) -> Poly {
                (&self).$f(o)
            }
        }
        impl $tr<Poly> for &Poly {
            type Output = Poly;
            fn $f(self, o: Poly) -> Poly {
                self.$f(&o)
            }
        }
    };
}
forward_owned!(Add, add);
forward_owned!(Sub, sub);
forward_owned!(Mul, mul);

impl fmt::Display for Poly {
    /// Highest power first, e.g. `s^2 + 3 s + 2`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.is_zero() {
            return write!(f, "0");
        }
        let mut first = true;
        for (i, &c) in self.coef.iter().enumerate().rev() {
            if c == 0.0 {
                continue;
            }
            let (sign, mag) = if c < 0.0 { ("-", -c) } else { ("+", c) };
            if first {
                if c < 0.0 {
                    write!(f, "-")?;
                }
            } else {
                write!(f, " {sign} ")?;
            }
            first = false;
            let show_mag = i == 0 || mag != 1.0;
            if show_mag {
                write!(f, "{mag}")?;
            }
            match i {
                0 => {}
                1 => write!(f, "{}s", if show_mag { " " } else { "" })?,
                _ => write!(f, "{}s^{i}", if show_mag { " " } else { "" })?,
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn division_reconstructs_the_dividend() {
        let n = Poly::from_desc(&[1.0, -2.0, 0.5, 3.0, 7.0]);
        let d = Poly::from_desc(&[2.0, 1.0, -1.0]);
        let (q, r) = n.div_rem(&d).unwrap();
        assert!(r.degree() < d.degree());
        let back = &(&q * &d) + &r;
        for i in 0..5 {
            assert!((back.coeff(i) - n.coeff(i)).abs() < 1e-12);
        }
    }

    #[test]
    fn abs2_on_the_axis_matches_complex_evaluation() {
        let p = Poly::from_desc(&[3.0, -1.0, 2.0, 5.0, 0.5, -7.0]);
        for w in [0.0, 1e-3, 0.7, 2.0, 1e3] {
            let want = p.eval_jw(w).norm_sqr();
            assert!((p.abs2_jw(w) - want).abs() <= 1e-14 * want, "{w}");
        }
    }

    #[test]
    fn adjoint_evaluates_at_minus_s() {
        let p = Poly::from_desc(&[3.0, -1.0, 2.0, 5.0]);
        for x in [-2.0, 0.3, 1.7] {
            assert_eq!(p.adjoint().eval(x), p.eval(-x));
        }
    }

    #[test]
    fn even_substitution_round_trips() {
        let a = Poly::from_desc(&[1.0, 3.0, 2.0]);
        let e = &a * &a.adjoint();
        let x = e.even_in_x();
        assert_eq!(x.x_to_s_squared(), e);
    }

    #[test]
    fn from_roots_matches_product() {
        let p = Poly::from_roots(&[
            Complex64::new(-1.0, 0.0),
            Complex64::new(-2.0, 1.0),
            Complex64::new(-2.0, -1.0),
        ]);
        // (s+1)(s²+4s+5) = s³ + 5s² + 9s + 5
        assert_eq!(p.to_desc(), vec![1.0, 5.0, 9.0, 5.0]);
    }

    #[test]
    fn display_is_readable() {
        assert_eq!(
            Poly::from_desc(&[1.0, -3.0, 0.0, 2.0]).to_string(),
            "s^3 - 3 s^2 + 2"
        );
    }
}
