//! Deployment and the discrete simulation: the quantisation report, the sampled loop against the continuous one, the stepper.

mod codegen;
mod discrete_dsim;
mod discrete_loop;
mod exact_law;
mod quantise_report;
mod scaling;
