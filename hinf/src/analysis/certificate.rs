//! The paper's robust-stability certificates and their tight versions.
//!
//! Every certificate is a small-gain test `margin = sup_ω |T(jω)|·b(ω) < 1`,
//! where T is the complementary sensitivity of the design loop (the synthesis
//! model G0 with the controller) and b bounds the size of the delay error:
//!
//! | scenario | paper (section 3)      | tight                                  |
//! |----------|------------------------|----------------------------------------|
//! | neglect  | ω·K                    | 2·sin(min(ωK, π)/2)                    |
//! | pade     | k1 + k2·ω              | \|e^(−jωT)·P(jω)/P(−jω) − 1\|           |
//! | smith    | ω·K                    | 2·sin(min(ωK, π)/2)                    |
//!
//! The paper's forms come from the small-angle step |e^(−jφ) − 1| ≈ |φ|; since
//! the chord is never longer than the arc they stay valid bounds. For pade two
//! lines are fitted: the paper's line above the phase error |φ(ω)| (which needs
//! k2 ≥ T and so is no better than neglecting the delay) and the tightest line
//! above the chord 2·|sin(φ/2)|.

use serde::Serialize;

use crate::design::Scenario;
use crate::model::pade::{PadeError, pade_denominator};
use crate::model::rational::Rational;
use crate::numeric::grid::log_grid;
use crate::numeric::optimize::{golden_max_log, golden_min};
use crate::synthesis::Synthesis;

/// Lowest frequency of the certificate grid, rad/s.
pub const GRID_OMEGA_MIN: f64 = 1e-4;
/// Highest frequency of the certificate grid, rad/s: past every roll-off of the paper's loops.
pub const GRID_OMEGA_MAX: f64 = 1e6;
/// Log grid density, points per decade.
pub const GRID_POINTS_PER_DECADE: f64 = 200.0;
/// The linear part of the grid resolves e^(−jωT): this much phase per step, rad.
pub const GRID_DELAY_PHASE_STEP: f64 = std::f64::consts::PI / 16.0;
/// The linear part of the grid stops here, rad/s (|T| has rolled off long before).
pub const GRID_LINEAR_MAX: f64 = 200.0;
/// How many of the largest local maxima of the grid are refined.
pub const REFINE_CANDIDATES: usize = 4;
/// Golden-section iterations of a local refinement (0.618^80 ≈ 2e-17 of the bracket).
pub const GOLDEN_ITERATIONS: usize = 80;
/// The paper's Padé line is searched for slopes k2 in [T, this·T].
pub const PADE_SLOPE_SPAN: f64 = 4.0;

/// The most points the linear part of the certificate grid may have.
///
/// Where the value comes from: time. The linear part has
/// `GRID_LINEAR_MAX·K/GRID_DELAY_PHASE_STEP` ≈ 1019·K points (K in s), and
/// the Padé certificate's two line fits pass over the grid about 170 times
/// (80 golden-section steps each, then the refinement): at 2^20 points, K ≈
/// 1029 s, `analyze` of a Padé design takes about 1.1 s (measured at K =
/// 1020 s) and each grid vector 8 MiB. The paper's K = 3 s needs 3056 points. (A `delay_bound` of 1e300
/// asked for more points than memory holds: a capacity-overflow panic.)
pub const MAX_CERTIFICATE_GRID_POINTS: usize = 1 << 20;

/// A problem computing a certificate.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CertificateError {
    /// The Padé model could not be formed.
    #[error(transparent)]
    Pade(#[from] PadeError),
    /// The delay is too long for the certificate grid to resolve.
    #[error(
        "the certificate grid resolving e^(−jωK) up to {GRID_LINEAR_MAX} rad/s for K = {delay:?} s (the delay bound, or the Padé model's delay) needs {points:.3e} points, above the limit of {max} (MAX_CERTIFICATE_GRID_POINTS: K ≤ {max_delay:.1} s)"
    )]
    GridTooLarge {
        /// The delay the grid resolves (K, or the Padé model's T), s.
        delay: f64,
        /// The points it would need.
        points: f64,
        /// [`MAX_CERTIFICATE_GRID_POINTS`].
        max: usize,
        /// The longest delay within the limit, s.
        max_delay: f64,
    },
}

impl CertificateError {
    /// True when the design's values are at fault (exit status 2): a delay
    /// beyond the grid's limit. The Padé model's errors are the design
    /// validation's to report first (false).
    pub fn is_invalid_input(&self) -> bool {
        matches!(self, CertificateError::GridTooLarge { .. })
    }
}

/// Paper or tight form.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Form {
    /// The bounds of the paper's section 3.
    Paper,
    /// The exact size of the uncertainty.
    Tight,
}

