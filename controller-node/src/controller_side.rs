//! The controller's side of the per-period exchange: announce itself, bind
//! to the first plant instance that answers, answer every measurement,
//! refuse a second plant, tell a stalled plant from a dead one.

use std::path::PathBuf;
use std::time::Duration;

use hinf_loop::args::{
    DEFAULT_LOCKSTEP_TIMEOUT, DEFAULT_PLANT_TIMEOUT_REALTIME, OnPlantLost, REALTIME_STARTUP_GRACE_S,
};
use hinf_loop::deadline::Deadline;
use hinf_loop::event::{AnomalyLog, Event, Side, emit};
use hinf_loop::exit::Exit;
use hinf_loop::mode::Wait;
use hinf_loop::records::{Record, RecordWriter};
use hinf_loop::run_id::RunId;
use hinf_loop::summary::ControllerSummary;
use hinf_wire::clock::Monotonic;
use hinf_wire::transport::{self, ControllerPorts, SeqCounter, SeqVerdict, TransportError, Waiter};
use hinf_wire::{
    Actuation, HELLO_INTERVAL, Hello, Measurement, PROTOCOL_VERSION, Refusal, controller_status,
    hello_flags, plant_status,
};

use crate::law::Law;

/// Everything that configures the controller's exchange.
#[derive(Clone, Debug)]
pub struct ControllerConfig {
    /// The run id (service names).
    pub run: RunId,
    /// How to wait for y\[k\].
    pub wake: Wait,
    /// What to do when the plant goes silent.
    pub on_plant_lost: OnPlantLost,
    /// Silence after which a plant whose process is gone is lost (none: 1.5
    /// periods in realtime, 2 s in lockstep).
    pub plant_timeout: Option<Deadline>,
    /// How long a silent plant whose process is alive is waited out.
    pub stall_limit: Deadline,
    /// How long to look for a plant before giving up.
    pub hello_timeout: Deadline,
    /// The plant identity the law was designed for (sent in the hello).
    pub plant_identity: u64,
    /// Where to write the controller's records (k, t, r, y as measured, u
    /// as answered, the measurement's status); none: not written.
    pub records: Option<PathBuf>,
}

/// Realtime busy polling: the fraction of a period before the next expected
/// sample at which the controller stops sleeping and starts to spin (covers
/// the plant's wake-up jitter, which is far below a quarter period).
const POLL_LEAD: f64 = 0.25;

/// Second plants remembered as refused (their repeated samples are refused
/// again without a new report); the oldest are forgotten past this many.
const MAX_REMEMBERED_REFUSALS: usize = 64;

