//! The discrete loop stepper shared by the in-process simulation and the plant process.
//!
//! [`run`] steps a [`DiscretePlant`] and a [`ControlLaw`] one sample at a
//! time, in exactly the order two processes exchanging samples do:
//!
//! 1. the plant's `y[k]` is read ([`DiscretePlant::output`]) — the plant
//!    process publishes it;
//! 2. the law computes `u[k] = law.step(r[k], y[k])` — the controller process
//!    answers with it;
//! 3. the plant applies `u[k]` over `[k·ts, (k+1)·ts)` and advances to `y[k+1]`.
//!
//! The law is controller-core's runtime façade ([`controller_core::runtime`],
//! wrapped as [`RuntimeLaw`]): the very code the controller process steps,
//! with default [`Options`] and f64 samples converted to the kernel's physical
//! type with `as` (f32 for the f32 and Q31 kernels). So an in-process run and
//! a lockstep run across processes give the same `u[k]` bit for bit.
//!
//! [`ReferenceLaw`] is an independent implementation of the exact discrete law
//! (direct polynomial form of C0(z), G0(z) and the delayed model, expanded
//! from their roots and run in double-double), the reference the runtime is
//! tested against: its own error (≈1e-30) is far below the f64 runtime's.

use std::collections::VecDeque;

use controller_core::controller::{ConfigError, Options, Status};
use controller_core::runtime;
use controller_core::{CoefficientSet, NumberFormat};
use serde::Serialize;

use num_complex::Complex64;

use crate::numeric::dd::Dd;

use crate::analysis::metrics::{LoadStep, StepMetrics, step_metrics};
use crate::analysis::simulate::{SimError, run_samples};
use crate::deploy::discretise::{Discrete, ZTf};
use crate::design::Design;
use crate::sim::plant::{DiscretePlant, PlantError, PlantOverrides};

/// A discrete control law stepped once per sample.
pub trait ControlLaw {
    /// `u[k]` from `r[k]` and `y[k]`.
    fn step(&mut self, r: f64, y: f64) -> f64;
    /// The runtime's counters (zero for laws without them).
    fn status(&self) -> Status {
        Status::default()
    }
}

/// controller-core's runtime for a set, in a chosen number format.
pub struct RuntimeLaw(Box<dyn runtime::Law>);

impl RuntimeLaw {
    /// The runtime in the set's own format.
    pub fn new(set: &CoefficientSet) -> Result<Self, ConfigError> {
        Self::with_format(set, set.format)
    }

    /// The runtime in `format` (the set must hold the tables it needs).
    pub fn with_format(set: &CoefficientSet, format: NumberFormat) -> Result<Self, ConfigError> {
        let mut set = set.clone();
        set.format = format;
        Ok(RuntimeLaw(runtime::from_set(set, Options::default())?))
    }
}

impl ControlLaw for RuntimeLaw {
    fn step(&mut self, r: f64, y: f64) -> f64 {
        self.0.step(r, y)
    }
    fn status(&self) -> Status {
        self.0.status()
    }
}

/// `Π(1 − rᵢ·z⁻¹)` in powers of z⁻¹, expanded in double-double from the f64
/// roots (conjugate pairs as real quadratics), so that the reference's
/// coefficients carry its roots to ≈1e-32: an f64 expansion of a 5th-order
/// polynomial with roots near z = 1 moved the Padé designs' law by ≈1e-12.
fn expand(roots: &[Complex64]) -> Vec<Dd> {
    let mut p = vec![Dd::from_f64(1.0)];
    let mut times = |f: &[Dd]| {
        let mut out = vec![Dd::default(); p.len() + f.len() - 1];
        for (i, pi) in p.iter().enumerate() {
            for (j, fj) in f.iter().enumerate() {
                out[i + j] = out[i + j].plus(pi.times(*fj));
            }
        }
        p = out;
    };
    for r in roots {
        if r.im == 0.0 {
            times(&[Dd::from_f64(1.0), Dd::from_f64(-r.re)]);
        } else if r.im > 0.0 {
            let (re, im) = (Dd::from_f64(r.re), Dd::from_f64(r.im));
            let abs2 = re.times(re).plus(im.times(im));
            times(&[Dd::from_f64(1.0), Dd::from_f64(-2.0 * r.re), abs2]);
        }
    }
    p
}

/// `(b, a)` of `gain·Π(z − zᵢ)/Π(z − pⱼ)` in powers of z⁻¹, `a[0] = 1`, equal
/// lengths, in double-double.
fn difference_equation(tf: &ZTf) -> (Vec<Dd>, Vec<Dd>) {
    let a = expand(&tf.poles);
    // z^(m−n): the numerator starts n − m samples late.
    let lead = tf.poles.len().saturating_sub(tf.zeros.len());
    let mut b = vec![Dd::default(); lead];
    b.extend(
        expand(&tf.zeros)
            .iter()
            .map(|c| c.times(Dd::from_f64(tf.gain))),
    );
    b.resize(a.len(), Dd::default());
    (b, a)
}

