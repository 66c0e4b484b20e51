//! `hinf bench`: loop latency against its baselines, periodic wake-up
//! jitter, and the synthesis time.
//!
//! These are measurements, printed with medians and ratios against baselines
//! measured in the same run; nothing here asserts a speed. Every mode of
//! `bench loop` runs across two processes pinned per `--placement`: the
//! project's `plant-sim` and `controller-node` (the real Smith law of
//! controller-core), the raw iceoryx2 `iox2-pingpong`, and for the sockets
//! `hinf` itself with a re-spawned `hinf bench echo` as the peer. `hinf`
//! never links iceoryx2: it starts the built binaries found next to it.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use anyhow::{Context, anyhow};
use clap::builder::{PossibleValuesParser, TypedValueParser};
use clap::{Args, Subcommand};
use serde_json::{Value, json};

use crate::present::plot::{Legend, LinePlot, Series};
use crate::{CmdResult, Failure};
use hinf::design::Design;
use hinf::sim::stepper::{ControlLaw, RuntimeLaw};
use hinf_loop::args::{ControllerArgs, Law, PlantArgs};
use hinf_loop::event::{Event, emit};
use hinf_loop::latency::{
    self, EchoSocket, LatencyDistribution, LatencyHistogram, LatencySummary, Placement,
    SOCKET_PEER_TIMEOUT, SocketKind, WARMUP_ROUND_TRIPS,
};
use hinf_loop::launch::{self, Launch, Running};
use hinf_loop::mode::{Mode as Pacing, Wait};
use hinf_loop::run_id::RunId;
use hinf_loop::summary::{EchoSummary, PlantSummary, Summary};

/// Arguments of `hinf bench`.
#[derive(Debug, Args)]
pub struct BenchArgs {
    /// Which benchmark.
    #[command(subcommand)]
    pub which: Which,
}

/// The benchmarks.
#[derive(Debug, Subcommand)]
pub enum Which {
    /// Round-trip time of one control exchange, with raw iceoryx2, UDS and UDP baselines.
    Loop(LoopArgs),
    /// A cyclictest-style realtime loop: wake-up latency, compute time, deadline misses.
    Periodic(PeriodicArgs),
    /// Synthesis time per design, median over many runs.
    Synth(SynthArgs),
    /// The echo end of the socket baselines (started by `bench loop`).
    #[command(hide = true)]
    Echo(EchoArgs),
}

/// Arguments of `hinf bench loop`.
#[derive(Debug, Args)]
pub struct LoopArgs {
    /// Round trips recorded per mode (after a warm-up).
    #[arg(long, default_value_t = 100_000)]
    pub samples: usize,
    /// CPU placement of the two ends (busy polling needs `split`).
    #[arg(long, default_value_t = Placement::Split, value_parser = PossibleValuesParser::new(Placement::NAMES).try_map(|s| s.parse::<Placement>()))]
    pub placement: Placement,
    /// Print the JSON report on stdout.
    #[arg(long)]
    pub json: bool,
    /// Write `latency.json`, `latency.svg` and `latency.csv` here.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// Arguments of `hinf bench periodic`.
#[derive(Debug, Args)]
pub struct PeriodicArgs {
    /// Loop rate, Hz.
    #[arg(long, default_value_t = 1000.0)]
    pub rate: f64,
    /// Duration, s.
    #[arg(long, default_value_t = 5.0)]
    pub seconds: f64,
    /// How the two processes wait for each other.
    #[arg(long = "wait", default_value_t = Wait::Event,
          value_parser = PossibleValuesParser::new(Wait::NAMES).try_map(|s| s.parse::<Wait>()))]
    pub wait: Wait,
    /// SCHED_FIFO priority asked for (1–99; refused without CAP_SYS_NICE, then reported).
    #[arg(long, default_value_t = DEFAULT_RT_PRIORITY)]
    pub rt_priority: i32,
    /// Print the JSON report on stdout.
    #[arg(long)]
    pub json: bool,
}

/// Arguments of `hinf bench echo`.
#[derive(Debug, Args)]
pub struct EchoArgs {
    /// The socket transport.
    #[arg(long, value_parser = PossibleValuesParser::new(SocketKind::NAMES).try_map(|s| s.parse::<SocketKind>()))]
    pub kind: SocketKind,
    /// The UDS path to bind (UDS only).
    #[arg(long)]
    pub path: PathBuf,
}

