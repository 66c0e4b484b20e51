//! The counters a process reports when its run ends (its `summary` event).

use serde::{Deserialize, Serialize};

use crate::latency::LatencyDistribution;

/// The counters of a plant run.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PlantSummary {
    /// Measurements published.
    pub samples: u64,
    /// Actuations applied in time (a non-finite one is not applied).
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
    /// Periods run with the safe actuation (misses, controller outages and
    /// non-finite answers).
    pub safe_periods: u64,
    /// Answers in time whose u was NaN or infinite: not applied (the plant
    /// applied the safe actuation, flagged `SAFE_ACTUATION`, and counts them in
    /// `safe_periods` too, not in `answered`, so such a run is not `contiguous`).
    #[serde(default)]
    pub nonfinite_actuations: u64,
    /// Times a controller was declared lost.
    pub controller_losses: u64,
    /// Controllers that joined (the first one included).
    pub joins: u64,
    /// Messages from other sessions or of another protocol version, ignored.
    pub foreign: u64,
    /// Controllers' hellos refused (another version, period or plant, or the
    /// run already taken); the run went on.
    #[serde(default)]
    pub refused: u64,
    /// Lockstep: silences past the timeout from a controller whose process
    /// was alive, waited out.
    #[serde(default)]
    pub peer_stalls: u64,
    /// Dead iceoryx2 nodes cleaned at start.
    pub stale_nodes_cleaned: u64,
    /// Every applied actuation answered its own sample, in order, with no gap or duplicate.
    pub contiguous: bool,
    /// With latency measurement on: the round trips of the answered exchanges
    /// (lockstep: after the warm-up exchanges; realtime: from k = 1).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rtt: Option<LatencyDistribution>,
    /// Realtime: periods (k ≥ 1) whose deadline had already passed when the
    /// plant went to sleep for it (it was catching up after a stall).
    pub behind_schedule: u64,
    /// With latency measurement on, realtime: how late the plant woke after
    /// each absolute deadline it slept for (k ≥ 1, the periods behind
    /// schedule left out: their lateness is the backlog, not a wake-up).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub wakeup: Option<LatencyDistribution>,
    /// A stop request (SIGTERM) ended the run before this period; the
    /// records and counters cover the periods before it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stopped_at: Option<u64>,
}

/// The counters of a controller run.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ControllerSummary {
    /// Measurements answered.
    pub samples: u64,
    /// Measurement sequence numbers that never arrived.
    pub lost: u64,
    /// Measurements received twice (not answered again).
    pub duplicated: u64,
    /// Actuations clipped to the limits.
    pub saturated: u64,
    /// Plants (or plant sessions) joined.
    pub joins: u64,
    /// Times the plant went silent.
    pub plant_losses: u64,
    /// Second plants that answered this controller's hello and were refused.
    #[serde(default)]
    pub refused: u64,
    /// Silences past the timeout from a plant whose process was alive, waited out.
    #[serde(default)]
    pub peer_stalls: u64,
    /// Dead iceoryx2 nodes cleaned at start.
    pub stale_nodes_cleaned: u64,
    /// No gap and no duplicate over the whole run.
    pub contiguous: bool,
}

/// The counters of an echo end (`iox2-pingpong echo`, `loopbench echo`).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct EchoSummary {
    /// Pings answered.
    pub answered: u64,
}

/// Whichever process reported: the `summary` event's body.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum Summary {
    /// From `plant-sim` (boxed: its latency distributions make it the large one).
    Plant(Box<PlantSummary>),
    /// From `controller-node`.
    Controller(ControllerSummary),
    /// From `iox2-pingpong echo` or `loopbench echo`.
    Echo(EchoSummary),
}
