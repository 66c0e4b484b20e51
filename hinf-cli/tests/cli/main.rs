//! The `hinf` command line, run as a user would: synth, analyze (its true cost too), response,
//! figures, codegen, inspect and plant, the error reports and exit statuses they share, and the bounds
//! on hostile input.

mod analysis_cli;
mod bounds_cli;
mod codegen_cli;
mod design_figures_cli;
mod errors_cli;
mod exact_cli;
mod exact_step_cli;
mod export_cli;
mod plant_cli;
mod q31_range;
mod readme_defaults;
mod response_cli;
mod run_hinf;
mod settled_cli;
mod synth_cli;
mod transport_delay_cli;
mod true_cost_cli;
mod tune_cli;
