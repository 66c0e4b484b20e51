//! One façade over the runtime for processes and host simulations (feature
//! `alloc`): [`from_set`] picks [`Controller`], [`SmithPredictor`] or the exact law
//! ([`ExactLaw`]) in f32,
//! f64 or Q31 from the coefficient set and returns a boxed [`Law`] stepped in
//! f64. The controller process and hinf's in-process simulation both step
//! this same code, which is why a lockstep run across processes equals the
//! in-process run bit for bit.
//!
//! Capacities are the runtime's maxima ([`MAX_SECTIONS`] sections each, a
//! delay line of [`MAX_DELAY_SAMPLES`]); a smaller set is padded with
//! pass-through sections by controller-core.

use alloc::boxed::Box;
use alloc::vec;

use crate::CoefficientSet;
use crate::NumberFormat;
use crate::coefficients::{MAX_DELAY_SAMPLES, MAX_FIR_TAPS, MAX_SECTIONS, Section};
use crate::controller::{
    ConfigError, Controller, ControllerState, Options, SmithPredictor, SmithState, Status,
};
use crate::finite_memory::{ExactKernel, ExactLaw, ExactState};
use crate::kernel::{F32, F64, Kernel, Q31};

/// A discrete control law: one call per sample.
pub trait Law {
    /// The sample period the law was discretised at, s.
    fn ts(&self) -> f64;
    /// u\[k\] from r\[k\] and y\[k\].
    fn step(&mut self, r: f64, y: f64) -> f64;
    /// Set the state as if the loop had rested at (r, y) with the actuation
    /// `u`, so the next [`step`](Law::step) starts from `u` (bumpless re-entry
    /// after a controller restart). `false` if the law could not be preset
    /// (it is then reset to zero).
    fn preset(&mut self, r: f64, y: f64, u: f64) -> bool;
    /// Back to the initial (zero) state.
    fn reset(&mut self);
    /// Whether the last output was clipped to the actuator limits.
    fn saturated(&self) -> bool;
    /// The runtime's counters.
    fn status(&self) -> Status;
}

/// Controller sections held (the runtime's maximum).
const NC: usize = MAX_SECTIONS;
/// Smith model sections held.
const NM: usize = MAX_SECTIONS;
/// Delayed-model sections held (fractional model delays).
const ND: usize = MAX_SECTIONS;
/// Delay-line capacities: the smallest that holds the set's delay is used
/// (the state lives in one allocation, but is built on the stack first).
const DELAY_SMALL: usize = 1024;
/// See [`DELAY_SMALL`].
const DELAY_MEDIUM: usize = 8192;
/// See [`DELAY_SMALL`]: the runtime's maximum.
const DELAY_LARGE: usize = MAX_DELAY_SAMPLES as usize;

/// Half-width of the actuator window a preset pins u to, relative to max(1, |u|):
/// far below any actuator resolution, wide enough to be a valid (u_min < u_max) set.
const PRESET_WINDOW: f64 = 1e-12;

/// A preset settles the law's stable states until their slowest mode has
/// decayed below this (relative), i.e. below f64 rounding.
const PRESET_SETTLE_EPS: f64 = 1e-17;

/// At most this many warm-up steps per preset pass (a pole within 1e-5 of the
/// unit circle would ask for millions; the preset is then only approximate).
const MAX_PRESET_STEPS: usize = 2_000_000;

/// The largest pole radius of a section, the integrator pole at z = 1 left out.
fn pole_radius(s: &Section) -> f64 {
    if s.is_integrator() {
        return s.a2.abs();
    }
    let disc = s.a1 * s.a1 - 4.0 * s.a2;
    if disc < 0.0 {
        libm::sqrt(s.a2.abs())
    } else {
        let sq = libm::sqrt(disc);
        ((-s.a1 + sq) / 2.0).abs().max(((-s.a1 - sq) / 2.0).abs())
    }
}

/// Warm-up steps for the set's states to settle (see [`PRESET_SETTLE_EPS`]),
/// delay line included.
fn settle_steps(set: &CoefficientSet, options: &Options) -> usize {
    let mut cascades = vec![&set.controller];
    if let Some(m) = &set.smith {
        cascades.push(&m.model);
        cascades.extend(m.delayed_model.as_ref());
    }
    if let Some(x) = &set.exact {
        cascades.push(&x.delayed_feedback);
    }
    let rho = cascades
        .iter()
        .flat_map(|c| c.sections.iter())
        .map(pole_radius)
        .fold(options.tracking_pole, f64::max);
    let delay = match (&set.smith, &set.exact) {
        (Some(m), _) => m.delay_samples as usize + 1,
        (None, Some(x)) => x.delay_line_len() as usize + 1,
        (None, None) => 0,
    };
    let settle = if rho <= 0.0 {
        1
    } else if rho < 1.0 {
        libm::ceil(libm::log(PRESET_SETTLE_EPS) / libm::log(rho)) as usize
    } else {
        MAX_PRESET_STEPS
    };
    (settle + delay).clamp(1, MAX_PRESET_STEPS)
}

