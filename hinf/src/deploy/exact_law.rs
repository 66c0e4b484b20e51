//! The exact dead-time controller ([`ExactController`], docs/exact-dead-time.md §7) as a
//! discrete law, its discrete Nyquist test with the true delay and its achieved cost
//! (docs/exact-dead-time.md §9).
//!
//! The continuous structure `x = e − Π(x) − e^(−sT)·R_d(x), u = M̃(x)` becomes, at `ts`,
//!
//! ```text
//!   x[k] = e[k] − Σ_{i=0}^{L−1} w_i·x[k−i] − (R(z)·x)[k − N],     u[k] = (M(z)·x)[k]
//! ```
//!
//! - `M(z)`, `R_d(z)`: M̃ and R_d by the design's method (Tustin for the paper's designs).
//! - The model delay `T/ts = N + d`: `N` whole samples on the delay line of x and, for a
//!   fractional `T/ts`, a first-order Thiran all-pass `(a + z⁻¹)/(1 + a·z⁻¹)`,
//!   `a = (1 − d)/(1 + d)`, with `d = T/ts − N` in [0.5, 1.5) (there its group delay is
//!   flat to `O(ω⁴)` and its pole `−a` has `|a| ≤ 1/3`), folded into `R(z) = A_d(z)·R_d(z)`.
//!   An integer `T/ts` has no all-pass and `N = T/ts`.
//! - Π by quadrature of its impulse response `h(t) = C·e^(A(t−T))·B` on [0, T]: the weight of
//!   `x[k−i]` is the integral of h over the part of the window that sample stands for
//!   ([`Quadrature`]), computed exactly from the matrix exponential (no sampling of h).
//!   The weights sum to `Π(0)` exactly up to rounding, so the zero of `1 + Π + e^(−sT)·R_d`
//!   at s = 0 (K's integrator) stays at z = 1 to rounding.
//! - The algebraic loop: `w_0` multiplies the current `x[k]` and, with `N ≥ 1`, nothing else
//!   does, so `x[k] = (e[k] − Σ_{i≥1} w_i·x[k−i] − (R·x)[k−N])/(1 + w_0)`, exactly;
//!   `1 + w_0 ≠ 0` and `N ≥ 1` are checked ([`ExactLawError`]).

use nalgebra::{DMatrix, DVector};
use num_complex::Complex64;
use serde::Serialize;

use controller_core::coefficients::{
    Cascade, ExactModel, ExactQ31, FORMAT_VERSION, MAX_FIR_TAPS, MAX_SECTIONS,
    Q31_COEFF_ABS_SUM_LIMIT, Q31_FRAC_BITS_RANGE, Q31Tables, Section, SectionQ31,
};
use controller_core::{BlobError, CoefficientSet, SetError};

use crate::deploy::quantise::{self, FULL_SCALE_HEADROOM};

use crate::deploy::discretise::{self, DiscretiseError, Lagged, NYQUIST_RADIUS, ZTf};
use crate::deploy::sections::{self, SectionsError};
use crate::design::{Design, Method, Problem};
use crate::exact::hankel::sylvester;
use crate::exact::structure::{ExactController, FiniteMemory};
use crate::model::poly::Poly;
use crate::model::rational::Rational;
use crate::sim::plant::{ContinuousModel, DELAY_INTEGER_TOL};

/// The largest change of arg F accepted between neighbouring contour points of the discrete
/// Nyquist test before the interval is bisected (well below π: no winding is missed), as in
/// [`discretise::sampled_nyquist`].
const MAX_ARG_STEP: f64 = 0.5;

/// Bisection depth limit per initial interval: 2^−60 of an interval is below f64 resolution
/// in θ, so reaching it means F vanishes on the contour.
const MAX_BISECTIONS: u32 = 60;

/// Initial contour points per sample of the law's longest memory (FIR taps, model delay,
/// plant delay): the phase of `z^(−n)` turns by `n·Δθ` between points.
const POINTS_PER_SAMPLE: usize = 8;

/// Minimum initial contour points over [0, π].
const MIN_CONTOUR_POINTS: usize = 4096;

/// The cost grid: log-spaced points from [`COST_OMEGA_MIN`] to just below π/ts.
pub const COST_POINTS: usize = 4000;

/// The lowest frequency of the cost grid, rad/s: the functional of an integrating law is
/// flat below the plant's and weights' corners (≥ 0.1 rad/s on the paper's designs), so the
/// limit ω → 0 is reached long before.
pub const COST_OMEGA_MIN: f64 = 1e-4;

/// The grid stops this fraction below π/ts: the ZOH and Tustin factors are finite there.
const NYQUIST_MARGIN: f64 = 1e-6;

/// How the finite-memory block's window is split into the weights of the samples of x.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Quadrature {
    /// Sample `x[k−i]` stands for `((i − ½)·ts, (i + ½)·ts) ∩ [0, T]` (the midpoint rule
    /// over a centred hold): no phase error to first order, `⌈T/ts + ½⌉` taps with half-width
    /// end taps. The default.
    Centred,
    /// The naive piecewise-constant rule of the issue: `x[k−i]` held over
    /// `(i·ts, (i + 1)·ts) ∩ [0, T]` (`⌈T/ts⌉` taps, a partial last one): the block sees x
    /// half a sample early.
    Forward,
    /// The zero-order hold itself: `x[k−1−i]` over `(i·ts, (i + 1)·ts)` (tap 0 is zero; no
    /// algebraic loop): the block sees x half a sample late.
    Hold,
}

