//! The continuous step response of a loop whose controller has a
//! finite-memory block: the exact design's `K = M̃/(1 + Π + e^(−sT)·R_d)`
//! on the real plant `G0·e^(−sτ)` (docs/exact-dead-time.md §11).
//!
//! Every signal is represented by its samples on a fine grid `t = k·h`,
//! `h = T/n`, and is linear between them (a jump only at t = 0, where the
//! signals start from rest). On that representation every part is exact:
//! the rational parts (plant, M̃, R_d) are stepped by their first-order-hold
//! discretisation (the exact response to an input linear over the step,
//! from one matrix exponential each), the plant's delay τ = (N + f)·h by
//! splitting the step at the kink of the delayed input, and Π by the exact
//! integrals of its impulse response `h(σ) = C·e^(A(σ−T))·B` against the
//! hat functions of the samples (as [`crate::deploy::exact_law`] does with
//! rectangles). No quadrature samples h, and Π is never realised with the
//! unstable A itself. The scheme is explicit because the plant's delay is
//! at least one step: y at (k+1)·h needs u only up to (k+1)·h − τ ≤ k·h;
//! the current sample of x enters Π with the weight of its own half-hat,
//! an algebraic loop solved exactly as eq. (36). The error is that of
//! linear interpolation of smooth signals, O(h²).
//!
//! The same stepper runs a rational controller (no Π, no delayed
//! feedback), which is how it is checked against
//! [`mod@crate::analysis::simulate`]. It returns the same [`SimResult`] as that
//! simulation, on the design's `[sim]` grid `t = k·dt` (linear
//! interpolation of the internal samples).

use nalgebra::{DMatrix, DVector};
use num_complex::Complex64;

use crate::analysis::metrics::{LoadStep, divergence_limit, sample_diverged, step_metrics};
use crate::analysis::simulate::{SimError, SimOptions, SimResult, run_samples};
use crate::deploy::exact_law::MAX_DC_CORRECTION;
use crate::design::SimSpec;
use crate::exact::structure::FiniteMemory;
use crate::model::rational::Rational;
use crate::sim::plant::{ContinuousModel, DELAY_INTEGER_TOL};
use crate::synthesis::designed::ExactSynthesis;

/// The least internal steps per window T of Π: with signals linear over a
/// step the error is O(h²), and 200 steps keep it below 1e-5 of the step's
/// amplitude on the paper's design (measured against the frequency-domain
/// inversion in `hinf/tests/analysis/analysis_exact_step.rs`).
pub const MIN_STEPS_PER_WINDOW: usize = 200;

/// The least internal steps per time constant 1/|p| of the fastest pole of
/// the plant and the rational parts: linear interpolation resolves a mode
/// to O((h·|p|)²) = 4e-4 relative.
pub const STEPS_PER_TIME_CONSTANT: f64 = 50.0;

/// Why the exact loop's step response could not be computed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ExactStepError {
    /// The run's settings (dt, t_end, reference, load, sample limit) or a part
    /// that cannot be realised.
    #[error(transparent)]
    Sim(#[from] SimError),
    /// The plant's delay is shorter than the internal step: the plant could
    /// not be stepped explicitly.
    #[error(
        "the plant delay τ = {delay} s must be > 0 and at least the internal step h = {step} s (the stepper needs u only up to t + h − τ ≤ t)"
    )]
    DelayBelowStep {
        /// The loop's delay τ, s.
        delay: f64,
        /// The internal step h, s.
        step: f64,
    },
    /// Π's window or the delayed feedback's delay is not a whole number of
    /// internal steps (or is shorter than one).
    #[error("{what} = {delay} s is not a whole number ≥ 1 of internal steps h = {step} s")]
    OffGrid {
        /// Which delay.
        what: &'static str,
        /// Its value, s.
        delay: f64,
        /// The internal step, s.
        step: f64,
    },
    /// `1 + Π(0) + R_d(0)` (K's integrator) is off by more than rounding.
    #[error(
        "K's integrator: 1 + Π(0) + R_d(0) needs a relative change {correction:e} of R_d's gain, above {MAX_DC_CORRECTION:e}"
    )]
    Integrator {
        /// The relative change of R_d's gain that would place it.
        correction: f64,
    },
    /// The internal step is not a positive finite number.
    #[error("internal step h = {0} s must be finite and > 0")]
    Step(f64),
}

