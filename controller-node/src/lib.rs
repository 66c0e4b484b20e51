//! The controller process: it takes y[k] over iceoryx2, steps controller-core
//! and publishes u[k].
#![deny(missing_docs)]

pub mod designs;
