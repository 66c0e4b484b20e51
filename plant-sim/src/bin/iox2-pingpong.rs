//! `iox2-pingpong`: the raw iceoryx2 ping-pong baseline of `hinf bench loop`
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
use hinf_loop::latency::{LatencyHistogram, WARMUP_ROUND_TRIPS};
use hinf_wire::pingpong::{self, PingConfig, PingError};
use hinf_wire::report::emit;
use hinf_wire::transport::{RunId, WakeMode};
use serde_json::json;

/// Exit status when the peer did not answer.
const EXIT_PEER_LOST: u8 = 3;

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
    wake: WakeMode,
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

fn fail(code: u8, message: String) -> ExitCode {
    emit("error", json!({ "message": message, "exit_code": code }));
    eprintln!("iox2-pingpong: {message}");
    ExitCode::from(code)
}

fn exit_code(e: &PingError) -> u8 {
    match e {
        PingError::PeerLost(_) => EXIT_PEER_LOST,
        PingError::Transport(_) => 1,
    }
}

fn main() -> ExitCode {
    let args = Args::parse();
    let Some(run) = args.run_id else {
        return fail(2, "--run-id is required".into());
    };
    let cfg = PingConfig {
        run,
        wake: args.wake,
        peer_timeout: Duration::from_secs(args.peer_timeout_s),
    };
    match args.end {
        End::Echo => match pingpong::echo(&cfg) {
            Ok(n) => {
                emit("summary", json!({ "answered": n }));
                ExitCode::SUCCESS
            }
            Err(e) => fail(exit_code(&e), e.to_string()),
        },
        End::Ping { samples, warmup } => {
            if samples == 0 {
                return fail(2, "--samples must be at least 1".into());
            }
            let mut hist = LatencyHistogram::new();
            match pingpong::ping(&cfg, warmup, samples, |ns| hist.record_ns(ns)) {
                Ok(()) => {
                    emit(
                        "latency",
                        serde_json::to_value(hist.distribution()).unwrap_or_default(),
                    );
                    ExitCode::SUCCESS
                }
                Err(e) => fail(exit_code(&e), e.to_string()),
            }
        }
    }
}
