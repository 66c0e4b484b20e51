//! The loop across hosts on one machine (`hinf run --link zenoh`): two
//! iceoryx2 domains that share no shared memory (two roots, given to each
//! process as `HINF_IOX2_ROOT`), one `hinf-link-tunnel` per domain, zenoh
//! between them on `tcp/127.0.0.1:<port>` with a port allocated per run.
//!
//! The plant's tunnel listens, the controller's connects. Each tunnel wakes
//! on the event its side notifies after publishing (`y-ready` on the plant's
//! host, `u-ready` on the controller's) and on the peer's data, and bridges
//! only the run's services (`hinf/<run>/`).

use std::os::unix::fs::DirBuilderExt;
use std::path::{Path, PathBuf};
use std::time::Duration;

use serde::{Deserialize, Serialize};

use crate::latency::LatencySummary;
use crate::launch::{Launch, LaunchError, Running, sibling};
use crate::run_id::RunId;

/// The tunnel binary's name (built by `hinf-link/`, its own workspace).
pub const TUNNEL_BIN: &str = "hinf-link-tunnel";

/// Overrides where the tunnel binary is looked for (default: next to the
/// running executable, where `.ci/run` builds it).
pub const TUNNEL_ENV: &str = "HINF_LINK_TUNNEL";

/// The environment variable that gives a process its iceoryx2 domain (the
/// same as `hinf_wire::domain::ROOT_ENV`; this crate links no iceoryx2).
pub const ROOT_ENV: &str = "HINF_IOX2_ROOT";

/// The line a tunnel prints once it is set up (`hinf_link::tunnel::READY_LINE`).
pub const TUNNEL_READY: &str = "hinf-link-tunnel: ready";

/// The line a tunnel prints when the set of services it bridges changes
/// (`hinf_link::tunnel::BRIDGED_LINE`), followed by `name(pattern)` words.
pub const TUNNEL_BRIDGED: &str = "hinf-link-tunnel: bridged";

/// A tunnel's set-up: its iceoryx2 node and zenoh session, milliseconds
/// normally; as generous as a loop process's own ready deadline.
pub const TUNNEL_READY_DEADLINE: Duration = crate::launch::READY_DEADLINE;

/// The plant's root under the run's link directory.
const PLANT_ROOT: &str = "p";
/// The controller's root under the run's link directory.
const CONTROLLER_ROOT: &str = "c";

/// FNV-1a, 32 bits: offset basis and prime (the published constants).
const FNV32_OFFSET: u32 = 0x811c_9dc5;
/// See [`FNV32_OFFSET`].
const FNV32_PRIME: u32 = 0x0100_0193;

/// Mode of a domain root: owner only (what `hinf_wire::domain` requires).
const ROOT_MODE: u32 = 0o700;

/// The kinds of link `hinf run --link` knows.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LinkKind {
    /// iceoryx2's zenoh link tunnel.
    Zenoh,
}

named_values!(LinkKind, "link", LinkKind::Zenoh => "zenoh");

/// The side of the loop a domain or tunnel belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Side {
    /// plant-sim's host.
    Plant,
    /// controller-node's host.
    Controller,
}

impl Side {
    fn name(self) -> &'static str {
        match self {
            Side::Plant => "plant",
            Side::Controller => "controller",
        }
    }
}

/// What `run.json` says about the link (`"link"`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LinkReport {
    /// The kind.
    pub kind: LinkKind,
    /// The zenoh endpoint the plant's tunnel listened on.
    pub endpoint: String,
    /// The plant's iceoryx2 root.
    pub plant_root: PathBuf,
    /// The controller's iceoryx2 root.
    pub controller_root: PathBuf,
    /// The round trip y published → u received through both tunnels, at
    /// the plant, every exchange after the warm-up (µs).
    pub round_trip: Option<LatencySummary>,
    /// What each tunnel bridged during the run (`name(pattern)`), plant's then controller's.
    pub bridged: [Vec<String>; 2],
    /// Realtime with `--apply arrival`: the extra loop delay the plant saw,
    /// y\[k\] published → u\[k\] applied (µs; the round trip, as applied).
    #[serde(default)]
    pub extra_delay: Option<LatencySummary>,
    /// The design's delay margin, s (`hinf analyze`'s `delay_margin`: the
    /// extra plant delay the real loop tolerates; none: unstable or not computed).
    #[serde(default)]
    pub delay_margin_s: Option<f64>,
    /// Whether the delay margin exceeds the largest extra delay (none
    /// without both figures).
    #[serde(default)]
    pub margin_covers_max: Option<bool>,
}

/// What can go wrong setting up a link.
#[derive(Debug, thiserror::Error)]
pub enum LinkError {
    /// Launching or waiting for a tunnel.
    #[error(transparent)]
    Launch(#[from] LaunchError),
    /// The tunnel binary is not there.
    #[error(
        "{path} not found: build it with `cargo build --release --manifest-path hinf-link/Cargo.toml` and CARGO_TARGET_DIR=<this workspace>/target (as .ci/run does), or set {TUNNEL_ENV}"
    )]
    NoTunnel {
        /// Where it was looked for.
        path: PathBuf,
    },
    /// A directory or port could not be had.
    #[error("{what}: {detail}")]
    Io {
        /// What was done.
        what: String,
        /// The OS error.
        detail: String,
    },
}

