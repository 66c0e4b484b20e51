//! The `hinf` command line, run as a user would: synth, analyze, response,
//! figures, codegen and inspect, the error reports and exit statuses they share, and the bounds
//! on hostile input.

mod analysis_cli;
mod bounds_cli;
mod codegen_cli;
mod design_figures_cli;
mod errors_cli;
mod q31_range;
mod response_cli;
mod synth_cli;
