//! `host-tools`: everything that runs on the engineer's machine.
//!
//! The data path is one way: a [`design::Design`] read from TOML, then the
//! H∞ synthesis ([`hinf`]), the robust-stability analysis of the three delay
//! scenarios ([`certificate`], [`nyquist`]), discretisation ([`discretise`]),
//! sections and quantisation ([`sections`], [`quantise`]) and code generation
//! ([`codegen`]) into a `controller_core` coefficient set.
#![deny(missing_docs)]

pub mod poly;
pub mod rational;
pub mod roots;

pub mod design;
pub mod diophantine;
pub mod hinf;
pub mod spectral;

pub mod analysis;
pub mod certificate;
pub mod nyquist;
pub mod pade;
pub mod simulate;
pub mod tune;

pub mod codegen;
pub mod discretise;
pub mod dsim;
pub mod plant;
pub mod quantise;
pub mod sections;

pub mod figures;
pub mod latency;
pub mod paper;
pub mod plot;

pub mod cli;
