//! The OS benchmarks' contract: the command lines of `loopbench loop` and
//! `loopbench periodic` (which `hinf bench loop|periodic` forward unchanged)
//! and their typed JSON reports, written by `loopbench` and read back by
//! `hinf` (to plot) and the tests — never by key.
//!
//! `loopbench loop` runs every [`LoopMode`] in [`LoopBenchArgs::rounds`]
//! rounds of [`LoopBenchArgs::samples`] round trips each, the order of the
//! modes flipped every round (A B C … then … C B A), so that the drifts of a
//! shared machine's load weigh on every mode alike. Its [`LoopReport`] gives
//! per mode the median over the rounds of each round's p50 and p99 and the
//! rounds pooled, and per [`Ratio`] the median of the per-round ratios of p50
//! with their spread.
//!
//! With `--link zenoh` the modes are the loop across hosts instead
//! ([`LoopMode::LINK`]): the local loop ([`LoopMode::LoopEvent`]), the same
//! loop through two iceoryx2 domains and two `hinf-link-tunnel`s
//! ([`LoopMode::Tunnel`], as `hinf run --link zenoh` sets it up), and a raw
//! zenoh ping-pong between two sessions on the same kind of endpoint
//! ([`LoopMode::RawZenoh`]); the ratios are the tunnel's over each.

use std::path::{Path, PathBuf};

use clap::builder::{PossibleValuesParser, TypedValueParser};
use serde::{Deserialize, Serialize};

use crate::args::{Args, exact};
use crate::latency::{LatencyDistribution, LatencySummary, Placement};
use crate::link::LinkKind;
use crate::mode::Wait;

/// The report file `loopbench loop --out DIR` writes in `DIR`.
pub const REPORT_FILE: &str = "latency.json";

/// The pooled CDF of every mode, as CSV, beside [`REPORT_FILE`].
pub const CSV_FILE: &str = "latency.csv";

/// The tail plot `hinf bench loop --out DIR` draws from the report.
pub const SVG_FILE: &str = "latency.svg";

/// Default round trips recorded per mode and round.
pub const DEFAULT_SAMPLES: usize = 20_000;

/// Default rounds (odd: the median is one of the rounds).
pub const DEFAULT_ROUNDS: usize = 7;

/// Default rate of `loopbench periodic`, Hz.
pub const DEFAULT_RATE_HZ: f64 = 1000.0;

/// Default duration of `loopbench periodic`, s.
pub const DEFAULT_SECONDS: f64 = 5.0;

/// Default SCHED_FIFO priority of `loopbench periodic` (low: above normal
/// processes, far below the kernel's own threads).
pub const DEFAULT_RT_PRIORITY: i32 = 10;

/// Lowest SCHED_FIFO priority Linux accepts.
const RT_PRIORITY_MIN: i64 = 1;

/// Highest SCHED_FIFO priority Linux accepts.
const RT_PRIORITY_MAX: i64 = 99;

/// Goal: the loop's median round trip within this factor of raw iceoryx2's (issue 6).
pub const GOAL_LOOP_OVER_RAW: f64 = 1.2;

/// Goal: busy polling at least this many times faster than UDS (issue 6).
pub const GOAL_UDS_OVER_POLL: f64 = 2.5;

/// A count of at least one.
fn at_least_one(s: &str) -> Result<usize, String> {
    match s.parse::<usize>() {
        Ok(n) if n >= 1 => Ok(n),
        Ok(_) => Err("must be at least 1".into()),
        Err(e) => Err(e.to_string()),
    }
}

/// A finite number above zero.
fn positive(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(x) if x.is_finite() && x > 0.0 => Ok(x),
        Ok(x) => Err(format!("must be a finite number > 0, not {x}")),
        Err(e) => Err(e.to_string()),
    }
}