/// The scenario of a certificate.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Kind {
    /// Delay neglected in the design.
    Neglect,
    /// Padé model in the design.
    Pade,
    /// Smith predictor with a delay mismatch.
    Smith,
    /// The exact dead-time optimum with a delay error (its T is the real
    /// loop's, delay included: [`crate::analysis::exact_loop`]).
    Exact,
}

/// The uncertainty bound b(ω).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum Bound {
    /// b = ω·K (the arc of the paper).
    Arc {
        /// K, s (`delay_bound` in JSON, as everywhere).
        #[serde(rename = "delay_bound")]
        k: f64,
    },
    /// b = 2·sin(min(ωK, π)/2): the largest chord |e^(−jωτ) − 1| over τ ∈ [0, K].
    Chord {
        /// K, s (`delay_bound` in JSON, as everywhere).
        #[serde(rename = "delay_bound")]
        k: f64,
    },
    /// b = k1 + k2·ω.
    Line {
        /// k1.
        k1: f64,
        /// k2, s.
        k2: f64,
    },
    /// b = |e^(−jωT)·P(jω)/P(−jω) − 1|, the exact Padé residual.
    PadeResidual {
        /// Padé order n.
        order: usize,
        /// T, s: the delay the Padé model stands for, the certificate's
        /// `delay_bound` (so named in JSON).
        #[serde(rename = "delay_bound")]
        delay: f64,
    },
}

impl Bound {
    /// b(ω).
    pub fn eval(&self, omega: f64) -> f64 {
        match *self {
            Bound::Arc { k } => omega * k,
            Bound::Chord { k } => 2.0 * ((omega * k).min(std::f64::consts::PI) / 2.0).sin(),
            Bound::Line { k1, k2 } => k1 + k2 * omega,
            Bound::PadeResidual { order, delay } => {
                let p = pade_denominator(order, delay);
                let jw = num_complex::Complex64::new(0.0, omega);
                ((-jw * delay).exp() * p.eval_c(jw) / p.eval_c(-jw) - 1.0).norm()
            }
        }
    }
}

/// One fitted Padé line and its certificate margin.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Line {
    /// k1.
    pub k1: f64,
    /// k2, s.
    pub k2: f64,
    /// sup |T|·(k1 + k2·ω).
    pub margin: f64,
    /// Where the sup is, rad/s.
    pub worst_omega: f64,
}

/// The two lines of the paper's Padé certificate.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct PadeLines {
    /// The paper's form: a line above the phase error |φ(ω)|.
    pub phase: Line,
    /// The tightest line above the chord 2·|sin(φ(ω)/2)|.
    pub chord: Line,
    /// Which lines certify: "phase", "chord", "both" or "none".
    pub certifying: &'static str,
}

/// Both certificates of a design, the paper's and the tight one: the one
/// shape every JSON output uses (`"certificates": {"paper": …, "tight": …}`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Certificates {
    /// The paper's sufficient condition.
    pub paper: Certificate,
    /// The tight version.
    pub tight: Certificate,
}

impl Certificates {
    /// Both certificates of a synthesis.
    pub fn of(syn: &Synthesis) -> Result<Certificates, CertificateError> {
        Ok(Certificates {
            paper: certificate(syn, Form::Paper)?,
            tight: certificate(syn, Form::Tight)?,
        })
    }

    /// The two, paper first.
    pub fn both(&self) -> [Certificate; 2] {
        [self.paper, self.tight]
    }
}

/// A certificate: holds / margin / worst frequency.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Certificate {
    /// The scenario.
    pub kind: Kind,
    /// Paper or tight.
    pub form: Form,
    /// margin < 1.
    pub holds: bool,
    /// sup_ω |T(jω)|·b(ω).
    pub margin: f64,
    /// The ω of the sup, rad/s.
    pub worst_omega: f64,
    /// K, s (neglect, smith), or the Padé model's T.
    pub delay_bound: f64,
    /// True when the certified set contains the real loop: K ≥ the loop's
    /// delay (the plant's plus `transport_delay`) for neglect, K ≥ |loop
    /// delay − model_delay| for smith, for pade when there is no transport
    /// delay (its certificate is of the modelled delay). A
    /// certificate that holds says nothing about a real loop outside it.
    pub covers_true_delay: bool,
    /// k1 of the line used (pade, paper form).
    pub k1: Option<f64>,
    /// k2 of the line used (pade, paper form), s.
    pub k2: Option<f64>,
    /// Both Padé lines (pade, paper form).
    pub pade_lines: Option<PadeLines>,
    /// The bound b(ω) the margin was computed with.
    pub bound: Bound,
}