/// Arguments of `hinf bench synth`.
#[derive(Debug, Args)]
pub struct SynthArgs {
    /// A design file; default: the paper's designs (i) k = 50 and (ii) k = 10.
    pub file: Option<PathBuf>,
    /// Minimum measuring time per design, s.
    #[arg(long, default_value_t = 1.0)]
    pub seconds: f64,
    /// Print the JSON report on stdout.
    #[arg(long)]
    pub json: bool,
}

/// Run `hinf bench`.
pub fn run(args: BenchArgs) -> CmdResult {
    match args.which {
        Which::Loop(a) => run_loop(a),
        Which::Periodic(a) => run_periodic(a),
        Which::Synth(a) => run_synth(a),
        Which::Echo(a) => run_echo(a),
    }
}

/// The design the loop benchmarks run: the paper's Smith predictor (Figure 7).
const BENCH_DESIGN: &str = "smith-k0.5";

/// Default SCHED_FIFO priority of `bench periodic` (low: above normal
/// processes, far below the kernel's own threads).
const DEFAULT_RT_PRIORITY: i32 = 10;

/// `bench periodic`: silence after which the controller gives the plant up, s
/// (stalls of a loaded machine are measured as misses, not treated as a dead plant).
const PERIODIC_PLANT_SILENCE_S: f64 = 5.0;

/// Goal: the loop's median round trip within this factor of raw iceoryx2's (issue 6).
const GOAL_LOOP_OVER_RAW: f64 = 1.2;

/// Goal: busy polling at least this many times faster than UDS (issue 6).
const GOAL_UDS_OVER_POLL: f64 = 2.5;

/// The modes of `bench loop`, in report order.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Mode {
    /// The project's loop, busy polling.
    LoopPoll,
    /// The project's loop, iceoryx2 events.
    LoopEvent,
    /// Raw iceoryx2 ping-pong, busy polling.
    RawPoll,
    /// Raw iceoryx2 ping-pong, events.
    RawEvent,
    /// Unix-domain datagram ping-pong.
    Uds,
    /// UDP loopback ping-pong.
    Udp,
}

impl Mode {
    const ALL: [Mode; 6] = [
        Mode::LoopPoll,
        Mode::LoopEvent,
        Mode::RawPoll,
        Mode::RawEvent,
        Mode::Uds,
        Mode::Udp,
    ];

    /// The mode's key in the JSON report.
    fn key(self) -> &'static str {
        match self {
            Mode::LoopPoll => "loop_poll",
            Mode::LoopEvent => "loop_event",
            Mode::RawPoll => "raw_poll",
            Mode::RawEvent => "raw_event",
            Mode::Uds => "uds",
            Mode::Udp => "udp",
        }
    }
}

fn print_summary(name: &str, s: &LatencySummary) {
    println!(
        "{name:<12} p50 {:>8.2} µs  p90 {:>8.2}  p99 {:>8.2}  p99.9 {:>8.2}  max {:>9.1}  (n = {})",
        s.p50_us, s.p90_us, s.p99_us, s.p999_us, s.max_us, s.samples
    );
}

/// A binary built next to `hinf`.
fn sibling(name: &str) -> anyhow::Result<PathBuf> {
    Ok(launch::sibling(name)?)
}

/// A scratch directory for one benchmark run (design copy, blob, socket paths).
fn scratch() -> anyhow::Result<PathBuf> {
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.subsec_nanos())
        .unwrap_or(0);
    let dir = std::env::temp_dir().join(format!("hinf-bench-{}-{nanos:x}", std::process::id()));
    std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
    Ok(dir)
}

/// A run id for the iceoryx2 service names of one mode.
fn run_id(tag: &str) -> String {
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.subsec_nanos())
        .unwrap_or(0);
    format!("bench-{tag}-{}-{nanos:x}", std::process::id())
}

/// The built-in bench design's TOML text.
fn bench_design_text() -> anyhow::Result<&'static str> {
    let file = format!("{BENCH_DESIGN}.toml");
    hinf::design::builtin::DESIGN_FILES
        .iter()
        .find(|(f, _)| *f == file)
        .map(|(_, t)| *t)
        .ok_or_else(|| anyhow!("{file} is not built in"))
}

