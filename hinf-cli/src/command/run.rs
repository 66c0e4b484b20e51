//! `hinf run`: the loop across two processes over iceoryx2.
//!
//! It starts the workspace's already-built `plant-sim` and `controller-node`
//! (found next to this executable; `hinf` never links iceoryx2), waits for
//! them, and writes `DIR/run.csv` (the plant's records), `DIR/run.json` and
//! `DIR/run.svg`. The controller gets a coefficient blob generated here from
//! the design (with `--model-delay`, for that predictor delay), so any design
//! file runs, not only the built-in ones.

use std::path::{Path, PathBuf};
use std::process::ExitStatus;
use std::time::{Duration, Instant};

use anyhow::{Context, anyhow};
use clap::Args;
use clap::builder::{PossibleValuesParser, TypedValueParser};

use crate::present::plot::{LinePlot, Series};
use crate::{CmdResult, Failure};
use hinf::analysis::metrics::StepMetrics;
use hinf::design::{Design, Scenario};
use hinf_loop::args::{Apply, ControllerArgs, Law, OnPlantLost, PlantArgs};
use hinf_loop::deadline::Deadline;
use hinf_loop::event::Event;
use hinf_loop::exit::Exit;
use hinf_loop::launch::{Pair, controller_summary, plant_summary, sibling};
use hinf_loop::link::{Domains, LinkKind, LinkReport, Tunnels};
use hinf_loop::mode::{Mode, Wait};
use hinf_loop::records;
use hinf_loop::report::{ChildExit, Exits, Outcome, RecordsExtent, RunReport};
use hinf_loop::run_id::RunId;

/// Arguments of `hinf run`.
#[derive(Debug, Args)]
pub struct RunArgs {
    /// The design file.
    pub file: PathBuf,
    /// lockstep or realtime.
    #[arg(long, default_value_t = Mode::Lockstep,
          value_parser = PossibleValuesParser::new(Mode::NAMES).try_map(|s| s.parse::<Mode>()))]
    pub mode: Mode,
    /// Samples to run (default: the design's sim.t_end / ts).
    #[arg(long)]
    pub steps: Option<u64>,
    /// How the processes wait for each other's samples.
    #[arg(long = "wait", default_value_t = Wait::Event,
          value_parser = PossibleValuesParser::new(Wait::NAMES).try_map(|s| s.parse::<Wait>()))]
    pub wait: Wait,
    /// Output directory.
    #[arg(long, default_value = "out/run")]
    pub out: PathBuf,
    /// Print run.json on stdout instead of the summary.
    #[arg(long)]
    pub json: bool,
    /// The Smith predictor's model delay T2, s (default: the design's).
    #[arg(long)]
    pub model_delay: Option<f64>,
    /// The plant's true delay T1, s (default: the design's plant.delay).
    #[arg(long)]
    pub true_delay: Option<f64>,
    /// The run id for the iceoryx2 service names (default: a fresh one).
    #[arg(long)]
    pub run_id: Option<String>,
    /// Realtime: run both processes under SCHED_FIFO at this priority (1–99;
    /// needs CAP_SYS_NICE, else they warn and run normally). Ignored in lockstep,
    /// where busy-polling FIFO processes would starve the machine.
    #[arg(long)]
    pub rt_priority: Option<i32>,
    /// Silence after which the plant declares its controller lost, a time
    /// (250ms) or periods (2periods) (plant-sim's default: realtime
    /// 2periods, lockstep 2s).
    #[arg(long)]
    pub controller_timeout: Option<Deadline>,
    /// Silence after which the controller declares a plant whose process is
    /// gone lost, a time or periods (controller-node's default: realtime
    /// 1.5periods, lockstep 2s).
    #[arg(long)]
    pub plant_timeout: Option<Deadline>,
    /// How long either process waits out a silent peer whose process is
    /// alive (stopped, swapped out), a time or periods (default 10s).
    #[arg(long)]
    pub stall_limit: Option<Deadline>,
    /// Soak: no records, no plot; report whether the sequence numbers were contiguous.
    #[arg(long)]
    pub soak: bool,
    /// Run a foreign plant instead of plant-sim: `sh -c CMD`, started once
    /// controller-node is ready, with the environment HINF_RUN_ID,
    /// HINF_MODE, HINF_WAIT, HINF_STEPS, HINF_TS, HINF_IOX2_CONFIG (the
    /// domain's iceoryx2 config file), HINF_PLANT_JSON (`hinf plant --json`
    /// of the design, written to DIR/plant.json), HINF_DESIGN and HINF_OUT
    /// (DIR). run.csv is then the controller's records (each measurement
    /// and its answer); a plant command that exits nonzero fails the run
    /// and is named in run.json. The plant-sim flags (--controller-timeout,
    /// --rt-priority for the plant) do not apply to it.
    #[arg(long, value_name = "CMD")]
    pub plant_cmd: Option<String>,
    /// Run the two processes as on two hosts: each in its own iceoryx2
    /// domain (a root under the temp dir, no shared memory between them),
    /// one `hinf-link-tunnel` per domain, zenoh between them on
    /// tcp/127.0.0.1 with a port allocated for the run. run.json gets
    /// `link` (the round trip through both tunnels).
    #[arg(long, value_name = "LINK",
          value_parser = PossibleValuesParser::new(LinkKind::NAMES).try_map(|s| s.parse::<LinkKind>()))]
    pub link: Option<LinkKind>,
    /// When the plant applies each actuation: period (at k·ts) or arrival (when it
    /// comes, realtime only). Default: arrival with --link in realtime, else period.
    #[arg(long, value_parser = PossibleValuesParser::new(Apply::NAMES).try_map(|s| s.parse::<Apply>()))]
    pub apply: Option<Apply>,
}

