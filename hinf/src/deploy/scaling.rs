//! The signal ranges of the deployed loop, which size the Q31 full scales.
//!
//! The law's input full scale must hold every signal the Q31 law converts or
//! forms in input units: r, y, the law's input `e = r − y − (ŷ − ŷ_d)` and
//! the Smith model's outputs. They are bounded by the **closed loop** the law
//! runs in, which is stable whatever the plant (integrating or unstable plants
//! included), never by an open-loop norm (the impulse response of `1/s` or of
//! `1/(s − 0.1)` has no finite ℓ1 norm).
//!
//! With `h` the impulse response of the sampled loop with the true delay from
//! the reference (or from a disturbance at the plant input) to a signal, that
//! signal's peak is at most `‖h_r‖₁·|r|max + ‖h_d‖₁·|d|max` for *any*
//! reference and disturbance within those amplitudes (a worst-case bound, not
//! a step's peak). The amplitudes are the design's `[sim] reference` and, for
//! the disturbance, `max(|load_step|, |u_min|, |u_max|)`: a larger input
//! disturbance than the actuator can cancel cannot be rejected at all.
//! For a stable plant, y is also bounded by what the actuator can drive
//! through it, `‖g‖₁·|u|max` (g the sampled plant's impulse response); the
//! smaller of the two bounds is used, so stable plants keep the open-loop
//! sizing where it is tighter, and integrating or unstable ones (‖g‖₁ = ∞)
//! get the closed-loop one. A Smith model's outputs are bounded by what u can
//! drive through them: `‖G0‖₁·|u|max` each (stable G0).

use serde::Serialize;

use crate::deploy::discretise::{Discrete, DiscretiseError, Lagged, ZTf, loop_terms};
use crate::design::Design;

/// The loop's impulse responses are summed in windows of this many samples …
const TAIL_WINDOW: usize = 4096;
/// … until a whole window adds less than this share of every sum (the tail
/// of a geometrically decaying response beyond it is smaller still).
const TAIL_REL_TOL: f64 = 1e-12;
/// At most this many samples (an ℓ1 norm that has not converged by then is
/// a loop too slow or too close to instability to size from: an error).
pub const MAX_LOOP_SAMPLES: usize = 20_000_000;

/// Why the loop's signal ranges could not be computed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ScalingError {
    /// Building the loop's terms failed.
    #[error(transparent)]
    Discretise(#[from] DiscretiseError),
    /// A closed-loop impulse response did not decay.
    #[error(
        "the closed loop's impulse response from {input} to {signal} has not decayed after \
         {samples} samples (ℓ1 sum {sum:.3e}), so its signal range cannot size the Q31 full \
         scale: the loop is unstable or far too slow for ts (raise ts or speed up the loop)"
    )]
    NotDecaying {
        /// "the reference" or "the input disturbance".
        input: &'static str,
        /// Which signal.
        signal: &'static str,
        /// Samples summed.
        samples: usize,
        /// The sum so far.
        sum: f64,
    },
}

/// ℓ1 norms of the closed loop's impulse responses to one signal.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Gains {
    /// From the reference r.
    pub from_reference: f64,
    /// From a disturbance at the plant input.
    pub from_disturbance: f64,
}

impl Gains {
    /// The peak bound for amplitudes `r` and `d`.
    pub fn bound(&self, r: f64, d: f64) -> f64 {
        self.from_reference * r.abs() + self.from_disturbance * d.abs()
    }
}

/// The deployed loop's signal ranges (physical units) and the ℓ1 gains behind them.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct LoopRanges {
    /// The reference amplitude, `|[sim] reference|`.
    pub reference: f64,
    /// The disturbance amplitude at the plant input: `max(|load_step|, |u_min|, |u_max|)`.
    pub disturbance: f64,
    /// y.
    pub y: Gains,
    /// The law's input e = r − y − (ŷ − ŷ_d).
    pub e: Gains,
    /// u.
    pub u: Gains,
    /// The Smith correction ŷ − ŷ_d (zero without a model).
    pub correction: Gains,
    /// ‖G0‖₁·|u|max: the bound on each Smith model output (0 without a model).
    pub model_output: f64,
    /// ‖g‖₁·|u|max: what the actuator can drive through the plant (∞, shown
    /// as `null` in JSON, for an integrating or unstable plant).
    pub open_loop_y: f64,
    /// The bound on |y| used: the smaller of the closed-loop and open-loop ones.
    pub y_peak: f64,
    /// The bound on |e| used: the closed-loop one, at most |r| + `y_peak`.
    pub e_peak: f64,
    /// The bound on |ŷ − ŷ_d| used: the closed-loop one, at most what u can
    /// drive through the correction open loop (0 without a model).
    pub correction_peak: f64,
    /// The largest signal the law carries in input units: the maximum of
    /// |r|, y, e, ŷ − ŷ_d and the model outputs.
    pub input_peak: f64,
}

