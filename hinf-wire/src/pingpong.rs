//! A raw iceoryx2 ping-pong with no controller: the baseline the loop's round
//! trip is compared with (`loopbench loop`, modes `raw_poll` and `raw_event`;
//! the binary `iox2-pingpong` of loopbench runs one end per process).
//!
//! Same mailbox settings as the loop ([`crate::transport`]): one
//! slot, no history, safe overflow; a 64-byte [`PingPayload`]; the same
//! spin-then-yield busy polling and the same event wait. What the loop adds
//! on top (its protocol, sequence bookkeeping, the control law) is what the
//! ratio loop / raw measures.
//!
//! Services of run `R`: `hinf/R/raw-ping`, `hinf/R/raw-pong` (pub/sub) and
//! `hinf/R/raw-ping-ready`, `hinf/R/raw-pong-ready` (events).

use std::time::Duration;

use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;

use crate::clock::Monotonic;
use crate::transport::{self, Ipc, MAX_EVENT_WAIT, SPIN_BEFORE_YIELD, TransportError};
use hinf_loop::mode::Wait;
use hinf_loop::run_id::RunId;

/// Bytes of a [`PingPayload`] (the size of one loop sample).
pub const PING_PAYLOAD_BYTES: usize = 64;

/// Filler words after the header (header: `seq` and `flags`, 16 bytes).
const FILL_WORDS: usize = (PING_PAYLOAD_BYTES - 16) / 8;

/// Marks the last ping: the echo answers it and exits.
pub const PING_FINAL: u64 = 1;

/// Marks a handshake ping (sent until the echo's subscriber exists; not timed).
pub const PING_HANDSHAKE: u64 = 2;

/// Interval at which the pinger repeats its handshake ping until answered
/// (a ping published before the echo's subscriber exists is lost).
const HANDSHAKE_INTERVAL: Duration = Duration::from_millis(5);

/// The 64-byte sample of the raw ping-pong.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, ZeroCopySend)]
#[type_name("hinf::wire::PingPayload")]
pub struct PingPayload {
    /// Round-trip index.
    pub seq: u64,
    /// [`PING_FINAL`], [`PING_HANDSHAKE`] or 0.
    pub flags: u64,
    /// Filler up to [`PING_PAYLOAD_BYTES`], echoed unchanged.
    pub fill: [u64; FILL_WORDS],
}

/// What a run of the echo or the pinger needs to know.
#[derive(Clone, Debug)]
pub struct PingConfig {
    /// The run id (service names).
    pub run: RunId,
    /// How each end waits for the other's sample.
    pub wake: Wait,
    /// Longest the whole run may wait for its peer at any one point.
    pub peer_timeout: Duration,
}

/// Why a ping-pong stopped.
#[derive(Debug, thiserror::Error)]
pub enum PingError {
    /// The transport failed.
    #[error(transparent)]
    Transport(#[from] TransportError),
    /// The peer did not answer in time.
    #[error("the ping-pong peer did not answer within {0:?}")]
    PeerLost(Duration),
}

/// One end's ports.
struct Ports {
    _node: Node<Ipc>,
    out: Publisher<Ipc, PingPayload, ()>,
    inbox: Subscriber<Ipc, PingPayload, ()>,
    notify: Notifier<Ipc>,
    wake: Listener<Ipc>,
}

fn open(run: &RunId, side: &str, out: &str, inbox: &str) -> Result<Ports, TransportError> {
    transport::set_up(side, |until| open_by(run, side, out, inbox, until))
}

fn open_by(
    run: &RunId,
    side: &str,
    out: &str,
    inbox: &str,
    until: Monotonic,
) -> Result<Ports, TransportError> {
    let node = transport::node(&format!("raw-{side}-{run}"))?;
    let out_svc = transport::pubsub::<PingPayload>(&node, &run.service(out), until)?;
    let in_svc = transport::pubsub::<PingPayload>(&node, &run.service(inbox), until)?;
    let out_ev = transport::event(&node, &run.service(&format!("{out}-ready")), until)?;
    let in_ev = transport::event(&node, &run.service(&format!("{inbox}-ready")), until)?;
    let err = |what: &str, e: &dyn std::fmt::Debug| transport::ipc_err(what, e);
    Ok(Ports {
        inbox: in_svc
            .subscriber_builder()
            .buffer_size(1)
            .create()
            .map_err(|e| err("creating the raw subscriber", &e))?,
        out: out_svc
            .publisher_builder()
            .create()
            .map_err(|e| err("creating the raw publisher", &e))?,
        notify: out_ev
            .notifier_builder()
            .create()
            .map_err(|e| err("creating the raw notifier", &e))?,
        wake: in_ev
            .listener_builder()
            .create()
            .map_err(|e| err("creating the raw listener", &e))?,
        _node: node,
    })
}

impl Ports {
    fn send(&self, p: PingPayload, events: bool) -> Result<usize, TransportError> {
        let n = transport::publish(&self.out, p)?;
        transport::notify(&self.notify, events)?;
        Ok(n)
    }