/// Why an exact controller could not be made a discrete law.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ExactLawError {
    /// The sample period is not a positive finite number.
    #[error("ts = {0} s must be positive and finite")]
    SamplePeriod(f64),
    /// The model delay is shorter than the law can carry without an algebraic loop through
    /// the delayed path.
    #[error(
        "the model delay T = {delay} s is {samples:.3} samples at ts = {ts} s: the delayed \
         path R_d needs at least 1 whole sample (1.5 with a fractional part), else x[k] \
         would feed R_d's output at the same sample"
    )]
    DelayTooShort {
        /// T, s.
        delay: f64,
        /// ts, s.
        ts: f64,
        /// T/ts.
        samples: f64,
    },
    /// The FIR's current-sample weight makes the algebraic loop singular.
    #[error("1 + w_0 = {0}: the algebraic loop x[k]·(1 + w_0) = … cannot be solved")]
    SingularLoop(f64),
    /// Discretising M̃ or R_d, or sampling the plant, failed.
    #[error("{what}: {source}")]
    Discretise {
        /// Which part.
        what: &'static str,
        /// The problem.
        source: DiscretiseError,
    },
    /// The discrete Nyquist contour passes through a zero of F.
    #[error("discrete Nyquist: F(z) vanishes on the contour (θ = {theta} rad/sample)")]
    Marginal {
        /// Where, rad/sample.
        theta: f64,
    },
    /// The law's DC balance `1 + Σw + R(1) = 0` (K's integrator) is off by more than
    /// rounding.
    #[error(
        "K's integrator: 1 + Σw + R(1) = 0 needs R's gain changed by {dc_correction:e} \
         (relative), more than MAX_DC_CORRECTION = 1e-8"
    )]
    Integrator {
        /// The relative change needed.
        dc_correction: f64,
    },
    /// Factoring a part into sections failed.
    #[error("{what}: {source}")]
    Sections {
        /// Which part.
        what: &'static str,
        /// The problem.
        source: SectionsError,
    },
    /// More FIR taps than controller-core holds.
    #[error("Π needs {needed} FIR taps, controller-core holds {max} (MAX_FIR_TAPS)")]
    TooManyTaps {
        /// Taps needed.
        needed: usize,
        /// [`MAX_FIR_TAPS`].
        max: usize,
    },
    /// More sections than controller-core holds.
    #[error("{what} needs {needed} sections, controller-core holds {max} (MAX_SECTIONS)")]
    TooManySections {
        /// Which cascade.
        what: &'static str,
        /// Sections needed.
        needed: usize,
        /// [`MAX_SECTIONS`].
        max: usize,
    },
    /// No Q31 format holds the coefficients with a guard bit and the accumulator bound.
    #[error("no Q31 fractional-bit count holds the exact law's coefficients")]
    NoQ31Format,
    /// The plant has no identity.
    #[error("plant identity: {0}")]
    PlantIdentity(controller_core::identity::IdentityError),
    /// The set failed controller-core's validation.
    #[error("coefficient set rejected: {0}")]
    Set(SetError),
    /// Encoding the blob failed.
    #[error("blob encoding: {0}")]
    Blob(BlobError),
    /// The sampled loop with the true delay is unstable.
    #[error(
        "the sampled loop of the exact law with the true delay has {unstable} closed-loop pole(s) outside the unit circle"
    )]
    Unstable {
        /// Closed-loop poles outside the unit circle.
        unstable: i64,
    },
    /// The balanced reduction of a rational part failed numerically.
    #[error("the balanced reduction of {what} failed (its Gramian equations are singular)")]
    Reduction {
        /// Which part.
        what: &'static str,
    },
    /// A quadrature weight is not finite (the block's exponential overflowed).
    #[error("FIR tap {index} of Π is not finite")]
    NonFiniteTap {
        /// The tap.
        index: usize,
    },
}

/// The exact controller as a discrete law (see the module docs).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ExactLaw {
    /// Sample period, s.
    pub ts: f64,
    /// M(z): M̃ discretised, from x to u.
    pub forward: ZTf,
    /// R(z) = A_d(z)·R_d(z): R_d discretised with the fractional-delay all-pass, behind
    /// `delay_samples`.
    pub delayed_feedback: ZTf,
    /// The whole samples N of the model delay before R(z) (N ≥ 1).
    pub delay_samples: usize,
    /// The all-pass delay d in samples (0 for an integer T/ts, else in [0.5, 1.5)).
    pub allpass_delay: f64,
    /// Π's weights: `taps[i]` multiplies x\[k−i\].
    pub taps: Vec<f64>,
    /// The quadrature rule of the taps.
    pub quadrature: Quadrature,
    /// Π(0) from the block itself (eq. (24) at s = 0), against which Σ taps is checked.
    pub pi_dc: f64,
    /// The reduction of M̃ before discretisation.
    pub forward_reduction: Reduced,
    /// The reduction of R_d before discretisation.
    pub feedback_reduction: Reduced,
    /// The relative change of R's gain that puts K's integrator at z = 1 to rounding
    /// (`D(1) = 0`): what the reduction, the discretisation and the quadrature left of the
    /// continuous `1 + Π(0) + R_d(0) = 0`.
    pub dc_correction: f64,
    /// M(z) as second-order sections, gain folded in, every node but the last of unit ℓ1
    /// gain ([`sections::build`]).
    pub forward_sections: Vec<Section>,
    /// R(z) as sections, likewise.
    pub feedback_sections: Vec<Section>,
}

/// The largest relative change of R's gain accepted to place the integrator: the continuous
/// structure has `1 + Π(0) + R_d(0) = 0` to ~1e-14 and residualisation, Tustin/ZOH and exact
/// quadrature all keep DC gains, so anything above rounding-level is a broken part.
pub const MAX_DC_CORRECTION: f64 = 1e-8;

/// A stable rational part reduced by balanced residualisation.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Reduced {
    /// The reduced part (same DC gain: residualisation matches it exactly).
    #[serde(skip)]
    pub model: Rational,
    /// The Hankel singular values of the part as given, largest first.
    pub hankel: Vec<f64>,
    /// The order kept.
    pub kept: usize,
    /// `2·Σ` of the discarded Hankel singular values: a bound on `‖G − G_r‖∞`.
    pub error_bound: f64,
}

/// States whose Hankel singular value is below this fraction of the largest are not
/// observable-and-controllable in f64 (the Gramians are accurate to about ε times their
/// condition): they are truncated before residualisation, whose Σ^(−1/2) they would blow up.
const NON_MINIMAL_REL: f64 = 1e-15;

/// The Hankel singular values kept, relative to the largest. M̃ and R_d come out of
/// eq. (26)–(27) of order 12 and 14 with exact pole-zero cancellations that rounding leaves
/// as clusters of triple roots (spread ε^(1/3) ≈ 6e-6), where root-finding is off by that
/// much: their Tustin images lost 10 % of R_d's DC gain on fig6-k10. Measured on fig5-k50
/// and fig6-k10: the Hankel singular values fall from ≥ 1.7e-8·σ₁ (the last of the minimal
/// order: 7 for M̃, 8 and 11 for R_d) to ≤ 7e-20·σ₁, so 1e-12 keeps the minimal part whole
/// and the reduction is exact to the bound it reports (≤ 1e-18).
pub const REDUCTION_REL_TOL: f64 = 1e-12;

