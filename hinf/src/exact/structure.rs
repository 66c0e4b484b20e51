//! The optimal controller at γ_exact in the structure the theory gives
//! (docs/exact-dead-time.md, §7): rational parts in feedback with a
//! finite-memory block (Mirkin's completion operator), a "modified Smith
//! predictor". Every part is finite-dimensional or of finite memory, so a
//! deployment can run it; none hides an unstable pole-zero cancellation.

use nalgebra::{DMatrix, DVector};
use num_complex::Complex64;

use super::controller::{OptimalController, optimal_controller};
use super::hankel::{BoundaryProblem, sylvester};
use super::{ExactError, GammaExact};
use crate::design::Problem;
use crate::model::poly::Poly;
use crate::model::rational::Rational;

/// The pole of the normalising factor `(s + β)/κ₀` of eq. (27), in the
/// scaled frequency s̃ = s/σ (so β = σ rad/s, the geometric mean of the
/// closed-loop-relevant roots of Dc): any β > 0 gives the same K; this one
/// keeps the coefficients of the rational parts balanced.
pub const NORMALISING_POLE_SCALED: f64 = 1.0;

/// The exact division of eq. (26) (`Φ`'s denominator by `L`'s, both built
/// from the same weight and plant polynomials) leaves a remainder of
/// rounding size; a larger one means the data were not what §1 formed.
pub const DIVISION_REMAINDER_REL: f64 = 1e-9;

/// The finite-memory block `π_T{C(sI − A)⁻¹B}(s) = C·e^(−AT)(sI − A)⁻¹B −
/// e^(−sT)·C(sI − A)⁻¹B` (Mirkin's completion operator): an entire
/// function of s whose impulse response is `C·e^(A(t − T))·B` on [0, T]
/// and zero elsewhere. Units: rad/s and s.
#[derive(Clone, Debug, PartialEq)]
pub struct FiniteMemory {
    /// A (n×n), 1/s.
    pub a: DMatrix<f64>,
    /// B: the state at the end of the window, t = T.
    pub b: DVector<f64>,
    /// `e^(−AT)·B`: the state at the start of the window, t = 0. Stored
    /// rather than formed: A has eigenvalues in both half-planes, and this
    /// vector is the boundary-value solution w(0) of eq. (14), bounded,
    /// whereas `e^(−AT)` alone is not (eq. (18)).
    pub b_start: DVector<f64>,
    /// C (1×n as a column vector).
    pub c: DVector<f64>,
    /// The window T, s.
    pub delay: f64,
}

/// Below this reciprocal pivot ratio of `sI − A` (s within about this
/// fraction of ‖A‖ of an eigenvalue, which 𝓗 may have on the jω axis), the
/// resolvent form of eq. (24) loses more than ~6 digits to cancellation
/// (the block itself is entire there).
pub const RESOLVENT_RCOND_MIN: f64 = 1e-6;

/// Near an eigenvalue the block is evaluated by the mean-value property of
/// an entire function over a circle of this radius relative to ‖A‖₁
/// (100× the distance at which [`RESOLVENT_RCOND_MIN`] triggers, so every
/// node of the circle is well conditioned).
pub const MEAN_VALUE_RADIUS_REL: f64 = 1e-4;

/// Nodes of that circle: the trapezoid rule on a circle is exact to
/// `(r·T)^N/N!`-size terms for a block of window T, r·T ≪ 1, so 16 nodes
/// are far below rounding.
pub const MEAN_VALUE_NODES: usize = 16;

/// `(sI − a)⁻¹·x` at complex s with the reciprocal pivot ratio of `sI − a`.
fn resolvent(
    a: &DMatrix<f64>,
    s: Complex64,
    xs: [&DVector<f64>; 2],
) -> Option<(f64, [DVector<Complex64>; 2])> {
    let n = a.nrows();
    let m = DMatrix::from_fn(n, n, |i, j| {
        let d = if i == j { s } else { Complex64::new(0.0, 0.0) };
        d - a[(i, j)]
    });
    let lu = m.lu();
    let d = lu.u().diagonal();
    let max = d.iter().map(|v| v.norm()).fold(0.0, f64::max);
    let min = d.iter().map(|v| v.norm()).fold(f64::INFINITY, f64::min);
    let ratio = if (min / max).is_finite() {
        min / max
    } else {
        0.0
    };
    let solve = |x: &DVector<f64>| lu.solve(&x.map(|v| Complex64::new(v, 0.0)));
    Some((ratio, [solve(xs[0])?, solve(xs[1])?]))
}