/// The environment of a `--plant-cmd` process: the run id.
pub const ENV_RUN_ID: &str = "HINF_RUN_ID";
/// `lockstep` or `realtime`.
pub const ENV_MODE: &str = "HINF_MODE";
/// How the controller waits: `event` or `poll`.
pub const ENV_WAIT: &str = "HINF_WAIT";
/// Samples to run.
pub const ENV_STEPS: &str = "HINF_STEPS";
/// The sample period, s (shortest round-trip text).
pub const ENV_TS: &str = "HINF_TS";
/// The path of this user's iceoryx2 config file (as controller-node reported it).
pub const ENV_IOX2_CONFIG: &str = "HINF_IOX2_CONFIG";
/// The path of the plant export (`hinf plant --json`) in `--out`.
pub const ENV_PLANT_JSON: &str = "HINF_PLANT_JSON";
/// The design file.
pub const ENV_DESIGN: &str = "HINF_DESIGN";
/// The output directory (`--out`).
pub const ENV_OUT: &str = "HINF_OUT";

/// The plant export a `--plant-cmd` process reads.
const PLANT_JSON: &str = "plant.json";

/// The name of a `--plant-cmd` process in messages and run.json.
const PLANT_CMD_NAME: &str = "plant-cmd";

/// Grace given to the surviving process after its peer failed, before it is
/// stopped (it notices the loss itself within a few periods or its own timeout).
const PEER_FAILURE_GRACE: Duration = Duration::from_secs(5);

fn child_exit(s: Option<ExitStatus>) -> Option<ChildExit> {
    use std::os::unix::process::ExitStatusExt;
    s.map(|s| match (s.code(), s.signal()) {
        (Some(c), _) => ChildExit::Code(c),
        (None, Some(signal)) => ChildExit::Signal { signal },
        // Neither a code nor a signal does not happen on Unix; say so if it does.
        (None, None) => ChildExit::Code(-1),
    })
}

fn exit_text(e: &Option<ChildExit>) -> String {
    match e {
        Some(ChildExit::Code(c)) => c.to_string(),
        Some(ChildExit::Signal { signal }) => format!("killed by signal {signal}"),
        None => "none".into(),
    }
}

/// The files of a run in `--out`.
const RUN_CSV: &str = "run.csv";
/// `run.json`.
const RUN_JSON: &str = "run.json";
/// `run.svg`.
const RUN_SVG: &str = "run.svg";
/// The controller's coefficient blob.
const CONTROLLER_BLOB: &str = "controller.bin";
/// The problem a run reports when its plant or controller was bound to
/// another run's process (two runs started on one run id).
const CROSSED_RUN: &str = "bound to another run on the same run id";
/// The lock file that marks an `--out` in use.
const LOCK_FILE: &str = ".hinf-run.lock";