/// The tunnel binary: `$HINF_LINK_TUNNEL`, else next to the running executable.
pub fn tunnel_binary() -> Result<PathBuf, LinkError> {
    if let Some(p) = std::env::var_os(TUNNEL_ENV).filter(|v| !v.is_empty()) {
        let path = PathBuf::from(p);
        return if path.exists() {
            Ok(path)
        } else {
            Err(LinkError::NoTunnel { path })
        };
    }
    sibling(TUNNEL_BIN).map_err(|e| match e {
        LaunchError::Missing(path) => LinkError::NoTunnel { path },
        other => LinkError::Launch(other),
    })
}

/// The raw zenoh ping-pong of `loopbench loop --link zenoh` (built by
/// `hinf-link/` beside the tunnel).
pub const PINGPONG_BIN: &str = "hinf-link-pingpong";

/// The line the ping-pong's echo prints once it is set up
/// (`hinf_link::pingpong::READY_LINE`).
pub const PINGPONG_READY: &str = "hinf-link-pingpong: ready";

/// The ping-pong binary: beside the tunnel binary ([`tunnel_binary`]).
pub fn pingpong_binary() -> Result<PathBuf, LinkError> {
    let tunnel = tunnel_binary()?;
    let path = tunnel.with_file_name(PINGPONG_BIN);
    if path.exists() {
        Ok(path)
    } else {
        Err(LinkError::NoTunnel { path })
    }
}

/// A free TCP port on 127.0.0.1: bound with port 0 and released (zenoh
/// gives no way to read back a loopback port it bound; the window between
/// release and the tunnel's bind is the only race, and a lost one fails the
/// tunnel's start, saying so).
pub fn free_loopback_port() -> Result<u16, LinkError> {
    let l = std::net::TcpListener::bind(("127.0.0.1", 0)).map_err(|e| LinkError::Io {
        what: "allocating a loopback port".into(),
        detail: e.to_string(),
    })?;
    let port = l
        .local_addr()
        .map_err(|e| LinkError::Io {
            what: "reading the allocated port".into(),
            detail: e.to_string(),
        })?
        .port();
    Ok(port)
}

/// The two domain roots of a link run, under a fresh directory of the temp
/// dir (short paths: iceoryx2 puts Unix socket names under a root, and
/// those are limited to 108 bytes). Removed on drop.
pub struct Domains {
    base: PathBuf,
    /// The plant's root.
    pub plant: PathBuf,
    /// The controller's root.
    pub controller: PathBuf,
}

impl Domains {
    /// Create `<temp>/hl<hash of the run id and pid>/{p,c}`, each 0700 (an
    /// iceoryx2 listener's socket is `<root>/<prefix><hash>_<ids>`, near the
    /// limit already: every byte of the root counts).
    pub fn create(run: &RunId) -> Result<Domains, LinkError> {
        let tag = format!("{run}-{}", std::process::id());
        let hash = tag.bytes().fold(FNV32_OFFSET, |h, b| {
            (h ^ u32::from(b)).wrapping_mul(FNV32_PRIME)
        });
        let base = std::env::temp_dir().join(format!("hl{hash:08x}"));
        let mk = |p: &Path| {
            std::fs::DirBuilder::new()
                .mode(ROOT_MODE)
                .create(p)
                .map_err(|e| LinkError::Io {
                    what: format!("creating {}", p.display()),
                    detail: e.to_string(),
                })
        };
        mk(&base)?;
        let d = Domains {
            plant: base.join(PLANT_ROOT),
            controller: base.join(CONTROLLER_ROOT),
            base,
        };
        mk(&d.plant)?;
        mk(&d.controller)?;
        Ok(d)
    }

    /// The root of `side`.
    pub fn root(&self, side: Side) -> &Path {
        match side {
            Side::Plant => &self.plant,
            Side::Controller => &self.controller,
        }
    }
}

impl Drop for Domains {
    fn drop(&mut self) {
        // Every process of the run has ended: nothing in the roots is in use.
        let _ = std::fs::remove_dir_all(&self.base);
    }
}

/// The two running tunnels of a link run.
pub struct Tunnels {
    /// The plant host's tunnel (listens).
    pub plant: Running,
    /// The controller host's tunnel (connects).
    pub controller: Running,
    /// The zenoh endpoint between them.
    pub endpoint: String,
}

