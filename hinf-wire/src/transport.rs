//! The iceoryx2 side of the loop, shared by both processes: service names
//! (with the run id), the services' settings, the ports of each side, the two
//! wake-up strategies and the stale-resource cleanup. `docs/protocol.md` is
//! the reference for a foreign client.
//!
//! Services of run `R` (all `ipc`):
//! - `hinf/R/y`: [`Measurement`], plant → controller;
//! - `hinf/R/u`: [`Actuation`], controller → plant;
//! - `hinf/R/hello`: [`Hello`], controller → plant;
//! - `hinf/R/y-ready`, `hinf/R/u-ready`: events, used when the receiving side
//!   waits on events rather than busy polling.
//!
//! Either side may create a service. Ours are created with no history, a
//! subscriber buffer of at most [`SERVICE_MAX_BUFFER`] samples, safe overflow
//! (the newest sample replaces the oldest unread one; a publisher never
//! blocks on a stalled peer), [`MAX_PUBLISHERS_PER_SERVICE`] publisher and
//! [`MAX_SUBSCRIBERS_PER_SERVICE`] subscribers; events with iceoryx2's
//! defaults. The controller's measurement subscriber holds
//! [`MEASUREMENT_QUEUE`] samples, the plant's actuation and hello
//! subscribers one. A replaced sample shows up as a sequence gap, which the
//! receiver counts.
//!
//! An existing service is opened with only what this side needs
//! ([`MIN_NODES_PER_SERVICE`] nodes, no history, safe overflow, the payload
//! type), so services a conforming foreign peer created — with iceoryx2's
//! defaults, say — are opened; one that cannot serve the loop is a
//! [`TransportError::IncompatibleService`] naming the setting, what it is and
//! what it must be.
//!
//! Every node is created with this user's config ([`crate::domain`]), and
//! the set-up of a side (its node and services) ends within
//! [`SETUP_DEADLINE`] with [`TransportError::Deadline`]; an iceoryx2 call
//! that never returns ends the process with that error after
//! [`SETUP_HANG_LIMIT`].

use std::fmt::Debug;
use std::sync::mpsc::{RecvTimeoutError, Sender, channel};
use std::time::Duration;

use iceoryx2::node::NodeState;
use iceoryx2::port::listener::ListenerCreateError;
use iceoryx2::port::listener::{Listener, ListenerWaitError};
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::notifier::{NotifierCreateError, NotifierNotifyError};
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::port::subscriber::SubscriberCreateError;
use iceoryx2::prelude::*;
use iceoryx2::service::builder::event::EventOpenError;
use iceoryx2::service::builder::publish_subscribe::PublishSubscribeOpenError;
use iceoryx2::service::static_config::StaticConfig;
use iceoryx2::service::static_config::message_type_details::TypeDetail;

use hinf_loop::args::{SETUP_DEADLINE, SETUP_HANG_LIMIT};
use hinf_loop::event::{Event, emit};
use hinf_loop::exit::Exit;
use hinf_loop::mode::Wait;
use hinf_loop::run_id::{InvalidRunId, RunId};

use crate::clock::Monotonic;
use crate::domain::{self, DomainError};
use crate::{Actuation, Hello, Measurement};

/// The iceoryx2 service flavour of the loop: inter-process, shared memory.
pub type Ipc = ipc::Service;

/// The iceoryx2 version every process of a run must use (checked by
/// iceoryx2 itself when a service is opened).
pub const ICEORYX2_VERSION: &str = "0.10";

/// Publishers a service admits: one. Each direction of a run has one sender
/// on a host — the plant on `y`, the controller on `u` and `hello`, or, for a
/// peer on another host, the relay that stands in for it — so creating the
/// publisher is the atomic claim of that side of the run id: a second plant
/// or controller fails here ([`TransportError::RunTaken`]). The port of a
/// crashed sender is removed with its dead node before the claim is retried.
pub const MAX_PUBLISHERS_PER_SERVICE: usize = 1;

/// Subscribers a service admits: the receiving peer (or its relay) plus one
/// spare, for a peer restarting while its dead predecessor's port awaits
/// cleanup. A second receiver cannot answer: the answering service is claimed.
pub const MAX_SUBSCRIBERS_PER_SERVICE: usize = 2;

/// The ports a relay takes on every service it bridges (iceoryx2's link
/// tunnel: one publisher and one subscriber on each, on both hosts, the
/// sending side's included). A process started with [`set_relayed`] creates
/// its services with this much more room for publishers and subscribers.
pub const RELAY_PORTS: usize = 1;

/// Set once by a process of a run that crosses hosts (`--relayed`).
static RELAYED: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// This process's services are bridged by a relay (`hinf run --link`): they
/// are created with [`RELAY_PORTS`] more publishers and subscribers. Call
/// before the ports are opened.
pub fn set_relayed(on: bool) {
    RELAYED.store(on, std::sync::atomic::Ordering::Relaxed);
}

/// Whether [`set_relayed`] was called with `true`.
pub fn relayed() -> bool {
    RELAYED.load(std::sync::atomic::Ordering::Relaxed)
}

/// The publishers our services are created with: [`MAX_PUBLISHERS_PER_SERVICE`],
/// plus [`RELAY_PORTS`] when [`relayed`].
pub fn max_publishers() -> usize {
    MAX_PUBLISHERS_PER_SERVICE + if relayed() { RELAY_PORTS } else { 0 }
}

/// The subscribers our services are created with: [`MAX_SUBSCRIBERS_PER_SERVICE`],
/// plus [`RELAY_PORTS`] when [`relayed`].
pub fn max_subscribers() -> usize {
    MAX_SUBSCRIBERS_PER_SERVICE + if relayed() { RELAY_PORTS } else { 0 }
}

/// Attempts at claiming a publisher slot held by a port of a dead node, each
/// after removing the dead nodes' resources again.
const CLAIM_ATTEMPTS: usize = 5;

/// The subscriber buffer our services admit (`subscriber_max_buffer_size`):
/// the largest one a side uses ([`MEASUREMENT_QUEUE`]).
pub const SERVICE_MAX_BUFFER: usize = MEASUREMENT_QUEUE;

/// The history of every pub/sub service: none. A subscriber that joins late
/// must not be handed old samples (a dead controller's hello, an earlier
/// session's measurements); a service with a history is refused.
pub const SERVICE_HISTORY: usize = 0;

/// Every pub/sub service overflows safely: a full subscriber buffer drops its
/// oldest sample, so a publisher never blocks on a stalled peer. A service
/// without safe overflow is refused.
pub const SAFE_OVERFLOW: bool = true;

/// The nodes a service must admit: the plant's and the controller's.
pub const MIN_NODES_PER_SERVICE: usize = 2;

/// The samples a subscriber of the loop holds at a time (it copies each out
/// at once): what a service must allow (`subscriber_max_borrowed_samples`).
const BORROWED_SAMPLES: usize = 1;

/// The subscriber buffer the plant's `u` and `hello` subscribers ask for:
/// the plant wants only the newest actuation and hello.
pub const PLANT_SUBSCRIBER_BUFFER: usize = 1;

/// Measurements the controller's subscriber holds. A controller stalled for
/// up to this many periods (this VM stalls for tens of ms now and then) still
/// steps every y\[k\] in order — its law and Smith model keep their timeline —
/// instead of finding older samples overwritten; its late answers are
/// superseded at the plant. Actuations and hellos keep one slot: the plant
/// wants only the newest.
pub const MEASUREMENT_QUEUE: usize = 8;

/// Back-off between such attempts (a retry, not a synchronisation: the other
/// process finishes creating the service within microseconds).
const OPEN_RETRY: Duration = Duration::from_millis(10);