/// Longest a benchmark child may run before it counts as hung (the
/// default runs take seconds; this only bounds a hang).
const CHILD_HANG_GUARD: Duration = Duration::from_secs(600);

/// Start a child pinned to `cpu`, stdout read as event lines, stderr inherited.
fn start(path: &Path, args: &[String], cpu: Option<usize>) -> anyhow::Result<Running> {
    let name = path
        .file_name()
        .map_or("child".into(), |n| n.to_string_lossy().into_owned());
    Ok(Launch::new(name, path, args.to_vec()).pinned(cpu).spawn()?)
}

/// Wait for a child and return its events; an error names the child and its
/// last `error` event.
fn finish(name: &str, mut child: Running) -> anyhow::Result<Vec<Event>> {
    let status = child.wait_exit(CHILD_HANG_GUARD)?;
    let events = child.events();
    if !status.success() {
        let msg = launch::error_message(&events).unwrap_or_else(|| "no message".into());
        return Err(anyhow!("{name} failed ({status}): {msg}"));
    }
    Ok(events)
}

/// The plant's summary among its events.
fn plant_summary(events: &[Event]) -> anyhow::Result<&PlantSummary> {
    events
        .iter()
        .rev()
        .find_map(|e| match e {
            Event::Summary(Summary::Plant(p)) => Some(p.as_ref()),
            _ => None,
        })
        .ok_or_else(|| anyhow!("plant-sim: no summary"))
}

fn distribution(
    d: &Option<LatencyDistribution>,
    what: &str,
) -> anyhow::Result<LatencyDistribution> {
    d.clone()
        .ok_or_else(|| anyhow!("the plant reported no {what} distribution"))
}

fn granted_fifo(events: &[Event]) -> bool {
    events
        .iter()
        .any(|e| matches!(e, Event::RealtimeScheduling { .. }))
}

/// The project's loop in lockstep: plant-sim (measuring) and controller-node
/// with the built-in Smith law, `samples` exchanges recorded.
fn loop_mode(
    design_file: &Path,
    wake: Wait,
    samples: usize,
    placement: Placement,
) -> anyhow::Result<LatencyDistribution> {
    let plant_bin = sibling("plant-sim")?;
    let ctl_bin = sibling("controller-node")?;
    let run = run_id(&format!("loop-{}", wake.as_str()));
    // plant-sim records after LATENCY_WARMUP (= WARMUP_ROUND_TRIPS) exchanges.
    let steps = samples + WARMUP_ROUND_TRIPS;
    let run: RunId = run.parse()?;
    let mut plant_args = PlantArgs::new(design_file, run.clone());
    plant_args.steps = Some(steps as u64);
    plant_args.wake = wake;
    plant_args.latency = true;
    let mut ctl_args = ControllerArgs::new(Law::Builtin(BENCH_DESIGN.into()), run);
    ctl_args.wake = wake;
    let plant = start(&plant_bin, &plant_args.to_args(), placement.cpu(0))?;
    let ctl = start(&ctl_bin, &ctl_args.to_args(), placement.cpu(1))?;
    let plant_events = finish("plant-sim", plant);
    let ctl_events = finish("controller-node", ctl);
    let plant_events = plant_events?;
    ctl_events?;
    distribution(&plant_summary(&plant_events)?.rtt, "loop round-trip")
}

/// The raw iceoryx2 ping-pong: two `iox2-pingpong` processes.
fn raw_mode(
    wake: Wait,
    samples: usize,
    placement: Placement,
) -> anyhow::Result<LatencyDistribution> {
    let bin = sibling("iox2-pingpong")?;
    let run = run_id(&format!("raw-{}", wake.as_str()));
    let common = ["--run-id", &run, "--wait", wake.as_str()].map(String::from);
    let mut echo_args = vec!["echo".to_string()];
    echo_args.extend(common.iter().cloned());
    let mut ping_args = vec!["ping".to_string()];
    ping_args.extend(common.iter().cloned());
    ping_args.extend([
        "--samples".into(),
        samples.to_string(),
        "--warmup".into(),
        WARMUP_ROUND_TRIPS.to_string(),
    ]);
    let echo = start(&bin, &echo_args, placement.cpu(1))?;
    let ping = start(&bin, &ping_args, placement.cpu(0))?;
    let ping_events = finish("iox2-pingpong ping", ping);
    let echo_events = finish("iox2-pingpong echo", echo);
    let ping_events = ping_events?;
    echo_events?;
    ping_events
        .into_iter()
        .rev()
        .find_map(|e| match e {
            Event::Latency(d) => Some(d),
            _ => None,
        })
        .ok_or_else(|| anyhow!("iox2-pingpong: no latency"))
}

