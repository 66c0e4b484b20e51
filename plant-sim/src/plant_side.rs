//! The plant's side of the per-period exchange: handshake, pacing, waiting for
//! u\[k\], the safe actuation, losing and re-admitting a controller.

use std::time::Duration;

use hinf_loop::event::{AnomalyLog, Event, Side, emit};
use hinf_loop::mode::Wait;
use hinf_loop::run_id::RunId;
use hinf_wire::clock::Monotonic;
use hinf_wire::transport::{self, PlantPorts, SeqCounter, SeqVerdict, TransportError, Waiter};
use hinf_wire::{
    Actuation, Hello, Measurement, NO_IDENTITY, PROTOCOL_VERSION, Refusal, controller_status,
    hello_flags, plant_status,
};

use hinf_loop::latency::LatencyHistogram;

use hinf_loop::args::{Apply, SafeActuation};
use hinf_loop::mode::Mode;
use hinf_loop::records::{Record, RecordWriter};
use hinf_loop::summary::PlantSummary;

use crate::{LATENCY_WARMUP, LoopPlant, PlantConfig, PlantSimError};

/// How often the plant looks for a first controller's [`Hello`] while it has none
/// (a poll interval for an event that has no iceoryx2 notification, not a synchronisation).
const HELLO_POLL: Duration = Duration::from_millis(1);

/// Nanoseconds in a second.
const NANOS_PER_SEC: f64 = 1e9;

/// Sessions remembered as refused (their repeated hellos are answered again
/// without a new report); the oldest are forgotten past this many.
const MAX_REMEMBERED_REFUSALS: usize = 64;

/// The controller the plant currently serves.
#[derive(Clone, Copy, Debug)]
struct Link {
    session: u64,
    pid: u32,
    events: bool,
}

impl Link {
    fn of(h: &Hello) -> Link {
        Link {
            session: h.session,
            pid: h.pid,
            events: h.flags & hello_flags::EVENT_WAKE != 0,
        }
    }
}

/// Who this plant is on the wire.
#[derive(Clone, Copy, Debug)]
struct Me {
    /// This instance ([`Measurement::plant`]).
    nonce: u64,
    pid: u32,
    ts: f64,
    /// The plant identity of the design it simulates.
    identity: u64,
}

/// The admission rules, in one place (see `hinf_wire`'s crate docs):
/// - a hello is **admitted** when the plant has no controller (none yet, or
///   the previous one declared lost), its version and period are ours, and
///   its plant identity is ours or unknown ([`hinf_wire::NO_IDENTITY`]); a
///   newcomer admitted after a loss is a **rejoin** (the same process after a
///   stall announces itself with a new session, as a restarted one does);
/// - a hello of a new session while a controller is bound is a **second
///   controller**: refused with [`Refusal::RunTaken`];
/// - hellos of the bound session, of lost sessions and of session 0 are ignored.
///
/// A refusal is a measurement with [`plant_status::REJECTED`] and the reason,
/// addressed to the refused session; the plant's run goes on.
#[derive(Default)]
struct Admission {
    lost: Vec<u64>,
    refused: Vec<u64>,
    /// The last refusal, in words (for the report of a plant no controller joined).
    last_refusal: Option<String>,
}

/// Why a hello cannot be admitted, if it cannot.
fn screen(h: &Hello, me: &Me) -> Option<(Refusal, TransportError)> {
    if h.version != PROTOCOL_VERSION {
        Some((
            Refusal::Version,
            TransportError::IncompatibleVersion {
                peer: "controller",
                theirs: h.version,
                ours: PROTOCOL_VERSION,
            },
        ))
    } else if !hinf_wire::same_period(h.ts, me.ts) {
        Some((
            Refusal::Period,
            TransportError::PeriodMismatch {
                peer: "controller",
                theirs: h.ts,
                ours: me.ts,
            },
        ))
    } else if h.plant_identity != NO_IDENTITY
        && me.identity != NO_IDENTITY
        && h.plant_identity != me.identity
    {
        Some((
            Refusal::Identity,
            TransportError::IdentityMismatch {
                controller: h.plant_identity,
                plant: me.identity,
            },
        ))
    } else {
        None
    }
}

