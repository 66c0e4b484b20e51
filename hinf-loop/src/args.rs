//! The command lines of the two loop processes, defined once: each process
//! parses its own with clap, and every launcher (`hinf run`, the benchmarks,
//! the tests) builds it as a value and turns it into arguments with
//! `to_args`, so a flag cannot be spelled differently in two places.

use std::path::PathBuf;
use std::time::Duration;

use clap::Parser;
use clap::builder::{PossibleValuesParser, TypedValueParser};

use crate::deadline::Deadline;
use crate::exit::Exit;
use crate::mode::{Mode, Wait};
use crate::run_id::RunId;

/// Realtime: silence after which the plant declares its controller lost
/// (two periods: one late answer is jitter, two in a row is a loss). The
/// plant applies the safe actuation meanwhile and admits a rejoin.
pub const DEFAULT_CONTROLLER_TIMEOUT_REALTIME: Deadline = Deadline::Periods(2.0);

/// Realtime: silence after which the controller asks whether the plant's
/// process is still alive (one and a half periods: the next sample is half a
/// period late). A dead plant is then lost; a live one is stalled.
pub const DEFAULT_PLANT_TIMEOUT_REALTIME: Deadline = Deadline::Periods(1.5);

/// Lockstep: how long either side waits for the other's next message before
/// it checks whether the peer's process is alive (an answer takes
/// microseconds; seconds mean the peer is gone or stalled).
pub const DEFAULT_LOCKSTEP_TIMEOUT: Deadline = Deadline::Time(Duration::from_secs(2));

/// Realtime: the least the controller waits for the sample after a
/// plant's handshake sample, s, whatever its plant timeout (the plant starts
/// its clock then; start-up stalls of a fresh process are not a dead plant).
pub const REALTIME_STARTUP_GRACE_S: f64 = 0.5;

/// How long a side waits out a silent peer whose process is alive (stopped,
/// swapped out, debugged) before it declares it lost all the same.
pub const DEFAULT_STALL_LIMIT: Deadline = Deadline::Time(Duration::from_secs(10));

/// How long either side waits for its first peer.
pub const DEFAULT_HELLO_TIMEOUT: Deadline = Deadline::Time(Duration::from_secs(20));

/// The longest a process's iceoryx2 set-up (its domain, the stale-node
/// cleanup, its node and the run's services) may take before it ends with a
/// typed error naming what it waited for. Set-up takes milliseconds; this
/// covers a loaded 2-core machine many times over.
pub const SETUP_DEADLINE: Duration = Duration::from_secs(10);

/// Past this, a set-up call of iceoryx2 that never returns (it waits
/// without limit on a truncated segment) ends the process with the same
/// typed error: later than [`SETUP_DEADLINE`], so that the bounded retries
/// report first.
pub const SETUP_HANG_LIMIT: Duration = Duration::from_secs(15);

/// Realtime: the longest one period may take in [`PlantArgs::run_bound`], in
/// periods (one of pacing, the rest for a loaded machine's stalls; a bound
/// on a hang, not a schedule).
pub const REALTIME_PERIOD_BOUND: f64 = 4.0;

/// Added to every [`PlantArgs::run_bound`]: process start, the controller's
/// set-up and both exits.
pub const RUN_BOUND_MARGIN: Duration = Duration::from_secs(30);

/// When the plant applies u\[k\].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Apply {
    /// At the period boundary k·ts (the sampled-data loop of the design).
    Period,
    /// When it arrives, k·ts + τ_k (a real actuator; realtime only).
    Arrival,
}

named_values!(Apply, "--apply", Apply::Period => "period", Apply::Arrival => "arrival");

/// What the plant applies when no valid actuation arrived in time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SafeActuation {
    /// Hold the last applied u.
    Hold,
    /// A fixed value.
    Value(f64),
}

impl std::str::FromStr for SafeActuation {
    type Err = String;
    fn from_str(s: &str) -> Result<SafeActuation, String> {
        if s == "hold" {
            return Ok(SafeActuation::Hold);
        }
        match s.parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(SafeActuation::Value(v)),
            _ => Err(format!(
                "safe actuation must be \"hold\" or a finite number, not {s:?}"
            )),
        }
    }
}

