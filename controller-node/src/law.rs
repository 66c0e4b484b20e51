//! The control law the process steps: a small trait over controller-core's
//! runtime ([`Controller`] or [`SmithPredictor`] in f32, f64 or Q31, chosen by
//! the coefficient set), so the exchange does not care about the number format.
//!
//! Capacities are the runtime's maxima ([`MAX_SECTIONS`] sections each, a
//! delay line of [`MAX_DELAY_SAMPLES`]); a smaller set is padded with
//! pass-through sections by controller-core.

use controller_core::CoefficientSet;
use controller_core::NumberFormat;
use controller_core::coefficients::{MAX_DELAY_SAMPLES, MAX_SECTIONS};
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
/// Delay-line entries held.
const D: usize = MAX_DELAY_SAMPLES as usize;

/// Half-width of the actuator window a preset pins u to, relative to max(1, |u|):
/// far below any actuator resolution, wide enough to be a valid (u_min < u_max) set.
const PRESET_WINDOW: f64 = 1e-12;

/// Warm-up steps of a preset beyond the delay line's length: the Smith model's
/// and the law's stable states settle geometrically; 4096 samples take the
/// slowest pole of the paper's designs (e^(−ts), ts = 0.05 s) below f64 rounding.
const PRESET_SETTLE_STEPS: usize = 4096;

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

    fn try_preset(&mut self, r: K::Phys, y: K::Phys, u: f64) -> Result<(), ConfigError> {
        let mut warm = Controller::<K, NC>::new(&pinned(&self.set, u), self.options)?;
        let mut state = ControllerState::new(&warm);
        for _ in 1..PRESET_SETTLE_STEPS {
            warm.step(&mut state, r, y);
        }
        // The last warm-up step installs the real limits bumplessly.
        warm.step_swap(&mut state, &self.law, r, y)?;
        self.state = state;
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
struct Smith<K: Kernel> {
    set: CoefficientSet,
    options: Options,
    law: SmithPredictor<K, NC, NM, ND>,
    state: Box<SmithState<K, NC, NM, ND, D>>,
    saturated: bool,
}

impl<K: Kernel> Smith<K> {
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

    fn try_preset(&mut self, r: K::Phys, y: K::Phys, u: f64) -> Result<(), ConfigError> {
        let mut warm = SmithPredictor::<K, NC, NM, ND>::new(&pinned(&self.set, u), self.options)?;
        let mut state = Box::new(SmithState::new(&warm)?);
        for _ in 1..warm.delay_len() as usize + PRESET_SETTLE_STEPS {
            warm.step(&mut state, r, y);
        }
        warm.step_swap(&mut state, &self.law, r, y)?;
        self.state = state;
        Ok(())
    }
}

impl<K: Kernel> Law for Smith<K>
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
        (NumberFormat::F64, true) => Box::new(Smith::<F64>::new(set, options).map_err(cfg)?),
        (NumberFormat::F32, true) => Box::new(Smith::<F32>::new(set, options).map_err(cfg)?),
        (NumberFormat::Q31, true) => Box::new(Smith::<Q31>::new(set, options).map_err(cfg)?),
    })
}

/// The law of a coefficient blob (decoded and validated by controller-core).
pub fn from_blob(bytes: &[u8]) -> Result<Box<dyn Law>, LawError> {
    let set = CoefficientSet::from_blob(bytes).map_err(|e| LawError::Blob(format!("{e:?}")))?;
    from_set(set)
}
