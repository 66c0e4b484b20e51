//! The H∞ synthesis: bounds, the λ iteration and the controller (steps 3–5).

pub mod designed;
pub mod diophantine;
pub mod plant_checks;
pub mod spectral;

use nalgebra::{DMatrix, DVector};
use num_complex::Complex64;

use crate::design::{DesignError, Problem, Scenario};
use crate::model::poly::Poly;
use crate::model::rational::Rational;
use crate::numeric::grid::geometric_points;
use crate::numeric::optimize::{Bracket, brent_root};
use crate::synthesis::diophantine::{
    DiophantineError, EXACT_DIVISION_TOL, conv_matrix, divide_dropping_remainder, divide_exact,
    exact_quotient, solve_bezout,
};
use crate::synthesis::spectral::{
    SpectralError, abs2_in_x, spectral_factor_roots, spectral_factor_x_warm, sup_ratio_in_x,
};

/// The min and max of `sqrt(X(ω))` over the check grid.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Equalizing {
    /// Smallest value of sqrt(X(ω)).
    pub min: f64,
    /// Largest value of sqrt(X(ω)).
    pub max: f64,
    /// The grid frequency of the smallest value, rad/s.
    pub omega_min: f64,
    /// The grid frequency of the largest value, rad/s.
    pub omega_max: f64,
}

/// A verified synthesis result: everything downstream takes this.
#[derive(Clone, Debug, PartialEq)]
pub struct Synthesis {
    /// The problem it solves.
    pub problem: Problem,
    /// The synthesis model G0 = B/A (neglect, smith) or B·P(−s)/(A·P(s)) (pade).
    pub g0: Rational,
    /// The noise colouring numerator C used.
    pub c: Poly,
    /// λ_opt.
    pub lambda: f64,
    /// λ_lo.
    pub lambda_lo: f64,
    /// λ_hi.
    pub lambda_hi: f64,
    /// False in the non-generic case (λ_opt = λ_lo).
    pub generic: bool,
    /// C0(s) after dividing out Dc and cancelling common roots.
    pub controller: Rational,
    /// The roots cancelled beyond Dc.
    pub cancelled_roots: Vec<Complex64>,
    /// Roots of A·Cod + B·Con (all in the open left half plane).
    pub closed_loop_poles: Vec<Complex64>,
    /// sqrt(X(ω)) flatness over 1e-4…1e4 rad/s.
    pub equalizing: Equalizing,
    /// The intermediate polynomials (Dc, F, G, H, Aσ, N, u, …).
    pub parts: Parts,
}

/// Relative tolerance of the equalizing certificate: `(max − min)/max` of
/// sqrt(X(ω)) over the check grid (the 1e-8).
pub const EQUALIZING_TOL: f64 = 1e-8;

/// Relative width at which the λ bisection stops (the 1e-12).
pub const LAMBDA_REL_TOL: f64 = 1e-12;

/// Relative offset above λ_lo where the non-generic test is made, and where
/// the non-generic controller is computed: Aσ's roots are then about
/// sqrt(1e-8) = 1e-4 (relative) off the jω axis, far above rounding.
pub const NONGENERIC_EPS: f64 = 1e-8;

/// Two controller roots closer than this (relative to max(1, |r|)) are a
/// common factor of numerator and denominator and are cancelled. The exact
/// optimum has exact common roots; rounding puts them ~1e-10 apart.
pub const CANCEL_TOL: f64 = 1e-7;

/// A root of Dc with `Re s ≥ −DC_AXIS_TOL·|s|` is on the jω axis: a double
/// root of E splits by ~sqrt(ε) ≈ 1e-8 under rounding; 1e-7 flags it.
pub const DC_AXIS_TOL: f64 = 1e-7;

/// A leading coefficient of Con/Dc or Cod/Dc at most this (relative to the
/// largest) is dropped in the frequency-scaled problem, where roots are of
/// unit order: it stands for a root beyond 1e10·σ, the rounding residue of
/// a coefficient that is zero in exact arithmetic.
pub const DEGREE_TRIM_TOL: f64 = 1e-10;

/// A leading coefficient of A·den + B·num at most this times the sum of the
/// magnitudes of its two terms is an exact cancellation (the closed loop is
/// C·u* times the cancelled factors, of lower degree) and is dropped.
pub const CL_CANCEL_TOL: f64 = 1e-9;

/// Two roots closer than this (relative to max(1, |r|)) are common (the
/// hidden-mode and coprimality tests on data polynomials).
pub const COMMON_ROOT_TOL: f64 = 1e-7;

/// An eigenvalue with `|Im μ| ≤ REAL_EIG_TOL·|μ|` is real.
pub const REAL_EIG_TOL: f64 = 1e-8;

/// Lowest frequency of the equalizing check grid, rad/s.
pub const GRID_OMEGA_MIN: f64 = 1e-4;
/// Highest frequency of the equalizing check grid, rad/s.
pub const GRID_OMEGA_MAX: f64 = 1e4;
/// Points per decade of the equalizing check grid.
pub const GRID_POINTS_PER_DECADE: usize = 50;

/// |1 − (λ/μ)²| below which λ is accepted without shrinking the bracket
/// further: μ = λ to 5e-14 relative, and the gap has slope ~1 in log λ, so
/// λ is within LAMBDA_REL_TOL of λ_opt.
const GAP_TOL: f64 = 1e-13;

/// λ-iteration steps allowed: bisection alone needs < 200 for 1e-12 relative.
const MAX_LAMBDA_STEPS: usize = 200;

/// The highest Padé order every shipped design's weights certify at.
///
/// Where the value comes from: measured. The [N/N] Padé denominator's
/// coefficients spread by about ten times per order (1.3e6 at N = 9, 1.7e7 at
/// N = 10, 3.7e9 at N = 12 for the paper's 3 s delay), and the synthesis
/// squares that spread (`Dc·Dc* = A2·A2* + B2·B2*`, with `A2 = A·P·Br·Aq`),
/// which brings it near f64's 1/ε = 4.5e15 from order 10 on: the equalized
/// cost sqrt(X) then varies by more than
/// [`EQUALIZING_TOL`] = 1e-8 over the check
/// grid. fig5-k50's weights certify for N ≤ 9 (N = 10–12 fail at a spread
/// of 9.8e-9 to 2.5e-7), fig6-k10's for N ≤ 11. Orders up to
/// [`MAX_PADE_ORDER`](crate::design::MAX_PADE_ORDER) are accepted; above
/// this one a synthesis that fails its own checks is reported as
/// [`SynthError::PadeOrderNotCertified`] (invalid input: lower the order).
pub const PADE_ORDER_CERTIFIED: usize = 9;

