//! The one syntax of every deadline flag of `hinf run`, `plant-sim` and
//! `controller-node`: a time (`250ms`, `2s`, `1.5s`, `800us`) or a number of
//! sample periods (`3periods`, `1.5periods`).
//!
//! A time suits a machine's stalls, which do not scale with the period; a
//! count of periods suits jitter, which does. Each flag's default is the one
//! that fits what it guards (see `hinf_loop::args`).

use std::str::FromStr;
use std::time::Duration;

/// Nanoseconds in a second.
const NANOS_PER_SEC: f64 = 1e9;

/// Longest deadline, s: a day. Longer is a typo, and it keeps every
/// conversion to [`Duration`] finite.
pub const MAX_DEADLINE_S: f64 = 86_400.0;

/// Below this, a whole period count is exact as an integer (2^53).
const WHOLE_PRINT_LIMIT: f64 = 9_007_199_254_740_992.0;

/// A deadline: a time or a number of sample periods.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Deadline {
    /// A fixed time.
    Time(Duration),
    /// This many sample periods (a positive, finite number).
    Periods(f64),
}

/// A deadline that is not a positive number with a unit.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error(
    "invalid deadline {0:?}: write a positive time (250ms, 2s, 800us) or a number of sample periods (3periods), at most {MAX_DEADLINE_S} s"
)]
pub struct InvalidDeadline(pub String);

/// The units, longest suffix first (so `ms` is not read as `s`).
const UNITS: [(&str, Option<f64>); 7] = [
    ("periods", None),
    ("period", None),
    ("ns", Some(1e-9)),
    ("us", Some(1e-6)),
    ("µs", Some(1e-6)),
    ("ms", Some(1e-3)),
    ("s", Some(1.0)),
];

impl Deadline {
    /// The deadline in seconds at sample period `ts` s.
    pub fn seconds(&self, ts: f64) -> f64 {
        match *self {
            Deadline::Time(d) => d.as_secs_f64(),
            Deadline::Periods(n) => n * ts,
        }
    }

    /// The deadline as a duration at sample period `ts` s (saturating at
    /// [`MAX_DEADLINE_S`] for a period count times an absurd `ts`).
    pub fn at(&self, ts: f64) -> Duration {
        match *self {
            Deadline::Time(d) => d,
            Deadline::Periods(n) => Duration::from_secs_f64((n * ts).clamp(0.0, MAX_DEADLINE_S)),
        }
    }

    /// The deadline as a number of periods at sample period `ts` s.
    pub fn periods(&self, ts: f64) -> f64 {
        match *self {
            Deadline::Time(d) => d.as_secs_f64() / ts,
            Deadline::Periods(n) => n,
        }
    }
}

impl FromStr for Deadline {
    type Err = InvalidDeadline;
    fn from_str(s: &str) -> Result<Deadline, InvalidDeadline> {
        let bad = || InvalidDeadline(s.to_string());
        let text = s.trim();
        let (number, scale) = UNITS
            .iter()
            .find_map(|(unit, scale)| text.strip_suffix(unit).map(|n| (n.trim(), *scale)))
            .ok_or_else(bad)?;
        let x: f64 = number.parse().map_err(|_| bad())?;
        if !(x.is_finite() && x > 0.0) {
            return Err(bad());
        }
        match scale {
            None if x <= MAX_DEADLINE_S => Ok(Deadline::Periods(x)),
            Some(unit) if x * unit <= MAX_DEADLINE_S => {
                let nanos = (x * unit * NANOS_PER_SEC).round();
                if nanos < 1.0 {
                    return Err(bad());
                }
                Ok(Deadline::Time(Duration::from_nanos(nanos as u64)))
            }
            _ => Err(bad()),
        }
    }
}

impl std::fmt::Display for Deadline {
    /// The shortest text that parses back to the same deadline.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match *self {
            // Whole counts print as they are written (`2periods`).
            Deadline::Periods(n) if n == n.trunc() && n.abs() < WHOLE_PRINT_LIMIT => {
                write!(f, "{}periods", n as i64)
            }
            Deadline::Periods(n) => write!(f, "{n:?}periods"),
            Deadline::Time(d) => {
                let ns = d.as_nanos();
                if ns % 1_000_000_000 == 0 {
                    write!(f, "{}s", ns / 1_000_000_000)
                } else if ns % 1_000_000 == 0 {
                    write!(f, "{}ms", ns / 1_000_000)
                } else if ns % 1_000 == 0 {
                    write!(f, "{}us", ns / 1_000)
                } else {
                    write!(f, "{ns}ns")
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn times_and_periods_parse_and_print_back() {
        let cases = [
            ("250ms", Deadline::Time(Duration::from_millis(250))),
            ("2s", Deadline::Time(Duration::from_secs(2))),
            ("1.5s", Deadline::Time(Duration::from_millis(1500))),
            ("800us", Deadline::Time(Duration::from_micros(800))),
            ("3periods", Deadline::Periods(3.0)),
            ("1.5periods", Deadline::Periods(1.5)),
            ("1period", Deadline::Periods(1.0)),
        ];
        for (text, d) in cases {
            assert_eq!(text.parse::<Deadline>(), Ok(d), "{text}");
            assert_eq!(d.to_string().parse::<Deadline>(), Ok(d), "{text}");
        }
        assert_eq!(
            Deadline::Time(Duration::from_millis(1500)).to_string(),
            "1500ms"
        );
    }

    #[test]
    fn a_deadline_resolves_at_a_period() {
        let ts = 0.001;
        assert_eq!(Deadline::Periods(2.0).at(ts), Duration::from_millis(2));
        assert_eq!(Deadline::Time(Duration::from_millis(50)).periods(ts), 50.0);
        assert_eq!(Deadline::Periods(2.0).periods(ts), 2.0);
        assert_eq!(Deadline::Periods(1e4).at(1e6), Duration::from_secs(86_400));
    }

    #[test]
    fn anything_else_is_refused_with_the_syntax_named() {
        for bad in [
            "",
            "2",
            "ms",
            "-1s",
            "0s",
            "0periods",
            "NaN s",
            "infs",
            "2 h",
            "1e9s",
            "0.1ns",
            "2 periods x",
        ] {
            let e = bad.parse::<Deadline>().unwrap_err().to_string();
            assert!(e.contains("250ms") && e.contains("periods"), "{bad:?}: {e}");
        }
    }
}
