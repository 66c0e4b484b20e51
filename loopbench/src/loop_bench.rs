//! `loopbench loop`: the round trip of one control exchange (y published → u
//! received by the plant) between the real `plant-sim` and `controller-node`
//! processes, against a raw iceoryx2 ping-pong, a UDS and a UDP ping-pong, all
//! two-process with a 64-byte payload.
//!
//! The modes run in rounds: every round runs every [`LoopMode`] for
//! `--samples` round trips, in [`LoopMode::order`] (flipped every round), so
//! that a drift of the shared machine's load weighs on every mode alike and a
//! ratio is taken between runs close in time. The report gives per mode the
//! median (and spread) of the per-round p50 and p99 and the rounds pooled;
//! per [`Ratio`] the median, min and max of the per-round ratios of p50.
//!
//! With `--link zenoh` the modes are [`LoopMode::LINK`]: the local loop
//! (events), the same loop through two domains and two tunnels as `hinf run
//! --link zenoh` sets it up, and `hinf-link-pingpong` (raw zenoh, the tunnels'
//! peer config) on a fresh loopback port per run.

use std::collections::HashMap;
use std::path::Path;
use std::time::Instant;

use anyhow::{Context, anyhow};
use hinf::sim::stepper::{ControlLaw, RuntimeLaw};
use hinf_loop::args::{ControllerArgs, Law, PlantArgs};
use hinf_loop::bench::{
    Bound, CSV_FILE, Cpus, Goal, LoadAverage, LoopBenchArgs, LoopMode, LoopReport, ModeReport,
    OverRounds, REPORT_FILE, Ratio, RatioReport,
};
use hinf_loop::deadline::Deadline;
use hinf_loop::event::Event;
use hinf_loop::latency::{LatencyDistribution, PAYLOAD_BYTES, Placement, WARMUP_ROUND_TRIPS};
use hinf_loop::launch::Launch;
use hinf_loop::link::{self, Domains, PINGPONG_READY, TUNNEL_READY_DEADLINE, Tunnels};
use hinf_loop::mode::Wait;

use crate::children::{
    CHILD_HANG_GUARD, distribution, finish, own_executable, plant_summary, run_id, scratch,
    sibling, start,
};
use crate::socket::{EchoArgs, SOCKET_PEER_TIMEOUT, SocketKind, socket_ping};
use crate::{BENCH_DESIGN, BenchResult, Failure, bench_design, bench_design_text, load_average};

/// Fewest steps over which the law's mean step time is taken.
const MIN_LAW_STEPS: usize = 10_000;

/// What every mode run of one benchmark shares.
struct Setup<'a> {
    /// The bench design written out for `plant-sim`.
    design_file: &'a Path,
    /// Scratch directory (socket paths).
    dir: &'a Path,
    /// Round trips recorded.
    samples: usize,
    /// Where the two ends run.
    placement: Placement,
}

/// The project's loop in lockstep: plant-sim (measuring) and controller-node
/// with the built-in Smith law, `samples` exchanges recorded.
fn loop_mode(s: &Setup, wake: Wait) -> anyhow::Result<LatencyDistribution> {
    let plant_bin = sibling("plant-sim")?;
    let ctl_bin = sibling("controller-node")?;
    let run = run_id(&format!("loop-{wake}"))?;
    // plant-sim records after LATENCY_WARMUP (= WARMUP_ROUND_TRIPS) exchanges.
    let steps = s.samples + WARMUP_ROUND_TRIPS;
    let mut plant_args = PlantArgs::new(s.design_file, run.clone());
    plant_args.steps = Some(steps as u64);
    plant_args.wake = wake;
    plant_args.latency = true;
    let mut ctl_args = ControllerArgs::new(Law::Builtin(BENCH_DESIGN.into()), run);
    ctl_args.wake = wake;
    let plant = start(&plant_bin, &plant_args.to_args(), s.placement.cpu(0))?;
    let ctl = start(&ctl_bin, &ctl_args.to_args(), s.placement.cpu(1))?;
    let plant_events = finish("plant-sim", plant);
    let ctl_events = finish("controller-node", ctl);
    let plant_events = plant_events?;
    ctl_events?;
    distribution(&plant_summary(&plant_events)?.rtt, "loop round-trip")
}