/// `Σ_k s^(n−1−k)·c·B_k·x` with `B_0 = I`, `B_k = a·B_(k−1) + χ_(n−k)·I` (Faddeev–LeVerrier
/// with the characteristic polynomial `chi` known): `c·adj(sI − a)·x`.
fn adjugate_numerator(a: &DMatrix<f64>, chi: &Poly, c: &DVector<f64>, x: &DVector<f64>) -> Poly {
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

/// A symmetric positive semidefinite `m` as `L·Lᵀ` (eigenvalues clipped at 0).
fn psd_factor(m: &DMatrix<f64>) -> DMatrix<f64> {
    let sym = (m + m.transpose()) * 0.5;
    let e = sym.symmetric_eigen();
    let mut l = e.eigenvectors.clone();
    for (j, &lam) in e.eigenvalues.iter().enumerate() {
        let r = lam.max(0.0).sqrt();
        l.column_mut(j).scale_mut(r);
    }
    l
}

/// Balanced residualisation (singular perturbation of the balanced realisation) of a
/// stable proper rational `g`, keeping the Hankel singular values above `rel_tol·σ₁`:
/// `‖g − g_r‖∞ ≤ 2·Σ σ_discarded` and `g_r(0) = g(0)`.
pub fn balanced_residualisation(
    g: &Rational,
    rel_tol: f64,
    what: &'static str,
) -> Result<Reduced, ExactLawError> {
    let numerical = || ExactLawError::Reduction { what };
    let ss = ContinuousModel::from_rational(g, what).map_err(|_| numerical())?;
    let n = ss.order();
    let (a, b, c, d) = (&ss.a, &ss.b, &ss.c, ss.d);
    let bb = b * b.transpose();
    let cc = c * c.transpose();
    let p = sylvester(a, &a.transpose(), &(-bb)).ok_or_else(numerical)?;
    let q = sylvester(&a.transpose(), a, &(-cc)).ok_or_else(numerical)?;
    let (lp, lq) = (psd_factor(&p), psd_factor(&q));
    let svd = (lq.transpose() * &lp).svd(true, true);
    let (u, vt) = (svd.u.ok_or_else(numerical)?, svd.v_t.ok_or_else(numerical)?);
    // Sorted, largest first.
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&i, &j| svd.singular_values[j].total_cmp(&svd.singular_values[i]));
    let hankel: Vec<f64> = order.iter().map(|&i| svd.singular_values[i]).collect();
    let s1 = hankel.first().copied().unwrap_or(0.0);
    let minimal = hankel.iter().filter(|&&s| s > NON_MINIMAL_REL * s1).count();
    let kept = hankel.iter().filter(|&&s| s > rel_tol * s1).count();
    let error_bound = 2.0 * hankel[kept..].iter().sum::<f64>();
    // The balancing transformation of the numerically minimal part.
    let t = DMatrix::from_fn(n, minimal, |i, j| {
        let k = order[j];
        (&lp * vt.row(k).transpose())[i] / hankel[j].sqrt()
    });
    let ti = DMatrix::from_fn(minimal, n, |i, j| {
        let k = order[i];
        (u.column(k).transpose() * lq.transpose())[j] / hankel[i].sqrt()
    });
    let ab = &ti * a * &t;
    let bb = &ti * b;
    let cb = t.transpose() * c;
    let (r, m) = (kept, minimal - kept);
    let (ar, br, cr, dr) = if m == 0 {
        (ab, bb, cb, d)
    } else {
        let a11 = ab.view((0, 0), (r, r)).into_owned();
        let a12 = ab.view((0, r), (r, m)).into_owned();
        let a21 = ab.view((r, 0), (m, r)).into_owned();
        let a22 = ab.view((r, r), (m, m)).into_owned();
        let lu = a22.lu();
        let x21 = lu.solve(&a21).ok_or_else(numerical)?;
        let b2 = bb.rows(r, m).into_owned();
        let x2 = lu.solve(&b2).ok_or_else(numerical)?;
        let c1 = cb.rows(0, r).into_owned();
        let c2 = cb.rows(r, m).into_owned();
        (
            &a11 - &a12 * &x21,
            bb.rows(0, r).into_owned() - &a12 * &x2,
            c1 - x21.transpose() * &c2,
            d - c2.dot(&x2),
        )
    };
    let chi = Poly::from_roots(ar.complex_eigenvalues().as_slice());
    let num = &adjugate_numerator(&ar, &chi, &cr, &br) + &chi.scale(dr);
    Ok(Reduced {
        model: Rational::new(num, chi),
        hankel,
        kept,
        error_bound,
    })
}

/// `∫₀^Δ e^(Aσ) dσ` from one exponential of the augmented matrix `[[AΔ, IΔ], [0, 0]]`.
fn integrated_exponential(a: &DMatrix<f64>, delta: f64) -> DMatrix<f64> {
    let n = a.nrows();
    let mut m = DMatrix::zeros(2 * n, 2 * n);
    m.view_mut((0, 0), (n, n)).copy_from(&(a * delta));
    m.view_mut((0, n), (n, n))
        .copy_from(&(DMatrix::<f64>::identity(n, n) * delta));
    m.exp().view((0, n), (n, n)).into_owned()
}

/// The block's state `e^(A(t − T))·B` at t in [0, T], from the nearer end of the window
/// (as [`FiniteMemory::impulse`]: the exponential grows over at most T/2).
fn window_state(fm: &FiniteMemory, t: f64) -> DVector<f64> {
    if t <= 0.5 * fm.delay {
        (&fm.a * t).exp() * &fm.b_start
    } else {
        (&fm.a * (t - fm.delay)).exp() * &fm.b
    }
}

/// `∫_{t0}^{t1} h(t) dt` over a part of the window, exactly: `C·∫₀^Δ e^(Aσ)dσ·x(t0)`.
fn window_integral(fm: &FiniteMemory, t0: f64, t1: f64) -> f64 {
    let (t0, t1) = (t0.max(0.0), t1.min(fm.delay));
    if t1 <= t0 {
        return 0.0;
    }
    let g = integrated_exponential(&fm.a, t1 - t0);
    fm.c.dot(&(g * window_state(fm, t0)))
}

