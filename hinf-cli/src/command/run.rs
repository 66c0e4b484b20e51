//! `hinf run`: the loop across two processes over iceoryx2.
//!
//! It starts the workspace's already-built `plant-sim` and `controller-node`
//! (found next to this executable; `hinf` never links iceoryx2), waits for
//! them, and writes `DIR/run.csv` (the plant's records), `DIR/run.json` and
//! `DIR/run.svg`. The controller gets a coefficient blob generated here from
//! the design (with `--model-delay`, for that predictor delay), so any design
//! file runs, not only the built-in ones.

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::mpsc::{Receiver, channel};
use std::time::{Duration, Instant};

use anyhow::{Context, anyhow};
use clap::{Args, ValueEnum};
use serde_json::{Value, json};

use crate::present::plot::{LinePlot, Series};
use crate::{CmdResult, Failure};
use hinf::analysis::simulate::StepMetrics;
use hinf::design::{Design, Scenario};
use hinf_loop::latency::{LatencyDistribution, LatencySummary};

/// How the loop is paced.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum RunMode {
    /// Simulated time, as fast as the processes exchange; deterministic.
    Lockstep,
    /// Paced at ts on absolute monotonic deadlines.
    Realtime,
}

/// How each process waits for its peer's sample.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum WaitMode {
    /// Busy polling (needs a core per process).
    Poll,
    /// iceoryx2 events.
    Event,
}

/// Arguments of `hinf run`.
#[derive(Debug, Args)]
pub struct RunArgs {
    /// The design file.
    pub file: PathBuf,
    /// lockstep or realtime.
    #[arg(long, value_enum, default_value = "lockstep")]
    pub mode: RunMode,
    /// Samples to run (default: the design's sim.t_end / ts).
    #[arg(long)]
    pub steps: Option<u64>,
    /// How the processes wait for each other's samples.
    #[arg(long = "wait", value_enum, default_value = "event")]
    pub wait: WaitMode,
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
    /// Realtime: missed answers in a row after which the plant declares the
    /// controller lost (plant-sim's default if absent).
    #[arg(long)]
    pub controller_timeout_periods: Option<u32>,
    /// Realtime: periods of silence after which the controller declares the
    /// plant lost (controller-node's default if absent).
    #[arg(long)]
    pub plant_timeout_periods: Option<f64>,
    /// Soak: no records, no plot; report whether the sequence numbers were contiguous.
    #[arg(long)]
    pub soak: bool,
}

/// Grace given to the surviving process after its peer failed, before it is
/// stopped (it notices the loss itself within a few periods or its own timeout).
const PEER_FAILURE_GRACE: Duration = Duration::from_secs(5);

/// Interval at which the two children are checked for exit.
const EXIT_POLL: Duration = Duration::from_millis(5);

/// A started child with its stdout event lines.
struct Child2 {
    name: &'static str,
    child: Child,
    lines: Receiver<String>,
    status: Option<ExitStatus>,
}

fn spawn(name: &'static str, path: &Path, args: &[String]) -> anyhow::Result<Child2> {
    let mut child = Command::new(path)
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .with_context(|| format!("starting {}", path.display()))?;
    let out = child
        .stdout
        .take()
        .ok_or_else(|| anyhow!("{name}: no stdout"))?;
    let (tx, rx) = channel();
    std::thread::spawn(move || {
        for line in BufReader::new(out).lines().map_while(Result::ok) {
            if tx.send(line).is_err() {
                break;
            }
        }
    });
    Ok(Child2 {
        name,
        child,
        lines: rx,
        status: None,
    })
}

/// The events an exited child printed: (name, object). Blocks until its
/// stdout reader has seen end-of-file.
fn events(c: &Child2) -> Vec<(String, Value)> {
    c.lines
        .iter()
        .filter_map(|l| {
            let v: Value = serde_json::from_str(&l).ok()?;
            Some((v.get("event")?.as_str()?.to_string(), v))
        })
        .collect()
}

fn exit_json(s: Option<ExitStatus>) -> Value {
    match s {
        Some(s) => match s.code() {
            Some(c) => json!(c),
            None => json!(format!("killed by signal ({s})")),
        },
        None => Value::Null,
    }
}

/// Wait for both children; a child whose peer failed gets a grace period, then is stopped.
fn wait_both(children: &mut [Child2; 2]) -> anyhow::Result<()> {
    let mut failed_at: Option<Instant> = None;
    loop {
        for c in children.iter_mut().filter(|c| c.status.is_none()) {
            if let Some(s) = c.child.try_wait()? {
                c.status = Some(s);
                if !s.success() && failed_at.is_none() {
                    failed_at = Some(Instant::now());
                }
            }
        }
        if children.iter().all(|c| c.status.is_some()) {
            return Ok(());
        }
        if failed_at.is_some_and(|t| t.elapsed() > PEER_FAILURE_GRACE) {
            for c in children.iter_mut().filter(|c| c.status.is_none()) {
                eprintln!("hinf run: stopping {} (its peer failed)", c.name);
                let _ = c.child.kill();
                c.status = Some(c.child.wait()?);
            }
            return Ok(());
        }
        std::thread::sleep(EXIT_POLL);
    }
}

