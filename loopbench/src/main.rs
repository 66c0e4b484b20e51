//! `loopbench`, the loop's OS benchmarks: `loopbench loop` (the round trip
//! against raw iceoryx2, UDS and UDP, in alternating rounds), `loopbench
//! periodic` (the realtime loop's wake-up jitter and the law's compute time)
//! and `loopbench echo` (the socket modes' peer, started by `loop`).
//! `hinf bench loop|periodic` forward here with the same arguments.
//!
//! Exit status: 0 on success, 2 for invalid input (one line on stderr naming
//! the violated condition), 1 for anything else.

use std::process::ExitCode;

use clap::{Parser, Subcommand};
use hinf_loop::bench::{LoopBenchArgs, PeriodicBenchArgs};
use loopbench::socket::EchoArgs;
use loopbench::{Failure, loop_bench, periodic_bench, socket};

/// The loop's OS benchmarks.
#[derive(Debug, Parser)]
#[command(name = "loopbench", version, about)]
struct Cli {
    /// Which benchmark.
    #[command(subcommand)]
    which: Which,
}

#[derive(Debug, Subcommand)]
enum Which {
    /// Round-trip time of one control exchange against raw iceoryx2, UDS and UDP, in alternating rounds.
    Loop(LoopBenchArgs),
    /// A cyclictest-style realtime loop: wake-up latency, compute time, deadline misses.
    Periodic(PeriodicBenchArgs),
    /// The echo end of the socket baselines (started by `loop`).
    #[command(hide = true)]
    Echo(EchoArgs),
}

fn main() -> ExitCode {
    let outcome = match Cli::parse().which {
        Which::Loop(a) => loop_bench::main(&a),
        Which::Periodic(a) => periodic_bench::main(&a),
        Which::Echo(a) => socket::echo_main(&a).map_err(Failure::Other),
    };
    match outcome {
        Ok(()) => ExitCode::SUCCESS,
        Err(Failure::Invalid(msg)) => {
            eprintln!("loopbench: invalid input: {msg}");
            ExitCode::from(2)
        }
        Err(Failure::Other(e)) => {
            eprintln!("loopbench: error: {e:#}");
            ExitCode::from(1)
        }
    }
}