/// What stops a controller run.
#[derive(Debug, thiserror::Error)]
pub enum ControllerError {
    /// The transport failed (or the peer is incompatible, or refused us).
    #[error(transparent)]
    Transport(#[from] TransportError),
    /// No (compatible) plant answered the hello in time.
    #[error("no plant answered within {waited:?}{}", refused.as_ref().map_or(String::new(), |r| format!("; refused: {r}")))]
    NoPlant {
        /// How long the controller looked.
        waited: Duration,
        /// The last plant it refused meanwhile, and why.
        refused: Option<String>,
    },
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
    /// Writing the records failed.
    #[error("writing the records: {0}")]
    Records(#[from] std::io::Error),
}

impl ControllerError {
    /// The process exit status: incompatible peer, run taken, peer lost, or failed.
    pub fn exit(&self) -> Exit {
        match self {
            ControllerError::Transport(e) => e.exit(),
            // Only incompatible plants came: that is the reason, not their absence.
            ControllerError::NoPlant {
                refused: Some(_), ..
            } => Exit::Incompatible,
            ControllerError::NoPlant { .. } | ControllerError::PlantLost { .. } => Exit::PeerLost,
            ControllerError::Records(_) => Exit::Failed,
        }
    }
}

/// The plant instance this controller is bound to.
#[derive(Clone, Copy, Debug)]
struct Bound {
    plant: u64,
    pid: u32,
}

/// What arrived for the controller.
enum Inbox {
    /// A measurement of its session from its plant.
    Mine(Measurement),
    /// Its plant dropped this controller (declared it lost) and serves nobody.
    Dropped,
}

/// Second plants refused so far.
#[derive(Default)]
struct Refusals(Vec<u64>);

impl Refusals {
    /// Refuse the plant instance of `m` (it answered our hello, but we are
    /// bound to another one): an actuation with no u, addressed to it.
    fn refuse(
        &mut self,
        ports: &ControllerPorts,
        m: &Measurement,
        session: u64,
        reason: Refusal,
        why: &str,
        summary: &mut ControllerSummary,
    ) -> Result<(), TransportError> {
        let refusal = Actuation {
            version: PROTOCOL_VERSION,
            status: controller_status::REFUSED,
            reason: reason.code(),
            reserved: 0,
            seq: m.seq,
            session,
            plant: m.plant,
            u: 0.0,
        };
        transport::publish(&ports.actuations, refusal)?;
        transport::notify(&ports.u_ready, m.status & plant_status::EVENT_WAKE != 0)?;
        if !self.0.contains(&m.plant) {
            if self.0.len() == MAX_REMEMBERED_REFUSALS {
                self.0.remove(0);
            }
            self.0.push(m.plant);
            summary.refused += 1;
            emit(&Event::Refused {
                plant: m.plant,
                pid: m.pid,
                reason: reason.name().into(),
            });
            eprintln!(
                "controller-node: refused a plant (pid {}, {}): {why}; this run goes on",
                m.pid,
                reason.name()
            );
        }
        Ok(())
    }
}

fn inbox(
    ports: &ControllerPorts,
    session: u64,
    bound: Bound,
    refusals: &mut Refusals,
    summary: &mut ControllerSummary,
) -> Result<Option<Inbox>, TransportError> {
    while let Some(m) = transport::take(&ports.measurements)? {
        if m.session == session {
            if m.plant == bound.plant {
                return Ok(Some(Inbox::Mine(m)));
            }
            if m.status & (plant_status::REJECTED | plant_status::FINAL) == 0 {
                let why = "a second plant answered; this controller is bound to another one";
                refusals.refuse(ports, &m, session, Refusal::RunTaken, why, summary)?;
            }
            continue;
        }
        if m.session == 0 && m.plant == bound.plant && m.status & plant_status::CONTROLLER_LOST != 0
        {
            return Ok(Some(Inbox::Dropped));
        }
    }
    Ok(None)
}

/// The error a plant's refusal stands for, as the refused side reports it.
fn refused_by_plant(m: &Measurement, ts: f64, cfg: &ControllerConfig) -> TransportError {
    match Refusal::from_code(m.reason) {
        Refusal::Version => TransportError::IncompatibleVersion {
            peer: "plant",
            theirs: m.version,
            ours: PROTOCOL_VERSION,
        },
        Refusal::Period => TransportError::PeriodMismatch {
            peer: "plant",
            theirs: m.ts,
            ours: ts,
        },
        Refusal::Identity => TransportError::RefusedIdentity {
            ours: cfg.plant_identity,
        },
        Refusal::RunTaken => TransportError::RunTaken {
            run: cfg.run.to_string(),
            detail: format!(
                "its plant (plant-sim pid {}) serves another controller",
                m.pid
            ),
        },
        Refusal::Other(code) => TransportError::Refused {
            peer: "plant",
            code,
        },
    }
}

/// Announce this controller until a compatible plant's first measurement
/// for it arrives; the plant instance that sent it is the one this session
/// binds to. A plant of another version or period is refused (it is told
/// why, and this controller goes on announcing itself); a plant's refusal
/// of this controller ends it.
fn handshake(
    ports: &ControllerPorts,
    waiter: &Waiter,
    session: u64,
    ts: f64,
    cfg: &ControllerConfig,
    refusals: &mut Refusals,
    summary: &mut ControllerSummary,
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
        plant_identity: cfg.plant_identity,
    };
    let hello_timeout = cfg.hello_timeout.at(ts);
    let give_up = Monotonic::now().after(hello_timeout);
    let mut refused = None;
    loop {
        transport::publish(&ports.hellos, hello)?;
        let until = Monotonic::now().after(HELLO_INTERVAL).min(give_up);
        let got = waiter.wait_for(until, || {
            while let Some(m) = transport::take(&ports.measurements)? {
                if m.session == session {
                    return Ok(Some(m));
                }
            }
            Ok(None)
        })?;
        if let Some(m) = got {
            if m.status & plant_status::REJECTED != 0 {
                return Err(refused_by_plant(&m, ts, cfg).into());
            }
            let incompatible = if let Err(e) = hinf_wire::check_version("plant", m.version) {
                Some((Refusal::Version, e))
            } else if !hinf_wire::same_period(m.ts, ts) {
                let e = TransportError::PeriodMismatch {
                    peer: "plant",
                    theirs: m.ts,
                    ours: ts,
                };
                Some((Refusal::Period, e))
            } else {
                None
            };
            match incompatible {
                None => return Ok(m),
                Some((reason, e)) => {
                    let why = e.to_string();
                    refusals.refuse(ports, &m, session, reason, &why, summary)?;
                    refused = Some(why);
                }
            }
        }
        if give_up.has_passed() {
            return Err(ControllerError::NoPlant {
                waited: hello_timeout,
                refused,
            });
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
    // A second controller on a run id is refused before it opens anything
    // (two starting at one instant both pass here; the plant then binds to
    // one and refuses the other).
    if let Some(pid) =
        transport::live_nodes_named(&transport::controller_node_name(&cfg.run))?.first()
    {
        return Err(TransportError::RunTaken {
            run: cfg.run.to_string(),
            detail: format!("controller-node pid {pid} serves it"),
        }
        .into());
    }
    let plant_name = transport::plant_node_name(&cfg.run);
    let ports = ControllerPorts::open(&cfg.run)?;
    let waiter = Waiter::new(cfg.wake, &ports.y_ready);
    emit(&Event::Ready {
        run: cfg.run.to_string(),
        pid: std::process::id(),
        mode: None,
        wake: cfg.wake,
        ts,
        steps: None,
        iox2_config: Some(
            hinf_wire::domain::domain()
                .map_err(TransportError::from)?
                .config_file()
                .display()
                .to_string(),
        ),
    });
    let mut records = cfg
        .records
        .as_deref()
        .map(RecordWriter::create)
        .transpose()?;
    let mut seq = SeqCounter::default();
    let mut anomalies = AnomalyLog::new(Side::Controller);
    let mut refusals = Refusals::default();
    let stall_limit = cfg.stall_limit.at(ts);
    let wake_bit = if cfg.wake == Wait::Event {
        controller_status::EVENT_WAKE
    } else {
        0
    };

    'plants: loop {
        let session = hinf_wire::fresh_nonce();
        let mut m = handshake(
            &ports,
            &waiter,
            session,
            ts,
            cfg,
            &mut refusals,
            &mut summary,
        )?;
        let bound = Bound {
            plant: m.plant,
            pid: m.pid,
        };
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
            pid: Some(bound.pid),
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
                if let Some(w) = records.take() {
                    w.finish()?;
                }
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
                    reason: 0,
                    reserved: 0,
                    seq: m.seq,
                    session,
                    plant: bound.plant,
                    u,
                };
                transport::publish(&ports.actuations, a)?;
                transport::notify(&ports.u_ready, m.status & plant_status::EVENT_WAKE != 0)?;
                if let Some(w) = records.as_mut() {
                    // The plant's SAFE_ACTUATION bit is about its previous
                    // period; a record's marks its own u, which is ours.
                    w.write(&Record {
                        k: m.seq,
                        t: m.t,
                        r: m.r,
                        y: m.y,
                        u,
                        status: m.status & !plant_status::SAFE_ACTUATION,
                    })?;
                }
                summary.samples += 1;
                answered_here += 1;
            }
            let lockstep = m.status & plant_status::LOCKSTEP != 0;
            let timeout = cfg
                .plant_timeout
                .unwrap_or(if lockstep {
                    DEFAULT_LOCKSTEP_TIMEOUT
                } else {
                    DEFAULT_PLANT_TIMEOUT_REALTIME
                })
                .seconds(ts);
            let timeout = if !lockstep {
                if cfg.wake == Wait::Poll {
                    // The plant paces on absolute deadlines, so y[k+1] comes no
                    // earlier than about ts after y[k]: sleep through most of the
                    // period and spin only near its end (a spinner that never
                    // sleeps starves the plant on a loaded machine).
                    arrived.after_secs((1.0 - POLL_LEAD) * ts).sleep_until();
                }
                // After the handshake sample the plant starts its clock; its
                // first periods may see start-up stalls: a grace period.
                if answered_here <= 1 {
                    timeout.max(REALTIME_STARTUP_GRACE_S)
                } else {
                    timeout
                }
            } else {
                timeout
            };
            let mut until = arrived.after_secs(timeout);
            let mut stalled = false;
            let next = loop {
                let got = waiter.wait_for(until, || {
                    inbox(&ports, session, bound, &mut refusals, &mut summary)
                })?;
                if got.is_some() {
                    break got;
                }
                // Silence: a plant whose process is alive is stalled (a
                // machine hiccup, SIGSTOP) and is waited out up to the limit.
                let silent = Monotonic::now().since(arrived);
                if silent < stall_limit && transport::node_alive(&plant_name, bound.pid)? {
                    if !stalled {
                        stalled = true;
                        summary.peer_stalls += 1;
                        emit(&Event::PeerStalled {
                            peer: "plant".into(),
                            silent_s: silent.as_secs_f64(),
                        });
                    }
                    until = Monotonic::now().after_secs(timeout);
                    continue;
                }
                break None;
            };
            match next {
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
