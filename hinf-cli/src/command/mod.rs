//! One module per `hinf` verb: its clap arguments and its `run`.

pub mod analyze;
pub mod bench;
pub mod codegen;
pub mod demo;
pub mod figures;
pub mod inspect;
pub mod plant;
pub mod response;
pub mod run;
pub mod simulate;
pub mod synth;
pub mod tune;