/// Π's FIR weights at `ts` by `rule` (`taps[i]` multiplies x\[k−i\]).
pub fn fir_taps(fm: &FiniteMemory, ts: f64, rule: Quadrature) -> Result<Vec<f64>, ExactLawError> {
    if !(ts.is_finite() && ts > 0.0) {
        return Err(ExactLawError::SamplePeriod(ts));
    }
    let t = fm.delay;
    // A whole number of samples within rounding is whole (no sliver of a last tap).
    let raw = t / ts;
    let samples = if (raw - raw.round()).abs() <= DELAY_INTEGER_TOL {
        raw.round()
    } else {
        raw
    };
    // The number of taps, and the window part of sample i as (start, end) in samples.
    let (count, offset) = match rule {
        Quadrature::Centred => ((samples + 0.5).ceil() as usize, -0.5),
        Quadrature::Forward => (samples.ceil() as usize, 0.0),
        Quadrature::Hold => (samples.ceil() as usize + 1, -1.0),
    };
    let bounds = |i: usize| {
        let start = i as f64 + offset;
        (start * ts, (start + 1.0) * ts)
    };
    let taps: Vec<f64> = (0..count)
        .map(|i| {
            let (a, b) = bounds(i);
            window_integral(fm, a, b)
        })
        .collect();
    if let Some(index) = taps.iter().position(|w| !w.is_finite()) {
        return Err(ExactLawError::NonFiniteTap { index });
    }
    Ok(taps)
}

/// The first-order Thiran all-pass of delay `d` samples, `(a + z⁻¹)/(1 + a·z⁻¹)` with
/// `a = (1 − d)/(1 + d)`, as zeros, poles and gain in z: `a·(z + 1/a)/(z + a)`.
pub fn thiran(d: f64) -> ZTf {
    let a = (1.0 - d) / (1.0 + d);
    if a == 0.0 {
        // d = 1: the pure delay z⁻¹.
        return ZTf {
            zeros: vec![],
            poles: vec![Complex64::new(0.0, 0.0)],
            gain: 1.0,
        };
    }
    ZTf {
        zeros: vec![Complex64::new(-1.0 / a, 0.0)],
        poles: vec![Complex64::new(-a, 0.0)],
        gain: a,
    }
}

fn product(a: &ZTf, b: &ZTf) -> ZTf {
    ZTf {
        zeros: a.zeros.iter().chain(&b.zeros).copied().collect(),
        poles: a.poles.iter().chain(&b.poles).copied().collect(),
        gain: a.gain * b.gain,
    }
}

/// A rational part by the design's method at `ts`.
fn discretise_part(
    c: &Rational,
    method: Method,
    prewarp: Option<f64>,
    ts: f64,
    what: &'static str,
) -> Result<ZTf, ExactLawError> {
    let wrap = |source| ExactLawError::Discretise { what, source };
    match method {
        Method::Tustin => discretise::tustin(c, ts, prewarp),
        Method::Zoh => discretise::zoh(c, ts),
        Method::Matched => discretise::matched(c, ts),
    }
    .map_err(wrap)
}

/// `Σ c_i·q^i` by Horner, `q = z⁻¹`.
fn fir_eval(taps: &[f64], q: Complex64) -> Complex64 {
    taps.iter()
        .rev()
        .fold(Complex64::new(0.0, 0.0), |acc, &w| acc * q + w)
}

/// `z^(−n)` at `z = ρ·e^(jθ)` from the polar form (exact in phase for any n).
fn shift(rho: f64, theta: f64, n: usize) -> Complex64 {
    Complex64::from_polar(rho.powi(-(n as i32)), -(n as f64) * theta)
}

impl ExactLaw {
    /// Discretise `k` at `ts` with `method` (and Tustin's `prewarp`) and Π by `rule`.
    pub fn new(
        k: &ExactController,
        ts: f64,
        method: Method,
        prewarp: Option<f64>,
        rule: Quadrature,
    ) -> Result<ExactLaw, ExactLawError> {
        if !(ts.is_finite() && ts > 0.0) {
            return Err(ExactLawError::SamplePeriod(ts));
        }
        let samples = k.delay / ts;
        let nearest = samples.round();
        let (delay_samples, allpass_delay) = if (samples - nearest).abs() <= DELAY_INTEGER_TOL {
            (nearest as usize, 0.0)
        } else {
            let n = (samples - 0.5).floor().max(0.0);
            (n as usize, samples - n)
        };
        if delay_samples < 1 {
            return Err(ExactLawError::DelayTooShort {
                delay: k.delay,
                ts,
                samples,
            });
        }
        const FORWARD: &str = "M̃ (forward part)";
        const FEEDBACK: &str = "R_d (delayed feedback)";
        let forward_reduction = balanced_residualisation(&k.forward, REDUCTION_REL_TOL, FORWARD)?;
        let feedback_reduction =
            balanced_residualisation(&k.delayed_feedback, REDUCTION_REL_TOL, FEEDBACK)?;
        let mut forward = discretise_part(&forward_reduction.model, method, prewarp, ts, FORWARD)?;
        // M's DC gain is M̃(0) from M̃'s own coefficients (the reduction's rounding, ~1e-6
        // relative, is taken out where it matters most: the integral action's gain).
        let m0 = k.forward.eval_c(Complex64::new(0.0, 0.0)).re;
        forward.gain *= m0 / forward.dc_gain().re;
        let rd = discretise_part(&feedback_reduction.model, method, prewarp, ts, FEEDBACK)?;
        let mut delayed_feedback = if allpass_delay == 0.0 {
            rd
        } else {
            product(&thiran(allpass_delay), &rd)
        };
        let taps = fir_taps(&k.finite_memory, ts, rule)?;
        let one_w0 = 1.0 + taps.first().copied().unwrap_or(0.0);
        if !(one_w0.is_finite() && one_w0 != 0.0) {
            return Err(ExactLawError::SingularLoop(one_w0));
        }
        // K's integrator: D(1) = 1 + Σw + R(1) = 0, to rounding, by R's gain.
        let want = -(1.0 + taps.iter().sum::<f64>());
        let dc_correction = want / delayed_feedback.dc_gain().re - 1.0;
        if dc_correction.is_nan() || dc_correction.abs() > MAX_DC_CORRECTION {
            return Err(ExactLawError::Integrator { dc_correction });
        }
        delayed_feedback.gain *= 1.0 + dc_correction;
        let sos = |tf: &ZTf, what| {
            sections::build(tf, 1.0).map_err(|source| ExactLawError::Sections { what, source })
        };
        let forward_sections = sos(&forward, FORWARD)?.sections;
        let feedback_sections = sos(&delayed_feedback, FEEDBACK)?.sections;
        Ok(ExactLaw {
            ts,
            forward,
            delayed_feedback,
            delay_samples,
            allpass_delay,
            taps,
            quadrature: rule,
            pi_dc: k.finite_memory.eval(Complex64::new(0.0, 0.0)).re,
            forward_reduction,
            feedback_reduction,
            dc_correction,
            forward_sections,
            feedback_sections,
        })
    }

