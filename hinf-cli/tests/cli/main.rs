//! The `hinf` command line, run as a user would: synth, analyze, codegen and inspect.

mod analysis_cli;
mod codegen_cli;
mod synth_cli;