/// Busy-poll iterations before the poller starts yielding the CPU between polls
/// (a few tens of µs: keeps the fast path a pure spin, and two spinners that
/// share a core still make progress).
pub(crate) const SPIN_BEFORE_YIELD: u32 = 2_000;

/// Longest single blocking wait on an event, so a waiter re-checks its
/// deadline and its data even if a notification were lost.
pub(crate) const MAX_EVENT_WAIT: Duration = Duration::from_millis(100);

/// A failure of the transport, with the violated condition named.
#[derive(Debug, thiserror::Error)]
pub enum TransportError {
    /// The run id has characters or a length iceoryx2 names do not take.
    #[error(transparent)]
    InvalidRunId(#[from] InvalidRunId),
    /// This user's iceoryx2 root or shared memory cannot be used safely.
    #[error(transparent)]
    Domain(#[from] DomainError),
    /// Something awaited did not happen in time.
    #[error("{what}: not done within {limit:?}")]
    Deadline {
        /// What was awaited.
        what: String,
        /// The limit.
        limit: Duration,
    },
    /// The peer's messages carry another protocol version.
    #[error(
        "incompatible wire protocol: the {peer} speaks version {theirs}, this process version {ours} (rebuild both from one workspace)"
    )]
    IncompatibleVersion {
        /// Which peer.
        peer: &'static str,
        /// Its version.
        theirs: u32,
        /// Ours.
        ours: u32,
    },
    /// The service exists with another payload type or layout.
    #[error(
        "incompatible wire type on service {service}: it carries {found}, this process needs {required} (both sides must use the payload types of docs/protocol.md: the same name, size and alignment)"
    )]
    IncompatibleTypes {
        /// The service.
        service: String,
        /// The existing service's payload (and user header, if any), or
        /// "another payload type" when iceoryx2 does not say.
        found: String,
        /// Ours: type name, size and alignment.
        required: String,
    },
    /// An existing service was created with a setting the loop cannot work with.
    #[error(
        "service {service} was created with {setting} = {found}; the loop needs {required} (the process that created it must use the settings of docs/protocol.md; end it and let either side create the service, or use another --run-id)"
    )]
    IncompatibleService {
        /// The service.
        service: String,
        /// The setting, as iceoryx2's service builder names it.
        setting: &'static str,
        /// What the existing service has ("unknown" where iceoryx2 does not say).
        found: String,
        /// What the loop needs.
        required: String,
    },
    /// An existing service cannot be used at all by this process.
    #[error("service {service} cannot be used: {problem}; {fix}")]
    ServiceUnusable {
        /// The service.
        service: String,
        /// What is wrong, in words.
        problem: &'static str,
        /// What to change.
        fix: &'static str,
    },
    /// The service was created by another iceoryx2 version.
    #[error(
        "service {service} was created by another iceoryx2 version: every process must use iceoryx2 {ICEORYX2_VERSION}"
    )]
    Iceoryx2VersionMismatch {
        /// The service.
        service: String,
    },
    /// The peer runs with another sample period.
    #[error("the {peer} runs at ts = {theirs} s, this process at ts = {ours} s")]
    PeriodMismatch {
        /// Which peer.
        peer: &'static str,
        /// Its period, s.
        theirs: f64,
        /// Ours, s.
        ours: f64,
    },
    /// The peer's law was designed for another plant.
    #[error(
        "the controller's law was designed for another plant: plant identity {controller:016x} in its coefficient set, {plant:016x} for this plant's design (generate the law from the plant's own design file; the delay, weights and name do not count)"
    )]
    IdentityMismatch {
        /// The identity the controller's set carries.
        controller: u64,
        /// The plant's identity.
        plant: u64,
    },
    /// The peer refused this process: the law was designed for another plant
    /// (the refusing plant names both identities in its own report).
    #[error(
        "the plant refused this controller: its law was designed for another plant (this law's plant identity is {ours:016x}; generate the law from the plant's design file)"
    )]
    RefusedIdentity {
        /// Our law's plant identity.
        ours: u64,
    },
    /// The run id is in use by another plant or controller.
    #[error("run id {run} is taken: {detail} (use another --run-id, or end that run)")]
    RunTaken {
        /// The run id.
        run: String,
        /// By whom, in words.
        detail: String,
    },
    /// The peer refused this process with a reason code this build does not know.
    #[error("the {peer} refused this process with reason code {code}")]
    Refused {
        /// Which peer.
        peer: &'static str,
        /// The [`crate::Refusal`] code.
        code: u32,
    },
    /// Any other iceoryx2 failure.
    #[error("iceoryx2: {what}: {detail}")]
    Ipc {
        /// What was being done.
        what: String,
        /// iceoryx2's error.
        detail: String,
    },
}

impl TransportError {
    /// The process exit status this error stands for (the same in both
    /// processes): [`Exit::Incompatible`] for an incompatible peer (its
    /// version, period or plant identity, or services it created with a
    /// payload type or a setting the loop cannot work with),
    /// [`Exit::RunTaken`] for a run id taken, [`Exit::Invalid`] for this
    /// user's iceoryx2 domain (the message says what to change), else
    /// [`Exit::Failed`] (a service that cannot be used at all included).
    pub fn exit(&self) -> Exit {
        match self {
            TransportError::IncompatibleVersion { .. }
            | TransportError::IncompatibleTypes { .. }
            | TransportError::IncompatibleService { .. }
            | TransportError::Iceoryx2VersionMismatch { .. }
            | TransportError::PeriodMismatch { .. }
            | TransportError::IdentityMismatch { .. }
            | TransportError::RefusedIdentity { .. } => Exit::Incompatible,
            TransportError::Domain(_) => Exit::Invalid,
            TransportError::RunTaken { .. } => Exit::RunTaken,
            _ => Exit::Failed,
        }
    }
}

pub(crate) fn ipc_err(what: impl Into<String>, e: impl Debug) -> TransportError {
    TransportError::Ipc {
        what: what.into(),
        detail: format!("{e:?}"),
    }
}

/// Keep iceoryx2's own logging to errors (no "\[W\] No config file was loaded"
/// at every start), unless `IOX2_LOG_LEVEL` asks for more. Call before
/// anything else of iceoryx2.
pub fn quiet_iceoryx2_log() {
    set_log_level_from_env_or(LogLevel::Error);
}

/// This user's iceoryx2 config ([`crate::domain::config`]), for a node made
/// outside this module (a test's).
pub fn config() -> Result<&'static Config, TransportError> {
    Ok(domain::config()?)
}

/// Ends the process with [`TransportError::Deadline`] (an `error` event,
/// exit status 1) if it is not dropped within its limit: the guard on
/// iceoryx2 calls that cannot be interrupted and may never return.
pub struct HangGuard {
    _disarm: Sender<()>,
}

impl HangGuard {
    /// Armed for `what`, for `limit`.
    pub fn arm(what: impl Into<String>, limit: Duration) -> HangGuard {
        let what = what.into();
        let (tx, rx) = channel::<()>();
        std::thread::spawn(move || {
            // Dropping the guard drops the sender: Disconnected, nothing to do.
            if let Err(RecvTimeoutError::Timeout) = rx.recv_timeout(limit) {
                let e = TransportError::Deadline { what, limit };
                emit(&Event::Error {
                    message: e.to_string(),
                    exit_code: Exit::Failed.code(),
                });
                eprintln!("{e}");
                std::process::exit(i32::from(Exit::Failed.code()));
            }
        });
        HangGuard { _disarm: tx }
    }
}

