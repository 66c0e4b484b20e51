//! The exact dead-time H∞ optimum: the infimum of the synthesis functional
//! `sup_ω sqrt(|Wq·S·C/A|² + |Wr·M·C/A|²)` over every controller that
//! stabilises the real plant `B/A·e^(−sT)`, by the delay-type Nehari theory
//! (no Padé model). The derivation, with the numbered equations the code
//! cites, is docs/exact-dead-time.md.
//!
//! | file | holds |
//! |---|---|
//! | [`reduction`] | the assumptions, Dc, λ_lo and the rational parts L, N_γ of the Hankel symbols (§1–§2) |
//! | [`realization`] | partial fractions into stable and anti-stable parts, companion realisations |
//! | [`hankel`] | the singular-value test of the delayed Hankel operator (the determinant built from `e^(𝓗T)`) and its Hilbert–Schmidt bound (§3–§4) |
//! | this file | the γ search (§5): [`gamma_exact`] |
//! | [`controller`] | the optimal Youla parameter and controller at γ_exact as frequency responses (§6) |
//! | [`structure`] | that controller as a runnable structure: stable rational parts in feedback with a finite-memory block (Mirkin's completion operator), §7 |
//! | [`nyquist`] | the exact Nyquist test of its loop with the true delay and the delay range it tolerates (§8) |
//!
//! Accepted plants: G0 = B/A strictly stable (A Hurwitz), with any delay
//! T ≥ 0; C strictly stable; weights with poles in the closed left
//! half-plane (Wq = 1/s and an improper Wr = k·s included). Integrating and
//! unstable plants are refused ([`ExactError::PlantNotStable`]): their Youla
//! parametrisation with a delay needs a finite-memory Bezout solution that
//! is not implemented.

pub mod controller;
pub mod hankel;
pub mod nyquist;
pub mod realization;
pub mod reduction;
pub mod structure;

use num_complex::Complex64;

use crate::design::{DesignError, Problem};
use crate::model::poly::Poly;
use crate::numeric::optimize::{Bracket, brent_root};
use crate::synthesis::spectral::SpectralError;
use hankel::BoundaryProblem;
use realization::Split;
use reduction::Reduction;

/// Relative width of the γ bracket at which the search stops (the
/// polynomial synthesis' λ tolerance).
pub const GAMMA_REL_TOL: f64 = crate::synthesis::LAMBDA_REL_TOL;

/// The Hilbert–Schmidt bound of eq. (19) is raised by this factor so that
/// the test at the upper end certainly passes (the bound itself is exact up
/// to rounding; 1e-6 is far above it and costs nothing in the search).
pub const UPPER_BOUND_MARGIN: f64 = 1e-6;

/// Each step of the downward scan multiplies γ by this. The scan finds the
/// first sign change of eq. (17) below the upper bound; it could step over
/// two crossings (two singular values of the Hankel operator reaching 1
/// within 3 % of γ of each other) only if the two largest were nearly equal.
/// Measured (a 400-point scan from λ_lo to 20 in the prototype): the paper's
/// two designs have no other crossing above λ_lo at all; in the one-block
/// problem the next one is at a third of γ_exact.
pub const SCAN_RATIO: f64 = 0.97;

/// Where the scan stops above λ_lo, relative: Aσ's roots are then about
/// sqrt(1e-8) = 1e-4 (relative) off the jω axis, far above rounding (the
/// synthesis' non-generic offset).
pub const NONGENERIC_EPS: f64 = crate::synthesis::NONGENERIC_EPS;

/// With λ_lo = 0 (no M weight) the scan stops at this fraction of the upper
/// bound: the Hilbert–Schmidt norm exceeds the operator norm by far less
/// than 1e6 for any kernel of the sizes accepted.
pub const SCAN_FLOOR_FRACTION: f64 = 1e-6;

/// Brent steps allowed: bisection alone needs < 60 for 1e-12 relative.
pub const MAX_BRENT_STEPS: usize = 200;

/// The exact optimum of a design's weights on its real delayed plant.
#[derive(Clone, Debug, PartialEq)]
pub struct GammaExact {
    /// γ_exact: the infimum of sup_ω sqrt(X(ω)) over every controller that
    /// stabilises `B/A·e^(−sT)`.
    pub value: f64,
    /// λ_lo = ‖C2/Dc‖∞: the part of the cost no controller affects (eq. (5)).
    pub lambda_lo: f64,
    /// The certified upper end of the search (eq. (19)).
    pub upper_bound: f64,
    /// False when the optimum is λ_lo itself (no crossing above it).
    pub generic: bool,
    /// True when every stable Youla parameter of finite cost is proper
    /// (eq. (7)): Wr biproper or improper. When false (no M weight, or a
    /// strictly proper Wr) the value is the infimum over stable Q of finite
    /// cost, proper or not.
    pub proper_parameter: bool,
    /// Evaluations of the singularity test (eq. (17)).
    pub evaluations: usize,
    /// Segments of the boundary-value march (eq. (18)).
    pub segments: usize,
}