/// `loopbench loop`'s (and `hinf bench loop`'s) command line.
#[derive(Clone, Debug, PartialEq, clap::Args)]
pub struct LoopBenchArgs {
    /// Round trips recorded per mode and round (after a warm-up).
    #[arg(long, default_value_t = DEFAULT_SAMPLES, value_parser = at_least_one)]
    pub samples: usize,
    /// Rounds; each runs every mode, in an order flipped every round.
    #[arg(long, default_value_t = DEFAULT_ROUNDS, value_parser = at_least_one)]
    pub rounds: usize,
    /// CPU placement of the two ends (busy polling needs `split`).
    #[arg(long, default_value_t = Placement::Split,
          value_parser = PossibleValuesParser::new(Placement::NAMES).try_map(|s| s.parse::<Placement>()))]
    pub placement: Placement,
    /// Print the JSON report on stdout.
    #[arg(long)]
    pub json: bool,
    /// Write `latency.json` and `latency.csv` here (`hinf bench loop` adds `latency.svg`).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Measure the loop across hosts instead: local, through two tunnels of
    /// this link, and the link's raw ping-pong (needs `hinf-link/`'s binaries).
    #[arg(long,
          value_parser = PossibleValuesParser::new(LinkKind::NAMES).try_map(|s| s.parse::<LinkKind>()))]
    pub link: Option<LinkKind>,
}

impl Default for LoopBenchArgs {
    fn default() -> Self {
        LoopBenchArgs {
            samples: DEFAULT_SAMPLES,
            rounds: DEFAULT_ROUNDS,
            placement: Placement::Split,
            json: false,
            out: None,
            link: None,
        }
    }
}

impl LoopBenchArgs {
    /// The `loopbench` subcommand.
    pub const SUBCOMMAND: &'static str = "loop";

    /// `loopbench`'s arguments, the subcommand first.
    pub fn to_args(&self) -> Vec<String> {
        let mut a = Args::default();
        a.0.push(Self::SUBCOMMAND.into());
        a.flag("--samples", self.samples);
        a.flag("--rounds", self.rounds);
        a.flag("--placement", self.placement);
        a.switch("--json", self.json);
        a.opt("--out", self.out.as_ref().map(|p| p.display()));
        a.opt("--link", self.link);
        a.0
    }

    /// Refuse a placement this machine cannot give (pinning to a missing CPU).
    pub fn check(&self) -> Result<(), String> {
        check_cpus(self.placement)
    }

    /// The modes this run measures.
    pub fn modes(&self) -> &'static [LoopMode] {
        match self.link {
            None => &LoopMode::ALL,
            Some(LinkKind::Zenoh) => &LoopMode::LINK,
        }
    }

    /// The ratios this run reports.
    pub fn ratios(&self) -> &'static [Ratio] {
        match self.link {
            None => &Ratio::ALL,
            Some(LinkKind::Zenoh) => &Ratio::LINK,
        }
    }
}

/// Why a benchmark's arguments cannot run, with the condition named.
#[derive(Debug, PartialEq, Eq, thiserror::Error)]
pub enum BenchArgsError {
    /// `bench periodic --link`: not measured there.
    #[error(
        "`bench periodic` does not take --link {0}: it measures this host's wake-up jitter and the law's compute time, which a link does not change; the link's extra delay is measured by `hinf bench loop --link {0}` (round trips) and `hinf run FILE --mode realtime --link {0}` (run.json's link.extra_delay)"
    )]
    PeriodicLink(LinkKind),
}

/// `loopbench periodic`'s (and `hinf bench periodic`'s) command line.
#[derive(Clone, Debug, PartialEq, clap::Args)]
pub struct PeriodicBenchArgs {
    /// Loop rate, Hz.
    #[arg(long, default_value_t = DEFAULT_RATE_HZ, value_parser = positive)]
    pub rate: f64,
    /// Duration, s.
    #[arg(long, default_value_t = DEFAULT_SECONDS, value_parser = positive)]
    pub seconds: f64,
    /// How the two processes wait for each other.
    #[arg(long = "wait", default_value_t = Wait::Event,
          value_parser = PossibleValuesParser::new(Wait::NAMES).try_map(|s| s.parse::<Wait>()))]
    pub wait: Wait,
    /// SCHED_FIFO priority asked for (1–99; refused without CAP_SYS_NICE, then reported).
    #[arg(long, default_value_t = DEFAULT_RT_PRIORITY,
          value_parser = clap::value_parser!(i32).range(RT_PRIORITY_MIN..=RT_PRIORITY_MAX))]
    pub rt_priority: i32,
    /// Print the JSON report on stdout.
    #[arg(long)]
    pub json: bool,
    /// Refused with a reason: see [`BenchArgsError::PeriodicLink`].
    #[arg(long,
          value_parser = PossibleValuesParser::new(LinkKind::NAMES).try_map(|s| s.parse::<LinkKind>()))]
    pub link: Option<LinkKind>,
}

