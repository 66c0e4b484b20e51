//! The raw zenoh baseline of the link benchmark: two zenoh sessions with
//! the tunnels' own peer config ([`peer_config`]) on the same kind of
//! endpoint, and a pub/sub ping-pong between them with the carrier's
//! settings (reliable, default congestion control and priority). Only the
//! tunnel's own cost separates it from the loop through the two tunnels.
//!
//! The pinger sends a payload the size of a measurement, the echo answers
//! with one the size of an actuation; the first 8 bytes carry the exchange
//! number, which the answer repeats.

use std::time::{Duration, Instant};

use zenoh::Wait;
use zenoh::qos::Reliability;

use crate::peer_config::{self, Endpoints, PeerConfigError};

/// The line the echo prints on stdout once its subscriber is declared.
pub const READY_LINE: &str = "hinf-link-pingpong: ready";

/// The exchange number of the last message: the echo answers it and ends.
pub const STOP: u64 = u64::MAX;

/// Exchange numbers of the probes sent until the echo first answers (the
/// two sessions' declarations take a moment to reach each other).
const PROBE_BIT: u64 = 1 << 63;

/// How long the pinger waits for the answer to one probe before the next.
const PROBE_INTERVAL: Duration = Duration::from_millis(10);

/// Longest silence either end waits out: the other end is gone.
pub const PEER_TIMEOUT: Duration = Duration::from_secs(30);

/// Bytes of the exchange number at the start of every message.
const SEQ_BYTES: usize = 8;

/// A ping-pong that cannot run, with the condition named.
#[derive(Debug, thiserror::Error)]
pub enum PingPongError {
    /// The zenoh config.
    #[error(transparent)]
    PeerConfig(#[from] PeerConfigError),
    /// A zenoh call failed.
    #[error("{what}: {detail}")]
    Zenoh {
        /// What was being done.
        what: String,
        /// zenoh's complaint.
        detail: String,
    },
    /// A payload too small for the exchange number.
    #[error("payloads must be at least {SEQ_BYTES} bytes (the exchange number), not {bytes}")]
    PayloadTooSmall {
        /// The size asked for.
        bytes: usize,
    },
    /// The other end fell silent.
    #[error("no answer from the other end within {PEER_TIMEOUT:?} ({what})")]
    PeerSilent {
        /// What was awaited.
        what: &'static str,
    },
    /// The key is not a zenoh key expression.
    #[error("key {key:?}: {detail}")]
    Key {
        /// The key given.
        key: String,
        /// zenoh's complaint.
        detail: String,
    },
}

fn zerr(what: impl Into<String>, e: impl std::fmt::Display) -> PingPongError {
    PingPongError::Zenoh {
        what: what.into(),
        detail: e.to_string(),
    }
}

/// One end's set-up.
#[derive(Clone, Debug)]
pub struct End {
    /// Its zenoh endpoints (the echo listens, the pinger connects).
    pub endpoints: Endpoints,
    /// Refuse every endpoint but `tcp/127.0.0.1:<port>`.
    pub loopback_only: bool,
    /// The ping-pong's key: messages go on `<key>/ping` and `<key>/pong`.
    pub key: String,
    /// Bytes of each message this end sends.
    pub bytes: usize,
}

struct Ports {
    _session: zenoh::Session,
    publisher: zenoh::pubsub::Publisher<'static>,
    subscriber:
        zenoh::pubsub::Subscriber<zenoh::handlers::FifoChannelHandler<zenoh::sample::Sample>>,
}

fn open(end: &End, send: &str, receive: &str) -> Result<Ports, PingPongError> {
    if end.bytes < SEQ_BYTES {
        return Err(PingPongError::PayloadTooSmall { bytes: end.bytes });
    }
    end.endpoints.check(end.loopback_only)?;
    let key = |leaf: &str| -> Result<zenoh::key_expr::KeyExpr<'static>, PingPongError> {
        let k = format!("{}/{leaf}", end.key);
        zenoh::key_expr::KeyExpr::try_from(k.clone()).map_err(|e| PingPongError::Key {
            key: k,
            detail: e.to_string(),
        })
    };
    let config = peer_config::build(&end.endpoints, None)?;
    let session = zenoh::open(config)
        .wait()
        .map_err(|e| zerr("opening the zenoh session", e))?;
    let publisher = session
        .declare_publisher(key(send)?)
        .reliability(Reliability::Reliable)
        .wait()
        .map_err(|e| zerr("declaring the publisher", e))?;
    let subscriber = session
        .declare_subscriber(key(receive)?)
        .wait()
        .map_err(|e| zerr("declaring the subscriber", e))?;
    Ok(Ports {
        _session: session,
        publisher,
        subscriber,
    })
}

