//! The control law the process steps: controller-core's runtime façade
//! ([`controller_core::runtime`]), the same code hinf's in-process
//! simulation steps, with the process's error type.

use controller_core::CoefficientSet;
use controller_core::controller::Options;
pub use controller_core::runtime::Law;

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
    controller_core::runtime::from_set(set, Options::default())
        .map_err(|e| LawError::Config(format!("{e:?}")))
}

/// The law of a coefficient blob (decoded and validated by controller-core).
pub fn from_blob(bytes: &[u8]) -> Result<Box<dyn Law>, LawError> {
    let set = CoefficientSet::from_blob(bytes).map_err(|e| LawError::Blob(e.to_string()))?;
    from_set(set)
}

#[cfg(test)]
mod tests {
    use super::*;
    use controller_core::NumberFormat;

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