impl FiniteMemory {
    /// The block's value at complex s (rad/s): eq. (24), by the resolvent
    /// form away from the eigenvalues of A and by the mean over a small
    /// circle (the block is entire) near them.
    pub fn eval(&self, s: Complex64) -> Complex64 {
        match self.eval_resolvent(s) {
            Some(v) => v,
            None => {
                let norm = self
                    .a
                    .column_iter()
                    .map(|c| c.lp_norm(1))
                    .fold(0.0, f64::max);
                let r = MEAN_VALUE_RADIUS_REL * norm.max(f64::MIN_POSITIVE);
                let sum: Complex64 = (0..MEAN_VALUE_NODES)
                    .map(|k| {
                        let theta = std::f64::consts::TAU * k as f64 / MEAN_VALUE_NODES as f64;
                        self.eval_resolvent(s + Complex64::from_polar(r, theta))
                            .unwrap_or(Complex64::new(f64::NAN, 0.0))
                    })
                    .sum();
                sum / MEAN_VALUE_NODES as f64
            }
        }
    }

    /// Eq. (24) by resolvents; `None` within [`RESOLVENT_RCOND_MIN`] of an
    /// eigenvalue of A.
    fn eval_resolvent(&self, s: Complex64) -> Option<Complex64> {
        let (ratio, [start, end]) = resolvent(&self.a, s, [&self.b_start, &self.b])?;
        if ratio <= RESOLVENT_RCOND_MIN {
            return None;
        }
        let delay = (-s * self.delay).exp();
        Some(
            (0..self.c.len())
                .map(|i| (start[i] - end[i] * delay) * self.c[i])
                .sum(),
        )
    }

    /// The impulse response `C·e^(A(t − T))·B` at t in [0, T] (zero
    /// outside), 1/s: what a discrete implementation samples. Propagated
    /// from the nearer end of the window (from `e^(−AT)B` at t = 0, from B
    /// at t = T), so the exponential grows over at most T/2.
    pub fn impulse(&self, t: f64) -> f64 {
        if !(0.0..=self.delay).contains(&t) {
            return 0.0;
        }
        let x = if t <= 0.5 * self.delay {
            (&self.a * t).exp() * &self.b_start
        } else {
            (&self.a * (t - self.delay)).exp() * &self.b
        };
        self.c.dot(&x)
    }
}

/// The finite-memory block prepared for many evaluations (a Nyquist
/// contour, a frequency scan): A is brought to upper Hessenberg form
/// `A = Q·H·Qᵀ` once, so each value of eq. (24) costs an O(n²) Hessenberg
/// solve instead of a dense O(n³) LU. It takes the same values as
/// [`FiniteMemory::eval`], by the same rules (resolvent form away from the
/// eigenvalues of A, the mean over a small circle near them).
#[derive(Clone, Debug)]
pub struct BlockEvaluator {
    /// H = Qᵀ·A·Q, row-major.
    h: Vec<f64>,
    /// Qᵀ·B.
    end: Vec<f64>,
    /// Qᵀ·e^(−AT)B.
    start: Vec<f64>,
    /// Qᵀ·C.
    c: Vec<f64>,
    /// The window T, s.
    delay: f64,
    /// ‖A‖₁ (of A itself: the radius of the mean-value circle).
    norm1: f64,
}

impl BlockEvaluator {
    /// The block's value at complex s (rad/s), as [`FiniteMemory::eval`].
    pub fn eval(&self, s: Complex64) -> Complex64 {
        match self.eval_resolvent(s) {
            Some(v) => v,
            None => {
                let r = MEAN_VALUE_RADIUS_REL * self.norm1.max(f64::MIN_POSITIVE);
                let sum: Complex64 = (0..MEAN_VALUE_NODES)
                    .map(|k| {
                        let theta = std::f64::consts::TAU * k as f64 / MEAN_VALUE_NODES as f64;
                        self.eval_resolvent(s + Complex64::from_polar(r, theta))
                            .unwrap_or(Complex64::new(f64::NAN, 0.0))
                    })
                    .sum();
                sum / MEAN_VALUE_NODES as f64
            }
        }
    }