/// What each process does before it opens its ports: quiet iceoryx2's log,
/// set up this user's domain, remove the resources of dead nodes (a crashed
/// earlier run) and report how many there were (`stale_cleaned` event).
/// Returns that count.
pub fn clean_start() -> Result<u64, TransportError> {
    quiet_iceoryx2_log();
    domain::domain()?;
    let _guard = HangGuard::arm("removing stale iceoryx2 nodes", SETUP_HANG_LIMIT);
    let cleaned = remove_stale_nodes()? as u64;
    if cleaned > 0 {
        emit(&Event::StaleCleaned { nodes: cleaned });
    }
    Ok(cleaned)
}

/// Remove the resources of dead iceoryx2 nodes (a process killed with
/// `kill -9` leaves them behind). Returns how many dead nodes were cleaned;
/// nodes another process is cleaning at the same moment are skipped.
pub fn remove_stale_nodes() -> Result<usize, TransportError> {
    let mut dead = Vec::new();
    Node::<Ipc>::list(domain::config()?, |state| {
        if let NodeState::Dead(view) = state {
            dead.push(view);
        }
        CallbackProgression::Continue
    })
    .map_err(|e| ipc_err("listing the nodes", e))?;
    let mut cleaned = 0;
    for view in dead {
        if view.try_remove_stale_resources().is_ok() {
            cleaned += 1;
        }
    }
    Ok(cleaned)
}

/// Dead nodes whose name contains `needle` (a run id), for checks after a crash.
pub fn dead_nodes_named(needle: &str) -> Result<usize, TransportError> {
    let mut n = 0;
    Node::<Ipc>::list(domain::config()?, |state| {
        if let NodeState::Dead(view) = &state {
            use iceoryx2::node::NodeView;
            if view
                .details()
                .as_ref()
                .is_some_and(|d| d.name().as_str().contains(needle))
            {
                n += 1;
            }
        }
        CallbackProgression::Continue
    })
    .map_err(|e| ipc_err("listing the nodes", e))?;
    Ok(n)
}

/// The process ids of the live iceoryx2 nodes called `name`, other than
/// this process's own: a second plant or controller on a run id, or the
/// peer whose liveness a silent side checks.
pub fn live_nodes_named(name: &str) -> Result<Vec<u32>, TransportError> {
    use iceoryx2::node::NodeView;
    let me = std::process::id();
    let mut pids = Vec::new();
    Node::<Ipc>::list(domain::config()?, |state| {
        if let NodeState::Alive(view) = &state {
            let named = view
                .details()
                .as_ref()
                .is_some_and(|d| d.name().as_str() == name);
            if let (true, Ok(pid)) = (named, view.id().pid::<Ipc>()) {
                let pid = pid.value() as u32;
                if pid != me {
                    pids.push(pid);
                }
            }
        }
        CallbackProgression::Continue
    })
    .map_err(|e| ipc_err("listing the nodes", e))?;
    Ok(pids)
}

/// Whether the process `pid` still has a live node called `name` (a silent
/// peer that is alive is stalled, not gone).
pub fn node_alive(name: &str, pid: u32) -> Result<bool, TransportError> {
    Ok(live_nodes_named(name)?.contains(&pid))
}

/// The node name of the plant of run `run`.
pub fn plant_node_name(run: &RunId) -> String {
    format!("plant-{run}")
}

/// The node name of the controller of run `run`.
pub fn controller_node_name(run: &RunId) -> String {
    format!("controller-{run}")
}

/// [`domain::Domain::guard_shared_memory`] on [`domain::SHM_DIR`].
fn guard_shared_memory() -> Result<(), TransportError> {
    domain::domain()?.guard_shared_memory(std::path::Path::new(domain::SHM_DIR))?;
    Ok(())
}

/// A node of this user's domain. Its shared memory is checked before
/// (another user's segment with our prefix is refused, a truncated one of
/// ours removed) and after (iceoryx2's 0666 management segment made 0600),
/// and again before each service is opened.
pub(crate) fn node(name: &str) -> Result<Node<Ipc>, TransportError> {
    let domain = domain::domain()?;
    guard_shared_memory()?;
    let node_name = NodeName::new(name).map_err(|e| ipc_err(format!("node name {name:?}"), e))?;
    let node = NodeBuilder::new()
        .name(&node_name)
        .config(domain.config())
        // We handle signals ourselves (a killed process is the fault we test).
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<Ipc>()
        .map_err(|e| ipc_err("creating the node", e))?;
    guard_shared_memory()?;
    Ok(node)
}

fn service_name(name: &str) -> Result<ServiceName, TransportError> {
    ServiceName::new(name).map_err(|e| ipc_err(format!("service name {name:?}"), e))
}

pub(crate) type PubSub<T> =
    iceoryx2::service::port_factory::publish_subscribe::PortFactory<Ipc, T, ()>;
pub(crate) type EventService = iceoryx2::service::port_factory::event::PortFactory<Ipc>;

/// The deadline error of opening `name`, with iceoryx2's last complaint.
fn not_opened(name: &str, last: Option<String>) -> TransportError {
    TransportError::Deadline {
        what: format!(
            "opening service {name} (last iceoryx2 error: {})",
            last.as_deref().unwrap_or("none")
        ),
        limit: SETUP_DEADLINE,
    }
}

/// What iceoryx2 does not tell when it refuses to open a service.
const UNKNOWN: &str = "unknown";

/// The static config of the existing service `name` of `pattern`, if it can
/// be read (for the values an open error does not carry).
fn existing(name: &ServiceName, pattern: MessagingPattern) -> Option<StaticConfig> {
    let config = domain::config().ok()?;
    <Ipc as iceoryx2::service::Service>::details(name, config, pattern)
        .ok()
        .flatten()
        .map(|d| d.static_details)
}

/// A type as a foreign client must declare it: name, size, alignment.
fn type_text(t: &TypeDetail) -> String {
    format!(
        "{} ({} bytes, alignment {})",
        t.type_name(),
        t.size(),
        t.alignment()
    )
}

/// What an existing pub/sub service carries, in words.
fn carried(c: &StaticConfig) -> String {
    let details = c.publish_subscribe().message_type_details();
    let mut text = type_text(&details.payload);
    if details.user_header.size() != 0 {
        text += &format!(" with user header {}", type_text(&details.user_header));
    }
    text
}

/// The payload type `T` as [`type_text`] writes it.
fn our_type<T: ZeroCopySend>() -> String {
    // SAFETY: reading the type's name has no preconditions.
    let name = unsafe { <T as ZeroCopySend>::type_name() };
    format!(
        "{name} ({} bytes, alignment {})",
        std::mem::size_of::<T>(),
        std::mem::align_of::<T>()
    )
}

/// Check the settings of an opened pub/sub service against what the loop
/// needs (iceoryx2 checks only minimums; the loop also needs these exactly).
fn check_pubsub_settings(
    service: &str,
    history: usize,
    safe_overflow: bool,
    max_nodes: usize,
    borrowed: usize,
) -> Result<(), TransportError> {
    let bad = |setting, found: String, required: String| {
        Err(TransportError::IncompatibleService {
            service: service.to_string(),
            setting,
            found,
            required,
        })
    };
    if history != SERVICE_HISTORY {
        return bad(
            "history_size",
            history.to_string(),
            format!("{SERVICE_HISTORY} (a late subscriber must not get old samples)"),
        );
    }
    if safe_overflow != SAFE_OVERFLOW {
        return bad(
            "enable_safe_overflow",
            safe_overflow.to_string(),
            format!("{SAFE_OVERFLOW} (a publisher must never block on a stalled peer)"),
        );
    }
    if max_nodes < MIN_NODES_PER_SERVICE {
        return bad(
            "max_nodes",
            max_nodes.to_string(),
            format!("at least {MIN_NODES_PER_SERVICE} (the plant's and the controller's node)"),
        );
    }
    if borrowed < BORROWED_SAMPLES {
        return bad(
            "subscriber_max_borrowed_samples",
            borrowed.to_string(),
            format!("at least {BORROWED_SAMPLES}"),
        );
    }
    Ok(())
}

