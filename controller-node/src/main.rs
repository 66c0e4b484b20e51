//! The `controller-node` process: controller-core on iceoryx2.
//!
//! Reports go to stdout as JSON event lines (`ready`, `joined`, `plant_lost`,
//! `dropped`, `summary`, `error`), messages to stderr. Exit status: 0 the
//! plant ended the run, 2 invalid input (design name, blob), 3 plant lost or
//! never came, 4 incompatible plant, 1 anything else.

use std::process::ExitCode;
use std::time::Duration;

use clap::Parser;
use controller_core::CoefficientSet;
use controller_node::controller_side::{self, ControllerConfig};
use controller_node::law::{self, Law, LawError};
use hinf_loop::args::ControllerArgs;
use hinf_loop::event::{Event, emit};
use hinf_loop::exit::Exit;
use hinf_loop::summary::Summary;

fn fail(exit: Exit, message: String) -> ExitCode {
    emit(&Event::Error {
        message: message.clone(),
        exit_code: exit.code(),
    });
    eprintln!("controller-node: {message}");
    exit.into()
}

fn main() -> ExitCode {
    let args = ControllerArgs::parse();
    if args.list {
        for name in builtin_names() {
            println!("{name}");
        }
        return Exit::Done.into();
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
        Err(e) => return fail(Exit::Invalid, e),
    };
    if !(args.plant_timeout_periods >= 1.0 && args.plant_timeout_periods.is_finite()) {
        return fail(
            Exit::Invalid,
            "--plant-timeout-periods must be at least 1".into(),
        );
    }
    let Some(run) = args.run_id else {
        return fail(Exit::Invalid, "--run-id is required".into());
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
            Ok(()) => emit(&Event::RealtimeScheduling { priority: prio }),
            Err(e) => {
                eprintln!("controller-node: warning: {e}; running without real-time scheduling")
            }
        }
    }
    match controller_side::run(&cfg, law.as_mut()) {
        Ok(summary) => {
            emit(&Event::Summary(Summary::Controller(summary)));
            Exit::Done.into()
        }
        Err(e) => fail(e.exit(), e.to_string()),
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