/// Why a design could not be synthesised, or a result failed its certificate.
#[derive(Debug, thiserror::Error)]
pub enum SynthError {
    /// A Padé design above [`PADE_ORDER_CERTIFIED`] whose synthesis failed
    /// one of its numerical checks (rounding, not the method: lower the order).
    #[error(
        "pade_order = {order} cannot be certified: {source} (above order {certified}, PADE_ORDER_CERTIFIED, the Padé model's coefficient spread, about ten times wider per order, costs the synthesis the precision its checks need: lower pade_order)"
    )]
    PadeOrderNotCertified {
        /// The design's Padé order.
        order: usize,
        /// [`PADE_ORDER_CERTIFIED`].
        certified: usize,
        /// The check that failed.
        source: Box<SynthError>,
    },
    /// The design itself is invalid (polynomials, delays, Padé order).
    #[error(transparent)]
    Design(#[from] DesignError),
    /// A transfer function that must be proper is not.
    #[error(
        "{what} is not proper (numerator degree {num_degree} > denominator degree {den_degree})"
    )]
    NotProper {
        /// Which one.
        what: &'static str,
        /// Its numerator degree.
        num_degree: usize,
        /// Its denominator degree.
        den_degree: usize,
    },
    /// B and A share a root: a mode hidden from the input or output.
    #[error("B and A have a common root at s = {root} (a hidden mode)")]
    HiddenMode {
        /// The common root.
        root: Complex64,
    },
    /// C has a root with Re s ≥ 0 (C's roots become closed-loop poles).
    #[error(
        "{what} has a root at s = {root} with Re s ≥ 0, and C's roots become closed-loop poles, \
         so C must be strictly stable: {fix} `[noise] num = {proposal}` (C/A is the process's \
         disturbance model: {why})",
        what = if *.given { "the noise model C of `[noise] num`" } else {
            "without `[noise]`, C = A (the plant's denominator, C/A = 1), which"
        },
        fix = if *.given { "change it, e.g. to" } else { "add" },
        proposal = plant_checks::toml_list(.proposal),
        why = "roots in Re s > 0 mirrored keep |C/A| of the default, roots on the axis are moved \
               to Re s = −1/T for the plant's delay T, about the fastest the loop can respond"
    )]
    NoiseNotStable {
        /// The offending root.
        root: Complex64,
        /// C came from `[noise]` (false: the default C = A).
        given: bool,
        /// A strictly stable C to use instead (descending coefficients).
        proposal: Vec<f64>,
    },
    /// Scenario smith on a plant with a pole in the open right half-plane.
    #[error(
        "scenario = \"smith\" cannot control a plant with a pole in the open right half-plane \
         (A has a root at s = {root}): the Smith predictor's internal model G0·u runs open loop \
         and diverges whatever the controller; use scenario = \"pade\" or scenario = \"neglect\", \
         which feed the plant's output back"
    )]
    SmithUnstablePlant {
        /// The plant's pole in Re s > 0.
        root: Complex64,
    },
    /// Aq or Ar has a root in the open right half plane.
    #[error("{which} has a root in the open right half plane at s = {root}")]
    UnstableWeight {
        /// "Aq" or "Ar".
        which: &'static str,
        /// The offending root.
        root: Complex64,
    },
    /// The spectral factor Dc has a root on the jω axis.
    #[error("Dc has a root on the jω axis at s = {root} (A2 and B2 share it)")]
    DcOnAxis {
        /// The root.
        root: Complex64,
    },
    /// A·Aq and Dc* share a root.
    #[error("A·Aq and Dc* are not coprime: common root near s = {root}")]
    NotCoprime {
        /// The common root.
        root: Complex64,
    },
    /// The spectral factorisation failed numerically.
    #[error("spectral factor {which}: {source}")]
    Spectral {
        /// "Dc" or "Aσ".
        which: &'static str,
        /// What went wrong, with the figures.
        source: SpectralError,
    },
    /// The step-2 equations or an exact division failed numerically.
    #[error("Diophantine step: {0}")]
    Diophantine(#[from] DiophantineError),
    /// The step-4 eigenvalue problem has no real eigenvalue.
    #[error("no real eigenvalue in the step-4 problem at λ = {lambda}")]
    NoRealEigenvalue {
        /// The λ tried.
        lambda: f64,
    },
    /// The optimal controller is improper: the equalized cost at ω → ∞
    /// needs |C0| to grow, which happens when C/A rolls off faster than the
    /// weights (e.g. strictly proper noise colouring with Wr = k·s).
    #[error(
        "the optimal controller is improper (numerator degree {num_degree} > denominator degree {den_degree}): C/A rolls off too fast for the weights"
    )]
    ImproperController {
        /// Degree of the controller numerator.
        num_degree: usize,
        /// Degree of the controller denominator.
        den_degree: usize,
    },
    /// The closed loop of the result has a pole with Re s ≥ 0.
    #[error("certificate failed: closed-loop pole at s = {pole}")]
    ClosedLoopUnstable {
        /// The offending pole.
        pole: Complex64,
    },
    /// sqrt(X(ω)) of the result is not flat (or, non-generic, above λ).
    #[error(
        "certificate failed: sqrt(X) ranges over [{min} at ω = {omega_min:.3e}, {max} at ω = {omega_max:.3e} rad/s] (relative spread {spread:.1e}), not flat to {EQUALIZING_TOL:.0e} at λ = {lambda}"
    )]
    NotEqualizing {
        /// Smallest value on the grid.
        min: f64,
        /// Largest value on the grid.
        max: f64,
        /// Where the smallest value is, rad/s.
        omega_min: f64,
        /// Where the largest value is, rad/s.
        omega_max: f64,
        /// (max − min)/max.
        spread: f64,
        /// The λ the cost should equal.
        lambda: f64,
    },
    /// λ is outside [λ_lo, λ_hi].
    #[error("certificate failed: λ = {lambda} outside [λ_lo, λ_hi] = [{lo}, {hi}]")]
    OutOfBounds {
        /// λ.
        lambda: f64,
        /// λ_lo.
        lo: f64,
        /// λ_hi.
        hi: f64,
    },
    /// A design of `scenario = "exact"` given to the polynomial synthesis,
    /// which would otherwise solve the delay-free model silently.
    #[error(
        "scenario = \"exact\" has no polynomial synthesis: its controller is the exact dead-time optimum (hinf::synthesis::designed::design, or hinf::exact::exact_controller)"
    )]
    ExactScenario,
    /// The controller denominator lost the factor Aq.
    #[error(
        "certificate failed: Aq does not divide the controller denominator (residual {residual:.3e})"
    )]
    NoAqInController {
        /// Relative remainder of the division.
        residual: f64,
    },
}

impl SynthError {
    /// True when the design violates an assumption of the method (exit 2),
    /// false for a numerical or certificate failure (exit 1).
    pub fn is_invalid_design(&self) -> bool {
        matches!(
            self,
            SynthError::Design(_)
                | SynthError::PadeOrderNotCertified { .. }
                | SynthError::NotProper { .. }
                | SynthError::HiddenMode { .. }
                | SynthError::NoiseNotStable { .. }
                | SynthError::SmithUnstablePlant { .. }
                | SynthError::UnstableWeight { .. }
                | SynthError::DcOnAxis { .. }
                | SynthError::NotCoprime { .. }
                | SynthError::ImproperController { .. }
                | SynthError::ExactScenario
        )
    }
}

