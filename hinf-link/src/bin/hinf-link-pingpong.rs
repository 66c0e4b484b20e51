//! `hinf-link-pingpong`: the raw zenoh ping-pong of the link benchmark
//! (`loopbench loop --link zenoh`), see `hinf_link::pingpong`. The pinger
//! prints the round trips as a `latency` event line (`hinf_loop::event`).

use std::process::ExitCode;

use clap::{Parser, Subcommand};
use hinf_link::peer_config::Endpoints;
use hinf_link::pingpong::{self, End, READY_LINE};
use hinf_loop::event::{Event, emit};
use hinf_loop::latency::{LatencyHistogram, WARMUP_ROUND_TRIPS};

/// Exit status of a ping-pong that failed.
const EXIT_FAILED: u8 = 1;

/// A raw zenoh pub/sub ping-pong between two sessions.
#[derive(Debug, Parser)]
#[command(name = "hinf-link-pingpong", version)]
struct Cli {
    #[command(subcommand)]
    end: Which,
}

#[derive(Debug, Subcommand)]
enum Which {
    /// The echo: listens, answers every ping.
    Echo {
        /// zenoh endpoint to listen on, e.g. tcp/127.0.0.1:7447.
        #[arg(long)]
        listen: String,
        #[command(flatten)]
        common: Common,
        /// Bytes of each answer (default: an actuation's).
        #[arg(long, default_value_t = std::mem::size_of::<hinf_wire::Actuation>())]
        bytes: usize,
    },
    /// The pinger: connects, times the round trips.
    Ping {
        /// zenoh endpoint of the echo.
        #[arg(long)]
        connect: String,
        #[command(flatten)]
        common: Common,
        /// Bytes of each ping (default: a measurement's).
        #[arg(long, default_value_t = std::mem::size_of::<hinf_wire::Measurement>())]
        bytes: usize,
        /// Round trips timed.
        #[arg(long)]
        samples: u64,
        /// Round trips before the timed ones.
        #[arg(long, default_value_t = WARMUP_ROUND_TRIPS as u64)]
        warmup: u64,
    },
}

#[derive(Debug, clap::Args)]
struct Common {
    /// The ping-pong's zenoh key (messages on <key>/ping and <key>/pong).
    #[arg(long)]
    key: String,
    /// Refuse every endpoint but tcp/127.0.0.1:<port>.
    #[arg(long)]
    loopback_only: bool,
}

fn end(common: &Common, endpoints: Endpoints, bytes: usize) -> End {
    End {
        endpoints,
        loopback_only: common.loopback_only,
        key: common.key.clone(),
        bytes,
    }
}

fn main() -> ExitCode {
    let outcome = match Cli::parse().end {
        Which::Echo {
            listen,
            common,
            bytes,
        } => {
            let e = end(
                &common,
                Endpoints {
                    listen: vec![listen],
                    connect: Vec::new(),
                },
                bytes,
            );
            pingpong::echo(&e, || println!("{READY_LINE}")).map(|_| ())
        }
        Which::Ping {
            connect,
            common,
            bytes,
            samples,
            warmup,
        } => {
            let e = end(
                &common,
                Endpoints {
                    listen: Vec::new(),
                    connect: vec![connect],
                },
                bytes,
            );
            let mut hist = LatencyHistogram::new();
            pingpong::ping(&e, warmup, samples, |ns| hist.record_ns(ns))
                .map(|()| emit(&Event::Latency(hist.distribution())))
        }
    };
    match outcome {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            let message = e.to_string();
            eprintln!("hinf-link-pingpong: {message}");
            emit(&Event::Error {
                message,
                exit_code: EXIT_FAILED,
            });
            ExitCode::from(EXIT_FAILED)
        }
    }
}
