//! What the processes tell their parent: one JSON object per line on stdout,
//! `{"event": NAME, ...}`, flushed at once so that a parent (`hinf run`, a
//! test) can synchronise on it. Human-readable messages go to stderr.
//!
//! | event | who | when |
//! |---|---|---|
//! | `ready` | both | the services are open; the process waits for its peer |
//! | `joined` | both | a peer joined (the first one, or a rejoin after a loss) |
//! | `rejected` | plant | a controller's hello was refused, with the reason; the plant goes on |
//! | `refused` | controller | a second plant answered its hello and was refused; the controller goes on |
//! | `peer_stalled` | both | the peer was silent past its timeout but its process is alive |
//! | `controller_lost` | plant | the controller missed its deadlines; the safe actuation is applied |
//! | `plant_lost` | controller | no measurement within the timeout |
//! | `dropped` | controller | the plant declared this controller lost |
//! | `progress` | plant | every `--progress-every` samples |
//! | `anomaly`, `anomalies_suppressed` | both | a sequence gap, duplicate or late sample (at most [`MAX_ANOMALY_EVENTS`]) |
//! | `stale_cleaned` | both | dead iceoryx2 nodes of earlier runs were removed at start |
//! | `realtime_scheduling` | both | SCHED_FIFO was granted |
//! | `latency` | `iox2-pingpong ping` | the round-trip distribution |
//! | `echo_ready` | `loopbench echo` | the socket echo is bound, at this address |
//! | `summary` | every process | the run's counters ([`Summary`]) as it ends with status 0 |
//! | `error` | every process | why it ends with a non-zero status |

use std::io::Write;

use serde::{Deserialize, Serialize};

use crate::latency::LatencyDistribution;
use crate::mode::{Mode, Wait};
use crate::summary::Summary;

/// The key holding the event's name.
pub const EVENT_KEY: &str = "event";