/// A socket ping-pong across processes: `hinf bench echo` as the peer.
fn socket_mode(
    kind: SocketKind,
    samples: usize,
    placement: Placement,
    dir: &Path,
) -> anyhow::Result<LatencyDistribution> {
    let name = match kind {
        SocketKind::Uds => "uds",
        SocketKind::Udp => "udp",
    };
    let echo_path = dir.join(format!("{name}-echo.sock"));
    let ping_path = dir.join(format!("{name}-ping.sock"));
    let exe = own_executable()?;
    let args: Vec<String> = [
        "bench",
        "echo",
        "--kind",
        name,
        "--path",
        &echo_path.display().to_string(),
    ]
    .map(String::from)
    .to_vec();
    let mut echo = start(&exe, &args, placement.cpu(1))?;
    let addr = match echo.wait_event("echo_ready", SOCKET_PEER_TIMEOUT, |e| {
        matches!(e, Event::EchoReady { .. })
    })? {
        Event::EchoReady { addr } => addr,
        other => return Err(anyhow!("hinf bench echo: unexpected {}", other.name())),
    };
    // The measuring end on its own thread, pinned like the other modes' side 0
    // (hinf's main thread stays unpinned, so later children are not constrained).
    let hist = std::thread::scope(|s| {
        s.spawn(|| -> anyhow::Result<LatencyHistogram> {
            if let Some(cpu) = placement.cpu(0) {
                latency::pin_current_thread(cpu).context("pinning the pinger")?;
            }
            latency::socket_ping(kind, &addr, &ping_path, WARMUP_ROUND_TRIPS, samples)
                .with_context(|| format!("{name} ping-pong"))
        })
        .join()
        .map_err(|_| anyhow!("the {name} pinger panicked"))?
    });
    let status = echo.wait_exit(CHILD_HANG_GUARD)?;
    let hist = hist?;
    if !status.success() {
        return Err(anyhow!("hinf bench echo failed ({status})"));
    }
    for p in [&echo_path, &ping_path] {
        let _ = std::fs::remove_file(p);
    }
    Ok(hist.distribution())
}

/// This very executable, to re-spawn as the echo peer: `/proc/self/exe`
/// still runs it when a rebuild has replaced the file on disk since.
fn own_executable() -> anyhow::Result<PathBuf> {
    let proc_exe = PathBuf::from("/proc/self/exe");
    if proc_exe.exists() {
        Ok(proc_exe)
    } else {
        std::env::current_exe().context("locating the hinf executable")
    }
}

fn run_echo(a: EchoArgs) -> CmdResult {
    let (sock, addr) = EchoSocket::bind(a.kind, &a.path)
        .with_context(|| format!("binding the {:?} echo", a.kind))?;
    emit(&Event::EchoReady { addr });
    let answered = sock.serve().context("echoing")?;
    emit(&Event::Summary(Summary::Echo(EchoSummary { answered })));
    Ok(())
}

/// The fraction of samples above each CDF point (the tail plot's y), dropping
/// the points at 1 (nothing above: off a log axis).
fn tail(d: &LatencyDistribution) -> (Vec<f64>, Vec<f64>) {
    d.cdf
        .iter()
        .filter(|(_, q)| *q < 1.0)
        .map(|&(us, q)| (us, 1.0 - q))
        .unzip()
}

/// Ratio of two medians.
fn ratio(num: &LatencySummary, den: &LatencySummary) -> f64 {
    num.p50_us / den.p50_us
}

fn load_average() -> Option<String> {
    std::fs::read_to_string("/proc/loadavg")
        .ok()
        .map(|s| s.split_whitespace().take(3).collect::<Vec<_>>().join(" "))
}