/// The intermediate polynomials of the algorithm, for verification.
#[derive(Clone, Debug, PartialEq)]
pub struct Parts {
    /// Synthesis-model numerator B.
    pub b: Poly,
    /// Synthesis-model denominator A.
    pub a: Poly,
    /// A2 = A·Br·Aq.
    pub a2: Poly,
    /// B2 = B·Ar·Bq.
    pub b2: Poly,
    /// C2 = C·Bq·Br.
    pub c2: Poly,
    /// The stable spectral factor, Dc·Dc* = A2·A2* + B2·B2*.
    pub dc: Poly,
    /// F of step 2 (deg F < deg Dc).
    pub f: Poly,
    /// G of step 2.
    pub g: Poly,
    /// H of step 2.
    pub h: Poly,
    /// Aσ at the returned λ (zero when the H2 controller is returned).
    pub a_sigma: Poly,
    /// N of step 4.
    pub n: Poly,
    /// u of step 4 (u* is Hurwitz).
    pub u: Poly,
    /// The step-4 eigenvalue at the returned λ (equal to λ to the bisection
    /// width; NaN when the H2 controller is returned, λ_hi ≈ λ_lo).
    pub mu: f64,
    /// Con/Dc before cancellation.
    pub con: Poly,
    /// Cod/Dc before cancellation.
    pub cod: Poly,
}

/// The first root of `p` within `tol` (relative to max(1, |r|)) of a root of `q`.
fn first_common_root(p: &[Complex64], q: &[Complex64], tol: f64) -> Option<Complex64> {
    p.iter()
        .find(|&&r| q.iter().any(|&z| (r - z).norm() <= tol * r.norm().max(1.0)))
        .copied()
}

/// The step-4 problem for one design: everything that does not depend on λ.
struct Step4 {
    n: usize,
    /// |E|² in x = s² (E = Dc·Dc*).
    e_x: Poly,
    /// C2·C2* in x = s².
    c2_x: Poly,
    /// Orthonormal basis of the left null space of conv(Dc*), as rows (n × 2n).
    q2t: DMatrix<f64>,
    /// conv(Dc*) (2n × n).
    conv_dc_adj: DMatrix<f64>,
    /// conv(F)·J (2n × n), J the sign flip u ↦ u*.
    conv_f_flip: DMatrix<f64>,
    /// Q2ᵀ·conv(F)·J (n × n).
    m1: DMatrix<f64>,
    /// Roots in x of the last Aσ·Aσ* factored: Newton starts for the next λ.
    last_roots: std::cell::RefCell<Vec<Complex64>>,
}

/// The step-4 solution at one λ.
struct Step4At {
    mu: f64,
    a_sigma: Poly,
    m2: DMatrix<f64>,
}

impl Step4 {
    fn new(e: &Poly, c2: &Poly, dc: &Poly, f: &Poly) -> Step4 {
        let n = dc.degree();
        let rows = 2 * n;
        let conv_dc_adj = conv_matrix(&dc.adjoint(), n, rows);
        let mut square = DMatrix::zeros(rows, rows);
        square.view_mut((0, 0), (rows, n)).copy_from(&conv_dc_adj);
        let q = square.qr().q();
        let q2t = q.columns(n, n).transpose();
        let mut conv_f_flip = conv_matrix(f, n, rows);
        for j in (1..n).step_by(2) {
            conv_f_flip.column_mut(j).neg_mut();
        }
        let m1 = &q2t * &conv_f_flip;
        Step4 {
            n,
            e_x: e.even_in_x(),
            c2_x: (c2 * &c2.adjoint()).even_in_x(),
            q2t,
            conv_dc_adj,
            conv_f_flip,
            m1,
            last_roots: std::cell::RefCell::new(Vec::new()),
        }
    }

    /// Aσ at λ and the real eigenvalue μ of largest magnitude of
    /// `Q2ᵀ·(conv(F)·J + μ·conv(Aσ))·u = 0`.
    fn at(&self, lambda: f64) -> Result<Step4At, SynthError> {
        let q = &self.e_x - &self.c2_x.scale(lambda.powi(-2));
        let guess = self.last_roots.take();
        let (a_sigma, xs) =
            spectral_factor_x_warm(&q, Some(&guess)).map_err(|source| SynthError::Spectral {
                which: "Aσ",
                source,
            })?;
        self.last_roots.replace(xs);
        // Q2ᵀ·conv(Aσ), without forming the convolution matrix.
        let coeffs = a_sigma.coeffs();
        let m2 = DMatrix::from_fn(self.n, self.n, |i, j| {
            coeffs
                .iter()
                .enumerate()
                .take(2 * self.n - j)
                .map(|(k, &c)| self.q2t[(i, j + k)] * c)
                .sum()
        });
        let lu = m2.clone().lu();
        // μ are the eigenvalues of −M2⁻¹·M1.
        let k = lu
            .solve(&self.m1)
            .ok_or(SynthError::NoRealEigenvalue { lambda })?;
        let eig = crate::model::roots::matrix_eigenvalues(k);
        let mu = eig
            .iter()
            .filter(|z| z.im.abs() <= REAL_EIG_TOL * z.norm() && z.re.is_finite())
            .map(|z| -z.re)
            .max_by(|a, b| a.abs().total_cmp(&b.abs()))
            .ok_or(SynthError::NoRealEigenvalue { lambda })?;
        Ok(Step4At { mu, a_sigma, m2 })
    }

    /// N and u for the eigenvalue μ at λ.
    fn vectors(&self, s: &Step4At) -> (Poly, Poly) {
        let n = self.n;
        let pencil = &self.m1 + &s.m2 * s.mu;
        let svd = pencil.svd(false, true);
        let v_t = svd.v_t.expect("v_t was requested");
        let (imin, _) = svd
            .singular_values
            .iter()
            .enumerate()
            .min_by(|a, b| a.1.total_cmp(b.1))
            .expect("n ≥ 1");
        let u_vec = v_t.row(imin).transpose();
        let rhs = (&self.conv_f_flip + conv_matrix(&s.a_sigma, n, 2 * n) * s.mu) * &u_vec;
        let qr = self.conv_dc_adj.clone().qr();
        let n_vec = qr
            .r()
            .solve_upper_triangular(&(qr.q().transpose() * rhs))
            .unwrap_or_else(|| DVector::zeros(n));
        (
            Poly::new(n_vec.iter().copied().collect()),
            Poly::new(u_vec.iter().copied().collect()),
        )
    }
}

