//! Auto-tuning of the M weight's gain against a certificate.
//!
//! The tuned design is `design.with_m_scale(k)` for the smallest k > 0 whose
//! certificate margin is below the threshold: the least control penalty, so
//! the most aggressive controller, that is still certified. A larger k weights
//! the control sensitivity more, |T| falls and so does the margin; the tuner
//! checks that this monotonicity holds over the bracket it searches.

use serde::Serialize;

use crate::analysis::certificate::{Certificate, CertificateError, Form, certificate};
use crate::analysis::delay_nyquist::{DelayLoop, NyquistError, delay_margin};
use crate::design::Design;
use crate::synthesis::{SynthError, synthesize};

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

/// Why a tune failed.
#[derive(Debug, thiserror::Error)]
pub enum TuneError {
    /// The threshold is not a positive finite number.
    #[error("--margin = {0} must be a finite number > 0")]
    Threshold(f64),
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
            TuneError::Synth { source, .. } => source.is_invalid_design(),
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
    /// The smallest passing scale k of the file's M weight.
    pub k: f64,
    /// The largest failing scale found (k_fail < k, within [`TUNE_REL_TOL`]).
    pub k_fail: f64,
    /// The tuned M weight numerator, highest power first.
    pub m_num: Vec<f64>,
    /// λ_opt of the tuned design.
    pub lambda: f64,
    /// Its certificate margin (below the threshold).
    pub margin: f64,
    /// The certificate of the tuned design.
    pub certificate: Certificate,
    /// Its delay margin with the true delay, s (`null` in JSON when infinite).
    pub delay_margin: f64,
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

fn evaluate(design: &Design, form: Form, k: f64) -> Result<(Certificate, f64), TuneError> {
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
    if !(threshold.is_finite() && threshold > 0.0) {
        return Err(TuneError::Threshold(threshold));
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
    let syn =
        synthesize(&tuned.problem).map_err(|source| TuneError::Synth { k: k_pass, source })?;
    let cert =
        certificate(&syn, form).map_err(|source| TuneError::Certificate { k: k_pass, source })?;
    let dm = delay_margin(&DelayLoop::from_synthesis(&syn))?;
    Ok(TuneResult {
        k: k_pass,
        k_fail,
        m_num: tuned.problem.weights.m_num.to_desc(),
        lambda: syn.lambda,
        margin: cert.margin,
        certificate: cert,
        delay_margin: dm,
        bracket,
        monotone,
        scan: samples,
        design: tuned,
    })
}