/// A direct-form difference equation `H = B(z⁻¹)/A(z⁻¹)`, `a[0] = 1`, run in
/// double-double.
#[derive(Clone, Debug)]
struct DirectForm {
    b: Vec<Dd>,
    a: Vec<Dd>,
    x: VecDeque<Dd>,
    y: VecDeque<Dd>,
}

impl DirectForm {
    fn new((b, a): (Vec<Dd>, Vec<Dd>)) -> Self {
        let n = a.len();
        DirectForm {
            b,
            a,
            x: VecDeque::from(vec![Dd::default(); n]),
            y: VecDeque::from(vec![Dd::default(); n]),
        }
    }

    /// Output for input `x` (after pushing it).
    fn step(&mut self, x: Dd) -> Dd {
        self.x.pop_back();
        self.x.push_front(x);
        let mut acc = Dd::default();
        for (bi, xi) in self.b.iter().zip(&self.x) {
            acc = acc.plus(xi.times(*bi));
        }
        // y holds y[k−1], y[k−2], …: paired with a[1], a[2], …
        for i in 1..self.a.len() {
            acc = acc.plus(self.y[i - 1].times(self.a[i]).negated());
        }
        self.y.pop_back();
        self.y.push_front(acc);
        acc
    }
}

/// The exact discrete law in double-double, direct polynomial form, without saturation:
/// `u = C0(z)·e`, `e = r − y` or, for Smith, `e = r − y − ŷ + ŷ_d` with
/// `ŷ = G0(z)·u` and `ŷ_d = z^(−(d+1))·H_f(z)·u`.
///
/// A pole of C0 at exactly z = 1 is run as an exact accumulator after the
/// direct form of the rest, `u[k] = u[k−1] + (C0·(1 − z⁻¹))·e`: in a single
/// direct form the rounded coefficients would move the integrator off z = 1
/// by ~1e−13 and the output would drift from the exact law.
#[derive(Clone, Debug)]
pub struct ReferenceLaw {
    c: DirectForm,
    integrator: Option<Dd>,
    smith: Option<HostSmith>,
}

#[derive(Clone, Debug)]
struct HostSmith {
    /// z·G0 (biproper), fed with u[k] → ŷ[k+1].
    g0_ahead: DirectForm,
    /// H_f fed with u[k−d−1] → ŷ_d[k].
    delayed: DirectForm,
    /// u[k−1], u[k−2], … (front newest).
    u_hist: VecDeque<Dd>,
    lag: usize,
    yhat: Dd,
}

impl ReferenceLaw {
    /// The law of a discretisation.
    pub fn new(law: &Discrete) -> Self {
        let smith = law.smith.as_ref().map(|m| {
            let mut ahead = m.g0.clone();
            // z·G0: one pole fewer at the origin, i.e. one zero more there.
            ahead.zeros.push(num_complex::Complex64::new(0.0, 0.0));
            HostSmith {
                g0_ahead: DirectForm::new(difference_equation(&ahead)),
                delayed: DirectForm::new(difference_equation(&m.delayed)),
                u_hist: VecDeque::from(vec![Dd::default(); m.delay_samples + 2]),
                lag: m.delay_samples + 1,
                yhat: Dd::default(),
            }
        });
        let mut c = law.controller.clone();
        let one = num_complex::Complex64::new(1.0, 0.0);
        let integrator = c.poles.iter().position(|p| *p == one).map(|i| {
            c.poles.swap_remove(i);
            // (1 − z⁻¹)·C0 keeps the order: the removed pole becomes one at 0.
            c.poles.push(num_complex::Complex64::new(0.0, 0.0));
            Dd::default()
        });
        ReferenceLaw {
            c: DirectForm::new(difference_equation(&c)),
            integrator,
            smith,
        }
    }
}

/// The exact accumulator after C0·(1 − z⁻¹), if C0 has its pole at z = 1.
fn integrate(integrator: &mut Option<Dd>, v: Dd) -> Dd {
    match integrator {
        Some(acc) => {
            *acc = acc.plus(v);
            *acc
        }
        None => v,
    }
}

impl ControlLaw for ReferenceLaw {
    fn step(&mut self, r: f64, y: f64) -> f64 {
        let e = Dd::two_sum(r, -y);
        match &mut self.smith {
            None => {
                let v = self.c.step(e);
                integrate(&mut self.integrator, v).hi
            }
            Some(s) => {
                // u_hist front = u[k−1]; u[k−d−1] is at index d.
                let ud = s.u_hist[s.lag - 1];
                let yd = s.delayed.step(ud);
                let e = e.plus(s.yhat.negated()).plus(yd);
                let v = self.c.step(e);
                let u = integrate(&mut self.integrator, v);
                s.yhat = s.g0_ahead.step(u);
                s.u_hist.pop_back();
                s.u_hist.push_front(u);
                u.hi
            }
        }
    }
}