/// The optimality test of step 4 as a function with a sign change at λ_opt:
/// `1 − (λ/μ(λ))²`, positive below λ_opt. Near λ_lo, μ grows like
/// (λ − λ_lo)^(−1/2), so this form stays bounded (≤ 1) and nearly linear,
/// which keeps the interpolation steps of [`solve_lambda`] effective. Where
/// Aσ cannot be formed (λ at or below λ_lo numerically) μ is taken as ∞.
/// Every solution is kept in `seen` so that no λ is solved twice.
fn optimality_gap(
    step4: &Step4,
    lambda: f64,
    seen: &mut Vec<(f64, Step4At)>,
) -> Result<f64, SynthError> {
    let gap = |mu: f64| 1.0 - (lambda / mu).powi(2);
    if let Some((_, s)) = seen.iter().find(|(l, _)| *l == lambda) {
        return Ok(gap(s.mu));
    }
    match step4.at(lambda) {
        Ok(s) => {
            let g = gap(s.mu);
            seen.push((lambda, s));
            Ok(g)
        }
        Err(SynthError::Spectral { .. }) => Ok(1.0),
        Err(e) => Err(e),
    }
}

/// λ_opt in [lo, hi] (gap > 0 at lo, ≤ 0 at hi) to [`LAMBDA_REL_TOL`] by
/// Brent's method: bisection safeguarded inverse-quadratic interpolation,
/// so never slower than bisection and about ten evaluations in practice.
fn solve_lambda(
    step4: &Step4,
    lo: f64,
    hi: f64,
    seen: &mut Vec<(f64, Step4At)>,
) -> Result<f64, SynthError> {
    let (a, b) = (lo, hi);
    let (fa, fb) = (
        optimality_gap(step4, a, seen)?,
        optimality_gap(step4, b, seen)?,
    );
    if fb > 0.0 {
        // λ_hi is the H2 controller's cost, an upper bound: only rounding lands here.
        return Ok(hi);
    }
    brent_root(
        |x| optimality_gap(step4, x, seen),
        Bracket { a, fa, b, fb },
        LAMBDA_REL_TOL * hi,
        GAP_TOL,
        MAX_LAMBDA_STEPS,
    )
}

/// The log grid of the equalizing certificate: [`GRID_POINTS_PER_DECADE`]
/// points a decade from [`GRID_OMEGA_MIN`] to [`GRID_OMEGA_MAX`].
pub fn check_grid() -> impl Iterator<Item = f64> {
    geometric_points(GRID_OMEGA_MIN, GRID_OMEGA_MAX, GRID_POINTS_PER_DECADE)
}

/// X(ω) for a controller num/den with den = Aq·den_q, as four polynomials.
struct Cost {
    /// Bq·den_q·C.
    s_part: Poly,
    /// Br·num·C.
    m_part: Poly,
    /// Ar.
    ar: Poly,
    /// The closed loop A·den + B·num.
    cl: Poly,
}

impl Cost {
    fn new(w: &crate::design::Weights, c: &Poly, num: &Poly, den_q: &Poly, cl: Poly) -> Cost {
        Cost {
            s_part: &(&w.s_num * den_q) * c,
            m_part: &(&w.m_num * num) * c,
            ar: w.m_den.clone(),
            cl,
        }
    }

    /// sqrt(X(ω)) = sqrt(|Bq·den_q·C|² + |Br·num·C/Ar|²)/|CL|.
    fn at(&self, omega: f64) -> f64 {
        let s_term = self.s_part.abs2_jw(omega);
        let m_term = self.m_part.abs2_jw(omega) / self.ar.abs2_jw(omega);
        ((s_term + m_term) / self.cl.abs2_jw(omega)).sqrt()
    }
}

impl Synthesis {
    /// sqrt(X(ω)) of the returned controller on the synthesis model.
    pub fn cost_at(&self, omega: f64) -> f64 {
        let w = &self.problem.weights;
        let (den_q, _) = exact_quotient(&self.controller.den, &w.s_den);
        let cost = Cost::new(
            w,
            &self.c,
            &self.controller.num,
            &den_q,
            closed_loop(&self.g0, &self.controller),
        );
        cost.at(omega)
    }

    /// Re-run every certificate on the stored result (closed loop Hurwitz,
    /// cost flat to [`EQUALIZING_TOL`], λ within its bounds, Aq in the
    /// controller denominator). `synthesize` runs the same checks.
    pub fn verify(&self) -> Result<(), SynthError> {
        let (poles, eq) = measure(&self.g0, &self.c, &self.problem.weights, &self.controller)?;
        check(
            &poles,
            eq,
            self.lambda,
            self.lambda_lo,
            self.lambda_hi,
            self.generic,
        )
    }

    /// The closed-loop polynomial A·Cod + B·Con on the synthesis model.
    pub fn closed_loop_polynomial(&self) -> Poly {
        closed_loop(&self.g0, &self.controller)
    }
}

/// Scale to a monic denominator (leading coefficient exactly 1) and turn
/// −0.0 coefficients (products with the exact zeros of Aq = s) into 0.0.
fn normalise(num: &Poly, den: &Poly) -> (Poly, Poly) {
    let lead = den.leading();
    let clean = |p: &Poly| Poly::new(p.coeffs().iter().map(|&c| c / lead + 0.0).collect());
    let mut d = clean(den).coeffs().to_vec();
    if let Some(last) = d.last_mut() {
        *last = 1.0;
    }
    (clean(num), Poly::new(d))
}

/// A·den + B·num with exactly cancelling leading terms dropped (see
/// [`CL_CANCEL_TOL`]).
fn closed_loop(g0: &Rational, controller: &Rational) -> Poly {
    let ad = &g0.den * &controller.den;
    let bn = &g0.num * &controller.num;
    let mut cl = (&ad + &bn).coeffs().to_vec();
    while let Some(&top) = cl.last() {
        let k = cl.len() - 1;
        if top.abs() <= CL_CANCEL_TOL * (ad.coeff(k).abs() + bn.coeff(k).abs()) && k > 0 {
            cl.pop();
        } else {
            break;
        }
    }
    Poly::new(cl)
}

/// The closed-loop poles and the range of sqrt(X(ω)) on the check grid of
/// `controller` on the model `g0` with noise numerator `c`; fails when the
/// controller denominator does not contain Aq.
fn measure(
    g0: &Rational,
    c: &Poly,
    w: &crate::design::Weights,
    controller: &Rational,
) -> Result<(Vec<Complex64>, Equalizing), SynthError> {
    let (num, den) = (&controller.num, &controller.den);
    let cl = closed_loop(g0, controller);
    let poles = cl.roots();
    let (den_q, residual) = exact_quotient(den, &w.s_den);
    if residual.is_nan() || residual > EXACT_DIVISION_TOL {
        return Err(SynthError::NoAqInController { residual });
    }
    let cost = Cost::new(w, c, num, &den_q, cl);
    let mut eq = Equalizing {
        min: f64::INFINITY,
        max: f64::NEG_INFINITY,
        omega_min: f64::NAN,
        omega_max: f64::NAN,
    };
    for wv in check_grid() {
        let v = cost.at(wv);
        if v.is_nan() {
            // An undefined cost is unbounded: it fails every certificate.
            (eq.max, eq.omega_max) = (f64::INFINITY, wv);
            continue;
        }
        if v < eq.min {
            (eq.min, eq.omega_min) = (v, wv);
        }
        if v > eq.max {
            (eq.max, eq.omega_max) = (v, wv);
        }
    }
    Ok((poles, eq))
}

