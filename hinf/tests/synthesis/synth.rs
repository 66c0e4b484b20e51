//! The paper's designs: check values of the note and every certificate.

use hinf::design::Design;
use hinf::model::poly::Poly;
use hinf::synthesis::{Synthesis, synthesize};

/// Check values are printed with 9 significant digits: 1e-7 relative is the
/// issue's agreement target, well above that rounding.
const CHECK_REL: f64 = 1e-7;

/// The note prints controller coefficients with 6–7 significant digits;
/// half a unit in the last digit printed.
const CONTROLLER_DIGITS: f64 = 5e-7;

fn load(name: &str) -> Design {
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("../designs/{name}.toml"));
    Design::load(&path).unwrap_or_else(|e| panic!("{name}: {e}"))
}

fn close(got: f64, want: f64, rel: f64) -> bool {
    (got - want).abs() <= rel * want.abs()
}

/// Every certificate, re-checked independently of `synthesize`'s own checks.
fn assert_certified(name: &str, s: &Synthesis) {
    let cl = s.closed_loop_polynomial();
    assert!(
        cl.roots().iter().all(|r| r.re < 0.0),
        "{}: closed loop not Hurwitz",
        name
    );
    let (_, rem) = s.controller.den.div_rem(&s.problem.weights.s_den).unwrap();
    assert!(
        rem.norm_inf() <= 1e-10 * s.controller.den.norm_inf(),
        "{}: Aq lost",
        name
    );
    assert!(
        s.lambda_lo <= s.lambda && s.lambda <= s.lambda_hi,
        "{}: bounds",
        name
    );
    // Flat cost on a grid other than the certificate's, beyond its ends.
    for i in 0..=300 {
        let w = 10f64.powf(-5.0 + 10.0 * i as f64 / 300.0);
        let x = s.cost_at(w);
        assert!(
            close(x, s.lambda, 1e-8),
            "{}: sqrt X({w}) = {x} vs λ = {}",
            name,
            s.lambda
        );
    }
}

#[test]
fn design_i_k50_matches_the_check_values() {
    let s = synthesize(&load("fig5-k50").problem).unwrap();
    assert!(close(s.lambda, 7.84496312, CHECK_REL), "λ = {}", s.lambda);
    assert!(
        close(s.lambda_lo, 5.03089078, CHECK_REL),
        "λ_lo = {}",
        s.lambda_lo
    );
    assert!(
        close(s.lambda_hi, 12.1483268, CHECK_REL),
        "λ_hi = {}",
        s.lambda_hi
    );
    assert!(s.generic);
    // 0.156899·(s+1)(s+2) / (s·(s² + 3.152733 s + 2.461738))
    let num = Poly::from_desc(&[1.0, 3.0, 2.0]).scale(0.156899);
    let den = Poly::from_desc(&[1.0, 3.152733, 2.461738, 0.0]);
    assert_eq!(s.controller.num.degree(), 2);
    assert_eq!(s.controller.den.degree(), 3);
    for i in 0..=3 {
        assert!(
            (s.controller.num.coeff(i) - num.coeff(i)).abs() <= 3.0 * CONTROLLER_DIGITS,
            "num {i}"
        );
        assert!(
            (s.controller.den.coeff(i) - den.coeff(i)).abs() <= CONTROLLER_DIGITS,
            "den {i}"
        );
    }
    assert_certified("fig5-k50", &s);
}

#[test]
fn design_ii_k10_matches_the_check_values() {
    let s = synthesize(&load("fig6-k10").problem).unwrap();
    assert!(close(s.lambda, 11.3042125, CHECK_REL), "λ = {}", s.lambda);
    assert!(
        close(s.lambda_lo, 10.0, CHECK_REL),
        "λ_lo = {}",
        s.lambda_lo
    );
    assert!(s.generic);
    assert_eq!(s.controller.den.degree(), 4, "4th order");
    assert_certified("fig6-k10", &s);
}

#[test]
fn the_papers_designs_pass_every_certificate() {
    for name in [
        "fig5-k50",
        "fig5-k70",
        "fig5-k80",
        "fig5-k100",
        "fig6-k5",
        "fig6-k10",
        "fig6-k20",
    ] {
        let s = synthesize(&load(name).problem).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_certified(name, &s);
    }
}

#[test]
fn the_smith_family_passes_every_certificate() {
    let base = load("smith-k0.5");
    for k in [0.5, 1.0, 2.0, 3.0, 5.0, 7.5, 10.0] {
        let d = base.with_m_scale(k / 0.5);
        let s = synthesize(&d.problem).unwrap_or_else(|e| panic!("k = {k}: {e}"));
        assert_certified(&format!("smith k = {k}"), &s);
    }
}

#[test]
fn near_non_generic_pade_designs_converge() {
    let base = load("fig6-k10");
    for k in [300.0, 1000.0] {
        let s = synthesize(&base.with_m_scale(k / 10.0).problem)
            .unwrap_or_else(|e| panic!("k = {k}: {e}"));
        assert!(s.generic, "k = {k}");
        assert!(s.lambda > s.lambda_lo, "k = {k}");
        assert_certified(&format!("fig6 k = {k}"), &s);
    }
}

/// A design whose optimum is at the lower bound: the noise term dominates at
/// ω = 0 (B has a slow zero, the M weight is light).
const NON_GENERIC: &str = include_str!("../data/non-generic.toml");

#[test]
fn non_generic_design_is_detected_and_reported() {
    let s = synthesize(&Design::from_toml_str(NON_GENERIC).unwrap().problem).unwrap();
    assert!(!s.generic);
    assert!(
        close(s.lambda, s.lambda_lo * (1.0 + 1e-8), 1e-14),
        "λ = λ_lo(1 + ε)"
    );
    assert!(
        s.closed_loop_polynomial()
            .roots()
            .iter()
            .all(|r| r.re < 0.0)
    );
    // The returned controller achieves λ: its cost stays below it everywhere.
    for i in 0..=300 {
        let w = 10f64.powf(-5.0 + 10.0 * i as f64 / 300.0);
        assert!(s.cost_at(w) <= s.lambda * (1.0 + 1e-8), "X({w})");
    }
    s.verify().unwrap();
}
