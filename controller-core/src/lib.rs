//! `controller-core`: the embedded half of the project.
//!
//! `#![no_std]`, no allocation, no panics on any input. It runs the discretised
//! H∞ law from a [`CoefficientSet`](crate) as a plain feedback controller or inside
//! a Smith predictor with a static delay buffer.
#![no_std]
#![deny(missing_docs)]
