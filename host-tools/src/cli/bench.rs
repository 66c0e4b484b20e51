//! `hinf bench`: loop latency against its baselines, periodic wake-up
//! jitter, and the synthesis time.
//!
//! These are measurements, printed with medians and ratios against baselines
//! measured in the same run; nothing here asserts a speed.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::Context;
use clap::{Args, Subcommand};
use serde_json::json;

use super::{CmdResult, Failure};
use crate::design::Design;
use crate::latency::{self, LatencySummary, Placement};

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
    /// A cyclictest-style periodic loop: wake-up latency, compute time, deadline misses.
    Periodic(PeriodicArgs),
    /// Synthesis time per design, median over many runs.
    Synth(SynthArgs),
}

/// Arguments of `hinf bench loop`.
#[derive(Debug, Args)]
pub struct LoopArgs {
    /// Round trips recorded per mode (after a warm-up).
    #[arg(long, default_value_t = 100_000)]
    pub samples: usize,
    /// CPU placement of the two ends (busy polling needs `split`).
    #[arg(long, value_enum, default_value_t = Placement::Split)]
    pub placement: Placement,
    /// Print the JSON report on stdout.
    #[arg(long)]
    pub json: bool,
    /// Write `latency.json` and `latency.svg` here.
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
    /// Print the JSON report on stdout.
    #[arg(long)]
    pub json: bool,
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
    }
}

fn print_summary(name: &str, s: &LatencySummary) {
    println!(
        "{name:<12} p50 {:>8.2} µs  p90 {:>8.2}  p99 {:>8.2}  p99.9 {:>8.2}  max {:>9.1}  (n = {})",
        s.p50_us, s.p90_us, s.p99_us, s.p999_us, s.max_us, s.samples
    );
}

fn run_loop(a: LoopArgs) -> CmdResult {
    if a.samples == 0 {
        return Err(Failure::Invalid("--samples must be at least 1".into()));
    }
    let uds = latency::uds_pingpong(a.samples, a.placement).context("UDS ping-pong")?;
    let udp = latency::udp_pingpong(a.samples, a.placement).context("UDP ping-pong")?;
    let modes = json!({
        "uds": uds.summary(),
        "udp": udp.summary(),
    });
    let report = json!({
        "placement": a.placement,
        "payload_bytes": latency::PAYLOAD_BYTES,
        "modes": modes,
    });
    if let Some(dir) = &a.out {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        let path = dir.join("latency.json");
        std::fs::write(&path, serde_json::to_string_pretty(&report).context("JSON")?)
            .with_context(|| format!("writing {}", path.display()))?;
    }
    if a.json {
        println!("{report}");
    } else {
        println!("placement: {:?}", a.placement);
        print_summary("uds", &uds.summary());
        print_summary("udp", &udp.summary());
    }
    Ok(())
}

fn run_periodic(a: PeriodicArgs) -> CmdResult {
    if !(a.rate.is_finite() && a.rate > 0.0) {
        return Err(Failure::Invalid(format!("--rate {} must be > 0", a.rate)));
    }
    if !(a.seconds.is_finite() && a.seconds > 0.0) {
        return Err(Failure::Invalid(format!("--seconds {} must be > 0", a.seconds)));
    }
    let periods = (a.rate * a.seconds).ceil() as u64;
    let report = latency::periodic(a.rate, periods, |_| {});
    if a.json {
        println!("{}", serde_json::to_string(&report).context("JSON")?);
    } else {
        println!(
            "periodic loop at {} Hz for {} periods; SCHED_FIFO {}",
            a.rate,
            periods,
            if report.sched_fifo.granted {
                "granted".to_string()
            } else {
                format!(
                    "refused ({})",
                    report.sched_fifo.error.as_deref().unwrap_or("?")
                )
            }
        );
        print_summary("wake-up", &report.wakeup);
        print_summary("compute", &report.compute);
        println!("deadline misses: {}", report.deadline_misses);
    }
    Ok(())
}

/// Runs of the synthesis timed at least, whatever `--seconds` says.
const MIN_SYNTH_RUNS: usize = 21;

fn run_synth(a: SynthArgs) -> CmdResult {
    let designs: Vec<Design> = match &a.file {
        Some(path) => vec![Design::load(path).map_err(|e| Failure::Invalid(e.to_string()))?],
        None => vec![crate::paper::design_i(), crate::paper::design_ii()],
    };
    let mut rows = Vec::new();
    for d in &designs {
        // One untimed run to fail early (and warm caches).
        crate::hinf::synthesize(d).map_err(|e| Failure::Invalid(format!("{}: {e}", d.name)))?;
        let mut times_us = Vec::new();
        let t_start = Instant::now();
        while times_us.len() < MIN_SYNTH_RUNS || t_start.elapsed().as_secs_f64() < a.seconds {
            let t0 = Instant::now();
            let s = crate::hinf::synthesize(d);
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