    /// Eq. (24) by one Hessenberg solve of `(sI − H)·[x₀, x_T] = Qᵀ[e^(−AT)B, B]`
    /// (Gaussian elimination with partial pivoting between neighbouring
    /// rows, the only ones a Hessenberg column couples); `None` when its
    /// pivot ratio is within [`RESOLVENT_RCOND_MIN`].
    fn eval_resolvent(&self, s: Complex64) -> Option<Complex64> {
        let n = self.c.len();
        if n == 0 {
            return Some(Complex64::new(0.0, 0.0));
        }
        let zero = Complex64::new(0.0, 0.0);
        let mut m: Vec<Complex64> = self.h.iter().map(|&v| Complex64::new(-v, 0.0)).collect();
        for k in 0..n {
            m[k * n + k] += s;
        }
        let mut x: Vec<[Complex64; 2]> = self
            .start
            .iter()
            .zip(&self.end)
            .map(|(&a, &b)| [Complex64::new(a, 0.0), Complex64::new(b, 0.0)])
            .collect();
        for k in 0..n - 1 {
            let (top, below) = m.split_at_mut((k + 1) * n);
            let (row_k, row_k1) = (&mut top[k * n..], &mut below[..n]);
            if row_k1[k].norm_sqr() > row_k[k].norm_sqr() {
                row_k[k..].swap_with_slice(&mut row_k1[k..]);
                x.swap(k, k + 1);
            }
            if row_k[k] == zero {
                return None;
            }
            let l = row_k1[k] / row_k[k];
            row_k1[k] = zero;
            for j in k + 1..n {
                row_k1[j] -= l * row_k[j];
            }
            let xk = x[k];
            x[k + 1][0] -= l * xk[0];
            x[k + 1][1] -= l * xk[1];
        }
        let pivots = (0..n).map(|k| m[k * n + k].norm_sqr());
        let max = pivots.clone().fold(0.0, f64::max);
        let min = pivots.fold(f64::INFINITY, f64::min);
        let ratio = (min / max).sqrt();
        if !ratio.is_finite() || ratio <= RESOLVENT_RCOND_MIN {
            return None;
        }
        for k in (0..n).rev() {
            let mut acc = x[k];
            for j in k + 1..n {
                acc[0] -= m[k * n + j] * x[j][0];
                acc[1] -= m[k * n + j] * x[j][1];
            }
            let d = m[k * n + k];
            x[k] = [acc[0] / d, acc[1] / d];
        }
        let delay = (-s * self.delay).exp();
        Some(
            x.iter()
                .zip(&self.c)
                .map(|(xk, &ck)| (xk[0] - xk[1] * delay) * ck)
                .sum(),
        )
    }
}

impl FiniteMemory {
    /// The block prepared for many evaluations ([`BlockEvaluator`]).
    pub fn evaluator(&self) -> BlockEvaluator {
        let n = self.a.nrows();
        let norm1 = self
            .a
            .column_iter()
            .map(|c| c.lp_norm(1))
            .fold(0.0, f64::max);
        if n == 0 {
            return BlockEvaluator {
                h: Vec::new(),
                end: Vec::new(),
                start: Vec::new(),
                c: Vec::new(),
                delay: self.delay,
                norm1,
            };
        }
        let hess = self.a.clone().hessenberg();
        let q = hess.q();
        let h = hess.h();
        let qt = q.transpose();
        let vec = |v: &DVector<f64>| (&qt * v).iter().copied().collect::<Vec<f64>>();
        BlockEvaluator {
            h: (0..n * n).map(|k| h[(k / n, k % n)]).collect(),
            end: vec(&self.b),
            start: vec(&self.b_start),
            c: vec(&self.c),
            delay: self.delay,
            norm1,
        }
    }
}

/// The optimal controller at γ_exact in the structure of eq. (27):
///
/// ```text
///   x = e − Π(x) − e^(−sT)·R_d(x),     u = M̃(x)
/// ```
///
/// so `K = M̃/(1 + Π + e^(−sT)·R_d)`. All three parts are stable: M̃ and R_d
/// rational, Π of finite memory. K itself has the integrator that Wq = 1/s
/// demands (a zero of `1 + Π + e^(−sT)R_d` at s = 0).
#[derive(Clone, Debug, PartialEq)]
pub struct ExactController {
    /// The γ it attains (γ_exact: the structure is formed at δ = 0, §7).
    pub gamma: f64,
    /// The forward part M̃ (rad/s), proper.
    pub forward: Rational,
    /// The rational part R_d behind the model delay in the feedback path
    /// (rad/s), proper with `R_d(∞) = κ₁/κ₀`.
    pub delayed_feedback: Rational,
    /// The finite-memory block Π in the feedback path.
    pub finite_memory: FiniteMemory,
    /// The model delay T, s (the plant's).
    pub delay: f64,
    /// κ₁/κ₀ of eq. (23): the controller's neutral-type feedthrough. Its
    /// modulus is below 1, so the internal loop is not of neutral
    /// instability (its high-frequency poles lie at Re s = ln|κ₁/κ₀|/T).
    pub neutral_ratio: f64,
}

