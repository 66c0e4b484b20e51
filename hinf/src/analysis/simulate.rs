//! Continuous-time simulation of the loop with the exact delay.
//!
//! The process `B/A·e^(−sT1)`, the continuous controller C0(s) and, for
//! `smith`, the predictor `G0·(1 − e^(−sT2))` with the continuous model, are
//! integrated together by classical fourth-order Runge–Kutta on a fixed step.
//! The delayed signals come from the recorded history by linear interpolation
//! (exact when the delay is a multiple of the step). The run is
//! deterministic: `[sim] noise_std` is not applied here (the discrete plant
//! of `hinf run` and `hinf simulate --discrete` carries the noise). The
//! samples are `t = k·dt`, `k = 0..=round(t_end/dt)`; their step metrics are
//! [`crate::analysis::metrics::step_metrics`]'s, the same as a discrete run's.

use crate::analysis::metrics::{LoadStep, divergence_limit, sample_diverged, step_metrics};
use crate::design::{Scenario, SimSpec};
use crate::model::rational::Rational;
use crate::synthesis::Synthesis;

/// The metrics type, re-exported where it used to live (it is
/// [`crate::analysis::metrics::StepMetrics`]).
use crate::analysis::metrics::StepMetrics;

/// Round-off allowance, in steps, when a delayed time falls on the grid
/// (k·dt − T is off by a few ulp).
const GRID_SLACK: f64 = 1e-9;

/// The most samples a simulated run may have: `round(t_end/dt) + 1` for the
/// continuous simulation, `round(t_end/ts)` for the deployed discrete law
/// ([`crate::sim::stepper::deployed_step_response`]).
///
/// Where the value comes from: memory and time. The continuous run records
/// five f64 per sample (t, r, y, u and the predictor's ŷ), the discrete run a
/// 48-byte record plus the metrics' four columns: 40 to 80 bytes a sample,
/// 160 to 320 MiB at 2^22 ≈ 4.2e6 samples (measured: 161 and 317 MiB), run
/// in about 1.4 s (continuous, RK4) and 1.1 s (discrete). That is 70 min at
/// the default dt = 1 ms, 58 h at ts = 50 ms; the default run is 60 001
/// samples. (`t_end = 1e12` asked for 8 PB.)
pub const MAX_SIM_SAMPLES: usize = 1 << 22;

/// A problem with a simulation's inputs.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SimError {
    /// The step or the horizon is not a positive finite number.
    #[error("dt = {dt} s and t_end = {t_end} s must be finite with 0 < dt < t_end")]
    Step {
        /// Step, s.
        dt: f64,
        /// Horizon, s.
        t_end: f64,
    },
    /// A transfer function that cannot be realised as required.
    #[error("{what} must be {need} (numerator degree {num}, denominator degree {den})")]
    Realisation {
        /// Which block.
        what: &'static str,
        /// "proper" or "strictly proper".
        need: &'static str,
        /// Numerator degree.
        num: usize,
        /// Denominator degree.
        den: usize,
    },
    /// A delay that is negative or not finite.
    #[error("{what} = {value} s must be a finite delay ≥ 0")]
    Delay {
        /// Which delay.
        what: &'static str,
        /// Its value.
        value: f64,
    },
    /// Something that is not finite.
    #[error("{0} is not finite")]
    NotFinite(&'static str),
    /// More samples than [`MAX_SIM_SAMPLES`].
    #[error(
        "t_end/dt = {t_end:?} s / {dt:?} s is {samples:.3e} samples, above the limit of {max} (MAX_SIM_SAMPLES)"
    )]
    TooManySamples {
        /// Horizon, s.
        t_end: f64,
        /// Step (or sample period), s.
        dt: f64,
        /// The samples it would take.
        samples: f64,
        /// [`MAX_SIM_SAMPLES`].
        max: usize,
    },
}

