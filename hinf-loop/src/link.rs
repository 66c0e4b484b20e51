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
use std::sync::mpsc::{self, RecvTimeoutError};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use serde::{Deserialize, Serialize};

use crate::latency::LatencySummary;
use crate::launch::{Launch, LaunchError, Running, sibling};
use crate::report::ChildExit;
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
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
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
    /// Every tunnel that died during the run and its restart, in order.
    #[serde(default)]
    pub restarts: Vec<TunnelRestart>,
}

/// A tunnel that died during a run, and what the supervisor did about it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TunnelRestart {
    /// Whose tunnel.
    pub side: Side,
    /// The pid of the tunnel that died.
    pub pid: u32,
    /// How it ended.
    pub exit: ChildExit,
    /// When its death was seen, s after the tunnels started.
    pub seen_after_s: f64,
    /// Launches it took to get a tunnel ready again (0: the run ended first).
    pub attempts: u32,
    /// The pid of the tunnel that replaced it (none: not restarted).
    pub new_pid: Option<u32>,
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
        // Roots of runs whose `hinf` was killed (no Drop ran) go first.
        remove_stale_roots(&std::env::temp_dir());
        mk(&base)?;
        std::fs::write(base.join(OWNER_FILE), std::process::id().to_string()).map_err(|e| {
            LinkError::Io {
                what: format!("writing {}", base.join(OWNER_FILE).display()),
                detail: e.to_string(),
            }
        })?;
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

/// The file in a run's link directory that names the pid of the process
/// that owns it (`hinf run`).
pub const OWNER_FILE: &str = "owner.pid";

/// The prefix of a run's link directory under the temp dir.
const BASE_PREFIX: &str = "hl";