/// Check the settings of an opened event service (its notifiers and
/// listeners are at least one each in iceoryx2; any event id, deadline and
/// notifier lifecycle events are fine: an event is a doorbell).
fn check_event_settings(service: &str, max_nodes: usize) -> Result<(), TransportError> {
    if max_nodes < MIN_NODES_PER_SERVICE {
        return Err(TransportError::IncompatibleService {
            service: service.to_string(),
            setting: "max_nodes",
            found: max_nodes.to_string(),
            required: format!(
                "at least {MIN_NODES_PER_SERVICE} (the plant's and the controller's node)"
            ),
        });
    }
    Ok(())
}

/// What a failed open means: a race to retry (with iceoryx2's error), or a
/// typed error.
enum OpenFailure {
    /// Another process is creating or removing the service: try again.
    Retry(String),
    /// The service cannot be opened.
    Fail(TransportError),
}

/// The service does not let this process in at all.
fn unusable(service: &str, problem: &'static str, fix: &'static str) -> OpenFailure {
    OpenFailure::Fail(TransportError::ServiceUnusable {
        service: service.to_string(),
        problem,
        fix,
    })
}

/// The fix for a service of another user or in a broken state.
const UNUSABLE_FIX: &str = "every process of a run must run as the same user with the config of docs/protocol.md; end the processes of this run id (their dead nodes are cleaned at the next start), or use another --run-id";

/// A setting of existing service `service` that the loop cannot work with.
fn incompatible(
    service: &str,
    setting: &'static str,
    found: String,
    required: String,
) -> OpenFailure {
    OpenFailure::Fail(TransportError::IncompatibleService {
        service: service.to_string(),
        setting,
        found,
        required,
    })
}

/// The open errors that mean the same for either kind of service.
enum SharedOpenError {
    /// Another process is creating or removing the service.
    Race,
    /// The service is of another messaging pattern.
    MessagingPattern,
    /// The service has attributes.
    Attributes,
    /// The service admits fewer nodes than the loop needs.
    TooFewNodes,
    /// The service's nodes are all in use.
    NodesInUse,
    /// The service is of another iceoryx2 version.
    VersionMismatch,
    /// This user may not open the service.
    Permissions,
    /// The service's files are missing or corrupted.
    Corrupted,
    /// iceoryx2 could not record this node's use of the service.
    ServiceTag,
    /// iceoryx2 failed inside.
    Internal,
}

/// What `shared`, iceoryx2's open error `e` of service `service` of
/// `pattern`, means; `max_nodes` reads the existing service's node limit.
fn shared_open_failure(
    service: &str,
    pattern: &str,
    max_nodes: impl Fn() -> Option<usize>,
    shared: SharedOpenError,
    e: &impl Debug,
) -> OpenFailure {
    use SharedOpenError as S;
    let found_nodes = |show: fn(usize) -> String| max_nodes().map_or(UNKNOWN.to_string(), show);
    let nodes = format!("at least {MIN_NODES_PER_SERVICE} (the plant's and the controller's node)");
    match shared {
        S::Race => OpenFailure::Retry(format!("{e:?}")),
        S::MessagingPattern => incompatible(
            service,
            "messaging pattern",
            "another pattern".into(),
            pattern.into(),
        ),
        S::Attributes => incompatible(
            service,
            "attributes",
            UNKNOWN.into(),
            "none (the loop requires no attribute)".into(),
        ),
        S::TooFewNodes => incompatible(service, "max_nodes", found_nodes(|n| n.to_string()), nodes),
        S::NodesInUse => incompatible(
            service,
            "max_nodes",
            found_nodes(|n| format!("{n} (all in use)")),
            format!("{nodes} and a free one for this process"),
        ),
        S::VersionMismatch => OpenFailure::Fail(TransportError::Iceoryx2VersionMismatch {
            service: service.to_string(),
        }),
        S::Permissions => unusable(service, "this user may not open it", UNUSABLE_FIX),
        S::Corrupted => unusable(service, "its files are missing or corrupted", UNUSABLE_FIX),
        S::ServiceTag => unusable(
            service,
            "iceoryx2 could not record this node's use of it (the domain root's nodes directory)",
            UNUSABLE_FIX,
        ),
        S::Internal => OpenFailure::Fail(ipc_err(format!("opening service {service}"), e)),
    }
}

/// Map every open error iceoryx2 0.10 gives for a pub/sub service.
fn pubsub_open_failure<T: ZeroCopySend>(
    service: &str,
    sname: &ServiceName,
    e: PublishSubscribeOpenError,
) -> OpenFailure {
    use PublishSubscribeOpenError as E;
    let found =
        |pick: fn(&iceoryx2::service::static_config::publish_subscribe::StaticConfig) -> String| {
            existing(sname, MessagingPattern::PublishSubscribe)
                .map_or(UNKNOWN.to_string(), |c| pick(c.publish_subscribe()))
        };
    let setting = |setting, found, required| incompatible(service, setting, found, required);
    let shared = |s| {
        let max_nodes = || {
            existing(sname, MessagingPattern::PublishSubscribe)
                .map(|c| c.publish_subscribe().max_nodes())
        };
        shared_open_failure(service, "publish-subscribe", max_nodes, s, &e)
    };
    let types = |found: String| {
        OpenFailure::Fail(TransportError::IncompatibleTypes {
            service: service.to_string(),
            found,
            required: our_type::<T>(),
        })
    };
    match e {
        E::DoesNotExist | E::Interrupt | E::HangsInCreation | E::IsMarkedForDestruction => {
            shared(SharedOpenError::Race)
        }
        E::IncompatibleTypes => types(
            existing(sname, MessagingPattern::PublishSubscribe)
                .map_or("another payload type".to_string(), |c| carried(&c)),
        ),
        // Type definitions belong to serialised (FlatBuffers) payloads; ours is fixed-size.
        E::UnableToAcquireTypeDefinition | E::InvalidTypeDefinition => {
            types("a serialised payload with a type definition".to_string())
        }
        E::IncompatibleMessagingPattern => shared(SharedOpenError::MessagingPattern),
        E::IncompatibleAttributes => shared(SharedOpenError::Attributes),
        E::DoesNotSupportRequestedMinBufferSize => setting(
            "subscriber_max_buffer_size",
            found(|c| c.subscriber_max_buffer_size().to_string()),
            "at least 1".into(),
        ),
        E::DoesNotSupportRequestedMinHistorySize => setting(
            "history_size",
            found(|c| c.history_size().to_string()),
            SERVICE_HISTORY.to_string(),
        ),
        E::DoesNotSupportRequestedMinSubscriberBorrowedSamples => setting(
            "subscriber_max_borrowed_samples",
            found(|c| c.subscriber_max_borrowed_samples().to_string()),
            format!("at least {BORROWED_SAMPLES}"),
        ),
        E::DoesNotSupportRequestedAmountOfPublishers => setting(
            "max_publishers",
            found(|c| c.max_publishers().to_string()),
            "at least 1".into(),
        ),
        E::DoesNotSupportRequestedAmountOfSubscribers => setting(
            "max_subscribers",
            found(|c| c.max_subscribers().to_string()),
            "at least 1".into(),
        ),
        E::DoesNotSupportRequestedAmountOfNodes => shared(SharedOpenError::TooFewNodes),
        E::ExceedsMaxNumberOfNodes => shared(SharedOpenError::NodesInUse),
        E::IncompatibleOverflowBehavior => setting(
            "enable_safe_overflow",
            found(|c| c.has_safe_overflow().to_string()),
            SAFE_OVERFLOW.to_string(),
        ),
        E::VersionMismatch => shared(SharedOpenError::VersionMismatch),
        E::InsufficientPermissions => shared(SharedOpenError::Permissions),
        E::ServiceInCorruptedState => shared(SharedOpenError::Corrupted),
        E::UnableToCreateServiceTag => shared(SharedOpenError::ServiceTag),
        E::InternalFailure => shared(SharedOpenError::Internal),
    }
}