/// The controller's silence limit across the link, as `hinf run --link`
/// gives it (the controller cannot see the plant's process on another host).
const LINK_PLANT_TIMEOUT: Deadline = Deadline::Periods(10.0);

/// A child in the iceoryx2 domain `root`, pinned to `cpu`.
fn start_in(
    path: &Path,
    args: &[String],
    cpu: Option<usize>,
    root: &Path,
) -> anyhow::Result<hinf_loop::launch::Running> {
    let name = path
        .file_name()
        .map_or("child".into(), |n| n.to_string_lossy().into_owned());
    Ok(Launch::new(name, path, args.to_vec())
        .pinned(cpu)
        .with_env(link::ROOT_ENV, root.display().to_string())
        .spawn()?)
}

/// The loop (events, lockstep) across two domains and two tunnels, as
/// `hinf run --link zenoh` runs it: tunnels first, then the pair relayed.
fn tunnel_mode(s: &Setup) -> anyhow::Result<LatencyDistribution> {
    let plant_bin = sibling("plant-sim")?;
    let ctl_bin = sibling("controller-node")?;
    let run = run_id("tunnel")?;
    let domains = Domains::create(&run)?;
    let tunnels = Tunnels::start(&run, &domains)?;
    let steps = s.samples + WARMUP_ROUND_TRIPS;
    let mut plant_args = PlantArgs::new(s.design_file, run.clone());
    plant_args.steps = Some(steps as u64);
    plant_args.wake = Wait::Event;
    plant_args.latency = true;
    plant_args.relayed = true;
    let mut ctl_args = ControllerArgs::new(Law::Builtin(BENCH_DESIGN.into()), run);
    ctl_args.wake = Wait::Event;
    ctl_args.relayed = true;
    ctl_args.plant_timeout = Some(LINK_PLANT_TIMEOUT);
    let plant = start_in(
        &plant_bin,
        &plant_args.to_args(),
        s.placement.cpu(0),
        &domains.plant,
    )?;
    let ctl = start_in(
        &ctl_bin,
        &ctl_args.to_args(),
        s.placement.cpu(1),
        &domains.controller,
    )?;
    let plant_events = finish("plant-sim", plant);
    let ctl_events = finish("controller-node", ctl);
    let _bridged = tunnels.stop();
    drop(domains);
    let plant_events = plant_events?;
    ctl_events?;
    distribution(&plant_summary(&plant_events)?.rtt, "tunnel round-trip")
}

/// Raw zenoh: `hinf-link-pingpong echo` listening on a fresh loopback port
/// (pinned as the controller), `ping` connecting (pinned as the plant).
fn zenoh_mode(s: &Setup) -> anyhow::Result<LatencyDistribution> {
    let bin = link::pingpong_binary()?;
    let run = run_id("zenoh")?;
    let endpoint = format!("tcp/127.0.0.1:{}", link::free_loopback_port()?);
    let key = format!("hinf/bench/{run}");
    let mut echo = start(
        &bin,
        &[
            "echo".into(),
            format!("--listen={endpoint}"),
            format!("--key={key}"),
            "--loopback-only".into(),
        ],
        s.placement.cpu(1),
    )?;
    echo.wait_line("ready", TUNNEL_READY_DEADLINE, |l| {
        l.starts_with(PINGPONG_READY)
    })?;
    let ping = start(
        &bin,
        &[
            "ping".into(),
            format!("--connect={endpoint}"),
            format!("--key={key}"),
            "--loopback-only".into(),
            format!("--samples={}", s.samples),
            format!("--warmup={WARMUP_ROUND_TRIPS}"),
        ],
        s.placement.cpu(0),
    )?;
    let ping_events = finish("hinf-link-pingpong ping", ping);
    let echo_events = finish("hinf-link-pingpong echo", echo);
    let ping_events = ping_events?;
    echo_events?;
    ping_events
        .into_iter()
        .rev()
        .find_map(|e| match e {
            Event::Latency(d) => Some(d),
            _ => None,
        })
        .ok_or_else(|| anyhow!("hinf-link-pingpong: no latency"))
}