    /// [`ExactLaw::new`] at a design's `[discrete]` settings, Π by the centred rule.
    pub fn of_design(k: &ExactController, design: &Design) -> Result<ExactLaw, ExactLawError> {
        let d = &design.deploy.discrete;
        ExactLaw::new(k, d.ts, d.method, d.prewarp, Quadrature::Centred)
    }

    /// `D(z) = 1 + Σ w_i z^(−i) + z^(−N)·R(z)` at `z = ρ·e^(jθ)`: its zeros are K's poles.
    pub fn loop_denominator(&self, rho: f64, theta: f64) -> Complex64 {
        let z = Complex64::from_polar(rho, theta);
        1.0 + fir_eval(&self.taps, 1.0 / z)
            + shift(rho, theta, self.delay_samples) * self.delayed_feedback.eval(z)
    }

    /// The whole law from e to u, `K(z) = M(z)/D(z)`, at `z = ρ·e^(jθ)`.
    pub fn controller_polar(&self, rho: f64, theta: f64) -> Complex64 {
        let z = Complex64::from_polar(rho, theta);
        self.forward.eval(z) / self.loop_denominator(rho, theta)
    }

    /// K(e^(jω·ts)), ω in rad/s.
    pub fn controller_at(&self, omega: f64) -> Complex64 {
        self.controller_polar(1.0, omega * self.ts)
    }

    /// The longest memory of the law, samples: FIR taps or model delay plus R's order.
    pub fn memory(&self) -> usize {
        self.taps
            .len()
            .max(self.delay_samples + self.delayed_feedback.order())
    }

    /// The law's response u to an error sequence e, from rest ([`HostStepper`]).
    pub fn simulate(&self, e: &[f64]) -> Vec<f64> {
        let mut st = HostStepper::new(self);
        e.iter().map(|&e| st.step(e)).collect()
    }
}

/// The law stepped in f64 on its section cascades by hinf's own DF1 ([`sections::run_f64`],
/// textbook form, not controller-core's increment form): the host reference for the runtime.
#[derive(Clone, Debug)]
pub struct HostStepper {
    taps: Vec<f64>,
    n: usize,
    forward: Vec<Section>,
    feedback: Vec<Section>,
    fstate: Vec<[f64; 4]>,
    rstate: Vec<[f64; 4]>,
    nodes: Vec<f64>,
    /// x[k−1], x[k−2], … (newest first), as long as the longest memory.
    x: std::collections::VecDeque<f64>,
}

impl HostStepper {
    /// x\[k\] of the last step.
    pub fn last_x(&self) -> f64 {
        self.x[0]
    }
}

impl HostStepper {
    /// The law at rest.
    pub fn new(law: &ExactLaw) -> HostStepper {
        let len = law.taps.len().max(law.delay_samples) + 1;
        HostStepper {
            taps: law.taps.clone(),
            n: law.delay_samples,
            forward: law.forward_sections.clone(),
            feedback: law.feedback_sections.clone(),
            fstate: vec![[0.0; 4]; law.forward_sections.len()],
            rstate: vec![[0.0; 4]; law.feedback_sections.len()],
            nodes: vec![0.0; MAX_NODES],
            x: std::iter::repeat_n(0.0, len).collect(),
        }
    }

    /// u\[k\] from e\[k\].
    pub fn step(&mut self, e: f64) -> f64 {
        // ρ[k] = (R·x)[k − N]: x[k − N] is known (N ≥ 1).
        let xd = self.x[self.n - 1];
        let nr = self.feedback.len();
        sections::run_f64(&self.feedback, &mut self.rstate, xd, &mut self.nodes[..nr]);
        let r = self.nodes[nr - 1];
        let mut acc = e - r;
        for (i, w) in self.taps.iter().enumerate().skip(1) {
            acc -= w * self.x[i - 1];
        }
        let x = acc / (1.0 + self.taps.first().copied().unwrap_or(0.0));
        self.x.push_front(x);
        self.x.pop_back();
        let nf = self.forward.len();
        sections::run_f64(&self.forward, &mut self.fstate, x, &mut self.nodes[..nf]);
        self.nodes[nf - 1]
    }
}

/// Node buffer of [`HostStepper`]: more than any cascade's sections.
const MAX_NODES: usize = 64;

/// The outcome of the discrete Nyquist test of an exact law with a sampled plant.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct ExactLoopCheck {
    /// Zeros of the closed loop's return difference
    /// `F(z) = 1 + Π(z) + z^(−N)·R(z) + P(z)·M(z)` outside the contour: closed-loop poles
    /// outside the unit circle (every part of F is stable, so F is analytic there).
    pub closed_loop_unstable: i64,
    /// Zeros of `D(z) = 1 + Π(z) + z^(−N)·R(z)` outside the contour: the law's own unstable
    /// poles (K's integrator lies at z = 1, inside the contour of radius 1 + 1e-9).
    pub controller_unstable: i64,
    /// min over the unit circle of |1 + P·K| (= 1/‖S‖∞).
    pub modulus_margin: f64,
    /// Contour points evaluated (both counts).
    pub points: usize,
}

impl ExactLoopCheck {
    /// No closed-loop pole outside the unit circle.
    pub fn stable(&self) -> bool {
        self.closed_loop_unstable == 0
    }
}