impl Default for PeriodicBenchArgs {
    fn default() -> Self {
        PeriodicBenchArgs {
            rate: DEFAULT_RATE_HZ,
            seconds: DEFAULT_SECONDS,
            wait: Wait::Event,
            rt_priority: DEFAULT_RT_PRIORITY,
            json: false,
            link: None,
        }
    }
}

impl PeriodicBenchArgs {
    /// The `loopbench` subcommand.
    pub const SUBCOMMAND: &'static str = "periodic";

    /// The placement of the periodic loop: plant and controller on a core each.
    pub const PLACEMENT: Placement = Placement::Split;

    /// `loopbench`'s arguments, the subcommand first.
    pub fn to_args(&self) -> Vec<String> {
        let mut a = Args::default();
        a.0.push(Self::SUBCOMMAND.into());
        a.flag("--rate", exact(self.rate));
        a.flag("--seconds", exact(self.seconds));
        a.flag("--wait", self.wait);
        a.flag("--rt-priority", self.rt_priority);
        a.switch("--json", self.json);
        a.opt("--link", self.link);
        a.0
    }

    /// Refuse to run where the two processes cannot get a core each, and
    /// refuse a link ([`BenchArgsError::PeriodicLink`]).
    pub fn check(&self) -> Result<(), String> {
        if let Some(link) = self.link {
            return Err(BenchArgsError::PeriodicLink(link).to_string());
        }
        check_cpus(Self::PLACEMENT)
    }
}

/// Refuse a placement this machine cannot give (pinning to a missing CPU).
pub fn check_cpus(placement: Placement) -> Result<(), String> {
    let cpus = std::thread::available_parallelism().map_or(1, |n| n.get());
    let needed = [placement.cpu(0), placement.cpu(1)]
        .into_iter()
        .flatten()
        .max()
        .map_or(0, |c| c + 1);
    if needed > cpus {
        return Err(format!(
            "--placement {placement} needs {needed} CPUs, this process may use {cpus} (use --placement same or none)"
        ));
    }
    Ok(())
}

/// The modes of `loopbench loop`, every one across two processes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LoopMode {
    /// The project's loop (`plant-sim` and `controller-node`), busy polling.
    LoopPoll,
    /// The project's loop, iceoryx2 events.
    LoopEvent,
    /// Raw iceoryx2 ping-pong (`iox2-pingpong`), busy polling.
    RawPoll,
    /// Raw iceoryx2 ping-pong, events.
    RawEvent,
    /// Unix-domain datagram ping-pong.
    Uds,
    /// UDP loopback ping-pong.
    Udp,
    /// The loop (event wake-ups) through two iceoryx2 domains and two
    /// `hinf-link-tunnel`s, zenoh between them (`--link zenoh`).
    Tunnel,
    /// Raw zenoh pub/sub ping-pong between two sessions (`hinf-link-pingpong`).
    RawZenoh,
}

named_values!(LoopMode, "the loop benchmark mode",
    LoopMode::LoopPoll => "loop_poll",
    LoopMode::LoopEvent => "loop_event",
    LoopMode::RawPoll => "raw_poll",
    LoopMode::RawEvent => "raw_event",
    LoopMode::Uds => "uds",
    LoopMode::Udp => "udp",
    LoopMode::Tunnel => "tunnel",
    LoopMode::RawZenoh => "raw_zenoh",
);

impl LoopMode {
    /// Every mode, in report order (and the order of the even rounds).
    pub const ALL: [LoopMode; 6] = [
        LoopMode::LoopPoll,
        LoopMode::LoopEvent,
        LoopMode::RawPoll,
        LoopMode::RawEvent,
        LoopMode::Uds,
        LoopMode::Udp,
    ];

    /// The modes of `--link`: the local loop (events), the loop through the
    /// tunnels, raw zenoh.
    pub const LINK: [LoopMode; 3] = [LoopMode::LoopEvent, LoopMode::Tunnel, LoopMode::RawZenoh];

    /// True for the raw baselines (iceoryx2, zenoh).
    pub fn is_raw(self) -> bool {
        matches!(
            self,
            LoopMode::RawPoll | LoopMode::RawEvent | LoopMode::RawZenoh
        )
    }