/// The raw iceoryx2 ping-pong: two `iox2-pingpong` processes.
fn raw_mode(s: &Setup, wake: Wait) -> anyhow::Result<LatencyDistribution> {
    let bin = sibling("iox2-pingpong")?;
    let run = run_id(&format!("raw-{wake}"))?.to_string();
    let common = ["--run-id", &run, "--wait", wake.as_str()].map(String::from);
    let mut echo_args = vec!["echo".to_string()];
    echo_args.extend(common.iter().cloned());
    let mut ping_args = vec!["ping".to_string()];
    ping_args.extend(common.iter().cloned());
    ping_args.extend([
        "--samples".into(),
        s.samples.to_string(),
        "--warmup".into(),
        WARMUP_ROUND_TRIPS.to_string(),
    ]);
    let echo = start(&bin, &echo_args, s.placement.cpu(1))?;
    let ping = start(&bin, &ping_args, s.placement.cpu(0))?;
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

/// A socket ping-pong across processes: `loopbench echo` as the peer.
fn socket_mode(s: &Setup, kind: SocketKind) -> anyhow::Result<LatencyDistribution> {
    let echo_path = s.dir.join(format!("{kind}-echo.sock"));
    let ping_path = s.dir.join(format!("{kind}-ping.sock"));
    let echo_args = EchoArgs {
        kind,
        path: echo_path.clone(),
    };
    let mut echo = start(&own_executable()?, &echo_args.to_args(), s.placement.cpu(1))?;
    let addr = match echo.wait_event("echo_ready", SOCKET_PEER_TIMEOUT, |e| {
        matches!(e, Event::EchoReady { .. })
    })? {
        Event::EchoReady { addr } => addr,
        other => return Err(anyhow!("loopbench echo: unexpected {}", other.name())),
    };
    // The measuring end on its own thread, pinned like the other modes' side 0
    // (the main thread stays unpinned, so later children are not constrained).
    let hist = std::thread::scope(|scope| {
        scope
            .spawn(|| {
                if let Some(cpu) = s.placement.cpu(0) {
                    hinf_loop::latency::pin_current_thread(cpu).context("pinning the pinger")?;
                }
                socket_ping(kind, &addr, &ping_path, WARMUP_ROUND_TRIPS, s.samples)
                    .with_context(|| format!("{kind} ping-pong"))
            })
            .join()
            .map_err(|_| anyhow!("the {kind} pinger panicked"))?
    });
    let status = echo.wait_exit(CHILD_HANG_GUARD)?;
    let hist = hist?;
    if !status.success() {
        return Err(anyhow!("loopbench echo failed ({status})"));
    }
    for p in [&echo_path, &ping_path] {
        let _ = std::fs::remove_file(p);
    }
    Ok(hist.distribution())
}

/// One run of one mode.
fn measure(s: &Setup, mode: LoopMode) -> anyhow::Result<LatencyDistribution> {
    match mode {
        LoopMode::LoopPoll => loop_mode(s, Wait::Poll),
        LoopMode::LoopEvent => loop_mode(s, Wait::Event),
        LoopMode::RawPoll => raw_mode(s, Wait::Poll),
        LoopMode::RawEvent => raw_mode(s, Wait::Event),
        LoopMode::Uds => socket_mode(s, SocketKind::Uds),
        LoopMode::Udp => socket_mode(s, SocketKind::Udp),
        LoopMode::Tunnel => tunnel_mode(s),
        LoopMode::RawZenoh => zenoh_mode(s),
    }
}

/// The mean time of one step of the bench design's law (controller-core's
/// runtime from the same generated coefficient set the controller process
/// uses), stepped back to back in-process: the part of the loop's round trip
/// that is the control law itself.
pub fn law_step_mean_us(steps: usize) -> anyhow::Result<f64> {
    /// Microseconds per second.
    const US_PER_S: f64 = 1e6;
    let design = bench_design()?;
    let generated =
        hinf::deploy::generate_design(&design).map_err(|e| anyhow!("{BENCH_DESIGN}: {e}"))?;
    let mut law =
        RuntimeLaw::new(&generated.set).map_err(|e| anyhow!("building the runtime: {e:?}"))?;
    let r = design.sim.reference;
    let t0 = Instant::now();
    for k in 0..steps {
        // A measured output approaching the reference, so the law does real work.
        let y = r * (1.0 - 1.0 / (1.0 + k as f64 * design.deploy.discrete.ts));
        std::hint::black_box(law.step(r, std::hint::black_box(y)));
    }
    Ok(t0.elapsed().as_secs_f64() * US_PER_S / steps as f64)
}

/// The report's figures of `modes` and `ratios` from the distributions
/// measured: `rounds[mode]` holds the mode's distribution of each round, in
/// round order.
pub fn summarise(
    rounds: &HashMap<LoopMode, Vec<LatencyDistribution>>,
    modes: &[LoopMode],
    ratios: &[Ratio],
) -> (Vec<ModeReport>, Vec<RatioReport>) {
    let empty = Vec::new();
    let of = |m: LoopMode| rounds.get(&m).unwrap_or(&empty);
    let modes: Vec<ModeReport> = modes
        .iter()
        .map(|&mode| {
            let ds = of(mode);
            let p50: Vec<f64> = ds.iter().map(|d| d.summary.p50_us).collect();
            let p99: Vec<f64> = ds.iter().map(|d| d.summary.p99_us).collect();
            ModeReport {
                mode,
                p50_us: OverRounds::of(&p50),
                p99_us: OverRounds::of(&p99),
                rounds: ds.iter().map(|d| d.summary.clone()).collect(),
                pooled: crate::pool::pool(ds),
            }
        })
        .collect();
    let ratios = ratios
        .iter()
        .map(|&ratio| {
            let per_round: Vec<f64> = of(ratio.numerator())
                .iter()
                .zip(of(ratio.denominator()))
                .map(|(n, d)| n.summary.p50_us / d.summary.p50_us)
                .collect();
            let of_p50 = OverRounds::of(&per_round);
            RatioReport {
                ratio,
                numerator: ratio.numerator(),
                denominator: ratio.denominator(),
                goal: Goal::judge(ratio, of_p50.median),
                of_p50,
                per_round,
            }
        })
        .collect();
    (modes, ratios)
}

/// The caveat of a placement that does not give busy polling its own cores.
const SHARED_CORE_NOTE: &str = "busy polling needs the two ends on separate cores (placement split): the poll figures measure the scheduler";

/// Run the benchmark: every mode in `a.rounds` alternating rounds. Progress
/// goes to stderr when `progress`.
pub fn run(a: &LoopBenchArgs, progress: bool) -> BenchResult<LoopReport> {
    a.check().map_err(Failure::Invalid)?;
    // Check every binary before measuring anything.
    let own: &[&str] = match a.link {
        None => &["plant-sim", "controller-node", "iox2-pingpong"],
        Some(_) => &["plant-sim", "controller-node"],
    };
    for b in own {
        sibling(b)?;
    }
    if a.link.is_some() {
        link::tunnel_binary().map_err(anyhow::Error::from)?;
        link::pingpong_binary().map_err(anyhow::Error::from)?;
    }
    let dir = scratch()?;
    let design_file = dir.join(format!("{BENCH_DESIGN}.toml"));
    std::fs::write(&design_file, bench_design_text()?)
        .with_context(|| format!("writing {}", design_file.display()))?;
    let setup = Setup {
        design_file: &design_file,
        dir: &dir,
        samples: a.samples,
        placement: a.placement,
    };
    let before = load_average();
    let mut rounds: HashMap<LoopMode, Vec<LatencyDistribution>> = HashMap::new();
    for round in 0..a.rounds {
        for mode in LoopMode::order_of(a.modes(), round) {
            if progress {
                eprintln!("loopbench loop: round {}/{}: {mode} …", round + 1, a.rounds);
            }
            let d = measure(&setup, mode)
                .with_context(|| format!("round {}, mode {mode}", round + 1))?;
            rounds.entry(mode).or_default().push(d);
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
    let after = load_average();
    let law_steps = a.samples.max(MIN_LAW_STEPS);
    let law_step_mean_us = law_step_mean_us(law_steps)?;
    let (modes, ratios) = summarise(&rounds, a.modes(), a.ratios());
    Ok(LoopReport {
        placement: a.placement,
        cpus: Cpus {
            measuring_end: a.placement.cpu(0),
            echoing_end: a.placement.cpu(1),
        },
        design: BENCH_DESIGN.into(),
        // Across the link every mode carries the loop's own messages.
        payload_bytes: match a.link {
            None => PAYLOAD_BYTES,
            Some(_) => std::mem::size_of::<hinf_wire::Measurement>(),
        },
        rounds: a.rounds,
        samples_per_round: a.samples,
        note: (a.placement != Placement::Split).then(|| SHARED_CORE_NOTE.into()),
        load_average: LoadAverage { before, after },
        modes,
        ratios,
        law_step_mean_us,
        law_steps,
        link: a.link,
    })
}

fn cpu_name(cpu: Option<usize>) -> String {
    cpu.map_or("any".into(), |c| c.to_string())
}

/// The report as the printed table.
pub fn table(r: &LoopReport) -> String {
    let mut t = format!(
        "placement {} (measuring end on CPU {}, echoing end on CPU {}); {}-byte payloads; every mode across two processes\n",
        r.placement,
        cpu_name(r.cpus.measuring_end),
        cpu_name(r.cpus.echoing_end),
        r.payload_bytes,
    );
    t += &format!(
        "{} rounds of {} round trips per mode, the order flipped every round; load average {} before, {} after\n\n",
        r.rounds,
        r.samples_per_round,
        r.load_average.before.as_deref().unwrap_or("?"),
        r.load_average.after.as_deref().unwrap_or("?"),
    );
    t += &format!(
        "{:<12} {:>8} {:^21}   {:>8} {:^21}   {:>12} {:>9} {:>9}\n",
        "mode",
        "p50 µs",
        "(rounds min … max)",
        "p99 µs",
        "(rounds min … max)",
        "pooled p99.9",
        "max µs",
        "n"
    );
    for m in &r.modes {
        t += &format!(
            "{:<12} {:>8.2} ({:>8.2} … {:>8.2})   {:>8.2} ({:>8.2} … {:>8.2})   {:>12.2} {:>9.1} {:>9}\n",
            m.mode.as_str(),
            m.p50_us.median,
            m.p50_us.min,
            m.p50_us.max,
            m.p99_us.median,
            m.p99_us.min,
            m.p99_us.max,
            m.pooled.summary.p999_us,
            m.pooled.summary.max_us,
            m.pooled.summary.samples,
        );
    }
    t += &format!(
        "\n{:<26} {:>7} {:>7} {:>7}   goal\n",
        "ratio of p50 per round", "median", "min", "max"
    );
    for q in &r.ratios {
        let goal = match q.goal {
            Some(g) => format!(
                "{} {}: {}",
                match g.bound {
                    Bound::AtMost => "≤",
                    Bound::AtLeast => "≥",
                },
                g.value,
                if g.met { "met" } else { "NOT met" }
            ),
            None => "–".into(),
        };
        t += &format!(
            "{:<26} {:>7.2} {:>7.2} {:>7.2}   {goal}\n",
            format!("{} / {}", q.numerator, q.denominator),
            q.of_p50.median,
            q.of_p50.min,
            q.of_p50.max,
        );
    }
    let median_p50 = |m| r.mode(m).map_or(f64::NAN, |m| m.p50_us.median);
    if r.link.is_some() {
        t += &format!(
            "\ntunnel − raw_zenoh (median p50s) = {:.1} µs: the two tunnels' own cost per round trip\n",
            median_p50(LoopMode::Tunnel) - median_p50(LoopMode::RawZenoh),
        );
        return t;
    }
    t += &format!(
        "\nthe Smith law's step in-process (hot, mean of {} steps): {:.3} µs; loop_poll − raw_poll (median p50s) = {:.3} µs\n",
        r.law_steps,
        r.law_step_mean_us,
        median_p50(LoopMode::LoopPoll) - median_p50(LoopMode::RawPoll),
    );
    if let Some(note) = &r.note {
        t += &format!("note: {note}\n");
    }
    t
}

/// The pooled CDF of every mode, long form: `mode,round_trip_us,fraction_at_or_below`.
pub fn csv(r: &LoopReport) -> String {
    let mut out = String::from("mode,round_trip_us,fraction_at_or_below\n");
    for m in &r.modes {
        for (us, q) in &m.pooled.cdf {
            out += &format!("{},{us},{q}\n", m.mode);
        }
    }
    out
}

/// Write `DIR/latency.json` and `DIR/latency.csv`.
pub fn write_out(r: &LoopReport, dir: &Path) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let json = dir.join(REPORT_FILE);
    std::fs::write(
        &json,
        serde_json::to_string_pretty(r).context("JSON")? + "\n",
    )
    .with_context(|| format!("writing {}", json.display()))?;
    let path = dir.join(CSV_FILE);
    std::fs::write(&path, csv(r)).with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}

/// `loopbench loop`: measure, then print the table (or the JSON report) and
/// write the files.
pub fn main(a: &LoopBenchArgs) -> BenchResult<()> {
    let report = run(a, !a.json)?;
    if let Some(out) = &a.out {
        write_out(&report, out)?;
    }
    if a.json {
        println!("{}", serde_json::to_string(&report).context("JSON")?);
    } else {
        print!("{}", table(&report));
        if let Some(out) = &a.out {
            println!("wrote {}/{REPORT_FILE}, {CSV_FILE}", out.display());
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use hinf_loop::latency::LatencyHistogram;

    /// Round trips of a fake mode whose median is `us` µs.
    fn fake(us: f64) -> LatencyDistribution {
        const NS_PER_US: f64 = 1e3;
        let mut h = LatencyHistogram::new();
        for i in 0..1_000u64 {
            h.record_ns((us * NS_PER_US) as u64 + i % 10);
        }
        h.distribution()
    }

    #[test]
    fn ratios_are_taken_round_by_round() {
        // Round 2 is slow for everyone: the per-round ratios stay 2, 1, 40.
        let rounds: HashMap<LoopMode, Vec<LatencyDistribution>> = LoopMode::ALL
            .iter()
            .map(|&m| {
                let base = match m {
                    LoopMode::LoopPoll => 2.0,
                    LoopMode::RawPoll => 1.0,
                    LoopMode::LoopEvent | LoopMode::RawEvent => 50.0,
                    LoopMode::Uds | LoopMode::Udp => 80.0,
                    LoopMode::Tunnel | LoopMode::RawZenoh => 500.0,
                };
                (m, [1.0, 3.0, 1.0].map(|slow| fake(base * slow)).to_vec())
            })
            .collect();
        let (modes, ratios) = summarise(&rounds, &LoopMode::ALL, &Ratio::ALL);
        assert_eq!(modes.len(), LoopMode::ALL.len());
        let lp = &modes[0];
        assert_eq!(lp.mode, LoopMode::LoopPoll);
        assert_eq!(lp.rounds.len(), 3);
        assert_eq!(lp.pooled.summary.samples, 3_000);
        assert!((lp.p50_us.median - 2.0).abs() < 0.01, "{:?}", lp.p50_us);
        assert!((lp.p50_us.max - 6.0).abs() < 0.01, "{:?}", lp.p50_us);
        let poll = &ratios[0];
        assert_eq!(poll.ratio, Ratio::LoopPollOverRawPoll);
        assert_eq!(poll.per_round.len(), 3);
        assert!((poll.of_p50.median - 2.0).abs() < 0.01 && poll.of_p50.max < 2.01);
        assert_eq!(poll.goal.map(|g| g.met), Some(false));
        let events = &ratios[1];
        assert!((events.of_p50.median - 1.0).abs() < 0.01);
        assert_eq!(events.goal.map(|g| g.met), Some(true));
        assert!((ratios[2].of_p50.median - 40.0).abs() < 0.2);
        assert_eq!(ratios[3].goal, None);
    }
}
