//! The analysis of a synthesis: the paper's certificate, the tight one, the
//! exact test with the true delay, the margins (delay, gain, phase, Ms), the
//! cost achieved on the real plant beside the exact dead-time optimum
//! ([`crate::exact`]) and the step metrics.

pub mod certificate;
pub mod delay_nyquist;
pub mod exact_loop;
pub mod exact_step;
pub mod margins;
pub mod metrics;
pub mod response;
pub mod simulate;
pub mod smith_offset;
pub mod true_cost;
pub mod tune;

use serde::Serialize;

use crate::analysis::certificate::{CertificateError, Certificates};
use crate::analysis::delay_nyquist::{
    DelayLoop, DelayRange, GainCrossing, ModelDelayRange, NyquistError, NyquistReport,
    gain_crossings, model_delay_range, nyquist, true_delay_range,
};
use crate::analysis::margins::{Margins, margins_of};
use crate::analysis::metrics::StepMetrics;
use crate::analysis::simulate::{SimError, simulate};
use crate::analysis::true_cost::{TrueCost, TrueCostError, supremum};
use crate::design::{Scenario, SimSpec};
use crate::exact::gamma_exact;
use crate::synthesis::Synthesis;

/// What can fail in an analysis.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum AnalysisError {
    /// A certificate could not be computed.
    #[error("certificate: {0}")]
    Certificate(#[from] CertificateError),
    /// The exact test could not be decided.
    #[error("exact test: {0}")]
    Nyquist(#[from] NyquistError),
    /// The simulation's inputs are invalid.
    #[error("simulation: {0}")]
    Sim(#[from] SimError),
    /// The true cost could not be computed.
    #[error("true cost: {0}")]
    TrueCost(#[from] TrueCostError),
}

/// The analysis of one synthesis: a plain value the later stages take.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Analysis {
    /// "neglect", "pade" or "smith".
    pub scenario: &'static str,
    /// λ_opt of the synthesis.
    pub lambda: f64,
    /// `[plant] transport_delay`, s: the delay the loop adds outside the
    /// process (0 without a link).
    pub transport_delay: f64,
    /// The real loop's delay every field below is computed with, s: the
    /// plant's delay plus `transport_delay`.
    pub loop_delay: f64,
    /// The paper's certificate (section 3) and the tight version.
    pub certificates: Certificates,
    /// The Nyquist test of the real loop with the true delay.
    pub stable_with_true_delay: bool,
    /// The Nyquist counts behind it.
    pub nyquist: NyquistReport,
    /// The extra process delay the real loop tolerates, s: `None` when the
    /// loop is unstable; infinite when there is no gain crossing (`null` in
    /// JSON either way: `stable_with_true_delay` tells them apart).
    pub delay_margin: Option<f64>,
    /// Ms, the gain and the phase margin of the real loop
    /// ([`mod@margins`]; flattened into the JSON object).
    #[serde(flatten)]
    pub margins: Margins,
    /// Every gain crossing of the real loop, with its PMᵢ/ωᵢ.
    pub gain_crossings: Vec<GainCrossing>,
    /// smith only: the stable interval of the predictor's model delay.
    pub model_delay_range: Option<ModelDelayRange>,
    /// smith only: the predictor's model delay T2 of the design, s.
    pub model_delay: Option<f64>,
    /// smith only: the stable interval of the true plant delay T1 with the
    /// design's model delay (`None` also when the design's loop is unstable).
    pub true_delay_range: Option<DelayRange>,
    /// The synthesis' cost functional sup_ω sqrt(X(ω)) achieved on the real
    /// plant with the exact delay ([`mod@true_cost`]); `None` (`null`) when
    /// the real loop is unstable.
    pub true_cost: Option<TrueCost>,
    /// γ_exact: the least value of the same functional over every controller
    /// that stabilises the real delayed plant ([`crate::exact::gamma_exact`]);
    /// `None` (`null`) where the exact theory does not apply, with the reason
    /// in `gamma_exact_unavailable`.
    pub gamma_exact: Option<f64>,
    /// Why `gamma_exact` is absent (the assumption the exact theory refused).
    pub gamma_exact_unavailable: Option<String>,
    /// true_cost / γ_exact (≥ 1): how far the design is from the best any
    /// controller achieves on the real plant; `None` when either is absent.
    pub suboptimality: Option<f64>,
    /// The step response of the continuous loop with the exact delay.
    pub step: StepMetrics,
}

/// Analyse a synthesis; the step response runs with the design's `[sim]` settings.
pub fn analyze(syn: &Synthesis, sim: &SimSpec) -> Result<Analysis, AnalysisError> {
    let real = DelayLoop::from_synthesis(syn);
    let ny = nyquist(&real)?;
    let crossings = gain_crossings(&real)?;
    let delay_margin = ny.stable.then(|| {
        crossings
            .iter()
            .map(|c| c.delay_margin)
            .fold(f64::INFINITY, f64::min)
    });
    let margins = margins_of(&real, &ny, &crossings)?;
    let true_cost = if ny.stable {
        Some(supremum(syn)?)
    } else {
        None
    };
    let (gamma, gamma_exact_unavailable) = match gamma_exact(&syn.problem.with_loop_delay()) {
        Ok(g) => (Some(g.value), None),
        Err(e) => (None, Some(e.to_string())),
    };
    let suboptimality = match (&true_cost, gamma) {
        (Some(t), Some(g)) if t.value.is_finite() => Some(t.value / g),
        _ => None,
    };
    let model_delay_range = match syn.problem.scenario {
        Scenario::Smith { model_delay, .. } => model_delay_range(
            &syn.g0.mul(&syn.controller),
            syn.problem.plant.loop_delay(),
            model_delay,
        )?,
        _ => None,
    };
    let true_delay_range = match syn.problem.scenario {
        Scenario::Smith { model_delay, .. } => true_delay_range(
            &syn.g0.mul(&syn.controller),
            syn.problem.plant.loop_delay(),
            model_delay,
        )?,
        _ => None,
    };
    Ok(Analysis {
        scenario: syn.problem.scenario_name(),
        lambda: syn.lambda,
        transport_delay: syn.problem.plant.transport_delay,
        loop_delay: syn.problem.plant.loop_delay(),
        certificates: Certificates::of(syn)?,
        stable_with_true_delay: ny.stable,
        nyquist: ny,
        delay_margin,
        margins,
        gain_crossings: crossings,
        model_delay_range,
        model_delay: syn.problem.smith_model_delay(),
        true_delay_range,
        true_cost,
        gamma_exact: gamma,
        gamma_exact_unavailable,
        suboptimality,
        step: simulate(syn, sim)?.metrics,
    })
}
