//! Typed errors naming the assumption that fails, each marked as a design
//! error (exit status 2 in the CLI) with a message saying what to change.

use hinf::exact::{ExactError, gamma_exact};
use hinf::model::poly::Poly;

use crate::common::load;

fn base() -> hinf::design::Problem {
    load("fig5-k50").problem
}

#[test]
fn an_integrating_plant_is_refused_naming_its_pole() {
    let mut p = base();
    p.plant.den = Poly::from_desc(&[1.0, 1.0, 0.0]);
    let e = gamma_exact(&p).unwrap_err();
    assert!(
        matches!(e, ExactError::PlantNotStable { root } if root.norm() < 1e-9),
        "{e}"
    );
    assert!(e.is_invalid_design());
    assert!(e.to_string().contains("stable plant"), "{e}");
}

#[test]
fn an_unstable_plant_is_refused() {
    let mut p = base();
    p.plant.den = Poly::from_desc(&[1.0, 1.0, -2.0]);
    let e = gamma_exact(&p).unwrap_err();
    assert!(
        matches!(e, ExactError::PlantNotStable { root } if (root.re - 1.0).abs() < 1e-9),
        "{e}"
    );
}

#[test]
fn unstable_noise_is_refused() {
    let mut p = base();
    p.noise = Some(Poly::from_desc(&[1.0, -1.0, 2.0]));
    let e = gamma_exact(&p).unwrap_err();
    assert!(matches!(e, ExactError::NoiseNotStable { .. }), "{e}");
    assert!(e.is_invalid_design());
}

#[test]
fn an_integrator_weight_at_a_plant_zero_is_refused() {
    let mut p = base();
    p.plant.num = Poly::from_desc(&[2.0, 0.0]);
    let e = gamma_exact(&p).unwrap_err();
    assert!(matches!(e, ExactError::WeightPoleAtPlantZero { .. }), "{e}");
}

#[test]
fn an_unstable_weight_is_refused() {
    let mut p = base();
    p.weights.s_den = Poly::from_desc(&[1.0, -1.0]);
    let e = gamma_exact(&p).unwrap_err();
    assert!(
        matches!(e, ExactError::UnstableWeight { which, .. } if which.contains("Aq")),
        "{e}"
    );
}

#[test]
fn an_improper_plant_is_refused() {
    let mut p = base();
    p.plant.num = Poly::from_desc(&[1.0, 0.0, 0.0, 1.0]);
    let e = gamma_exact(&p).unwrap_err();
    assert!(
        matches!(e, ExactError::NotProper { what, .. } if what.contains("G0")),
        "{e}"
    );
}

/// A biproper Wq with a biproper plant and Wr = 0: the Nehari symbol does
/// not roll off, which the kernel of eq. (12) needs.
#[test]
fn a_symbol_that_does_not_roll_off_is_refused() {
    let mut p = base();
    p.plant.num = Poly::from_desc(&[1.0, 3.0, 3.0]);
    p.weights.s_num = Poly::from_desc(&[1.0, 1.0]);
    p.weights.s_den = Poly::from_desc(&[1.0, 2.0]);
    p.weights.m_num = Poly::zero();
    let e = gamma_exact(&p).unwrap_err();
    assert!(matches!(e, ExactError::NotStrictlyProper { .. }), "{e}");
}

#[test]
fn invalid_design_values_are_design_errors() {
    let mut p = base();
    p.plant.delay = -1.0;
    let e = gamma_exact(&p).unwrap_err();
    assert!(matches!(e, ExactError::Design(_)), "{e}");
}