/// Zeros outside `|z| = ρ` of an `f` analytic there (and at ∞, where it is finite and
/// non-zero), by the argument principle on the exterior: `−Δarg f / 2π` over the circle
/// counter-clockwise, `−Δarg/π` over θ in [0, π] by conjugate symmetry. Bisects wherever the
/// argument turns by more than [`MAX_ARG_STEP`].
fn zeros_outside(
    f: impl Fn(f64) -> Complex64,
    memory: usize,
    min: &mut f64,
    modulus: impl Fn(f64, Complex64) -> f64,
) -> Result<(i64, usize), ExactLawError> {
    let n0 = MIN_CONTOUR_POINTS.max(POINTS_PER_SAMPLE * (memory + 1));
    let pi = std::f64::consts::PI;
    let mut total = 0.0;
    let mut points = 1;
    let mut prev_theta = 0.0;
    let mut prev = f(0.0);
    *min = min.min(modulus(0.0, prev));
    for i in 1..=n0 {
        let theta = pi * i as f64 / n0 as f64;
        let v = f(theta);
        points += 1;
        *min = min.min(modulus(theta, v));
        let mut stack = vec![(prev_theta, prev, theta, v, 0u32)];
        while let Some((t0, v0, t1, v1, depth)) = stack.pop() {
            let step = (v1 / v0).arg();
            if !step.is_finite() || v0.norm() == 0.0 || v1.norm() == 0.0 {
                return Err(ExactLawError::Marginal { theta: t1 });
            }
            if step.abs() <= MAX_ARG_STEP {
                total += step;
                continue;
            }
            if depth >= MAX_BISECTIONS {
                return Err(ExactLawError::Marginal { theta: t0 });
            }
            let tm = 0.5 * (t0 + t1);
            let vm = f(tm);
            points += 1;
            *min = min.min(modulus(tm, vm));
            stack.push((tm, vm, t1, v1, depth + 1));
            stack.push((t0, v0, tm, vm, depth + 1));
        }
        prev_theta = theta;
        prev = v;
    }
    Ok((-(total / pi).round() as i64, points))
}

/// The discrete Nyquist test of `law` with the sampled plant `plant` (the ZOH-exact
/// `B/A·e^(−s·T1)` with the true delay T1, [`discretise::plant_term`]): the zeros of the
/// return differences F and D outside `|z| = 1 + 1e-9` ([`NYQUIST_RADIUS`]).
pub fn nyquist(law: &ExactLaw, plant: &Lagged) -> Result<ExactLoopCheck, ExactLawError> {
    let rho = NYQUIST_RADIUS;
    let memory = law.memory() + plant.lag + plant.tf.order();
    let mut margin = f64::INFINITY;
    let f = |theta: f64| {
        let z = Complex64::from_polar(rho, theta);
        law.loop_denominator(rho, theta) + plant.eval_polar(rho, theta) * law.forward.eval(z)
    };
    // |1 + P·K| = |F|/|D| on the contour.
    let (closed, p1) = zeros_outside(f, memory, &mut margin, |theta, v| {
        v.norm() / law.loop_denominator(rho, theta).norm()
    })?;
    let mut unused = f64::INFINITY;
    let (controller, p2) = zeros_outside(
        |theta| law.loop_denominator(rho, theta),
        law.memory(),
        &mut unused,
        |_, v| v.norm(),
    )?;
    Ok(ExactLoopCheck {
        closed_loop_unstable: closed,
        controller_unstable: controller,
        modulus_margin: margin,
        points: p1 + p2,
    })
}

/// The discrete Nyquist test of `law` with a design's plant sampled at the law's ts with the
/// true delay `t1`.
pub fn nyquist_with_delay(
    law: &ExactLaw,
    design: &Design,
    t1: f64,
) -> Result<ExactLoopCheck, ExactLawError> {
    let mut d = design.clone();
    d.deploy.discrete.ts = law.ts;
    let plant = discretise::plant_term(&d, t1).map_err(|source| ExactLawError::Discretise {
        what: "the sampled plant",
        source,
    })?;
    nyquist(law, &plant)
}

/// A supremum of the cost functional and where it is.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Cost {
    /// sup_ω sqrt(X(ω)).
    pub value: f64,
    /// Where, rad/s.
    pub omega: f64,
}

/// `sqrt(|Wq·S|² + |Wr·K·S|²)·|C/A|` at ω for a controller response `k` on the real plant
/// `B/A·e^(−jωT1)` (the functional of the synthesis, README "True cost against λ").
pub fn functional(problem: &Problem, k: Complex64, omega: f64, t1: f64) -> f64 {
    let w = &problem.weights;
    let s = Complex64::new(0.0, omega);
    let c = problem
        .noise
        .clone()
        .unwrap_or_else(|| problem.plant.den.clone());
    let noise = Rational::new(c, problem.plant.den.clone()).eval_c(s).norm();
    let wq = Rational::new(w.s_num.clone(), w.s_den.clone()).eval_c(s);
    let wr = Rational::new(w.m_num.clone(), w.m_den.clone()).eval_c(s);
    let g = Rational::new(problem.plant.num.clone(), problem.plant.den.clone()).eval_c(s);
    let sens = 1.0 / (1.0 + g * (-s * t1).exp() * k);
    ((wq * sens).norm_sqr() + (wr * k * sens).norm_sqr()).sqrt() * noise
}

/// The ZOH's frequency response relative to the sampler's 1/ts: `(1 − e^(−jω·ts))/(jω·ts)`.
pub fn zoh_factor(omega: f64, ts: f64) -> Complex64 {
    let x = Complex64::new(0.0, omega * ts);
    if x.im == 0.0 {
        return Complex64::new(1.0, 0.0);
    }
    (1.0 - (-x).exp()) / x
}

/// The log-spaced cost grid up to just below π/ts.
pub fn cost_grid(ts: f64) -> Vec<f64> {
    let top = std::f64::consts::PI / ts * (1.0 - NYQUIST_MARGIN);
    let (l0, l1) = (COST_OMEGA_MIN.ln(), top.ln());
    (0..COST_POINTS)
        .map(|i| (l0 + (l1 - l0) * i as f64 / (COST_POINTS - 1) as f64).exp())
        .collect()
}

fn sup(points: impl Iterator<Item = (f64, f64)>) -> Cost {
    points.fold(
        Cost {
            value: f64::NEG_INFINITY,
            omega: f64::NAN,
        },
        |m, (w, v)| {
            if v > m.value {
                Cost { value: v, omega: w }
            } else {
                m
            }
        },
    )
}

/// The discrete law's achieved cost: the functional with the controller
/// `K_eff(jω) = K(e^(jω·ts))·(1 − e^(−jω·ts))/(jω·ts)` (the law between a sampler and a ZOH,
/// its fundamental component: aliasing neglected) against the continuous plant with the true
/// delay T1, sup over the grid ω < π/ts ([`cost_grid`]).
pub fn discrete_cost(law: &ExactLaw, problem: &Problem, t1: f64) -> Cost {
    sup(cost_grid(law.ts).into_iter().map(|w| {
        let k = law.controller_at(w) * zoh_factor(w, law.ts);
        (w, functional(problem, k, w, t1))
    }))
}

/// The continuous exact controller's true cost on the same grid (γ_exact to ~1e-6: the
/// optimum is equalising).
pub fn continuous_cost(k: &ExactController, problem: &Problem, ts: f64) -> Cost {
    let t1 = problem.plant.delay;
    sup(cost_grid(ts)
        .into_iter()
        .map(|w| (w, functional(problem, k.response(w), w, t1))))
}