/// One event line.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "event", rename_all = "snake_case")]
pub enum Event {
    /// The services are open; the process waits for its peer.
    Ready {
        /// The run id.
        run: String,
        /// The process id.
        pid: u32,
        /// The plant's pacing (the plant only).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        mode: Option<Mode>,
        /// How the process waits.
        wake: Wait,
        /// The sample period, s.
        ts: f64,
        /// Samples to run (the plant only).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        steps: Option<u64>,
        /// The iceoryx2 config file of this user's domain, for a foreign
        /// peer to load (`hinf run --plant-cmd` passes it on).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        iox2_config: Option<String>,
    },
    /// A peer joined.
    Joined {
        /// The first sample of the session.
        k: u64,
        /// The session number.
        session: u64,
        /// The peer's process id: in the plant's report its controller's, in
        /// the controller's report its plant's.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        pid: Option<u32>,
        /// A rejoin after a loss: the held u is offered.
        resume: bool,
        /// The controller preset its state from the held u (the controller's report only).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        preset: Option<bool>,
        /// The u the plant holds.
        u_hold: f64,
        /// How the controller waits (the plant's report only).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        wake: Option<Wait>,
    },
    /// The plant refused a controller's hello (the plant's run goes on).
    Rejected {
        /// The controller's session.
        session: u64,
        /// The controller's process id.
        pid: u32,
        /// The reason's name: `version`, `period`, `design_identity`,
        /// `run_taken` or `other` (the wire's refusal code).
        reason: String,
        /// Why, in words.
        message: String,
    },
    /// The controller refused a plant instance: it is bound to another one
    /// (the controller's run goes on).
    Refused {
        /// The refused plant instance.
        plant: u64,
        /// Its process id.
        pid: u32,
        /// The reason's name (as in `rejected`).
        reason: String,
    },
    /// A peer was silent past its timeout but its process is alive: a stall,
    /// waited out (up to the stall limit) instead of declared a loss.
    PeerStalled {
        /// `plant` or `controller`.
        peer: String,
        /// Silence when the stall was noticed, s.
        silent_s: f64,
    },
    /// The plant declared its controller lost.
    ControllerLost {
        /// The period at which it did.
        k: u64,
        /// The last period answered in time.
        last_answered: Option<u64>,
        /// Missed periods in a row.
        periods: u32,
        /// The lost session.
        session: u64,
        /// The actuation applied from now on.
        safe_u: f64,
    },
    /// The controller heard nothing from the plant within its timeout.
    PlantLost {
        /// The last sample received.
        last_k: u64,
        /// Silence at detection, periods.
        silent_periods: f64,
        /// Silence at detection, s.
        silent_s: f64,
    },
    /// The plant declared this controller lost.
    Dropped {
        /// The last sample this controller answered (none yet).
        last_k: Option<u64>,
    },
    /// Progress of a long run.
    Progress {
        /// The sample.
        k: u64,
        /// The actuation applied.
        u: f64,
        /// The output measured.
        y: f64,
        /// A controller is connected.
        linked: bool,
    },
    /// A sequence anomaly.
    Anomaly {
        /// `gap`, `duplicate` or `late`.
        kind: String,
        /// The sequence number.
        seq: u64,
        /// Which side saw it: `plant` or `controller`.
        side: String,
        /// Gap: how many sequence numbers are missing.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        missing: Option<u64>,
        /// Late: the period it arrived in.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        k: Option<u64>,
    },
    /// More anomalies than [`MAX_ANOMALY_EVENTS`]: later ones are only counted.
    AnomaliesSuppressed {
        /// The number reported before suppression.
        after: u32,
    },
    /// Dead iceoryx2 nodes of earlier runs were removed.
    StaleCleaned {
        /// How many.
        nodes: u64,
    },
    /// SCHED_FIFO was granted.
    RealtimeScheduling {
        /// The priority.
        priority: i32,
    },
    /// The round-trip distribution of a ping run.
    Latency(LatencyDistribution),
    /// A socket echo (`loopbench echo`) is bound and waits for pings.
    EchoReady {
        /// The address the pinger sends to.
        addr: String,
    },
    /// The run's counters, as the process ends with status 0.
    Summary(Summary),
    /// Why the process ends with a non-zero status.
    Error {
        /// The violated condition or the failure, in words.
        message: String,
        /// The exit status that follows.
        exit_code: u8,
    },
}

impl Event {
    /// The event's name (the value of `"event"`).
    pub fn name(&self) -> &'static str {
        match self {
            Event::Ready { .. } => "ready",
            Event::Joined { .. } => "joined",
            Event::Rejected { .. } => "rejected",
            Event::Refused { .. } => "refused",
            Event::PeerStalled { .. } => "peer_stalled",
            Event::ControllerLost { .. } => "controller_lost",
            Event::PlantLost { .. } => "plant_lost",
            Event::Dropped { .. } => "dropped",
            Event::Progress { .. } => "progress",
            Event::Anomaly { .. } => "anomaly",
            Event::AnomaliesSuppressed { .. } => "anomalies_suppressed",
            Event::StaleCleaned { .. } => "stale_cleaned",
            Event::RealtimeScheduling { .. } => "realtime_scheduling",
            Event::Latency(_) => "latency",
            Event::EchoReady { .. } => "echo_ready",
            Event::Summary(_) => "summary",
            Event::Error { .. } => "error",
        }
    }

    /// The event as its line (no newline).
    pub fn to_line(&self) -> String {
        serde_json::to_string(self).unwrap_or_else(|e| {
            // Serialising plain data cannot fail; say so if it ever does.
            format!("{{\"event\":\"error\",\"message\":\"event encoding: {e}\",\"exit_code\":1}}")
        })
    }

    /// Parse an event line; `None` for anything that is not one of ours.
    pub fn parse(line: &str) -> Option<Event> {
        serde_json::from_str(line.trim()).ok()
    }
}