/// The samples of a run of `t_end` s at `dt` (`round(t_end/dt) + extra`),
/// checked against [`MAX_SIM_SAMPLES`] before anything is allocated.
pub fn run_samples(t_end: f64, dt: f64, extra: usize) -> Result<usize, SimError> {
    let samples = (t_end / dt).round() + extra as f64;
    if samples > MAX_SIM_SAMPLES as f64 {
        return Err(SimError::TooManySamples {
            t_end,
            dt,
            samples,
            max: MAX_SIM_SAMPLES,
        });
    }
    Ok(samples.max(0.0) as usize)
}

/// What to simulate.
#[derive(Clone, Debug, PartialEq)]
pub struct SimOptions {
    /// Horizon, s.
    pub t_end: f64,
    /// Fixed step, s.
    pub dt: f64,
    /// Reference step amplitude (at t = 0).
    pub reference: f64,
    /// Load step at the process input.
    pub load_step: f64,
    /// When the load step starts, s.
    pub load_time: f64,
}

impl From<&SimSpec> for SimOptions {
    fn from(s: &SimSpec) -> Self {
        SimOptions {
            t_end: s.t_end,
            dt: s.dt,
            reference: s.reference,
            load_step: s.load_step,
            load_time: s.load_time,
        }
    }
}

/// A simulated run.
#[derive(Clone, Debug, PartialEq)]
pub struct SimResult {
    /// Time, s.
    pub t: Vec<f64>,
    /// Reference.
    pub r: Vec<f64>,
    /// Process output.
    pub y: Vec<f64>,
    /// Controller output.
    pub u: Vec<f64>,
    /// Metrics ([`step_metrics`] of the samples).
    pub metrics: StepMetrics,
}

impl SimResult {
    /// The run as CSV with a header `t,r,y,u`.
    pub fn to_csv(&self) -> String {
        let mut s = String::from("t,r,y,u\n");
        for i in 0..self.t.len() {
            s.push_str(&format!(
                "{},{},{},{}\n",
                self.t[i], self.r[i], self.y[i], self.u[i]
            ));
        }
        s
    }
}

/// A state-space realisation in controllable canonical form.
#[derive(Clone, Debug)]
struct Canonical {
    /// Monic denominator a0..a_{n−1}.
    a: Vec<f64>,
    /// Output row for the strictly proper part.
    c: Vec<f64>,
    /// Direct feedthrough.
    d: f64,
}

impl Canonical {
    fn new(g: &Rational, what: &'static str, strictly: bool) -> Result<Self, SimError> {
        let (nd, dd) = (g.num.degree(), g.den.degree());
        if !g.num.is_finite() || !g.den.is_finite() || g.den.is_zero() {
            return Err(SimError::NotFinite(what));
        }
        if nd > dd || (strictly && nd == dd && !g.num.is_zero()) {
            return Err(SimError::Realisation {
                what,
                need: if strictly {
                    "strictly proper"
                } else {
                    "proper"
                },
                num: nd,
                den: dd,
            });
        }
        let lead = g.den.leading();
        let a: Vec<f64> = (0..dd).map(|i| g.den.coeff(i) / lead).collect();
        let d = if nd == dd {
            g.num.coeff(dd) / lead
        } else {
            0.0
        };
        let c: Vec<f64> = (0..dd).map(|i| g.num.coeff(i) / lead - d * a[i]).collect();
        Ok(Canonical { a, c, d })
    }

    fn order(&self) -> usize {
        self.a.len()
    }

    fn output(&self, x: &[f64], u: f64) -> f64 {
        self.c.iter().zip(x).map(|(c, x)| c * x).sum::<f64>() + self.d * u
    }

    fn deriv(&self, x: &[f64], u: f64, dx: &mut [f64]) {
        let n = self.order();
        if n == 0 {
            return;
        }
        dx[..n - 1].copy_from_slice(&x[1..n]);
        dx[n - 1] = u - self.a.iter().zip(x).map(|(a, x)| a * x).sum::<f64>();
    }
}

/// A recorded signal on the grid t = k·dt, read back with linear interpolation.
struct History<'a> {
    v: &'a [f64],
    dt: f64,
}

