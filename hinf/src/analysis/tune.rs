//! Auto-tuning of the M weight's gain against a certificate.
//!
//! The tuned design is `design.with_m_scale(k)` for the smallest k > 0 whose
//! certificate margin is below the threshold: the least control penalty, so
//! the most aggressive controller, that is still certified. A larger k weights
//! the control sensitivity more, |T| falls and so does the margin; the tuner
//! checks that this monotonicity holds over the bracket it searches.
//!
//! k is a scale on the design file's own M weight (k = 1 is the file's
//! weight): for `m_num = [0.5, 0.0]` (0.5·s), k = 2.3351 means 1.1676·s.
//! The threshold is the largest certificate margin accepted, in (0, 1]: the
//! small-gain certificates prove robust stability only below 1, and a smaller
//! threshold asks for more robustness (a larger M weight, a slower loop).
//! A design whose delay bound K is 0 has nothing to tune: every certificate's
//! margin is 0 whatever the weight ([`TuneError::NoDelayUncertainty`]).
//!
//! Scenario `exact` is tuned the same way: at each k the exact design
//! ([`crate::synthesis::designed::exact_synthesis`], the optimum on the real
//! plant for that weight) and its delay-error certificate, `delay_bound` K
//! as the multiplicative uncertainty `e^(−jωδ) − 1` of the real loop's T
//! ([`crate::analysis::exact_loop::certificates`]): the same small-gain
//! test as the neglect scenario's, so the tuned weight is the least control
//! penalty whose optimal loop is certified for every delay error |δ| ≤ K.
//! Its λ is γ_exact.
//!
//! Beside the certificate, the tuned design's real loop (the true delay, and
//! the Smith predictor where there is one) is reported: its stability, delay
//! margin, sensitivity peak Ms and step metrics.

use num_complex::Complex64;
use serde::Serialize;

use crate::analysis::certificate::{
    Certificate, CertificateError, Form, certificate, certificate_grid, sup_over_omega,
};
use crate::analysis::delay_nyquist::{DelayLoop, NyquistError, delay_margin, is_stable};
use crate::analysis::metrics::StepMetrics;
use crate::analysis::simulate::{SimError, simulate};
use crate::design::{Design, MWeight, Scenario};
use crate::model::rational::Rational;
use crate::synthesis::{SynthError, Synthesis, synthesize};

/// Relative width of the final bracket [k_fail, k_pass] (well inside the 1 %
/// that separates k from 0.99·k).
pub const TUNE_REL_TOL: f64 = 1e-4;
/// Factor by which the bracket grows while it is searched for.
pub const BRACKET_FACTOR: f64 = 2.0;
/// The most bracket expansions tried (k from 2^−60 to 2^60 of the file's weight).
pub const MAX_EXPANSIONS: usize = 60;
/// Samples of the monotonicity sweep over the bracket.
pub const MONOTONE_SAMPLES: usize = 12;
/// Margins may rise by this much relative between samples and still count as
/// monotone (the certificate's refinement is accurate to about 1e-12).
pub const MONOTONE_REL_TOL: f64 = 1e-9;

/// The largest certificate margin a tune may be asked for: a small-gain
/// certificate proves robust stability only for a margin below 1.
pub const MAX_THRESHOLD: f64 = 1.0;

