//! The `controller-node` process: controller-core on iceoryx2.
//!
//! Reports go to stdout as JSON event lines (`ready`, `joined`, `plant_lost`,
//! `dropped`, `summary`, `error`), messages to stderr. Exit status: 0 the
//! plant ended the run, 2 invalid input (design name, blob), 3 plant lost or
//! never came, 4 incompatible plant, 1 anything else.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

use clap::Parser;
use controller_core::CoefficientSet;
use controller_node::exchange::{
    self, ControllerConfig, DEFAULT_HELLO_TIMEOUT, DEFAULT_LOCKSTEP_TIMEOUT,
    DEFAULT_PLANT_TIMEOUT_PERIODS, OnPlantLost,
};
use controller_node::law::{self, Law, LawError};
use hinf_wire::report::emit;
use hinf_wire::transport::{RunId, WakeMode};
use serde_json::json;

/// Exit status for invalid input.
const EXIT_INVALID: u8 = 2;

/// The controller process: takes y[k], steps controller-core, publishes u[k].
#[derive(Debug, Parser)]
#[command(name = "controller-node", version, about)]
struct Args {
    /// A built-in coefficient set, by design name (see --list).
    #[arg(long, conflicts_with = "blob", required_unless_present_any = ["blob", "list"])]
    design: Option<String>,
    /// A coefficient blob file (from `hinf codegen`).
    #[arg(long)]
    blob: Option<PathBuf>,
    /// List the built-in coefficient sets and exit.
    #[arg(long)]
    list: bool,
    /// The run id shared with the plant (part of the service names).
    #[arg(long, required_unless_present = "list")]
    run_id: Option<RunId>,
    /// How to wait for y[k]: poll (busy) or event.
    #[arg(long = "wait", default_value = "event")]
    wake: WakeMode,
    /// When the plant goes silent: exit (status 3) or wait for a new plant.
    #[arg(long, default_value = "exit")]
    on_plant_lost: OnPlantLost,
    /// Realtime: periods of silence after the last measurement that mean the plant is gone.
    #[arg(long, default_value_t = DEFAULT_PLANT_TIMEOUT_PERIODS)]
    plant_timeout_periods: f64,
    /// Lockstep: ms of silence that mean the plant is gone.
    #[arg(long, default_value_t = DEFAULT_LOCKSTEP_TIMEOUT.as_millis() as u64)]
    lockstep_timeout_ms: u64,
    /// Run under SCHED_FIFO at this priority (1–99; needs CAP_SYS_NICE).
    #[arg(long)]
    rt_priority: Option<i32>,
    /// ms to look for a plant before giving up.
    #[arg(long, default_value_t = DEFAULT_HELLO_TIMEOUT.as_millis() as u64)]
    hello_timeout_ms: u64,
}

fn fail(code: u8, message: String) -> ExitCode {
    emit("error", json!({ "message": message, "exit_code": code }));
    eprintln!("controller-node: {message}");
    ExitCode::from(code)
}

fn main() -> ExitCode {
    let args = Args::parse();
    if args.list {
        for name in builtin_names() {
            println!("{name}");
        }
        return ExitCode::SUCCESS;
    }
    let law = match (&args.design, &args.blob) {
        (Some(name), _) => builtin(name)
            .and_then(law::from_set)
            .map_err(|e| e.to_string()),
        (None, Some(path)) => std::fs::read(path)
            .map_err(|e| format!("reading blob {}: {e}", path.display()))
            .and_then(|bytes| law::from_blob(&bytes).map_err(|e| e.to_string())),
        (None, None) => Err("give --design NAME or --blob FILE".to_string()),
    };
    let mut law: Box<dyn Law> = match law {
        Ok(l) => l,
        Err(e) => return fail(EXIT_INVALID, e),
    };
    if !(args.plant_timeout_periods >= 1.0 && args.plant_timeout_periods.is_finite()) {
        return fail(
            EXIT_INVALID,
            "--plant-timeout-periods must be at least 1".into(),
        );
    }
    let Some(run) = args.run_id else {
        return fail(EXIT_INVALID, "--run-id is required".into());
    };
    let cfg = ControllerConfig {
        run,
        wake: args.wake,
        on_plant_lost: args.on_plant_lost,
        plant_timeout_periods: args.plant_timeout_periods,
        lockstep_timeout: Duration::from_millis(args.lockstep_timeout_ms),
        hello_timeout: Duration::from_millis(args.hello_timeout_ms),
    };
    if let Some(prio) = args.rt_priority {
        match hinf_wire::sched::set_realtime(prio) {
            Ok(()) => emit("realtime_scheduling", json!({ "priority": prio })),
            Err(e) => {
                eprintln!("controller-node: warning: {e}; running without real-time scheduling")
            }
        }
    }
    match exchange::run(&cfg, law.as_mut()) {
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

/// The names of the built-in coefficient sets.
fn builtin_names() -> Vec<String> {
    controller_node::designs::names()
        .iter()
        .map(|n| n.to_string())
        .collect()
}

/// A built-in coefficient set by design name.
fn builtin(name: &str) -> Result<CoefficientSet, LawError> {
    controller_node::designs::find(name).ok_or_else(|| LawError::UnknownDesign {
        name: name.to_string(),
        known: builtin_names().join(", "),
    })
}