/// The arguments of one side's tunnel.
pub fn tunnel_args(side: Side, run: &RunId, endpoint: &str) -> Vec<String> {
    // Each side wakes its tunnel on what it sends and is rung for what it receives.
    let (role, wake, ring) = match side {
        Side::Plant => ("--listen", run.service("y-ready"), run.service("u-ready")),
        Side::Controller => ("--connect", run.service("u-ready"), run.service("y-ready")),
    };
    vec![
        format!("{role}={endpoint}"),
        "--loopback-only".into(),
        format!("--wake-on={wake}"),
        format!("--ring-after={ring}"),
        format!("--allow-prefix={}", run.service("")),
        format!("--node-name=link-{}-{run}", side.name()),
    ]
}

impl Tunnels {
    /// Start the plant's tunnel on a fresh loopback port, wait for it, then
    /// the controller's, and wait for it.
    pub fn start(run: &RunId, domains: &Domains) -> Result<Tunnels, LinkError> {
        let bin = tunnel_binary()?;
        let endpoint = format!("tcp/127.0.0.1:{}", free_loopback_port()?);
        let start = |side: Side| -> Result<Running, LinkError> {
            let mut r = Launch::new(
                format!("{TUNNEL_BIN} ({})", side.name()),
                &bin,
                tunnel_args(side, run, &endpoint),
            )
            .with_env(ROOT_ENV, domains.root(side).display().to_string())
            .spawn()?;
            r.wait_line("ready", TUNNEL_READY_DEADLINE, |l| {
                l.starts_with(TUNNEL_READY)
            })?;
            Ok(r)
        };
        let plant = start(Side::Plant)?;
        let controller = start(Side::Controller)?;
        Ok(Tunnels {
            plant,
            controller,
            endpoint,
        })
    }

    /// Stop both (SIGTERM, then SIGKILL after the launcher's grace) and
    /// return what each bridged during the run.
    pub fn stop(mut self) -> [Vec<String>; 2] {
        let mut last = [Vec::new(), Vec::new()];
        for (i, t) in [&mut self.plant, &mut self.controller]
            .into_iter()
            .enumerate()
        {
            let _ = t.terminate();
            last[i] = ever_bridged(t.lines());
        }
        last
    }
}

/// Every service any `bridged` line among `lines` names, sorted (the set
/// shrinks again as the processes end and their services go).
pub fn ever_bridged(lines: &[String]) -> Vec<String> {
    let all: std::collections::BTreeSet<String> = lines
        .iter()
        .filter_map(|l| l.strip_prefix(TUNNEL_BRIDGED))
        .flat_map(|rest| rest.split_whitespace().map(str::to_string))
        .collect();
    all.into_iter().collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_tunnels_use_loopback_only_and_the_runs_services() {
        let run: RunId = "link-args".parse().unwrap();
        let p = tunnel_args(Side::Plant, &run, "tcp/127.0.0.1:4242");
        let c = tunnel_args(Side::Controller, &run, "tcp/127.0.0.1:4242");
        assert!(p.contains(&"--listen=tcp/127.0.0.1:4242".to_string()));
        assert!(c.contains(&"--connect=tcp/127.0.0.1:4242".to_string()));
        for a in [&p, &c] {
            assert!(a.contains(&"--loopback-only".to_string()));
            assert!(a.contains(&format!("--allow-prefix={}", run.service(""))));
        }
        assert!(p.contains(&format!("--wake-on={}", run.service("y-ready"))));
        assert!(c.contains(&format!("--wake-on={}", run.service("u-ready"))));
        assert!(p.contains(&format!("--ring-after={}", run.service("u-ready"))));
        assert!(c.contains(&format!("--ring-after={}", run.service("y-ready"))));
    }

    #[test]
    fn two_allocated_ports_are_bindable_loopback_ports() {
        let a = free_loopback_port().unwrap();
        // The port was released: binding it again succeeds.
        let l = std::net::TcpListener::bind(("127.0.0.1", a)).unwrap();
        let b = free_loopback_port().unwrap();
        assert_ne!(a, b, "a bound port is not handed out");
        drop(l);
    }

    #[test]
    fn every_service_ever_bridged_is_reported_once() {
        let lines = vec![
            format!("{TUNNEL_BRIDGED} c(pubsub)"),
            "other".to_string(),
            format!("{TUNNEL_BRIDGED} a(pubsub) b(event) c(pubsub)"),
            format!("{TUNNEL_BRIDGED} "),
        ];
        assert_eq!(
            ever_bridged(&lines),
            vec!["a(pubsub)", "b(event)", "c(pubsub)"]
        );
        assert!(ever_bridged(&[]).is_empty());
    }

    #[test]
    fn the_domains_are_two_owner_only_roots_removed_on_drop() {
        use std::os::unix::fs::PermissionsExt;
        let run: RunId = "link-domains".parse().unwrap();
        let d = Domains::create(&run).unwrap();
        assert_ne!(d.plant, d.controller);
        for r in [&d.plant, &d.controller] {
            let mode = std::fs::metadata(r).unwrap().permissions().mode() & 0o777;
            assert_eq!(mode, ROOT_MODE);
        }
        let base = d.plant.parent().unwrap().to_path_buf();
        drop(d);
        assert!(!base.exists());
    }
}