/// Map every open error iceoryx2 0.10 gives for an event service.
fn event_open_failure(service: &str, sname: &ServiceName, e: EventOpenError) -> OpenFailure {
    use EventOpenError as E;
    let found = |pick: fn(&iceoryx2::service::static_config::event::StaticConfig) -> String| {
        existing(sname, MessagingPattern::Event).map_or(UNKNOWN.to_string(), |c| pick(c.event()))
    };
    let setting = |setting, found, required| incompatible(service, setting, found, required);
    let shared = |s| {
        let max_nodes = || existing(sname, MessagingPattern::Event).map(|c| c.event().max_nodes());
        shared_open_failure(service, "event", max_nodes, s, &e)
    };
    // The loop requires nothing of a deadline, an event id or the notifier
    // lifecycle events: iceoryx2 reports these only for requirements we never set.
    let any = || "any (the loop requires nothing of it)".to_string();
    match e {
        E::DoesNotExist | E::Interrupt | E::HangsInCreation | E::IsMarkedForDestruction => {
            shared(SharedOpenError::Race)
        }
        E::IncompatibleMessagingPattern => shared(SharedOpenError::MessagingPattern),
        E::IncompatibleAttributes => shared(SharedOpenError::Attributes),
        E::IncompatibleDeadline => {
            setting("deadline", found(|c| format!("{:?}", c.deadline())), any())
        }
        E::IncompatibleNotifierCreatedEvent => setting(
            "notifier_created_event",
            found(|c| format!("{:?}", c.notifier_created_event())),
            any(),
        ),
        E::IncompatibleNotifierDroppedEvent => setting(
            "notifier_dropped_event",
            found(|c| format!("{:?}", c.notifier_dropped_event())),
            any(),
        ),
        E::IncompatibleNotifierDeadEvent => setting(
            "notifier_dead_event",
            found(|c| format!("{:?}", c.notifier_dead_event())),
            any(),
        ),
        E::DoesNotSupportRequestedAmountOfNotifiers => setting(
            "max_notifiers",
            found(|c| c.max_notifiers().to_string()),
            "at least 1".into(),
        ),
        E::DoesNotSupportRequestedAmountOfListeners => setting(
            "max_listeners",
            found(|c| c.max_listeners().to_string()),
            "at least 1".into(),
        ),
        E::DoesNotSupportRequestedMaxEventId => setting(
            "event_id_max_value",
            found(|c| c.event_id_max_value().to_string()),
            any(),
        ),
        E::DoesNotSupportRequestedAmountOfNodes => shared(SharedOpenError::TooFewNodes),
        E::ExceedsMaxNumberOfNodes => shared(SharedOpenError::NodesInUse),
        E::VersionMismatch => shared(SharedOpenError::VersionMismatch),
        E::InsufficientPermissions => shared(SharedOpenError::Permissions),
        E::ServiceInCorruptedState => shared(SharedOpenError::Corrupted),
        E::UnableToCreateServiceTag => shared(SharedOpenError::ServiceTag),
        E::InternalFailure => shared(SharedOpenError::Internal),
    }
}

/// A kind of iceoryx2 service the loop opens (publish-subscribe of one
/// payload type, event): how one is opened and created, what an opened one
/// must allow, and what its open errors mean.
trait ServiceKind {
    /// The opened service.
    type Service;
    /// iceoryx2's error on opening one.
    type OpenError: Debug;
    /// Open the existing service `sname`.
    fn open(node: &Node<Ipc>, sname: &ServiceName) -> Result<Self::Service, Self::OpenError>;
    /// The open error that says the service does not exist (create it then).
    fn does_not_exist(e: &Self::OpenError) -> bool;
    /// Create service `sname` with our settings; iceoryx2's error in words.
    fn create(node: &Node<Ipc>, sname: &ServiceName) -> Result<Self::Service, String>;
    /// Check an opened service `name` against what the loop needs.
    fn check(name: &str, service: &Self::Service) -> Result<(), TransportError>;
    /// What a failed open of `name` means.
    fn open_failure(name: &str, sname: &ServiceName, e: Self::OpenError) -> OpenFailure;
}

/// Publish-subscribe services of payload `T`.
struct PubSubKind<T>(std::marker::PhantomData<T>);

impl<T: Debug + Copy + ZeroCopySend> ServiceKind for PubSubKind<T> {
    type Service = PubSub<T>;
    type OpenError = PublishSubscribeOpenError;

    fn open(node: &Node<Ipc>, sname: &ServiceName) -> Result<PubSub<T>, Self::OpenError> {
        node.service_builder(sname).publish_subscribe::<T>().open()
    }

    fn does_not_exist(e: &Self::OpenError) -> bool {
        matches!(e, PublishSubscribeOpenError::DoesNotExist)
    }

    fn create(node: &Node<Ipc>, sname: &ServiceName) -> Result<PubSub<T>, String> {
        node.service_builder(sname)
            .publish_subscribe::<T>()
            .history_size(SERVICE_HISTORY)
            .subscriber_max_buffer_size(SERVICE_MAX_BUFFER)
            .enable_safe_overflow(SAFE_OVERFLOW)
            .max_publishers(max_publishers())
            .max_subscribers(max_subscribers())
            .create()
            .map_err(|e| format!("{e:?}"))
    }

    fn check(name: &str, service: &PubSub<T>) -> Result<(), TransportError> {
        let c = service.static_config();
        check_pubsub_settings(
            name,
            c.history_size(),
            c.has_safe_overflow(),
            c.max_nodes(),
            c.subscriber_max_borrowed_samples(),
        )
    }

    fn open_failure(name: &str, sname: &ServiceName, e: Self::OpenError) -> OpenFailure {
        pubsub_open_failure::<T>(name, sname, e)
    }
}

/// Event services (created with iceoryx2's defaults).
struct EventKind;

impl ServiceKind for EventKind {
    type Service = EventService;
    type OpenError = EventOpenError;

    fn open(node: &Node<Ipc>, sname: &ServiceName) -> Result<EventService, EventOpenError> {
        node.service_builder(sname).event().open()
    }

    fn does_not_exist(e: &EventOpenError) -> bool {
        matches!(e, EventOpenError::DoesNotExist)
    }

    fn create(node: &Node<Ipc>, sname: &ServiceName) -> Result<EventService, String> {
        node.service_builder(sname)
            .event()
            .create()
            .map_err(|e| format!("{e:?}"))
    }

    fn check(name: &str, service: &EventService) -> Result<(), TransportError> {
        check_event_settings(name, service.static_config().max_nodes())
    }

    fn open_failure(name: &str, sname: &ServiceName, e: EventOpenError) -> OpenFailure {
        event_open_failure(name, sname, e)
    }
}