impl std::fmt::Display for SafeActuation {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SafeActuation::Hold => f.write_str("hold"),
            // `{:?}` is the shortest text that parses back to the same f64.
            SafeActuation::Value(v) => write!(f, "{v:?}"),
        }
    }
}

/// What the controller does when its plant goes silent.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum OnPlantLost {
    /// Report and exit (status 3).
    Exit,
    /// Report, reset the law and wait for a new plant.
    Wait,
}

named_values!(OnPlantLost, "on plant loss", OnPlantLost::Exit => "exit", OnPlantLost::Wait => "wait");

/// `plant-sim`'s command line.
#[derive(Clone, Debug, PartialEq, Parser)]
#[command(
    name = "plant-sim",
    version,
    about = "The simulated plant B/A·e^(−sT1) with C/A noise, as a process on iceoryx2",
    after_help = Exit::help()
)]
pub struct PlantArgs {
    /// The design file (plant, noise, load, reference, ts).
    #[arg(long)]
    pub design: PathBuf,
    /// The run id shared with the controller (part of the service names).
    #[arg(long)]
    pub run_id: RunId,
    /// lockstep (simulated time) or realtime (paced at ts).
    #[arg(long, default_value_t = Mode::Lockstep,
          value_parser = PossibleValuesParser::new(Mode::NAMES).try_map(|s| s.parse::<Mode>()))]
    pub mode: Mode,
    /// Samples to run (default: the design's sim.t_end / ts).
    #[arg(long)]
    pub steps: Option<u64>,
    /// How to wait for each actuation: poll (busy) or event.
    #[arg(long = "wait", default_value_t = Wait::Event,
          value_parser = PossibleValuesParser::new(Wait::NAMES).try_map(|s| s.parse::<Wait>()))]
    pub wake: Wait,
    /// Write the records (k,t,r,y,u,status) to this CSV file.
    #[arg(long)]
    pub records: Option<PathBuf>,
    /// The actuation without a valid answer: "hold" (the last u) or a value.
    #[arg(long, default_value_t = SafeActuation::Hold)]
    pub safe: SafeActuation,
    /// Silence after which the controller is declared lost, a time (250ms)
    /// or periods (2periods). Realtime (default 2periods): the safe actuation
    /// is applied until a controller (re)joins. Lockstep (default 2s): the
    /// run ends, unless the controller's process is alive (a stall, waited
    /// out up to --stall-limit).
    #[arg(long)]
    pub controller_timeout: Option<Deadline>,
    /// How long to wait for the first controller (a time or periods).
    #[arg(long, default_value_t = DEFAULT_HELLO_TIMEOUT)]
    pub hello_timeout: Deadline,
    /// Lockstep: how long to wait out a silent controller whose process is alive.
    #[arg(long, default_value_t = DEFAULT_STALL_LIMIT)]
    pub stall_limit: Deadline,
    /// The true delay T1, s (default: the design's plant.delay).
    #[arg(long)]
    pub delay: Option<f64>,
    /// Noise standard deviation (default: the design's sim.noise_std).
    #[arg(long)]
    pub noise_std: Option<f64>,
    /// Realtime: run under SCHED_FIFO at this priority (1–99; needs CAP_SYS_NICE).
    #[arg(long)]
    pub rt_priority: Option<i32>,
    /// Emit a `progress` event line every N samples.
    #[arg(long)]
    pub progress_every: Option<u64>,
    /// Noise seed (default: the design's sim.seed).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Report the round trip of every exchange (and, realtime, the wake-up
    /// lateness) in the summary.
    #[arg(long)]
    pub latency: bool,
    /// Benchmark: run at this sample period, s, instead of the design's
    /// (the controller must be discretised at the same one).
    #[arg(long, hide = true)]
    pub ts: Option<f64>,
    /// The services are bridged to another host by a relay (`hinf run
    /// --link`): create them with room for its ports.
    #[arg(long)]
    pub relayed: bool,
    /// When each actuation takes effect: period (at k·ts) or arrival (when it comes;
    /// realtime only).
    #[arg(long, default_value_t = Apply::Period,
          value_parser = PossibleValuesParser::new(Apply::NAMES).try_map(|s| s.parse::<Apply>()))]
    pub apply: Apply,
}