impl ExactController {
    /// K at complex s (rad/s), from the structure (eq. (27)).
    pub fn eval(&self, s: Complex64) -> Complex64 {
        self.forward.eval_c(s) / self.loop_denominator(s)
    }

    /// K(jω), ω in rad/s.
    pub fn response(&self, omega: f64) -> Complex64 {
        self.eval(Complex64::new(0.0, omega))
    }

    /// `1 + Π(s) + e^(−sT)·R_d(s)`: its zeros are K's poles.
    pub fn loop_denominator(&self, s: Complex64) -> Complex64 {
        1.0 + self.finite_memory.eval(s) + (-s * self.delay).exp() * self.delayed_feedback.eval_c(s)
    }
}

/// `p(s̃)` with s̃ = s/σ rewritten as a polynomial in s.
fn unscale(p: &Poly, sigma: f64) -> Poly {
    let mut f = 1.0;
    Poly::new(
        p.coeffs()
            .iter()
            .map(|&c| {
                let v = c * f;
                f /= sigma;
                v
            })
            .collect(),
    )
}

/// `c·adj(sI − a)·x` as a polynomial, given the monic characteristic
/// polynomial `chi` of a (Faddeev–LeVerrier with known coefficients:
/// `adj(sI − a) = Σ_k s^(n−1−k)·B_k`, `B_0 = I`, `B_k = a·B_(k−1) + χ_(n−k)·I`),
/// so `c(sI − a)⁻¹x = that/chi`.
fn resolvent_numerator(a: &DMatrix<f64>, chi: &Poly, c: &DVector<f64>, x: &DVector<f64>) -> Poly {
    let n = a.nrows();
    if n == 0 {
        return Poly::zero();
    }
    let mut coeffs = vec![0.0; n];
    let mut v = x.clone();
    coeffs[n - 1] = c.dot(&v);
    for k in 1..n {
        v = a * &v + x * chi.coeff(n - k);
        coeffs[n - 1 - k] = c.dot(&v);
    }
    Poly::new(coeffs)
}

fn row(m: &DMatrix<f64>) -> DVector<f64> {
    DVector::from_iterator(m.ncols(), m.row(0).iter().copied())
}

fn col(m: &DMatrix<f64>) -> DVector<f64> {
    DVector::from_iterator(m.nrows(), m.column(0).iter().copied())
}

impl OptimalController {
    /// The two smallest singular values of eq. (17)'s matrix at γ_exact:
    /// `(≈ 0, gap)`. A gap far from 0 shows that 1 is a simple singular
    /// value of the Hankel operator there, so the AAK optimum of eq. (22)
    /// is unique and the structure may be formed at δ = 0 (§7).
    pub fn null_gap(&self) -> Result<(f64, f64), ExactError> {
        let bvp = BoundaryProblem {
            split: &self.split,
            delay: self.red.delay,
        };
        bvp.smallest_singular_values(self.gamma.segments)
            .ok_or(ExactError::Numerical {
                what: "the cross-Gramian equation (15)",
            })
    }