/// Hold an exclusive lock on `DIR/.hinf-run.lock` for the run: a second
/// `hinf run` on the same `--out` is refused. flock(2) locks belong to the
/// open file, so a holder killed with SIGKILL leaves nothing stuck.
fn lock_out_dir(dir: &Path) -> Result<std::fs::File, Failure> {
    use std::os::fd::AsRawFd;
    let path = dir.join(LOCK_FILE);
    let file = std::fs::OpenOptions::new()
        .create(true)
        .truncate(false)
        .write(true)
        .open(&path)
        .with_context(|| format!("opening {}", path.display()))?;
    // SAFETY: flock on a descriptor we own, kept open for the lock's life.
    let rc = unsafe { libc::flock(file.as_raw_fd(), libc::LOCK_EX | libc::LOCK_NB) };
    if rc != 0 {
        let e = std::io::Error::last_os_error();
        return Err(if e.raw_os_error() == Some(libc::EWOULDBLOCK) {
            Failure::Invalid(format!(
                "--out {} is in use by another hinf run (it holds {LOCK_FILE})",
                dir.display()
            ))
        } else {
            Failure::Other(anyhow!("locking {}: {e}", path.display()))
        });
    }
    Ok(file)
}

/// The records the plant wrote: (k, t, r, y, u) columns.
struct Records {
    k: Vec<u64>,
    t: Vec<f64>,
    r: Vec<f64>,
    y: Vec<f64>,
    u: Vec<f64>,
}

fn read_records(path: &Path) -> anyhow::Result<Records> {
    let rows = records::read(path).with_context(|| format!("{}", path.display()))?;
    Ok(Records {
        k: rows.iter().map(|r| r.k).collect(),
        t: rows.iter().map(|r| r.t).collect(),
        r: rows.iter().map(|r| r.r).collect(),
        y: rows.iter().map(|r| r.y).collect(),
        u: rows.iter().map(|r| r.u).collect(),
    })
}

/// The step metrics of the run (`hinf::analysis::metrics::step_metrics`, as
/// `hinf simulate --discrete`): settling is judged before the load step, if there is one.
fn step_metrics(rec: &Records, design: &Design) -> Option<StepMetrics> {
    use hinf::analysis::metrics::{self, LoadStep};
    if rec.y.is_empty() {
        return None;
    }
    Some(metrics::step_metrics(
        &rec.t,
        &rec.r,
        &rec.y,
        &rec.u,
        design.sim.reference,
        LoadStep::of(&design.sim),
    ))
}

fn plot(rec: &Records, title: &str, path: &Path) -> anyhow::Result<()> {
    LinePlot::new(title, "time t (s)", "r, y, u")
        .with_series(Series::new("r", rec.t.clone(), rec.r.clone()).dashed())
        .with_series(Series::new("y", rec.t.clone(), rec.y.clone()))
        .with_series(Series::new("u", rec.t.clone(), rec.u.clone()))
        .write_svg(path)
        .map_err(|e| anyhow!("{e}"))
}

/// The controller's coefficient blob for this design (with the model delay
/// already applied), written to `DIR/controller.bin`.
///
/// Code generation refuses a law whose sampled loop with the true delay is
/// unstable. A Smith predictor whose model delay is off (the paper's T2 sweep)
/// can be exactly that, and the run is there to show it: the law does not
/// depend on the true delay, so it is then generated for the nominal loop
/// (T1 = T2), with a warning, and the plant still runs the true delay.
fn controller_blob(
    design: &Design,
    out: &Path,
    model_delay_override: bool,
) -> Result<PathBuf, Failure> {
    let generated = match hinf::deploy::deploy_design(design) {
        Err(hinf::deploy::DeployError::Discretise {
            source: source @ hinf::deploy::discretise::DiscretiseError::Unstable { .. },
            ..
        }) if model_delay_override => {
            let Scenario::Smith { model_delay, .. } = design.problem.scenario else {
                return Err(Failure::Invalid(source.to_string()));
            };
            eprintln!(
                "hinf run: warning: {source}; generating the law for the nominal loop (T1 = T2 = {model_delay} s), the plant keeps T1 = {} s",
                design.problem.plant.delay
            );
            let mut nominal = design.clone();
            nominal.problem.plant.delay = model_delay;
            hinf::deploy::deploy_design(&nominal)
        }
        other => other,
    }
    .map_err(|e| Failure::Invalid(e.to_string()))?;
    let path = out.join(CONTROLLER_BLOB);
    std::fs::write(&path, generated.blob())
        .with_context(|| format!("writing {}", path.display()))?;
    Ok(path)
}