/// The records the plant wrote: (t, r, y, u) columns.
struct Records {
    t: Vec<f64>,
    r: Vec<f64>,
    y: Vec<f64>,
    u: Vec<f64>,
}

fn read_records(path: &Path) -> anyhow::Result<Records> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let mut rec = Records {
        t: vec![],
        r: vec![],
        y: vec![],
        u: vec![],
    };
    for (i, line) in text.lines().enumerate().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        let num = |j: usize| -> anyhow::Result<f64> {
            f.get(j).and_then(|s| s.parse().ok()).ok_or_else(|| {
                anyhow!(
                    "{} line {}: expected k,t,r,y,u,status",
                    path.display(),
                    i + 1
                )
            })
        };
        rec.t.push(num(1)?);
        rec.r.push(num(2)?);
        rec.y.push(num(3)?);
        rec.u.push(num(4)?);
    }
    Ok(rec)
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
    let generated = match hinf::deploy::generate_design(design) {
        Err(hinf::deploy::DeployError::Discretise {
            source: source @ hinf::deploy::discretise::DiscretiseError::Unstable { .. },
            ..
        }) if model_delay_override => {
            let Scenario::Smith { model_delay, .. } = design.scenario else {
                return Err(Failure::Invalid(source.to_string()));
            };
            eprintln!(
                "hinf run: warning: {source}; generating the law for the nominal loop (T1 = T2 = {model_delay} s), the plant keeps T1 = {} s",
                design.plant.delay
            );
            let mut nominal = design.clone();
            nominal.plant.delay = model_delay;
            hinf::deploy::generate_design(&nominal)
        }
        other => other,
    }
    .map_err(|e| Failure::Invalid(e.to_string()))?;
    let path = out.join("controller.bin");
    std::fs::write(&path, &generated.blob)
        .with_context(|| format!("writing {}", path.display()))?;
    Ok(path)
}

fn sum(a: &Value, b: &Value, key: &str) -> u64 {
    a.get(key).and_then(Value::as_u64).unwrap_or(0)
        + b.get(key).and_then(Value::as_u64).unwrap_or(0)
}

