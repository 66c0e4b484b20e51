//! The loop across hosts: one iceoryx2 0.10 zenoh link tunnel per iceoryx2
//! domain ([`tunnel`]), started with the loop's explicit iceoryx2 config (the
//! domain of `HINF_IOX2_ROOT`, as `hinf_wire::domain` builds it for every
//! process) and an explicit zenoh peer config ([`peer_config`]).
//!
//! The binary `hinf-link-tunnel` is what `hinf run --link zenoh` starts, once
//! per domain. Nothing here relays a sample itself: iceoryx2's `Link` over its
//! `Tunnel` over the `ZenohCarrier` does; this crate only configures and
//! wakes it.
#![deny(missing_docs)]

pub mod peer_config;
pub mod pingpong;
pub mod tunnel;
