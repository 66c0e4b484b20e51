//! `loopbench periodic`: the realtime loop across processes on absolute
//! deadlines (plant on CPU 0, controller on CPU 1; SCHED_FIFO when granted):
//! wake-up latency, round trip, deadline misses; then the law's compute time
//! per step, the same coefficient set stepped in-process at the same rate.

use anyhow::{Context, anyhow};
use hinf::design::Design;
use hinf::sim::stepper::{ControlLaw, RuntimeLaw};
use hinf_loop::args::{ControllerArgs, Law, PlantArgs};
use hinf_loop::bench::{
    FifoGranted, PeriodicBenchArgs, PeriodicCompute, PeriodicLoop, PeriodicReport, SchedFifoOutcome,
};
use hinf_loop::deadline::{Deadline, MAX_DEADLINE_S};
use hinf_loop::latency::LatencySummary;
use hinf_loop::mode::Mode as Pacing;

use crate::children::{
    distribution, finish, granted_fifo, plant_summary, run_id, scratch, sibling, start,
};
use crate::periodic::periodic;
use crate::{BENCH_DESIGN, BenchResult, Failure, bench_design, bench_design_text, load_average};

/// Silence after which the controller gives the plant up, s (stalls of a
/// loaded machine are measured as misses, not treated as a dead plant).
const PLANT_SILENCE_S: f64 = 5.0;

/// The bench design discretised for a loop at `rate_hz`.
fn periodic_design(rate_hz: f64) -> anyhow::Result<Design> {
    let mut d = bench_design()?;
    d.deploy.discrete.ts = 1.0 / rate_hz;
    Ok(d)
}

/// Run the benchmark.
pub fn run(a: &PeriodicBenchArgs) -> BenchResult<PeriodicReport> {
    a.check().map_err(Failure::Invalid)?;
    let placement = PeriodicBenchArgs::PLACEMENT;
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
    let run = run_id("periodic")?;
    let mut plant_args = PlantArgs::new(&design_file, run.clone());
    plant_args.ts = Some(ts);
    plant_args.mode = Pacing::Realtime;
    plant_args.steps = Some(periods);
    plant_args.wake = a.wait;
    plant_args.latency = true;
    plant_args.rt_priority = Some(a.rt_priority);
    // Misses are what is measured here: never declare the controller lost.
    plant_args.controller_timeout = Some(Deadline::Time(std::time::Duration::from_secs_f64(
        MAX_DEADLINE_S,
    )));
    let mut ctl_args = ControllerArgs::new(Law::Blob(blob.clone()), run);
    ctl_args.wake = a.wait;
    ctl_args.rt_priority = Some(a.rt_priority);
    ctl_args.plant_timeout = Some(Deadline::Time(std::time::Duration::from_secs_f64(
        PLANT_SILENCE_S,
    )));
    let plant = start(&plant_bin, &plant_args.to_args(), placement.cpu(0))?;
    let ctl = start(&ctl_bin, &ctl_args.to_args(), placement.cpu(1))?;
    let plant_events = finish("plant-sim", plant);
    let ctl_events = finish("controller-node", ctl);
    let plant_events = plant_events?;
    let ctl_events = ctl_events?;
    let _ = std::fs::remove_dir_all(&dir);
    let summary = plant_summary(&plant_events)?;
    let wakeup = distribution(&summary.wakeup, "wake-up")?;
    let rtt = distribution(&summary.rtt, "round-trip")?;
    let fifo = FifoGranted {
        plant: granted_fifo(&plant_events),
        controller: granted_fifo(&ctl_events),
    };

    // 2. The controller's compute time per step: the same law (controller-core's
    //    runtime from the same coefficient set), stepped in-process at the same
    //    rate on absolute deadlines, so each step starts from cold caches as in the loop.
    let mut law =
        RuntimeLaw::new(&generated.set).map_err(|e| anyhow!("building the runtime: {e:?}"))?;
    let r = design.sim.reference;
    let in_process = periodic(a.rate, periods, a.rt_priority, |k| {
        // A measured output near the reference, moving, so the law does real work.
        let y = r * (1.0 - 1.0 / (1.0 + k as f64 * ts));
        std::hint::black_box(law.step(r, y));
    });
    let fifo_error = (!in_process.sched_fifo.granted)
        .then(|| in_process.sched_fifo.error.clone())
        .flatten();
    Ok(PeriodicReport {
        rate_hz: a.rate,
        seconds: a.seconds,
        periods,
        design: BENCH_DESIGN.into(),
        format: format!("{:?}", generated.set.format),
        wait: a.wait,
        load_average: load_before,
        across_processes: PeriodicLoop {
            what: "plant-sim realtime (CPU 0) with controller-node (CPU 1) across processes".into(),
            wakeup: wakeup.summary,
            round_trip: rtt.summary,
            deadline_misses: summary.deadline_misses,
            overruns: summary.overruns,
            behind_schedule: summary.behind_schedule,
            answered: summary.answered,
            samples: summary.samples,
            sched_fifo: fifo,
        },
        compute: PeriodicCompute {
            what: "controller-core step of the same coefficient set, in-process at the same rate"
                .into(),
            step: in_process.compute,
            wakeup: in_process.wakeup,
            deadline_misses: in_process.deadline_misses,
        },
        sched_fifo: SchedFifoOutcome {
            priority: a.rt_priority,
            granted: fifo.plant && fifo.controller && in_process.sched_fifo.granted,
            error: fifo_error,
        },
    })
}

/// One line of percentiles.
pub fn summary_line(name: &str, s: &LatencySummary) -> String {
    format!(
        "{name:<12} p50 {:>8.2} µs  p90 {:>8.2}  p99 {:>8.2}  p99.9 {:>8.2}  max {:>9.1}  (n = {})",
        s.p50_us, s.p90_us, s.p99_us, s.p999_us, s.max_us, s.samples
    )
}

/// The report as printed.
pub fn text(r: &PeriodicReport) -> String {
    let lp = &r.across_processes;
    let mut t = format!(
        "periodic loop at {} Hz for {} periods ({}, {}, {} wake-ups); load average {}\n",
        r.rate_hz,
        r.periods,
        r.design,
        r.format,
        r.wait,
        r.load_average.as_deref().unwrap_or("?")
    );
    t += &format!(
        "SCHED_FIFO at priority {}: {}\n",
        r.sched_fifo.priority,
        if r.sched_fifo.granted {
            "granted".to_string()
        } else {
            format!(
                "refused ({})",
                r.sched_fifo.error.as_deref().unwrap_or("by a process")
            )
        }
    );
    t += "across processes (plant on CPU 0, controller on CPU 1):\n";
    t += &summary_line("  wake-up", &lp.wakeup);
    t += "\n";
    t += &summary_line("  round trip", &lp.round_trip);
    t += &format!(
        "\n  deadline misses: {} of {} periods (overruns {}; periods started behind schedule, not in the wake-ups: {})\n",
        lp.deadline_misses, lp.samples, lp.overruns, lp.behind_schedule
    );
    t += "controller step in-process at the same rate:\n";
    t += &summary_line("  compute", &r.compute.step);
    t += "\n";
    t += &summary_line("  wake-up", &r.compute.wakeup);
    t += &format!("\n  deadline misses: {}\n", r.compute.deadline_misses);
    t
}

/// `loopbench periodic`: measure, then print the text (or the JSON report).
pub fn main(a: &PeriodicBenchArgs) -> BenchResult<()> {
    let report = run(a)?;
    if a.json {
        println!("{}", serde_json::to_string(&report).context("JSON")?);
    } else {
        print!("{}", text(&report));
    }
    Ok(())
}
