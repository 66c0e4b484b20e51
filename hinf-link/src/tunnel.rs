//! Driving one tunnel: iceoryx2's `Link<ipc::Service, Tunnel<ZenohCarrier>>`
//! (what `iox2-link-tunnel-zenoh` builds), woken without the CLI's 100 ms
//! default poll:
//!
//! - **reactive**: the carrier's wake (`Link::listener`) fires when the peer
//!   sends data or changes its offers (`--reactive` of the CLI);
//! - **local events**: a listener on each of the loop's event services given
//!   with `--wake-on` (`y-ready` on the plant's host, `u-ready` on the
//!   controller's): our processes notify right after they publish, so a
//!   sample crosses at once (`--listener` of the CLI);
//! - **discovery tick** ([`DISCOVERY_TICK`]): iceoryx2 tells nobody when a
//!   local service appears or a hello is published (the controller publishes
//!   its hello without an event), so the tunnel also looks every tick. No
//!   sample of a running loop waits for it.
//!
//! - **doorbell** (`--ring-after`): the peer's sample and the notification
//!   that follows it travel on two zenoh keys and may be taken in either
//!   order, and a notification relayed before its sample wakes our process
//!   too early (it then sleeps until its next check, up to 100 ms). So after
//!   every propagation the peer's data woke, the tunnel notifies the local
//!   process's wake-up event itself, once the sample is in place.
//!
//! Each wake propagates first (the sample that woke it), then discovers,
//! then propagates what discovery opened.

use std::collections::BTreeSet;
use std::time::Duration;

use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::prelude::*;
use iceoryx2_integrations_zenoh_link_carrier::ZenohCarrier;
use iceoryx2_link::Link;
use iceoryx2_link_tunnel::Tunnel;

use crate::peer_config::{self, Endpoints, PeerConfigError};

/// The tunnel as iceoryx2 0.10 composes it.
pub type ZenohTunnel = Link<ipc::Service, Tunnel<ZenohCarrier>>;

/// The default discovery tick: the handshake's hellos come every
/// `hinf_wire::HELLO_INTERVAL` (5 ms), so a 10 ms tick admits a controller
/// within a few hellos; a running loop's samples never wait for it.
pub const DISCOVERY_TICK: Duration = Duration::from_millis(10);

/// The event id of a doorbell: iceoryx2's default, what our processes'
/// notifiers send (their waiters take any id).
const DOORBELL_EVENT_ID: usize = 0;

/// The line a tunnel prints on stdout once it is set up (the launcher waits for it).
pub const READY_LINE: &str = "hinf-link-tunnel: ready";

/// The prefix of the line printed whenever the set of bridged services changes.
pub const BRIDGED_LINE: &str = "hinf-link-tunnel: bridged";

