//! The alternative float form: a state-space realisation on nalgebra's `SMatrix`.
//!
//! `x[k+1] = A·x[k] + B·u[k]`, `y[k] = C·x[k] + D·u[k]`, realised from a float
//! [`Cascade`] as the series connection of each section's transposed-direct-form
//! realisation (`A_i = [[−a1, 1], [−a2, 0]]`, `B_i = [b1 − a1·b0, b2 − a2·b0]ᵀ`,
//! `C_i = [1, 0]`, `D_i = b0`), so A is block lower triangular.
//!
//! The sections ([`crate::float`], DF1) are the runtime's default: the state-space step costs
//! an N×N matrix-vector product (N = 2 × sections) where the cascade costs 5 multiplies a
//! section (on the host the two are within noise at 4 sections, `cargo bench -p
//! controller-core --bench step`; the matrix form grows as N²), and its state does not survive
//! a coefficient swap. This form is for analysis and as an independent check of the sections
//! (tests/sections.rs).
//!
//! ```
//! use controller_core::coefficients::{Cascade, Section};
//! use controller_core::state_space::StateSpace;
//! let c = Cascade::from_array(2.0, [Section::new(1.0, 0.0, 0.0, -0.5, 0.0)]);
//! let mut ss = StateSpace::<f64, 2>::from_cascade(&c).unwrap();
//! assert_eq!(ss.step(1.0), 2.0);
//! assert_eq!(ss.step(0.0), 1.0);
//! ```

use nalgebra::{RealField, RowSVector, SMatrix, SVector};

use crate::coefficients::Cascade;
use crate::controller::ConfigError;
use crate::float::Float;

/// A SISO state-space filter with `N` states.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StateSpace<T: RealField + Copy, const N: usize> {
    /// State matrix.
    pub a: SMatrix<T, N, N>,
    /// Input vector.
    pub b: SVector<T, N>,
    /// Output row.
    pub c: RowSVector<T, N>,
    /// Feedthrough.
    pub d: T,
    /// The state.
    pub x: SVector<T, N>,
}

fn set<const R: usize, const C: usize>(m: &mut SMatrix<f64, R, C>, i: usize, j: usize, v: f64) {
    if let Some(e) = m.get_mut((i, j)) {
        *e = v;
    }
}

impl<T: RealField + Copy + Float, const N: usize> StateSpace<T, N> {
    /// The realisation of `c` (computed in f64, then rounded to `T`), zero state. Needs
    /// `N ≥ 2 × sections`; unused states stay zero.
    pub fn from_cascade(c: &Cascade) -> Result<Self, ConfigError> {
        let needed = 2 * c.sections.len();
        if needed > N {
            return Err(ConfigError::TooManySections {
                needed,
                capacity: N,
            });
        }
        let mut a = SMatrix::<f64, N, N>::zeros();
        let mut b = SVector::<f64, N>::zeros();
        let mut cr = RowSVector::<f64, N>::zeros();
        let mut d = 1.0;
        for (k, s) in c.sections.iter().enumerate() {
            let o = 2 * k;
            // The new section is driven by the output so far: y = C·x + D·u.
            for j in 0..o {
                let cj = cr.get(j).copied().unwrap_or(0.0);
                set(&mut a, o, j, (s.b1 - s.a1 * s.b0) * cj);
                set(&mut a, o + 1, j, (s.b2 - s.a2 * s.b0) * cj);
            }
            set(&mut a, o, o, -s.a1);
            set(&mut a, o, o + 1, 1.0);
            set(&mut a, o + 1, o, -s.a2);
            if let Some(e) = b.get_mut(o) {
                *e = (s.b1 - s.a1 * s.b0) * d;
            }
            if let Some(e) = b.get_mut(o + 1) {
                *e = (s.b2 - s.a2 * s.b0) * d;
            }
            // Output: D_i·(C·x + D·u) + x_o.
            cr *= s.b0;
            if let Some(e) = cr.get_mut(o) {
                *e = 1.0;
            }
            d *= s.b0;
        }
        cr *= c.gain;
        d *= c.gain;
        Ok(StateSpace {
            a: a.map(<T as Float>::from_f64),
            b: b.map(<T as Float>::from_f64),
            c: cr.map(<T as Float>::from_f64),
            d: <T as Float>::from_f64(d),
            x: SVector::zeros(),
        })
    }

    /// One sample.
    #[inline]
    pub fn step(&mut self, u: T) -> T {
        let y = self.c.dot(&self.x.transpose()) + self.d * u;
        self.x = self.a * self.x + self.b * u;
        y
    }
}
