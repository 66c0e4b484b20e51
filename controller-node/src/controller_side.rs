//! The controller's side of the per-period exchange: announce itself, answer
//! every measurement, notice a dead plant on its own deadline.

use std::time::Duration;

use hinf_loop::args::OnPlantLost;
use hinf_loop::event::{AnomalyLog, Event, Side, emit};
use hinf_loop::exit::Exit;
use hinf_loop::mode::Wait;
use hinf_loop::summary::ControllerSummary;
use hinf_wire::clock::Monotonic;
use hinf_wire::transport::{self, ControllerPorts, SeqCounter, SeqVerdict, TransportError, Waiter};
use hinf_wire::{
    Actuation, Hello, Measurement, PROTOCOL_VERSION, controller_status, hello_flags, plant_status,
};

use crate::law::Law;

/// Everything that configures the controller's exchange.
#[derive(Clone, Debug)]
pub struct ControllerConfig {
    /// The run id (service names).
    pub run: hinf_loop::run_id::RunId,
    /// How to wait for y\[k\].
    pub wake: Wait,
    /// What to do when the plant goes silent.
    pub on_plant_lost: OnPlantLost,
    /// Realtime: periods of silence after the last measurement that mean the plant is gone.
    pub plant_timeout_periods: f64,
    /// Lockstep: silence that means the plant is gone.
    pub lockstep_timeout: Duration,
    /// How long to look for a plant before giving up.
    pub hello_timeout: Duration,
}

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
    /// The process exit status: incompatible peer, peer lost, or failed.
    pub fn exit(&self) -> Exit {
        match self {
            ControllerError::Transport(
                TransportError::IncompatibleVersion { .. }
                | TransportError::IncompatibleTypes { .. }
                | TransportError::Iceoryx2VersionMismatch { .. }
                | TransportError::PeriodMismatch { .. },
            ) => Exit::Incompatible,
            // This user's iceoryx2 root or shared memory: the message says what to change.
            ControllerError::Transport(TransportError::Domain(_)) => Exit::Invalid,
            ControllerError::NoPlant(_) | ControllerError::PlantLost { .. } => Exit::PeerLost,
            _ => Exit::Failed,
        }
    }
}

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
        flags: if cfg.wake == Wait::Event {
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
        let got = waiter.wait_for(until, || {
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
    emit(&Event::Ready {
        run: cfg.run.to_string(),
        pid: std::process::id(),
        mode: None,
        wake: cfg.wake,
        ts,
        steps: None,
    });
    let mut seq = SeqCounter::default();
    let mut anomalies = AnomalyLog::new(Side::Controller);
    let wake_bit = if cfg.wake == Wait::Event {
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
        emit(&Event::Joined {
            k: m.seq,
            session,
            pid: None,
            resume,
            preset: Some(preset),
            u_hold: m.u_applied,
            wake: None,
        });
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
                SeqVerdict::Gap(n) => anomalies.gap(m.seq, n),
                SeqVerdict::Duplicate => anomalies.duplicate(m.seq),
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
                if cfg.wake == Wait::Poll {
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
            match waiter.wait_for(until, || inbox(&ports, session))? {
                Some(Inbox::Mine(next)) => m = next,
                Some(Inbox::Dropped) => {
                    emit(&Event::Dropped { last_k: seq.last });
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
                    emit(&Event::PlantLost {
                        last_k,
                        silent_periods,
                        silent_s: silent,
                    });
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
