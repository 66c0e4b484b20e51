//! The exact dead-time optimum: closed forms, the Padé-N limit of the
//! polynomial synthesis, limits and bounds, typed errors.

mod common;
mod exact_closed_forms;
mod exact_controller;
mod exact_design;
mod exact_errors;
mod exact_limits;
mod exact_pade;
mod exact_step;
mod exact_structure;