    /// The controller in the structure of eq. (27), at γ_exact itself
    /// (δ = 0: the largest singular value is simple and v̂ has no zero in
    /// Re s ≥ 0, so the AAK optimum of eq. (22) is not degenerate there).
    pub fn structure(&self) -> Result<ExactController, ExactError> {
        let numerical = |what| ExactError::Numerical { what };
        let red = &self.red;
        let (st, an) = (&self.split.stable, &self.split.anti);
        let (ns, na) = (st.order(), an.order());
        let n = ns + na;
        let sol = &self.solution;
        let lambda = sol.lambda;
        // The characteristic polynomials of A_s and of −A_a.
        let ds_m = if ns == 0 {
            Poly::one()
        } else {
            let mut v: Vec<f64> = (0..ns).map(|j| -st.a[(ns - 1, j)]).collect();
            v.push(1.0);
            Poly::new(v)
        };
        let da_m = if na == 0 {
            Poly::one()
        } else {
            let mut v: Vec<f64> = (0..na).map(|j| -an.a[(na - 1, j)]).collect();
            v.push(1.0);
            Poly::new(v)
        };
        let pa = if na % 2 == 0 {
            da_m.adjoint()
        } else {
            -&da_m.adjoint()
        };
        let neg_aa = -&an.a;
        let (cs, bs, ca) = (row(&st.c), col(&st.b), row(&an.c));
        // Eq. (15) and the data of eq. (25): q(T), ξ = m(0) = −y_a(0).
        let p = sylvester(&an.a, &an.a, &(&an.b * &an.c))
            .ok_or(numerical("the cross-Gramian equation (15)"))?;
        let q_t = DVector::from_iterator(ns, sol.wt.rows(0, ns).iter().copied());
        let xi = -DVector::from_iterator(na, sol.w0.rows(ns, na).iter().copied());
        let ca_p = p.transpose() * &ca;
        // Eq. (25): ρ = [n1·pa + λ(n2·ds − ns·n3)]/(ds·pa).
        let n_s = resolvent_numerator(&st.a, &ds_m, &cs, &bs);
        let n1 = resolvent_numerator(&st.a, &ds_m, &cs, &q_t);
        let n2 = resolvent_numerator(&neg_aa, &pa, &ca_p, &xi);
        let n3 = resolvent_numerator(&neg_aa, &pa, &ca, &xi);
        let rho_num = &(&n1 * &pa) + &(&(&n2 * &ds_m) - &(&n_s * &n3)).scale(lambda);
        // Eq. (26): M = Ψρ/Φ with d_s = γ·Aσ·l_den cancelled exactly.
        let ds_full = (&self.a_sigma * &red.l_den).scale(self.gamma.value);
        let (ratio_den, rem) = red
            .phi_den
            .div_rem(&red.l_den)
            .ok_or(numerical("Φ's denominator over L's"))?;
        if rem.norm_inf() > DIVISION_REMAINDER_REL * red.phi_den.norm_inf() {
            return Err(numerical("Φ's denominator over L's"));
        }
        let m_num = (&ratio_den * &rho_num).scale(ds_full.leading());
        let m_den = &(&red.dc * &red.phi_num) * &pa;
        // Eq. (21) split: v̂ = F_v + e^(−sT)·r_v, r_v = −λ·n3/pa.
        let ell = |w: &DVector<f64>| -> f64 {
            (0..ns).map(|i| st.c[(0, i)] * w[n + i]).sum::<f64>()
                + (0..na).map(|i| an.c[(0, i)] * w[n + ns + i]).sum::<f64>()
        };
        let kappa0 = ell(&sol.w0);
        let (_, kappa1) = self.neutral_coefficients();
        if kappa0 == 0.0 || !kappa0.is_finite() {
            return Err(numerical("the leading coefficient κ₀ of v̂ (23)"));
        }
        let beta = Poly::new(vec![NORMALISING_POLE_SCALED, 1.0]);
        // Eq. (27): M̃ = (s + β)M/κ₀.
        let fwd_num = (&beta * &m_num).scale(1.0 / kappa0);
        // R_d = [(s + β)(r_v − G0·M) − ℓ·w(T)]/κ₀ over pa·g0_den·(Dc·phi_num).
        let md_rest = &red.dc * &red.phi_num;
        let diff_num = &(&(&n3 * &red.g0_den) * &md_rest).scale(-lambda) - &(&red.g0_num * &m_num);
        let rd_den = &(&pa * &red.g0_den) * &md_rest;
        let rd_num = &(&beta * &diff_num) - &rd_den.scale(ell(&sol.wt));
        let rd_num = rd_num.scale(1.0 / kappa0);
        // Π = π_T{c_b(sI − 𝓗)⁻¹w(T)}, c_b = ℓ(𝓗 + β)/κ₀ (rows of ℓ on ŷ).
        let ell_row = DVector::from_fn(2 * n, |i, _| {
            if i < n {
                0.0
            } else if i < n + ns {
                st.c[(0, i - n)]
            } else {
                an.c[(0, i - n - ns)]
            }
        });
        let shifted = &self.h + DMatrix::identity(2 * n, 2 * n) * NORMALISING_POLE_SCALED;
        let c_b = shifted.transpose() * &ell_row / kappa0;
        let sigma = red.sigma;
        let finite_memory = FiniteMemory {
            a: &self.h * sigma,
            b: &sol.wt * sigma,
            b_start: &sol.w0 * sigma,
            c: c_b,
            delay: red.delay / sigma,
        };
        Ok(ExactController {
            gamma: self.gamma.value,
            forward: Rational::new(unscale(&fwd_num, sigma), unscale(&m_den, sigma)),
            delayed_feedback: Rational::new(unscale(&rd_num, sigma), unscale(&rd_den, sigma)),
            finite_memory,
            delay: red.delay / sigma,
            neutral_ratio: kappa1 / kappa0,
        })
    }
}