impl History<'_> {
    /// The value at time `tau`; `None` when it lies beyond the record.
    /// Signals are zero before t = 0 and jump at t = 0: `left` asks for the
    /// left limit there (the last RK4 stage of a step ends on the jump).
    fn at(&self, tau: f64, left: bool) -> Option<f64> {
        let x = tau / self.dt;
        if x < -GRID_SLACK || (left && x <= GRID_SLACK) {
            return Some(0.0);
        }
        let x = x.max(0.0);
        let k = x.floor() as usize;
        let frac = x - k as f64;
        let last = self.v.len().checked_sub(1)?;
        if k > last || (k == last && frac > GRID_SLACK) {
            return None;
        }
        if k == last {
            return Some(self.v[k]);
        }
        Some(self.v[k] + frac * (self.v[k + 1] - self.v[k]))
    }
}

/// The loop to simulate: process, controller and an optional Smith predictor.
#[derive(Clone, Debug, PartialEq)]
pub struct LoopSpec {
    /// The delay-free process B/A (strictly proper).
    pub plant: Rational,
    /// The true process delay T1, s.
    pub delay: f64,
    /// The controller C0 (proper).
    pub controller: Rational,
    /// The Smith predictor: model G0 and model delay T2, s.
    pub smith: Option<(Rational, f64)>,
}

impl LoopSpec {
    /// The real loop of a synthesis (the design's own T2 for smith).
    pub fn from_synthesis(syn: &Synthesis) -> Self {
        let p = &syn.problem;
        LoopSpec {
            plant: Rational::new(p.plant.num.clone(), p.plant.den.clone()),
            delay: p.plant.loop_delay(),
            controller: syn.controller.clone(),
            smith: match p.scenario {
                Scenario::Smith { model_delay, .. } => Some((syn.g0.clone(), model_delay)),
                _ => None,
            },
        }
    }
}

/// Simulate the step response of a synthesis with a design's `[sim]` settings.
pub fn simulate(syn: &Synthesis, sim: &SimSpec) -> Result<SimResult, SimError> {
    simulate_loop(&LoopSpec::from_synthesis(syn), &SimOptions::from(sim))
}

