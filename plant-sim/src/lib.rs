//! The simulated plant process: the exact discrete plant of `hinf::sim::plant`
//! with noise and pacing, talking to the controller over iceoryx2.
//!
//! Per period k the plant publishes y\[k\] (a [`hinf_wire::Measurement`]) and
//! applies the answer u\[k\] (a [`hinf_wire::Actuation`] with the same sequence
//! number). In [`Mode::Lockstep`] it waits for every answer (simulated time,
//! deterministic); in [`Mode::Realtime`] it paces the loop at ts on absolute
//! monotonic deadlines, applies the safe actuation when an answer misses its
//! deadline, declares the controller lost after a number of misses and accepts
//! a new controller that announces itself, telling it the held actuation so it
//! re-enters without a bump.
#![deny(missing_docs)]

pub mod exchange;
pub mod records;

use std::path::PathBuf;
use std::time::Duration;

use hinf::design::Design;
use hinf::sim::plant::{DiscretePlant, PlantError, PlantOverrides};
use hinf_loop::latency::LatencyDistribution;
use hinf_wire::transport::{RunId, TransportError, WakeMode};
use serde::Serialize;

/// How the plant paces the loop.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Mode {
    /// Simulated time: the next sample goes out as soon as u\[k\] is back.
    Lockstep,
    /// Wall-clock time: one sample per ts on absolute deadlines.
    Realtime,
}

impl std::str::FromStr for Mode {
    type Err = String;
    fn from_str(s: &str) -> Result<Mode, String> {
        match s {
            "lockstep" => Ok(Mode::Lockstep),
            "realtime" => Ok(Mode::Realtime),
            _ => Err(format!(
                "mode must be \"lockstep\" or \"realtime\", not {s:?}"
            )),
        }
    }
}

/// What the plant applies when no valid actuation arrived in time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SafeActuation {
    /// Hold the last applied u.
    Hold,
    /// A fixed value.
    Value(f64),
}

impl std::str::FromStr for SafeActuation {
    type Err = String;
    fn from_str(s: &str) -> Result<SafeActuation, String> {
        if s == "hold" {
            return Ok(SafeActuation::Hold);
        }
        match s.parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(SafeActuation::Value(v)),
            _ => Err(format!(
                "safe actuation must be \"hold\" or a finite number, not {s:?}"
            )),
        }
    }
}

/// Everything that configures one plant run (besides the plant model).
#[derive(Clone, Debug)]
pub struct PlantConfig {
    /// The run's id (service names).
    pub run: RunId,
    /// Pacing.
    pub mode: Mode,
    /// How the plant waits for u\[k\].
    pub wake: WakeMode,
    /// Samples to run.
    pub steps: u64,
    /// The actuation when an answer is missing.
    pub safe: SafeActuation,
    /// Realtime: consecutive missed answers after which the controller is declared lost.
    pub controller_timeout_periods: u32,
    /// Lockstep: how long to wait for an answer before the controller is declared lost.
    pub lockstep_timeout: Duration,
    /// How long to wait for the first controller.
    pub hello_timeout: Duration,
    /// Where to write the records (k, t, r, y, u, status); none: not written.
    pub records: Option<PathBuf>,
    /// Emit a `progress` event every this many samples (none: never).
    pub progress_every: Option<u64>,
    /// Measure the round trip of every exchange (y published → u taken) and,
    /// in realtime, every wake-up's lateness; reported in the summary.
    pub latency: bool,
}

/// Default for [`PlantConfig::controller_timeout_periods`]: two missed answers in a row.
pub const DEFAULT_CONTROLLER_TIMEOUT_PERIODS: u32 = 2;

/// Default for [`PlantConfig::lockstep_timeout`] (a lockstep answer takes
/// microseconds; seconds mean the controller is gone).
pub const DEFAULT_LOCKSTEP_TIMEOUT: Duration = Duration::from_secs(2);

/// Default for [`PlantConfig::hello_timeout`].
pub const DEFAULT_HELLO_TIMEOUT: Duration = Duration::from_secs(20);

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
    /// Apply u\[k\] over the period and advance to k+1.
    fn apply(&mut self, u: f64);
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