/// The certificates on measured figures: Hurwitz closed loop, flat cost
/// (generic case) or cost below λ (non-generic case), λ_lo ≤ λ ≤ λ_hi.
fn check(
    poles: &[Complex64],
    eq: Equalizing,
    lambda: f64,
    lambda_lo: f64,
    lambda_hi: f64,
    generic: bool,
) -> Result<(), SynthError> {
    if let Some(&pole) = poles.iter().find(|p| p.re.is_nan() || p.re >= 0.0) {
        return Err(SynthError::ClosedLoopUnstable { pole });
    }
    let spread = eq.max - eq.min;
    let flat = spread <= EQUALIZING_TOL * eq.max;
    let at_level = (eq.max - lambda).abs() <= EQUALIZING_TOL * lambda
        && (eq.min - lambda).abs() <= EQUALIZING_TOL * lambda;
    let below = eq.max <= lambda * (1.0 + EQUALIZING_TOL);
    if !(if generic { flat && at_level } else { below }) {
        return Err(SynthError::NotEqualizing {
            min: eq.min,
            max: eq.max,
            omega_min: eq.omega_min,
            omega_max: eq.omega_max,
            spread: spread / eq.max,
            lambda,
        });
    }
    let slack = LAMBDA_REL_TOL * lambda_hi;
    if !(lambda_lo <= lambda + slack && lambda <= lambda_hi + slack) {
        return Err(SynthError::OutOfBounds {
            lambda,
            lo: lambda_lo,
            hi: lambda_hi,
        });
    }
    Ok(())
}

/// Check the method's assumptions on the data polynomials; returns the
/// roots of A·Aq found on the way.
fn check_assumptions(
    b: &Poly,
    a: &Poly,
    c: &Poly,
    w: &crate::design::Weights,
) -> Result<Vec<Complex64>, SynthError> {
    let proper = |what, num: &Poly, den: &Poly| {
        if num.degree() > den.degree() {
            Err(SynthError::NotProper {
                what,
                num_degree: num.degree(),
                den_degree: den.degree(),
            })
        } else {
            Ok(())
        }
    };
    proper("G0 = B/A", b, a)?;
    let a2 = &(a * &w.m_num) * &w.s_den;
    proper("A2⁻¹·B2", &(&(b * &w.m_den) * &w.s_num), &a2)?;
    proper("A2⁻¹·C2", &(&(c * &w.s_num) * &w.m_num), &a2)?;
    let mut ra = a.roots();
    if let Some(root) = first_common_root(&ra, &b.roots(), COMMON_ROOT_TOL) {
        return Err(SynthError::HiddenMode { root });
    }
    let rc = if c == a { ra.clone() } else { c.roots() };
    if let Some(&root) = rc.iter().find(|r| r.re >= 0.0) {
        // Reached only by a C the scenario checks passed (they name `[noise]`).
        return Err(SynthError::NoiseNotStable {
            root,
            given: true,
            proposal: plant_checks::proposed_noise(c, 1.0),
        });
    }
    for (which, p) in [("Aq", &w.s_den), ("Ar", &w.m_den)] {
        let roots = p.roots();
        if let Some(&root) = roots.iter().find(|r| r.re > 0.0) {
            return Err(SynthError::UnstableWeight { which, root });
        }
        if which == "Aq" {
            ra.extend(roots);
        }
    }
    Ok(ra)
}

/// The data polynomials of one synthesis (possibly frequency-scaled).
struct Data {
    b: Poly,
    a: Poly,
    c: Poly,
    bq: Poly,
    aq: Poly,
    br: Poly,
    ar: Poly,
    /// The roots of A·Aq.
    a_aq_roots: Vec<Complex64>,
}

/// What the algorithm proper returns, before the certificates.
struct Core {
    lambda: f64,
    lambda_lo: f64,
    lambda_hi: f64,
    generic: bool,
    num: Poly,
    den: Poly,
    cancelled_roots: Vec<Complex64>,
    parts: Parts,
}

/// `p(σ·s)`: coefficient k times σᵏ.
fn scale_s(p: &Poly, sigma: f64) -> Poly {
    let mut f = 1.0;
    Poly::new(
        p.coeffs()
            .iter()
            .map(|&c| {
                let v = c * f;
                f *= sigma;
                v
            })
            .collect(),
    )
}

impl Parts {
    /// The parts of a synthesis in s̃ = s/σ, back in s.
    fn unscaled(&self, sigma: f64) -> Parts {
        let u = |p: &Poly| scale_s(p, 1.0 / sigma);
        Parts {
            b: u(&self.b),
            a: u(&self.a),
            a2: u(&self.a2),
            b2: u(&self.b2),
            c2: u(&self.c2),
            dc: u(&self.dc),
            f: u(&self.f),
            g: u(&self.g),
            h: u(&self.h),
            a_sigma: u(&self.a_sigma),
            n: u(&self.n),
            u: u(&self.u),
            mu: self.mu,
            con: u(&self.con),
            cod: u(&self.cod),
        }
    }
}

/// The frequency scale σ that puts the geometric mean of |roots of Dc| at 1
/// in s̃ = s/σ, so that coefficient-basis linear algebra sees roots of
/// unit order: |Dc(0)/lead Dc|^(1/n) = (E(0)/|lead E|)^(1/2n).
fn frequency_scale(d: &Data) -> f64 {
    let a2 = &(&d.a * &d.br) * &d.aq;
    let b2 = &(&d.b * &d.ar) * &d.bq;
    let e = (&(&a2 * &a2.adjoint()) + &(&b2 * &b2.adjoint())).even_in_x();
    let sigma = (e.coeff(0) / e.leading().abs()).powf(1.0 / (2.0 * e.degree().max(1) as f64));
    if sigma.is_finite() && sigma > 0.0 {
        sigma
    } else {
        1.0
    }
}

/// Roots reported by the core are in s̃: map them back to s.
fn unscale_error(e: SynthError, sigma: f64) -> SynthError {
    match e {
        SynthError::DcOnAxis { root } => SynthError::DcOnAxis { root: root * sigma },
        SynthError::NotCoprime { root } => SynthError::NotCoprime { root: root * sigma },
        e => e,
    }
}