/// The deployed set of an exact law: what a design file with `scenario = "exact"` becomes.
#[derive(Clone, Debug)]
pub struct ExactGenerated {
    /// The coefficient set (format version 3, `exact` present).
    pub set: CoefficientSet,
    /// Its blob.
    pub blob: Vec<u8>,
    /// Rust source: const items building the same set, and the blob.
    pub rust_source: String,
    /// The discrete law the set holds.
    pub law: ExactLaw,
    /// The discrete Nyquist test with the design's true delay.
    pub check: ExactLoopCheck,
    /// The same test of the law the Q31 tables realise (their integers read back).
    pub check_q31: ExactLoopCheck,
    /// The achieved cost of the discrete law.
    pub cost: Cost,
}

/// x's full scale over the largest expected |r|: the ℓ1 norm of the sampled closed loop
/// from r to x, times [`FULL_SCALE_HEADROOM`] (disturbances of the plant input of the size
/// of the actuator range then fit the headroom).
fn x_full_scale(law: &ExactLaw, plant: &Lagged, input_full_scale: f64) -> f64 {
    /// The ℓ1 sum stops when a window of this many samples adds less than 1e-12 of it …
    const WINDOW: usize = 4096;
    /// … or after this many samples.
    const MAX_SAMPLES: usize = 2_000_000;
    let (b, a) = plant.tf.difference_equation();
    let mut k = HostStepper::new(law);
    let len = plant.lag + b.len() + 1;
    let (mut u, mut y) = (
        std::collections::VecDeque::from(vec![0.0; len]),
        std::collections::VecDeque::from(vec![0.0; a.len()]),
    );
    let (mut sum, mut window) = (0.0, 0.0);
    for t in 0..MAX_SAMPLES {
        // y[t] = Σ b_i u[t − lag − i] − Σ a_i y[t − i]; u, y newest first.
        let mut yt = 0.0;
        for (i, bi) in b.iter().enumerate() {
            yt += bi * u[plant.lag + i - 1];
        }
        for (i, ai) in a.iter().enumerate().skip(1) {
            yt -= ai * y[i - 1];
        }
        y.push_front(yt);
        y.pop_back();
        let r = if t == 0 { 1.0 } else { 0.0 };
        u.push_front(k.step(r - yt));
        u.pop_back();
        sum += k.last_x().abs();
        window += k.last_x().abs();
        if (t + 1) % WINDOW == 0 {
            if window <= 1e-12 * sum {
                break;
            }
            window = 0.0;
        }
    }
    FULL_SCALE_HEADROOM * input_full_scale * sum
}

fn heap_sections(
    v: &[Section],
    what: &'static str,
) -> Result<heapless::Vec<Section, MAX_SECTIONS>, ExactLawError> {
    heapless::Vec::from_slice(v).map_err(|_| ExactLawError::TooManySections {
        what,
        needed: v.len(),
        max: MAX_SECTIONS,
    })
}

fn heap_q31(
    v: &[SectionQ31],
    what: &'static str,
) -> Result<heapless::Vec<SectionQ31, MAX_SECTIONS>, ExactLawError> {
    heapless::Vec::from_slice(v).map_err(|_| ExactLawError::TooManySections {
        what,
        needed: v.len(),
        max: MAX_SECTIONS,
    })
}

/// The largest fractional bits f with every value below 2^(30 − f) (a guard bit) and
/// `Σ|round(v·2^f)| + 2^f < 2^32` (the accumulator bound of [`ExactQ31`]).
fn tap_frac_bits(values: &[f64]) -> Option<u8> {
    let max = values.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    Q31_FRAC_BITS_RANGE.rev().find(|&f| {
        let scale = f64::from(f).exp2();
        let sum: f64 = values
            .iter()
            .map(|v| (v * scale).round().abs())
            .sum::<f64>()
            + scale;
        max * scale <= (1u64 << 30) as f64 && sum < Q31_COEFF_ABS_SUM_LIMIT as f64
    })
}

/// The Q31 tables of a law (see [`ExactQ31`]): full scales, sections scaled to unit ℓ1
/// nodes, taps with their own fractional bits.
fn q31_tables(design: &Design, law: &ExactLaw, plant: &Lagged) -> Result<Q31Tables, ExactLawError> {
    let (lo, hi) = (design.deploy.runtime.u_min, design.deploy.runtime.u_max);
    let u_abs = lo.abs().max(hi.abs());
    let output = FULL_SCALE_HEADROOM * u_abs;
    // y in steady state spans the plant's DC gain times the actuator range; r the same.
    let input = FULL_SCALE_HEADROOM * u_abs * plant.tf.dc_gain().norm().max(f64::MIN_POSITIVE);
    let x_fs = x_full_scale(law, plant, input);
    let g = 1.0 / (1.0 + law.taps[0]);
    let sos = |tf: &ZTf, gain: f64, what| {
        sections::build(tf, gain).map_err(|source| ExactLawError::Sections { what, source })
    };
    let m = sos(&law.forward, x_fs / output, "M (Q31)")?;
    let r = sos(&law.delayed_feedback, g, "R (Q31)")?;
    let f = quantise::choose_frac_bits(&[&m.sections, &r.sections])
        .map_err(|_| ExactLawError::NoQ31Format)?;
    let e_gain = g * input / x_fs;
    let scaled: Vec<f64> = law.taps[1..].iter().map(|w| g * w).collect();
    let all: Vec<f64> = scaled.iter().copied().chain([e_gain]).collect();
    let ft = tap_frac_bits(&all).ok_or(ExactLawError::NoQ31Format)?;
    let scale = f64::from(ft).exp2();
    let q = |v: f64| (v * scale).round() as i32;
    let mut taps: heapless::Vec<i32, MAX_FIR_TAPS> =
        heapless::Vec::from_iter(scaled.iter().map(|&v| q(v)));
    let rs: Vec<SectionQ31> = r
        .sections
        .iter()
        .map(|s| quantise::round_section(s, f))
        .collect();
    // K's integrator in integers: at DC, x·(2^ft·(1 + R_q(1)) + Σ taps) = e_gain·e, so the
    // largest tap takes the rounded imbalance: what is left is below half an LSB of a tap
    // (R_q(1) from the rounded sections; their poles within 0.005 of z = 1 make the DC gain
    // of each 1/(2^f + a1 + a2) sensitive to one LSB by ~1e-4 relative).
    let one = f64::from(1u32 << f);
    let r_dc: f64 = rs
        .iter()
        .map(|s| f64::from(s.b0 + s.b1 + s.b2) / (one + f64::from(s.a1) + f64::from(s.a2)))
        .product();
    let imbalance = scale * (1.0 + r_dc) + taps.iter().map(|&t| f64::from(t)).sum::<f64>();
    if let Some(big) = taps.iter_mut().max_by_key(|t| t.unsigned_abs()) {
        *big = big.saturating_sub(imbalance.round() as i32);
    }
    let ms: Vec<SectionQ31> = m
        .sections
        .iter()
        .map(|s| quantise::round_section(s, f))
        .collect();
    Ok(Q31Tables {
        coeff_frac_bits: f,
        input_full_scale: input,
        output_full_scale: output,
        controller: heap_q31(&ms, "M (Q31)")?,
        model: heapless::Vec::new(),
        delayed_model: None,
        exact: Some(ExactQ31 {
            tap_frac_bits: ft,
            x_full_scale: x_fs,
            e_gain: q(e_gain),
            taps,
            delayed_feedback: heap_q31(&rs, "R (Q31)")?,
        }),
    })
}