impl ExactStepError {
    /// True when the design's settings are at fault (exit status 2), false
    /// for a numerical failure.
    pub fn is_invalid_input(&self) -> bool {
        match self {
            ExactStepError::Sim(e) => !matches!(e, SimError::Realisation { .. }),
            ExactStepError::DelayBelowStep { .. }
            | ExactStepError::OffGrid { .. }
            | ExactStepError::Step(_) => true,
            ExactStepError::Integrator { .. } => false,
        }
    }
}

/// The loop the stepper runs: `e = r − y`, `x = e − Π(x) − e^(−sT_R)·R(x)`,
/// `u = F(x)`, `y = G0·e^(−sτ)·(u + load)`.
#[derive(Clone, Debug, PartialEq)]
pub struct DistributedLoop {
    /// G0 = B/A, strictly proper.
    pub plant: Rational,
    /// The loop's true delay τ, s.
    pub delay: f64,
    /// F, from x to u (M̃, or a rational controller C0), proper.
    pub forward: Rational,
    /// Π, the finite-memory block (absent for a rational controller).
    pub window: Option<FiniteMemory>,
    /// R and its delay T_R, s (absent for a rational controller).
    pub delayed_feedback: Option<(Rational, f64)>,
}

impl DistributedLoop {
    /// The real loop of an exact design, the structure's M̃, R_d and Π as
    /// they are (in controllable canonical form: the stepper evaluates
    /// their transfer functions, not their roots, so the near pole-zero
    /// cancellations that the deployed law reduces first do no harm here;
    /// the law's balanced reduction of M̃ moved its response by 5e-5
    /// relative on fig5-exact, measured, which this step response would
    /// inherit). R_d's gain is corrected to place K's integrator,
    /// `1 + Π(0) + R_d(0) = 0`, to rounding, as the deployed law does (§9).
    pub fn of_exact(syn: &ExactSynthesis) -> Result<Self, ExactStepError> {
        let k = &syn.controller;
        let zero = Complex64::new(0.0, 0.0);
        let mut rd = k.delayed_feedback.clone();
        let pi0 = k.finite_memory.eval(zero).re;
        let correction = -(1.0 + pi0) / rd.eval_c(zero).re - 1.0;
        if correction.is_nan() || correction.abs() > MAX_DC_CORRECTION {
            return Err(ExactStepError::Integrator { correction });
        }
        rd.num = rd.num.scale(1.0 + correction);
        Ok(DistributedLoop {
            plant: syn.g0.clone(),
            delay: syn.problem.plant.loop_delay(),
            forward: k.forward.clone(),
            window: Some(k.finite_memory.clone()),
            delayed_feedback: Some((rd, k.delay)),
        })
    }

    /// A rational controller `C0` on `plant·e^(−s·delay)`.
    pub fn rational(plant: Rational, delay: f64, controller: Rational) -> Self {
        DistributedLoop {
            plant,
            delay,
            forward: controller,
            window: None,
            delayed_feedback: None,
        }
    }