/// The optimal H∞ controller of a design, with every certificate checked.
///
/// The algorithm runs in the scaled frequency s̃ = s/σ, with σ the
/// geometric mean of the magnitudes of Dc's roots (the H∞ problem is
/// invariant under it); the controller is scaled back and every
/// certificate is checked in s. A Padé design above
/// [`PADE_ORDER_CERTIFIED`] whose numerical checks fail gives
/// [`SynthError::PadeOrderNotCertified`] around the failed check.
pub fn synthesize(problem: &Problem) -> Result<Synthesis, SynthError> {
    match (synthesize_checked(problem), &problem.scenario) {
        (Err(e), Scenario::Pade { order, .. })
            if *order > PADE_ORDER_CERTIFIED && !e.is_invalid_design() =>
        {
            Err(SynthError::PadeOrderNotCertified {
                order: *order,
                certified: PADE_ORDER_CERTIFIED,
                source: Box::new(e),
            })
        }
        (result, _) => result,
    }
}

/// [`synthesize`] without the Padé-order reading of a failed check.
fn synthesize_checked(problem: &Problem) -> Result<Synthesis, SynthError> {
    problem.validate()?;
    if let Scenario::Exact { .. } = problem.scenario {
        return Err(SynthError::ExactScenario);
    }
    if let (Scenario::Smith { .. }, Some(root)) =
        (&problem.scenario, plant_checks::rhp_plant_pole(problem))
    {
        return Err(SynthError::SmithUnstablePlant { root });
    }
    if let Some((num_degree, den_degree)) = plant_checks::improper_noise(problem) {
        return Err(SynthError::NotProper {
            what: plant_checks::NOISE_OVER_A,
            num_degree,
            den_degree,
        });
    }
    let user_c = plant_checks::user_noise(problem);
    if let Some(root) = plant_checks::unstable_root(&user_c) {
        return Err(SynthError::NoiseNotStable {
            root,
            given: problem.noise.is_some(),
            proposal: plant_checks::proposed_noise(&user_c, plant_checks::axis_shift(problem)),
        });
    }
    solve(problem, &problem.noise_numerator())
}

/// [`synthesize`] with the noise numerator given directly over the synthesis
/// model's denominator (for pade: over A·P(s), where a design's C/A gives
/// C·P): the synthesis problem itself, as the recorded regression cases of
/// the synthesis state it. Any C of the model's degree, strictly stable.
pub fn synthesize_over_model(problem: &Problem, c: &Poly) -> Result<Synthesis, SynthError> {
    problem.validate()?;
    if let Scenario::Exact { .. } = problem.scenario {
        return Err(SynthError::ExactScenario);
    }
    if let (Scenario::Smith { .. }, Some(root)) =
        (&problem.scenario, plant_checks::rhp_plant_pole(problem))
    {
        return Err(SynthError::SmithUnstablePlant { root });
    }
    solve(problem, c)
}

/// The synthesis of `problem` with noise numerator `c` over its model's denominator.
fn solve(problem: &Problem, c: &Poly) -> Result<Synthesis, SynthError> {
    let g0 = problem.synthesis_model();
    let c = c.clone();
    let w = &problem.weights;
    let a_aq_roots = check_assumptions(&g0.num, &g0.den, &c, w)?;
    let data = Data {
        b: g0.num.clone(),
        a: g0.den.clone(),
        c: c.clone(),
        bq: w.s_num.clone(),
        aq: w.s_den.clone(),
        br: w.m_num.clone(),
        ar: w.m_den.clone(),
        a_aq_roots,
    };
    let sigma = frequency_scale(&data);
    let scaled = Data {
        b: scale_s(&data.b, sigma),
        a: scale_s(&data.a, sigma),
        c: scale_s(&data.c, sigma),
        bq: scale_s(&data.bq, sigma),
        aq: scale_s(&data.aq, sigma),
        br: scale_s(&data.br, sigma),
        ar: scale_s(&data.ar, sigma),
        a_aq_roots: data.a_aq_roots.iter().map(|r| r / sigma).collect(),
    };
    let core = core(&scaled).map_err(|e| unscale_error(e, sigma))?;
    let (num, den) = normalise(
        &scale_s(&core.num, 1.0 / sigma),
        &scale_s(&core.den, 1.0 / sigma),
    );
    let cancelled_roots = core.cancelled_roots.iter().map(|r| r * sigma).collect();

    // Certificates, on the design as given.
    let controller = Rational::new(num, den);
    let (closed_loop_poles, equalizing) = measure(&g0, &c, w, &controller)?;
    check(
        &closed_loop_poles,
        equalizing,
        core.lambda,
        core.lambda_lo,
        core.lambda_hi,
        core.generic,
    )?;
    Ok(Synthesis {
        problem: problem.clone(),
        g0,
        c,
        lambda: core.lambda,
        lambda_lo: core.lambda_lo,
        lambda_hi: core.lambda_hi,
        generic: core.generic,
        controller,
        cancelled_roots,
        closed_loop_poles,
        equalizing,
        parts: core.parts.unscaled(sigma),
    })
}

/// The data polynomials [`divide_out_dc`] needs besides the pair.
struct Identity<'a> {
    a: &'a Poly,
    b: &'a Poly,
    c: &'a Poly,
    aq: &'a Poly,
    ar: &'a Poly,
    bq: &'a Poly,
    br: &'a Poly,
    /// C·u*.
    c_u_adj: &'a Poly,
}

/// Frequencies (in s̃, where Dc's roots have unit geometric mean) at which
/// the candidate quotients of [`divide_out_dc`] are compared: two per
/// decade over 1e-5…1e5, wider than the check grid after scaling.
const PROBE_DECADES: (i32, i32) = (-5, 5);

/// A probe spread at most this (1e-3 of [`EQUALIZING_TOL`]) accepts the
/// plain pair of quotients without trying the identity.
const PROBE_FLAT: f64 = 1e-11;