    /// The order of the modes in round `round` (from 0): [`LoopMode::ALL`]
    /// in the even rounds, reversed in the odd ones.
    pub fn order(round: usize) -> [LoopMode; 6] {
        let mut order = LoopMode::ALL;
        if round % 2 == 1 {
            order.reverse();
        }
        order
    }

    /// The order of `modes` in round `round`: as given in the even rounds,
    /// reversed in the odd ones.
    pub fn order_of(modes: &[LoopMode], round: usize) -> Vec<LoopMode> {
        let mut order = modes.to_vec();
        if round % 2 == 1 {
            order.reverse();
        }
        order
    }
}

/// Whether a ratio's goal is an upper or a lower bound.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Bound {
    /// The ratio must be at most the bound.
    AtMost,
    /// The ratio must be at least the bound.
    AtLeast,
}

/// The ratios of p50 `loopbench loop` reports.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Ratio {
    /// The loop over raw iceoryx2, busy polling: what the loop adds.
    LoopPollOverRawPoll,
    /// The loop over raw iceoryx2, events.
    LoopEventOverRawEvent,
    /// UDS over the loop with busy polling.
    UdsOverLoopPoll,
    /// UDP over the loop with busy polling.
    UdpOverLoopPoll,
    /// The loop through the tunnels over raw zenoh: the tunnel's own cost.
    TunnelOverRawZenoh,
    /// The loop through the tunnels over the local loop (events).
    TunnelOverLoopEvent,
}

named_values!(Ratio, "the ratio",
    Ratio::LoopPollOverRawPoll => "loop_poll_over_raw_poll",
    Ratio::LoopEventOverRawEvent => "loop_event_over_raw_event",
    Ratio::UdsOverLoopPoll => "uds_over_loop_poll",
    Ratio::UdpOverLoopPoll => "udp_over_loop_poll",
    Ratio::TunnelOverRawZenoh => "tunnel_over_raw_zenoh",
    Ratio::TunnelOverLoopEvent => "tunnel_over_loop_event",
);

impl Ratio {
    /// Every ratio, in report order.
    pub const ALL: [Ratio; 4] = [
        Ratio::LoopPollOverRawPoll,
        Ratio::LoopEventOverRawEvent,
        Ratio::UdsOverLoopPoll,
        Ratio::UdpOverLoopPoll,
    ];

    /// The ratios of `--link`.
    pub const LINK: [Ratio; 2] = [Ratio::TunnelOverRawZenoh, Ratio::TunnelOverLoopEvent];

    /// The numerator's mode.
    pub fn numerator(self) -> LoopMode {
        match self {
            Ratio::LoopPollOverRawPoll => LoopMode::LoopPoll,
            Ratio::LoopEventOverRawEvent => LoopMode::LoopEvent,
            Ratio::UdsOverLoopPoll => LoopMode::Uds,
            Ratio::UdpOverLoopPoll => LoopMode::Udp,
            Ratio::TunnelOverRawZenoh | Ratio::TunnelOverLoopEvent => LoopMode::Tunnel,
        }
    }

    /// The denominator's mode.
    pub fn denominator(self) -> LoopMode {
        match self {
            Ratio::LoopPollOverRawPoll => LoopMode::RawPoll,
            Ratio::LoopEventOverRawEvent => LoopMode::RawEvent,
            Ratio::UdsOverLoopPoll | Ratio::UdpOverLoopPoll => LoopMode::LoopPoll,
            Ratio::TunnelOverRawZenoh => LoopMode::RawZenoh,
            Ratio::TunnelOverLoopEvent => LoopMode::LoopEvent,
        }
    }

    /// The project's goal for it, if it has one.
    pub fn goal(self) -> Option<(Bound, f64)> {
        match self {
            Ratio::LoopPollOverRawPoll | Ratio::LoopEventOverRawEvent => {
                Some((Bound::AtMost, GOAL_LOOP_OVER_RAW))
            }
            Ratio::UdsOverLoopPoll => Some((Bound::AtLeast, GOAL_UDS_OVER_POLL)),
            Ratio::UdpOverLoopPoll | Ratio::TunnelOverRawZenoh | Ratio::TunnelOverLoopEvent => None,
        }
    }
}

