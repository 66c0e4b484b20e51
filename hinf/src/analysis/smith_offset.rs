//! The steady-state offset the classic Smith predictor leaves under a load
//! disturbance on an integrating plant.
//!
//! With `G = k'/s·G'(s)` (one pole at s = 0, `G'(0) = 1`) and a law C0 with
//! integral action, the Smith loop's response from a load d at the plant
//! input to y is
//!
//! `y/d = G·e^(−sT1)·(1 + C0G0(1 − e^(−sT2))) / (1 + C0G0(1 − e^(−sT2)) + C0G·e^(−sT1))`,
//!
//! and as s → 0 (C0G0 ~ c/s², `1 − e^(−sT2)` ~ sT2) the final-value theorem
//! gives `y(∞) = k'·T2·d`: the predictor's model runs open loop, so its
//! integrator hides the load from the law for T2. The steady-state error
//! `r − y` is `−k'·T2·d` whatever the controller and the true delay T1.

use serde::Serialize;

use crate::design::{Scenario, SimSpec};
use crate::synthesis::Synthesis;
use crate::synthesis::plant_checks::AXIS_TOL;

/// The load offset of a Smith design on an integrating plant.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct SmithLoadOffset {
    /// k' = lim s·G(s) = B(0)/A'(0), A = s·A'.
    pub integrating_gain: f64,
    /// The predictor's model delay T2, s.
    pub model_delay: f64,
    /// Steady-state error r − y per unit load at the plant input: −k'·T2.
    pub error_per_unit_load: f64,
    /// The design's `[sim] load_step`.
    pub load_step: f64,
    /// The steady-state error under that load: −k'·T2·load_step.
    pub steady_state_error: f64,
}

/// The offset of `syn` (scenario smith, a plant with exactly one pole at
/// s = 0, a law with integral action); `None` otherwise.
pub fn smith_load_offset(syn: &Synthesis, sim: &SimSpec) -> Option<SmithLoadOffset> {
    let p = &syn.problem;
    let Scenario::Smith { model_delay, .. } = p.scenario else {
        return None;
    };
    let at_origin =
        |c: &crate::model::poly::Poly| c.roots().iter().filter(|r| r.norm() <= AXIS_TOL).count();
    if at_origin(&p.plant.den) != 1 || at_origin(&syn.controller.den) < 1 {
        return None;
    }
    // A(0) = 0: A'(0) is A's coefficient of s.
    let k = p.plant.num.coeff(0) / p.plant.den.coeff(1);
    let per_unit = -k * model_delay;
    Some(SmithLoadOffset {
        integrating_gain: k,
        model_delay,
        error_per_unit_load: per_unit,
        load_step: sim.load_step,
        steady_state_error: per_unit * sim.load_step,
    })
}
