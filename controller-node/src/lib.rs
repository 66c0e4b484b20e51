//! The controller process: it takes y\[k\] over iceoryx2, steps controller-core
//! and publishes u\[k\].
//!
//! - [`law`]: the [`Law`](law::Law) trait the exchange steps, over controller-core's runtime;
//! - [`exchange`]: the controller's side of the per-period exchange (handshake,
//!   answers, its own deadline on the plant);
//! - [`designs`]: the coefficient sets generated at build time from `designs/*.toml`.
#![deny(missing_docs)]

pub mod designs;
pub mod exchange;
pub mod law;
