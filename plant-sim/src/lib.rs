//! The simulated plant process: the exact discrete plant of `hinf::sim::plant`
//! with noise and pacing, talking to the controller over iceoryx2.
//!
//! Per period k the plant publishes y\[k\] (a [`hinf_wire::Measurement`]) and
//! applies the answer u\[k\] (a [`hinf_wire::Actuation`] with the same sequence
//! number). In [`Mode::Lockstep`] it waits for every answer (simulated time,
//! deterministic); in [`Mode::Realtime`] it paces the loop at ts on absolute
//! monotonic deadlines, applies the safe actuation when an answer misses its
//! deadline (in both modes also when an answer's u is NaN or infinite: a
//! non-finite u never reaches the plant; the period is flagged
//! `SAFE_ACTUATION` and counted in `PlantSummary::nonfinite_actuations`,
//! see [`plant_side::actuation`]), declares the controller lost after a number of misses and accepts
//! a new controller that announces itself, telling it the held actuation so it
//! re-enters without a bump.
//!
//! - [`plant_side`]: the plant's side of the protocol (admission, pacing, the
//!   safe actuation, losing and re-admitting a controller); the controller's
//!   side is `controller_node::controller_side`;
//! - [`DesignPlant`]: the design's sampled plant behind the [`LoopPlant`] trait;
//! - [`PlantConfig`]: what configures a run (built from `hinf_loop::args::PlantArgs`).
#![deny(missing_docs)]

pub mod arrival;
pub mod plant_side;

use std::path::PathBuf;
use std::time::Duration;

use hinf::design::Design;
use hinf::sim::plant::{DiscretePlant, PlantError, PlantOverrides};
use hinf_loop::args::SafeActuation;
use hinf_loop::deadline::Deadline;
use hinf_loop::exit::Exit;
use hinf_loop::mode::Mode;
use hinf_loop::mode::Wait;
use hinf_loop::run_id::RunId;
use hinf_wire::transport::TransportError;

/// Everything that configures one plant run (besides the plant model).
#[derive(Clone, Debug)]
pub struct PlantConfig {
    /// The run's id (service names).
    pub run: RunId,
    /// Pacing.
    pub mode: Mode,
    /// How the plant waits for u\[k\].
    pub wake: Wait,
    /// Samples to run.
    pub steps: u64,
    /// The actuation when an answer is missing.
    pub safe: SafeActuation,
    /// Silence after which the controller is declared lost (realtime: in
    /// missed periods, rounded up; lockstep: unless its process is alive).
    pub controller_timeout: Deadline,
    /// How long to wait for the first controller.
    pub hello_timeout: Duration,
    /// Lockstep: how long a silent controller whose process is alive is waited out.
    pub stall_limit: Duration,
    /// The [plant identity](hinf_wire::plant_identity) of the simulated
    /// plant, checked against each controller's hello.
    pub identity: u64,
    /// Where to write the records (k, t, r, y, u, status); none: not written.
    pub records: Option<PathBuf>,
    /// Emit a `progress` event every this many samples (none: never).
    pub progress_every: Option<u64>,
    /// Measure the round trip of every exchange (y published → u taken) and,
    /// in realtime, every wake-up's lateness; reported in the summary.
    pub latency: bool,
    /// When u\[k\] takes effect (arrival: realtime only).
    pub apply: hinf_loop::args::Apply,
}

/// One sample of the plant side of the loop.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlantSample {
    /// Sample time k·ts, s.
    pub t: f64,
    /// The reference r\[k\].
    pub r: f64,
    /// The measured output y\[k\].
    pub y: f64,
}