/// Open service `name` of kind `K` with only what the loop needs, or create
/// it with our settings when it does not exist; retry a race with another
/// process until `until` ([`SETUP_DEADLINE`] after the side's set-up began).
fn open_service<K: ServiceKind>(
    node: &Node<Ipc>,
    name: &str,
    until: Monotonic,
) -> Result<K::Service, TransportError> {
    let sname = service_name(name)?;
    // The service's segments get predictable names (the run id is on the command line).
    guard_shared_memory()?;
    let mut last = None;
    while last.is_none() || !until.has_passed() {
        let retry = match K::open(node, &sname) {
            Ok(s) => {
                K::check(name, &s)?;
                return Ok(s);
            }
            Err(e) if K::does_not_exist(&e) => match K::create(node, &sname) {
                Ok(s) => return Ok(s),
                // Another process created it meanwhile (or is at it): open it next time.
                Err(why) => why,
            },
            Err(e) => match K::open_failure(name, &sname, e) {
                OpenFailure::Retry(why) => why,
                OpenFailure::Fail(err) => return Err(err),
            },
        };
        last = Some(retry);
        std::thread::sleep(OPEN_RETRY);
    }
    Err(not_opened(name, last))
}

/// Open pub/sub service `name` ([`open_service`]): no history, safe
/// overflow, enough nodes and borrowed samples; created with our settings.
pub(crate) fn pubsub<T: Debug + Copy + ZeroCopySend>(
    node: &Node<Ipc>,
    name: &str,
    until: Monotonic,
) -> Result<PubSub<T>, TransportError> {
    open_service::<PubSubKind<T>>(node, name, until)
}

/// Open event service `name` ([`open_service`]): any settings with
/// [`MIN_NODES_PER_SERVICE`] nodes; created with iceoryx2's defaults.
pub(crate) fn event(
    node: &Node<Ipc>,
    name: &str,
    until: Monotonic,
) -> Result<EventService, TransportError> {
    open_service::<EventKind>(node, name, until)
}

/// The error of a port that cannot be created because the service's slots
/// for that kind of port are all in use.
fn slots_taken(service: &str, setting: &'static str, max: usize) -> TransportError {
    TransportError::IncompatibleService {
        service: service.to_string(),
        setting,
        found: format!("{max} (all in use by live ports)"),
        required: "a free one for this process (is another process of this run id subscribed?)"
            .to_string(),
    }
}

/// A port just created for service `name`, or the typed error:
/// [`slots_taken`] when `taken` says the service's slots for that kind of
/// port (`setting`, `max` of them) are all in use.
fn port<P, E: Debug>(
    created: Result<P, E>,
    taken: impl Fn(&E) -> bool,
    name: &str,
    kind: &str,
    setting: &'static str,
    max: impl FnOnce() -> usize,
) -> Result<P, TransportError> {
    match created {
        Ok(p) => Ok(p),
        Err(e) if taken(&e) => Err(slots_taken(name, setting, max())),
        Err(e) => Err(ipc_err(format!("creating the {name} {kind}"), e)),
    }
}

/// A subscriber of `service` with a buffer of `buffer` samples.
fn subscriber<T: Debug + Copy + ZeroCopySend>(
    service: &PubSub<T>,
    name: &str,
    buffer: usize,
) -> Result<Subscriber<Ipc, T, ()>, TransportError> {
    port(
        service.subscriber_builder().buffer_size(buffer).create(),
        |e| matches!(e, SubscriberCreateError::ExceedsMaxSupportedSubscribers),
        name,
        "subscriber",
        "max_subscribers",
        || service.static_config().max_subscribers(),
    )
}

/// A listener of event service `name`.
fn listener(service: &EventService, name: &str) -> Result<Listener<Ipc>, TransportError> {
    port(
        service.listener_builder().create(),
        |e| matches!(e, ListenerCreateError::ExceedsMaxSupportedListeners),
        name,
        "listener",
        "max_listeners",
        || service.static_config().max_listeners(),
    )
}

/// A notifier of event service `name`.
fn notifier(service: &EventService, name: &str) -> Result<Notifier<Ipc>, TransportError> {
    port(
        service.notifier_builder().create(),
        |e| matches!(e, NotifierCreateError::ExceedsMaxSupportedNotifiers),
        name,
        "notifier",
        "max_notifiers",
        || service.static_config().max_notifiers(),
    )
}

/// The measurement queue of a controller on a `y` service that allows
/// subscriber buffers of `service_max` samples: [`MEASUREMENT_QUEUE`], or
/// less where a foreign creator allowed less (a stall of more periods then
/// shows up as gaps; lockstep needs one).
pub fn measurement_queue(service_max: usize) -> usize {
    MEASUREMENT_QUEUE.min(service_max).max(1)
}

/// The side's set-up: `open` within [`SETUP_DEADLINE`] (its retries end
/// there with a typed error), under a [`HangGuard`] for calls that never return.
pub(crate) fn set_up<P>(
    side: &str,
    open: impl FnOnce(Monotonic) -> Result<P, TransportError>,
) -> Result<P, TransportError> {
    quiet_iceoryx2_log();
    domain::domain()?;
    let _guard = HangGuard::arm(
        format!("setting up the {side}'s iceoryx2 ports"),
        SETUP_HANG_LIMIT,
    );
    open(Monotonic::now().after(SETUP_DEADLINE))
}

/// Create the one publisher of a service: the claim of one side of the run.
/// A slot held by a dead node's port is freed by removing the dead nodes;
/// a slot held by a live process is [`TransportError::RunTaken`], naming it.
fn claim<T: Debug + Copy + ZeroCopySend>(
    service: &PubSub<T>,
    run: &RunId,
    what: &str,
    holder_node: &str,
) -> Result<Publisher<Ipc, T, ()>, TransportError> {
    use iceoryx2::port::publisher::PublisherCreateError;
    for _ in 0..CLAIM_ATTEMPTS {
        match service.publisher_builder().create() {
            Ok(p) => return Ok(p),
            Err(PublisherCreateError::ExceedsMaxSupportedPublishers) => {
                if remove_stale_nodes()? == 0 {
                    break;
                }
            }
            Err(e) => return Err(ipc_err(format!("creating the {what} publisher"), e)),
        }
    }
    let holders = live_nodes_named(holder_node)?;
    let who = match holders.first() {
        Some(pid) => format!("process {pid} ({holder_node})"),
        None => "another process".to_string(),
    };
    Err(TransportError::RunTaken {
        run: run.to_string(),
        detail: format!("{who} already sends its {what}"),
    })
}

/// Publish one value through a loaned sample; returns how many subscribers got it
/// (0 means it was lost: no subscriber existed yet).
pub fn publish<T: Debug + Copy + ZeroCopySend>(
    publisher: &Publisher<Ipc, T, ()>,
    value: T,
) -> Result<usize, TransportError> {
    let sample = publisher
        .loan_uninit()
        .map_err(|e| ipc_err("loaning a sample", e))?;
    sample
        .write_payload(value)
        .send()
        .map_err(|e| ipc_err("sending a sample", e))
}

/// Take the oldest unread value, if any.
pub fn take<T: Debug + Copy + ZeroCopySend>(
    subscriber: &Subscriber<Ipc, T, ()>,
) -> Result<Option<T>, TransportError> {
    match subscriber.receive() {
        Ok(Some(sample)) => Ok(Some(*sample.payload())),
        Ok(None) => Ok(None),
        Err(e) => Err(ipc_err("receiving a sample", e)),
    }
}

/// Waits for the peer's next sample, by busy polling or on an event.
pub struct Waiter<'a> {
    mode: Wait,
    listener: &'a Listener<Ipc>,
}

