//! The coupled Diophantine equations of step 2 (F, G, H) and the linear
//! algebra on polynomial coefficients they need: convolution matrices, the
//! Sylvester system and exact division by least squares.

use nalgebra::{DMatrix, DVector};

use crate::model::poly::Poly;

/// Relative residual `‖num − q·den‖∞/‖num‖∞` above which a division that
/// theory says is exact is rejected: the operands carry ~1e-14 relative
/// rounding; 1e-8 still flags any real remainder.
pub const EXACT_DIVISION_TOL: f64 = 1e-8;

/// Smallest reciprocal condition estimate of the Sylvester matrix (|min
/// pivot|/|max pivot| of its LU) accepted as non-singular.
pub const SYLVESTER_RCOND_MIN: f64 = 1e-14;

/// A failure of the step-2 linear algebra.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DiophantineError {
    /// The Sylvester matrix is singular: the two polynomials share a root.
    #[error("Sylvester system singular (pivot ratio {rcond:.2e}): the polynomials are not coprime")]
    Singular {
        /// The pivot ratio found.
        rcond: f64,
    },
    /// A division that must be exact left a remainder.
    #[error("division of {what} is not exact: relative residual {residual:.3e} > {tolerance:.1e}")]
    NotExact {
        /// Which division.
        what: &'static str,
        /// The relative residual.
        residual: f64,
        /// [`EXACT_DIVISION_TOL`].
        tolerance: f64,
    },
}

/// The matrix of `x ↦ p·x` for `x` with `cols` coefficients, with `rows` rows
/// (at least `deg p + cols`), lowest power first.
pub fn conv_matrix(p: &Poly, cols: usize, rows: usize) -> DMatrix<f64> {
    let mut m = DMatrix::zeros(rows, cols);
    for j in 0..cols {
        for (i, &c) in p.coeffs().iter().enumerate() {
            if i + j < rows {
                m[(i + j, j)] = c;
            }
        }
    }
    m
}

/// Solve `d·G + F·a = r` for `F` with `deg F < deg d` and the `G` that
/// makes the system square; unique when `d` and `a` are coprime.
pub fn solve_bezout(d: &Poly, a: &Poly, r: &Poly) -> Result<(Poly, Poly), DiophantineError> {
    let n = d.degree();
    let m = a.degree();
    let top = r.degree().max(n + m.max(1) - 1);
    let g_len = top + 1 - n;
    let rows = top + 1;
    let mut sys = DMatrix::zeros(rows, rows);
    sys.view_mut((0, 0), (rows, n))
        .copy_from(&conv_matrix(a, n, rows));
    sys.view_mut((0, n), (rows, g_len))
        .copy_from(&conv_matrix(d, g_len, rows));
    let rhs = DVector::from_iterator(rows, (0..rows).map(|i| r.coeff(i)));
    let lu = sys.lu();
    let u = lu.u();
    let diag = u.diagonal().map(f64::abs);
    let rcond = diag.min() / diag.max();
    if rcond.is_nan() || rcond < SYLVESTER_RCOND_MIN {
        return Err(DiophantineError::Singular { rcond });
    }
    let x = lu.solve(&rhs).ok_or(DiophantineError::Singular { rcond })?;
    let f = Poly::new(x.rows(0, n).iter().copied().collect());
    let g = Poly::new(x.rows(n, g_len).iter().copied().collect());
    Ok((f, g))
}

/// The quotient of a division known to be exact, by least squares on the
/// convolution matrix of `den` (stable for any root location, unlike long
/// division), with the relative residual.
pub fn exact_quotient(num: &Poly, den: &Poly) -> (Poly, f64) {
    if num.is_zero() {
        return (Poly::zero(), 0.0);
    }
    if den.degree() > num.degree() || den.is_zero() {
        return (Poly::zero(), 1.0);
    }
    let q_len = num.degree() - den.degree() + 1;
    let rows = num.degree() + 1;
    let m = conv_matrix(den, q_len, rows);
    let b = DVector::from_iterator(rows, (0..rows).map(|i| num.coeff(i)));
    let qr = m.clone().qr();
    let mut qtb = b.clone();
    qr.q_tr_mul(&mut qtb);
    let q = match qr.r().solve_upper_triangular(&qtb.rows(0, q_len)) {
        Some(q) => q,
        None => return (Poly::zero(), 1.0),
    };
    let resid = (&m * &q - &b).amax() / num.norm_inf();
    (Poly::new(q.iter().copied().collect()), resid)
}

/// [`exact_quotient`] with the residual checked against [`EXACT_DIVISION_TOL`].
pub fn divide_exact(num: &Poly, den: &Poly, what: &'static str) -> Result<Poly, DiophantineError> {
    let (q, residual) = exact_quotient(num, den);
    if residual.is_finite() && residual <= EXACT_DIVISION_TOL {
        Ok(q)
    } else {
        Err(DiophantineError::NotExact {
            what,
            residual,
            tolerance: EXACT_DIVISION_TOL,
        })
    }
}

/// `num/den` for a `num` that `den` divides up to rounding concentrated at
/// den's roots: the remainder `num mod den` (the lowest-degree polynomial
/// that matches `num` there, found by long division) is dropped, and the
/// rest divided by [`exact_quotient`]. Least squares alone would spread
/// that remainder over every coefficient of the quotient, including small
/// leading ones that set the high-frequency response. The dropped
/// remainder, relative to `‖num‖∞`, is checked against [`EXACT_DIVISION_TOL`].
pub fn divide_dropping_remainder(
    num: &Poly,
    den: &Poly,
    what: &'static str,
) -> Result<Poly, DiophantineError> {
    let not_exact = |residual| DiophantineError::NotExact {
        what,
        residual,
        tolerance: EXACT_DIVISION_TOL,
    };
    let (_, rem) = num.div_rem(den).ok_or(not_exact(f64::NAN))?;
    let residual = rem.norm_inf() / num.norm_inf();
    if !(residual.is_finite() && residual <= EXACT_DIVISION_TOL) {
        return Err(not_exact(residual));
    }
    divide_exact(&(num - &rem), den, what)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bezout_solution_satisfies_the_equation() {
        let d = Poly::from_desc(&[1.0, -4.0, 5.0, -2.0]);
        let a = Poly::from_desc(&[1.0, 3.0, 2.0, 0.0]);
        let r = Poly::from_desc(&[3.0, 0.0, 1.0, 7.0]);
        let (f, g) = solve_bezout(&d, &a, &r).unwrap();
        assert!(f.degree() < d.degree());
        let back = &(&d * &g) + &(&f * &a);
        assert!((&back - &r).norm_inf() < 1e-12 * r.norm_inf());
    }

    #[test]
    fn common_root_makes_bezout_singular() {
        let d = Poly::from_desc(&[1.0, -1.0]);
        let a = Poly::from_desc(&[1.0, -1.0]);
        assert!(matches!(
            solve_bezout(&d, &a, &Poly::one()),
            Err(DiophantineError::Singular { .. })
        ));
    }

    #[test]
    fn exact_division_recovers_the_factor_and_flags_remainders() {
        let q = Poly::from_desc(&[2.0, -1.0, 0.5]);
        let d = Poly::from_desc(&[1.0, 3.0, 2.0]);
        let got = divide_exact(&(&q * &d), &d, "test").unwrap();
        assert!((&got - &q).norm_inf() < 1e-14);
        let not = &(&q * &d) + &Poly::one();
        assert!(matches!(
            divide_exact(&not, &d, "test"),
            Err(DiophantineError::NotExact { .. })
        ));
    }
}