impl Identity<'_> {
    /// The pair corrected to satisfy the closed-loop identity
    /// `A·Aq·cod_q + B·Ar·con_q = C·u*` again: the residual is removed by
    /// the least-norm correction (δcon, δcod) of the same degrees (a
    /// Sylvester system, square when the degrees allow it). Con and Cod are
    /// divided by Dc separately, and the two remainders of the inexact
    /// divisions break the identity; where the cost λ is large, S and the
    /// complementary term are too, A·Aq·cod_q and B·Ar·con_q cancel by a
    /// factor of about λ in the closed loop, and a 1e-11 relative
    /// remainder becomes a 1e-8…1e-7 drift of the cost. The correction is
    /// of that 1e-11 size relative to the pair, so it leaves the
    /// equalized numerator as it is.
    fn corrected(&self, con_q: &Poly, cod_q: &Poly) -> Option<(Poly, Poly)> {
        let p_cod = self.a * self.aq;
        let p_con = self.b * self.ar;
        // The degrees after the trim in `core`: the correction must not
        // revive a top coefficient that is a rounding residue.
        let (con_q, cod_q) = (
            &con_q.trim_relative(DEGREE_TRIM_TOL),
            &cod_q.trim_relative(DEGREE_TRIM_TOL),
        );
        let r = &(&(&p_cod * cod_q) + &(&p_con * con_q)) - self.c_u_adj;
        let (n_cod, n_con) = (cod_q.degree() + 1, con_q.degree() + 1);
        let rows = (p_cod.degree() + n_cod)
            .max(p_con.degree() + n_con)
            .max(r.degree() + 1);
        let mut m = DMatrix::zeros(rows, n_cod + n_con);
        m.view_mut((0, 0), (rows, n_cod))
            .copy_from(&conv_matrix(&p_cod, n_cod, rows));
        m.view_mut((0, n_cod), (rows, n_con))
            .copy_from(&conv_matrix(&p_con, n_con, rows));
        let rhs = DVector::from_iterator(rows, (0..rows).map(|i| -r.coeff(i)));
        let delta = m.svd(true, true).solve(&rhs, 0.0).ok()?;
        let d_cod = Poly::new(delta.rows(0, n_cod).iter().copied().collect());
        let d_con = Poly::new(delta.rows(n_cod, n_con).iter().copied().collect());
        let (con_c, cod_c) = (con_q + &d_con, cod_q + &d_cod);
        let keeps = |p: &Poly, q: &Poly| p.trim_relative(DEGREE_TRIM_TOL).degree() == q.degree();
        (keeps(&con_c, con_q) && keeps(&cod_c, cod_q)).then_some((con_c, cod_c))
    }

    /// The relative spread of sqrt(X) at the probe frequencies for the
    /// controller Ar·con_q/(Aq·cod_q):
    /// X = (|Bq·cod_q·C|² + |Br·con_q·C|²)/|A·Aq·cod_q + B·Ar·con_q|².
    fn probe_spread(&self, con_q: &Poly, cod_q: &Poly) -> f64 {
        let s_part = self.bq * cod_q;
        let m_part = self.br * con_q;
        let cl = &(&(self.a * self.aq) * cod_q) + &(&(self.b * self.ar) * con_q);
        let (mut lo, mut hi) = (f64::INFINITY, 0.0f64);
        for k in 2 * PROBE_DECADES.0..=2 * PROBE_DECADES.1 {
            let w = 10f64.powf(0.5 * k as f64);
            let x = ((s_part.abs2_jw(w) + m_part.abs2_jw(w)) * self.c.abs2_jw(w) / cl.abs2_jw(w))
                .sqrt();
            lo = lo.min(x);
            hi = hi.max(x);
        }
        if hi.is_finite() && lo.is_finite() {
            (hi - lo) / hi
        } else {
            f64::INFINITY
        }
    }
}

/// `Con/Dc` and `Cod/Dc` from the inner factors `con = G·u* + A·Aq·N`
/// and `cod = H·u* − B·Ar·N`.
///
/// Both divisions must be exact (within [`EXACT_DIVISION_TOL`]). Besides
/// the pair of quotients, either one can be replaced by the quotient from
/// the closed-loop identity `A·Aq·cod + B·Ar·con = C·Dc·u*` (true for
/// every N and u) divided by Dc. Near the non-generic case Aσ has a root
/// near the jω axis and μ(λ) is so steep that the best double λ leaves
/// μ − λ ≈ 1e-10·λ; Dc then divides Cod only to ~1e-11, and its
/// least-squares quotient moves the cost by up to 1e-7 at high frequency.
/// Through the identity the closed loop stays C·u*, and the rounding left
/// at the roots of Aq (resp. Ar) is dropped as a remainder of least degree
/// instead of being spread over the coefficients. A third candidate
/// corrects both quotients together so that the identity holds again
/// ([`Identity::corrected`]). Of the candidates, the
/// one flattest at the probe frequencies is returned (the certificate
/// then checks it on the full grid).
fn divide_out_dc(
    con: &Poly,
    cod: &Poly,
    dc: &Poly,
    id: &Identity,
) -> Result<(Poly, Poly), DiophantineError> {
    let (con_q, con_res) = exact_quotient(con, dc);
    let (cod_q, cod_res) = exact_quotient(cod, dc);
    for (what, residual) in [("Con by Dc", con_res), ("Cod by Dc", cod_res)] {
        if !(residual.is_finite() && residual <= EXACT_DIVISION_TOL) {
            return Err(DiophantineError::NotExact {
                what,
                residual,
                tolerance: EXACT_DIVISION_TOL,
            });
        }
    }
    let direct = id.probe_spread(&con_q, &cod_q);
    if direct <= PROBE_FLAT {
        return Ok((con_q, cod_q));
    }
    let mut best = (direct, con_q.clone(), cod_q.clone());
    if let Some((con_c, cod_c)) = id.corrected(&con_q, &cod_q) {
        let spread = id.probe_spread(&con_c, &cod_c);
        if spread < best.0 {
            best = (spread, con_c, cod_c);
        }
    }
    let rest = &(id.b * id.ar) * &con_q;
    let from_con = divide_exact(&(id.c_u_adj - &rest), id.a, "C·u* − B·Ar·Con/Dc by A")
        .and_then(|t| divide_dropping_remainder(&t, id.aq, "C·u* − B·Ar·Con/Dc by A·Aq"));
    if let Ok(cod_id) = from_con {
        let spread = id.probe_spread(&con_q, &cod_id);
        if spread < best.0 {
            best = (spread, con_q.clone(), cod_id);
        }
    }
    let rest = &(id.a * id.aq) * &cod_q;
    let from_cod = divide_exact(&(id.c_u_adj - &rest), id.b, "C·u* − A·Aq·Cod/Dc by B")
        .and_then(|t| divide_dropping_remainder(&t, id.ar, "C·u* − A·Aq·Cod/Dc by B·Ar"));
    if let Ok(con_id) = from_cod {
        let spread = id.probe_spread(&con_id, &cod_q);
        if spread < best.0 {
            best = (spread, con_id, cod_q);
        }
    }
    Ok((best.1, best.2))
}