/// The unwrapped Padé phase error φ(ω) = −ωT + 2·arg P(jω), rad, where
/// the [n/n] approximant is P(−s)/P(s). Each root r of the Hurwitz P adds a
/// continuous atan2(ω − Im r, −Re r), so no unwrapping is needed.
pub fn pade_phase_error(order: usize, delay: f64, omega: f64) -> f64 {
    let p = pade_denominator(order, delay);
    if delay == 0.0 {
        return 0.0;
    }
    let arg_p: f64 = p.roots().iter().map(|r| (omega - r.im).atan2(-r.re)).sum();
    -omega * delay + 2.0 * arg_p
}

/// The certificate grid: log spaced, plus a linear part that resolves a delay
/// of `delay` s, plus the given extra points (kinks of b). Its size is checked
/// before anything is allocated: at most [`MAX_CERTIFICATE_GRID_POINTS`] in
/// the linear part.
pub fn certificate_grid(delay: f64, extra: &[f64]) -> Result<Vec<f64>, CertificateError> {
    let linear = if delay > 0.0 {
        // In f64: a huge delay gives a huge (or infinite) count, not a wrap.
        let step = GRID_DELAY_PHASE_STEP / delay;
        let points = (GRID_LINEAR_MAX / step).ceil();
        if points > MAX_CERTIFICATE_GRID_POINTS as f64 {
            return Err(CertificateError::GridTooLarge {
                delay,
                points,
                max: MAX_CERTIFICATE_GRID_POINTS,
                max_delay: MAX_CERTIFICATE_GRID_POINTS as f64 * GRID_DELAY_PHASE_STEP
                    / GRID_LINEAR_MAX,
            });
        }
        Some((step, points as usize))
    } else {
        None
    };
    let mut g = log_grid(GRID_OMEGA_MIN, GRID_OMEGA_MAX, GRID_POINTS_PER_DECADE);
    if let Some((step, n)) = linear {
        g.extend((1..=n).map(|i| i as f64 * step));
    }
    g.extend(extra.iter().copied().filter(|w| w.is_finite() && *w > 0.0));
    g.sort_by(f64::total_cmp);
    g.dedup();
    Ok(g)
}

/// sup of `f` over ω > 0: the grid maximum, with the largest local maxima
/// refined by golden section in log ω. Returns (sup, argmax).
pub fn sup_over_omega<F: Fn(f64) -> f64>(f: &F, grid: &[f64]) -> (f64, f64) {
    let vals: Vec<f64> = grid.iter().map(|&w| f(w)).collect();
    sup_from_values(f, grid, &vals)
}

fn sup_from_values<F: Fn(f64) -> f64>(f: &F, grid: &[f64], vals: &[f64]) -> (f64, f64) {
    let n = grid.len();
    let mut peaks: Vec<usize> = (0..n)
        .filter(|&i| {
            let left = i == 0 || vals[i] >= vals[i - 1];
            let right = i + 1 == n || vals[i] >= vals[i + 1];
            left && right
        })
        .collect();
    peaks.sort_by(|&a, &b| vals[b].total_cmp(&vals[a]));
    peaks.truncate(REFINE_CANDIDATES);
    let mut best = (f64::NEG_INFINITY, grid[0]);
    for &i in &peaks {
        if vals[i] > best.0 {
            best = (vals[i], grid[i]);
        }
        let lo = grid[i.saturating_sub(1)];
        let hi = grid[(i + 1).min(n - 1)];
        if hi > lo {
            let (w, v) = golden_max_log(f, lo, hi, GOLDEN_ITERATIONS);
            if v > best.0 {
                best = (v, w);
            }
        }
    }
    best
}

/// The complementary sensitivity T = G0·C0/(1 + G0·C0) of the design loop.
pub fn complementary_sensitivity(syn: &Synthesis) -> Rational {
    syn.g0.mul(&syn.controller).complementary()
}

/// The certificate margin sup |T(jω)|·b(ω) for a given bound.
pub fn margin_for(t: &Rational, bound: &Bound, grid: &[f64]) -> (f64, f64) {
    sup_over_omega(&|w: f64| t.eval_jw(w).norm() * bound.eval(w), grid)
}

/// The tightest line k1 + k2·ω above `c(ω)` (k1 ≥ 0) for slopes in
/// [k2_lo, k2_hi] that minimises sup |T|·(k1 + k2·ω).
fn fit_line<C: Fn(f64) -> f64>(
    c: &C,
    t_mag: &dyn Fn(f64) -> f64,
    grid: &[f64],
    k2_lo: f64,
    k2_hi: f64,
) -> Line {
    let cv: Vec<f64> = grid.iter().map(|&w| c(w)).collect();
    let tv: Vec<f64> = grid.iter().map(|&w| t_mag(w)).collect();
    let k1_of = |k2: f64| {
        let gap: Vec<f64> = grid.iter().zip(&cv).map(|(w, c)| c - k2 * w).collect();
        let (s, _) = sup_from_values(&|w: f64| c(w) - k2 * w, grid, &gap);
        s.max(0.0)
    };
    // Grid-only margin for the search; refined once at the end.
    let coarse = |k2: f64| {
        let k1 = k1_of(k2);
        grid.iter()
            .zip(&tv)
            .map(|(w, t)| t * (k1 + k2 * w))
            .fold(0.0, f64::max)
    };
    let k2 = golden_min(&coarse, k2_lo, k2_hi, GOLDEN_ITERATIONS);
    let k1 = k1_of(k2);
    let (margin, worst_omega) = sup_over_omega(&|w: f64| t_mag(w) * (k1 + k2 * w), grid);
    Line {
        k1,
        k2,
        margin,
        worst_omega,
    }
}