/// A quantity over the rounds: its median and its spread.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct OverRounds {
    /// The median over the rounds (an even count: the mean of the middle two).
    pub median: f64,
    /// The smallest round's value.
    pub min: f64,
    /// The largest round's value.
    pub max: f64,
}

impl OverRounds {
    /// The median, min and max of `values` (NaN for none).
    pub fn of(values: &[f64]) -> OverRounds {
        let mut v = values.to_vec();
        v.sort_by(f64::total_cmp);
        let n = v.len();
        let median = match n {
            0 => f64::NAN,
            _ if n % 2 == 1 => v[n / 2],
            _ => 0.5 * (v[n / 2 - 1] + v[n / 2]),
        };
        OverRounds {
            median,
            min: v.first().copied().unwrap_or(f64::NAN),
            max: v.last().copied().unwrap_or(f64::NAN),
        }
    }
}

/// One mode of `loopbench loop` over every round.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ModeReport {
    /// The mode.
    pub mode: LoopMode,
    /// Each round's p50 over the rounds, µs.
    pub p50_us: OverRounds,
    /// Each round's p99 over the rounds, µs.
    pub p99_us: OverRounds,
    /// Each round's percentiles, in round order.
    pub rounds: Vec<LatencySummary>,
    /// Every round's round trips together (the CDF: the sample-weighted
    /// mean of the rounds' CDFs; the percentiles read off it).
    pub pooled: LatencyDistribution,
}

/// A goal and whether the median ratio met it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Goal {
    /// Upper or lower bound.
    pub bound: Bound,
    /// The bound's value.
    pub value: f64,
    /// The median ratio is within the bound.
    pub met: bool,
}

impl Goal {
    /// The goal of `ratio` judged on `median`, if it has one.
    pub fn judge(ratio: Ratio, median: f64) -> Option<Goal> {
        ratio.goal().map(|(bound, value)| Goal {
            bound,
            value,
            met: match bound {
                Bound::AtMost => median <= value,
                Bound::AtLeast => median >= value,
            },
        })
    }
}

/// One ratio of p50s, round by round.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RatioReport {
    /// Which ratio.
    pub ratio: Ratio,
    /// Its numerator's mode.
    pub numerator: LoopMode,
    /// Its denominator's mode.
    pub denominator: LoopMode,
    /// The per-round ratios of p50: median, min and max.
    pub of_p50: OverRounds,
    /// The ratio of p50 in each round, in round order.
    pub per_round: Vec<f64>,
    /// The goal, judged on the median.
    pub goal: Option<Goal>,
}

/// The CPUs of the two ends.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Cpus {
    /// The measuring end (the plant, the pinger); none: unpinned.
    pub measuring_end: Option<usize>,
    /// The echoing end (the controller, the echo); none: unpinned.
    pub echoing_end: Option<usize>,
}

/// The machine's load average (1, 5 and 15 min, as `/proc/loadavg` says).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LoadAverage {
    /// Before the first round.
    pub before: Option<String>,
    /// After the last round.
    pub after: Option<String>,
}

/// What `loopbench loop` prints with `--json` and writes to [`REPORT_FILE`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LoopReport {
    /// Where the two ends ran.
    pub placement: Placement,
    /// Their CPUs.
    pub cpus: Cpus,
    /// The design whose law the loop modes run.
    pub design: String,
    /// Bytes per message of every mode.
    pub payload_bytes: usize,
    /// Rounds run.
    pub rounds: usize,
    /// Round trips recorded per mode and round.
    pub samples_per_round: usize,
    /// A caveat on the figures (busy polling without `split`).
    pub note: Option<String>,
    /// The load around the run.
    pub load_average: LoadAverage,
    /// Every mode, in [`LoopMode::ALL`] order ([`LoopMode::LINK`] with a link).
    pub modes: Vec<ModeReport>,
    /// Every ratio, in [`Ratio::ALL`] order ([`Ratio::LINK`] with a link).
    pub ratios: Vec<RatioReport>,
    /// The link measured (`--link`); none: the local modes.
    #[serde(default)]
    pub link: Option<LinkKind>,
    /// The bench design's law stepped back to back in-process (hot), mean µs
    /// per step: the part of the loop's round trip that is the law itself.
    pub law_step_mean_us: f64,
    /// Steps that mean was taken over.
    pub law_steps: usize,
}