/// Conversion between f64 samples and a kernel's physical type (`as` in, exact out).
pub trait Phys: Copy {
    /// From an f64 sample (`as`).
    fn from_f64(x: f64) -> Self;
    /// To f64 (exact).
    fn to_f64(self) -> f64;
}

impl Phys for f64 {
    fn from_f64(x: f64) -> Self {
        x
    }
    fn to_f64(self) -> f64 {
        self
    }
}

impl Phys for f32 {
    fn from_f64(x: f64) -> Self {
        x as f32
    }
    fn to_f64(self) -> f64 {
        f64::from(self)
    }
}

/// A set whose limits pin u to (about) `u`.
fn pinned(set: &CoefficientSet, u: f64) -> CoefficientSet {
    let u = u.clamp(set.u_min, set.u_max);
    let half = PRESET_WINDOW * u.abs().max(1.0);
    let mut s = set.clone();
    s.u_min = u - half;
    s.u_max = u + half;
    s
}

/// A law of controller-core and its state, as the façade drives them: all that differs
/// between the plain controller, the Smith predictor and the exact law here.
trait Engine: Sized {
    /// The number format.
    type K: Kernel;
    /// The law's history.
    type State;
    /// The law of a set.
    fn build(set: &CoefficientSet, options: Options) -> Result<Self, ConfigError>;
    /// A zero state for this law.
    fn fresh(&self) -> Result<Self::State, ConfigError>;
    /// One step in physical units.
    fn step(&self, s: &mut Self::State, r: PhysOf<Self>, y: PhysOf<Self>) -> PhysOf<Self>;
    /// One step that installs `new` bumplessly.
    fn step_swap(
        &mut self,
        s: &mut Self::State,
        new: &Self,
        r: PhysOf<Self>,
        y: PhysOf<Self>,
    ) -> Result<PhysOf<Self>, ConfigError>;
    /// The state's counters.
    fn status(s: &Self::State) -> &Status;
}

/// The physical sample type of an engine's kernel.
type PhysOf<E> = <<E as Engine>::K as Kernel>::Phys;

impl<K: Kernel> Engine for Controller<K, NC> {
    type K = K;
    type State = ControllerState<K, NC>;
    fn build(set: &CoefficientSet, options: Options) -> Result<Self, ConfigError> {
        Controller::new(set, options)
    }
    fn fresh(&self) -> Result<Self::State, ConfigError> {
        Ok(ControllerState::new(self))
    }
    fn step(&self, s: &mut Self::State, r: K::Phys, y: K::Phys) -> K::Phys {
        Controller::step(self, s, r, y)
    }
    fn step_swap(
        &mut self,
        s: &mut Self::State,
        new: &Self,
        r: K::Phys,
        y: K::Phys,
    ) -> Result<K::Phys, ConfigError> {
        Controller::step_swap(self, s, new, r, y)
    }
    fn status(s: &Self::State) -> &Status {
        s.status()
    }
}

/// The Smith predictor with a delay line of `D` entries (its state in one allocation).
struct Smith<K: Kernel, const D: usize>(SmithPredictor<K, NC, NM, ND>);

impl<K: Kernel, const D: usize> Engine for Smith<K, D> {
    type K = K;
    type State = Box<SmithState<K, NC, NM, ND, D>>;
    fn build(set: &CoefficientSet, options: Options) -> Result<Self, ConfigError> {
        SmithPredictor::new(set, options).map(Smith)
    }
    fn fresh(&self) -> Result<Self::State, ConfigError> {
        Ok(Box::new(SmithState::new(&self.0)?))
    }
    fn step(&self, s: &mut Self::State, r: K::Phys, y: K::Phys) -> K::Phys {
        self.0.step(s, r, y)
    }
    fn step_swap(
        &mut self,
        s: &mut Self::State,
        new: &Self,
        r: K::Phys,
        y: K::Phys,
    ) -> Result<K::Phys, ConfigError> {
        self.0.step_swap(s, &new.0, r, y)
    }
    fn status(s: &Self::State) -> &Status {
        s.status()
    }
}

/// A law with its set, its state and the preset logic, stepped in f64.
struct Hosted<E: Engine> {
    set: CoefficientSet,
    options: Options,
    law: E,
    state: E::State,
    saturated: bool,
}

impl<E: Engine> Hosted<E>
where
    PhysOf<E>: Phys,
{
    fn new(set: CoefficientSet, options: Options) -> Result<Self, ConfigError> {
        let law = E::build(&set, options)?;
        let state = law.fresh()?;
        Ok(Hosted {
            set,
            options,
            law,
            state,
            saturated: false,
        })
    }

    /// The state after resting at (r, y) with u pinned to `u_pin`, with the real law installed.
    fn settled(&self, r: PhysOf<E>, y: PhysOf<E>, u_pin: f64) -> Result<E::State, ConfigError> {
        let mut warm = E::build(&pinned(&self.set, u_pin), self.options)?;
        let mut state = warm.fresh()?;
        for _ in 1..settle_steps(&self.set, &self.options) {
            warm.step(&mut state, r, y);
        }
        // The last warm-up step installs the real limits bumplessly.
        warm.step_swap(&mut state, &self.law, r, y)?;
        Ok(state)
    }

    /// Two passes: the first measures how far the law's next output lies from
    /// `u` (its response to the present error), the second pins the rest to `u`
    /// minus that, so the next output is `u` (the law is linear off the limits).
    fn try_preset(&mut self, r: PhysOf<E>, y: PhysOf<E>, u: f64) -> Result<(), ConfigError> {
        let mut probe = self.settled(r, y, u)?;
        let offset = self.law.step(&mut probe, r, y).to_f64() - u;
        self.state = self.settled(r, y, u - offset)?;
        Ok(())
    }
}

