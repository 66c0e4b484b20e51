//! `run.json`: what `hinf run` writes after a run across processes, and what
//! the demo and the tests read back.

use serde::{Deserialize, Serialize};

use crate::latency::LatencySummary;
use crate::mode::{Mode, Wait};
use crate::summary::{ControllerSummary, PlantSummary};

/// How a child process ended.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum ChildExit {
    /// Its exit code (see [`crate::exit::Exit`]).
    Code(i32),
    /// Ended by a signal: `{"signal": 9}`.
    Signal {
        /// The signal number.
        signal: i32,
    },
}

/// Both children's exits.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Exits {
    /// `plant-sim`.
    pub plant: Option<ChildExit>,
    /// `controller-node`.
    pub controller: Option<ChildExit>,
}

/// How much of the run the records file holds.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RecordsExtent {
    /// Rows in `run.csv`.
    pub rows: u64,
    /// The last sample recorded (none: no row).
    pub last_k: Option<u64>,
}

/// How the run ended, as `hinf run` saw it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Outcome {
    /// Both processes exited with status 0.
    Completed,
    /// A process failed or was stopped; `exit_status`, `stopped_by_hinf`
    /// and `faults` say which and why.
    Failed,
}

/// `run.json`. `Step` is the step-metrics type of the caller (the `hinf`
/// library's), kept generic so that this crate needs no numerics.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunReport<Step> {
    /// The design's name.
    pub name: String,
    /// The run id.
    pub run_id: String,
    /// Pacing.
    pub mode: Mode,
    /// How both processes waited.
    pub wait: Wait,
    /// Samples asked for.
    pub steps: u64,
    /// Samples the plant published (`steps` when the run completed).
    pub samples: Option<u64>,
    /// Samples that never reached the controller (its sequence gaps).
    pub lost: u64,
    /// Actuations the plant never received while a controller was connected.
    pub superseded: Option<u64>,
    /// Samples or actuations received twice, both sides.
    pub duplicated: u64,
    /// Actuations after their deadline.
    pub late: Option<u64>,
    /// Periods without an actuation by the deadline.
    pub deadline_misses: Option<u64>,
    /// Both sides saw every sequence number once, in order.
    pub contiguous: bool,
    /// Realtime: the round trip y published → u received, per exchange.
    pub round_trip: Option<LatencySummary>,
    /// The step metrics of the records (none in a soak or without records).
    pub step: Option<Step>,
    /// Wall-clock time of the run, s.
    pub wall_time_s: f64,
    /// How the two processes ended.
    pub exit_status: Exits,
    /// The plant's counters (none when it did not finish).
    pub plant: Option<PlantSummary>,
    /// The controller's counters (none when it did not finish).
    pub controller: Option<ControllerSummary>,
    /// The `error`, `controller_lost` and `plant_lost` events of both sides,
    /// as printed.
    pub faults: Vec<crate::event::Event>,
    /// Completed, or not.
    pub outcome: Outcome,
    /// The processes `hinf run` stopped (SIGTERM) after their peer failed
    /// or a deadline passed.
    pub stopped_by_hinf: Vec<String>,
    /// The deadline that passed, if `hinf run` stopped the pair for one:
    /// what did not come (a process's `ready` event, or the run's end).
    #[serde(default)]
    pub overdue: Option<String>,
    /// How far `run.csv` goes (none in a soak or when it could not be read).
    pub records: Option<RecordsExtent>,
    /// What `hinf run` itself could not do (read the records, draw the
    /// plot), and a step response that had not settled when the run ended
    /// (`step.settled` false: the metrics describe a truncated response).
    pub problems: Vec<String>,
    /// The link between the two hosts (`hinf run --link`), absent for a local run.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub link: Option<crate::link::LinkReport>,
}