/// What the plant process steps: y\[k\] and r\[k\] out, u\[k\] in.
pub trait LoopPlant {
    /// The sample period, s.
    fn ts(&self) -> f64;
    /// The current sample (t, r\[k\], y\[k\]); does not advance.
    fn sample(&self) -> PlantSample;
    /// Apply u\[k\] over the period and advance to k+1 ([`plant_side::run`]
    /// passes only finite values).
    fn apply(&mut self, u: f64);
    /// Apply u\[k\] from `after` seconds into the period on (it arrived
    /// then; u\[k−1\] acts until then) and advance to k+1. A plant that
    /// cannot do so applies it over the whole period.
    fn apply_after(&mut self, u: f64, after: f64) {
        let _ = after;
        self.apply(u);
    }
}

/// The design's plant: [`hinf::sim::plant::DiscretePlant`] with the design's
/// reference (a step of `sim.reference` at t = 0).
pub struct DesignPlant {
    plant: DiscretePlant,
    reference: f64,
}

impl DesignPlant {
    /// The plant of a design, with overrides (true delay, noise, seed, ts).
    pub fn new(design: &Design, overrides: &PlantOverrides) -> Result<DesignPlant, PlantError> {
        Ok(DesignPlant {
            plant: DiscretePlant::from_design(design, overrides)?,
            reference: design.sim.reference,
        })
    }
}

impl LoopPlant for DesignPlant {
    fn ts(&self) -> f64 {
        self.plant.ts()
    }
    fn sample(&self) -> PlantSample {
        PlantSample {
            t: self.plant.time(),
            r: self.reference,
            y: self.plant.output(),
        }
    }
    fn apply(&mut self, u: f64) {
        self.plant.step(u);
    }
}

/// Lockstep exchanges run before the round trips are recorded (connection
/// set-up, cold caches).
pub const LATENCY_WARMUP: u64 = hinf_loop::latency::WARMUP_ROUND_TRIPS as u64;

/// What stops a plant run.
#[derive(Debug, thiserror::Error)]
pub enum PlantSimError {
    /// The transport failed (or the peer is incompatible).
    #[error(transparent)]
    Transport(#[from] TransportError),
    /// No (acceptable) controller announced itself in time.
    #[error("no controller announced itself within {waited:?}{}", refused.as_ref().map_or(String::new(), |r| format!("; refused: {r}")))]
    NoController {
        /// How long the plant waited.
        waited: Duration,
        /// The last controller it refused meanwhile, and why.
        refused: Option<String>,
    },
    /// Lockstep: the controller stopped answering (a lockstep run cannot go
    /// on deterministically): its process is gone, or stalled past the limit.
    #[error(
        "controller lost at k = {k}: no answer for {timeout:?} (lockstep), and its process is gone or stalled past --stall-limit"
    )]
    ControllerLost {
        /// The sample left unanswered.
        k: u64,
        /// The silence at detection.
        timeout: Duration,
    },
    /// Writing the records failed.
    #[error("writing the records: {0}")]
    Records(#[from] std::io::Error),
}

impl PlantSimError {
    /// The process exit status for this error: incompatible peer, peer lost, or failed.
    pub fn exit(&self) -> Exit {
        match self {
            PlantSimError::Transport(e) => e.exit(),
            // Only unacceptable controllers came: that is the reason.
            PlantSimError::NoController {
                refused: Some(_), ..
            } => Exit::Incompatible,
            PlantSimError::NoController { .. } | PlantSimError::ControllerLost { .. } => {
                Exit::PeerLost
            }
            _ => Exit::Failed,
        }
    }
}

pub use plant_side::run;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_design_plant_is_the_hinf_discrete_plant_with_the_design_reference() {
        let path =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../designs/smith-k0.5.toml");
        let design = Design::load(&path).unwrap();
        let mut ours = DesignPlant::new(&design, &PlantOverrides::default()).unwrap();
        let mut theirs = DiscretePlant::from_design(&design, &PlantOverrides::default()).unwrap();
        for k in 0..200 {
            let s = ours.sample();
            assert_eq!(
                (s.t, s.y, s.r),
                (theirs.time(), theirs.output(), design.sim.reference)
            );
            let u = (k as f64 * 0.1).sin();
            ours.apply(u);
            theirs.step(u);
        }
    }
}
