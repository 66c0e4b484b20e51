//! The controller process: it takes y\[k\] over iceoryx2, steps controller-core
//! and publishes u\[k\].
//!
//! - [`law`]: the [`Law`](law::Law) trait the exchange steps, over controller-core's runtime;
//! - [`controller_side`]: the controller's side of the protocol (handshake,
//!   answers, its own deadline on the plant); the plant's side is
//!   `plant_sim::plant_side`, the shared rules are in `hinf-wire`;
//! - [`designs`]: the coefficient sets generated at build time from `designs/*.toml`.
#![deny(missing_docs)]

pub mod controller_side;
pub mod designs;
pub mod law;