    /// The next sample, or `None` once `until` has passed.
    fn recv(&self, wake: Wait, until: Monotonic) -> Result<Option<PingPayload>, TransportError> {
        let mut spins = 0u32;
        loop {
            if let Some(p) = transport::take(&self.inbox)? {
                return Ok(Some(p));
            }
            let remaining = until.remaining();
            if remaining.is_zero() {
                return Ok(None);
            }
            match wake {
                Wait::Poll if spins < SPIN_BEFORE_YIELD => {
                    spins += 1;
                    std::hint::spin_loop();
                }
                Wait::Poll => std::thread::yield_now(),
                Wait::Event => {
                    self.wake
                        .timed_wait(|_| {}, remaining.min(MAX_EVENT_WAIT))
                        .map_err(|e| transport::ipc_err("waiting for an event", e))?;
                }
            }
        }
    }
}

/// The echoing end: answer every ping with the same payload until the final one.
/// Returns the number of pings answered.
pub fn echo(cfg: &PingConfig) -> Result<u64, PingError> {
    transport::quiet_iceoryx2_log();
    let ports = open(&cfg.run, "echo", "raw-pong", "raw-ping")?;
    let events = cfg.wake == Wait::Event;
    let mut answered = 0;
    loop {
        let until = Monotonic::now().after(cfg.peer_timeout);
        let Some(p) = ports.recv(cfg.wake, until)? else {
            return Err(PingError::PeerLost(cfg.peer_timeout));
        };
        ports.send(p, events)?;
        answered += 1;
        if p.flags & PING_FINAL != 0 {
            return Ok(answered);
        }
    }
}

/// The measuring end: after the handshake, `warmup + round_trips` round
/// trips; `record(ns)` gets the duration of each of the last `round_trips`
/// (from before the publish to after the echo was taken). Ends with a final
/// ping that stops the echo.
pub fn ping(
    cfg: &PingConfig,
    warmup: u64,
    round_trips: u64,
    mut record: impl FnMut(u64),
) -> Result<(), PingError> {
    transport::quiet_iceoryx2_log();
    let ports = open(&cfg.run, "ping", "raw-ping", "raw-pong")?;
    let events = cfg.wake == Wait::Event;
    // Handshake: repeat until the echo exists and answered.
    let give_up = Monotonic::now().after(cfg.peer_timeout);
    let hello = PingPayload {
        flags: PING_HANDSHAKE,
        ..Default::default()
    };
    loop {
        ports.send(hello, events)?;
        let until = Monotonic::now().after(HANDSHAKE_INTERVAL).min(give_up);
        if ports.recv(cfg.wake, until)?.is_some() {
            break;
        }
        if give_up.has_passed() {
            return Err(PingError::PeerLost(cfg.peer_timeout));
        }
    }
    // A late echo of a repeated handshake ping could still arrive: drop it.
    while transport::take(&ports.inbox)?.is_some() {}
    let total = warmup + round_trips;
    for i in 0..=total {
        let p = PingPayload {
            seq: i,
            flags: if i == total { PING_FINAL } else { 0 },
            fill: [i; FILL_WORDS],
        };
        let t0 = Monotonic::now();
        ports.send(p, events)?;
        loop {
            let until = Monotonic::now().after(cfg.peer_timeout);
            match ports.recv(cfg.wake, until)? {
                Some(back) if back.seq == i && back.flags & PING_HANDSHAKE == 0 => break,
                Some(_) => continue,
                None => return Err(PingError::PeerLost(cfg.peer_timeout)),
            }
        }
        let dt = Monotonic::now().since(t0);
        if i >= warmup && i < total {
            record(dt.as_nanos() as u64);
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_payload_is_one_loop_sample_long() {
        assert_eq!(std::mem::size_of::<PingPayload>(), PING_PAYLOAD_BYTES);
    }

    #[test]
    fn ping_and_echo_exchange_every_round_trip() {
        for wake in [Wait::Poll, Wait::Event] {
            let cfg = PingConfig {
                run: RunId::fresh(),
                wake,
                peer_timeout: Duration::from_secs(10),
            };
            let echo_cfg = cfg.clone();
            let echoer = std::thread::spawn(move || echo(&echo_cfg));
            let mut recorded = 0u64;
            ping(&cfg, 10, 200, |_| recorded += 1).unwrap();
            assert_eq!(recorded, 200, "{wake:?}");
            // At least one handshake ping, then 210 round trips and the final one.
            const AT_LEAST: u64 = 1 + 210 + 1;
            let answered = echoer.join().unwrap().unwrap();
            assert!(answered >= AT_LEAST, "{wake:?}: {answered}");
        }
    }
}
