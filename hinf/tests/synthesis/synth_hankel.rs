//! An independent computation of step 4: the Nehari / Hankel-norm form.
//!
//! For λ > λ_lo, the best stable T1 leaves `min ‖(F/Dc* + T1)·Dc/Aσ‖∞`,
//! the Hankel norm of the antistable part of `F·Dc/(Dc*·Aσ)`. Here it is
//! computed from residues and the closed-form (Cauchy) Gramians of the
//! diagonal realisation, a Lyapunov pair, with no eigenvalue pencil: the
//! optimum λ is where that Hankel norm equals λ.

use hinf::design::Design;
use hinf::model::poly::Poly;
use hinf::synthesis::spectral::spectral_factor;
use hinf::synthesis::{Synthesis, synthesize};
use nalgebra::{DMatrix, linalg::SymmetricEigen};
use num_complex::Complex64;

/// Agreement of the Hankel norm with λ: the bisection stops at 1e-12; the
/// residues and Gramians lose a few digits more.
const HANKEL_REL: f64 = 1e-9;

/// Step in λ for the bracketing test, relative: far above HANKEL_REL.
const BRACKET_STEP: f64 = 1e-6;

fn load(name: &str) -> Design {
    let p =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("../designs/{name}.toml"));
    Design::load(&p).unwrap()
}

fn rel_resid(got: &Poly, want: &Poly) -> f64 {
    (got - want).norm_inf() / want.norm_inf()
}

/// The Hankel norm of the antistable part of F·Dc/(Dc*·Aσ).
fn hankel_norm(f: &Poly, dc: &Poly, a_sigma: &Poly) -> f64 {
    let dc_adj = dc.adjoint();
    let d_dc_adj = dc_adj.derivative();
    // Poles p of the antistable part: roots of Dc* (distinct for these designs).
    let poles: Vec<Complex64> = dc.roots().iter().map(|r| -r).collect();
    let residues: Vec<Complex64> = poles
        .iter()
        .map(|&p| f.eval_c(p) * dc.eval_c(p) / (a_sigma.eval_c(p) * d_dc_adj.eval_c(p)))
        .collect();
    // s → −s: the stable Σ (−rᵢ)/(s − aᵢ), aᵢ = −pᵢ, realised as ẋ = diag(a)x + u.
    let a: Vec<Complex64> = poles.iter().map(|p| -p).collect();
    let c: Vec<Complex64> = residues.iter().map(|r| -r).collect();
    let n = a.len();
    let p = DMatrix::from_fn(n, n, |i, j| {
        -Complex64::new(1.0, 0.0) / (a[i] + a[j].conj())
    });
    let q = DMatrix::from_fn(n, n, |i, j| -(c[i].conj() * c[j]) / (a[i].conj() + a[j]));
    let l = p
        .cholesky()
        .expect("controllability Gramian is positive definite")
        .l();
    let m = l.adjoint() * q * l;
    let eig = SymmetricEigen::new(m).eigenvalues;
    eig.iter().fold(0.0f64, |acc, &e| acc.max(e)).sqrt()
}

/// Aσ at λ from the data, with its own residual and stability checks.
fn a_sigma(s: &Synthesis, lambda: f64) -> Poly {
    let p = &s.parts;
    let target = &(&p.dc * &p.dc.adjoint()) - &(&p.c2 * &p.c2.adjoint()).scale(lambda.powi(-2));
    let a = spectral_factor(&target).unwrap();
    assert!(rel_resid(&(&a * &a.adjoint()), &target) < 1e-10);
    assert!(a.is_hurwitz());
    a
}

fn check(name: &str, s: &Synthesis) {
    let p = &s.parts;
    let w = &s.problem.weights;
    // Steps 1 and 2 by direct polynomial products.
    let e = &(&p.a2 * &p.a2.adjoint()) + &(&p.b2 * &p.b2.adjoint());
    assert!(
        rel_resid(&(&p.dc * &p.dc.adjoint()), &e) < 1e-12,
        "{name}: Dc"
    );
    assert!(p.dc.is_hurwitz(), "{name}: Dc stable");
    let a_aq = &p.a * &w.s_den;
    let lhs = &(&p.dc.adjoint() * &p.g) + &(&p.f * &a_aq);
    assert!(
        rel_resid(&lhs, &(&(&p.b2.adjoint() * &w.s_num) * &s.c)) < 1e-11,
        "{name}: eq 1"
    );
    let lhs = &(&p.dc.adjoint() * &p.h) - &(&(&p.f * &p.b) * &w.m_den);
    assert!(
        rel_resid(&lhs, &(&(&p.a2.adjoint() * &w.m_num) * &s.c)) < 1e-11,
        "{name}: eq 2"
    );
    let sum = &(&(&p.g * &p.b) * &w.m_den) + &(&p.h * &a_aq);
    assert!(
        rel_resid(&sum, &(&s.c * &p.dc)) < 1e-11,
        "{name}: G·B·Ar + H·A·Aq = C·Dc"
    );

    // The Hankel norm equals λ at λ, and brackets it on either side.
    let h = hankel_norm(&p.f, &p.dc, &a_sigma(s, s.lambda));
    assert!(
        (h - s.lambda).abs() <= HANKEL_REL * s.lambda,
        "{name}: Hankel {h} vs λ {}",
        s.lambda
    );
    let below = s.lambda * (1.0 - BRACKET_STEP);
    assert!(
        hankel_norm(&p.f, &p.dc, &a_sigma(s, below)) > below,
        "{name}: below"
    );
    let above = s.lambda * (1.0 + BRACKET_STEP);
    assert!(
        hankel_norm(&p.f, &p.dc, &a_sigma(s, above)) < above,
        "{name}: above"
    );
}

