//! State-space realisations of a rational function split into its stable
//! and anti-stable parts (docs/exact-dead-time.md, eq. (11)).

use nalgebra::{DMatrix, DVector};

use crate::model::poly::Poly;
use crate::synthesis::diophantine::conv_matrix;

/// Smallest reciprocal pivot ratio of the partial-fraction system accepted:
/// the system is a Sylvester matrix of two polynomials whose roots lie in
/// opposite half-planes, so it is far from singular unless a root is near
/// the axis (the same bound as the synthesis' Sylvester systems).
pub const SPLIT_RCOND_MIN: f64 = crate::synthesis::diophantine::SYLVESTER_RCOND_MIN;

/// A single-input single-output state-space system `c·(sI − a)⁻¹·b`.
#[derive(Clone, Debug, PartialEq)]
pub struct StateSpace {
    /// The state matrix (n×n).
    pub a: DMatrix<f64>,
    /// The input column (n×1).
    pub b: DMatrix<f64>,
    /// The output row (1×n).
    pub c: DMatrix<f64>,
}

impl StateSpace {
    /// The order n.
    pub fn order(&self) -> usize {
        self.a.nrows()
    }

    /// The controllable canonical realisation of the strictly proper
    /// `num/den` (deg num < deg den): the companion matrix of the monic den.
    pub fn companion(num: &Poly, den: &Poly) -> StateSpace {
        let n = den.degree();
        let lead = den.leading();
        let mut a = DMatrix::zeros(n, n);
        for i in 0..n.saturating_sub(1) {
            a[(i, i + 1)] = 1.0;
        }
        if n > 0 {
            for j in 0..n {
                a[(n - 1, j)] = -den.coeff(j) / lead;
            }
        }
        let mut b = DMatrix::zeros(n, 1);
        if n > 0 {
            b[(n - 1, 0)] = 1.0;
        }
        let c = DMatrix::from_fn(1, n, |_, j| num.coeff(j) / lead);
        StateSpace { a, b, c }
    }

    /// The value `c·(sI − a)⁻¹·b` at a complex `s` (for tests).
    pub fn eval(&self, s: num_complex::Complex64) -> num_complex::Complex64 {
        let n = self.order();
        if n == 0 {
            return num_complex::Complex64::new(0.0, 0.0);
        }
        let m = DMatrix::from_fn(n, n, |i, j| {
            let d = if i == j {
                s
            } else {
                num_complex::Complex64::new(0.0, 0.0)
            };
            d - self.a[(i, j)]
        });
        let rhs = DMatrix::from_fn(n, 1, |i, _| {
            num_complex::Complex64::new(self.b[(i, 0)], 0.0)
        });
        match m.lu().solve(&rhs) {
            Some(x) => (0..n).map(|i| x[(i, 0)] * self.c[(0, i)]).sum(),
            None => num_complex::Complex64::new(f64::INFINITY, 0.0),
        }
    }
}

/// A strictly proper `num/(ds·da)` as `ns/ds + na/da`: the part with the
/// roots of `ds` (stable or on the axis) and the part with the roots of
/// `da` (anti-stable), each realised in controllable canonical form.
#[derive(Clone, Debug, PartialEq)]
pub struct Split {
    /// `ns/ds`: its impulse response is causal (t > 0).
    pub stable: StateSpace,
    /// `na/da`: its impulse response is anti-causal (t < 0).
    pub anti: StateSpace,
}

/// The partial-fraction split of a strictly proper `num/(ds·da)` with `ds`
/// and `da` coprime: `num = ns·da + na·ds`, `deg ns < deg ds`,
/// `deg na < deg da` (a Sylvester system, eq. (11)). `None` when the system
/// is singular (a common root) or `num` is not of lower degree.
pub fn split(num: &Poly, ds: &Poly, da: &Poly) -> Option<Split> {
    let (m, k) = (ds.degree(), da.degree());
    let size = m + k;
    if !num.is_zero() && num.degree() >= size.max(1) {
        return None;
    }
    let (ns, na) = if size == 0 {
        (Poly::zero(), Poly::zero())
    } else {
        let mut sys = DMatrix::zeros(size, size);
        sys.columns_mut(0, m).copy_from(&conv_matrix(da, m, size));
        sys.columns_mut(m, k).copy_from(&conv_matrix(ds, k, size));
        let rhs = DVector::from_iterator(size, (0..size).map(|i| num.coeff(i)));
        let lu = sys.lu();
        if super::hankel::pivot_ratio(&lu) <= SPLIT_RCOND_MIN {
            return None;
        }
        let x = lu.solve(&rhs)?;
        (
            Poly::new(x.rows(0, m).iter().copied().collect()),
            Poly::new(x.rows(m, k).iter().copied().collect()),
        )
    };
    Some(Split {
        stable: StateSpace::companion(&ns, ds),
        anti: StateSpace::companion(&na, da),
    })
}
