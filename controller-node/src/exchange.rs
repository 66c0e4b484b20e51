//! The controller's side of the per-period exchange: announce itself, answer
//! every measurement, notice a dead plant on its own deadline.

use std::time::Duration;

use hinf_wire::clock::Monotonic;
use hinf_wire::report::{AnomalyLog, emit};
use hinf_wire::transport::{
    self, ControllerPorts, SeqCounter, SeqVerdict, TransportError, Waiter, WakeMode,
};
use hinf_wire::{
    Actuation, Hello, Measurement, PROTOCOL_VERSION, controller_status, hello_flags, plant_status,
};
use serde::Serialize;
use serde_json::json;

use crate::law::Law;

/// What the controller does when its plant goes silent.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum OnPlantLost {
    /// Report and exit (status 3).
    Exit,
    /// Report, reset the law and wait for a new plant.
    Wait,
}

impl std::str::FromStr for OnPlantLost {
    type Err = String;
    fn from_str(s: &str) -> Result<OnPlantLost, String> {
        match s {
            "exit" => Ok(OnPlantLost::Exit),
            "wait" => Ok(OnPlantLost::Wait),
            _ => Err(format!("on plant loss: \"exit\" or \"wait\", not {s:?}")),
        }
    }
}

/// Everything that configures the controller's exchange.
#[derive(Clone, Debug)]
pub struct ControllerConfig {
    /// The run id (service names).
    pub run: hinf_wire::transport::RunId,
    /// How to wait for y\[k\].
    pub wake: WakeMode,
    /// What to do when the plant goes silent.
    pub on_plant_lost: OnPlantLost,
    /// Realtime: periods of silence after the last measurement that mean the plant is gone.
    pub plant_timeout_periods: f64,
    /// Lockstep: silence that means the plant is gone.
    pub lockstep_timeout: Duration,
    /// How long to look for a plant before giving up.
    pub hello_timeout: Duration,
}

/// Default for [`ControllerConfig::plant_timeout_periods`]: half a period of
/// slack after the expected sample, so a dead plant is noticed within two periods.
pub const DEFAULT_PLANT_TIMEOUT_PERIODS: f64 = 1.5;

/// Default for [`ControllerConfig::lockstep_timeout`].
pub const DEFAULT_LOCKSTEP_TIMEOUT: Duration = Duration::from_secs(2);

/// Default for [`ControllerConfig::hello_timeout`].
pub const DEFAULT_HELLO_TIMEOUT: Duration = Duration::from_secs(20);

/// How often a controller repeats its [`Hello`] until the plant answers (a
/// hello sent before the plant's subscriber exists is lost).
const HELLO_INTERVAL: Duration = Duration::from_millis(5);

/// Realtime: the longest the controller waits for the sample after a plant's
/// handshake sample, s (the plant starts its clock then; start-up stalls of a
/// fresh process are not a dead plant).
const STARTUP_GRACE_S: f64 = 0.5;

/// Realtime busy polling: the fraction of a period before the next expected
/// sample at which the controller stops sleeping and starts to spin (covers
/// the plant's wake-up jitter, which is far below a quarter period).
const POLL_LEAD: f64 = 0.25;

/// The counters of a controller run (also its `summary` event).
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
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
    /// Dead iceoryx2 nodes cleaned at start.
    pub stale_nodes_cleaned: u64,
    /// No gap and no duplicate over the whole run.
    pub contiguous: bool,
}

/// What stops a controller run.
#[derive(Debug, thiserror::Error)]
pub enum ControllerError {
    /// The transport failed (or the peer is incompatible).
    #[error(transparent)]
    Transport(#[from] TransportError),
    /// No plant answered the hello in time.
    #[error("no plant answered within {0:?}")]
    NoPlant(Duration),
    /// The plant went silent.
    #[error(
        "plant lost: no measurement for {silent_periods:.2} periods ({silent_s:.3} s) after k = {last_k}"
    )]
    PlantLost {
        /// The last sample received.
        last_k: u64,
        /// Silence at detection, in periods.
        silent_periods: f64,
        /// Silence at detection, s.
        silent_s: f64,
    },
}

