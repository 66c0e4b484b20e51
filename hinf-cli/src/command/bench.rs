//! `hinf bench`: the loop's OS benchmarks, run by the sibling binary
//! `loopbench`, and the synthesis time.
//!
//! `hinf bench loop|periodic` start `loopbench loop|periodic` with the same
//! arguments (`hinf_loop::bench`'s command lines) and pass its output
//! through; `bench loop --out DIR` then draws `latency.svg` from the typed
//! report loopbench wrote there. `hinf` never links iceoryx2: the measuring
//! code, its processes and the raw iceoryx2 baseline are loopbench's.
//! `bench synth` measures here, in-process.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use anyhow::anyhow;
use clap::{Args, Subcommand};
use serde_json::json;

use crate::present::plot::{Legend, LinePlot, Series};
use crate::{CmdResult, Failure};
use hinf::design::Design;
use hinf_loop::bench::{LoopBenchArgs, LoopReport, PeriodicBenchArgs, SVG_FILE};
use hinf_loop::latency::LatencyDistribution;
use hinf_loop::launch::{self, Launch};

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
    /// Round-trip time of one control exchange against raw iceoryx2, UDS and UDP, in alternating rounds (runs `loopbench loop`).
    Loop(LoopBenchArgs),
    /// A cyclictest-style realtime loop: wake-up latency, compute time, deadline misses (runs `loopbench periodic`).
    Periodic(PeriodicBenchArgs),
    /// Synthesis time per design, median over many runs.
    Synth(SynthArgs),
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
        Which::Periodic(a) => {
            a.check().map_err(Failure::Invalid)?;
            loopbench(PeriodicBenchArgs::SUBCOMMAND, a.to_args())
        }
        Which::Synth(a) => run_synth(a),
    }
}

/// Longest `hinf` waits for `loopbench` (which bounds each of its own
/// children; this only stops waiting on a loopbench that hangs itself).
const LOOPBENCH_HANG_GUARD: Duration = Duration::from_secs(24 * 3600);

/// The exit status of `loopbench` for invalid input.
const LOOPBENCH_INVALID: i32 = 2;

/// Run `loopbench` with `args` (its subcommand first), its stdout and stderr
/// passed through.
fn loopbench(subcommand: &str, args: Vec<String>) -> CmdResult {
    let path = launch::sibling("loopbench").map_err(|e| Failure::Other(e.into()))?;
    let mut child = Launch::new("loopbench", path, args)
        .passing_stdout()
        .spawn()
        .map_err(|e| Failure::Other(e.into()))?;
    let status = child
        .wait_exit(LOOPBENCH_HANG_GUARD)
        .map_err(|e| Failure::Other(e.into()))?;
    match status.code() {
        Some(0) => Ok(()),
        Some(LOOPBENCH_INVALID) => Err(Failure::Invalid(format!(
            "loopbench {subcommand} refused its input (its message is above)"
        ))),
        _ => Err(Failure::Other(anyhow!(
            "loopbench {subcommand} failed ({status})"
        ))),
    }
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

/// The tail plot of every mode's pooled round trips.
fn latency_plot(r: &LoopReport) -> LinePlot {
    let mut plot = LinePlot::new(
        format!(
            "Round trip of one exchange ({} placement, {} rounds × {} round trips, pooled)",
            r.placement, r.rounds, r.samples_per_round
        ),
        "round-trip time (µs)",
        "fraction of round trips slower",
    )
    .log(true, true)
    .legend_at(Legend::UpperRight);
    for m in &r.modes {
        let (x, y) = tail(&m.pooled);
        let s = Series::new(m.mode.as_str(), x, y);
        plot = plot.with_series(if m.mode.is_raw() { s.dashed() } else { s });
    }
    plot
}

fn run_loop(a: LoopBenchArgs) -> CmdResult {
    a.check().map_err(Failure::Invalid)?;
    loopbench(LoopBenchArgs::SUBCOMMAND, a.to_args())?;
    if let Some(out) = &a.out {
        let report = LoopReport::read(out).map_err(|e| Failure::Other(e.into()))?;
        let path = out.join(SVG_FILE);
        latency_plot(&report)
            .write_svg(&path)
            .map_err(|e| anyhow!("writing the latency plot: {e}"))?;
        if !a.json {
            println!("wrote {}", path.display());
        }
    }
    Ok(())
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
