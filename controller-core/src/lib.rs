//! `controller-core`: the embedded half of the project.
//!
//! `#![no_std]`, no allocation, no panics on any input. It runs the discretised
//! H∞ law from a [`CoefficientSet`] as a plain feedback controller or inside
//! a Smith predictor with a static delay buffer.
//!
//! * [`coefficients`]: the [`CoefficientSet`] data type, the section sign convention and the
//!   Q31 number format (documented once, there).
//! * [`blob`]: the postcard blob with magic, version and CRC32.
//! * [`q31`]: the Q31 section kernel.
#![no_std]
#![deny(missing_docs)]

pub mod blob;
pub mod coefficients;
pub mod q31;

pub use blob::BlobError;
pub use coefficients::{CoefficientSet, NumberFormat, SetError};