/// One sample of a run.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Record {
    /// Sample index.
    pub k: u64,
    /// Time `k·ts`, s.
    pub t: f64,
    /// Reference.
    pub r: f64,
    /// Measured output `y[k]`.
    pub y: f64,
    /// Actuation `u[k]`.
    pub u: f64,
    /// `u[k]` was clamped to the actuator limits.
    pub saturated: bool,
    /// The sample was rejected (non-finite r or y; u held).
    pub rejected: bool,
}

/// A discrete run: the records and the step metrics.
#[derive(Clone, Debug, PartialEq)]
pub struct DsimResult {
    /// One record per sample.
    pub records: Vec<Record>,
    /// Step metrics of the reference step.
    pub metrics: StepMetrics,
}

/// Step the loop for `steps` samples with reference `r(k)` (see the module
/// docs for the order of operations).
pub fn run(
    plant: &mut DiscretePlant,
    law: &mut dyn ControlLaw,
    reference: impl Fn(u64) -> f64,
    steps: usize,
) -> Vec<Record> {
    let mut out = Vec::with_capacity(steps);
    for _ in 0..steps {
        let k = plant.k();
        let y = plant.output();
        let r = reference(k);
        let before = law.status();
        let u = law.step(r, y);
        let after = law.status();
        out.push(Record {
            k,
            t: plant.time(),
            r,
            y,
            u,
            saturated: after.saturated != before.saturated,
            rejected: after.rejected != before.rejected,
        });
        plant.step(u);
    }
    out
}

/// A reference step of `amplitude` at t = 0 for `t_end` seconds, with the
/// metrics (the plant's own load step, if any, bounds the setpoint window).
///
/// The run has `steps = round(t_end/ts)` samples, record `k` at `t = k·ts`
/// for `k = 0..steps−1`: the same samples as `hinf run` (the plant process
/// steps that many periods), so the two give the same metrics.
pub fn step_response(
    plant: &mut DiscretePlant,
    law: &mut dyn ControlLaw,
    amplitude: f64,
    t_end: f64,
) -> DsimResult {
    let steps = (t_end / plant.ts()).round().max(0.0) as usize;
    let load = plant.load();
    let records = run(plant, law, |_| amplitude, steps);
    let metrics = metrics(&records, amplitude, load);
    DsimResult { records, metrics }
}

/// What stops a run of a deployed set against its design's plant.
#[derive(Debug, thiserror::Error)]
pub enum DeployedRunError {
    /// The design's plant cannot be sampled at the set's period.
    #[error("sampled plant: {0}")]
    Plant(#[from] PlantError),
    /// controller-core refused the set.
    #[error("the runtime refused the set: {0:?}")]
    Runtime(ConfigError),
    /// The run would be longer than [`MAX_SIM_SAMPLES`](crate::analysis::simulate::MAX_SIM_SAMPLES) samples.
    #[error("{0}")]
    TooLong(SimError),
}

/// The deployed law's step response: `set` (what code generation emits for
/// `design`) stepped by controller-core's runtime against the design's exact
/// ZOH plant with the true delay, for the design's `[sim]` reference and
/// `t_end` — the same stepper as the loop across processes. The run's
/// length `t_end/ts` is checked against [`MAX_SIM_SAMPLES`](crate::analysis::simulate::MAX_SIM_SAMPLES) first.
pub fn deployed_step_response(
    design: &Design,
    set: &CoefficientSet,
) -> Result<DsimResult, DeployedRunError> {
    run_samples(design.sim.t_end, set.ts, 0).map_err(DeployedRunError::TooLong)?;
    let mut plant = DiscretePlant::from_design(design, &PlantOverrides::default())?;
    let mut law = RuntimeLaw::new(set).map_err(DeployedRunError::Runtime)?;
    Ok(step_response(
        &mut plant,
        &mut law,
        design.sim.reference,
        design.sim.t_end,
    ))
}

/// Step metrics of records of a reference step of `reference`
/// ([`step_metrics`] of their t, r, y, u columns).
pub fn metrics(rec: &[Record], reference: f64, load: Option<LoadStep>) -> StepMetrics {
    let col = |f: fn(&Record) -> f64| rec.iter().map(f).collect::<Vec<f64>>();
    step_metrics(
        &col(|x| x.t),
        &col(|x| x.r),
        &col(|x| x.y),
        &col(|x| x.u),
        reference,
        load,
    )
}