impl PlantArgs {
    /// The defaults for a design and a run id.
    pub fn new(design: impl Into<PathBuf>, run_id: RunId) -> PlantArgs {
        PlantArgs {
            design: design.into(),
            run_id,
            mode: Mode::Lockstep,
            steps: None,
            wake: Wait::Event,
            records: None,
            safe: SafeActuation::Hold,
            controller_timeout: None,
            hello_timeout: DEFAULT_HELLO_TIMEOUT,
            stall_limit: DEFAULT_STALL_LIMIT,
            delay: None,
            noise_std: None,
            rt_priority: None,
            progress_every: None,
            seed: None,
            latency: false,
            ts: None,
            relayed: false,
            apply: Apply::Period,
        }
    }

    /// `--controller-timeout`, or its default for the mode.
    pub fn controller_timeout_or_default(&self) -> Deadline {
        self.controller_timeout.unwrap_or(match self.mode {
            Mode::Realtime => DEFAULT_CONTROLLER_TIMEOUT_REALTIME,
            Mode::Lockstep => DEFAULT_LOCKSTEP_TIMEOUT,
        })
    }

    /// The longest a run with these arguments of `steps` periods of `ts`
    /// seconds lasts while every deadline of the plant holds: its set-up,
    /// the wait for a controller, the first answer, then each period (the
    /// lockstep timeout; realtime: [`REALTIME_PERIOD_BOUND`] periods), one
    /// stall waited out, plus [`RUN_BOUND_MARGIN`]. A launcher stops a pair
    /// that outlives it.
    pub fn run_bound(&self, steps: u64, ts: f64) -> Duration {
        let answer = self.controller_timeout_or_default().at(ts);
        let per_step_s = match self.mode {
            Mode::Lockstep => answer.as_secs_f64(),
            Mode::Realtime => REALTIME_PERIOD_BOUND * ts,
        };
        let steps_bound =
            Duration::try_from_secs_f64(steps as f64 * per_step_s).unwrap_or(Duration::MAX);
        SETUP_HANG_LIMIT
            .saturating_add(self.hello_timeout.at(ts))
            .saturating_add(answer)
            .saturating_add(self.stall_limit.at(ts))
            .saturating_add(steps_bound)
            .saturating_add(RUN_BOUND_MARGIN)
    }

    /// The arguments that [`PlantArgs::parse_from`] turns back into `self`.
    pub fn to_args(&self) -> Vec<String> {
        let mut a = Args::default();
        a.flag("--design", self.design.display());
        a.flag("--run-id", &self.run_id);
        a.flag("--mode", self.mode);
        a.opt("--steps", self.steps);
        a.flag("--wait", self.wake);
        a.opt("--records", self.records.as_ref().map(|p| p.display()));
        a.flag("--safe", self.safe);
        a.opt("--controller-timeout", self.controller_timeout);
        a.flag("--hello-timeout", self.hello_timeout);
        a.flag("--stall-limit", self.stall_limit);
        a.opt("--delay", self.delay.map(exact));
        a.opt("--noise-std", self.noise_std.map(exact));
        a.opt("--rt-priority", self.rt_priority);
        a.opt("--progress-every", self.progress_every);
        a.opt("--seed", self.seed);
        a.switch("--latency", self.latency);
        a.opt("--ts", self.ts.map(exact));
        a.switch("--relayed", self.relayed);
        a.flag("--apply", self.apply);
        a.0
    }
}

