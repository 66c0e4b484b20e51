//! Simulation of the deployed loop in discrete time: the plant
//! `B/A·e^(−sT)` sampled exactly ([`plant`]), and the closed loop stepped
//! against the runtime law or an independent double-double reference law
//! ([`stepper`]). The two-process loop steps the same plant and law code.

pub mod plant;
pub mod stepper;