impl ControllerError {
    /// The process exit status: 4 incompatible peer, 3 peer lost, 1 otherwise.
    pub fn exit_code(&self) -> u8 {
        match self {
            ControllerError::Transport(
                TransportError::IncompatibleVersion { .. }
                | TransportError::IncompatibleTypes { .. }
                | TransportError::Iceoryx2VersionMismatch { .. }
                | TransportError::PeriodMismatch { .. },
            ) => EXIT_INCOMPATIBLE,
            ControllerError::NoPlant(_) | ControllerError::PlantLost { .. } => EXIT_PEER_LOST,
            _ => 1,
        }
    }
}

/// Exit status of a process whose peer was lost (or never came).
pub const EXIT_PEER_LOST: u8 = 3;

/// Exit status of a process whose peer is incompatible.
pub const EXIT_INCOMPATIBLE: u8 = 4;

/// A session number unique to this process instance, never 0.
fn fresh_session() -> u64 {
    (u64::from(std::process::id()) << 32) ^ Monotonic::now().0 | 1
}

/// What arrived for the controller.
enum Inbox {
    /// A measurement of its session.
    Mine(Measurement),
    /// The plant dropped this controller (declared it lost) and serves nobody.
    Dropped,
}

fn inbox(ports: &ControllerPorts, session: u64) -> Result<Option<Inbox>, TransportError> {
    while let Some(m) = transport::take(&ports.measurements)? {
        if m.session == session {
            return Ok(Some(Inbox::Mine(m)));
        }
        if m.session == 0 && m.status & plant_status::CONTROLLER_LOST != 0 {
            return Ok(Some(Inbox::Dropped));
        }
    }
    Ok(None)
}

/// Announce this controller until the plant's first measurement for it arrives.
fn handshake(
    ports: &ControllerPorts,
    waiter: &Waiter,
    session: u64,
    ts: f64,
    cfg: &ControllerConfig,
) -> Result<Measurement, ControllerError> {
    let hello = Hello {
        version: PROTOCOL_VERSION,
        flags: if cfg.wake == WakeMode::Event {
            hello_flags::EVENT_WAKE
        } else {
            0
        },
        session,
        pid: std::process::id(),
        reserved: 0,
        ts,
    };
    let give_up = Monotonic::now().after(cfg.hello_timeout);
    loop {
        transport::publish(&ports.hellos, hello)?;
        let until = Monotonic::now().after(HELLO_INTERVAL).min(give_up);
        let got = waiter.wait_for(Some(until), || {
            Ok(inbox(ports, session)?.and_then(|i| match i {
                Inbox::Mine(m) => Some(m),
                Inbox::Dropped => None,
            }))
        })?;
        if let Some(m) = got {
            hinf_wire::check_version("plant", m.version)?;
            if m.status & plant_status::REJECTED != 0 {
                // The plant named the reason on its side; ours is the period or the version.
                return Err(TransportError::PeriodMismatch {
                    peer: "plant",
                    theirs: m.ts,
                    ours: ts,
                }
                .into());
            }
            if !hinf_wire::same_period(m.ts, ts) {
                return Err(TransportError::PeriodMismatch {
                    peer: "plant",
                    theirs: m.ts,
                    ours: ts,
                }
                .into());
            }
            return Ok(m);
        }
        if give_up.has_passed() {
            return Err(ControllerError::NoPlant(cfg.hello_timeout));
        }
    }
}