/// The counters of a plant run (also its `summary` event).
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct PlantSummary {
    /// Measurements published.
    pub samples: u64,
    /// Actuations applied in time.
    pub answered: u64,
    /// Actuation sequence numbers never received while a controller was
    /// connected: an answer replaced in the one-slot mailbox by the next one
    /// (it came after its deadline), or never sent (the controller did not get
    /// that measurement; it counts that as lost on its side).
    pub superseded: u64,
    /// Actuations received twice.
    pub duplicated: u64,
    /// Actuations that arrived after their period's deadline (not applied).
    pub late: u64,
    /// Periods whose actuation was not there by the deadline (safe actuation applied).
    pub deadline_misses: u64,
    /// Periods in which the plant itself woke a whole period late.
    pub overruns: u64,
    /// Periods run with the safe actuation (misses and controller outages).
    pub safe_periods: u64,
    /// Times a controller was declared lost.
    pub controller_losses: u64,
    /// Controllers that joined (the first one included).
    pub joins: u64,
    /// Messages from other sessions or of another protocol version, ignored.
    pub foreign: u64,
    /// Dead iceoryx2 nodes cleaned at start.
    pub stale_nodes_cleaned: u64,
    /// Every applied actuation answered its own sample, in order, with no gap or duplicate.
    pub contiguous: bool,
    /// With [`PlantConfig::latency`]: the round trips of the answered
    /// exchanges (lockstep: after [`LATENCY_WARMUP`] exchanges; realtime: from k = 1).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rtt: Option<LatencyDistribution>,
    /// Realtime: periods (k ≥ 1) whose deadline had already passed when the
    /// plant went to sleep for it (it was catching up after a stall).
    pub behind_schedule: u64,
    /// With [`PlantConfig::latency`], realtime: how late the plant woke after
    /// each absolute deadline it slept for (k ≥ 1, the periods behind
    /// schedule left out: their lateness is the backlog, not a wake-up).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub wakeup: Option<LatencyDistribution>,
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
    /// No controller announced itself in time.
    #[error("no controller announced itself within {0:?}")]
    NoController(Duration),
    /// Lockstep: the controller stopped answering (a lockstep run cannot go on deterministically).
    #[error("controller lost at k = {k}: no answer within {timeout:?} (lockstep)")]
    ControllerLost {
        /// The sample left unanswered.
        k: u64,
        /// The timeout.
        timeout: Duration,
    },
    /// Writing the records failed.
    #[error("writing the records: {0}")]
    Records(#[from] std::io::Error),
}

impl PlantSimError {
    /// The process exit status for this error: 4 incompatible peer, 3 peer lost, 1 otherwise.
    pub fn exit_code(&self) -> u8 {
        match self {
            PlantSimError::Transport(
                TransportError::IncompatibleVersion { .. }
                | TransportError::IncompatibleTypes { .. }
                | TransportError::Iceoryx2VersionMismatch { .. }
                | TransportError::PeriodMismatch { .. },
            ) => EXIT_INCOMPATIBLE,
            PlantSimError::NoController(_) | PlantSimError::ControllerLost { .. } => EXIT_PEER_LOST,
            _ => 1,
        }
    }
}

/// Exit status of a process whose peer was lost (or never came).
pub const EXIT_PEER_LOST: u8 = 3;

/// Exit status of a process whose peer is incompatible.
pub const EXIT_INCOMPATIBLE: u8 = 4;

pub use exchange::run;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flags_parse_and_bad_values_name_the_condition() {
        assert_eq!("lockstep".parse::<Mode>(), Ok(Mode::Lockstep));
        assert_eq!("realtime".parse::<Mode>(), Ok(Mode::Realtime));
        assert!("fast".parse::<Mode>().unwrap_err().contains("lockstep"));
        assert_eq!("hold".parse::<SafeActuation>(), Ok(SafeActuation::Hold));
        assert_eq!(
            "-0.5".parse::<SafeActuation>(),
            Ok(SafeActuation::Value(-0.5))
        );
        assert!(
            "NaN"
                .parse::<SafeActuation>()
                .unwrap_err()
                .contains("finite")
        );
        assert!("x".parse::<SafeActuation>().is_err());
    }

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