/// Run `hinf run`.
pub fn run(args: RunArgs) -> CmdResult {
    let mut design = Design::load(&args.file)
        .map_err(|e| Failure::Invalid(format!("{}: {e}", args.file.display())))?;
    if let Some(t2) = args.model_delay {
        match &mut design.scenario {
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
    if let Some(t1) = args.true_delay
        && !(t1.is_finite() && t1 >= 0.0)
    {
        return Err(Failure::Invalid(format!(
            "--true-delay must be a finite delay ≥ 0 s, not {t1}"
        )));
    }
    let run_id = args.run_id.clone().unwrap_or_else(|| {
        let nanos = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.as_nanos() as u64)
            .unwrap_or(0);
        format!("run-{}-{nanos:x}", std::process::id())
    });
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    let bins = std::env::current_exe()
        .context("locating the hinf executable")?
        .parent()
        .map(Path::to_path_buf)
        .ok_or_else(|| anyhow!("the hinf executable has no directory"))?;
    let plant_bin = bins.join("plant-sim");
    let ctl_bin = bins.join("controller-node");
    for b in [&plant_bin, &ctl_bin] {
        if !b.exists() {
            return Err(Failure::Other(anyhow!(
                "{} not found: build the processes first (cargo build --release --workspace --bins)",
                b.display()
            )));
        }
    }
    let blob = controller_blob(&design, &args.out, args.model_delay.is_some())?;
    let steps = args
        .steps
        .unwrap_or_else(|| (design.sim.t_end / design.discrete.ts).round() as u64);
    let wait = match args.wait {
        WaitMode::Poll => "poll",
        WaitMode::Event => "event",
    };
    let mode = match args.mode {
        RunMode::Lockstep => "lockstep",
        RunMode::Realtime => "realtime",
    };
    let records = args.out.join("run.csv");
    let mut plant_args: Vec<String> = vec![
        "--design".into(),
        args.file.display().to_string(),
        "--run-id".into(),
        run_id.clone(),
        "--mode".into(),
        mode.into(),
        "--steps".into(),
        steps.to_string(),
        "--wait".into(),
        wait.into(),
    ];
    if !args.soak {
        plant_args.extend(["--records".into(), records.display().to_string()]);
    }
    if let Some(t1) = args.true_delay {
        plant_args.extend(["--delay".into(), t1.to_string()]);
    }
    if args.mode == RunMode::Realtime {
        // The round trip of every exchange goes into run.json (`round_trip`).
        plant_args.push("--latency".into());
    }
    let mut ctl_args: Vec<String> = vec![
        "--blob".into(),
        blob.display().to_string(),
        "--run-id".into(),
        run_id.clone(),
        "--wait".into(),
        wait.into(),
    ];
    if let Some(n) = args.controller_timeout_periods {
        plant_args.extend(["--controller-timeout".into(), n.to_string()]);
    }
    if let Some(x) = args.plant_timeout_periods {
        ctl_args.extend(["--plant-timeout-periods".into(), x.to_string()]);
    }
    if let (Some(prio), RunMode::Realtime) = (args.rt_priority, args.mode) {
        for a in [&mut plant_args, &mut ctl_args] {
            a.extend(["--rt-priority".into(), prio.to_string()]);
        }
    }
    let started = Instant::now();
    let plant = spawn("plant-sim", &plant_bin, &plant_args)?;
    let ctl = spawn("controller-node", &ctl_bin, &ctl_args)?;
    let mut children = [plant, ctl];
    wait_both(&mut children)?;
    let wall_s = started.elapsed().as_secs_f64();
    let [plant, ctl] = children;
    let plant_events = events(&plant);
    let ctl_events = events(&ctl);
    let find = |ev: &[(String, Value)], name: &str| {
        ev.iter()
            .rev()
            .find(|(n, _)| n == name)
            .map(|(_, v)| v.clone())
            .unwrap_or(Value::Null)
    };
    let ps = find(&plant_events, "summary");
    let cs = find(&ctl_events, "summary");
    let errors: Vec<Value> = plant_events
        .iter()
        .chain(&ctl_events)
        .filter(|(n, _)| n == "error" || n == "controller_lost" || n == "plant_lost")
        .map(|(_, v)| v.clone())
        .collect();

    let recs = if args.soak {
        None
    } else {
        read_records(&records).ok()
    };
    let metrics = recs.as_ref().and_then(|r| step_metrics(r, &design));
    if let Some(r) = &recs {
        let title = format!("{} across processes ({mode}, {wait})", design.name);
        plot(r, &title, &args.out.join("run.svg"))?;
    }
    let contiguous = ps
        .get("contiguous")
        .and_then(Value::as_bool)
        .unwrap_or(false)
        && cs
            .get("contiguous")
            .and_then(Value::as_bool)
            .unwrap_or(false);
    // The plant's round trips (realtime), typed through hinf-loop's schema.
    let round_trip: Option<LatencySummary> = ps
        .get("rtt")
        .and_then(|v| serde_json::from_value::<LatencyDistribution>(v.clone()).ok())
        .map(|d| d.summary);
    let report = json!({
        "design": design.name,
        "run_id": run_id,
        "mode": mode,
        "wait": wait,
        "steps": steps,
        "samples": ps.get("samples").cloned().unwrap_or(Value::Null),
        // Samples that never reached the controller (its sequence gaps).
        "lost": cs.get("lost").and_then(Value::as_u64).unwrap_or(0),
        "superseded": ps.get("superseded").cloned().unwrap_or(Value::Null),
        "duplicated": sum(&ps, &cs, "duplicated"),
        "late": ps.get("late").cloned().unwrap_or(Value::Null),
        "deadline_misses": ps.get("deadline_misses").cloned().unwrap_or(Value::Null),
        "contiguous": contiguous,
        "round_trip": round_trip,
        "step": metrics,
        "wall_time_s": wall_s,
        "exit_status": { "plant": exit_json(plant.status), "controller": exit_json(ctl.status) },
        "plant": ps,
        "controller": cs,
        "faults": errors,
    });
    let json_path = args.out.join("run.json");
    std::fs::write(
        &json_path,
        serde_json::to_string_pretty(&report).context("run.json")? + "\n",
    )
    .with_context(|| format!("writing {}", json_path.display()))?;
    if args.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&report).context("run.json")?
        );
    } else {
        println!(
            "hinf run: {} {mode}/{wait}: {} samples in {wall_s:.2} s, lost {}, duplicated {}, late {}, superseded {}, deadline misses {}, contiguous {contiguous}",
            design.name,
            report["samples"],
            report["lost"],
            report["duplicated"],
            report["late"],
            report["superseded"],
            report["deadline_misses"],
        );
        if let Some(m) = metrics {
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
        println!("  wrote {}", args.out.display());
    }
    let ok = plant.status.is_some_and(|s| s.success()) && ctl.status.is_some_and(|s| s.success());
    if ok {
        Ok(())
    } else {
        Err(Failure::Other(anyhow!(
            "the loop did not complete: plant exit {}, controller exit {} (see {})",
            exit_json(plant.status),
            exit_json(ctl.status),
            json_path.display()
        )))
    }
}