/// Print one event line on stdout and flush it. Write errors (the parent
/// closed the pipe) are ignored: reporting never stops the loop.
pub fn emit(event: &Event) {
    let mut out = std::io::stdout().lock();
    let _ = writeln!(out, "{}", event.to_line());
    let _ = out.flush();
}

/// Sequence anomalies (gaps, duplicates, late samples) reported one event
/// line each, up to this many per process; later ones are only counted (the
/// counters are in the summary), so a storm cannot flood the parent.
pub const MAX_ANOMALY_EVENTS: u32 = 100;

/// Which side of the loop saw an anomaly.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Side {
    /// The plant.
    Plant,
    /// The controller.
    Controller,
}

/// Reports sequence anomalies as `anomaly` events (see [`MAX_ANOMALY_EVENTS`]).
#[derive(Debug)]
pub struct AnomalyLog {
    side: Side,
    emitted: u32,
}

impl AnomalyLog {
    /// A log for one side.
    pub fn new(side: Side) -> AnomalyLog {
        AnomalyLog { side, emitted: 0 }
    }

    /// `missing` sequence numbers before `seq`.
    pub fn gap(&mut self, seq: u64, missing: u64) {
        self.report("gap", seq, Some(missing), None);
    }

    /// `seq` arrived twice.
    pub fn duplicate(&mut self, seq: u64) {
        self.report("duplicate", seq, None, None);
    }

    /// The answer to `seq` arrived in period `k`, after its deadline.
    pub fn late(&mut self, seq: u64, k: u64) {
        self.report("late", seq, None, Some(k));
    }

    fn report(&mut self, kind: &str, seq: u64, missing: Option<u64>, k: Option<u64>) {
        if self.emitted < MAX_ANOMALY_EVENTS {
            emit(&Event::Anomaly {
                kind: kind.into(),
                seq,
                side: match self.side {
                    Side::Plant => "plant".into(),
                    Side::Controller => "controller".into(),
                },
                missing,
                k,
            });
        } else if self.emitted == MAX_ANOMALY_EVENTS {
            emit(&Event::AnomaliesSuppressed {
                after: MAX_ANOMALY_EVENTS,
            });
        }
        self.emitted = self.emitted.saturating_add(1);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::summary::{ControllerSummary, EchoSummary, PlantSummary};

    #[test]
    fn every_event_round_trips_through_its_line() {
        let events = [
            Event::Ready {
                run: "r1".into(),
                pid: 7,
                mode: Some(Mode::Lockstep),
                wake: Wait::Event,
                ts: 0.05,
                steps: Some(10),
                iox2_config: Some("/run/user/0/hinf-iox2/iceoryx2.toml".into()),
            },
            Event::Joined {
                k: 3,
                session: 9,
                pid: None,
                resume: true,
                preset: Some(true),
                u_hold: 0.25,
                wake: None,
            },
            Event::ControllerLost {
                k: 5,
                last_answered: None,
                periods: 2,
                session: 9,
                safe_u: 0.0,
            },
            Event::Summary(Summary::Plant(Box::new(PlantSummary {
                samples: 4,
                answered: 4,
                contiguous: true,
                ..PlantSummary::default()
            }))),
            Event::Summary(Summary::Controller(ControllerSummary {
                samples: 4,
                contiguous: true,
                ..ControllerSummary::default()
            })),
            Event::Summary(Summary::Echo(EchoSummary { answered: 3 })),
            Event::Error {
                message: "x".into(),
                exit_code: 3,
            },
        ];
        for e in events {
            let line = e.to_line();
            assert!(
                line.contains(&format!("\"event\":\"{}\"", e.name())),
                "{line}"
            );
            assert_eq!(Event::parse(&line), Some(e), "{line}");
        }
        assert_eq!(Event::parse("plant-sim: a human message"), None);
        assert_eq!(Event::parse("{\"k\": 1}"), None);
    }
}