fn run_loop(a: LoopArgs) -> CmdResult {
    if a.samples == 0 {
        return Err(Failure::Invalid("--samples must be at least 1".into()));
    }
    check_cpus(a.placement)?;
    // Check every binary before measuring anything.
    for b in ["plant-sim", "controller-node", "iox2-pingpong"] {
        sibling(b)?;
    }
    let dir = scratch()?;
    let design_file = dir.join(format!("{BENCH_DESIGN}.toml"));
    std::fs::write(&design_file, bench_design_text()?)
        .with_context(|| format!("writing {}", design_file.display()))?;
    let load_before = load_average();
    let mut dists: Vec<(&str, LatencyDistribution)> = Vec::new();
    for mode in Mode::ALL {
        if !a.json {
            eprintln!("hinf bench loop: {} …", mode.key());
        }
        let (n, p) = (a.samples, a.placement);
        let d = match mode {
            Mode::LoopPoll => loop_mode(&design_file, Wait::Poll, n, p),
            Mode::LoopEvent => loop_mode(&design_file, Wait::Event, n, p),
            Mode::RawPoll => raw_mode(Wait::Poll, n, p),
            Mode::RawEvent => raw_mode(Wait::Event, n, p),
            Mode::Uds => socket_mode(SocketKind::Uds, n, p, &dir),
            Mode::Udp => socket_mode(SocketKind::Udp, n, p, &dir),
        }
        .with_context(|| format!("mode {}", mode.key()))?;
        dists.push((mode.key(), d));
    }
    let _ = std::fs::remove_dir_all(&dir);
    let law_step_us = law_step_mean_us(a.samples)?;
    let get = |m: &str| {
        &dists
            .iter()
            .find(|(n, _)| *n == m)
            .expect("every mode was measured")
            .1
            .summary
    };
    let poll_ratio = ratio(get("loop_poll"), get("raw_poll"));
    let event_ratio = ratio(get("loop_event"), get("raw_event"));
    let uds_ratio = ratio(get("uds"), get("loop_poll"));
    let modes: serde_json::Map<String, Value> = dists
        .iter()
        .map(|(m, d)| (m.to_string(), json!(d.summary)))
        .collect();
    let report = json!({
        "placement": a.placement,
        "cpus": { "measuring_end": a.placement.cpu(0), "echoing_end": a.placement.cpu(1) },
        "design": BENCH_DESIGN,
        "payload_bytes": latency::PAYLOAD_BYTES,
        "processes": "every mode runs across two processes",
        "note": (a.placement != Placement::Split).then_some(
            "busy polling needs the two ends on separate cores (placement split): the poll figures measure the scheduler"
        ),
        "load_average": load_before,
        "modes": modes,
        "law_step_mean_us": law_step_us,
        "ratios": {
            "loop_poll_over_raw_poll": poll_ratio,
            "loop_event_over_raw_event": event_ratio,
            "uds_over_loop_poll": uds_ratio,
        },
        "goals": {
            "loop_within_1.2x_of_raw_poll": poll_ratio <= GOAL_LOOP_OVER_RAW,
            "loop_within_1.2x_of_raw_event": event_ratio <= GOAL_LOOP_OVER_RAW,
            "poll_2.5x_faster_than_uds": uds_ratio >= GOAL_UDS_OVER_POLL,
        },
    });
    if let Some(out) = &a.out {
        std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
        let path = out.join("latency.json");
        std::fs::write(
            &path,
            serde_json::to_string_pretty(&report).context("JSON")? + "\n",
        )
        .with_context(|| format!("writing {}", path.display()))?;
        let mut plot = LinePlot::new(
            format!(
                "Round trip of one exchange ({:?} placement, n = {})",
                a.placement, a.samples
            ),
            "round-trip time (µs)",
            "fraction of round trips slower",
        )
        .log(true, true)
        .legend_at(Legend::UpperRight);
        for (m, d) in &dists {
            let (x, y) = tail(d);
            let s = Series::new(*m, x, y);
            plot = plot.with_series(if m.starts_with("raw") { s.dashed() } else { s });
        }
        plot.write_both(out, "latency")
            .map_err(|e| anyhow!("writing the latency plot: {e}"))?;
    }
    if a.json {
        println!("{report}");
    } else {
        println!(
            "placement: {:?} (measuring end on CPU {}, echoing end on CPU {}); 64-byte payloads; every mode across two processes; load average {}",
            a.placement,
            a.placement.cpu(0).map_or("any".into(), |c| c.to_string()),
            a.placement.cpu(1).map_or("any".into(), |c| c.to_string()),
            load_before.as_deref().unwrap_or("?")
        );
        for (m, d) in &dists {
            print_summary(m, &d.summary);
        }
        println!(
            "the Smith law's step in-process (hot, mean of {} steps): {:.3} µs; loop_poll − raw_poll = {:.3} µs",
            a.samples.max(MIN_LAW_STEPS),
            law_step_us,
            get("loop_poll").p50_us - get("raw_poll").p50_us
        );
        if a.placement != Placement::Split {
            println!(
                "note: busy polling needs the two ends on separate cores (--placement split); the poll figures here measure the scheduler"
            );
        }
        let verdict = |ok: bool| if ok { "met" } else { "NOT met" };
        println!(
            "loop_poll / raw_poll   = {poll_ratio:.2} (goal ≤ {GOAL_LOOP_OVER_RAW}: {})",
            verdict(poll_ratio <= GOAL_LOOP_OVER_RAW)
        );
        println!(
            "loop_event / raw_event = {event_ratio:.2} (goal ≤ {GOAL_LOOP_OVER_RAW}: {})",
            verdict(event_ratio <= GOAL_LOOP_OVER_RAW)
        );
        println!(
            "uds / loop_poll        = {uds_ratio:.2} (goal ≥ {GOAL_UDS_OVER_POLL}: {})",
            verdict(uds_ratio >= GOAL_UDS_OVER_POLL)
        );
        if let Some(out) = &a.out {
            println!(
                "wrote {}/latency.json, latency.svg, latency.csv",
                out.display()
            );
        }
    }
    Ok(())
}

