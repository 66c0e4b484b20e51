//! `hinf`: polynomial H∞ mixed-sensitivity design for time-delay processes,
//! from a plant model to a verified controller and its coefficient set.
//!
//! The data path is one way, each stage a plain value the next one takes:
//!
//! | stage | module | takes | gives |
//! |---|---|---|---|
//! | the plant model's algebra | [`model`] (`poly`, `roots`, `rational`, `pade`) | coefficients | polynomials, rational functions, Padé models |
//! | the design file | [`design`] (`builtin`: the paper's designs) | TOML | [`design::Design`] |
//! | the H∞ synthesis (the paper's steps 1–5) | [`synthesis`] (`spectral`, `diophantine`) | a design | [`synthesis::Synthesis`]: λ, bounds, C0(s), certificates |
//! | the exact dead-time optimum (no Padé model) | [`exact`] (`reduction`, `realization`, `hankel`) | a design | [`exact::GammaExact`]: γ_exact |
//! | robust stability and performance | [`analysis`] (`certificate`, `delay_nyquist`, `simulate`, `metrics`, `tune`) | a synthesis | [`analysis::Analysis`] |
//! | deployment | [`deploy`] (`discretise`, `sections`, `quantise`, `emit_rust`) | a synthesis | [`deploy::Generated`]: the `controller_core` coefficient set, blob, Rust source, report |
//! | discrete simulation | [`sim`] (`plant`, `stepper`) | a deployed law | trajectories and step metrics ([`analysis::metrics`]) |
//! | build scripts | [`codegen`] | a directory of design files | `OUT_DIR/all.rs` |
//! | shared numerics | [`numeric`] (`grid`, `optimize`, `dd`) | — | frequency grids, golden section and Brent, double-double |
//!
//! Nothing here draws, parses a command line or talks to another process:
//! the `hinf` CLI (package `hinf-cli`) and the loop's processes sit on top.
//! The library never links iceoryx2, clap, plotters or indicatif, so a
//! build script can take it as a lean build-dependency.
#![deny(missing_docs)]
#![forbid(unsafe_code)]

pub mod model;

pub mod design;

pub mod synthesis;

pub mod exact;

pub mod analysis;

pub mod deploy;

pub mod sim;

pub mod codegen;

pub mod numeric;