/// Why a report could not be read.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// Reading the file failed.
    #[error("reading {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// The file is not such a report.
    #[error("{path}: not a loop benchmark report: {source}")]
    Json {
        /// The file.
        path: PathBuf,
        /// Why.
        source: serde_json::Error,
    },
}

impl LoopReport {
    /// The report of one mode.
    pub fn mode(&self, mode: LoopMode) -> Option<&ModeReport> {
        self.modes.iter().find(|m| m.mode == mode)
    }

    /// The report of one ratio.
    pub fn ratio(&self, ratio: Ratio) -> Option<&RatioReport> {
        self.ratios.iter().find(|r| r.ratio == ratio)
    }

    /// Read `DIR/`[`REPORT_FILE`].
    pub fn read(dir: &Path) -> Result<LoopReport, ReportError> {
        let path = dir.join(REPORT_FILE);
        let text = std::fs::read_to_string(&path).map_err(|source| ReportError::Io {
            path: path.clone(),
            source,
        })?;
        serde_json::from_str(&text).map_err(|source| ReportError::Json { path, source })
    }
}

/// Whether the two loop processes were granted SCHED_FIFO.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct FifoGranted {
    /// `plant-sim`.
    pub plant: bool,
    /// `controller-node`.
    pub controller: bool,
}

/// The realtime loop across processes, as `loopbench periodic` measured it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PeriodicLoop {
    /// What ran, in words.
    pub what: String,
    /// How late the plant woke after each absolute deadline.
    pub wakeup: LatencySummary,
    /// Round trip y published → u received.
    pub round_trip: LatencySummary,
    /// Periods without an actuation by the deadline.
    pub deadline_misses: u64,
    /// Periods in which the plant itself woke a whole period late.
    pub overruns: u64,
    /// Periods the plant started behind schedule (not in the wake-ups).
    pub behind_schedule: u64,
    /// Actuations applied in time.
    pub answered: u64,
    /// Measurements published.
    pub samples: u64,
    /// SCHED_FIFO, per process.
    pub sched_fifo: FifoGranted,
}

/// The law's compute time per step, in-process at the same rate.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PeriodicCompute {
    /// What ran, in words.
    pub what: String,
    /// The time of one step.
    pub step: LatencySummary,
    /// How late the in-process loop woke after each deadline.
    pub wakeup: LatencySummary,
    /// Periods whose step finished after the next deadline.
    pub deadline_misses: u64,
}

/// SCHED_FIFO over the whole benchmark.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SchedFifoOutcome {
    /// The priority asked for.
    pub priority: i32,
    /// Granted to both processes and to the in-process loop.
    pub granted: bool,
    /// The OS error of the in-process loop when it was refused.
    pub error: Option<String>,
}

