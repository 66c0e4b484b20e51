//! What the processes tell their parent: one JSON object per line on stdout,
//! `{"event": NAME, ...}`, flushed at once so a parent (`hinf run`, a test) can
//! synchronise on it. Human-readable messages go to stderr.

use std::io::Write;

use serde_json::{Map, Value};

/// The key holding the event's name.
pub const EVENT_KEY: &str = "event";

/// Print one event line on stdout and flush it. `fields` should be a JSON
/// object; anything else is reported under the key `value`. Write errors
/// (the parent closed the pipe) are ignored: reporting never stops the loop.
pub fn emit(event: &str, fields: Value) {
    let mut map = match fields {
        Value::Object(m) => m,
        Value::Null => Map::new(),
        other => Map::from_iter([("value".to_string(), other)]),
    };
    map.insert(EVENT_KEY.to_string(), Value::String(event.to_string()));
    let mut out = std::io::stdout().lock();
    let _ = writeln!(out, "{}", Value::Object(map));
    let _ = out.flush();
}

/// Sequence anomalies (gaps, duplicates, late samples) reported one event
/// line each, up to this many per process; later ones are only counted (the
/// counters are in the summary), so a storm cannot flood the parent.
pub const MAX_ANOMALY_EVENTS: u32 = 100;

/// Reports sequence anomalies as `anomaly` events (see [`MAX_ANOMALY_EVENTS`]).
#[derive(Debug, Default)]
pub struct AnomalyLog {
    emitted: u32,
}

impl AnomalyLog {
    /// Report one anomaly of `kind` ("gap", "duplicate", "late") at `seq`.
    pub fn report(&mut self, kind: &str, seq: u64, detail: Value) {
        if self.emitted < MAX_ANOMALY_EVENTS {
            let mut fields = match detail {
                Value::Object(m) => m,
                _ => Map::new(),
            };
            fields.insert("kind".into(), Value::from(kind));
            fields.insert("seq".into(), Value::from(seq));
            emit("anomaly", Value::Object(fields));
        } else if self.emitted == MAX_ANOMALY_EVENTS {
            emit("anomalies_suppressed", Value::from(MAX_ANOMALY_EVENTS));
        }
        self.emitted = self.emitted.saturating_add(1);
    }
}

/// Parse an event line: its name and the whole object. `None` for anything
/// that is not an event line.
pub fn parse(line: &str) -> Option<(String, Value)> {
    let v: Value = serde_json::from_str(line.trim()).ok()?;
    let name = v.get(EVENT_KEY)?.as_str()?.to_string();
    Some((name, v))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn event_lines_round_trip() {
        let line = Value::Object(Map::from_iter([
            (EVENT_KEY.to_string(), Value::from("joined")),
            ("k".to_string(), Value::from(7)),
        ]))
        .to_string();
        let (name, v) = parse(&line).expect("an event line");
        assert_eq!(name, "joined");
        assert_eq!(v["k"], 7);
        assert!(parse("plant-sim: a human message").is_none());
        assert!(parse("{\"k\": 1}").is_none());
    }
}
