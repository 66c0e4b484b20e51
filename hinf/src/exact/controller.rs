//! The optimal controller at γ_exact as a frequency response
//! (docs/exact-dead-time.md, §6): the Nehari (Adamjan–Arov–Krein) optimum
//! of the delayed Hankel operator from the solution of the boundary-value
//! problem at singular value 1.

use nalgebra::{DMatrix, DVector};
use num_complex::Complex64;

use super::hankel::{BoundaryProblem, NullSolution};
use super::realization::Split;
use super::reduction::Reduction;
use super::{ExactError, GammaExact};
use crate::design::Problem;
use crate::model::poly::Poly;

/// The optimal Youla parameter Q and controller K = Q/(1 − G0·e^(−sT)·Q)
/// at γ_exact, evaluated pointwise on the jω axis.
#[derive(Clone, Debug)]
pub struct OptimalController {
    /// γ_exact and its search.
    pub gamma: GammaExact,
    pub(super) red: Reduction,
    pub(super) a_sigma: Poly,
    pub(super) split: Split,
    pub(super) h: DMatrix<f64>,
    pub(super) solution: NullSolution,
}

/// The optimal controller of a design's weights on its real plant (§6).
/// Only the generic case (γ_exact > λ_lo) has it in this form.
pub fn optimal_controller(problem: &Problem) -> Result<OptimalController, ExactError> {
    let super::Search {
        gamma,
        red,
        at_value,
    } = super::search(problem)?;
    if !gamma.generic {
        return Err(ExactError::NoCrossing {
            lo: gamma.lambda_lo,
            hi: gamma.upper_bound,
        });
    }
    // Aσ and N_γ at γ_exact from the search (Brent returns a point it
    // evaluated); formed afresh only if it did not.
    let (a_sigma, split) = match at_value {
        Some(found) => found,
        None => {
            let (a_sigma, _) =
                red.a_sigma(gamma.value, None)
                    .map_err(|source| ExactError::Spectral {
                        which: "Aσ (Dc·Dc* − γ⁻²·C2·C2*)",
                        source,
                    })?;
            let split = red.n_split(gamma.value, &a_sigma)?;
            (a_sigma, split)
        }
    };
    let bvp = BoundaryProblem {
        split: &split,
        delay: red.delay,
    };
    let h = bvp.coupling();
    let solution = bvp
        .null_solution(gamma.segments)
        .ok_or(ExactError::Numerical {
            what: "the boundary-value solution at γ_exact",
        })?;
    Ok(OptimalController {
        gamma,
        red,
        a_sigma,
        split,
        h,
        solution,
    })
}

/// `p(s)/q(s)` at complex s.
fn ratio(p: &Poly, q: &Poly, s: Complex64) -> Complex64 {
    p.eval_c(s) / q.eval_c(s)
}

/// `(sI − m)⁻¹·x` at complex s.
fn resolvent(m: &DMatrix<f64>, s: Complex64, x: &DVector<f64>) -> Option<DVector<Complex64>> {
    let n = m.nrows();
    let a = DMatrix::from_fn(n, n, |i, j| {
        let d = if i == j { s } else { Complex64::new(0.0, 0.0) };
        d - m[(i, j)]
    });
    a.lu().solve(&x.map(|v| Complex64::new(v, 0.0)))
}

impl OptimalController {
    /// The Laplace transform of the maximising Schmidt vector (eq. (21)) at
    /// a complex frequency s in rad/s: Q is stable exactly when it has no
    /// zero in Re s ≥ 0.
    pub fn schmidt_transform(&self, s: Complex64) -> Complex64 {
        self.v_hat(s / self.red.sigma)
    }

    /// `(κ₀, κ₁)` with `s·v̂(s) → κ₀ + κ₁·e^(−sT)` as |s| → ∞ (eq. (23)):
    /// with |κ₁| < |κ₀| the zeros of v̂ far from the origin lie in a chain
    /// left of the axis, so a finite contour counts all right-half-plane
    /// zeros.
    pub fn neutral_coefficients(&self) -> (f64, f64) {
        let (ns, na) = (self.split.stable.order(), self.split.anti.order());
        let n = ns + na;
        let l = |w: &DVector<f64>| {
            (0..ns)
                .map(|i| self.split.stable.c[(0, i)] * w[n + i])
                .sum::<f64>()
                + (0..na)
                    .map(|i| self.split.anti.c[(0, i)] * w[n + ns + i])
                    .sum::<f64>()
        };
        let ya0 = self.solution.w0.rows(ns, na);
        let tail: f64 = (0..na).map(|i| self.split.anti.c[(0, i)] * ya0[i]).sum();
        (
            l(&self.solution.w0),
            -l(&self.solution.wt) + self.solution.lambda * tail,
        )
    }

    /// v̂ at the scaled frequency s̃ (eq. (21)).
    fn v_hat(&self, s: Complex64) -> Complex64 {
        let (ns, na) = (self.split.stable.order(), self.split.anti.order());
        let n = ns + na;
        let t = self.red.delay;
        let delay = (-s * t).exp();
        let first = resolvent(&self.h, s, &self.solution.w0);
        let second = resolvent(&self.h, s, &self.solution.wt);
        let (Some(first), Some(second)) = (first, second) else {
            return Complex64::new(f64::NAN, 0.0);
        };
        let row = |i: usize| {
            if i < n {
                0.0
            } else if i < n + ns {
                self.split.stable.c[(0, i - n)]
            } else {
                self.split.anti.c[(0, i - n - ns)]
            }
        };
        let finite: Complex64 = (0..2 * n)
            .map(|i| (first[i] - second[i] * delay) * row(i))
            .sum();
        let ya0 = self.solution.w0.rows(ns, na).into_owned();
        let tail = match resolvent(&(-&self.split.anti.a), s, &ya0) {
            Some(r) => (0..na)
                .map(|i| r[i] * self.split.anti.c[(0, i)])
                .sum::<Complex64>(),
            None => Complex64::new(f64::NAN, 0.0),
        };
        finite + tail * delay * self.solution.lambda
    }

    /// Q(jω) of eq. (22), ω in rad/s.
    pub fn parameter_jw(&self, omega: f64) -> Complex64 {
        let s = Complex64::new(0.0, omega / self.red.sigma);
        let r = (s * self.red.delay).exp()
            * ratio(
                &self.red.l_num,
                &(&self.red.l_den * &self.red.dc.adjoint()),
                s,
            );
        let psi = ratio(&self.a_sigma, &self.red.dc, s) * self.gamma.value;
        let phi = ratio(&self.red.phi_num, &self.red.phi_den, s);
        let allpass = self.v_hat(-s) / self.v_hat(s);
        (r - psi * allpass * self.solution.lambda) / phi
    }

    /// K(jω) = Q/(1 − G0·e^(−jωT)·Q), ω in rad/s.
    pub fn controller_jw(&self, omega: f64) -> Complex64 {
        let s = Complex64::new(0.0, omega / self.red.sigma);
        let q = self.parameter_jw(omega);
        let g = ratio(&self.red.g0_num, &self.red.g0_den, s) * (-s * self.red.delay).exp();
        q / (1.0 - g * q)
    }
}