/// A Lagged term as a causal difference equation on its own input history.
struct Filter {
    b: Vec<f64>,
    a: Vec<f64>,
    lag: usize,
    sign: f64,
    /// Inputs, newest first (lag + order + 1 of them).
    x: std::collections::VecDeque<f64>,
    /// Outputs of the rational part, newest first.
    y: std::collections::VecDeque<f64>,
}

impl Filter {
    fn new(t: &Lagged) -> Filter {
        Filter::of(&t.tf, t.lag, t.sign)
    }

    fn of(tf: &ZTf, lag: usize, sign: f64) -> Filter {
        let (b, a) = tf.difference_equation();
        let n = a.len();
        Filter {
            b,
            a,
            lag,
            sign,
            x: std::iter::repeat_n(0.0, lag + n).collect(),
            y: std::iter::repeat_n(0.0, n).collect(),
        }
    }

    /// The output at k from the inputs before k (strictly proper overall:
    /// `b[0] = 0` or a lag of at least one sample).
    fn output(&self) -> f64 {
        // x[0] is the newest input, x[i] the input i samples before k − 1.
        let mut acc = 0.0;
        for (i, &bi) in self.b.iter().enumerate().skip(1) {
            acc += bi * self.x[self.lag + i - 1];
        }
        if self.lag > 0 {
            acc += self.b[0] * self.x[self.lag - 1];
        }
        for (i, &ai) in self.a.iter().enumerate().skip(1) {
            acc -= ai * self.y[i - 1];
        }
        acc
    }

    /// Take input v[k] after reading the output at k (`out` = that output
    /// before the sign).
    fn push(&mut self, v: f64, out: f64) {
        self.x.push_front(v);
        self.x.pop_back();
        self.y.push_front(out);
        self.y.pop_back();
    }
}

/// A causal controller `C(z)` (proper) as a difference equation.
struct Law {
    b: Vec<f64>,
    a: Vec<f64>,
    x: std::collections::VecDeque<f64>,
    y: std::collections::VecDeque<f64>,
}

impl Law {
    fn new(tf: &ZTf) -> Law {
        let (b, a) = tf.difference_equation();
        let n = a.len();
        Law {
            b,
            a,
            x: std::iter::repeat_n(0.0, n).collect(),
            y: std::iter::repeat_n(0.0, n).collect(),
        }
    }

    fn step(&mut self, e: f64) -> f64 {
        self.x.push_front(e);
        self.x.pop_back();
        let mut acc = 0.0;
        for (i, &bi) in self.b.iter().enumerate() {
            acc += bi * self.x[i];
        }
        for (i, &ai) in self.a.iter().enumerate().skip(1) {
            acc -= ai * self.y[i - 1];
        }
        self.y.push_front(acc);
        self.y.pop_back();
        acc
    }
}

/// Running ℓ1 sums of the four signals of one run.
#[derive(Default)]
struct Sums {
    total: [f64; 4],
    window: [f64; 4],
}

const SIGNALS: [&str; 4] = ["y", "e", "u", "the Smith correction ŷ − ŷ_d"];

/// The ℓ1 norms from an impulse at the reference (`at_reference`) or at the
/// plant input to y, e, u and the Smith correction, of the sampled loop with
/// the true delay.
fn impulse_l1(
    law: &Discrete,
    terms: &[Lagged],
    at_reference: bool,
) -> Result<[f64; 4], ScalingError> {
    let mut controller = Law::new(&law.controller);
    let mut plant = Filter::new(&terms[0]);
    let mut corrections: Vec<Filter> = terms[1..].iter().map(Filter::new).collect();
    let mut sums = Sums::default();
    let input = if at_reference {
        "the reference"
    } else {
        "the input disturbance"
    };
    for k in 0..MAX_LOOP_SAMPLES {
        let impulse = if k == 0 { 1.0 } else { 0.0 };
        let (r, d) = if at_reference {
            (impulse, 0.0)
        } else {
            (0.0, impulse)
        };
        let y_raw = plant.output();
        let y = plant.sign * y_raw;
        let c_raw: Vec<f64> = corrections.iter().map(Filter::output).collect();
        let correction: f64 = corrections
            .iter()
            .zip(&c_raw)
            .map(|(f, c)| f.sign * c)
            .sum();
        let e = r - y - correction;
        let u = controller.step(e);
        plant.push(u + d, y_raw);
        for (f, c) in corrections.iter_mut().zip(c_raw) {
            f.push(u, c);
        }
        for (i, v) in [y, e, u, correction].into_iter().enumerate() {
            sums.total[i] += v.abs();
            sums.window[i] += v.abs();
        }
        if (k + 1) % TAIL_WINDOW == 0 {
            let settled = (0..4)
                .all(|i| sums.window[i] <= TAIL_REL_TOL * sums.total[i].max(f64::MIN_POSITIVE));
            let finite = sums.total.iter().all(|s| s.is_finite());
            if settled && finite {
                return Ok(sums.total);
            }
            if !finite {
                break;
            }
            sums.window = [0.0; 4];
        }
    }
    let worst = (0..4)
        .max_by(|&i, &j| {
            (sums.window[i] / sums.total[i])
                .partial_cmp(&(sums.window[j] / sums.total[j]))
                .unwrap_or(std::cmp::Ordering::Equal)
        })
        .unwrap_or(0);
    Err(ScalingError::NotDecaying {
        input,
        signal: SIGNALS[worst],
        samples: MAX_LOOP_SAMPLES,
        sum: sums.total[worst],
    })
}