/// Why the exact optimum could not be computed: an assumption of the theory
/// that the design breaks (change the design), or a numerical failure.
#[derive(Debug, thiserror::Error)]
pub enum ExactError {
    /// The design itself is invalid.
    #[error(transparent)]
    Design(#[from] DesignError),
    /// A transfer function that must be proper is not.
    #[error(
        "{what} is improper (numerator degree {num_degree} > denominator degree {den_degree}): make it proper"
    )]
    NotProper {
        /// Which.
        what: &'static str,
        /// Its numerator degree.
        num_degree: usize,
        /// Its denominator degree.
        den_degree: usize,
    },
    /// G0 has a pole in Re s ≥ 0.
    #[error(
        "the exact dead-time optimum needs a stable plant G0 = B/A, but A has a root at s = {root}: integrating and unstable plants are not handled (use the pade scenario's λ as an estimate)"
    )]
    PlantNotStable {
        /// The pole.
        root: Complex64,
    },
    /// C has a root in Re s ≥ 0.
    #[error(
        "the noise model's C has a root at s = {root}: C must be strictly stable (move it into the left half-plane)"
    )]
    NoiseNotStable {
        /// The root.
        root: Complex64,
    },
    /// A weight with a pole in the open right half-plane.
    #[error("weight denominator {which} has a root at s = {root} in the open right half-plane")]
    UnstableWeight {
        /// Which denominator.
        which: &'static str,
        /// The root.
        root: Complex64,
    },
    /// A pole of Wq (e.g. the integrator) at a zero of the plant: S cannot
    /// vanish there, so no controller has finite cost.
    #[error(
        "Wq has a pole at the plant zero s = {root}: no controller makes Wq·S finite (move the weight's pole or the plant's zero)"
    )]
    WeightPoleAtPlantZero {
        /// The common root.
        root: Complex64,
    },
    /// The symbol L of eq. (8) is not strictly proper.
    #[error(
        "the Nehari symbol L = Bq·C·B2*/(A·Aq·Dc*) is not strictly proper (degrees {num_degree} over {den_degree}): Wq·G0 must roll off faster than Wr at high frequency"
    )]
    NotStrictlyProper {
        /// Numerator degree.
        num_degree: usize,
        /// Denominator degree.
        den_degree: usize,
    },
    /// A spectral factor does not exist or was not accurate.
    #[error("spectral factor {which}: {source}")]
    Spectral {
        /// Which factor.
        which: &'static str,
        /// Why.
        source: SpectralError,
    },
    /// A linear system of the method was singular.
    #[error("numerical failure in {what}")]
    Numerical {
        /// Which system.
        what: &'static str,
    },
    /// The scan found no sign change between the bounds.
    #[error("no crossing of the singular-value test between γ = {lo} and {hi}")]
    NoCrossing {
        /// Lower end scanned.
        lo: f64,
        /// Upper end scanned.
        hi: f64,
    },
}

impl ExactError {
    /// True for the errors that the design must change to avoid (exit 2).
    pub fn is_invalid_design(&self) -> bool {
        !matches!(
            self,
            ExactError::Numerical { .. } | ExactError::NoCrossing { .. }
        )
    }
}

/// The singularity test as a function of γ, with the warm start of Aσ's
/// roots and a count of evaluations.
struct Test<'a> {
    red: &'a Reduction,
    /// The march's segments; 0 until the first evaluation sets it.
    segments: usize,
    roots: Option<Vec<Complex64>>,
    /// Eq. (15)'s system for A_a (γ-independent), factored at the first
    /// evaluation.
    gramian: Option<hankel::CrossGramian>,
    evaluations: usize,
    /// Every γ evaluated with its Aσ and split of N_γ, so that the
    /// controller of §6 reuses those at γ_exact.
    evaluated: Vec<(f64, Poly, Split)>,
}

impl Test<'_> {
    /// Eq. (17) at γ: zero where 1 is a singular value of Γ_γ.
    fn eval(&mut self, gamma: f64) -> Result<f64, ExactError> {
        self.evaluations += 1;
        let (a_sigma, roots) =
            self.red
                .a_sigma(gamma, self.roots.as_deref())
                .map_err(|source| ExactError::Spectral {
                    which: "Aσ (Dc·Dc* − γ⁻²·C2·C2*)",
                    source,
                })?;
        self.roots = Some(roots);
        let split = self.red.n_split(gamma, &a_sigma)?;
        let bvp = BoundaryProblem {
            split: &split,
            delay: self.red.delay,
        };
        if self.gramian.is_none() {
            self.gramian = hankel::CrossGramian::new(&split.anti.a);
        }
        if self.segments == 0 {
            self.segments = hankel::segments(&bvp.coupling(), self.red.delay);
        }
        let d = bvp
            .determinant_with(self.segments, self.gramian.as_ref())
            .ok_or(ExactError::Numerical {
                what: "the cross-Gramian equation (15)",
            })?;
        if d.is_finite() {
            self.evaluated.push((gamma, a_sigma, split));
            Ok(d)
        } else {
            Err(ExactError::Numerical {
                what: "the boundary-value determinant (17)",
            })
        }
    }
}

