//! The control law the process steps: a small trait over controller-core's
//! runtime, so the exchange does not care about the number format.

/// A discrete control law: one call per sample.
pub trait Law {
    /// The sample period the law was discretised at, s.
    fn ts(&self) -> f64;
    /// u[k] from r[k] and y[k].
    fn step(&mut self, r: f64, y: f64) -> f64;
    /// Set the state as if the loop had been in steady state at (r, y) with
    /// the actuation `u`: the next [`step`](Law::step) then starts from `u`
    /// (bumpless re-entry after a controller restart).
    fn preset(&mut self, r: f64, y: f64, u: f64);
    /// Back to the initial (zero) state.
    fn reset(&mut self);
    /// Whether the last output was clipped to the actuator limits.
    fn saturated(&self) -> bool;
}

/// STOPGAP until controller-core's runtime lands: a proportional law at ts = 0.05 s.
struct Stopgap {
    u: f64,
}

impl Law for Stopgap {
    fn ts(&self) -> f64 {
        0.05
    }
    fn step(&mut self, r: f64, y: f64) -> f64 {
        self.u = 0.5 * (r - y);
        self.u
    }
    fn preset(&mut self, _r: f64, _y: f64, u: f64) {
        self.u = u;
    }
    fn reset(&mut self) {
        self.u = 0.0;
    }
    fn saturated(&self) -> bool {
        false
    }
}

/// The names of the built-in coefficient sets.
pub fn builtin_names() -> Vec<String> {
    vec!["stopgap".to_string()]
}

/// The law of a built-in coefficient set.
pub fn from_design(name: &str) -> Result<Box<dyn Law>, String> {
    match name {
        "stopgap" => Ok(Box::new(Stopgap { u: 0.0 })),
        _ => Err(format!("no built-in coefficient set named {name:?}")),
    }
}

/// The law of a coefficient blob.
pub fn from_blob(bytes: &[u8]) -> Result<Box<dyn Law>, String> {
    let _set = controller_core::CoefficientSet::from_blob(bytes)
        .map_err(|e| format!("invalid blob: {e:?}"))?;
    Err("blob laws need controller-core's runtime".to_string())
}
