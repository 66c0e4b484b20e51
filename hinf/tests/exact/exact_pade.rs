//! Agreement with the Padé-N limit of the polynomial synthesis: the Padé-N
//! model's optimum λ_N converges to the exact optimum as N grows, and the
//! polynomial synthesis computes λ_N by an independent method (Diophantine
//! equations and a generalised eigenvalue problem, no delay theory).

use hinf::exact::gamma_exact;
use hinf::synthesis::synthesize;

use crate::common::{close, load, pade};

/// The agreement target for N = 4…8.
const PADE_LIMIT_REL: f64 = 1e-8;

#[test]
fn pade_limit_of_the_polynomial_synthesis_is_gamma_exact() {
    for name in ["fig5-k50", "fig5-k100", "fig6-k10", "fig6-k5", "fig6-k20"] {
        let problem = load(name).problem;
        let exact = gamma_exact(&problem).expect("gamma_exact").value;
        for order in 4..=8 {
            let lambda = synthesize(&pade(&problem, order))
                .expect("synthesis")
                .lambda;
            println!("{name} N = {order}: λ_N = {lambda:.12}, γ_exact = {exact:.12}");
            assert!(
                close(lambda, exact, PADE_LIMIT_REL),
                "{name}, Padé {order}: λ_N = {lambda:.12} vs γ_exact = {exact:.12}"
            );
        }
    }
}

/// Low Padé orders are visibly off: the test above could fail.
#[test]
fn pade_one_is_not_the_exact_optimum() {
    let problem = load("fig6-k10").problem;
    let exact = gamma_exact(&problem).unwrap().value;
    let lambda1 = synthesize(&pade(&problem, 1)).unwrap().lambda;
    assert!(!close(lambda1, exact, 1e-4), "λ_1 = {lambda1} vs {exact}");
}

/// Plants and weights away from the paper's: a triple pole, a noise model
/// C/A ≠ 1, a right-half-plane zero, a first-order Wq, different delays.
#[test]
fn pade_limit_agrees_on_other_plants() {
    use crate::common::with_weights;
    use hinf::model::poly::Poly;
    let base = load("fig5-k50").problem;
    let cases: Vec<(&str, hinf::design::Problem)> = vec![
        ("triple pole", {
            let mut p = with_weights(&base, (&[1.0], &[1.0, 0.0]), (&[0.5, 0.0], &[1.0]), 1.0);
            p.plant.num = Poly::from_desc(&[1.0]);
            p.plant.den = Poly::from_desc(&[1.0, 3.0, 3.0, 1.0]);
            p
        }),
        ("coloured noise", {
            let mut p = with_weights(&base, (&[1.0], &[1.0, 0.0]), (&[2.0, 2.0], &[1.0]), 2.0);
            p.plant.num = Poly::from_desc(&[1.0, 3.0]);
            p.plant.den = Poly::from_desc(&[1.0, 7.0, 14.0, 8.0]);
            p.noise = Some(Poly::from_desc(&[1.0, 3.5, 3.5, 1.0]));
            p
        }),
        ("rhp zero", {
            let mut p = with_weights(&base, (&[1.0], &[1.0, 0.0]), (&[1.0, 0.0], &[1.0]), 1.0);
            p.plant.num = Poly::from_desc(&[-1.0, 1.0]);
            p
        }),
        (
            "lag weight",
            with_weights(&base, (&[2.0], &[1.0, 0.1]), (&[5.0, 1.0], &[1.0]), 0.7),
        ),
    ];
    for (what, problem) in cases {
        let exact = gamma_exact(&problem).expect("gamma_exact").value;
        for order in 5..=8 {
            let lambda = synthesize(&pade(&problem, order))
                .expect("synthesis")
                .lambda;
            println!("{what} N = {order}: λ_N = {lambda:.12}, γ_exact = {exact:.12}");
            assert!(
                close(lambda, exact, PADE_LIMIT_REL),
                "{what}, Padé {order}: λ_N = {lambda:.12} vs γ_exact = {exact:.12}"
            );
        }
    }
}
