//! The `hinf` command line, run as a user would: synth, analyze, codegen and
//! inspect, and the error reports and exit statuses they share.

mod analysis_cli;
mod codegen_cli;
mod errors_cli;
mod q31_range;
mod synth_cli;
