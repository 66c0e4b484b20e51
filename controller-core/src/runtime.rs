//! One façade over the runtime for processes and host simulations (feature
//! `alloc`): [`from_set`] picks [`Controller`] or [`SmithPredictor`] in f32,
//! f64 or Q31 from the coefficient set and returns a boxed [`Law`] stepped in
//! f64. The controller process and host-tools' in-process simulation both step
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
use crate::coefficients::{MAX_DELAY_SAMPLES, MAX_SECTIONS, Section};
use crate::controller::{
    ConfigError, Controller, ControllerState, Options, SmithPredictor, SmithState, Status,
};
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
    let rho = cascades
        .iter()
        .flat_map(|c| c.sections.iter())
        .map(pole_radius)
        .fold(options.tracking_pole, f64::max);
    let delay = set
        .smith
        .as_ref()
        .map_or(0, |m| m.delay_samples as usize + 1);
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

/// The plain feedback law.
struct Plain<K: Kernel> {
    set: CoefficientSet,
    options: Options,
    law: Controller<K, NC>,
    state: ControllerState<K, NC>,
    saturated: bool,
}

impl<K: Kernel> Plain<K> {
    fn new(set: CoefficientSet, options: Options) -> Result<Self, ConfigError> {
        let law = Controller::new(&set, options)?;
        let state = ControllerState::new(&law);
        Ok(Plain {
            set,
            options,
            law,
            state,
            saturated: false,
        })
    }

    /// The state after resting at (r, y) with u pinned to `u_pin`, with the real law installed.
    fn settled(
        &self,
        r: K::Phys,
        y: K::Phys,
        u_pin: f64,
    ) -> Result<ControllerState<K, NC>, ConfigError> {
        let mut warm = Controller::<K, NC>::new(&pinned(&self.set, u_pin), self.options)?;
        let mut state = ControllerState::new(&warm);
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
    fn try_preset(&mut self, r: K::Phys, y: K::Phys, u: f64) -> Result<(), ConfigError>
    where
        K::Phys: Phys,
    {
        let mut probe = self.settled(r, y, u)?;
        let offset = self.law.step(&mut probe, r, y).to_f64() - u;
        self.state = self.settled(r, y, u - offset)?;
        Ok(())
    }
}

impl<K: Kernel> Law for Plain<K>
where
    K::Phys: Phys,
{
    fn ts(&self) -> f64 {
        self.set.ts
    }
    fn step(&mut self, r: f64, y: f64) -> f64 {
        let before = self.state.status().saturated;
        let u = self
            .law
            .step(&mut self.state, K::Phys::from_f64(r), K::Phys::from_f64(y));
        self.saturated = self.state.status().saturated != before;
        u.to_f64()
    }
    fn preset(&mut self, r: f64, y: f64, u: f64) -> bool {
        let ok = self
            .try_preset(K::Phys::from_f64(r), K::Phys::from_f64(y), u)
            .is_ok();
        if !ok {
            self.reset();
        }
        ok
    }
    fn reset(&mut self) {
        self.state = ControllerState::new(&self.law);
    }
    fn saturated(&self) -> bool {
        self.saturated
    }
    fn status(&self) -> Status {
        *self.state.status()
    }
}

/// The Smith predictor.
struct Smith<K: Kernel, const D: usize> {
    set: CoefficientSet,
    options: Options,
    law: SmithPredictor<K, NC, NM, ND>,
    state: Box<SmithState<K, NC, NM, ND, D>>,
    saturated: bool,
}

impl<K: Kernel, const D: usize> Smith<K, D> {
    fn new(set: CoefficientSet, options: Options) -> Result<Self, ConfigError> {
        let law = SmithPredictor::new(&set, options)?;
        let state = Box::new(SmithState::new(&law)?);
        Ok(Smith {
            set,
            options,
            law,
            state,
            saturated: false,
        })
    }

    /// The state after resting at (r, y) with u pinned to `u_pin`, with the real law installed.
    fn settled(
        &self,
        r: K::Phys,
        y: K::Phys,
        u_pin: f64,
    ) -> Result<Box<SmithState<K, NC, NM, ND, D>>, ConfigError> {
        let mut warm =
            SmithPredictor::<K, NC, NM, ND>::new(&pinned(&self.set, u_pin), self.options)?;
        let mut state = Box::new(SmithState::new(&warm)?);
        for _ in 1..settle_steps(&self.set, &self.options) {
            warm.step(&mut state, r, y);
        }
        warm.step_swap(&mut state, &self.law, r, y)?;
        Ok(state)
    }

    /// As [`Plain::try_preset`]: two passes, so the next output is `u`.
    fn try_preset(&mut self, r: K::Phys, y: K::Phys, u: f64) -> Result<(), ConfigError>
    where
        K::Phys: Phys,
    {
        let mut probe = self.settled(r, y, u)?;
        let offset = self.law.step(&mut probe, r, y).to_f64() - u;
        self.state = self.settled(r, y, u - offset)?;
        Ok(())
    }
}

impl<K: Kernel, const D: usize> Law for Smith<K, D>
where
    K::Phys: Phys,
{
    fn ts(&self) -> f64 {
        self.set.ts
    }
    fn step(&mut self, r: f64, y: f64) -> f64 {
        let before = self.state.status().saturated;
        let u = self
            .law
            .step(&mut self.state, K::Phys::from_f64(r), K::Phys::from_f64(y));
        self.saturated = self.state.status().saturated != before;
        u.to_f64()
    }
    fn preset(&mut self, r: f64, y: f64, u: f64) -> bool {
        let ok = self
            .try_preset(K::Phys::from_f64(r), K::Phys::from_f64(y), u)
            .is_ok();
        if !ok {
            self.reset();
        }
        ok
    }
    fn reset(&mut self) {
        // The capacity check passed when the law was built.
        if let Ok(s) = SmithState::new(&self.law) {
            *self.state = s;
        }
    }
    fn saturated(&self) -> bool {
        self.saturated
    }
    fn status(&self) -> Status {
        *self.state.status()
    }
}

/// The law of a validated coefficient set, in the set's number format, as a
/// Smith predictor if the set has a Smith model.
pub fn from_set(set: CoefficientSet, options: Options) -> Result<Box<dyn Law>, ConfigError> {
    Ok(match (set.format, set.smith.is_some()) {
        (NumberFormat::F64, false) => Box::new(Plain::<F64>::new(set, options)?),
        (NumberFormat::F32, false) => Box::new(Plain::<F32>::new(set, options)?),
        (NumberFormat::Q31, false) => Box::new(Plain::<Q31>::new(set, options)?),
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
        Box::new(Smith::<K, DELAY_SMALL>::new(set, options)?)
    } else if need <= DELAY_MEDIUM {
        Box::new(Smith::<K, DELAY_MEDIUM>::new(set, options)?)
    } else {
        Box::new(Smith::<K, DELAY_LARGE>::new(set, options)?)
    })
}
