//! The control law the process steps: a small trait over controller-core's
//! runtime ([`Controller`] or [`SmithPredictor`] in f32, f64 or Q31, chosen by
//! the coefficient set), so the exchange does not care about the number format.
//!
//! Capacities are the runtime's maxima ([`MAX_SECTIONS`] sections each, a
//! delay line of [`MAX_DELAY_SAMPLES`]); a smaller set is padded with
//! pass-through sections by controller-core.

use controller_core::CoefficientSet;
use controller_core::NumberFormat;
use controller_core::coefficients::{MAX_DELAY_SAMPLES, MAX_SECTIONS, Section};
use controller_core::controller::{
    ConfigError, Controller, ControllerState, Options, SmithPredictor, SmithState,
};
use controller_core::kernel::{F32, F64, Kernel, Q31};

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
        s.a2.abs().sqrt()
    } else {
        let sq = disc.sqrt();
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
        (PRESET_SETTLE_EPS.ln() / rho.ln()).ceil() as usize
    } else {
        MAX_PRESET_STEPS
    };
    (settle + delay).clamp(1, MAX_PRESET_STEPS)
}

/// Conversion between the process's f64 and a kernel's physical type.
trait Phys: Copy {
    fn from_f64(x: f64) -> Self;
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
}

/// A coefficient set that cannot be run.
#[derive(Debug, thiserror::Error)]
pub enum LawError {
    /// The blob does not decode or validate.
    #[error("invalid coefficient blob: {0}")]
    Blob(String),
    /// The set does not fit the runtime.
    #[error("coefficient set cannot be run: {0}")]
    Config(String),
    /// No built-in set has this name.
    #[error("no built-in coefficient set named {name:?} (built in: {known})")]
    UnknownDesign {
        /// The name asked for.
        name: String,
        /// The names there are.
        known: String,
    },
}

/// The law of a validated coefficient set, in the set's number format, as a
/// Smith predictor if the set has a Smith model.
pub fn from_set(set: CoefficientSet) -> Result<Box<dyn Law>, LawError> {
    let options = Options::default();
    let cfg = |e: ConfigError| LawError::Config(format!("{e:?}"));
    Ok(match (set.format, set.smith.is_some()) {
        (NumberFormat::F64, false) => Box::new(Plain::<F64>::new(set, options).map_err(cfg)?),
        (NumberFormat::F32, false) => Box::new(Plain::<F32>::new(set, options).map_err(cfg)?),
        (NumberFormat::Q31, false) => Box::new(Plain::<Q31>::new(set, options).map_err(cfg)?),
        (NumberFormat::F64, true) => smith::<F64>(set, options)?,
        (NumberFormat::F32, true) => smith::<F32>(set, options)?,
        (NumberFormat::Q31, true) => smith::<Q31>(set, options)?,
    })
}

/// A Smith predictor with the smallest delay line that holds the set's delay.
fn smith<K: Kernel + 'static>(
    set: CoefficientSet,
    options: Options,
) -> Result<Box<dyn Law>, LawError>
where
    K::Phys: Phys,
{
    let cfg = |e: ConfigError| LawError::Config(format!("{e:?}"));
    let need = SmithPredictor::<K, NC, NM, ND>::new(&set, options)
        .map_err(cfg)?
        .delay_len() as usize;
    Ok(if need <= DELAY_SMALL {
        Box::new(Smith::<K, DELAY_SMALL>::new(set, options).map_err(cfg)?)
    } else if need <= DELAY_MEDIUM {
        Box::new(Smith::<K, DELAY_MEDIUM>::new(set, options).map_err(cfg)?)
    } else {
        Box::new(Smith::<K, DELAY_LARGE>::new(set, options).map_err(cfg)?)
    })
}

/// The law of a coefficient blob (decoded and validated by controller-core).
pub fn from_blob(bytes: &[u8]) -> Result<Box<dyn Law>, LawError> {
    let set = CoefficientSet::from_blob(bytes).map_err(|e| LawError::Blob(e.to_string()))?;
    from_set(set)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// How close a preset's first output comes to the actuation it was preset
    /// to, relative to max(1, |u|): the pin window (1e-12) plus Q31 output
    /// rounding (full scale 2^-31 ≈ 5e-9 for ±10), with margin.
    const PRESET_TOL: f64 = 1e-6;

    fn set_in(name: &str, format: NumberFormat) -> CoefficientSet {
        let mut set = crate::designs::find(name).expect("a built-in design");
        if format != NumberFormat::Q31 {
            set.format = format;
        }
        set
    }

    #[test]
    fn a_preset_law_starts_from_the_held_actuation() {
        for name in ["smith-k0.5", "fig5-k50"] {
            for format in [NumberFormat::F64, NumberFormat::F32, NumberFormat::Q31] {
                let set = set_in(name, format);
                let mut law = from_set(set.clone()).unwrap();
                // Far from rest: the error is 0.3, the held u 0.7.
                let (r, y, u_hold) = (1.0, 0.7, 0.7);
                assert!(law.preset(r, y, u_hold), "{name} {format}");
                let u = law.step(r, y);
                assert!(
                    (u - u_hold).abs() <= PRESET_TOL * u_hold.abs().max(1.0),
                    "{name} {format}: first output {u} after a preset to {u_hold}"
                );
                // Without the preset the same sample gives a visibly different u.
                let mut cold = from_set(set).unwrap();
                assert!(
                    (cold.step(r, y) - u_hold).abs() > 1e3 * PRESET_TOL,
                    "{name} {format}"
                );
            }
        }
    }

    #[test]
    fn a_reset_law_repeats_its_run() {
        let mut law = from_set(set_in("smith-k0.5", NumberFormat::F64)).unwrap();
        let run = |law: &mut Box<dyn Law>| {
            (0..200)
                .map(|k| law.step(1.0, k as f64 * 1e-3))
                .collect::<Vec<_>>()
        };
        let first = run(&mut law);
        law.reset();
        assert_eq!(first, run(&mut law));
    }

    #[test]
    fn a_corrupt_blob_is_refused() {
        let blob = crate::designs::blob("smith-k0.5").unwrap();
        assert!(from_blob(blob).is_ok());
        let mut bad = blob.to_vec();
        let mid = bad.len() / 2;
        bad[mid] ^= 0x40;
        assert!(matches!(from_blob(&bad), Err(LawError::Blob(_))));
    }
}