/// What `loopbench periodic --json` prints.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PeriodicReport {
    /// The loop rate, Hz.
    pub rate_hz: f64,
    /// The duration asked for, s.
    pub seconds: f64,
    /// Periods run.
    pub periods: u64,
    /// The design whose law runs.
    pub design: String,
    /// The coefficient set's number format.
    pub format: String,
    /// How the two processes waited.
    pub wait: Wait,
    /// The load average before the run.
    pub load_average: Option<String>,
    /// The realtime loop across processes.
    #[serde(rename = "loop")]
    pub across_processes: PeriodicLoop,
    /// The law's compute time, in-process.
    pub compute: PeriodicCompute,
    /// SCHED_FIFO.
    pub sched_fifo: SchedFifoOutcome,
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::{Parser, Subcommand};

    #[derive(Debug, Parser)]
    struct Cli {
        #[command(subcommand)]
        which: Which,
    }

    #[derive(Debug, Subcommand)]
    enum Which {
        Loop(LoopBenchArgs),
        Periodic(PeriodicBenchArgs),
    }

    fn parse(args: Vec<String>) -> Result<Which, clap::Error> {
        Cli::try_parse_from(std::iter::once("loopbench".to_string()).chain(args)).map(|c| c.which)
    }

    #[test]
    fn the_command_lines_round_trip() {
        let all = LoopBenchArgs {
            samples: 300,
            rounds: 2,
            placement: Placement::None,
            json: true,
            out: Some("out/bench".into()),
            link: Some(LinkKind::Zenoh),
        };
        for a in [LoopBenchArgs::default(), all] {
            match parse(a.to_args()).unwrap() {
                Which::Loop(b) => assert_eq!(b, a),
                other => panic!("{other:?}"),
            }
        }
        let all = PeriodicBenchArgs {
            rate: 0.1 + 0.2,
            seconds: 0.3,
            wait: Wait::Poll,
            rt_priority: 99,
            json: true,
            link: Some(LinkKind::Zenoh),
        };
        for a in [PeriodicBenchArgs::default(), all] {
            match parse(a.to_args()).unwrap() {
                Which::Periodic(b) => assert_eq!(b, a),
                other => panic!("{other:?}"),
            }
        }
    }

    #[test]
    fn the_parsers_refuse_what_cannot_run() {
        for bad in [
            vec!["loop", "--samples", "0"],
            vec!["loop", "--rounds", "0"],
            vec!["periodic", "--rate", "0"],
            vec!["periodic", "--seconds", "NaN"],
            vec!["periodic", "--rt-priority", "100"],
        ] {
            assert!(
                parse(bad.iter().map(|s| s.to_string()).collect()).is_err(),
                "{bad:?}"
            );
        }
    }

    #[test]
    fn rounds_alternate_and_names_match_serde() {
        assert_eq!(LoopMode::order(0), LoopMode::ALL);
        let mut reversed = LoopMode::ALL;
        reversed.reverse();
        assert_eq!(LoopMode::order(1), reversed);
        assert_eq!(LoopMode::order(2), LoopMode::ALL);
        assert_eq!(LoopMode::order_of(&LoopMode::LINK, 0), LoopMode::LINK);
        assert_eq!(
            LoopMode::order_of(&LoopMode::LINK, 1),
            [LoopMode::RawZenoh, LoopMode::Tunnel, LoopMode::LoopEvent]
        );
        for m in LoopMode::ALL.into_iter().chain(LoopMode::LINK) {
            assert_eq!(serde_json::to_value(m).unwrap(), m.as_str());
            assert_eq!(m.as_str().parse::<LoopMode>(), Ok(m));
        }
        for r in Ratio::ALL.into_iter().chain(Ratio::LINK) {
            assert_eq!(serde_json::to_value(r).unwrap(), r.as_str());
            assert_eq!(
                r.as_str(),
                format!("{}_over_{}", r.numerator(), r.denominator())
            );
        }
    }

    #[test]
    fn medians_over_rounds() {
        let odd = OverRounds::of(&[3.0, 1.0, 2.0]);
        assert_eq!((odd.median, odd.min, odd.max), (2.0, 1.0, 3.0));
        let even = OverRounds::of(&[4.0, 1.0, 2.0, 3.0]);
        assert_eq!((even.median, even.min, even.max), (2.5, 1.0, 4.0));
        assert!(OverRounds::of(&[]).median.is_nan());
        let met = Goal::judge(Ratio::LoopPollOverRawPoll, 1.1).unwrap();
        assert!(met.met && met.bound == Bound::AtMost);
        assert!(!Goal::judge(Ratio::UdsOverLoopPoll, 2.0).unwrap().met);
        assert_eq!(Goal::judge(Ratio::UdpOverLoopPoll, 9.0), None);
    }

    #[test]
    fn a_link_selects_its_modes_and_periodic_refuses_it() {
        let link = LoopBenchArgs {
            link: Some(LinkKind::Zenoh),
            ..LoopBenchArgs::default()
        };
        assert_eq!(link.modes(), &LoopMode::LINK);
        assert_eq!(LoopBenchArgs::default().modes(), &LoopMode::ALL);
        // Every link ratio's modes are measured by a link run.
        for r in link.ratios() {
            assert!(link.modes().contains(&r.numerator()), "{r}");
            assert!(link.modes().contains(&r.denominator()), "{r}");
        }
        // The default link run times at least 1e4 round trips per mode.
        assert!(link.rounds * link.samples >= 10_000);
        let periodic = PeriodicBenchArgs {
            link: Some(LinkKind::Zenoh),
            ..PeriodicBenchArgs::default()
        };
        let e = periodic.check().unwrap_err();
        assert_eq!(e, BenchArgsError::PeriodicLink(LinkKind::Zenoh).to_string());
        assert!(e.contains("--link zenoh"), "{e}");
    }
}