impl<'a> Waiter<'a> {
    /// A waiter in `mode` that blocks on `listener` in event mode.
    pub fn new(mode: Wait, listener: &'a Listener<Ipc>) -> Waiter<'a> {
        Waiter { mode, listener }
    }

    /// The wake-up mode.
    pub fn mode(&self) -> Wait {
        self.mode
    }

    /// Call `poll` until it yields a value or `deadline` passes (every wait
    /// has one); `Ok(None)` means the deadline passed.
    pub fn wait_for<T>(
        &self,
        deadline: Monotonic,
        mut poll: impl FnMut() -> Result<Option<T>, TransportError>,
    ) -> Result<Option<T>, TransportError> {
        let mut spins: u32 = 0;
        loop {
            if let Some(v) = poll()? {
                return Ok(Some(v));
            }
            let remaining = deadline.remaining();
            if remaining.is_zero() {
                return Ok(None);
            }
            match self.mode {
                Wait::Poll => {
                    if spins < SPIN_BEFORE_YIELD {
                        spins += 1;
                        std::hint::spin_loop();
                    } else {
                        std::thread::yield_now();
                    }
                }
                Wait::Event => {
                    // A notification sent between `poll` and here is pending in the
                    // listener, so this returns at once: no lost wake-up.
                    match self
                        .listener
                        .timed_wait(|_| {}, remaining.min(MAX_EVENT_WAIT))
                    {
                        // A signal (SIGCONT after a stop, SIGTERM's handler)
                        // ends the wait early: look again, the deadline holds.
                        Ok(_) | Err(ListenerWaitError::InterruptSignal) => {}
                        Err(e) => return Err(ipc_err("waiting for an event", e)),
                    }
                }
            }
        }
    }

    /// Drop notifications that are already pending (after a restart of the peer).
    pub fn drain(&self) -> Result<(), TransportError> {
        self.listener
            .try_wait(|_| {})
            .map(|_| ())
            .map_err(|e| ipc_err("draining events", e))
    }
}

/// Notify the peer if it waits on events.
pub fn notify(notifier: &Notifier<Ipc>, peer_waits_on_events: bool) -> Result<(), TransportError> {
    if peer_waits_on_events {
        match notifier.notify() {
            // Delivered; a deadline a foreign creator set on the service was
            // missed, or its clock not read: an event here is a doorbell, not a schedule.
            Ok(_)
            | Err(
                NotifierNotifyError::MissedDeadline
                | NotifierNotifyError::UnableToAcquireElapsedTime,
            ) => {}
            Err(e) => return Err(ipc_err("notifying the peer", e)),
        }
    }
    Ok(())
}

/// The five services of a run, opened (or created) by either side.
struct RunServices {
    y: PubSub<Measurement>,
    u: PubSub<Actuation>,
    hello: PubSub<Hello>,
    y_ready: EventService,
    u_ready: EventService,
}

impl RunServices {
    /// Open the services of `run` through `node`, in the order both sides use.
    fn open(
        node: &Node<Ipc>,
        run: &RunId,
        until: Monotonic,
    ) -> Result<RunServices, TransportError> {
        Ok(RunServices {
            y: pubsub::<Measurement>(node, &run.service("y"), until)?,
            u: pubsub::<Actuation>(node, &run.service("u"), until)?,
            hello: pubsub::<Hello>(node, &run.service("hello"), until)?,
            y_ready: event(node, &run.service("y-ready"), until)?,
            u_ready: event(node, &run.service("u-ready"), until)?,
        })
    }
}

/// The plant's ports.
pub struct PlantPorts {
    /// The node (kept alive with the ports).
    pub node: Node<Ipc>,
    /// y\[k\] out.
    pub measurements: Publisher<Ipc, Measurement, ()>,
    /// u\[k\] in.
    pub actuations: Subscriber<Ipc, Actuation, ()>,
    /// Controllers announcing themselves.
    pub hellos: Subscriber<Ipc, Hello, ()>,
    /// Tells an event-waiting controller that y\[k\] is there.
    pub y_ready: Notifier<Ipc>,
    /// Wakes the plant when u\[k\] is there (event mode).
    pub u_ready: Listener<Ipc>,
    /// The `y` service (for its subscriber count).
    y_service: PubSub<Measurement>,
}

impl PlantPorts {
    /// How many subscribers `y` has now (the controller's, or a relay's).
    pub fn y_subscribers(&self) -> usize {
        self.y_service.dynamic_config().number_of_subscribers()
    }

    /// Open (or create) the run's services and the plant's ports. The plant's
    /// subscribers exist when this returns, so nothing a controller sends later is lost.
    pub fn open(run: &RunId) -> Result<PlantPorts, TransportError> {
        set_up("plant", |until| PlantPorts::open_by(run, until))
    }

    fn open_by(run: &RunId, until: Monotonic) -> Result<PlantPorts, TransportError> {
        let node = node(&plant_node_name(run))?;
        let RunServices {
            y,
            u,
            hello,
            y_ready,
            u_ready,
        } = RunServices::open(&node, run, until)?;
        Ok(PlantPorts {
            measurements: claim(&y, run, "measurements", &plant_node_name(run))?,
            actuations: subscriber(&u, &run.service("u"), PLANT_SUBSCRIBER_BUFFER)?,
            hellos: subscriber(&hello, &run.service("hello"), PLANT_SUBSCRIBER_BUFFER)?,
            y_ready: notifier(&y_ready, &run.service("y-ready"))?,
            u_ready: listener(&u_ready, &run.service("u-ready"))?,
            y_service: y,
            node,
        })
    }
}

/// The controller's ports.
pub struct ControllerPorts {
    /// The node (kept alive with the ports).
    pub node: Node<Ipc>,
    /// y\[k\] in.
    pub measurements: Subscriber<Ipc, Measurement, ()>,
    /// The measurements its subscriber holds ([`measurement_queue`]).
    pub measurement_queue: usize,
    /// u\[k\] out.
    pub actuations: Publisher<Ipc, Actuation, ()>,
    /// Announces this controller to the plant.
    pub hellos: Publisher<Ipc, Hello, ()>,
    /// Wakes the controller when y\[k\] is there (event mode).
    pub y_ready: Listener<Ipc>,
    /// Tells an event-waiting plant that u\[k\] is there.
    pub u_ready: Notifier<Ipc>,
}

impl ControllerPorts {
    /// Open (or create) the run's services and the controller's ports. The
    /// measurement subscriber exists when this returns: a [`Hello`] sent
    /// afterwards guarantees the plant's first sample reaches it.
    pub fn open(run: &RunId) -> Result<ControllerPorts, TransportError> {
        set_up("controller", |until| ControllerPorts::open_by(run, until))
    }

    fn open_by(run: &RunId, until: Monotonic) -> Result<ControllerPorts, TransportError> {
        let node = node(&controller_node_name(run))?;
        let RunServices {
            y,
            u,
            hello,
            y_ready,
            u_ready,
        } = RunServices::open(&node, run, until)?;
        let queue = measurement_queue(y.static_config().subscriber_max_buffer_size());
        if queue < MEASUREMENT_QUEUE {
            eprintln!(
                "warning: service {} allows a subscriber buffer of {queue} (this loop creates it with {MEASUREMENT_QUEUE}): a controller stalled for more than {queue} periods finds older measurements replaced (counted as gaps)",
                run.service("y")
            );
        }
        Ok(ControllerPorts {
            measurements: subscriber(&y, &run.service("y"), queue)?,
            measurement_queue: queue,
            actuations: claim(&u, run, "actuations", &controller_node_name(run))?,
            hellos: claim(&hello, run, "hellos", &controller_node_name(run))?,
            y_ready: listener(&y_ready, &run.service("y-ready"))?,
            u_ready: notifier(&u_ready, &run.service("u-ready"))?,
            node,
        })
    }
}

/// Sequence bookkeeping of one receiving direction: gaps and duplicates are
/// counted, never silent.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SeqCounter {
    /// The last sequence number accepted.
    pub last: Option<u64>,
    /// Numbers skipped (samples that never arrived).
    pub lost: u64,
    /// Samples that repeated or went back to an accepted number.
    pub duplicated: u64,
    /// Samples accepted in order.
    pub received: u64,
}