impl Admission {
    /// Refuse `h` (telling its controller why, in a measurement addressed to
    /// its session); reported once per session.
    fn refuse(
        &mut self,
        ports: &PlantPorts,
        me: &Me,
        h: &Hello,
        reason: Refusal,
        why: &TransportError,
        summary: &mut PlantSummary,
    ) -> Result<(), TransportError> {
        let reject = Measurement {
            version: PROTOCOL_VERSION,
            status: plant_status::REJECTED,
            reason: reason.code(),
            pid: me.pid,
            session: h.session,
            plant: me.nonce,
            ts: me.ts,
            ..Default::default()
        };
        transport::publish(&ports.measurements, reject)?;
        transport::notify(&ports.y_ready, h.flags & hello_flags::EVENT_WAKE != 0)?;
        self.last_refusal = Some(why.to_string());
        if !self.refused.contains(&h.session) {
            if self.refused.len() == MAX_REMEMBERED_REFUSALS {
                self.refused.remove(0);
            }
            self.refused.push(h.session);
            summary.refused += 1;
            emit(&Event::Rejected {
                session: h.session,
                pid: h.pid,
                reason: reason.name().into(),
                message: why.to_string(),
            });
            eprintln!(
                "plant-sim: refused controller pid {} ({}): {why}; this run goes on",
                h.pid,
                reason.name()
            );
        }
        Ok(())
    }

    /// Look at the pending hellos. Without a controller (`link` none), admit
    /// the first acceptable one and return it; refuse the unacceptable ones
    /// and, while a controller is bound, every newcomer.
    fn screen_hellos(
        &mut self,
        ports: &PlantPorts,
        me: &Me,
        link: Option<Link>,
        run: &RunId,
        summary: &mut PlantSummary,
    ) -> Result<Option<Hello>, TransportError> {
        while let Some(h) = transport::take(&ports.hellos)? {
            if h.session == 0 || self.lost.contains(&h.session) {
                continue;
            }
            if let Some(l) = link {
                if h.session != l.session {
                    let why = TransportError::RunTaken {
                        run: run.to_string(),
                        detail: format!("its plant serves controller pid {}", l.pid),
                    };
                    self.refuse(ports, me, &h, Refusal::RunTaken, &why, summary)?;
                }
                continue;
            }
            match screen(&h, me) {
                Some((reason, why)) => self.refuse(ports, me, &h, reason, &why, summary)?,
                None => {
                    if h.plant_identity == NO_IDENTITY {
                        eprintln!(
                            "plant-sim: controller pid {} sent no plant identity: its law cannot be checked against this plant",
                            h.pid
                        );
                    }
                    return Ok(Some(h));
                }
            }
        }
        Ok(None)
    }
}

/// What arrived from the controller while the plant waits for u\[k\].
enum Answer {
    /// The answer to sample k.
    U(Actuation),
    /// The controller refused this plant instance (it is bound to another one).
    Refused(Refusal),
}

/// Take the pending actuations; the answer to sample `k` of `session` if it is there.
fn answer_for(
    ports: &PlantPorts,
    me: &Me,
    k: u64,
    session: u64,
    seq: &mut SeqCounter,
    summary: &mut PlantSummary,
    anomalies: &mut AnomalyLog,
) -> Result<Option<Answer>, TransportError> {
    while let Some(a) = transport::take(&ports.actuations)? {
        if a.version != PROTOCOL_VERSION || a.session != session || a.plant != me.nonce {
            summary.foreign += 1;
            continue;
        }
        if a.status & controller_status::REFUSED != 0 {
            return Ok(Some(Answer::Refused(Refusal::from_code(a.reason))));
        }
        if a.seq > k {
            summary.foreign += 1;
            continue;
        }
        let verdict = seq.accept(a.seq);
        if let SeqVerdict::Gap(n) = verdict {
            anomalies.gap(a.seq, n);
        }
        match verdict {
            SeqVerdict::Duplicate => {
                anomalies.duplicate(a.seq);
                continue;
            }
            SeqVerdict::InOrder | SeqVerdict::Gap(_) if a.seq < k => {
                summary.late += 1;
                anomalies.late(a.seq, k);
                continue;
            }
            _ => return Ok(Some(Answer::U(a))),
        }
    }
    Ok(None)
}

