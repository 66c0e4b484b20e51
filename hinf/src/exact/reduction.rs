//! The reduction of the delayed mixed-sensitivity problem to a weighted
//! Nehari problem with a delay (docs/exact-dead-time.md, §1–§2): the data
//! polynomials, the spectral factor Dc, the control-independent bound λ_lo,
//! and the rational parts `L` and `N_γ` of the Hankel symbols.

use num_complex::Complex64;

use super::ExactError;
use super::realization::{Split, split};
use crate::design::Problem;
use crate::model::poly::Poly;
use crate::synthesis::plant_checks;
use crate::synthesis::spectral::{
    SpectralError, abs2_in_x, spectral_factor_roots, spectral_factor_x_warm, sup_ratio_in_x,
};

/// A root with `Re s ≥ −STABILITY_TOL·max(1, |s|)` is not strictly stable
/// (the root finder puts the roots of `s` or `s² + 1` within ~1e-15 of the
/// axis; the synthesis' plant checks use the same margin).
pub const STABILITY_TOL: f64 = plant_checks::AXIS_TOL;

/// A root of Aq closer than this (relative to max(1, |r|)) to a root of B
/// makes the interpolation condition of eq. (6) impossible (the synthesis'
/// common-root tolerance).
pub const COMMON_ROOT_TOL: f64 = crate::synthesis::COMMON_ROOT_TOL;

/// The problem in the frequency scale s̃ = s/σ: every polynomial `p(σ·s̃)`,
/// the delay σ·T.
#[derive(Clone, Debug)]
pub struct Reduction {
    /// σ, rad/s: the geometric mean of |roots of Dc|.
    pub sigma: f64,
    /// σ·T: the delay in the scaled frequency.
    pub delay: f64,
    /// Dc, the stable spectral factor of A2·A2* + B2·B2* (eq. (3)).
    pub dc: Poly,
    /// C2 = C·Bq·Br.
    pub c2: Poly,
    /// λ_lo = ‖C2/Dc‖∞ (eq. (5)): the cost no controller goes below.
    pub lambda_lo: f64,
    /// Numerator of L (eq. (8)): Bq·C·B2* (C and A cancelled when C = A).
    pub l_num: Poly,
    /// Stable denominator of L: A·Aq (Aq when C = A).
    pub l_den: Poly,
    /// Φ = C·Dc/(Aq·Ar·A²) of eq. (2), numerator (C/A cancelled when C = A).
    pub phi_num: Poly,
    /// Φ's denominator.
    pub phi_den: Poly,
    /// G0 = B/A in the scaled frequency: numerator.
    pub g0_num: Poly,
    /// G0's denominator.
    pub g0_den: Poly,
    /// Every stable X of eq. (7) gives a proper Youla parameter Q (so a
    /// proper controller): `deg(Ar·A²·Aq) ≤ deg(C·Dc)`, true when Wr is
    /// biproper or improper.
    pub proper_parameter: bool,
    /// `|Dc(jω)|²` in x = ω² minus γ⁻² times that of C2 gives Aσ (eq. (9)):
    /// these two, in x = s².
    dc2_x: Poly,
    c22_x: Poly,
}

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

fn not_strictly_stable(r: &Complex64) -> bool {
    r.re >= -STABILITY_TOL * r.norm().max(1.0)
}

fn proper(what: &'static str, num: &Poly, den: &Poly) -> Result<(), ExactError> {
    if !num.is_zero() && num.degree() > den.degree() {
        Err(ExactError::NotProper {
            what,
            num_degree: num.degree(),
            den_degree: den.degree(),
        })
    } else {
        Ok(())
    }
}

