//! The run id: part of every service and node name of a run, so that parallel
//! runs never collide.

use std::str::FromStr;

use serde::{Deserialize, Serialize};

/// Longest run id, characters: service names stay well inside iceoryx2's
/// limit with the `hinf/<run>/<service>` prefix and suffix.
pub const MAX_RUN_ID_LEN: usize = 48;

/// A run id: 1 to [`MAX_RUN_ID_LEN`] characters of `A-Z a-z 0-9 _ -`.
#[derive(Clone, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(try_from = "String", into = "String")]
pub struct RunId(String);

/// A run id outside the alphabet or the length.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("invalid run id {0:?}: use 1 to {MAX_RUN_ID_LEN} characters of A-Z, a-z, 0-9, '_' and '-'")]
pub struct InvalidRunId(pub String);

impl RunId {
    /// A run id unique on this machine: process id and wall-clock nanoseconds.
    pub fn fresh() -> RunId {
        let nanos = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_nanos());
        RunId(format!("r{}-{:x}", std::process::id(), nanos as u64))
    }

    /// The id as text.
    pub fn as_str(&self) -> &str {
        &self.0
    }

    /// The full iceoryx2 service name of one of the run's services.
    pub fn service(&self, what: &str) -> String {
        format!("hinf/{}/{what}", self.0)
    }
}

impl FromStr for RunId {
    type Err = InvalidRunId;
    fn from_str(s: &str) -> Result<RunId, InvalidRunId> {
        let ok = !s.is_empty()
            && s.len() <= MAX_RUN_ID_LEN
            && s.chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
        if ok {
            Ok(RunId(s.to_string()))
        } else {
            Err(InvalidRunId(s.to_string()))
        }
    }
}

impl TryFrom<String> for RunId {
    type Error = InvalidRunId;
    fn try_from(s: String) -> Result<RunId, InvalidRunId> {
        s.parse()
    }
}

impl From<RunId> for String {
    fn from(r: RunId) -> String {
        r.0
    }
}

impl std::fmt::Display for RunId {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_alphabet_and_length_are_enforced() {
        assert!("run-1_A".parse::<RunId>().is_ok());
        for bad in ["", "a/b", "a b", "../x", "é"] {
            assert!(bad.parse::<RunId>().is_err(), "{bad:?}");
        }
        assert!("x".repeat(MAX_RUN_ID_LEN).parse::<RunId>().is_ok());
        assert!("x".repeat(MAX_RUN_ID_LEN + 1).parse::<RunId>().is_err());
        let fresh = RunId::fresh();
        assert_eq!(fresh.as_str().parse::<RunId>(), Ok(fresh.clone()));
        // JSON refuses what the parser refuses.
        assert!(serde_json::from_str::<RunId>("\"a/b\"").is_err());
        assert_eq!(
            serde_json::from_value::<RunId>(serde_json::to_value(&fresh).unwrap()).unwrap(),
            fresh
        );
    }
}