    /// The internal step for an output grid `dt`: the largest `h ≤ dt` with
    /// at least [`MIN_STEPS_PER_WINDOW`] steps in Π's window,
    /// [`STEPS_PER_TIME_CONSTANT`] per time constant of the fastest pole,
    /// `h ≤ τ`, and the window (or the delayed feedback's delay) a whole
    /// number of steps.
    pub fn internal_step(&self, dt: f64) -> f64 {
        let mut poles: Vec<Complex64> = self.plant.poles();
        poles.extend(self.forward.poles());
        let mut h = dt;
        if let Some((r, t)) = &self.delayed_feedback {
            poles.extend(r.poles());
            h = h.min(*t);
        }
        let fastest = poles.iter().map(|p| p.norm()).fold(0.0, f64::max);
        if fastest > 0.0 {
            h = h.min(1.0 / (STEPS_PER_TIME_CONSTANT * fastest));
        }
        if self.delay > 0.0 {
            h = h.min(self.delay);
        }
        let base = self
            .window
            .as_ref()
            .map(|w| w.delay)
            .or(self.delayed_feedback.as_ref().map(|(_, t)| *t));
        match base {
            Some(t) if t > 0.0 => {
                let n = ((t / h) * (1.0 - DELAY_INTEGER_TOL))
                    .ceil()
                    .max(MIN_STEPS_PER_WINDOW as f64);
                t / n
            }
            _ => dt / (dt / h * (1.0 - DELAY_INTEGER_TOL)).ceil(),
        }
    }
}

/// A rational part stepped by its first-order hold: `z⁺ = Φz + Γ₀v₀ +
/// Γ₁(v₁ − v₀)` for an input going linearly from v₀ to v₁ over the step.
#[derive(Clone, Debug)]
struct Foh {
    phi: DMatrix<f64>,
    gamma0: DVector<f64>,
    gamma1: DVector<f64>,
}

impl Foh {
    /// From one exponential of `[[A·Δ, B·Δ, 0], [0, 0, 1], [0, 0, 0]]`:
    /// its column n is `∫₀^Δ e^(Aσ)B dσ`, its column n + 1
    /// `∫₀^Δ e^(Aσ)B(1 − σ/Δ) dσ`, the weight of the input's rise.
    fn new(m: &ContinuousModel, delta: f64) -> Foh {
        let n = m.order();
        let mut big = DMatrix::zeros(n + 2, n + 2);
        big.view_mut((0, 0), (n, n)).copy_from(&(&m.a * delta));
        big.view_mut((0, n), (n, 1)).copy_from(&(&m.b * delta));
        big[(n, n + 1)] = 1.0;
        let e = big.exp();
        Foh {
            phi: e.view((0, 0), (n, n)).into_owned(),
            gamma0: e.view((0, n), (n, 1)).column(0).into_owned(),
            gamma1: e.view((0, n + 1), (n, 1)).column(0).into_owned(),
        }
    }

    fn step(&self, z: &DVector<f64>, v0: f64, v1: f64) -> DVector<f64> {
        &self.phi * z + &self.gamma0 * v0 + &self.gamma1 * (v1 - v0)
    }
}

/// A rational part with its state.
struct Part {
    model: ContinuousModel,
    foh: Foh,
    z: DVector<f64>,
}

impl Part {
    fn new(g: &Rational, what: &'static str, strictly: bool, h: f64) -> Result<Self, SimError> {
        let realisation = |need| SimError::Realisation {
            what,
            need,
            num: g.num.degree(),
            den: g.den.degree(),
        };
        let model = ContinuousModel::from_rational(g, what).map_err(|e| match e {
            crate::sim::plant::PlantError::BadPolynomial { .. } => SimError::NotFinite(what),
            _ => realisation("proper"),
        })?;
        if strictly && model.d != 0.0 {
            return Err(realisation("strictly proper"));
        }
        let foh = Foh::new(&model, h);
        let z = DVector::zeros(model.order());
        Ok(Part { model, foh, z })
    }

    fn output(&self, v: f64) -> f64 {
        self.model.c.dot(&self.z) + self.model.d * v
    }
}

/// Π's weights for signals linear between the samples of step h: sample
/// `x[k−i]` (at σ = i·h in the window) has the weight `older[i]` of its
/// hat's half toward older times, `σ ∈ (ih, (i+1)h)`, and `newer[i]` of the
/// half toward newer times, `σ ∈ ((i−1)h, ih)`; both exact integrals of
/// `h(σ)` against the hat, `n + 1` each for a window of n steps.
#[derive(Clone, Debug, PartialEq)]
pub struct HatTaps {
    /// The half toward older times (`older[n] = 0`).
    pub older: Vec<f64>,
    /// The half toward newer times (`newer[0] = 0`).
    pub newer: Vec<f64>,
}