/// A finished run: its report (as written to `run.json`) and where it is.
pub struct RunOutcome {
    /// `run.json`.
    pub report: RunReport<StepMetrics>,
    /// Its path.
    pub json_path: PathBuf,
}

impl RunOutcome {
    /// Both processes exited with status 0, the plant driven by this run's controller.
    pub fn completed(&self) -> bool {
        matches!(self.report.outcome, Outcome::Completed)
    }

    /// `Ok` when the run completed, else the error naming both exits (a run
    /// id in use is invalid input: the processes refused it before running).
    pub fn into_result(self) -> Result<RunReport<StepMetrics>, Failure> {
        if self.completed() {
            return Ok(self.report);
        }
        let taken = |e: &Option<ChildExit>| matches!(e, Some(ChildExit::Code(c)) if *c == i32::from(Exit::RunTaken.code()));
        let exits = &self.report.exit_status;
        let crossed = self.report.problems.iter().any(|p| p.contains(CROSSED_RUN));
        if taken(&exits.plant) || taken(&exits.controller) || crossed {
            let why = self
                .report
                .faults
                .iter()
                .find_map(|e| match e {
                    Event::Error { message, exit_code } if *exit_code == Exit::RunTaken.code() => {
                        Some(message.clone())
                    }
                    _ => None,
                })
                .unwrap_or_else(|| CROSSED_RUN.to_string());
            return Err(Failure::Invalid(format!(
                "run id {} is in use by another run: {why} (see {})",
                self.report.run_id,
                self.json_path.display()
            )));
        }
        Err(Failure::Other(anyhow!(
            "the loop did not complete: plant exit {}, controller exit {} (see {})",
            exit_text(&self.report.exit_status.plant),
            exit_text(&self.report.exit_status.controller),
            self.json_path.display()
        )))
    }
}

/// Run `hinf run`: the loop, then its summary (or run.json) on stdout.
pub fn run(args: RunArgs) -> CmdResult {
    let outcome = execute(&args)?;
    let report = &outcome.report;
    if args.json {
        println!(
            "{}",
            serde_json::to_string_pretty(report).context("run.json")?
        );
    } else {
        let n = |x: Option<u64>| x.map_or("none".to_string(), |v| v.to_string());
        println!(
            "hinf run: {} {}/{}: {} samples in {:.2} s, lost {}, duplicated {}, late {}, superseded {}, deadline misses {}, contiguous {}",
            report.name,
            report.mode,
            report.wait,
            n(report.samples),
            report.wall_time_s,
            report.lost,
            report.duplicated,
            n(report.late),
            n(report.superseded),
            n(report.deadline_misses),
            report.contiguous,
        );
        if let Some(m) = &report.step {
            println!(
                "  step: overshoot {:.1} %, settling (2 %) {}, IAE {:.3}, final error {:.2e}, peak |u| {:.3}",
                m.overshoot_pct,
                m.settling_time_2pct
                    .map_or("never".to_string(), |t| format!("{t:.2} s")),
                m.iae,
                m.steady_state_error,
                m.peak_control
            );
        }
        if let Some(l) = &report.link {
            let ms = |d: &hinf_loop::latency::LatencySummary| {
                format!(
                    "p50 {:.2} ms, p99 {:.2} ms, max {:.2} ms",
                    d.p50_us / 1e3,
                    d.p99_us / 1e3,
                    d.max_us / 1e3
                )
            };
            println!(
                "  link ({}): round trip {}",
                l.endpoint,
                l.round_trip.as_ref().map_or("not measured".into(), ms)
            );
            if let (Some(d), Some(m)) = (&l.extra_delay, l.delay_margin_s) {
                println!(
                    "  extra loop delay (applied on arrival) {}; delay margin {m:.3} s {} the maximum",
                    ms(d),
                    if l.margin_covers_max == Some(true) {
                        "covers"
                    } else {
                        "does not cover"
                    }
                );
            }
        }
        for p in &report.problems {
            println!("  NOTE: {p}");
        }
        println!("  wrote {}", args.out.display());
    }
    outcome.into_result().map(|_| ())
}

