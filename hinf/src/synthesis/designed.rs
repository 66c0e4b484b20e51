//! The one dispatch point from a design's problem to its controller: the
//! polynomial synthesis for `neglect`, `pade` and `smith`, the exact
//! dead-time optimum ([`crate::exact`]) for `exact`. Every CLI verb goes
//! through [`design`], so each handles both kinds or refuses one by name.

use crate::design::{Problem, Scenario};
use crate::exact::structure::{ExactController, exact_controller};
use crate::exact::{ExactError, GammaExact};
use crate::model::rational::Rational;
use crate::synthesis::{SynthError, Synthesis, synthesize};

/// The exact design of a problem: γ_exact and the controller that attains
/// it on the real plant, in the structure `K = M̃/(1 + Π + e^(−sT)·R_d)`.
#[derive(Clone, Debug, PartialEq)]
pub struct ExactSynthesis {
    /// The problem it solves (scenario `exact`, or any other whose weights
    /// and plant are wanted with the exact controller).
    pub problem: Problem,
    /// The real plant's rational part G0 = B/A (the delay is
    /// `problem.plant.delay`).
    pub g0: Rational,
    /// γ_exact and its search.
    pub gamma: GammaExact,
    /// The controller in the theory's structure.
    pub controller: ExactController,
}

/// The exact controller of a problem's weights on its real plant (the
/// scenario is not consulted: it only sets the certificate's delay bound).
/// Integrating and unstable plants are refused ([`ExactError::PlantNotStable`]).
pub fn exact_synthesis(problem: &Problem) -> Result<ExactSynthesis, ExactError> {
    problem.validate()?;
    let (gamma, controller) = exact_controller(problem)?;
    Ok(ExactSynthesis {
        problem: problem.clone(),
        g0: Rational::new(problem.plant.num.clone(), problem.plant.den.clone()),
        gamma,
        controller,
    })
}

/// A designed controller of either kind.
#[derive(Clone, Debug, PartialEq)]
pub enum Designed {
    /// A rational controller C0 (neglect, pade; smith with its predictor).
    Polynomial(Box<Synthesis>),
    /// The exact dead-time optimum (scenario `exact`).
    Exact(Box<ExactSynthesis>),
}

/// Why a design could not be synthesised, by kind.
#[derive(Debug, thiserror::Error)]
pub enum DesignedError {
    /// The polynomial synthesis failed.
    #[error(transparent)]
    Synth(#[from] SynthError),
    /// The exact theory refused the design or failed.
    #[error("scenario \"exact\": {0}")]
    Exact(#[from] ExactError),
}

impl DesignedError {
    /// True when the design must change (exit status 2), false for a
    /// numerical failure.
    pub fn is_invalid_design(&self) -> bool {
        match self {
            DesignedError::Synth(e) => e.is_invalid_design(),
            DesignedError::Exact(e) => e.is_invalid_design(),
        }
    }
}

/// Synthesise a problem by its scenario: [`synthesize`] for the
/// polynomial scenarios, [`exact_synthesis`] for `exact`.
pub fn design(problem: &Problem) -> Result<Designed, DesignedError> {
    match problem.scenario {
        Scenario::Exact { .. } => Ok(Designed::Exact(Box::new(exact_synthesis(problem)?))),
        _ => Ok(Designed::Polynomial(Box::new(synthesize(problem)?))),
    }
}

impl Designed {
    /// The problem it solves.
    pub fn problem(&self) -> &Problem {
        match self {
            Designed::Polynomial(s) => &s.problem,
            Designed::Exact(e) => &e.problem,
        }
    }
}
