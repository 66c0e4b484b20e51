//! The `plant-sim` process: the design's plant on iceoryx2.
//!
//! Reports go to stdout as JSON event lines (`ready`, `joined`,
//! `controller_lost`, `summary`, `error`), messages to stderr. The exit
//! statuses are `hinf_loop::exit::Exit`, listed in `--help` (generated from
//! `Exit::ALL`) and in docs/protocol.md.

use std::process::ExitCode;

use clap::Parser;
use hinf::design::Design;
use hinf::sim::plant::PlantOverrides;
use hinf_loop::args::{Apply, PlantArgs};
use hinf_loop::event::{Event, emit};
use hinf_loop::exit::Exit;
use hinf_loop::mode::Mode;
use hinf_loop::summary::Summary;
use plant_sim::arrival::ArrivalPlant;
use plant_sim::{DesignPlant, LoopPlant, PlantConfig};

fn fail(exit: Exit, message: String) -> ExitCode {
    emit(&Event::Error {
        message: message.clone(),
        exit_code: exit.code(),
    });
    eprintln!("plant-sim: {message}");
    exit.into()
}

fn main() -> ExitCode {
    let args = PlantArgs::parse();
    hinf_wire::transport::set_relayed(args.relayed);
    // `hinf run` stops a plant with SIGTERM: end at the next period, flush.
    hinf_loop::stop::install_sigterm_handler();
    let design = match Design::load(&args.design) {
        Ok(d) => d,
        Err(e) => {
            // The error names the file (and the line and column when known).
            return fail(Exit::Invalid, format!("invalid design: {e}"));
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
                Exit::Invalid,
                format!("invalid plant in {}: {e}", args.design.display()),
            );
        }
    };
    let steps = args
        .steps
        .unwrap_or_else(|| (design.sim.t_end / plant.ts()).round() as u64);
    let identity = match design.problem.plant.identity(plant.ts()) {
        Ok(id) => id,
        Err(e) => {
            return fail(
                Exit::Invalid,
                format!("invalid plant in {}: {e}", args.design.display()),
            );
        }
    };
    if args.apply == Apply::Arrival && args.mode != Mode::Realtime {
        return fail(
            Exit::Invalid,
            "--apply arrival needs --mode realtime: in lockstep u[k] arrives at k·ts of simulated time (use --apply period)".into(),
        );
    }
    let mut arrival = match args.apply {
        Apply::Period => None,
        Apply::Arrival => {
            let spec = hinf::sim::plant::PlantSpec::from_design(&design, &overrides);
            match ArrivalPlant::new(&spec, steps, design.sim.reference) {
                Ok(p) => Some(p),
                Err(e) => {
                    return fail(
                        Exit::Invalid,
                        format!("invalid plant in {}: {e}", args.design.display()),
                    );
                }
            }
        }
    };
    let cfg = PlantConfig {
        run: args.run_id.clone(),
        mode: args.mode,
        wake: args.wake,
        steps,
        safe: args.safe,
        controller_timeout: args.controller_timeout_or_default(),
        hello_timeout: args.hello_timeout.at(plant.ts()),
        stall_limit: args.stall_limit.at(plant.ts()),
        identity,
        records: args.records,
        progress_every: args.progress_every,
        latency: args.latency,
        apply: args.apply,
    };
    if let Some(prio) = args.rt_priority {
        match hinf_wire::sched::set_realtime(prio) {
            Ok(()) => emit(&Event::RealtimeScheduling { priority: prio }),
            Err(e) => eprintln!("plant-sim: warning: {e}; running without real-time scheduling"),
        }
    }
    let stepped: &mut dyn LoopPlant = match arrival.as_mut() {
        Some(a) => a,
        None => &mut plant,
    };
    match plant_sim::run(&cfg, stepped) {
        Ok(summary) => {
            let stopped = summary.stopped_at;
            emit(&Event::Summary(Summary::Plant(Box::new(summary))));
            match stopped {
                Some(k) => fail(
                    Exit::Stopped,
                    format!("stopped by SIGTERM before k = {k} (records and summary up to there)"),
                ),
                None => Exit::Done.into(),
            }
        }
        Err(e) => fail(e.exit(), e.to_string()),
    }
}