/// The loop across processes: start both, wait for both, write run.csv,
/// run.json and run.svg into `args.out`. Prints nothing on stdout.
pub fn execute(args: &RunArgs) -> Result<RunOutcome, Failure> {
    let mut design = Design::load(&args.file)?;
    if let Some(t2) = args.model_delay {
        match &mut design.problem.scenario {
            Scenario::Smith { model_delay, .. } if t2.is_finite() && t2 >= 0.0 => *model_delay = t2,
            Scenario::Smith { .. } => {
                return Err(Failure::Invalid(format!(
                    "--model-delay must be a finite delay ≥ 0 s, not {t2}"
                )));
            }
            _ => {
                return Err(Failure::Invalid(
                    "--model-delay needs a design with scenario = \"smith\"".into(),
                ));
            }
        }
    }
    if args
        .plant_cmd
        .as_deref()
        .is_some_and(|c| c.trim().is_empty())
    {
        return Err(Failure::Invalid(
            "--plant-cmd is empty: give the shell command that starts the plant".into(),
        ));
    }
    if args.link.is_some() && args.plant_cmd.is_some() {
        return Err(Failure::Invalid(
            "--link runs plant-sim on its own host: it does not take --plant-cmd".into(),
        ));
    }
    if args.link.is_some() && args.wait == Wait::Poll {
        return Err(Failure::Invalid(
            "--link needs --wait event: the tunnels wake on the events each side sends after publishing".into(),
        ));
    }
    if let Some(t1) = args.true_delay
        && !(t1.is_finite() && t1 >= 0.0)
    {
        return Err(Failure::Invalid(format!(
            "--true-delay must be a finite delay ≥ 0 s, not {t1}"
        )));
    }
    // The design's run length is bounded as `simulate --discrete`'s is; an
    // explicit --steps is the caller's (the plant streams its records).
    let steps = match args.steps {
        Some(n) => n,
        None => {
            hinf::analysis::simulate::run_samples(design.sim.t_end, design.deploy.discrete.ts, 0)
                .map_err(|e| Failure::Invalid(format!("design `{}`: {e}", design.name)))?
                as u64
        }
    };
    let run = match &args.run_id {
        Some(r) => r
            .parse::<RunId>()
            .map_err(|e| Failure::Invalid(e.to_string()))?,
        None => RunId::fresh(),
    };
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    // One run per --out at a time; a lock the kernel drops with its holder.
    let _lock = lock_out_dir(&args.out)?;
    // Nothing of an earlier run may pass as this run's.
    for f in [RUN_CSV, RUN_JSON, RUN_SVG, CONTROLLER_BLOB, PLANT_JSON] {
        match std::fs::remove_file(args.out.join(f)) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
                return Err(Failure::Other(anyhow!(
                    "removing the earlier {f} in {}: {e}",
                    args.out.display()
                )));
            }
            _ => {}
        }
    }
    // Both processes must be there before anything is generated.
    let foreign = args.plant_cmd.as_deref();
    let needed: &[&str] = if foreign.is_some() {
        &["controller-node"]
    } else {
        &["plant-sim", "controller-node"]
    };
    for name in needed {
        sibling(name).map_err(|e| Failure::Other(e.into()))?;
    }
    let blob = controller_blob(&design, &args.out, args.model_delay.is_some())?;
    let (mode, wait) = (args.mode, args.wait);
    let records = args.out.join(RUN_CSV);
    let mut plant_args = PlantArgs::new(&args.file, run.clone());
    plant_args.mode = mode;
    plant_args.steps = Some(steps);
    plant_args.wake = wait;
    plant_args.records = (!args.soak).then(|| records.clone());
    plant_args.delay = args.true_delay;
    // The round trip of every exchange goes into run.json (`round_trip`);
    // across a link in either mode (the link's own figure).
    plant_args.latency = mode == Mode::Realtime || args.link.is_some();
    plant_args.relayed = args.link.is_some();
    plant_args.apply = args
        .apply
        .unwrap_or(if args.link.is_some() && mode == Mode::Realtime {
            Apply::Arrival
        } else {
            Apply::Period
        });
    if plant_args.apply == Apply::Arrival && mode != Mode::Realtime {
        return Err(Failure::Invalid(
            "--apply arrival needs --mode realtime: in lockstep u[k] arrives at k·ts of simulated time".into(),
        ));
    }
    let mut ctl_args = ControllerArgs::new(Law::Blob(blob.clone()), run.clone());
    ctl_args.wake = wait;
    ctl_args.relayed = args.link.is_some();
    plant_args.controller_timeout = args.controller_timeout;
    ctl_args.plant_timeout = args.plant_timeout;
    // Across hosts the controller cannot see whether a silent plant's
    // process is alive: a longer default silence before it gives up.
    if args.link.is_some() && args.plant_timeout.is_none() {
        ctl_args.plant_timeout = Some(LINK_PLANT_TIMEOUT);
    }
    // A plant gone silent across a link is most likely a dead tunnel, which
    // the supervisor restarts: the controller waits for it and rejoins.
    if args.link.is_some() {
        ctl_args.on_plant_lost = OnPlantLost::Wait;
    }
    if let Some(limit) = args.stall_limit {
        plant_args.stall_limit = limit;
        ctl_args.stall_limit = limit;
    }
    if mode == Mode::Realtime {
        plant_args.rt_priority = args.rt_priority;
        ctl_args.rt_priority = args.rt_priority;
    }
    let started = Instant::now();
    // A pair that outlives every deadline of its own is stopped, not awaited for ever.
    let run_bound = plant_args.run_bound(steps, design.deploy.discrete.ts);
    // Across a link: two domains, a tunnel in each, both up before the
    // processes start (each tunnel removes itself and its domain on drop).
    let link = match args.link {
        Some(LinkKind::Zenoh) => {
            let domains = Domains::create(&run).map_err(|e| Failure::Other(e.into()))?;
            let tunnels = Tunnels::start(&run, &domains)
                .and_then(|t| t.supervise(&run, &domains))
                .map_err(|e| Failure::Other(e.into()))?;
            Some((domains, tunnels))
        }
        None => None,
    };
    let pair = match (foreign, &link) {
        (None, Some((domains, _))) => Pair::start_in(
            &plant_args,
            &ctl_args,
            [None, None],
            [&domains.plant, &domains.controller],
        ),
        (None, None) => Pair::start(&plant_args, &ctl_args, [None, None]),
        (Some(cmd), _) => {
            ctl_args.records = plant_args.records.take();
            start_foreign(cmd, args, &design, steps, &run, &ctl_args)?
        }
    }
    .map_err(|e| Failure::Other(e.into()))?
    .wait(PEER_FAILURE_GRACE, run_bound)
    .map_err(|e| Failure::Other(e.into()))?;
    let wall_s = started.elapsed().as_secs_f64();
    let link = link.map(|(domains, tunnels)| {
        let endpoint = tunnels.endpoint.clone();
        let ended = tunnels.stop();
        (domains, endpoint, ended)
    });
    let (plant, ctl) = (&pair.plant, &pair.controller);
    let plant_events = plant.events();
    let ctl_events = ctl.events();
    let ps = plant_summary(&plant_events);
    let cs = controller_summary(&ctl_events);
    let faults: Vec<Event> = plant_events
        .iter()
        .chain(&ctl_events)
        .filter(|e| {
            matches!(
                e,
                Event::Error { .. } | Event::ControllerLost { .. } | Event::PlantLost { .. }
            )
        })
        .cloned()
        .collect();

    // From here on nothing returns early: run.json is written whatever
    // happened, and says it.
    let mut problems = Vec::new();
    let recs = if args.soak {
        None
    } else {
        read_records(&records)
            .map_err(|e| problems.push(format!("reading the records: {e:#}")))
            .ok()
    };
    // The plant must have been driven by this run's controller and the
    // controller bound to this run's plant, and no other (the processes bind
    // one to one; this checks it from outside).
    let joined_by = |events: &[Event], own: u32| -> Vec<u32> {
        events
            .iter()
            .filter_map(|e| match e {
                Event::Joined { pid: Some(pid), .. } if *pid != own => Some(*pid),
                _ => None,
            })
            .collect()
    };
    // A foreign plant's pid is its own, not necessarily the shell's that
    // hinf started: only plant-sim's binding is checked from outside.
    let strangers: Vec<u32> = if foreign.is_some() {
        Vec::new()
    } else {
        joined_by(&plant_events, ctl.pid())
            .into_iter()
            .chain(joined_by(&ctl_events, plant.pid()))
            .collect()
    };
    if !strangers.is_empty() {
        problems.push(format!(
            "{CROSSED_RUN}: this run's plant (pid {}) and controller (pid {}) were bound to processes {strangers:?}",
            plant.pid(),
            ctl.pid()
        ));
    }
    if let (Some(cmd), Some(status)) = (foreign, plant.status())
        && !status.success()
    {
        problems.push(format!(
            "the plant command `{cmd}` exited with status {}",
            exit_text(&child_exit(Some(status)))
        ));
    }
    let completed = strangers.is_empty()
        && [plant.status(), ctl.status()]
            .iter()
            .all(|s| s.is_some_and(|s| s.success()));
    // Step metrics of a run cut short would describe another experiment.
    let metrics = recs
        .as_ref()
        .filter(|_| completed)
        .and_then(|r| step_metrics(r, &design));
    if let (Some(m), Some(r)) = (&metrics, &recs) {
        let t_last = r.t.last().copied().unwrap_or(0.0);
        let (end, by_load) = crate::simulate::window_end(&design.sim, t_last);
        let fix = format!(
            "run more --steps (this run had {steps}; the default is the design's [sim] t_end/ts)"
        );
        if let Some(n) = crate::simulate::not_settled(m, end, by_load, &fix) {
            problems.push(n);
        }
    }
    if let Some(r) = recs.as_ref().filter(|r| !r.t.is_empty()) {
        let title = format!("{} across processes ({mode}, {wait})", design.name);
        if let Err(e) = plot(r, &title, &args.out.join(RUN_SVG)) {
            problems.push(format!("drawing {RUN_SVG}: {e:#}"));
        }
    }
    let extent = recs.as_ref().map(|r| RecordsExtent {
        rows: r.t.len() as u64,
        last_k: r.k.last().copied(),
    });
    let stopped_by_hinf: Vec<String> = [plant, ctl]
        .iter()
        .filter(|r| r.was_stopped())
        .map(|r| r.name().to_string())
        .collect();
    // A foreign plant reports nothing: the controller's side alone, and
    // every step answered.
    let contiguous = match foreign {
        None => {
            ps.as_ref().is_some_and(|p| p.contiguous) && cs.as_ref().is_some_and(|c| c.contiguous)
        }
        Some(_) => cs
            .as_ref()
            .is_some_and(|c| c.contiguous && c.samples == steps),
    };
    let link_report = link.as_ref().map(|(domains, endpoint, ended)| {
        let round_trip = ps
            .as_ref()
            .and_then(|p| p.rtt.as_ref())
            .map(|d| d.summary.clone());
        let extra_delay = round_trip
            .clone()
            .filter(|_| plant_args.apply == Apply::Arrival);
        let delay_margin_s = extra_delay
            .as_ref()
            .and_then(|_| delay_margin(&design, args.true_delay, &mut problems));
        let margin_covers_max = match (&extra_delay, delay_margin_s) {
            (Some(d), Some(m)) => Some(d.max_us * MICROS_TO_S < m),
            _ => None,
        };
        LinkReport {
            kind: LinkKind::Zenoh,
            endpoint: endpoint.clone(),
            plant_root: domains.plant.clone(),
            controller_root: domains.controller.clone(),
            round_trip,
            bridged: ended.bridged.clone(),
            extra_delay,
            delay_margin_s,
            margin_covers_max,
            restarts: ended.restarts.clone(),
        }
    });
    let report = RunReport {
        name: design.name.clone(),
        run_id: run.to_string(),
        mode,
        wait,
        steps,
        samples: match foreign {
            None => ps.as_ref().map(|p| p.samples),
            Some(_) => cs.as_ref().map(|c| c.samples),
        },
        lost: cs.as_ref().map_or(0, |c| c.lost),
        superseded: ps.as_ref().map(|p| p.superseded),
        duplicated: ps.as_ref().map_or(0, |p| p.duplicated)
            + cs.as_ref().map_or(0, |c| c.duplicated),
        late: ps.as_ref().map(|p| p.late),
        deadline_misses: ps.as_ref().map(|p| p.deadline_misses),
        contiguous,
        // The plant's round trips (realtime, `--latency`).
        round_trip: ps
            .as_ref()
            .and_then(|p| p.rtt.as_ref())
            .map(|d| d.summary.clone()),
        step: metrics,
        wall_time_s: wall_s,
        exit_status: Exits {
            plant: child_exit(plant.status()),
            controller: child_exit(ctl.status()),
        },
        plant: ps,
        controller: cs,
        faults,
        outcome: if completed {
            Outcome::Completed
        } else {
            Outcome::Failed
        },
        stopped_by_hinf,
        overdue: pair.overdue.clone(),
        records: extent,
        problems,
        link: link_report,
    };
    let json_path = args.out.join(RUN_JSON);
    std::fs::write(
        &json_path,
        serde_json::to_string_pretty(&report).context("run.json")? + "\n",
    )
    .with_context(|| format!("writing {}", json_path.display()))?;
    Ok(RunOutcome { report, json_path })
}