/// Why a tune failed.
#[derive(Debug, thiserror::Error)]
pub enum TuneError {
    /// The threshold is outside (0, [`MAX_THRESHOLD`]].
    #[error(
        "--margin = {0} is outside (0, 1]: a certificate proves robust stability only for a margin below 1; give a threshold in (0, 1] (1 = the most aggressive certified design, smaller = more robust)"
    )]
    Threshold(f64),
    /// The delay bound K is 0: the certificates' margins are 0 for every
    /// weight, so there is nothing to tune against.
    #[error(
        "the delay bound K of the {scenario} certificate is 0 s, so its margin is 0 whatever the M weight: no tuning is needed ({why})"
    )]
    NoDelayUncertainty {
        /// The design's scenario.
        scenario: &'static str,
        /// Where K = 0 comes from and what to set to tune against a delay error.
        why: &'static str,
    },
    /// An exact synthesis in the search failed.
    #[error("exact synthesis at k = {k}: {source}")]
    Exact {
        /// The scale tried.
        k: f64,
        /// The error.
        source: Box<crate::exact::ExactError>,
    },
    /// The analysis of the tuned exact design failed.
    #[error("analysis of the tuned exact design: {0}")]
    ExactAnalysis(Box<crate::analysis::exact_loop::ExactAnalysisError>),
    /// The step response of the tuned design could not be simulated.
    #[error("step response of the tuned design: {0}")]
    Sim(#[from] SimError),
    /// A synthesis in the search failed.
    #[error("synthesis at k = {k}: {source}")]
    Synth {
        /// The scale tried.
        k: f64,
        /// The error.
        source: SynthError,
    },
    /// A certificate in the search failed.
    #[error("certificate at k = {k}: {source}")]
    Certificate {
        /// The scale tried.
        k: f64,
        /// The error.
        source: CertificateError,
    },
    /// The delay margin of the tuned design could not be computed.
    #[error("delay margin of the tuned design: {0}")]
    Nyquist(#[from] NyquistError),
    /// No k in the searched range passes.
    #[error("no M-weight scale up to {k_max:e} passes the certificate (margin {margin} there)")]
    NeverPasses {
        /// The largest scale tried.
        k_max: f64,
        /// Its margin.
        margin: f64,
    },
    /// Every k down to the smallest tried passes: the weight does not matter.
    #[error("every M-weight scale down to {k_min:e} passes the certificate")]
    AlwaysPasses {
        /// The smallest scale tried.
        k_min: f64,
    },
}

impl TuneError {
    /// True when the design itself is invalid (exit status 2), a delay
    /// beyond a grid's limit included.
    pub fn is_invalid_design(&self) -> bool {
        match self {
            TuneError::Threshold(_) => true,
            // The design's [sim] settings (as `hinf simulate` classes them);
            // a block that cannot be realised is internal.
            TuneError::Sim(e) => !matches!(e, SimError::Realisation { .. }),
            TuneError::NoDelayUncertainty { .. } => false,
            TuneError::Synth { source, .. } => source.is_invalid_design(),
            TuneError::Exact { source, .. } => source.is_invalid_design(),
            TuneError::ExactAnalysis(e) => e.is_invalid_input(),
            TuneError::Certificate { source, .. } => source.is_invalid_input(),
            TuneError::Nyquist(e) => e.is_invalid_input(),
            TuneError::NeverPasses { .. } | TuneError::AlwaysPasses { .. } => false,
        }
    }
}

/// One evaluation of the search, for progress reports.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct TuneStep {
    /// "bracket", "bisect" or "sweep".
    pub phase: &'static str,
    /// The scale k.
    pub k: f64,
    /// Its certificate margin.
    pub margin: f64,
}

/// The tuned design.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TuneResult {
    /// The smallest passing scale k of the file's M weight: a factor on the
    /// file's `m_num` (k = 1 is the file's weight), not the gain of `k·s`.
    pub k: f64,
    /// The largest failing scale found (k_fail < k, within [`TUNE_REL_TOL`]).
    pub k_fail: f64,
    /// The tuned M weight numerator, highest power first (k times the file's).
    pub m_num: Vec<f64>,
    /// The tuned M weight denominator, highest power first (the file's).
    pub m_den: Vec<f64>,
    /// The tuned weight as `m = { form, k }` when the file gave it so (its
    /// k is the weight's gain, the file's times the scale `k`).
    pub m_weight: Option<MWeight>,
    /// λ_opt of the tuned design.
    pub lambda: f64,
    /// Its certificate margin (below the threshold).
    pub margin: f64,
    /// The certificate of the tuned design.
    pub certificate: Certificate,
    /// Its delay margin with the true delay, s (`null` in JSON when infinite;
    /// 0 when the real loop is unstable).
    pub delay_margin: f64,
    /// The real loop (true delay, the Smith predictor where there is one) is
    /// stable, by the exact Nyquist test.
    pub stable_with_true_delay: bool,
    /// Ms = sup_ω |S(jω)| of the real loop, `None` when it is unstable.
    pub ms: Option<f64>,
    /// The ω of Ms, rad/s (`None` when it is unstable).
    pub ms_omega: Option<f64>,
    /// The step response of the tuned design with the design's `[sim]`
    /// settings (continuous loop with the exact delay).
    pub step: StepMetrics,
    /// The bracket the bisection started from.
    pub bracket: [f64; 2],
    /// True when the margin fell monotonically with k over the bracket.
    pub monotone: bool,
    /// Every (k, margin) evaluated, sorted by k.
    pub scan: Vec<TuneStep>,
    /// The tuned design, `design.with_m_scale(k)`.
    #[serde(skip)]
    pub design: Design,
}