/// Run the controller until the plant ends the run (or is lost and `cfg` says exit).
pub fn run(
    cfg: &ControllerConfig,
    law: &mut dyn Law,
) -> Result<ControllerSummary, ControllerError> {
    let ts = law.ts();
    let mut summary = ControllerSummary {
        stale_nodes_cleaned: transport::clean_start()?,
        ..ControllerSummary::default()
    };
    let ports = ControllerPorts::open(&cfg.run)?;
    let waiter = Waiter::new(cfg.wake, &ports.y_ready);
    emit(
        "ready",
        json!({ "run": cfg.run.as_str(), "pid": std::process::id(), "wake": cfg.wake.name(), "ts": ts }),
    );
    let mut seq = SeqCounter::default();
    let mut anomalies = AnomalyLog::default();
    let wake_bit = if cfg.wake == WakeMode::Event {
        controller_status::EVENT_WAKE
    } else {
        0
    };

    'plants: loop {
        let session = fresh_session();
        let mut m = handshake(&ports, &waiter, session, ts, cfg)?;
        let resume = m.status & plant_status::RESUME != 0;
        let preset = resume && law.preset(m.r, m.y, m.u_applied);
        if resume && !preset {
            eprintln!(
                "controller-node: could not preset the law to u = {}; starting from rest",
                m.u_applied
            );
        }
        summary.joins += 1;
        seq.restart();
        emit(
            "joined",
            json!({ "k": m.seq, "session": session, "resume": resume, "preset": preset, "u_hold": m.u_applied }),
        );
        let mut first = true;
        let mut answered_here: u64 = 0;
        loop {
            let arrived = Monotonic::now();
            if m.status & plant_status::FINAL != 0 {
                summary.lost += seq.lost;
                summary.duplicated += seq.duplicated;
                summary.contiguous = summary.lost == 0 && summary.duplicated == 0;
                return Ok(summary);
            }
            let verdict = seq.accept(m.seq);
            match verdict {
                SeqVerdict::Gap(n) => {
                    anomalies.report("gap", m.seq, json!({ "missing": n, "side": "controller" }))
                }
                SeqVerdict::Duplicate => {
                    anomalies.report("duplicate", m.seq, json!({ "side": "controller" }))
                }
                SeqVerdict::InOrder => {}
            }
            if verdict != SeqVerdict::Duplicate {
                let u = law.step(m.r, m.y);
                let mut status = wake_bit;
                if law.saturated() {
                    status |= controller_status::SATURATED;
                    summary.saturated += 1;
                }
                if matches!(verdict, SeqVerdict::Gap(_)) {
                    status |= controller_status::GAP;
                }
                if first && resume {
                    status |= controller_status::JOINED;
                }
                first = false;
                let a = Actuation {
                    version: PROTOCOL_VERSION,
                    status,
                    seq: m.seq,
                    session,
                    u,
                };
                transport::publish(&ports.actuations, a)?;
                transport::notify(&ports.u_ready, m.status & plant_status::EVENT_WAKE != 0)?;
                summary.samples += 1;
                answered_here += 1;
            }
            let until = if m.status & plant_status::LOCKSTEP != 0 {
                Monotonic::now().after(cfg.lockstep_timeout)
            } else {
                if cfg.wake == WakeMode::Poll {
                    // The plant paces on absolute deadlines, so y[k+1] comes no
                    // earlier than about ts after y[k]: sleep through most of the
                    // period and spin only near its end (a spinner that never
                    // sleeps starves the plant on a loaded machine).
                    arrived.after_secs((1.0 - POLL_LEAD) * ts).sleep_until();
                }
                // After the handshake sample the plant starts its clock; its
                // first periods may see start-up stalls: a grace period.
                let timeout = cfg.plant_timeout_periods * ts;
                let timeout = if answered_here <= 1 {
                    timeout.max(STARTUP_GRACE_S)
                } else {
                    timeout
                };
                arrived.after_secs(timeout)
            };
            match waiter.wait_for(Some(until), || inbox(&ports, session))? {
                Some(Inbox::Mine(next)) => m = next,
                Some(Inbox::Dropped) => {
                    emit("dropped", json!({ "last_k": seq.last }));
                    eprintln!(
                        "controller-node: the plant declared this controller lost; announcing again"
                    );
                    summary.lost += seq.lost;
                    summary.duplicated += seq.duplicated;
                    seq = SeqCounter::default();
                    continue 'plants;
                }
                None => {
                    let silent = Monotonic::now().since(arrived).as_secs_f64();
                    let last_k = m.seq;
                    let silent_periods = silent / ts;
                    summary.plant_losses += 1;
                    emit(
                        "plant_lost",
                        json!({ "last_k": last_k, "silent_periods": silent_periods, "silent_s": silent }),
                    );
                    summary.lost += seq.lost;
                    summary.duplicated += seq.duplicated;
                    seq = SeqCounter::default();
                    match cfg.on_plant_lost {
                        OnPlantLost::Exit => {
                            return Err(ControllerError::PlantLost {
                                last_k,
                                silent_periods,
                                silent_s: silent,
                            });
                        }
                        OnPlantLost::Wait => {
                            eprintln!(
                                "controller-node: plant lost after k = {last_k} ({silent_periods:.2} periods of silence); waiting for a new plant"
                            );
                            law.reset();
                            waiter.drain()?;
                            continue 'plants;
                        }
                    }
                }
            }
        }
    }
}
