//! `iox2-pingpong`: the raw iceoryx2 ping-pong baseline of `loopbench loop`
//! (no controller, 64-byte samples), one process per end.
//!
//! `iox2-pingpong echo --run-id R --wait poll|event` answers pings until the
//! final one; `iox2-pingpong ping --run-id R --wait poll|event --samples N`
//! times N round trips after a warm-up and prints one JSON event line
//! `{"event": "latency", "summary": {...}, "cdf": [...]}` on stdout. Exit
//! status: 0 done, 2 invalid input, 3 peer lost, 1 anything else.

use std::process::ExitCode;
use std::time::Duration;

use clap::{Parser, Subcommand};
use hinf_loop::event::{Event, emit};
use hinf_loop::exit::Exit;
use hinf_loop::latency::{LatencyHistogram, WARMUP_ROUND_TRIPS};
use hinf_loop::mode::Wait;
use hinf_loop::run_id::RunId;
use hinf_loop::summary::{EchoSummary, Summary};
use hinf_wire::pingpong::{self, PingConfig, PingError};

/// Raw iceoryx2 ping-pong, one end per process.
#[derive(Debug, Parser)]
#[command(name = "iox2-pingpong", version, about)]
struct Args {
    /// Which end.
    #[command(subcommand)]
    end: End,
    /// The run id shared by both ends (part of the service names).
    #[arg(long, global = true)]
    run_id: Option<RunId>,
    /// How each end waits: poll (busy) or event.
    #[arg(long = "wait", global = true, default_value = "poll")]
    wake: Wait,
    /// Seconds either end waits for the other before giving up.
    #[arg(long, global = true, default_value_t = 20)]
    peer_timeout_s: u64,
}

#[derive(Debug, Subcommand)]
enum End {
    /// Answer pings until the final one.
    Echo,
    /// Time round trips and print their distribution.
    Ping {
        /// Round trips recorded (after the warm-up).
        #[arg(long)]
        samples: u64,
        /// Round trips run before recording.
        #[arg(long, default_value_t = WARMUP_ROUND_TRIPS as u64)]
        warmup: u64,
    },
}

fn fail(exit: Exit, message: String) -> ExitCode {
    emit(&Event::Error {
        message: message.clone(),
        exit_code: exit.code(),
    });
    eprintln!("iox2-pingpong: {message}");
    exit.into()
}

fn exit_code(e: &PingError) -> Exit {
    match e {
        PingError::PeerLost(_) => Exit::PeerLost,
        PingError::Transport(_) => Exit::Failed,
    }
}

fn main() -> ExitCode {
    let args = Args::parse();
    let Some(run) = args.run_id else {
        return fail(Exit::Invalid, "--run-id is required".into());
    };
    let cfg = PingConfig {
        run,
        wake: args.wake,
        peer_timeout: Duration::from_secs(args.peer_timeout_s),
    };
    match args.end {
        End::Echo => match pingpong::echo(&cfg) {
            Ok(n) => {
                emit(&Event::Summary(Summary::Echo(EchoSummary { answered: n })));
                ExitCode::SUCCESS
            }
            Err(e) => fail(exit_code(&e), e.to_string()),
        },
        End::Ping { samples, warmup } => {
            if samples == 0 {
                return fail(Exit::Invalid, "--samples must be at least 1".into());
            }
            let mut hist = LatencyHistogram::new();
            match pingpong::ping(&cfg, warmup, samples, |ns| hist.record_ns(ns)) {
                Ok(()) => {
                    emit(&Event::Latency(hist.distribution()));
                    ExitCode::SUCCESS
                }
                Err(e) => fail(exit_code(&e), e.to_string()),
            }
        }
    }
}
