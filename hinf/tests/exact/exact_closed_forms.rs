//! γ_exact against closed forms and the issue's check values, computed
//! independently of this code.

use hinf::exact::gamma_exact;

use crate::common::{close, load, with_weights};

/// The closed forms are exact; the search stops at 1e-12 relative and the
/// determinant keeps ~13 digits, so 1e-9 leaves three orders of margin.
const CLOSED_FORM_REL: f64 = 1e-9;

/// The issue's check values are printed with 9 significant digits (the
/// Padé-N limit of λ, confirmed by an independent slycot computation to
/// 1e-7): half a unit in the last digit printed.
const CHECK_VALUE_REL: f64 = 6e-9;

/// The one-block problem (Wq = 1/s, no M weight) with delay h: 2h/π, for
/// any minimum-phase stable G0 (the paper's plant here).
#[test]
fn one_block_integrator_weight_is_2h_over_pi() {
    let base = load("fig5-k50").problem;
    for h in [0.5, 1.0, 3.0, 7.0] {
        let p = with_weights(&base, (&[1.0], &[1.0, 0.0]), (&[0.0], &[1.0]), h);
        let g = gamma_exact(&p).expect("gamma_exact");
        let want = 2.0 * h / std::f64::consts::PI;
        assert!(
            close(g.value, want, CLOSED_FORM_REL),
            "h = {h}: γ = {} vs 2h/π = {want}",
            g.value
        );
        assert!(g.generic && g.lambda_lo == 0.0);
    }
}

/// ω0 ∈ (π/2h, π/h) with a·sin(ω0·h) + ω0·cos(ω0·h) = 0, by bisection.
fn omega0(a: f64, h: f64) -> f64 {
    let f = |w: f64| a * (w * h).sin() + w * (w * h).cos();
    let pi = std::f64::consts::PI;
    let (mut lo, mut hi) = (pi / (2.0 * h), pi / h);
    assert!(f(lo) > 0.0 && f(hi) < 0.0);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if f(mid) > 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// The one-block problem with Wq = 1/(s + a): 1/√(a² + ω0²).
#[test]
fn one_block_first_order_weight_matches_the_closed_form() {
    let base = load("fig5-k50").problem;
    for (a, h) in [(1.0, 3.0), (0.5, 2.0), (2.0, 1.0)] {
        let p = with_weights(&base, (&[1.0], &[1.0, a]), (&[0.0], &[1.0]), h);
        let g = gamma_exact(&p).expect("gamma_exact");
        let w0 = omega0(a, h);
        let want = 1.0 / (a * a + w0 * w0).sqrt();
        assert!(
            close(g.value, want, CLOSED_FORM_REL),
            "a = {a}, h = {h}: γ = {} vs {want}",
            g.value
        );
    }
    // The note's printed value at a = 1, h = 3.
    let p = with_weights(&base, (&[1.0], &[1.0, 1.0]), (&[0.0], &[1.0]), 3.0);
    assert!(close(gamma_exact(&p).unwrap().value, 0.773818, 1e-6));
}

/// The paper's weights on the real plant 2/((s+1)(s+2))·e^(−3s).
#[test]
fn paper_weights_match_the_issue_check_values() {
    for (name, want) in [("fig5-k50", 9.54268528), ("fig6-k10", 11.3114825)] {
        let g = gamma_exact(&load(name).problem).expect("gamma_exact");
        assert!(
            close(g.value, want, CHECK_VALUE_REL),
            "{name}: γ_exact = {:.10} vs {want}",
            g.value
        );
        assert!(g.generic && g.proper_parameter);
        assert!(g.lambda_lo < g.value && g.value < g.upper_bound);
    }
}