/// The law the Q31 tables of `set` realise, read back from their integers into the form
/// of [`ExactLaw`] (with `G = e_gain·2^(−f_t)·x_fs/input` the realised 1/(1 + w_0): `w_0 =
/// 1/G − 1`, `w_i = taps_i·2^(−f_t)/G`, `R = (g·R)_q/G`, `M = M_q·output/x_fs`); `None`
/// without exact Q31 tables.
pub fn quantised_law(set: &CoefficientSet, law: &ExactLaw) -> Option<ExactLaw> {
    let q = set.q31.as_ref()?;
    let xq = q.exact.as_ref()?;
    let f = f64::from(q.coeff_frac_bits).exp2();
    let ft = f64::from(xq.tap_frac_bits).exp2();
    let float = |v: &[SectionQ31]| -> Vec<Section> {
        v.iter()
            .map(|s| {
                Section::new(
                    f64::from(s.b0) / f,
                    f64::from(s.b1) / f,
                    f64::from(s.b2) / f,
                    f64::from(s.a1) / f,
                    f64::from(s.a2) / f,
                )
            })
            .collect()
    };
    let g = f64::from(xq.e_gain) / ft * xq.x_full_scale / q.input_full_scale;
    let mut taps = vec![1.0 / g - 1.0];
    taps.extend(xq.taps.iter().map(|&t| f64::from(t) / ft / g));
    let mut out = law.clone();
    out.forward = sections::to_ztf(&float(&q.controller), q.output_full_scale / xq.x_full_scale);
    out.delayed_feedback = sections::to_ztf(&float(&xq.delayed_feedback), 1.0 / g);
    out.taps = taps;
    Some(out)
}

/// The coefficient set of an exact law for a design (its format, limits, plant identity;
/// the design's scenario is not read): M's sections as the `controller`, Π's taps, R and N
/// as `exact`, and Q31 tables.
pub fn coefficient_set(design: &Design, law: &ExactLaw) -> Result<CoefficientSet, ExactLawError> {
    if law.taps.len() > MAX_FIR_TAPS {
        return Err(ExactLawError::TooManyTaps {
            needed: law.taps.len(),
            max: MAX_FIR_TAPS,
        });
    }
    let mut d = design.clone();
    d.deploy.discrete.ts = law.ts;
    let plant = discretise::plant_term(&d, d.problem.plant.delay).map_err(|source| {
        ExactLawError::Discretise {
            what: "the sampled plant",
            source,
        }
    })?;
    let set = CoefficientSet {
        version: FORMAT_VERSION,
        design_hash: super::design_hash(design),
        plant_identity: design
            .problem
            .plant
            .identity(law.ts)
            .map_err(ExactLawError::PlantIdentity)?,
        ts: law.ts,
        format: design.deploy.runtime.format,
        controller: Cascade {
            gain: 1.0,
            sections: heap_sections(&law.forward_sections, "M")?,
        },
        smith: None,
        u_min: design.deploy.runtime.u_min,
        u_max: design.deploy.runtime.u_max,
        q31: Some(q31_tables(design, law, &plant)?),
        exact: Some(ExactModel {
            taps: heapless::Vec::from_slice(&law.taps).map_err(|_| ExactLawError::TooManyTaps {
                needed: law.taps.len(),
                max: MAX_FIR_TAPS,
            })?,
            delayed_feedback: Cascade {
                gain: 1.0,
                sections: heap_sections(&law.feedback_sections, "R")?,
            },
            delay_samples: law.delay_samples as u32,
        }),
    };
    set.validate().map_err(ExactLawError::Set)?;
    Ok(set)
}

/// Everything for a design's exact controller: the law at the design's ts, its Nyquist
/// test with the true delay (an unstable loop is an error), its cost, the set, the blob and
/// Rust source.
pub fn generate(design: &Design, k: &ExactController) -> Result<ExactGenerated, ExactLawError> {
    let law = ExactLaw::of_design(k, design)?;
    let check = nyquist_with_delay(&law, design, design.problem.plant.delay)?;
    if !check.stable() {
        return Err(ExactLawError::Unstable {
            unstable: check.closed_loop_unstable,
        });
    }
    let cost = discrete_cost(&law, &design.problem, design.problem.plant.delay);
    let set = coefficient_set(design, &law)?;
    let mut buf = vec![0u8; controller_core::blob::MAX_BLOB_LEN];
    let blob = set.to_blob(&mut buf).map_err(ExactLawError::Blob)?.to_vec();
    let rust_source = super::emit_rust::set_source(&design.name, &set, &blob);
    let mut d = design.clone();
    d.deploy.discrete.ts = law.ts;
    let plant = discretise::plant_term(&d, d.problem.plant.delay).map_err(|source| {
        ExactLawError::Discretise {
            what: "the sampled plant",
            source,
        }
    })?;
    let check_q31 = match quantised_law(&set, &law) {
        Some(q) => nyquist(&q, &plant)?,
        None => return Err(ExactLawError::NoQ31Format),
    };
    if !check_q31.stable() {
        return Err(ExactLawError::Unstable {
            unstable: check_q31.closed_loop_unstable,
        });
    }
    Ok(ExactGenerated {
        set,
        blob,
        rust_source,
        law,
        check,
        check_q31,
        cost,
    })
}