/// The exact dead-time H∞ optimum of a design's weights on its real plant
/// `B/A·e^(−sT)` (§5): the largest γ > λ_lo at which 1 is a singular value
/// of the delayed Hankel operator Γ_γ, found by a downward scan from the
/// certified upper bound of eq. (19) and Brent's method on the determinant
/// of eq. (17). The design's scenario is ignored; `[noise]` is C/A of the
/// real process (absent: C/A = 1).
pub fn gamma_exact(problem: &Problem) -> Result<GammaExact, ExactError> {
    search(problem).map(|found| found.gamma)
}

/// The γ search with what the controller of §6 needs from it.
pub(crate) struct Search {
    /// Its result.
    pub gamma: GammaExact,
    /// The reduction it searched.
    pub red: Reduction,
    /// Aσ and the split of N_γ at γ_exact, when it was an evaluated point.
    pub at_value: Option<(Poly, Split)>,
}

/// [`gamma_exact`] keeping the reduction and the data at γ_exact.
pub(crate) fn search(problem: &Problem) -> Result<Search, ExactError> {
    let red = Reduction::new(problem)?;
    let lo = red.lambda_lo;
    let hs = hankel::hilbert_schmidt(&red.l_split()?, red.delay).ok_or(ExactError::Numerical {
        what: "the Hilbert–Schmidt bound (20)",
    })?;
    let hi = (lo * lo + hs * hs).sqrt() * (1.0 + UPPER_BOUND_MARGIN);
    let floor = if lo > 0.0 {
        lo * (1.0 + NONGENERIC_EPS)
    } else {
        hi * SCAN_FLOOR_FRACTION
    };
    let proper_parameter = red.proper_parameter;
    let result = |value, generic, test: &Test| GammaExact {
        value,
        lambda_lo: lo,
        upper_bound: hi,
        generic,
        proper_parameter,
        evaluations: test.evaluations,
        segments: test.segments,
    };
    let (gamma, mut evaluated) = {
        let mut test = Test {
            red: &red,
            segments: 0,
            roots: None,
            gramian: None,
            evaluations: 0,
            evaluated: Vec::new(),
        };
        let found = if hs == 0.0 || hi <= floor {
            // No kernel, or no room above λ_lo: nothing to search.
            test.segments = 2;
            None
        } else {
            scan_and_solve(&mut test, lo, hi, floor)?
        };
        (
            found.map_or_else(|| result(lo, false, &test), |v| result(v, true, &test)),
            test.evaluated,
        )
    };
    let at_value = gamma
        .generic
        .then(|| {
            evaluated
                .iter()
                .position(|(g, _, _)| *g == gamma.value)
                .map(|i| evaluated.swap_remove(i))
        })
        .flatten()
        .map(|(_, a_sigma, split)| (a_sigma, split));
    Ok(Search {
        gamma,
        red,
        at_value,
    })
}

/// The scan and Brent's method of §5 on `test` (its segment count set at
/// the first evaluation, the upper end): `Some(γ_exact)`, or `None` when
/// the optimum is λ_lo itself (non-generic).
fn scan_and_solve(
    test: &mut Test,
    lo: f64,
    hi: f64,
    floor: f64,
) -> Result<Option<f64>, ExactError> {
    let f_hi = test.eval(hi)?;
    let (mut g, mut fg) = (hi, f_hi);
    let bracket = loop {
        let next = (g * SCAN_RATIO).max(floor);
        let f = test.eval(next)?;
        if (f > 0.0) != (f_hi > 0.0) {
            break Bracket {
                a: next,
                fa: f,
                b: g,
                fb: fg,
            };
        }
        if next <= floor {
            if lo > 0.0 {
                return Ok(None);
            }
            return Err(ExactError::NoCrossing { lo: floor, hi });
        }
        (g, fg) = (next, f);
    };
    let x_tol = GAMMA_REL_TOL * bracket.b;
    brent_root(|x| test.eval(x), bracket, x_tol, 0.0, MAX_BRENT_STEPS).map(Some)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::design::Design;

    /// Aσ from warm- and cold-started roots of the same degree-4 spectral
    /// factor: both are accurate to rounding (~1e-15 relative), so 1e-12
    /// leaves room.
    const A_SIGMA_REL: f64 = 1e-12;

    /// The search hands the controller of §6 the Aσ and split it evaluated
    /// at γ_exact (Brent's method returns an evaluated point), and they are
    /// the ones formed afresh there.
    #[test]
    fn the_search_keeps_the_data_at_gamma_exact() {
        let path =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../designs/fig5-k50.toml");
        let problem = Design::load(&path).expect("design").problem;
        let found = search(&problem).expect("search");
        let (a_sigma, split) = found.at_value.expect("γ_exact was an evaluated point");
        let value = found.gamma.value;
        let fresh = found.red.n_split(value, &a_sigma).expect("split");
        assert_eq!(fresh, split);
        let (cold, _) = found.red.a_sigma(value, None).expect("Aσ");
        let rel = (&cold - &a_sigma).norm_inf() / cold.norm_inf();
        assert!(rel <= A_SIGMA_REL, "Aσ warm vs cold: {rel:e}");
    }
}