/// ‖G0‖₁ of a stable discrete model (∞ with a pole on or outside the unit
/// circle); the lag of a plant term does not change it.
fn model_l1(g0: &ZTf) -> f64 {
    if g0.poles.iter().any(|p| p.norm() >= 1.0) {
        return f64::INFINITY;
    }
    // One sample of lag (which leaves the ℓ1 norm alone) lets b0 ≠ 0 in.
    let mut f = Filter::of(g0, 1, 1.0);
    let (mut total, mut window) = (0.0, 0.0);
    for k in 0..MAX_LOOP_SAMPLES {
        let out = f.output();
        f.push(if k == 0 { 1.0 } else { 0.0 }, out);
        total += out.abs();
        window += out.abs();
        if (k + 1) % TAIL_WINDOW == 0 {
            if window <= TAIL_REL_TOL * total.max(f64::MIN_POSITIVE) {
                return total;
            }
            window = 0.0;
        }
    }
    f64::INFINITY
}

/// ‖Σ corrections‖₁: the ℓ1 norm of the Smith correction ŷ − ŷ_d as a
/// function of u, open loop (∞ when it does not decay, as for a model with
/// a pole outside the unit circle; finite for an integrating one, whose
/// correction is a window of the last samples of u).
fn correction_l1(terms: &[Lagged]) -> f64 {
    if terms.is_empty() {
        return 0.0;
    }
    let mut filters: Vec<Filter> = terms.iter().map(Filter::new).collect();
    let (mut total, mut window) = (0.0, 0.0);
    for k in 0..MAX_LOOP_SAMPLES {
        let raw: Vec<f64> = filters.iter().map(Filter::output).collect();
        let out: f64 = filters.iter().zip(&raw).map(|(f, c)| f.sign * c).sum();
        let u = if k == 0 { 1.0 } else { 0.0 };
        for (f, c) in filters.iter_mut().zip(raw) {
            f.push(u, c);
        }
        total += out.abs();
        window += out.abs();
        if (k + 1) % TAIL_WINDOW == 0 {
            if !total.is_finite() {
                return f64::INFINITY;
            }
            if window <= TAIL_REL_TOL * total.max(f64::MIN_POSITIVE) {
                return total;
            }
            window = 0.0;
        }
    }
    f64::INFINITY
}

/// The signal ranges of `design`'s deployed loop with the law `law` (see the module docs).
pub fn loop_ranges(design: &Design, law: &Discrete) -> Result<LoopRanges, ScalingError> {
    let terms = loop_terms(
        design,
        law.smith.as_ref(),
        design.problem.plant.loop_delay(),
    )?;
    let from_r = impulse_l1(law, &terms, true)?;
    let from_d = impulse_l1(law, &terms, false)?;
    let gains = |i: usize| Gains {
        from_reference: from_r[i],
        from_disturbance: from_d[i],
    };
    let rt = &design.deploy.runtime;
    let u_abs = rt.u_min.abs().max(rt.u_max.abs());
    let reference = design.sim.reference.abs();
    let disturbance = design.sim.load_step.abs().max(u_abs);
    let model_output = match &law.smith {
        Some(m) => model_l1(&m.g0) * u_abs,
        None => 0.0,
    };
    let (y, e, u, correction) = (gains(0), gains(1), gains(2), gains(3));
    let open_loop_y = model_l1(&terms[0].tf) * u_abs;
    let y_peak = y.bound(reference, disturbance).min(open_loop_y);
    let e_peak = e.bound(reference, disturbance).min(reference + y_peak);
    let open_loop_correction = correction_l1(&terms[1..]) * u_abs;
    let correction_peak = correction
        .bound(reference, disturbance)
        .min(open_loop_correction);
    let input_peak = [reference, y_peak, e_peak, correction_peak, model_output]
        .into_iter()
        .fold(0.0, f64::max);
    Ok(LoopRanges {
        reference,
        disturbance,
        y,
        e,
        u,
        correction,
        model_output,
        open_loop_y,
        y_peak,
        e_peak,
        correction_peak,
        input_peak,
    })
}