/// The certificate of a synthesis in the given form.
pub fn certificate(syn: &Synthesis, form: Form) -> Result<Certificate, CertificateError> {
    let p = &syn.problem;
    let t = complementary_sensitivity(syn);
    let t_mag = |w: f64| t.eval_jw(w).norm();
    let (kind, delay_bound) = match p.scenario {
        Scenario::Neglect { delay_bound } => (Kind::Neglect, delay_bound),
        Scenario::Smith { delay_bound, .. } => (Kind::Smith, delay_bound),
        Scenario::Pade { .. } => (Kind::Pade, p.plant.delay),
        Scenario::Exact { delay_bound } => (Kind::Exact, delay_bound),
    };
    let covers_true_delay = match p.scenario {
        Scenario::Neglect { delay_bound } => delay_bound >= p.plant.loop_delay(),
        Scenario::Smith {
            model_delay,
            delay_bound,
        } => delay_bound >= (p.plant.loop_delay() - model_delay).abs(),
        // The Padé certificate is of the modelled delay; a transport delay
        // outside it is the delay margin's to cover.
        Scenario::Pade { .. } => p.plant.transport_delay == 0.0,
        // The exact design's certificate is of the real loop itself (exact_loop.rs).
        Scenario::Exact { .. } => true,
    };
    let finish = |bound: Bound, margin: f64, worst_omega: f64, lines: Option<PadeLines>| {
        let (k1, k2) = match bound {
            Bound::Line { k1, k2 } => (Some(k1), Some(k2)),
            _ => (None, None),
        };
        Certificate {
            kind,
            form,
            holds: margin < 1.0,
            margin,
            worst_omega,
            delay_bound,
            covers_true_delay,
            k1,
            k2,
            pade_lines: lines,
            bound,
        }
    };
    match (kind, form) {
        (Kind::Neglect | Kind::Smith | Kind::Exact, _) => {
            let k = delay_bound;
            let bound = match form {
                Form::Paper => Bound::Arc { k },
                Form::Tight => Bound::Chord { k },
            };
            let kink = if k > 0.0 {
                std::f64::consts::PI / k
            } else {
                0.0
            };
            let grid = certificate_grid(k, &[kink])?;
            let (m, w) = margin_for(&t, &bound, &grid);
            Ok(finish(bound, m, w, None))
        }
        (Kind::Pade, _) => {
            let Scenario::Pade { order, .. } = p.scenario else {
                unreachable!("kind is pade")
            };
            // Validates the order and the delay.
            crate::model::pade::pade(order, p.plant.delay)?;
            let big_t = p.plant.delay;
            let grid = certificate_grid(big_t, &[])?;
            match form {
                Form::Tight => {
                    let bound = Bound::PadeResidual {
                        order,
                        delay: big_t,
                    };
                    let (m, w) = margin_for(&t, &bound, &grid);
                    Ok(finish(bound, m, w, None))
                }
                Form::Paper => {
                    let p = pade_denominator(order, big_t);
                    let roots = p.roots();
                    let phi = |w: f64| {
                        let arg_p: f64 = roots.iter().map(|r| (w - r.im).atan2(-r.re)).sum();
                        (-w * big_t + 2.0 * arg_p).abs()
                    };
                    let chord = |w: f64| 2.0 * (phi(w) / 2.0).sin().abs();
                    let phase = fit_line(
                        &phi,
                        &t_mag,
                        &grid,
                        big_t,
                        PADE_SLOPE_SPAN * big_t.max(1e-12),
                    );
                    let chord = fit_line(&chord, &t_mag, &grid, 0.0, big_t);
                    let certifying = match (phase.margin < 1.0, chord.margin < 1.0) {
                        (true, true) => "both",
                        (true, false) => "phase",
                        (false, true) => "chord",
                        (false, false) => "none",
                    };
                    let best = if chord.margin < phase.margin {
                        chord
                    } else {
                        phase
                    };
                    let lines = PadeLines {
                        phase,
                        chord,
                        certifying,
                    };
                    Ok(finish(
                        Bound::Line {
                            k1: best.k1,
                            k2: best.k2,
                        },
                        best.margin,
                        best.worst_omega,
                        Some(lines),
                    ))
                }
            }
        }
    }
}
