//! The `plant-sim` process: the design's plant on iceoryx2.
//!
//! Reports go to stdout as JSON event lines (`ready`, `joined`,
//! `controller_lost`, `summary`, `error`), messages to stderr. Exit status:
//! 0 done, 2 invalid input, 3 controller lost or never came, 4 incompatible
//! controller, 1 anything else.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

use clap::Parser;
use hinf::design::Design;
use hinf::sim::plant::PlantOverrides;
use hinf_wire::report::emit;
use hinf_wire::transport::{RunId, WakeMode};
use plant_sim::{
    DEFAULT_CONTROLLER_TIMEOUT_PERIODS, DEFAULT_HELLO_TIMEOUT, DEFAULT_LOCKSTEP_TIMEOUT,
    DesignPlant, LoopPlant, Mode, PlantConfig, SafeActuation,
};
use serde_json::json;

/// Exit status for invalid input.
const EXIT_INVALID: u8 = 2;

/// The simulated plant B/A·e^(−sT1) with C/A noise, as a process on iceoryx2.
#[derive(Debug, Parser)]
#[command(name = "plant-sim", version, about)]
struct Args {
    /// The design file (plant, noise, load, reference, ts).
    #[arg(long)]
    design: PathBuf,
    /// The run id shared with the controller (part of the service names).
    #[arg(long)]
    run_id: RunId,
    /// lockstep (simulated time) or realtime (paced at ts).
    #[arg(long, default_value = "lockstep")]
    mode: Mode,
    /// Samples to run (default: the design's sim.t_end / ts).
    #[arg(long)]
    steps: Option<u64>,
    /// How to wait for u[k]: poll (busy) or event.
    #[arg(long = "wait", default_value = "event")]
    wake: WakeMode,
    /// Write the records (k,t,r,y,u,status) to this CSV file.
    #[arg(long)]
    records: Option<PathBuf>,
    /// The actuation without a valid answer: "hold" (the last u) or a value.
    #[arg(long, default_value = "hold")]
    safe: SafeActuation,
    /// Realtime: missed answers in a row after which the controller is declared lost.
    #[arg(long, default_value_t = DEFAULT_CONTROLLER_TIMEOUT_PERIODS)]
    controller_timeout: u32,
    /// Lockstep: ms without an answer after which the controller is declared lost.
    #[arg(long, default_value_t = DEFAULT_LOCKSTEP_TIMEOUT.as_millis() as u64)]
    lockstep_timeout_ms: u64,
    /// ms to wait for the first controller.
    #[arg(long, default_value_t = DEFAULT_HELLO_TIMEOUT.as_millis() as u64)]
    hello_timeout_ms: u64,
    /// The true delay T1, s (default: the design's plant.delay).
    #[arg(long)]
    delay: Option<f64>,
    /// Noise standard deviation (default: the design's sim.noise_std).
    #[arg(long)]
    noise_std: Option<f64>,
    /// Realtime: run under SCHED_FIFO at this priority (1–99; needs CAP_SYS_NICE).
    #[arg(long)]
    rt_priority: Option<i32>,
    /// Emit a `progress` event line every N samples.
    #[arg(long)]
    progress_every: Option<u64>,
    /// Noise seed (default: the design's sim.seed).
    #[arg(long)]
    seed: Option<u64>,
    /// Benchmark: report the round trip of every exchange (and, realtime,
    /// the wake-up lateness) in the summary (`hinf bench`).
    #[arg(long, hide = true)]
    latency: bool,
    /// Benchmark: run at this sample period, s, instead of the design's
    /// (the controller must be discretised at the same one).
    #[arg(long, hide = true)]
    ts: Option<f64>,
}

fn fail(code: u8, message: String) -> ExitCode {
    emit("error", json!({ "message": message, "exit_code": code }));
    eprintln!("plant-sim: {message}");
    ExitCode::from(code)
}

fn main() -> ExitCode {
    let args = Args::parse();
    let design = match Design::load(&args.design) {
        Ok(d) => d,
        Err(e) => {
            // The error names the file (and the line and column when known).
            return fail(EXIT_INVALID, format!("invalid design: {e}"));
        }
    };
    let overrides = PlantOverrides {
        delay: args.delay,
        noise_std: args.noise_std,
        seed: args.seed,
        ts: args.ts,
    };
    let mut plant = match DesignPlant::new(&design, &overrides) {
        Ok(p) => p,
        Err(e) => {
            return fail(
                EXIT_INVALID,
                format!("invalid plant in {}: {e}", args.design.display()),
            );
        }
    };
    if args.controller_timeout == 0 {
        return fail(
            EXIT_INVALID,
            "--controller-timeout must be at least 1 period".into(),
        );
    }
    let steps = args
        .steps
        .unwrap_or_else(|| (design.sim.t_end / plant.ts()).round() as u64);
    let cfg = PlantConfig {
        run: args.run_id,
        mode: args.mode,
        wake: args.wake,
        steps,
        safe: args.safe,
        controller_timeout_periods: args.controller_timeout,
        lockstep_timeout: Duration::from_millis(args.lockstep_timeout_ms),
        hello_timeout: Duration::from_millis(args.hello_timeout_ms),
        records: args.records,
        progress_every: args.progress_every,
        latency: args.latency,
    };
    if let Some(prio) = args.rt_priority {
        match hinf_wire::sched::set_realtime(prio) {
            Ok(()) => emit("realtime_scheduling", json!({ "priority": prio })),
            Err(e) => eprintln!("plant-sim: warning: {e}; running without real-time scheduling"),
        }
    }
    match plant_sim::run(&cfg, &mut plant) {
        Ok(summary) => {
            emit(
                "summary",
                serde_json::to_value(&summary).unwrap_or_default(),
            );
            ExitCode::SUCCESS
        }
        Err(e) => fail(e.exit_code(), e.to_string()),
    }
}