/// Refuse a placement this machine cannot give (pinning to a missing CPU).
fn check_cpus(placement: Placement) -> Result<(), Failure> {
    let cpus = std::thread::available_parallelism().map_or(1, |n| n.get());
    let needed = [placement.cpu(0), placement.cpu(1)]
        .into_iter()
        .flatten()
        .max()
        .map_or(0, |c| c + 1);
    if needed > cpus {
        return Err(Failure::Invalid(format!(
            "--placement {placement:?} needs {needed} CPUs, this process may use {cpus} (use --placement same or none)"
        )));
    }
    Ok(())
}

/// Fewest steps over which the law's mean step time is taken.
const MIN_LAW_STEPS: usize = 10_000;

/// The mean time of one step of the bench design's law (controller-core's
/// runtime from the same generated coefficient set the controller process
/// uses), stepped back to back in-process: the part of the loop's round trip
/// that is the control law itself.
fn law_step_mean_us(steps: usize) -> Result<f64, Failure> {
    let design = Design::from_toml_str(bench_design_text()?)
        .map_err(|e| Failure::Other(anyhow!("{BENCH_DESIGN}: {e}")))?;
    let generated = hinf::deploy::generate_design(&design)
        .map_err(|e| Failure::Other(anyhow!("{BENCH_DESIGN}: {e}")))?;
    let mut law = RuntimeLaw::new(&generated.set)
        .map_err(|e| Failure::Other(anyhow!("building the runtime: {e:?}")))?;
    let steps = steps.max(MIN_LAW_STEPS);
    let r = design.sim.reference;
    let t0 = Instant::now();
    for k in 0..steps {
        let y = r * (1.0 - 1.0 / (1.0 + k as f64 * design.deploy.discrete.ts));
        std::hint::black_box(law.step(r, std::hint::black_box(y)));
    }
    Ok(t0.elapsed().as_secs_f64() * 1e6 / steps as f64)
}

/// The bench design discretised for a loop at `rate_hz`.
fn periodic_design(rate_hz: f64) -> Result<Design, Failure> {
    let mut d = Design::from_toml_str(bench_design_text()?)
        .map_err(|e| Failure::Other(anyhow!("{BENCH_DESIGN}: {e}")))?;
    d.deploy.discrete.ts = 1.0 / rate_hz;
    Ok(d)
}

