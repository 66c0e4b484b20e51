//! The `controller-node` process: controller-core on iceoryx2.
//!
//! Reports go to stdout as JSON event lines (`ready`, `joined`, `plant_lost`,
//! `dropped`, `summary`, `error`), messages to stderr. The exit
//! statuses are `hinf_loop::exit::Exit`, listed in `--help` (generated from
//! `Exit::ALL`) and in docs/protocol.md.

use std::process::ExitCode;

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
    hinf_wire::transport::set_relayed(args.relayed);
    if args.list {
        for name in builtin_names() {
            println!("{name}");
        }
        return Exit::Done.into();
    }
    let set = match (&args.design, &args.blob) {
        (Some(name), _) => builtin(name).map_err(|e| e.to_string()),
        (None, Some(path)) => std::fs::read(path)
            .map_err(|e| format!("reading blob {}: {e}", path.display()))
            .and_then(|bytes| {
                CoefficientSet::from_blob(&bytes)
                    .map_err(|e| LawError::Blob(e.to_string()).to_string())
            }),
        (None, None) => Err("give --design NAME or --blob FILE".to_string()),
    };
    let set = match set {
        Ok(s) => s,
        Err(e) => return fail(Exit::Invalid, e),
    };
    let plant_identity = set.plant_identity;
    let mut law: Box<dyn Law> = match law::from_set(set) {
        Ok(l) => l,
        Err(e) => return fail(Exit::Invalid, e.to_string()),
    };
    let Some(run) = args.run_id else {
        return fail(Exit::Invalid, "--run-id is required".into());
    };
    let cfg = ControllerConfig {
        run,
        wake: args.wake,
        on_plant_lost: args.on_plant_lost,
        plant_timeout: args.plant_timeout,
        stall_limit: args.stall_limit,
        hello_timeout: args.hello_timeout,
        plant_identity,
        records: args.records,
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
