//! How a run is paced and how a process waits for its peer. Both spell the
//! same on the command line, in event lines and in `run.json`.

use serde::{Deserialize, Serialize};

/// How the plant paces the loop.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Mode {
    /// Simulated time: the next sample goes out as soon as u\[k\] is back
    /// (deterministic: equal bit for bit to the in-process simulation).
    Lockstep,
    /// Wall-clock time: one sample per ts on absolute deadlines.
    Realtime,
}

named_values!(Mode, "the mode", Mode::Lockstep => "lockstep", Mode::Realtime => "realtime");

/// How a process waits for its peer's next sample.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Wait {
    /// Busy polling: lowest latency, needs a core of its own.
    Poll,
    /// Blocking on an iceoryx2 event the peer sends after each sample.
    Event,
}

named_values!(Wait, "the wait mode", Wait::Poll => "poll", Wait::Event => "event");

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_parse_back_and_match_serde() {
        for m in [Mode::Lockstep, Mode::Realtime] {
            assert_eq!(m.as_str().parse::<Mode>(), Ok(m));
            assert_eq!(serde_json::to_value(m).unwrap(), m.as_str());
        }
        for w in [Wait::Poll, Wait::Event] {
            assert_eq!(w.as_str().parse::<Wait>(), Ok(w));
            assert_eq!(serde_json::to_value(w).unwrap(), w.as_str());
        }
        let e = "fast".parse::<Mode>().unwrap_err();
        assert!(e.contains("lockstep") && e.contains("fast"), "{e}");
    }
}