/// Remove every link directory under `temp` whose owner (the pid in its
/// [`OWNER_FILE`]) is gone: what a `hinf run` killed with SIGKILL left. A
/// directory without that file, or of another user, is left alone.
/// Returns how many were removed.
pub fn remove_stale_roots(temp: &Path) -> usize {
    use std::os::unix::fs::MetadataExt;
    let Ok(entries) = std::fs::read_dir(temp) else {
        return 0;
    };
    // SAFETY: geteuid(2) has no failure mode.
    let me = unsafe { libc::geteuid() };
    let mut removed = 0;
    for e in entries.flatten() {
        let name = e.file_name();
        let Some(name) = name.to_str() else { continue };
        let path = e.path();
        let ours = name.starts_with(BASE_PREFIX)
            && std::fs::symlink_metadata(&path).is_ok_and(|m| m.is_dir() && m.uid() == me);
        if !ours {
            continue;
        }
        let Some(pid) = std::fs::read_to_string(path.join(OWNER_FILE))
            .ok()
            .and_then(|t| t.trim().parse::<u32>().ok())
        else {
            continue;
        };
        if !Path::new(&format!("/proc/{pid}")).exists() && std::fs::remove_dir_all(&path).is_ok() {
            removed += 1;
        }
    }
    removed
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

/// What it takes to launch one side's tunnel (again).
#[derive(Clone, Debug)]
struct TunnelLaunch {
    bin: PathBuf,
    run: RunId,
    endpoint: String,
    roots: [PathBuf; 2],
}

impl TunnelLaunch {
    /// Start `side`'s tunnel and wait for its ready line.
    fn start(&self, side: Side) -> Result<Running, LinkError> {
        let mut r = Launch::new(
            format!("{TUNNEL_BIN} ({})", side.name()),
            &self.bin,
            tunnel_args(side, &self.run, &self.endpoint),
        )
        .with_env(ROOT_ENV, self.roots[side_index(side)].display().to_string())
        .spawn()?;
        r.wait_line("ready", TUNNEL_READY_DEADLINE, |l| {
            l.starts_with(TUNNEL_READY)
        })?;
        Ok(r)
    }
}

/// Index of a side in the `[plant, controller]` arrays.
fn side_index(side: Side) -> usize {
    match side {
        Side::Plant => 0,
        Side::Controller => 1,
    }
}

/// How often the supervisor looks whether a tunnel has died (a dead tunnel
/// costs the loop its samples: the plant's safe actuation covers it).
pub const SUPERVISE_POLL: Duration = Duration::from_millis(20);

/// The wait before relaunching a dead tunnel; doubled after each failed
/// launch up to [`RESTART_BACKOFF_MAX`] (a tunnel that dies at once, e.g.
/// its port taken, is not relaunched in a tight loop).
pub const RESTART_BACKOFF_FIRST: Duration = Duration::from_millis(100);

/// The longest wait between two launches of a dead tunnel.
pub const RESTART_BACKOFF_MAX: Duration = Duration::from_secs(2);

impl Tunnels {
    /// Start the plant's tunnel on a fresh loopback port, wait for it, then
    /// the controller's, and wait for it.
    pub fn start(run: &RunId, domains: &Domains) -> Result<Tunnels, LinkError> {
        let launch = TunnelLaunch {
            bin: tunnel_binary()?,
            run: run.clone(),
            endpoint: format!("tcp/127.0.0.1:{}", free_loopback_port()?),
            roots: [domains.plant.clone(), domains.controller.clone()],
        };
        let plant = launch.start(Side::Plant)?;
        let controller = launch.start(Side::Controller)?;
        Ok(Tunnels {
            plant,
            controller,
            endpoint: launch.endpoint,
        })
    }

    /// Hand both tunnels to a supervisor thread that relaunches a dead one
    /// (same binary, arguments, endpoint and domain root) with backoff
    /// until [`Supervisor::stop`].
    pub fn supervise(self, run: &RunId, domains: &Domains) -> Result<Supervisor, LinkError> {
        let launch = TunnelLaunch {
            bin: tunnel_binary()?,
            run: run.clone(),
            endpoint: self.endpoint.clone(),
            roots: [domains.plant.clone(), domains.controller.clone()],
        };
        let (stop, stopped) = mpsc::channel::<()>();
        let endpoint = self.endpoint.clone();
        let thread = std::thread::Builder::new()
            .name("tunnel-supervisor".into())
            .spawn(move || supervise(self, &launch, &stopped))
            .map_err(|e| LinkError::Io {
                what: "starting the tunnel supervisor".into(),
                detail: e.to_string(),
            })?;
        Ok(Supervisor {
            stop,
            thread,
            endpoint,
        })
    }
}

/// Both tunnels of a run under a supervisor that restarts a dead one.
pub struct Supervisor {
    stop: mpsc::Sender<()>,
    thread: JoinHandle<Supervised>,
    /// The zenoh endpoint between the tunnels.
    pub endpoint: String,
}

/// What the supervisor hands back when stopped.
pub struct Supervised {
    /// What each tunnel (every incarnation) bridged, plant's then controller's.
    pub bridged: [Vec<String>; 2],
    /// The deaths and restarts seen, in order.
    pub restarts: Vec<TunnelRestart>,
}

impl Supervisor {
    /// Stop supervising, stop both tunnels (SIGTERM, then SIGKILL after the
    /// launcher's grace) and report.
    pub fn stop(self) -> Supervised {
        // The supervisor's wait ends on this message (or the sender's drop).
        let _ = self.stop.send(());
        self.thread.join().unwrap_or_else(|_| Supervised {
            bridged: [Vec::new(), Vec::new()],
            restarts: vec![],
        })
    }
}

/// One side's tunnel: running, or dead and waiting for its next launch.
enum Slot {
    Up(Running),
    Down {
        next_try: Instant,
        backoff: Duration,
        record: usize,
    },
}

fn exit_of(s: std::process::ExitStatus) -> ChildExit {
    use std::os::unix::process::ExitStatusExt;
    match (s.code(), s.signal()) {
        (Some(c), _) => ChildExit::Code(c),
        (None, Some(signal)) => ChildExit::Signal { signal },
        // Neither happens on Unix; say so if it does.
        (None, None) => ChildExit::Code(-1),
    }
}

/// The supervisor thread: poll both tunnels until told to stop.
fn supervise(t: Tunnels, launch: &TunnelLaunch, stopped: &mpsc::Receiver<()>) -> Supervised {
    let started = Instant::now();
    let mut slots = [Slot::Up(t.plant), Slot::Up(t.controller)];
    let mut seen: [std::collections::BTreeSet<String>; 2] = Default::default();
    let mut restarts: Vec<TunnelRestart> = Vec::new();
    let sides = [Side::Plant, Side::Controller];
    loop {
        for (i, slot) in slots.iter_mut().enumerate() {
            match slot {
                Slot::Up(r) => {
                    let Ok(Some(status)) = r.try_exit() else {
                        continue;
                    };
                    // Exited: read the rest of its output (returns at once).
                    let _ = r.wait_exit(Duration::ZERO);
                    seen[i].extend(ever_bridged(r.lines()));
                    eprintln!(
                        "hinf run: the {} tunnel (pid {}) died ({status}); restarting it",
                        sides[i].name(),
                        r.pid()
                    );
                    restarts.push(TunnelRestart {
                        side: sides[i],
                        pid: r.pid(),
                        exit: exit_of(status),
                        seen_after_s: started.elapsed().as_secs_f64(),
                        attempts: 0,
                        new_pid: None,
                    });
                    *slot = Slot::Down {
                        next_try: Instant::now() + RESTART_BACKOFF_FIRST,
                        backoff: RESTART_BACKOFF_FIRST,
                        record: restarts.len() - 1,
                    };
                }
                Slot::Down {
                    next_try,
                    backoff,
                    record,
                } => {
                    if Instant::now() < *next_try {
                        continue;
                    }
                    let rec = &mut restarts[*record];
                    rec.attempts += 1;
                    match launch.start(sides[i]) {
                        Ok(r) => {
                            rec.new_pid = Some(r.pid());
                            eprintln!(
                                "hinf run: the {} tunnel is back (pid {})",
                                sides[i].name(),
                                r.pid()
                            );
                            *slot = Slot::Up(r);
                        }
                        Err(e) => {
                            eprintln!(
                                "hinf run: relaunching the {} tunnel failed: {e}",
                                sides[i].name()
                            );
                            *backoff = (*backoff * 2).min(RESTART_BACKOFF_MAX);
                            *next_try = Instant::now() + *backoff;
                        }
                    }
                }
            }
        }
        match stopped.recv_timeout(SUPERVISE_POLL) {
            Err(RecvTimeoutError::Timeout) => {}
            Ok(()) | Err(RecvTimeoutError::Disconnected) => break,
        }
    }
    for (i, slot) in slots.iter_mut().enumerate() {
        if let Slot::Up(r) = slot {
            let _ = r.terminate();
            seen[i].extend(ever_bridged(r.lines()));
        }
    }
    let [p, c] = seen;
    Supervised {
        bridged: [p.into_iter().collect(), c.into_iter().collect()],
        restarts,
    }
}

impl Tunnels {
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

    #[test]
    fn a_root_whose_owner_is_gone_is_removed_and_a_live_ones_kept() {
        let temp = std::env::temp_dir().join(format!("stale-roots-{}", std::process::id()));
        std::fs::create_dir_all(&temp).unwrap();
        // A pid that is gone: a child that has exited and been reaped.
        let mut child = std::process::Command::new("true").spawn().unwrap();
        let gone = child.id();
        child.wait().unwrap();
        let stale = temp.join("hlstale");
        let live = temp.join("hllive");
        let unowned = temp.join("hlnofile");
        for (dir, owner) in [
            (&stale, Some(gone)),
            (&live, Some(std::process::id())),
            (&unowned, None),
        ] {
            std::fs::create_dir_all(dir.join(PLANT_ROOT)).unwrap();
            if let Some(pid) = owner {
                std::fs::write(dir.join(OWNER_FILE), pid.to_string()).unwrap();
            }
        }
        assert_eq!(remove_stale_roots(&temp), 1);
        assert!(!stale.exists(), "the dead owner's root is removed");
        assert!(live.exists(), "a live owner's root is kept");
        assert!(
            unowned.exists(),
            "a directory without an owner file is not ours to judge"
        );
        std::fs::remove_dir_all(&temp).unwrap();
    }
}