/// The controller's default plant timeout across a link: ten periods (a
/// loaded machine stalls the plant for a few; the local default, 1.5
/// periods, relies on seeing the plant's process alive).
const LINK_PLANT_TIMEOUT: Deadline = Deadline::Periods(10.0);

/// µs to s.
const MICROS_TO_S: f64 = 1e-6;

/// The design's delay margin with the run's true delay (`hinf analyze`'s
/// `delay_margin`), s; a failure is noted in `problems`.
fn delay_margin(
    design: &Design,
    true_delay: Option<f64>,
    problems: &mut Vec<String>,
) -> Option<f64> {
    let mut d = design.clone();
    if let Some(t1) = true_delay {
        d.problem.plant.delay = t1;
    }
    let analysed = hinf::synthesis::synthesize(&d.problem)
        .map_err(|e| e.to_string())
        .and_then(|syn| hinf::analysis::analyze(&syn, &d.sim).map_err(|e| e.to_string()));
    match analysed {
        Ok(a) => a.delay_margin,
        Err(e) => {
            problems.push(format!("the design's delay margin: {e}"));
            None
        }
    }
}

/// Start controller-node, wait for its `ready` (which names this user's
/// iceoryx2 config), write the plant export and start `sh -c cmd` with the
/// run's environment: the pair of a `--plant-cmd` run.
fn start_foreign(
    cmd: &str,
    args: &RunArgs,
    design: &Design,
    steps: u64,
    run: &RunId,
    ctl_args: &ControllerArgs,
) -> Result<Result<Pair, hinf_loop::launch::LaunchError>, Failure> {
    use hinf_loop::launch::{Launch, READY_DEADLINE};
    let export = crate::plant::Export::new(design, Some(steps), args.true_delay)?;
    let plant_json = args.out.join(PLANT_JSON);
    std::fs::write(&plant_json, export.to_json().to_string() + "\n")
        .with_context(|| format!("writing {}", plant_json.display()))?;
    let spawned = Launch::new(
        "controller-node",
        sibling("controller-node").map_err(|e| Failure::Other(e.into()))?,
        ctl_args.to_args(),
    )
    .spawn();
    let mut controller = match spawned {
        Ok(c) => c,
        Err(e) => return Ok(Err(e)),
    };
    let ready = controller.wait_event("ready", READY_DEADLINE, |e| {
        matches!(e, Event::Ready { .. })
    });
    let config = match ready {
        Ok(Event::Ready {
            iox2_config: Some(c),
            ..
        }) => c,
        Ok(_) => {
            controller.kill();
            return Err(Failure::Other(anyhow!(
                "controller-node's ready event names no iceoryx2 config (an older controller-node?)"
            )));
        }
        Err(e) => {
            controller.kill();
            return Ok(Err(e));
        }
    };
    let out = std::path::absolute(&args.out).unwrap_or_else(|_| args.out.clone());
    let absolute = |p: &Path| std::path::absolute(p).unwrap_or_else(|_| p.to_path_buf());
    let plant = Launch::new(PLANT_CMD_NAME, "/bin/sh", vec!["-c".into(), cmd.into()])
        .with_env(ENV_RUN_ID, run.to_string())
        .with_env(ENV_MODE, args.mode.to_string())
        .with_env(ENV_WAIT, args.wait.to_string())
        .with_env(ENV_STEPS, steps.to_string())
        .with_env(ENV_TS, format!("{:?}", design.deploy.discrete.ts))
        .with_env(ENV_IOX2_CONFIG, config)
        .with_env(ENV_PLANT_JSON, absolute(&plant_json).display().to_string())
        .with_env(ENV_DESIGN, absolute(&args.file).display().to_string())
        .with_env(ENV_OUT, out.display().to_string())
        .spawn();
    Ok(plant.map(|plant| Pair {
        plant,
        controller,
        overdue: None,
        expect_ready: [false, true],
    }))
}
