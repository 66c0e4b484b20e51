//! `hinf-link-tunnel`: one iceoryx2 zenoh link tunnel for the loop's
//! iceoryx2 domain (`HINF_IOX2_ROOT`), see the crate docs.

use std::process::ExitCode;
use std::time::Duration;

use clap::Parser;
use hinf_link::peer_config::Endpoints;
use hinf_link::tunnel::{self, TunnelOptions};

/// Exit status of a tunnel that could not start or stopped on an error.
const EXIT_FAILED: u8 = 1;

/// The loop's iceoryx2 domain across zenoh: one tunnel per domain.
#[derive(Debug, Parser)]
#[command(name = "hinf-link-tunnel", version)]
struct Cli {
    /// zenoh endpoint to listen on (repeatable), e.g. tcp/127.0.0.1:7447.
    #[arg(long)]
    listen: Vec<String>,
    /// zenoh endpoint of the peer tunnel (repeatable).
    #[arg(long)]
    connect: Vec<String>,
    /// A zenoh config file to start from (TLS, authentication); mode, scouting
    /// and the endpoints given here are set over it.
    #[arg(long)]
    zenoh_config: Option<std::path::PathBuf>,
    /// Refuse every endpoint but tcp/127.0.0.1:<port> (the tests, one host).
    #[arg(long)]
    loopback_only: bool,
    /// Wake on this local iceoryx2 event service (repeatable).
    #[arg(long)]
    wake_on: Vec<String>,
    /// Notify this local iceoryx2 event service after each propagation the
    /// peer's data woke (repeatable).
    #[arg(long)]
    ring_after: Vec<String>,
    /// Bridge only services whose names start with this (repeatable; default all).
    #[arg(long)]
    allow_prefix: Vec<String>,
    /// Discovery tick, ms.
    #[arg(long, default_value_t = tunnel::DISCOVERY_TICK.as_millis() as u64)]
    tick_ms: u64,
    /// The tunnel's iceoryx2 node name.
    #[arg(long, default_value = "hinf-link-tunnel")]
    node_name: String,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let opts = TunnelOptions {
        endpoints: Endpoints {
            listen: cli.listen,
            connect: cli.connect,
        },
        zenoh_config: cli.zenoh_config,
        loopback_only: cli.loopback_only,
        wake_on: cli.wake_on,
        ring_after: cli.ring_after,
        allow_prefix: cli.allow_prefix,
        tick: Duration::from_millis(cli.tick_ms),
        node_name: cli.node_name,
    };
    match tunnel::run(&opts) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("hinf-link-tunnel: {e}");
            ExitCode::from(EXIT_FAILED)
        }
    }
}
