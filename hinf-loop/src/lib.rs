//! `hinf-loop`: the two-process loop seen from outside.
//!
//! | module | what it holds |
//! |---|---|
//! | [`latency`] | latency histograms and their summaries, CPU placement, the socket ping-pong baselines, the periodic scheduler of `hinf bench periodic` |
#![deny(missing_docs)]

pub mod latency;