/// Ms = sup_ω |S(jω)| of a synthesis' real loop — the true process
/// `B/A·e^(−sT1)` under the controller, and for `smith` under the predictor
/// `C = C0/(1 + C0·G0·(1 − e^(−sT2)))` — and the ω where it is, rad/s. S is
/// the sensitivity at the process output, `1/(1 + C·G)`; for the Smith loop
/// that is `(1 + L0·(1 − e^(−sT2)))/(1 + L0·(1 − e^(−sT2) + e^(−sT1)))` with
/// `L0 = G0·C0`. The sup is taken on the certificates' grid resolving the
/// longest delay, its largest peaks refined by golden section (as the
/// certificate margins). Meaningful for a stable loop only.
///
/// The analysis may grow its own Ms (with the gain and phase margins); this
/// one is tune's until the two are joined.
pub fn sensitivity_peak(syn: &Synthesis) -> Result<(f64, f64), CertificateError> {
    let p = &syn.problem;
    let t1 = p.plant.loop_delay();
    let one = Complex64::new(1.0, 0.0);
    let delay = |w: f64, t: f64| Complex64::new(0.0, -w * t).exp();
    let (s_mag, longest): (Box<dyn Fn(f64) -> f64>, f64) = match p.scenario {
        Scenario::Smith { model_delay, .. } => {
            let l0 = syn.g0.mul(&syn.controller);
            let f = move |w: f64| {
                let l = l0.eval_jw(w);
                let inner = one + l * (one - delay(w, model_delay));
                (inner / (inner + l * delay(w, t1))).norm()
            };
            (Box::new(f), t1.max(model_delay))
        }
        _ => {
            let l = Rational::new(p.plant.num.clone(), p.plant.den.clone()).mul(&syn.controller);
            let f = move |w: f64| (one / (one + l.eval_jw(w) * delay(w, t1))).norm();
            (Box::new(f), t1)
        }
    };
    let grid = certificate_grid(longest, &[])?;
    let (ms, omega) = sup_over_omega(&s_mag, &grid);
    Ok((ms, omega))
}

/// Why a design's delay bound is 0, for [`TuneError::NoDelayUncertainty`].
fn zero_bound_reason(design: &Design) -> &'static str {
    match design.problem.scenario {
        Scenario::Smith { .. } => {
            "K defaults to |plant.delay − model_delay|, and the predictor's model delay equals the plant's; set [design] delay_bound to the largest delay error the loop must tolerate"
        }
        Scenario::Neglect { .. } => {
            "K is [design] delay_bound (default plant.delay); set it to the delay the loop must tolerate"
        }
        Scenario::Pade { .. } => {
            "the Padé certificate's K is plant.delay, which is 0: a plant without delay needs no delay certificate"
        }
        Scenario::Exact { .. } => {
            "K is [design] delay_bound (default 0 for exact); set it to the delay error the loop must tolerate"
        }
    }
}

/// The exact design at scale k and its certificate on the exact analysis grid.
fn evaluate_exact(
    design: &Design,
    form: Form,
    k: f64,
) -> Result<(crate::synthesis::designed::ExactSynthesis, Certificate), TuneError> {
    use crate::analysis::exact_loop;
    let e = crate::synthesis::designed::exact_synthesis(&design.with_m_scale(k).problem).map_err(
        |source| TuneError::Exact {
            k,
            source: Box::new(source),
        },
    )?;
    let grid =
        exact_loop::analysis_grid(&e).map_err(|source| TuneError::Certificate { k, source })?;
    let certs = exact_loop::certificates(&e, &grid);
    let c = match form {
        Form::Paper => certs.paper,
        Form::Tight => certs.tight,
    };
    Ok((e, c))
}

fn evaluate(design: &Design, form: Form, k: f64) -> Result<(Certificate, f64), TuneError> {
    if let Scenario::Exact { .. } = design.problem.scenario {
        let (e, c) = evaluate_exact(design, form, k)?;
        return Ok((c, e.gamma.value));
    }
    let syn = synthesize(&design.with_m_scale(k).problem)
        .map_err(|source| TuneError::Synth { k, source })?;
    let c = certificate(&syn, form).map_err(|source| TuneError::Certificate { k, source })?;
    Ok((c, syn.lambda))
}

/// Tune without progress reports.
pub fn tune(design: &Design, form: Form, threshold: f64) -> Result<TuneResult, TuneError> {
    tune_with_progress(design, form, threshold, &mut |_| {})
}