impl<E: Engine> Law for Hosted<E>
where
    PhysOf<E>: Phys,
{
    fn ts(&self) -> f64 {
        self.set.ts
    }
    fn step(&mut self, r: f64, y: f64) -> f64 {
        let before = E::status(&self.state).saturated;
        let u = self
            .law
            .step(&mut self.state, Phys::from_f64(r), Phys::from_f64(y));
        self.saturated = E::status(&self.state).saturated != before;
        u.to_f64()
    }
    fn preset(&mut self, r: f64, y: f64, u: f64) -> bool {
        let ok = self
            .try_preset(Phys::from_f64(r), Phys::from_f64(y), u)
            .is_ok();
        if !ok {
            self.reset();
        }
        ok
    }
    fn reset(&mut self) {
        // The law's capacity checks passed when it was built.
        if let Ok(s) = self.law.fresh() {
            self.state = s;
        }
    }
    fn saturated(&self) -> bool {
        self.saturated
    }
    fn status(&self) -> Status {
        *E::status(&self.state)
    }
}

/// The exact dead-time law with a delay line of [`MAX_FIR_TAPS`] entries (its state in one
/// allocation): preset and options as for the other laws.
struct Exact<K: ExactKernel>(ExactLaw<K, NC, NR>);

/// Delayed-feedback sections held by the exact law.
const NR: usize = MAX_SECTIONS;

impl<K: ExactKernel> Engine for Exact<K> {
    type K = K;
    type State = Box<ExactState<K, NC, NR, MAX_FIR_TAPS>>;
    fn build(set: &CoefficientSet, options: Options) -> Result<Self, ConfigError> {
        ExactLaw::with_options(set, options).map(Exact)
    }
    fn fresh(&self) -> Result<Self::State, ConfigError> {
        Ok(Box::new(ExactState::new(&self.0)?))
    }
    fn step(&self, s: &mut Self::State, r: K::Phys, y: K::Phys) -> K::Phys {
        self.0.step(s, r, y)
    }
    fn step_swap(
        &mut self,
        s: &mut Self::State,
        new: &Self,
        r: K::Phys,
        y: K::Phys,
    ) -> Result<K::Phys, ConfigError> {
        self.0.step_swap(s, &new.0, r, y)
    }
    fn status(s: &Self::State) -> &Status {
        s.status()
    }
}

/// The law of a validated coefficient set, in the set's number format: the exact law if the
/// set carries it, a Smith predictor if it has a Smith model, else the plain controller.
pub fn from_set(set: CoefficientSet, options: Options) -> Result<Box<dyn Law>, ConfigError> {
    if set.exact.is_some() {
        return Ok(match set.format {
            NumberFormat::F64 => Box::new(Hosted::<Exact<F64>>::new(set, options)?),
            NumberFormat::F32 => Box::new(Hosted::<Exact<F32>>::new(set, options)?),
            NumberFormat::Q31 => Box::new(Hosted::<Exact<Q31>>::new(set, options)?),
        });
    }
    Ok(match (set.format, set.smith.is_some()) {
        (NumberFormat::F64, false) => Box::new(Hosted::<Controller<F64, NC>>::new(set, options)?),
        (NumberFormat::F32, false) => Box::new(Hosted::<Controller<F32, NC>>::new(set, options)?),
        (NumberFormat::Q31, false) => Box::new(Hosted::<Controller<Q31, NC>>::new(set, options)?),
        (NumberFormat::F64, true) => smith::<F64>(set, options)?,
        (NumberFormat::F32, true) => smith::<F32>(set, options)?,
        (NumberFormat::Q31, true) => smith::<Q31>(set, options)?,
    })
}

/// A Smith predictor with the smallest delay line that holds the set's delay.
fn smith<K: Kernel + 'static>(
    set: CoefficientSet,
    options: Options,
) -> Result<Box<dyn Law>, ConfigError>
where
    K::Phys: Phys,
{
    let need = SmithPredictor::<K, NC, NM, ND>::new(&set, options)?.delay_len() as usize;
    Ok(if need <= DELAY_SMALL {
        Box::new(Hosted::<Smith<K, DELAY_SMALL>>::new(set, options)?)
    } else if need <= DELAY_MEDIUM {
        Box::new(Hosted::<Smith<K, DELAY_MEDIUM>>::new(set, options)?)
    } else {
        Box::new(Hosted::<Smith<K, DELAY_LARGE>>::new(set, options)?)
    })
}