impl HatTaps {
    /// The taps of `fm` for `n` steps of `fm.delay / n`. On the interval
    /// `(ih, (i+1)h)` the block's state is `s_i = e^(A(ih − T))·B`,
    /// propagated from the nearer end of the window (from `e^(−AT)B` at
    /// σ = 0, from B at σ = T, so it grows over at most T/2) and
    /// `∫₀^h e^(Aτ)·φ(τ) dτ` comes from one exponential of
    /// `[[A·h, I·h, 0], [0, 0, I], [0, 0, 0]]`.
    pub fn new(fm: &FiniteMemory, n: usize) -> HatTaps {
        let h = fm.delay / n as f64;
        let m = fm.a.nrows();
        let mut big = DMatrix::zeros(3 * m, 3 * m);
        big.view_mut((0, 0), (m, m)).copy_from(&(&fm.a * h));
        big.view_mut((0, m), (m, m))
            .copy_from(&(DMatrix::<f64>::identity(m, m) * h));
        big.view_mut((m, 2 * m), (m, m))
            .copy_from(&DMatrix::<f64>::identity(m, m));
        let e = big.exp();
        // ∫₀^h e^(Aτ) dτ and ∫₀^h e^(Aτ)(1 − τ/h) dτ.
        let g0 = e.view((0, m), (m, m)).into_owned();
        let g_fall = e.view((0, 2 * m), (m, m)).into_owned();
        let c_fall = g_fall.transpose() * &fm.c;
        let c_rise = (g0 - g_fall).transpose() * &fm.c;
        let step = (&fm.a * h).exp();
        let back = (&fm.a * -h).exp();
        let mut states = vec![DVector::zeros(m); n];
        let half = n / 2;
        let mut s = fm.b_start.clone();
        for st in states.iter_mut().take(half + 1).take(n) {
            *st = s.clone();
            s = &step * &s;
        }
        // s_{n−1} = e^(−Ah)·B, and down to half + 1.
        let mut s = &back * &fm.b;
        for i in (half + 1..n).rev() {
            states[i] = s.clone();
            s = &back * &s;
        }
        let mut older = vec![0.0; n + 1];
        let mut newer = vec![0.0; n + 1];
        for (i, st) in states.iter().enumerate() {
            older[i] = c_fall.dot(st);
            newer[i + 1] = c_rise.dot(st);
        }
        HatTaps { older, newer }
    }

    /// The full weight of sample i, both halves.
    pub fn full(&self, i: usize) -> f64 {
        self.older[i] + self.newer[i]
    }
}

/// The value at the start (right limit) of the segment from sample j:
/// zero before t = 0.
fn seg_start(v: &[f64], j: i64) -> f64 {
    if j < 0 { 0.0 } else { v[j as usize] }
}

/// The value at the end (left limit) of the segment ending at sample j:
/// zero up to t = 0 (the signals jump there from rest).
fn seg_end(v: &[f64], j: i64) -> f64 {
    if j < 1 { 0.0 } else { v[j as usize] }
}

/// The whole number of steps h in `delay` (within [`DELAY_INTEGER_TOL`]), ≥ 1.
fn whole_steps(what: &'static str, delay: f64, h: f64) -> Result<usize, ExactStepError> {
    let n = delay / h;
    if (n - n.round()).abs() > DELAY_INTEGER_TOL * n.max(1.0) || n.round() < 1.0 {
        return Err(ExactStepError::OffGrid {
            what,
            delay,
            step: h,
        });
    }
    Ok(n.round() as usize)
}