/// `controller-node`'s command line.
#[derive(Clone, Debug, PartialEq, Parser)]
#[command(
    name = "controller-node",
    version,
    about = "The controller process: takes each measurement, steps controller-core, publishes the actuation",
    after_help = Exit::help()
)]
pub struct ControllerArgs {
    /// A built-in coefficient set, by design name (see --list).
    #[arg(long, conflicts_with = "blob", required_unless_present_any = ["blob", "list"])]
    pub design: Option<String>,
    /// A coefficient blob file (from `hinf codegen`).
    #[arg(long)]
    pub blob: Option<PathBuf>,
    /// List the built-in coefficient sets and exit.
    #[arg(long)]
    pub list: bool,
    /// The run id shared with the plant (part of the service names).
    #[arg(long, required_unless_present = "list")]
    pub run_id: Option<RunId>,
    /// How to wait for each measurement: poll (busy) or event.
    #[arg(long = "wait", default_value_t = Wait::Event,
          value_parser = PossibleValuesParser::new(Wait::NAMES).try_map(|s| s.parse::<Wait>()))]
    pub wake: Wait,
    /// When the plant goes silent: exit (status 3) or wait for a new plant.
    #[arg(long, default_value_t = OnPlantLost::Exit,
          value_parser = PossibleValuesParser::new(OnPlantLost::NAMES).try_map(|s| s.parse::<OnPlantLost>()))]
    pub on_plant_lost: OnPlantLost,
    /// Silence after which the plant is lost if its process is gone, a time
    /// (250ms) or periods (1.5periods; default: realtime 1.5periods,
    /// lockstep 2s). A plant whose process is alive is stalled: waited out
    /// up to --stall-limit.
    #[arg(long)]
    pub plant_timeout: Option<Deadline>,
    /// How long to wait out a silent plant whose process is alive.
    #[arg(long, default_value_t = DEFAULT_STALL_LIMIT)]
    pub stall_limit: Deadline,
    /// Run under SCHED_FIFO at this priority (1–99; needs CAP_SYS_NICE).
    #[arg(long)]
    pub rt_priority: Option<i32>,
    /// How long to look for a plant before giving up (a time or periods).
    #[arg(long, default_value_t = DEFAULT_HELLO_TIMEOUT)]
    pub hello_timeout: Deadline,
    /// Write the controller's records (k,t,r,y,u,status: each answered
    /// measurement and its u) to this CSV file, as the plant's run.csv.
    #[arg(long)]
    pub records: Option<PathBuf>,
    /// The services are bridged to another host by a relay (`hinf run
    /// --link`): create them with room for its ports.
    #[arg(long)]
    pub relayed: bool,
}

/// Where the controller's coefficient set comes from.
#[derive(Clone, Debug, PartialEq)]
pub enum Law {
    /// A built-in set, by design name.
    Builtin(String),
    /// A blob file.
    Blob(PathBuf),
}

impl ControllerArgs {
    /// The defaults for a law and a run id.
    pub fn new(law: Law, run_id: RunId) -> ControllerArgs {
        let (design, blob) = match law {
            Law::Builtin(n) => (Some(n), None),
            Law::Blob(p) => (None, Some(p)),
        };
        ControllerArgs {
            design,
            blob,
            list: false,
            run_id: Some(run_id),
            wake: Wait::Event,
            on_plant_lost: OnPlantLost::Exit,
            plant_timeout: None,
            stall_limit: DEFAULT_STALL_LIMIT,
            rt_priority: None,
            hello_timeout: DEFAULT_HELLO_TIMEOUT,
            records: None,
            relayed: false,
        }
    }

    /// The arguments that [`ControllerArgs::parse_from`] turns back into `self`.
    pub fn to_args(&self) -> Vec<String> {
        let mut a = Args::default();
        a.opt("--design", self.design.as_ref());
        a.opt("--blob", self.blob.as_ref().map(|p| p.display()));
        a.switch("--list", self.list);
        a.opt("--run-id", self.run_id.as_ref());
        a.flag("--wait", self.wake);
        a.flag("--on-plant-lost", self.on_plant_lost);
        a.opt("--plant-timeout", self.plant_timeout);
        a.flag("--stall-limit", self.stall_limit);
        a.opt("--rt-priority", self.rt_priority);
        a.flag("--hello-timeout", self.hello_timeout);
        a.opt("--records", self.records.as_ref().map(|p| p.display()));
        a.switch("--relayed", self.relayed);
        a.0
    }
}

/// An f64 as the shortest text that parses back to the same bits.
pub(crate) fn exact(x: f64) -> String {
    format!("{x:?}")
}

/// A command line under construction (`to_args` of the processes and the benchmarks).
#[derive(Default)]
pub(crate) struct Args(pub(crate) Vec<String>);

