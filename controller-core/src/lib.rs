//! `controller-core`: the embedded half of the project.
//!
//! `#![no_std]`, no allocation, no panics on any input. It runs the discretised
//! H∞ law from a [`CoefficientSet`] as a plain feedback controller or inside
//! a Smith predictor with a static delay buffer.
//!
//! * [`coefficients`]: the [`CoefficientSet`] data type, the section sign convention and the
//!   Q31 number format (documented once, there).
//! * [`blob`]: the postcard blob with magic, version and CRC32.
//! * [`q31`], [`float`]: the Q31 and float section kernels.
//! * [`kernel`]: the number formats ([`F32`](kernel::F32), [`F64`](kernel::F64),
//!   [`Q31`](kernel::Q31)) the runtime is generic over.
//! * [`delay`]: the [`DelayLine`](delay::DelayLine).
//! * [`controller`]: [`Controller`](controller::Controller) and
//!   [`SmithPredictor`](controller::SmithPredictor) with their states and [`Status`](controller::Status).
//! * [`state_space`]: the alternative float form on nalgebra's `SMatrix`.
#![no_std]
#![deny(missing_docs)]

pub mod blob;
pub mod coefficients;
pub mod controller;
pub mod delay;
pub mod float;
pub mod kernel;
pub mod q31;
pub mod state_space;

pub use blob::BlobError;
pub use coefficients::{CoefficientSet, NumberFormat, SetError};