/// sqrt(X(ω)) of an arbitrary controller num/den on the synthesis model.
fn cost(s: &Synthesis, num: &Poly, den: &Poly, omega: f64) -> f64 {
    let w = &s.problem.weights;
    let jw = |p: &Poly| p.eval_jw(omega);
    let sens = jw(&s.g0.den) * jw(den) / (jw(&s.g0.den) * jw(den) + jw(&s.g0.num) * jw(num));
    let noise = jw(&s.c) / jw(&s.g0.den);
    let ws = jw(&w.s_num) / jw(&w.s_den) * sens * noise;
    let wm = jw(&w.m_num) / jw(&w.m_den) * (jw(num) / jw(den)) * sens * noise;
    (ws.norm_sqr() + wm.norm_sqr()).sqrt()
}

/// The max of `f` over a sorted grid, refined by golden-section search
/// between the neighbours of the best grid point.
fn refined_max(grid: &[f64], f: impl Fn(f64) -> f64) -> f64 {
    let (i, _) = grid
        .iter()
        .enumerate()
        .map(|(i, &x)| (i, f(x)))
        .fold((0, f64::NEG_INFINITY), |b, c| if c.1 > b.1 { c } else { b });
    let (mut a, mut b) = (grid[i.saturating_sub(1)], grid[(i + 1).min(grid.len() - 1)]);
    let phi = (5f64.sqrt() - 1.0) / 2.0;
    for _ in 0..100 {
        let (x1, x2) = (b - phi * (b - a), a + phi * (b - a));
        if f(x1) > f(x2) { b = x2 } else { a = x1 }
    }
    f(grid[i]).max(f(0.5 * (a + b)))
}

/// λ_lo and λ_hi against dense sampling: never below the sampled sup, and
/// close to it. λ_hi is the cost of the H2 controller Ar·G/(Aq·H).
fn check_bounds(name: &str, s: &Synthesis) {
    let p = &s.parts;
    let w = &s.problem.weights;
    let grid: Vec<f64> = std::iter::once(0.0)
        .chain((0..=56_000).map(|i| 10f64.powf(-7.0 + 14.0 * i as f64 / 56_000.0)))
        .collect();
    let lo = refined_max(&grid, |x| (p.c2.eval_jw(x) / p.dc.eval_jw(x)).norm());
    assert!(
        lo <= s.lambda_lo * (1.0 + 1e-12) && s.lambda_lo <= lo * (1.0 + 1e-10),
        "{name}: λ_lo"
    );
    let (num, den) = (&w.m_den * &p.g, &w.s_den * &p.h);
    let hi = refined_max(&grid[1..], |x| cost(s, &num, &den, x));
    assert!(
        hi <= s.lambda_hi * (1.0 + 1e-9) && s.lambda_hi <= hi * (1.0 + 1e-10),
        "{name}: λ_hi {hi} vs {}",
        s.lambda_hi
    );
}

#[test]
fn step_4_agrees_with_the_hankel_norm_on_the_papers_designs() {
    for name in [
        "fig5-k50",
        "fig5-k100",
        "fig6-k5",
        "fig6-k10",
        "fig6-k20",
        "smith-k0.5",
    ] {
        let s = synthesize(&load(name).problem).unwrap();
        check(name, &s);
        check_bounds(name, &s);
    }
}

/// The non-generic design of tests/synth.rs (tests/data/non-generic.toml): the noise term
/// dominates at ω = 0.
const NON_GENERIC: &str = include_str!("../data/non-generic.toml");

#[test]
fn the_non_generic_optimum_is_at_the_lower_bound() {
    let s = synthesize(&Design::from_toml_str(NON_GENERIC).unwrap().problem).unwrap();
    assert!(!s.generic);
    // Just above λ_lo the Hankel norm is already below λ: no λ in between
    // is optimal, so λ_opt = λ_lo.
    for eps in [1e-6, 1e-4, 1e-2] {
        let lambda = s.lambda_lo * (1.0 + eps);
        let h = hankel_norm(&s.parts.f, &s.parts.dc, &a_sigma(&s, lambda));
        assert!(h < lambda, "ε = {eps}: Hankel {h} ≥ λ {lambda}");
    }
}