/// The step response of `spec` with the options `o` (reference step at
/// t = 0, load step at the plant input) at internal step `h`, sampled at
/// `t = k·o.dt`. Stops, as [`crate::analysis::simulate::simulate_loop`]
/// does, at the first sample beyond the divergence bound.
pub fn simulate_distributed(
    spec: &DistributedLoop,
    o: &SimOptions,
    h: f64,
) -> Result<SimResult, ExactStepError> {
    if !(o.dt.is_finite() && o.t_end.is_finite() && o.dt > 0.0 && o.dt < o.t_end) {
        return Err(SimError::Step {
            dt: o.dt,
            t_end: o.t_end,
        }
        .into());
    }
    for (what, v) in [
        ("reference", o.reference),
        ("load_step", o.load_step),
        ("load_time", o.load_time),
    ] {
        if !v.is_finite() {
            return Err(SimError::NotFinite(what).into());
        }
    }
    if !(h.is_finite() && h > 0.0) {
        return Err(ExactStepError::Step(h));
    }
    if !(spec.delay.is_finite() && spec.delay >= h * (1.0 - DELAY_INTEGER_TOL)) {
        return Err(ExactStepError::DelayBelowStep {
            delay: spec.delay,
            step: h,
        });
    }
    let out_samples = run_samples(o.t_end, o.dt, 1)?;
    run_samples(o.t_end, h, 1)?;
    // Enough steps to reach t_end (the output grid's last sample).
    let steps = (o.t_end / h * (1.0 - DELAY_INTEGER_TOL)).ceil() as usize;
    // The plant's delay τ = (N + f)·h, N ≥ 1.
    let tau_steps = spec.delay / h;
    let (big_n, f) = if (tau_steps - tau_steps.round()).abs() <= DELAY_INTEGER_TOL * tau_steps {
        (tau_steps.round() as i64, 0.0)
    } else {
        (tau_steps.floor() as i64, tau_steps - tau_steps.floor())
    };
    let mut plant = Part::new(&spec.plant, "the process B/A", true, h)?;
    let (plant_first, plant_rest) = if f > 0.0 {
        (
            Some(Foh::new(&plant.model, f * h)),
            Some(Foh::new(&plant.model, (1.0 - f) * h)),
        )
    } else {
        (None, None)
    };
    let mut forward = Part::new(&spec.forward, "the forward part", false, h)?;
    let mut feedback = match &spec.delayed_feedback {
        Some((r, t)) => Some((
            Part::new(r, "the delayed feedback", false, h)?,
            whole_steps("the delayed feedback's delay", *t, h)? as i64,
        )),
        None => None,
    };
    let taps = match &spec.window {
        Some(w) => Some(HatTaps::new(
            w,
            whole_steps("the finite-memory window", w.delay, h)?,
        )),
        None => None,
    };
    // Newest-last taps, so Π's sum is one contiguous dot product.
    let full_rev: Vec<f64> = taps.as_ref().map_or(Vec::new(), |t| {
        (0..t.older.len()).rev().map(|i| t.full(i)).collect()
    });
    let current = taps.as_ref().map_or(0.0, |t| t.older[0]);
    let r = o.reference;
    let load_step = LoadStep::new(o.load_step, o.load_time);
    let limit = divergence_limit(r, load_step);
    let load_at = |k: usize| {
        if k as f64 * h >= o.load_time - 1e-9 * h {
            o.load_step
        } else {
            0.0
        }
    };
    let mut xs: Vec<f64> = Vec::with_capacity(steps + 1);
    let mut us: Vec<f64> = Vec::with_capacity(steps + 1);
    let mut ys: Vec<f64> = Vec::with_capacity(steps + 1);
    let mut diverged_at = None;
    for k in 0..=steps {
        let ki = k as i64;
        if k > 0 {
            // The plant from (k−1)h to kh: the delayed u, linear with a kink
            // at (k − 1 + f)h, plus the load held over the step.
            let j = ki - 1 - big_n;
            let z = &plant.z;
            let z_new = match (&plant_first, &plant_rest) {
                (Some(first), Some(rest)) => {
                    let a0 = f * seg_start(&us, j - 1) + (1.0 - f) * seg_end(&us, j);
                    let mid = first.step(z, a0, seg_end(&us, j));
                    let b0 = seg_start(&us, j);
                    let a1 = f * b0 + (1.0 - f) * seg_end(&us, j + 1);
                    rest.step(&mid, b0, a1)
                }
                _ => plant.foh.step(z, seg_start(&us, j), seg_end(&us, j + 1)),
            } + &plant.foh.gamma0 * load_at(k - 1);
            plant.z = z_new;
        }
        let y = plant.output(0.0);
        let e = r - y;
        let rho = match &mut feedback {
            Some((part, n)) => {
                if k > 0 {
                    let j = ki - 1 - *n;
                    part.z = part
                        .foh
                        .step(&part.z, seg_start(&xs, j), seg_end(&xs, j + 1));
                }
                part.output(seg_start(&xs, ki - *n))
            }
            None => 0.0,
        };
        let x = if k == 0 {
            // Π is continuous and zero at t = 0 (x is zero before).
            e - rho
        } else {
            let pi_past = match &taps {
                Some(t) => {
                    let n = t.older.len() - 1;
                    let m = k.min(n);
                    let w = &full_rev[n - m..n];
                    let mut acc: f64 = xs[k - m..k].iter().zip(w).map(|(x, w)| x * w).sum();
                    if m == k {
                        // x[0] has nothing before t = 0: its older half is absent.
                        acc -= xs[0] * t.older[k];
                    }
                    acc
                }
                None => 0.0,
            };
            (e - rho - pi_past) / (1.0 + current)
        };
        if k > 0 {
            forward.z = forward.foh.step(&forward.z, seg_start(&xs, ki - 1), x);
        }
        xs.push(x);
        let u = forward.output(x);
        us.push(u);
        ys.push(y);
        if sample_diverged(y, u, limit) {
            diverged_at = Some(k);
            break;
        }
    }
    // The output grid t = i·dt, linear between internal samples.
    let last = ys.len() - 1;
    let mut t_rec = Vec::with_capacity(out_samples);
    let mut y_rec = Vec::with_capacity(out_samples);
    let mut u_rec = Vec::with_capacity(out_samples);
    for i in 0..out_samples {
        let t = i as f64 * o.dt;
        let pos = t / h;
        let j = (pos.floor() as usize).min(last);
        if j >= last && pos > last as f64 + DELAY_INTEGER_TOL {
            break;
        }
        let frac = (pos - j as f64).clamp(0.0, 1.0);
        let (y, u) = if j == last || frac == 0.0 {
            (ys[j], us[j])
        } else {
            (
                ys[j] + frac * (ys[j + 1] - ys[j]),
                us[j] + frac * (us[j + 1] - us[j]),
            )
        };
        t_rec.push(t);
        y_rec.push(y);
        u_rec.push(u);
    }
    if let Some(k) = diverged_at
        && t_rec.last().is_none_or(|&t| t < k as f64 * h)
    {
        t_rec.push(k as f64 * h);
        y_rec.push(ys[k]);
        u_rec.push(us[k]);
    }
    let r_rec = vec![r; t_rec.len()];
    let metrics = step_metrics(&t_rec, &r_rec, &y_rec, &u_rec, r, load_step);
    Ok(SimResult {
        t: t_rec,
        r: r_rec,
        y: y_rec,
        u: u_rec,
        metrics,
    })
}

/// The continuous step response of an exact design with a design's `[sim]`
/// settings, at [`DistributedLoop::internal_step`] of `dt`.
pub fn exact_step(syn: &ExactSynthesis, sim: &SimSpec) -> Result<SimResult, ExactStepError> {
    let spec = DistributedLoop::of_exact(syn)?;
    let o = SimOptions::from(sim);
    let h = spec.internal_step(o.dt);
    simulate_distributed(&spec, &o, h)
}