fn run_periodic(a: PeriodicArgs) -> CmdResult {
    if !(a.rate.is_finite() && a.rate > 0.0) {
        return Err(Failure::Invalid(format!("--rate {} must be > 0", a.rate)));
    }
    if !(a.seconds.is_finite() && a.seconds > 0.0) {
        return Err(Failure::Invalid(format!(
            "--seconds {} must be > 0",
            a.seconds
        )));
    }
    if !wire_priority_ok(a.rt_priority) {
        return Err(Failure::Invalid(format!(
            "--rt-priority {} must be in 1..=99",
            a.rt_priority
        )));
    }
    check_cpus(Placement::Split)?;
    let plant_bin = sibling("plant-sim")?;
    let ctl_bin = sibling("controller-node")?;
    let periods = (a.rate * a.seconds).ceil() as u64;
    let ts = 1.0 / a.rate;
    let design = periodic_design(a.rate)?;
    let generated = hinf::deploy::generate_design(&design)
        .map_err(|e| Failure::Invalid(format!("{BENCH_DESIGN} at ts = {ts} s: {e}")))?;
    let dir = scratch()?;
    let design_file = dir.join(format!("{BENCH_DESIGN}.toml"));
    std::fs::write(&design_file, bench_design_text()?)
        .with_context(|| format!("writing {}", design_file.display()))?;
    let blob = dir.join("controller.bin");
    std::fs::write(&blob, &generated.blob)
        .with_context(|| format!("writing {}", blob.display()))?;
    let load_before = load_average();

    // 1. The realtime loop across processes, split over the two CPUs.
    let run = run_id("periodic");
    let run: RunId = run
        .parse()
        .map_err(|e: hinf_loop::run_id::InvalidRunId| Failure::Other(e.into()))?;
    let mut plant_args = PlantArgs::new(&design_file, run.clone());
    plant_args.ts = Some(ts);
    plant_args.mode = Pacing::Realtime;
    plant_args.steps = Some(periods);
    plant_args.wake = a.wait;
    plant_args.latency = true;
    plant_args.rt_priority = Some(a.rt_priority);
    // Misses are what is measured here: never declare the controller lost.
    plant_args.controller_timeout = u32::MAX;
    let mut ctl_args = ControllerArgs::new(Law::Blob(blob.clone()), run);
    ctl_args.wake = a.wait;
    ctl_args.rt_priority = Some(a.rt_priority);
    ctl_args.plant_timeout_periods = (PERIODIC_PLANT_SILENCE_S * a.rate).max(1.5);
    let (plant_args, ctl_args) = (plant_args.to_args(), ctl_args.to_args());
    let plant = start(&plant_bin, &plant_args, Placement::Split.cpu(0))?;
    let ctl = start(&ctl_bin, &ctl_args, Placement::Split.cpu(1))?;
    let plant_events = finish("plant-sim", plant);
    let ctl_events = finish("controller-node", ctl);
    let plant_events = plant_events?;
    let ctl_events = ctl_events?;
    let _ = std::fs::remove_dir_all(&dir);
    let summary = plant_summary(&plant_events)?.clone();
    let wakeup = distribution(&summary.wakeup, "wake-up")?;
    let rtt = distribution(&summary.rtt, "round-trip")?;
    let fifo_plant = granted_fifo(&plant_events);
    let fifo_ctl = granted_fifo(&ctl_events);

    // 2. The controller's compute time per step: the same law (controller-core's
    //    runtime from the same coefficient set), stepped in-process at the same
    //    rate on absolute deadlines, so each step starts from cold caches as in the loop.
    let mut law = RuntimeLaw::new(&generated.set)
        .map_err(|e| Failure::Other(anyhow!("building the runtime: {e:?}")))?;
    let r = design.sim.reference;
    let in_process = latency::periodic(a.rate, periods, |k| {
        // A measured output near the reference, moving, so the law does real work.
        let y = r * (1.0 - 1.0 / (1.0 + k as f64 * ts));
        std::hint::black_box(law.step(r, y));
    });
    let fifo_error = (!in_process.sched_fifo.granted)
        .then(|| in_process.sched_fifo.error.clone())
        .flatten();

    let report = json!({
        "rate_hz": a.rate,
        "seconds": a.seconds,
        "periods": periods,
        "design": BENCH_DESIGN,
        "format": format!("{:?}", generated.set.format),
        "wait": a.wait.as_str(),
        "load_average": load_before,
        "loop": {
            "what": "plant-sim realtime (CPU 0) with controller-node (CPU 1) across processes",
            "wakeup": wakeup.summary,
            "round_trip": rtt.summary,
            "deadline_misses": summary.deadline_misses,
            "overruns": summary.overruns,
            "behind_schedule": summary.behind_schedule,
            "answered": summary.answered,
            "samples": summary.samples,
            "sched_fifo": { "plant": fifo_plant, "controller": fifo_ctl },
        },
        "compute": {
            "what": "controller-core step of the same coefficient set, in-process at the same rate",
            "step": in_process.compute,
            "wakeup": in_process.wakeup,
            "deadline_misses": in_process.deadline_misses,
        },
        "sched_fifo": {
            "priority": a.rt_priority,
            "granted": fifo_plant && fifo_ctl && in_process.sched_fifo.granted,
            "error": fifo_error,
        },
    });
    if a.json {
        println!("{report}");
    } else {
        println!(
            "periodic loop at {} Hz for {periods} periods ({BENCH_DESIGN}, {:?}, {} wake-ups); load average {}",
            a.rate,
            generated.set.format,
            a.wait.as_str(),
            load_before.as_deref().unwrap_or("?")
        );
        println!(
            "SCHED_FIFO at priority {}: {}",
            a.rt_priority,
            if report["sched_fifo"]["granted"] == true {
                "granted".to_string()
            } else {
                format!("refused ({})", fifo_error.as_deref().unwrap_or("?"))
            }
        );
        println!("across processes (plant on CPU 0, controller on CPU 1):");
        print_summary("  wake-up", &wakeup.summary);
        print_summary("  round trip", &rtt.summary);
        println!(
            "  deadline misses: {} of {} periods (overruns {}; periods started behind schedule, not in the wake-ups: {})",
            summary.deadline_misses, summary.samples, summary.overruns, summary.behind_schedule
        );
        println!("controller step in-process at the same rate:");
        print_summary("  compute", &in_process.compute);
        print_summary("  wake-up", &in_process.wakeup);
        println!("  deadline misses: {}", in_process.deadline_misses);
    }
    Ok(())
}