fn message(seq: u64, bytes: usize) -> Vec<u8> {
    let mut m = vec![0u8; bytes];
    m[..SEQ_BYTES].copy_from_slice(&seq.to_le_bytes());
    m
}

fn seq_of(sample: &zenoh::sample::Sample) -> Option<u64> {
    let b = sample.payload().to_bytes();
    let head: [u8; SEQ_BYTES] = b.get(..SEQ_BYTES)?.try_into().ok()?;
    Some(u64::from_le_bytes(head))
}

impl Ports {
    fn put(&self, seq: u64, bytes: usize) -> Result<(), PingPongError> {
        self.publisher
            .put(message(seq, bytes))
            .wait()
            .map_err(|e| zerr("publishing", e))
    }

    /// The next message's exchange number, none after `timeout`.
    fn next(&self, timeout: Duration) -> Result<Option<u64>, PingPongError> {
        match self.subscriber.recv_timeout(timeout) {
            Ok(Some(s)) => Ok(seq_of(&s)),
            Ok(None) => Ok(None),
            Err(e) => Err(zerr("receiving", e)),
        }
    }
}

/// The echo: answer every message with one of `end.bytes` carrying its
/// number until [`STOP`]; `ready` is called once the ports exist. Returns
/// the exchanges answered (the stop's included).
pub fn echo(end: &End, ready: impl FnOnce()) -> Result<u64, PingPongError> {
    let ports = open(end, "pong", "ping")?;
    ready();
    let mut answered = 0;
    loop {
        let Some(seq) = ports.next(PEER_TIMEOUT)? else {
            return Err(PingPongError::PeerSilent { what: "a ping" });
        };
        ports.put(seq, end.bytes)?;
        answered += 1;
        if seq == STOP {
            return Ok(answered);
        }
    }
}

/// The pinger: probe until the echo answers, then `warmup` exchanges
/// untimed and `samples` timed, each time (ns) given to `record`; then
/// [`STOP`], waiting for its answer.
pub fn ping(
    end: &End,
    warmup: u64,
    samples: u64,
    mut record: impl FnMut(u64),
) -> Result<(), PingPongError> {
    let ports = open(end, "ping", "pong")?;
    let start = Instant::now();
    let mut probe = 0;
    'probing: loop {
        ports.put(PROBE_BIT | probe, end.bytes)?;
        probe += 1;
        while let Some(seq) = ports.next(PROBE_INTERVAL)? {
            if seq & PROBE_BIT != 0 {
                break 'probing;
            }
        }
        if start.elapsed() > PEER_TIMEOUT {
            return Err(PingPongError::PeerSilent {
                what: "the first probe's answer",
            });
        }
    }
    let exchange = |seq: u64| -> Result<u64, PingPongError> {
        let t0 = Instant::now();
        ports.put(seq, end.bytes)?;
        loop {
            // Late answers to probes are skipped.
            match ports.next(PEER_TIMEOUT)? {
                Some(s) if s == seq => return Ok(t0.elapsed().as_nanos() as u64),
                Some(_) => continue,
                None => return Err(PingPongError::PeerSilent { what: "an answer" }),
            }
        }
    };
    for i in 0..warmup + samples {
        // Numbers from 0 up: never a probe's nor the stop's.
        let ns = exchange(i)?;
        if i >= warmup {
            record(ns);
        }
    }
    exchange(STOP)?;
    Ok(())
}