/// The smallest scale k of the M weight whose `form` certificate margin is
/// below `threshold`; `progress` sees every evaluation.
pub fn tune_with_progress(
    design: &Design,
    form: Form,
    threshold: f64,
    progress: &mut dyn FnMut(TuneStep),
) -> Result<TuneResult, TuneError> {
    if !(threshold.is_finite() && threshold > 0.0 && threshold <= MAX_THRESHOLD) {
        return Err(TuneError::Threshold(threshold));
    }
    let (own, _) = evaluate(design, form, 1.0)?;
    if own.delay_bound == 0.0 {
        return Err(TuneError::NoDelayUncertainty {
            scenario: design.problem.scenario_name(),
            why: zero_bound_reason(design),
        });
    }
    let mut samples: Vec<TuneStep> = Vec::new();
    let mut eval = |phase: &'static str, k: f64| -> Result<f64, TuneError> {
        let (c, _) = evaluate(design, form, k)?;
        let step = TuneStep {
            phase,
            k,
            margin: c.margin,
        };
        progress(step);
        samples.push(step);
        Ok(c.margin)
    };
    let passes = |m: f64| m < threshold;
    // Bracket [k_fail, k_pass] from k = 1 (the file's own weight).
    let mut k = 1.0;
    let m1 = eval("bracket", k)?;
    let (mut k_fail, mut k_pass) = if passes(m1) {
        let mut i = 0;
        loop {
            let next = k / BRACKET_FACTOR;
            if !passes(eval("bracket", next)?) {
                break (next, k);
            }
            k = next;
            i += 1;
            if i >= MAX_EXPANSIONS {
                return Err(TuneError::AlwaysPasses { k_min: next });
            }
        }
    } else {
        let mut i = 0;
        loop {
            let next = k * BRACKET_FACTOR;
            let mn = eval("bracket", next)?;
            if passes(mn) {
                break (k, next);
            }
            k = next;
            i += 1;
            if i >= MAX_EXPANSIONS {
                return Err(TuneError::NeverPasses {
                    k_max: k,
                    margin: mn,
                });
            }
        }
    };
    let bracket = [k_fail, k_pass];
    // Monotonicity sweep over the bracket, log spaced.
    for i in 1..MONOTONE_SAMPLES {
        let kk = k_fail * (k_pass / k_fail).powf(i as f64 / MONOTONE_SAMPLES as f64);
        eval("sweep", kk)?;
    }
    while k_pass / k_fail - 1.0 > TUNE_REL_TOL {
        let mid = (k_fail * k_pass).sqrt();
        if passes(eval("bisect", mid)?) {
            k_pass = mid;
        } else {
            k_fail = mid;
        }
    }
    samples.sort_by(|a, b| a.k.total_cmp(&b.k));
    let in_bracket: Vec<&TuneStep> = samples
        .iter()
        .filter(|s| s.k >= bracket[0] && s.k <= bracket[1])
        .collect();
    let monotone = in_bracket
        .windows(2)
        .all(|w| w[1].margin <= w[0].margin * (1.0 + MONOTONE_REL_TOL));
    let tuned = design.with_m_scale(k_pass);
    let w = &tuned.problem.weights;
    if let Scenario::Exact { .. } = tuned.problem.scenario {
        let (e, cert) = evaluate_exact(design, form, k_pass)?;
        let boxed = |e: crate::analysis::exact_loop::ExactAnalysisError| {
            TuneError::ExactAnalysis(Box::new(e))
        };
        let a = crate::analysis::exact_loop::analyze_exact(&e).map_err(boxed)?;
        let step = crate::analysis::exact_step::exact_step(&e, &tuned.sim)
            .map_err(|s| boxed(s.into()))?
            .metrics;
        let stable = a.stable_with_true_delay;
        return Ok(TuneResult {
            k: k_pass,
            k_fail,
            m_num: w.m_num.to_desc(),
            m_den: w.m_den.to_desc(),
            m_weight: w.shorthand_in_use(tuned.problem.plant.delay),
            lambda: e.gamma.value,
            margin: cert.margin,
            certificate: cert,
            // As for the other scenarios: 0 when unstable, ∞ without a crossing.
            delay_margin: a.delay_margin.unwrap_or(0.0),
            stable_with_true_delay: stable,
            ms: a.margins.ms,
            ms_omega: a.margins.ms_omega,
            step,
            bracket,
            monotone,
            scan: samples,
            design: tuned.clone(),
        });
    }
    let syn =
        synthesize(&tuned.problem).map_err(|source| TuneError::Synth { k: k_pass, source })?;
    let cert =
        certificate(&syn, form).map_err(|source| TuneError::Certificate { k: k_pass, source })?;
    let real = DelayLoop::from_synthesis(&syn);
    let stable = is_stable(&real)?;
    let dm = if stable { delay_margin(&real)? } else { 0.0 };
    let peak = if stable {
        Some(
            sensitivity_peak(&syn)
                .map_err(|source| TuneError::Certificate { k: k_pass, source })?,
        )
    } else {
        None
    };
    let step = simulate(&syn, &tuned.sim)?.metrics;
    let w = &tuned.problem.weights;
    Ok(TuneResult {
        k: k_pass,
        k_fail,
        m_num: w.m_num.to_desc(),
        m_den: w.m_den.to_desc(),
        m_weight: w.shorthand_in_use(tuned.problem.plant.delay),
        lambda: syn.lambda,
        margin: cert.margin,
        certificate: cert,
        delay_margin: dm,
        stable_with_true_delay: stable,
        ms: peak.map(|p| p.0),
        ms_omega: peak.map(|p| p.1),
        step,
        bracket,
        monotone,
        scan: samples,
        design: tuned,
    })
}