/// What [`SeqCounter::accept`] made of a sequence number.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SeqVerdict {
    /// The next number (or the first one seen).
    InOrder,
    /// Newer than expected: this many numbers in between were lost.
    Gap(u64),
    /// Not newer than the last accepted one: drop it.
    Duplicate,
}

impl SeqCounter {
    /// Account for `seq`.
    pub fn accept(&mut self, seq: u64) -> SeqVerdict {
        let verdict = match self.last {
            None => SeqVerdict::InOrder,
            Some(last) if seq == last + 1 => SeqVerdict::InOrder,
            Some(last) if seq > last => SeqVerdict::Gap(seq - last - 1),
            Some(_) => SeqVerdict::Duplicate,
        };
        match verdict {
            SeqVerdict::InOrder => self.received += 1,
            SeqVerdict::Gap(n) => {
                self.lost += n;
                self.received += 1;
            }
            SeqVerdict::Duplicate => {
                self.duplicated += 1;
                return verdict;
            }
        }
        self.last = Some(seq);
        verdict
    }

    /// Forget the last number (a new peer starts its own count).
    pub fn restart(&mut self) {
        self.last = None;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Set in the child of [`a_hang_guard_that_is_not_disarmed_ends_the_process_with_the_error`].
    const HANG_CHILD_ENV: &str = "HINF_WIRE_HANG_GUARD_CHILD";

    /// The child's guard limit.
    const CHILD_LIMIT: Duration = Duration::from_millis(200);

    /// What the child "hangs" in: far past its guard.
    const CHILD_HANG: Duration = Duration::from_secs(60);

    #[test]
    fn hang_guard_child() {
        // Only as the child of the test below: a call that does not return in time.
        if std::env::var_os(HANG_CHILD_ENV).is_some() {
            let _guard = HangGuard::arm("the child's stuck call", CHILD_LIMIT);
            std::thread::sleep(CHILD_HANG);
        }
    }

    #[test]
    fn a_hang_guard_that_is_not_disarmed_ends_the_process_with_the_error() {
        let out = std::process::Command::new(std::env::current_exe().unwrap())
            .args([
                "--exact",
                "transport::tests::hang_guard_child",
                "--nocapture",
            ])
            .env(HANG_CHILD_ENV, "1")
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(i32::from(Exit::Failed.code())));
        let stdout = String::from_utf8_lossy(&out.stdout);
        let err = stdout
            .lines()
            .find_map(|l| match Event::parse(l) {
                Some(Event::Error { message, .. }) => Some(message),
                _ => None,
            })
            .unwrap_or_else(|| panic!("no error event: {stdout}"));
        assert_eq!(
            err,
            TransportError::Deadline {
                what: "the child's stuck call".into(),
                limit: CHILD_LIMIT
            }
            .to_string()
        );
        // A guard dropped in time does nothing (this process is still here).
        drop(HangGuard::arm("nothing", CHILD_LIMIT));
        std::thread::sleep(CHILD_LIMIT * 2);
    }

    #[test]
    fn the_measurement_queue_is_ours_or_what_a_foreign_service_allows() {
        assert_eq!(measurement_queue(SERVICE_MAX_BUFFER), MEASUREMENT_QUEUE);
        assert_eq!(measurement_queue(4 * MEASUREMENT_QUEUE), MEASUREMENT_QUEUE);
        // iceoryx2's default buffer is 2.
        assert_eq!(measurement_queue(2), 2);
        assert_eq!(measurement_queue(0), 1);
    }

    #[test]
    fn each_setting_the_loop_cannot_work_with_is_named_with_what_it_must_be() {
        let ok = (
            SERVICE_HISTORY,
            SAFE_OVERFLOW,
            MIN_NODES_PER_SERVICE,
            BORROWED_SAMPLES,
        );
        assert!(check_pubsub_settings("s", ok.0, ok.1, ok.2, ok.3).is_ok());
        let cases = [
            ((1, ok.1, ok.2, ok.3), "history_size", "1"),
            (
                (ok.0, !SAFE_OVERFLOW, ok.2, ok.3),
                "enable_safe_overflow",
                "false",
            ),
            ((ok.0, ok.1, 1, ok.3), "max_nodes", "1"),
            (
                (ok.0, ok.1, ok.2, 0),
                "subscriber_max_borrowed_samples",
                "0",
            ),
        ];
        for ((history, overflow, nodes, borrowed), want_setting, want_found) in cases {
            match check_pubsub_settings("s", history, overflow, nodes, borrowed) {
                Err(TransportError::IncompatibleService { setting, found, .. }) => {
                    assert_eq!((setting, found.as_str()), (want_setting, want_found))
                }
                other => panic!("{want_setting}: {other:?}"),
            }
        }
        assert!(check_event_settings("s", MIN_NODES_PER_SERVICE).is_ok());
        let e = check_event_settings("s", 1).unwrap_err();
        assert_eq!(e.exit(), Exit::Incompatible);
        assert!(e.to_string().contains("max_nodes = 1"), "{e}");
    }

    #[test]
    fn service_names_carry_the_run_id() {
        assert_eq!("abc".parse::<RunId>().unwrap().service("y"), "hinf/abc/y");
    }

    #[test]
    fn gaps_and_duplicates_are_counted() {
        let mut c = SeqCounter::default();
        assert_eq!(c.accept(5), SeqVerdict::InOrder);
        assert_eq!(c.accept(6), SeqVerdict::InOrder);
        assert_eq!(c.accept(9), SeqVerdict::Gap(2));
        assert_eq!(c.accept(9), SeqVerdict::Duplicate);
        assert_eq!(c.accept(3), SeqVerdict::Duplicate);
        assert_eq!(c.accept(10), SeqVerdict::InOrder);
        assert_eq!((c.received, c.lost, c.duplicated), (4, 2, 2));
    }

    #[test]
    fn one_process_can_talk_to_itself_through_the_mailbox() {
        quiet_iceoryx2_log();
        let run = RunId::fresh();
        let plant = PlantPorts::open(&run).unwrap();
        let ctl = ControllerPorts::open(&run).unwrap();
        let m = Measurement {
            seq: 3,
            y: 0.25,
            ..Default::default()
        };
        assert_eq!(publish(&plant.measurements, m).unwrap(), 1);
        // Measurements queue in order; past MEASUREMENT_QUEUE the oldest go.
        let extra = 3;
        for i in 1..(MEASUREMENT_QUEUE as u64 + extra) {
            publish(&plant.measurements, Measurement { seq: 3 + i, ..m }).unwrap();
        }
        for i in 0..MEASUREMENT_QUEUE as u64 {
            let got = take(&ctl.measurements).unwrap().map(|s| s.seq);
            assert_eq!(got, Some(3 + extra + i));
        }
        assert_eq!(take(&ctl.measurements).unwrap(), None);
        // Actuations: one slot, safe overflow: the newest replaces the unread one.
        let a = Actuation {
            seq: 1,
            ..Default::default()
        };
        publish(&ctl.actuations, a).unwrap();
        let a2 = Actuation { seq: 2, ..a };
        publish(&ctl.actuations, a2).unwrap();
        assert_eq!(take(&plant.actuations).unwrap(), Some(a2));
        assert_eq!(take(&plant.actuations).unwrap(), None);
        let waiter = Waiter::new(Wait::Event, &ctl.y_ready);
        let got = waiter.wait_for(Monotonic::now().after(Duration::from_millis(5)), || {
            take(&ctl.measurements)
        });
        assert_eq!(got.unwrap(), None, "nothing sent: the deadline passes");
    }
}