/// The error that ends a plant its controller refused.
fn refused_by_controller(reason: Refusal, run: &RunId, link: &Link) -> TransportError {
    match reason {
        Refusal::RunTaken => TransportError::RunTaken {
            run: run.to_string(),
            detail: format!(
                "its controller (pid {}) is bound to another plant",
                link.pid
            ),
        },
        other => TransportError::Refused {
            peer: "controller",
            code: other.code(),
        },
    }
}

fn joined(h: &Hello, k: u64, resume: bool, u_hold: f64) {
    emit(&Event::Joined {
        k,
        session: h.session,
        pid: Some(h.pid),
        resume,
        preset: None,
        u_hold,
        wake: Some(if h.flags & hello_flags::EVENT_WAKE != 0 {
            Wait::Event
        } else {
            Wait::Poll
        }),
    });
}

/// How long a relayed plant keeps its ports after the final measurement:
/// the relay takes it within a millisecond of the notification on an idle
/// machine; this covers a loaded one.
const RELAY_DRAIN: Duration = Duration::from_millis(200);

/// Run the plant: wait for a controller, then `cfg.steps` periods.
pub fn run(cfg: &PlantConfig, plant: &mut dyn LoopPlant) -> Result<PlantSummary, PlantSimError> {
    let ts = plant.ts();
    let mut summary = PlantSummary {
        stale_nodes_cleaned: transport::clean_start()?,
        ..PlantSummary::default()
    };
    // A second plant on a run id is refused before it opens anything (two
    // starting at one instant both pass here; the controller then binds to
    // one and refuses the other).
    let name = transport::plant_node_name(&cfg.run);
    if let Some(pid) = transport::live_nodes_named(&name)?.first() {
        return Err(TransportError::RunTaken {
            run: cfg.run.to_string(),
            detail: format!("plant-sim pid {pid} serves it"),
        }
        .into());
    }
    let ports = PlantPorts::open(&cfg.run)?;
    let me = Me {
        nonce: hinf_wire::fresh_nonce(),
        pid: std::process::id(),
        ts,
        identity: cfg.identity,
    };
    let controller_name = transport::controller_node_name(&cfg.run);
    let waiter = Waiter::new(cfg.wake, &ports.u_ready);
    let mut records = cfg
        .records
        .as_deref()
        .map(RecordWriter::create)
        .transpose()?;
    emit(&Event::Ready {
        run: cfg.run.to_string(),
        pid: me.pid,
        mode: Some(cfg.mode),
        wake: cfg.wake,
        ts,
        steps: Some(cfg.steps),
        iox2_config: Some(
            hinf_wire::domain::domain()
                .map_err(TransportError::from)?
                .config_file()
                .display()
                .to_string(),
        ),
    });

    let mut admission = Admission::default();
    let give_up = Monotonic::now().after(cfg.hello_timeout);
    let first = loop {
        // A relayed y[0] published before the relay subscribes to y would be
        // lost (no history): a hello can come through a relay that has not
        // found this plant's y yet.
        let relay_ready = !transport::relayed() || ports.y_subscribers() > 0;
        if relay_ready
            && let Some(h) = admission.screen_hellos(&ports, &me, None, &cfg.run, &mut summary)?
        {
            break h;
        }
        if give_up.has_passed() {
            return Err(PlantSimError::NoController {
                waited: cfg.hello_timeout,
                refused: admission.last_refusal.clone(),
            });
        }
        std::thread::sleep(HELLO_POLL);
    };
    joined(&first, 0, false, 0.0);
    summary.joins = 1;
    let mut link = Some(Link::of(&first));

    let base_status = match cfg.mode {
        Mode::Lockstep => plant_status::LOCKSTEP,
        Mode::Realtime => 0,
    } | match cfg.wake {
        Wait::Event => plant_status::EVENT_WAKE,
        Wait::Poll => 0,
    };
    let period_ns = (ts * NANOS_PER_SEC).round() as u64;
    // Realtime: missed periods in a row that mean the controller is lost.
    let loss_periods = cfg.controller_timeout.periods(ts).ceil().max(1.0) as u32;
    let answer_timeout = cfg.controller_timeout.at(ts);
    // Realtime pacing starts after the first exchange: sample 0 is answered like
    // a lockstep sample, so connection set-up (mapping the peer's segments) is
    // not counted as a deadline miss. Then deadline(k) = t0 + k·ts, k ≥ 1,
    // with t0 the arrival of u[0].
    let mut t0 = Monotonic::now();
    let deadline = |t0: Monotonic, k: u64| Monotonic(t0.0 + k * period_ns);
    let mut seq = SeqCounter::default();
    let mut anomalies = AnomalyLog::new(Side::Plant);
    let mut u_applied = 0.0;
    let mut flags_prev = 0;
    let mut resume = false;
    let mut misses_in_row = 0u32;
    let mut last_answered: Option<u64> = None;
    let mut rtt = cfg.latency.then(LatencyHistogram::new);
    let mut wakeup = (cfg.latency && cfg.mode == Mode::Realtime).then(LatencyHistogram::new);
    let rtt_from = match cfg.mode {
        Mode::Lockstep => LATENCY_WARMUP,
        Mode::Realtime => 1,
    };

    for k in 0..cfg.steps {
        if hinf_loop::stop::requested() {
            summary.stopped_at = Some(k);
            break;
        }
        if cfg.mode == Mode::Realtime && k > 0 {
            let due = deadline(t0, k);
            let behind = due.has_passed();
            due.sleep_until();
            if behind {
                summary.behind_schedule += 1;
                // Re-phase the schedule at this sample instead of publishing
                // the missed samples back to back: a burst would overwrite
                // y[k] in the controller's one-slot mailbox before it is read.
                t0 = Monotonic(Monotonic::now().0.saturating_sub(k * period_ns));
            } else if let Some(h) = wakeup.as_mut() {
                h.record_ns(Monotonic::now().since(due).as_nanos() as u64);
            }
            if deadline(t0, k + 1).has_passed() {
                summary.overruns += 1;
            }
        }
        // Every period: refuse newcomers while bound; admit one (a rejoin)
        // after a loss. A lockstep run admits only its first controller.
        let admits = link.is_none() && cfg.mode == Mode::Realtime;
        if (link.is_some() || admits)
            && let Some(h) = admission.screen_hellos(&ports, &me, link, &cfg.run, &mut summary)?
        {
            link = Some(Link::of(&h));
            seq.restart();
            waiter.drain()?;
            resume = true;
            misses_in_row = 0;
            summary.joins += 1;
            joined(&h, k, true, u_applied);
        }
        let s = plant.sample();
        let mut status = base_status | flags_prev;
        if resume {
            status |= plant_status::RESUME;
        }
        if link.is_none() {
            status |= plant_status::CONTROLLER_LOST;
        }
        let m = Measurement {
            version: PROTOCOL_VERSION,
            status,
            reason: 0,
            pid: me.pid,
            seq: k,
            session: link.map_or(0, |l| l.session),
            plant: me.nonce,
            t: s.t,
            ts,
            y: s.y,
            r: s.r,
            u_applied,
        };
        let published = Monotonic::now();
        transport::publish(&ports.measurements, m)?;
        summary.samples += 1;

        let answer = match link {
            Some(l) => {
                transport::notify(&ports.y_ready, l.events)?;
                let paced = cfg.mode == Mode::Realtime && k > 0;
                let mut until = if paced {
                    deadline(t0, k + 1)
                } else {
                    Monotonic::now().after(answer_timeout)
                };
                let mut stalled = false;
                loop {
                    let got = waiter.wait_for(until, || {
                        answer_for(
                            &ports,
                            &me,
                            k,
                            l.session,
                            &mut seq,
                            &mut summary,
                            &mut anomalies,
                        )
                    })?;
                    match got {
                        Some(Answer::U(a)) => break Some(a),
                        Some(Answer::Refused(reason)) => {
                            return Err(refused_by_controller(reason, &cfg.run, &l).into());
                        }
                        None if paced => break None,
                        None => {
                            // Lockstep (and sample 0): a live controller is
                            // stalled, not gone; wait it out up to the limit.
                            let silent = Monotonic::now().since(published);
                            if silent < cfg.stall_limit
                                && transport::node_alive(&controller_name, l.pid)?
                            {
                                if !stalled {
                                    stalled = true;
                                    summary.peer_stalls += 1;
                                    emit(&Event::PeerStalled {
                                        peer: "controller".into(),
                                        silent_s: silent.as_secs_f64(),
                                    });
                                }
                                until = Monotonic::now().after(answer_timeout);
                                continue;
                            }
                            return Err(PlantSimError::ControllerLost { k, timeout: silent });
                        }
                    }
                }
            }
            None => None,
        };
        flags_prev = 0;
        // When u[k] arrived, after y[k] went out (apply-on-arrival).
        let mut arrived_after = None;
        let answered_u = match answer {
            Some(a) => {
                let waited = Monotonic::now().since(published);
                arrived_after = Some(waited.as_secs_f64());
                if let Some(h) = rtt.as_mut().filter(|_| k >= rtt_from) {
                    h.record_ns(waited.as_nanos() as u64);
                }
                if k == 0 {
                    t0 = Monotonic::now();
                }
                misses_in_row = 0;
                resume = false;
                last_answered = Some(k);
                Some(a.u)
            }
            None => {
                if let Some(l) = link {
                    summary.deadline_misses += 1;
                    misses_in_row += 1;
                    if misses_in_row >= loss_periods {
                        summary.controller_losses += 1;
                        admission.lost.push(l.session);
                        link = None;
                        let held = safe_value(cfg.safe, u_applied);
                        emit(&Event::ControllerLost {
                            k,
                            last_answered,
                            periods: misses_in_row,
                            session: l.session,
                            safe_u: held,
                        });
                        eprintln!(
                            "plant-sim: controller lost at k = {k} (no answer for {misses_in_row} periods); applying u = {held} until a controller joins"
                        );
                    }
                }
                None
            }
        };
        let applied = actuation(answered_u, cfg.safe, u_applied);
        let u = applied.u;
        if applied.safe {
            summary.safe_periods += 1;
            flags_prev = plant_status::SAFE_ACTUATION;
        } else {
            summary.answered += 1;
        }
        if applied.nonfinite {
            if summary.nonfinite_actuations == 0 {
                eprintln!(
                    "plant-sim: the controller answered k = {k} with u = {:?}; applying the safe actuation u = {u} (every non-finite u is counted in the summary)",
                    answered_u.unwrap_or(f64::NAN)
                );
            }
            summary.nonfinite_actuations += 1;
        }
        if let Some(w) = records.as_mut() {
            // In the records, SAFE_ACTUATION marks this period's u (in the
            // measurement it marks the previous period's).
            let mut row_status = status & !plant_status::SAFE_ACTUATION;
            if applied.safe {
                row_status |= plant_status::SAFE_ACTUATION;
            }
            w.write(&Record {
                k,
                t: s.t,
                r: s.r,
                y: s.y,
                u,
                status: row_status,
            })?;
        }
        match (cfg.apply, arrived_after) {
            // A safe actuation replaces nothing that arrived: held from the boundary.
            (Apply::Arrival, Some(after)) if !applied.safe && k > 0 => plant.apply_after(u, after),
            _ => plant.apply(u),
        }
        u_applied = u;
        if cfg.progress_every.is_some_and(|n| n > 0 && k % n == 0) {
            emit(&Event::Progress {
                k,
                u,
                y: s.y,
                linked: link.is_some(),
            });
        }
    }

    if let Some(l) = link {
        let last = Measurement {
            version: PROTOCOL_VERSION,
            status: base_status | plant_status::FINAL,
            pid: me.pid,
            seq: cfg.steps,
            session: l.session,
            plant: me.nonce,
            ts,
            ..Default::default()
        };
        transport::publish(&ports.measurements, last)?;
        transport::notify(&ports.y_ready, l.events)?;
        if transport::relayed() {
            // The relay copies the final sample out of this process's shared
            // memory when the notification wakes it; ending at once could take
            // the sample with it. Nothing acknowledges the copy, so this is a grace.
            std::thread::sleep(RELAY_DRAIN);
        }
    }
    if let Some(w) = records {
        w.finish()?;
    }
    summary.rtt = rtt.map(|h| h.distribution());
    summary.wakeup = wakeup.map(|h| h.distribution());
    summary.superseded = seq.lost;
    summary.duplicated = seq.duplicated;
    summary.contiguous = summary.answered == summary.samples
        && summary.superseded == 0
        && summary.duplicated == 0
        && summary.late == 0;
    Ok(summary)
}