impl Reduction {
    /// Check the assumptions of the reduction and form its data. A zero
    /// `m_num` (Wr = 0) is the one-block problem.
    pub fn new(problem: &Problem) -> Result<Reduction, ExactError> {
        // Wr = 0 (no M weight, the one-block problem) is outside the design
        // schema but inside the theory: validate everything else.
        let mut checked = problem.clone();
        if checked.weights.m_num.is_zero() {
            checked.weights.m_num = Poly::one();
            checked.weights.m_shorthand = None;
        }
        checked.validate()?;
        let (b, a) = (&problem.plant.num, &problem.plant.den);
        let c = plant_checks::user_noise(problem);
        let w = &problem.weights;
        let (bq, aq, br, ar) = (&w.s_num, &w.s_den, &w.m_num, &w.m_den);
        proper("G0 = B/A", b, a)?;
        proper("the noise model C/A", &c, a)?;
        proper("Wq = s_num/s_den", bq, aq)?;
        if let Some(&root) = a.roots().iter().find(|r| not_strictly_stable(r)) {
            return Err(ExactError::PlantNotStable { root });
        }
        if let Some(&root) = c.roots().iter().find(|r| not_strictly_stable(r)) {
            return Err(ExactError::NoiseNotStable { root });
        }
        for (which, p) in [("s_den (Aq)", aq), ("m_den (Ar)", ar)] {
            if let Some(&root) = p
                .roots()
                .iter()
                .find(|r| r.re > STABILITY_TOL * r.norm().max(1.0))
            {
                return Err(ExactError::UnstableWeight { which, root });
            }
        }
        let b_roots = b.roots();
        for r in aq.roots() {
            if let Some(&root) = b_roots
                .iter()
                .find(|z| (**z - r).norm() <= COMMON_ROOT_TOL * r.norm().max(1.0))
            {
                return Err(ExactError::WeightPoleAtPlantZero { root });
            }
        }
        let a2 = &(a * br) * aq;
        let b2 = &(b * ar) * bq;
        let e = &(&a2 * &a2.adjoint()) + &(&b2 * &b2.adjoint());
        let (dc, dc_roots) = spectral_factor_roots(&e).map_err(|source| ExactError::Spectral {
            which: "Dc (A2·A2* + B2·B2*)",
            source,
        })?;
        // Eq. (7): every stable X gives a proper Q when this holds.
        let proper_parameter = (&(&(ar * a) * a) * aq).degree() <= (&c * &dc).degree();
        let cancel = c == *a;
        let (l_num, l_den) = if cancel {
            (bq * &b2.adjoint(), aq.clone())
        } else {
            (&(bq * &c) * &b2.adjoint(), a * aq)
        };
        if !l_num.is_zero() && l_num.degree() >= l_den.degree() + dc.degree() {
            return Err(ExactError::NotStrictlyProper {
                num_degree: l_num.degree(),
                den_degree: l_den.degree() + dc.degree(),
            });
        }
        let n = dc.degree().max(1) as f64;
        let sigma = if dc_roots.is_empty() {
            1.0
        } else {
            (dc_roots.iter().map(|r| r.norm().ln()).sum::<f64>() / n).exp()
        };
        let sigma = if sigma.is_finite() && sigma > 0.0 {
            sigma
        } else {
            1.0
        };
        let sc = |p: &Poly| scale_s(p, sigma);
        let (phi_num, phi_den) = if cancel {
            (dc.clone(), &(aq * ar) * a)
        } else {
            (&c * &dc, &(&(aq * ar) * a) * a)
        };
        let (phi_num, phi_den, g0_num, g0_den) = (sc(&phi_num), sc(&phi_den), sc(b), sc(a));
        let (dc, c2, l_num, l_den) = (sc(&dc), sc(&(&(&c * bq) * br)), sc(&l_num), sc(&l_den));
        let lambda_lo = if c2.is_zero() {
            0.0
        } else {
            sup_ratio_in_x(&abs2_in_x(&c2), &abs2_in_x(&dc))
                .value
                .sqrt()
        };
        Ok(Reduction {
            sigma,
            delay: problem.plant.delay * sigma,
            dc2_x: (&dc * &dc.adjoint()).even_in_x(),
            c22_x: (&c2 * &c2.adjoint()).even_in_x(),
            dc,
            c2,
            lambda_lo,
            phi_num,
            phi_den,
            g0_num,
            g0_den,
            proper_parameter,
            l_num,
            l_den,
        })
    }

    /// The split realisation of L = l_num/(l_den·Dc*) (eq. (8)), whose
    /// delayed Hankel operator bounds every γ's (eq. (19)).
    pub fn l_split(&self) -> Result<Split, ExactError> {
        split(&self.l_num, &self.l_den, &self.dc.adjoint()).ok_or(ExactError::Numerical {
            what: "the partial fractions of L",
        })
    }

    /// Aσ at γ > λ_lo (eq. (9)): the stable spectral factor of
    /// `Dc·Dc* − γ⁻²·C2·C2*`, warm-started from `guess` (its roots in x at a
    /// nearby γ), with those roots.
    pub fn a_sigma(
        &self,
        gamma: f64,
        guess: Option<&[Complex64]>,
    ) -> Result<(Poly, Vec<Complex64>), SpectralError> {
        if self.c2.is_zero() {
            return Ok((self.dc.clone(), Vec::new()));
        }
        let q = &self.dc2_x - &self.c22_x.scale(1.0 / (gamma * gamma));
        spectral_factor_x_warm(&q, guess)
    }

    /// The split realisation of N_γ = Dc·L/(γ·Aσ) (eq. (10)) for a given Aσ.
    pub fn n_split(&self, gamma: f64, a_sigma: &Poly) -> Result<Split, ExactError> {
        let num = &self.dc * &self.l_num;
        let ds = (a_sigma * &self.l_den).scale(gamma);
        split(&num, &ds, &self.dc.adjoint()).ok_or(ExactError::Numerical {
            what: "the partial fractions of N_γ",
        })
    }
}