/// Simulate a loop: unit-step reference scaled by `reference` at t = 0 and the
/// load step at the process input.
pub fn simulate_loop(spec: &LoopSpec, o: &SimOptions) -> Result<SimResult, SimError> {
    if !(o.dt.is_finite() && o.t_end.is_finite() && o.dt > 0.0 && o.dt < o.t_end) {
        return Err(SimError::Step {
            dt: o.dt,
            t_end: o.t_end,
        });
    }
    for (what, v) in [
        ("reference", o.reference),
        ("load_step", o.load_step),
        ("load_time", o.load_time),
    ] {
        if !v.is_finite() {
            return Err(SimError::NotFinite(what));
        }
    }
    let check_delay = |what, value: f64| {
        if value.is_finite() && value >= 0.0 {
            Ok(())
        } else {
            Err(SimError::Delay { what, value })
        }
    };
    check_delay("delay", spec.delay)?;
    let p = Canonical::new(&spec.plant, "the process B/A", true)?;
    let c = Canonical::new(&spec.controller, "the controller C0", false)?;
    let (m, t2) = match &spec.smith {
        Some((g0, t2)) => {
            check_delay("model_delay", *t2)?;
            (Some(Canonical::new(g0, "the Smith model G0", true)?), *t2)
        }
        None => (None, 0.0),
    };
    let (np, nc) = (p.order(), c.order());
    let nm = m.as_ref().map_or(0, Canonical::order);
    let n_steps = run_samples(o.t_end, o.dt, 1)? - 1;
    let mut t_rec = Vec::with_capacity(n_steps + 1);
    let mut r_rec = Vec::with_capacity(n_steps + 1);
    let mut y_rec = Vec::with_capacity(n_steps + 1);
    let mut u_rec: Vec<f64> = Vec::with_capacity(n_steps + 1);
    let mut yhat_rec: Vec<f64> = Vec::with_capacity(n_steps + 1);
    let mut x = vec![0.0; np + nc + nm];
    let load = |t: f64, left: bool| {
        let on = if left {
            t > o.load_time + GRID_SLACK * o.dt
        } else {
            t >= o.load_time - GRID_SLACK * o.dt
        };
        if on { o.load_step } else { 0.0 }
    };
    let r = o.reference;

    // The outputs at a state: (y, u, ŷ) given the recorded history.
    let signals = |x: &[f64], t: f64, yhat_hist: &History| -> (f64, f64, f64) {
        let y = p.output(&x[..np], 0.0);
        let (yhat, fb) = match &m {
            Some(m) => {
                let yhat = m.output(&x[np + nc..], 0.0);
                let yhat_del = yhat_hist.at(t - t2, false).unwrap_or(yhat);
                (yhat, y + yhat - yhat_del)
            }
            None => (0.0, y),
        };
        let e = r - fb;
        (y, c.output(&x[np..np + nc], e), yhat)
    };
    let load_step = LoadStep::new(o.load_step, o.load_time);
    // The run stops at the first sample beyond the divergence bound; the
    // metrics see that sample and call the run diverged.
    let limit = divergence_limit(r, load_step);
    for k in 0..=n_steps {
        let t = k as f64 * o.dt;
        {
            let yh = History {
                v: &yhat_rec,
                dt: o.dt,
            };
            let (y, u, yhat) = signals(&x, t, &yh);
            t_rec.push(t);
            r_rec.push(r);
            y_rec.push(y);
            u_rec.push(u);
            yhat_rec.push(yhat);
            if sample_diverged(y, u, limit) {
                break;
            }
        }
        if k == n_steps {
            break;
        }
        // RK4 stages.
        let uh = History {
            v: &u_rec,
            dt: o.dt,
        };
        let yh = History {
            v: &yhat_rec,
            dt: o.dt,
        };
        let deriv = |xs: &[f64], ts: f64, left: bool, out: &mut [f64]| {
            let (y, u, _) = signals(xs, ts, &yh);
            let u_del = uh.at(ts - spec.delay, left).unwrap_or(u) + load(ts, left);
            p.deriv(&xs[..np], u_del, &mut out[..np]);
            let fb_e = {
                let yhat_term = match &m {
                    Some(mm) => {
                        let yhat = mm.output(&xs[np + nc..], 0.0);
                        yhat - yh.at(ts - t2, left).unwrap_or(yhat)
                    }
                    None => 0.0,
                };
                r - y - yhat_term
            };
            c.deriv(&xs[np..np + nc], fb_e, &mut out[np..np + nc]);
            if let Some(mm) = &m {
                mm.deriv(&xs[np + nc..], u, &mut out[np + nc..]);
            }
        };
        let h = o.dt;
        let nx = x.len();
        let mut k1 = vec![0.0; nx];
        let mut k2 = vec![0.0; nx];
        let mut k3 = vec![0.0; nx];
        let mut k4 = vec![0.0; nx];
        let mut xs = vec![0.0; nx];
        deriv(&x, t, false, &mut k1);
        for i in 0..nx {
            xs[i] = x[i] + 0.5 * h * k1[i];
        }
        deriv(&xs, t + 0.5 * h, false, &mut k2);
        for i in 0..nx {
            xs[i] = x[i] + 0.5 * h * k2[i];
        }
        deriv(&xs, t + 0.5 * h, false, &mut k3);
        for i in 0..nx {
            xs[i] = x[i] + h * k3[i];
        }
        deriv(&xs, t + h, true, &mut k4);
        for i in 0..nx {
            x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
    }
    let metrics = step_metrics(&t_rec, &r_rec, &y_rec, &u_rec, r, load_step);
    Ok(SimResult {
        t: t_rec,
        r: r_rec,
        y: y_rec,
        u: u_rec,
        metrics,
    })
}