/// A tunnel that cannot start or stopped on an error, with the condition named.
#[derive(Debug, thiserror::Error)]
pub enum TunnelError {
    /// The zenoh config.
    #[error(transparent)]
    PeerConfig(#[from] PeerConfigError),
    /// The loop's iceoryx2 domain (`HINF_IOX2_ROOT`).
    #[error(transparent)]
    Transport(#[from] hinf_wire::transport::TransportError),
    /// The domain itself.
    #[error(transparent)]
    Domain(#[from] hinf_wire::domain::DomainError),
    /// An iceoryx2 or zenoh call failed.
    #[error("{what}: {detail}")]
    Link {
        /// What was being done.
        what: String,
        /// The library's error.
        detail: String,
    },
    /// A service name for `--wake-on` or `--allow` that iceoryx2 refuses.
    #[error("service name {name:?}: {detail}")]
    ServiceName {
        /// The name.
        name: String,
        /// iceoryx2's complaint.
        detail: String,
    },
    /// The discovery tick is zero.
    #[error("the discovery tick must be longer than 0 ms")]
    ZeroTick,
}

fn link_err(what: impl Into<String>, e: impl std::fmt::Debug) -> TunnelError {
    TunnelError::Link {
        what: what.into(),
        detail: format!("{e:?}"),
    }
}

/// What one tunnel is started with.
#[derive(Clone, Debug)]
pub struct TunnelOptions {
    /// Its zenoh endpoints.
    pub endpoints: Endpoints,
    /// A zenoh config file to start from (TLS, authentication, a router).
    pub zenoh_config: Option<std::path::PathBuf>,
    /// Refuse every endpoint but `tcp/127.0.0.1:<port>`.
    pub loopback_only: bool,
    /// Local event services to wake on.
    pub wake_on: Vec<String>,
    /// Local event services to notify after each propagation the peer's
    /// data woke (the doorbell of the receiving process, see the module docs).
    pub ring_after: Vec<String>,
    /// Bridge only services whose name starts with one of these (all when empty).
    pub allow_prefix: Vec<String>,
    /// The discovery tick.
    pub tick: Duration,
    /// The tunnel's iceoryx2 node name.
    pub node_name: String,
}

/// Set up the tunnel in this process's domain (`HINF_IOX2_ROOT`) and run it
/// until SIGTERM or SIGINT.
pub fn run(opts: &TunnelOptions) -> Result<(), TunnelError> {
    if opts.tick.is_zero() {
        return Err(TunnelError::ZeroTick);
    }
    opts.endpoints.check(opts.loopback_only)?;
    let zenoh = peer_config::build(&opts.endpoints, opts.zenoh_config.as_deref())?;
    // The loop's own start: quiet log, domain checked, dead nodes removed.
    hinf_wire::transport::clean_start()?;
    let domain = hinf_wire::domain::domain()?;
    let shm = std::path::Path::new(hinf_wire::domain::SHM_DIR);
    let name = NodeName::new(&opts.node_name).map_err(|e| link_err("node name", e))?;
    let node = NodeBuilder::new()
        .name(&name)
        .config(domain.config())
        .create::<ipc::Service>()
        .map_err(|e| link_err("creating the tunnel's node", e))?;
    domain.guard_shared_memory(shm)?;
    let carrier =
        ZenohCarrier::create(zenoh).map_err(|e| link_err("opening the zenoh session", e))?;
    let mut link = Link::new(node, Tunnel::new(carrier, domain.config()));
    if !opts.allow_prefix.is_empty() {
        let allow = opts.allow_prefix.clone();
        link = link.with_filter(move |n: &ServiceName| {
            allow.iter().any(|p| n.as_str().starts_with(p.as_str()))
        });
    }
    let wake = link
        .listener()
        .map_err(|e| link_err("creating the tunnel's reactive wake", e))?;
    let mut locals = Vec::with_capacity(opts.wake_on.len());
    for s in &opts.wake_on {
        locals.push(local_listener(&link, s)?);
    }
    let mut bells = Vec::with_capacity(opts.ring_after.len());
    for s in &opts.ring_after {
        bells.push(local_notifier(&link, s)?);
    }
    domain.guard_shared_memory(shm)?;

    let waitset = WaitSetBuilder::new()
        .create::<ipc::Service>()
        .map_err(|e| link_err("creating the wait set", e))?;
    let wake_guard = waitset
        .attach_notification(&wake)
        .map_err(|e| link_err("attaching the reactive wake", e))?;
    let mut local_guards = Vec::with_capacity(locals.len());
    for l in &locals {
        local_guards.push(
            waitset
                .attach_notification(l)
                .map_err(|e| link_err("attaching a --wake-on listener", e))?,
        );
    }
    let tick_guard = waitset
        .attach_interval(opts.tick)
        .map_err(|e| link_err("attaching the discovery tick", e))?;

    println!(
        "{READY_LINE} (root {}, listen {:?}, connect {:?}, wake on {:?}, tick {:?})",
        domain.root().display(),
        opts.endpoints.listen,
        opts.endpoints.connect,
        opts.wake_on,
        opts.tick
    );
    let mut warnings = Warnings::default();
    let mut bridged = BTreeSet::new();
    let result = waitset.wait_and_process(|id| {
        let _ = wake.try_wait(|_| {});
        for l in &locals {
            let _ = l.try_wait(|_| {});
        }
        if let Err(e) = link.propagate() {
            warnings.say(format!("propagation: {e}"));
        }
        if let Err(e) = link.discover() {
            warnings.say(format!("discovery: {e}"));
        }
        if let Err(e) = link.propagate() {
            warnings.say(format!("propagation: {e}"));
        }
        if id.has_event_from(&wake_guard) {
            for b in &bells {
                // Skip the listeners of the link's own node: its event bridge
                // would relay the doorbell to the peer, whose doorbell would
                // come back (what iceoryx2's link does with its own notifications).
                if let Err(e) = b.__internal_notify(EventId::new(DOORBELL_EVENT_ID), true) {
                    warnings.say(format!("ringing a --ring-after service: {e:?}"));
                }
            }
        }
        if id.has_event_from(&tick_guard) {
            let now = bridged_names(&link);
            if now != bridged {
                let names: Vec<&str> = now.iter().map(String::as_str).collect();
                println!("{BRIDGED_LINE} {}", names.join(" "));
                bridged = now;
            }
        }
        CallbackProgression::Continue
    });
    drop(local_guards);
    result.map_err(|e| link_err("waiting", e))?;
    println!("hinf-link-tunnel: stopped");
    Ok(())
}

/// A listener on the local event service `name` (opened, or created with
/// the domain's defaults when our process has not created it yet).
fn local_listener(link: &ZenohTunnel, name: &str) -> Result<Listener<ipc::Service>, TunnelError> {
    let sname = ServiceName::new(name).map_err(|e| TunnelError::ServiceName {
        name: name.to_string(),
        detail: format!("{e:?}"),
    })?;
    let service = link
        .node()
        .service_builder(&sname)
        .event()
        .open_or_create()
        .map_err(|e| link_err(format!("opening the event service {name}"), e))?;
    service
        .listener_builder()
        .create()
        .map_err(|e| link_err(format!("creating a listener on {name}"), e))
}

/// A notifier on the local event service `name` (opened, or created with
/// the domain's defaults).
fn local_notifier(link: &ZenohTunnel, name: &str) -> Result<Notifier<ipc::Service>, TunnelError> {
    let sname = ServiceName::new(name).map_err(|e| TunnelError::ServiceName {
        name: name.to_string(),
        detail: format!("{e:?}"),
    })?;
    let service = link
        .node()
        .service_builder(&sname)
        .event()
        .open_or_create()
        .map_err(|e| link_err(format!("opening the event service {name}"), e))?;
    service
        .notifier_builder()
        .create()
        .map_err(|e| link_err(format!("creating a notifier on {name}"), e))
}

/// The local services the tunnel bridges now, as `name(pattern)`.
fn bridged_names(link: &ZenohTunnel) -> BTreeSet<String> {
    let mut names = BTreeSet::new();
    let _ = ipc::Service::list(link.node().config(), |details| {
        let c = &details.static_details;
        if link.bridges().contains(c.service_hash()) {
            use iceoryx2::service::static_config::messaging_pattern::MessagingPattern as Static;
            let pattern = match c.messaging_pattern() {
                Static::PublishSubscribe(_) => "pubsub",
                Static::Event(_) => "event",
                _ => "other",
            };
            names.insert(format!("{}({pattern})", c.name()));
        }
        CallbackProgression::Continue
    });
    names
}

/// Warnings on stderr, each once until another one comes (a failing
/// discovery repeats every tick).
#[derive(Default)]
struct Warnings {
    last: Option<String>,
}

impl Warnings {
    fn say(&mut self, text: String) {
        if self.last.as_deref() != Some(text.as_str()) {
            eprintln!("hinf-link-tunnel: warning: {text}");
            self.last = Some(text);
        }
    }
}