impl Args {
    /// `--name=value` in one word, so that a negative value is not read as a flag.
    pub(crate) fn flag(&mut self, name: &str, value: impl std::fmt::Display) {
        self.0.push(format!("{name}={value}"));
    }
    /// `--name=value` when there is a value.
    pub(crate) fn opt<T: std::fmt::Display>(&mut self, name: &str, value: Option<T>) {
        if let Some(v) = value {
            self.flag(name, v);
        }
    }
    /// `--name` when on.
    pub(crate) fn switch(&mut self, name: &str, on: bool) {
        if on {
            self.0.push(name.into());
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run() -> RunId {
        "args-test".parse().unwrap()
    }

    #[test]
    fn plant_args_round_trip_through_the_command_line() {
        let default = PlantArgs::new("d.toml", run());
        let mut all = default.clone();
        all.mode = Mode::Realtime;
        all.steps = Some(40);
        all.wake = Wait::Poll;
        all.records = Some("out/run.csv".into());
        all.safe = SafeActuation::Value(-0.1);
        all.controller_timeout = Some(Deadline::Periods(7.0));
        all.hello_timeout = Deadline::Time(Duration::from_millis(4));
        all.stall_limit = Deadline::Time(Duration::from_micros(1500));
        all.delay = Some(0.1 + 0.2);
        all.noise_std = Some(1e-3);
        all.rt_priority = Some(10);
        all.progress_every = Some(100);
        all.seed = Some(5);
        all.latency = true;
        all.ts = Some(0.001);
        all.relayed = true;
        all.apply = Apply::Arrival;
        for a in [default, all] {
            let argv = std::iter::once("plant-sim".to_string()).chain(a.to_args());
            assert_eq!(PlantArgs::try_parse_from(argv).unwrap(), a);
        }
    }

    #[test]
    fn controller_args_round_trip_through_the_command_line() {
        let builtin = ControllerArgs::new(Law::Builtin("smith-k0.5".into()), run());
        let mut blob = ControllerArgs::new(Law::Blob("c.bin".into()), run());
        blob.wake = Wait::Poll;
        blob.on_plant_lost = OnPlantLost::Wait;
        blob.plant_timeout = Some(Deadline::Time(Duration::from_millis(25)));
        blob.stall_limit = Deadline::Periods(40.0);
        blob.rt_priority = Some(3);
        blob.records = Some("out/controller.csv".into());
        blob.relayed = true;
        for a in [builtin, blob] {
            let argv = std::iter::once("controller-node".to_string()).chain(a.to_args());
            assert_eq!(ControllerArgs::try_parse_from(argv).unwrap(), a);
        }
    }

    #[test]
    fn the_run_bound_covers_every_deadline_of_the_plant() {
        let mut a = PlantArgs::new("d.toml", run());
        let steps = 100;
        let ts = 0.05;
        let answer = DEFAULT_LOCKSTEP_TIMEOUT.at(ts);
        let fixed =
            SETUP_HANG_LIMIT + DEFAULT_HELLO_TIMEOUT.at(ts) + answer + DEFAULT_STALL_LIMIT.at(ts);
        // Lockstep: each step may wait the whole lockstep timeout.
        let lockstep = a.run_bound(steps, ts);
        assert!(lockstep >= fixed + answer * steps as u32, "{lockstep:?}");
        a.mode = Mode::Realtime;
        let realtime = a.run_bound(steps, ts);
        assert!(
            realtime >= fixed + Duration::from_secs_f64(steps as f64 * ts),
            "{realtime:?}"
        );
        assert!(realtime < lockstep);
        // Absurd sizes saturate instead of overflowing.
        assert_eq!(a.run_bound(u64::MAX, f64::MAX), Duration::MAX);
    }

    #[test]
    fn the_parsers_name_the_violated_condition() {
        let e = PlantArgs::try_parse_from(["plant-sim", "--design", "d", "--run-id", "a/b"])
            .unwrap_err()
            .to_string();
        assert!(e.contains("invalid run id"), "{e}");
        assert!(
            "NaN"
                .parse::<SafeActuation>()
                .unwrap_err()
                .contains("finite")
        );
        assert_eq!("hold".parse::<SafeActuation>(), Ok(SafeActuation::Hold));
    }
}