/// Steps 1–5 on the data polynomials.
fn core(d: &Data) -> Result<Core, SynthError> {
    let (b, a, c) = (&d.b, &d.a, &d.c);
    let (bq, aq, br, ar) = (&d.bq, &d.aq, &d.br, &d.ar);
    // Step 1: A2, B2, C2 and the spectral factor Dc.
    let a2 = &(a * br) * aq;
    let b2 = &(b * ar) * bq;
    let c2 = &(c * bq) * br;
    let e = &(&a2 * &a2.adjoint()) + &(&b2 * &b2.adjoint());
    let (dc, dc_roots) = spectral_factor_roots(&e).map_err(|source| match source {
        SpectralError::OnAxis { root } => SynthError::DcOnAxis { root },
        source => SynthError::Spectral {
            which: "Dc",
            source,
        },
    })?;
    if let Some(&root) = dc_roots.iter().find(|r| r.re >= -DC_AXIS_TOL * r.norm()) {
        return Err(SynthError::DcOnAxis { root });
    }
    let dc_adj = dc.adjoint();
    let a_aq = a * aq;
    let dc_adj_roots: Vec<Complex64> = dc_roots.iter().map(|r| -r).collect();
    if let Some(root) = first_common_root(&d.a_aq_roots, &dc_adj_roots, COMMON_ROOT_TOL) {
        return Err(SynthError::NotCoprime { root });
    }

    // Step 2: Dc*·G + F·A·Aq = B2*·Bq·C, then H by exact division.
    let (f, g) = solve_bezout(&dc_adj, &a_aq, &(&(&b2.adjoint() * bq) * c))?;
    let h = divide_exact(
        &(&(&(&a2.adjoint() * br) * c) + &(&(&f * b) * ar)),
        &dc_adj,
        "H",
    )?;

    // Step 3: exact bounds.
    let dc_abs2 = abs2_in_x(&dc);
    let c2_abs2 = abs2_in_x(&c2);
    let lambda_lo = sup_ratio_in_x(&c2_abs2, &dc_abs2).value.sqrt();
    let lambda_hi = sup_ratio_in_x(&(&abs2_in_x(&f) + &c2_abs2), &dc_abs2)
        .value
        .sqrt();

    // Step 4: the root of μ(λ)/λ − 1 in (λ_lo, λ_hi].
    let step4 = Step4::new(&e, &c2, &dc, &f);
    let lo_test = lambda_lo * (1.0 + NONGENERIC_EPS);
    let mut seen = Vec::new();
    // μ(λ) decreases with λ, so μ(λ_hi) ≤ λ_opt: a lower bound for free.
    // When it clears λ_lo(1+ε) with a positive gap the design is generic
    // and the bracket starts there; otherwise test at λ_lo(1+ε) itself (a
    // failure there is taken as "below the optimum": generic).
    let mut bracket_lo = lo_test;
    let mut generic = false;
    if lambda_hi > lo_test {
        let from_hi = optimality_gap(&step4, lambda_hi, &mut seen)?;
        let lower = lambda_hi / (1.0 - from_hi).sqrt();
        if lower > lo_test && lower < lambda_hi && optimality_gap(&step4, lower, &mut seen)? > 0.0 {
            bracket_lo = lower;
            generic = true;
        } else {
            generic = !matches!(optimality_gap(&step4, lo_test, &mut seen), Ok(g) if g <= 0.0);
        }
    }
    let solved_at = |lambda: f64, seen: &mut Vec<(f64, Step4At)>| match seen
        .iter()
        .position(|(l, _)| *l == lambda)
    {
        Some(i) => Ok(seen.swap_remove(i).1),
        None => step4.at(lambda),
    };
    let (lambda, mu, a_sigma, n_poly, u) = if generic {
        let lambda = solve_lambda(&step4, bracket_lo, lambda_hi, &mut seen)?;
        let at = solved_at(lambda, &mut seen)?;
        let (n_poly, u) = step4.vectors(&at);
        (lambda, at.mu, at.a_sigma, n_poly, u)
    } else if lambda_hi > lo_test {
        let at = solved_at(lo_test, &mut seen)?;
        let (n_poly, u) = step4.vectors(&at);
        (lo_test, at.mu, at.a_sigma, n_poly, u)
    } else {
        // λ_hi within NONGENERIC_EPS of λ_lo: the H2 controller (T1 = 0,
        // i.e. N = 0, u = 1) is optimal to that precision, at cost λ_hi.
        (lambda_hi, f64::NAN, Poly::zero(), Poly::zero(), Poly::one())
    };
    let u_adj = u.adjoint();

    // Step 5: the controller, Dc divided out of the inner factors exactly.
    let con_inner = &(&g * &u_adj) + &(&a_aq * &n_poly);
    let cod_inner = &(&h * &u_adj) - &(&(b * ar) * &n_poly);
    // Dc divides both exactly only at μ = λ. In the non-generic case
    // (μ < λ at λ_lo(1+ε)) the undivided pair is the controller of the same
    // Youla parameter T1 = −N/u*: still stabilising, with closed loop C·Dc·u*.
    let identity = Identity {
        a,
        b,
        c,
        aq,
        ar,
        bq,
        br,
        c_u_adj: &(c * &u_adj),
    };
    let (con_inner, cod_inner) = match divide_out_dc(&con_inner, &cod_inner, &dc, &identity) {
        Ok(pair) => pair,
        Err(e) if generic => return Err(e.into()),
        Err(_) => (con_inner, cod_inner),
    };
    // In s̃ the roots are of unit order: a leading coefficient this small is
    // a root near infinity, i.e. the rounding residue of an exact zero.
    let con_inner = con_inner.trim_relative(DEGREE_TRIM_TOL);
    let cod_inner = cod_inner.trim_relative(DEGREE_TRIM_TOL);
    let con = ar * &con_inner;
    let cod = aq * &cod_inner;
    // Further common roots of numerator and Cod/Aq; Aq itself is never
    // cancelled, so the controller denominator keeps it exactly.
    let mut cancelled_roots = Vec::new();
    let mut den_roots = cod_inner.roots();
    for r in con.roots().into_iter().filter(|r| r.im >= 0.0) {
        let near = |z: &Complex64| (z - r).norm() <= CANCEL_TOL * r.norm().max(1.0);
        let Some(i) = den_roots.iter().position(near) else {
            continue;
        };
        let z = den_roots.swap_remove(i);
        if r.im == 0.0 {
            cancelled_roots.push(Complex64::new(r.re, 0.0));
        } else if let Some(j) = den_roots.iter().position(|q| (q - z.conj()).norm() == 0.0) {
            den_roots.swap_remove(j);
            cancelled_roots.push(r);
            cancelled_roots.push(r.conj());
        }
    }
    let (mut num, mut den_inner) = (con.clone(), cod_inner);
    if !cancelled_roots.is_empty() {
        let common = Poly::from_roots(&cancelled_roots);
        num = divide_exact(&num, &common, "controller numerator by common roots")?;
        den_inner = divide_exact(
            &den_inner,
            &common,
            "controller denominator by common roots",
        )?;
    }
    let den = aq * &den_inner;
    if num.degree() > den.degree() {
        return Err(SynthError::ImproperController {
            num_degree: num.degree(),
            den_degree: den.degree(),
        });
    }

    let parts = Parts {
        b: b.clone(),
        a: a.clone(),
        a2,
        b2,
        c2,
        dc,
        f,
        g,
        h,
        a_sigma,
        n: n_poly,
        u,
        mu,
        con,
        cod,
    };
    Ok(Core {
        lambda,
        lambda_lo,
        lambda_hi,
        generic,
        num,
        den,
        cancelled_roots,
        parts,
    })
}