/// The SCHED_FIFO priorities Linux accepts.
fn wire_priority_ok(p: i32) -> bool {
    (1..=99).contains(&p)
}

/// Runs of the synthesis timed at least, whatever `--seconds` says.
const MIN_SYNTH_RUNS: usize = 21;

fn run_synth(a: SynthArgs) -> CmdResult {
    let designs: Vec<Design> = match &a.file {
        Some(path) => vec![Design::load(path).map_err(|e| Failure::Invalid(e.to_string()))?],
        None => vec![
            hinf::design::builtin::design_i(),
            hinf::design::builtin::design_ii(),
        ],
    };
    let mut rows = Vec::new();
    for d in &designs {
        // One untimed run to fail early (and warm caches).
        hinf::synthesis::synthesize(&d.problem)
            .map_err(|e| Failure::Invalid(format!("{}: {e}", d.name)))?;
        let mut times_us = Vec::new();
        let t_start = Instant::now();
        while times_us.len() < MIN_SYNTH_RUNS || t_start.elapsed().as_secs_f64() < a.seconds {
            let t0 = Instant::now();
            let s = hinf::synthesis::synthesize(&d.problem);
            let dt = t0.elapsed();
            std::hint::black_box(&s);
            times_us.push(dt.as_secs_f64() * 1e6);
        }
        times_us.sort_by(f64::total_cmp);
        let median = times_us[times_us.len() / 2];
        rows.push(json!({
            "name": d.name,
            "median_us": median,
            "min_us": times_us[0],
            "runs": times_us.len(),
        }));
    }
    if a.json {
        println!("{}", json!({ "designs": rows }));
    } else {
        for r in &rows {
            println!(
                "{:<12} median {:>9.1} µs  min {:>9.1} µs  ({} runs)",
                r["name"].as_str().unwrap_or("?"),
                r["median_us"].as_f64().unwrap_or(f64::NAN),
                r["min_us"].as_f64().unwrap_or(f64::NAN),
                r["runs"]
            );
        }
    }
    Ok(())
}