/// The exact optimal controller of a design's weights in the structure of
/// eq. (27), with γ_exact and its search.
pub fn exact_controller(problem: &Problem) -> Result<(GammaExact, ExactController), ExactError> {
    let opt = optimal_controller(problem)?;
    let k = opt.structure()?;
    Ok((opt.gamma.clone(), k))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Rounding of a 3×3 recursion and a degree-3 polynomial with entries
    /// of order 1: a few ε times the condition; 1e-12 is far above it.
    const FADDEEV_REL: f64 = 1e-12;

    /// Two solves of the same resolvent (Hessenberg and dense LU) of a
    /// well-conditioned 4×4 block agree to a few ε times its condition.
    const EVALUATOR_REL: f64 = 1e-12;

    /// The Hessenberg evaluator against the dense-LU [`FiniteMemory::eval`]
    /// on a non-normal A with eigenvalues in both half-planes, away from
    /// and at an eigenvalue (where both take the mean over a circle, which
    /// is the block's value there because the block is entire).
    #[test]
    fn the_block_evaluator_matches_the_dense_evaluation() {
        let a = DMatrix::from_row_slice(
            4,
            4,
            &[
                -1.0, 2.0, 0.5, 0.1, 0.0, -3.0, 1.0, 0.4, 0.3, -0.2, 0.7, 2.0, 1.0, 0.5, -0.6, 0.2,
            ],
        );
        let (b, delay) = (DVector::from_vec(vec![0.2, 1.0, -1.5, 0.3]), 1.3);
        // e^(−AT)·B, so that the block is entire (as eq. (24)'s is).
        let b_start = (&a * -delay).exp() * &b;
        let block = FiniteMemory {
            a: a.clone(),
            b,
            b_start,
            c: DVector::from_vec(vec![1.0, -2.0, 0.5, 0.7]),
            delay,
        };
        let fast = block.evaluator();
        let eig = a.complex_eigenvalues()[0];
        let points = [
            Complex64::new(0.0, 0.3),
            Complex64::new(0.0, -7.0),
            Complex64::new(2.0, 5.0),
            Complex64::new(40.0, -1.0),
            eig,
        ];
        for s in points {
            let (want, got) = (block.eval(s), fast.eval(s));
            assert!(
                (got - want).norm() <= EVALUATOR_REL * want.norm().max(1.0),
                "at {s}: {got} vs {want}"
            );
        }
    }

    /// Faddeev–LeVerrier's numerator over the characteristic polynomial
    /// against an LU solve of the resolvent, on a non-companion matrix.
    #[test]
    fn the_resolvent_numerator_matches_a_direct_solve() {
        let a = DMatrix::from_row_slice(3, 3, &[-1.0, 2.0, 0.5, 0.0, -3.0, 1.0, 0.3, -0.2, 0.7]);
        let roots = a.clone().complex_eigenvalues();
        let chi = Poly::from_roots(roots.as_slice());
        let (c, x) = (
            DVector::from_vec(vec![1.0, -2.0, 0.5]),
            DVector::from_vec(vec![0.2, 1.0, -1.5]),
        );
        let num = resolvent_numerator(&a, &chi, &c, &x);
        for s in [Complex64::new(0.0, 1.0), Complex64::new(2.0, -0.5)] {
            let (_, [direct, _]) = resolvent(&a, s, [&x, &x]).unwrap();
            let want: Complex64 = (0..3).map(|i| direct[i] * c[i]).sum();
            let got = num.eval_c(s) / chi.eval_c(s);
            assert!(
                (got - want).norm() <= FADDEEV_REL * want.norm(),
                "{got} vs {want}"
            );
        }
    }
}