/// What the plant applies over one period.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Applied {
    /// The u applied (always finite).
    pub u: f64,
    /// It is the safe actuation: no answer in time, or one that was not a finite number.
    pub safe: bool,
    /// The answer's u was NaN or infinite.
    pub nonfinite: bool,
}

/// The plant's input for a period: the answered u (`None`: no answer in
/// time) when it is finite, else the safe actuation (`u_applied`, the u of
/// the previous period, for [`SafeActuation::Hold`]; finite, since only
/// finite values are ever applied). A NaN or ±∞ never reaches the plant.
pub fn actuation(answered: Option<f64>, safe: SafeActuation, u_applied: f64) -> Applied {
    match answered {
        Some(u) if u.is_finite() => Applied {
            u,
            safe: false,
            nonfinite: false,
        },
        other => Applied {
            u: safe_value(safe, u_applied),
            safe: true,
            nonfinite: other.is_some(),
        },
    }
}

fn safe_value(safe: SafeActuation, u_applied: f64) -> f64 {
    match safe {
        SafeActuation::Hold => u_applied,
        SafeActuation::Value(v) => v,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_finite_answer_is_applied_as_it_is() {
        let a = actuation(Some(0.3), SafeActuation::Hold, 0.7);
        assert_eq!(
            a,
            Applied {
                u: 0.3,
                safe: false,
                nonfinite: false
            }
        );
    }

    #[test]
    fn no_answer_gets_the_safe_actuation() {
        let a = actuation(None, SafeActuation::Hold, 0.7);
        assert_eq!((a.u, a.safe, a.nonfinite), (0.7, true, false));
        let a = actuation(None, SafeActuation::Value(0.25), 0.7);
        assert_eq!((a.u, a.safe, a.nonfinite), (0.25, true, false));
    }

    #[test]
    fn a_nan_or_infinite_answer_gets_the_safe_actuation_and_is_flagged() {
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let a = actuation(Some(bad), SafeActuation::Hold, 0.7);
            assert_eq!((a.u, a.safe, a.nonfinite), (0.7, true, true), "{bad}");
            let a = actuation(Some(bad), SafeActuation::Value(-0.5), 0.7);
            assert_eq!((a.u, a.safe, a.nonfinite), (-0.5, true, true), "{bad}");
        }
    }
}
