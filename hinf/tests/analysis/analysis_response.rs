//! Frequency responses: the continuous loop against the margins' loop, the
//! deployed law against the Tustin map and the sampled Nyquist test.

use hinf::analysis::delay_nyquist::DelayLoop;
use hinf::analysis::margins::sensitivity;
use hinf::analysis::response::{
    FrequencyRange, MAX_RESPONSE_POINTS, ResponseError, continuous_response, loop_at, loop_phase,
    rational_phase,
};
use hinf::deploy::generate_synthesis;
use hinf::deploy::response::{DeployedLaw, discrete_response};
use hinf::design::Design;
use hinf::model::poly::Poly;
use hinf::model::rational::Rational;
use hinf::synthesis::synthesize;

/// Two evaluations of the same complex expression in different orders agree to this.
const SAME_VALUE: f64 = 1e-12;
/// The set's f64 sections against the exact Tustin law: the sections'
/// coefficients are rounded once (1e-16 relative), the roots recovered from
/// them move by up to about 1e-16/(root separation) (1e-12 for the paper's
/// nearly coincident roots near z = 1); allow three orders above.
const SECTIONS_AGREEMENT: f64 = 1e-9;

fn load(path: &str) -> Design {
    Design::load(std::path::Path::new(&format!(
        "{}/../designs/{path}.toml",
        env!("CARGO_MANIFEST_DIR")
    )))
    .unwrap()
}

/// The continuous response's S is the margins' S = A/(A + B) (the loop the
/// exact test decides), and T = 1 − S, M = K·S.
#[test]
fn continuous_response_is_the_exact_tests_loop() {
    for name in ["fig5-k50", "fig6-k10", "smith-k0.5", "smith-robust"] {
        let d = load(name);
        let syn = synthesize(&d.problem).unwrap();
        let real = DelayLoop::from_synthesis(&syn);
        for p in continuous_response(&syn, &FrequencyRange::default()) {
            let s = sensitivity(&real, p.omega);
            assert!(
                (p.s_abs - s.norm()).abs() <= SAME_VALUE * s.norm().max(1.0),
                "{name} at {}: {} vs {}",
                p.omega,
                p.s_abs,
                s.norm()
            );
            let l = loop_at(&syn, p.omega);
            assert!((l.s + l.t - 1.0).norm() <= SAME_VALUE, "{name}: S + T");
            assert!((l.m - l.controller * l.s).norm() <= SAME_VALUE * l.m.norm().max(1.0));
        }
    }
}

/// `tan(x/2)/(x/2) − 1` for x = ω·ts: the relative frequency shift of the
/// Tustin map `ω' = (2/ts)·tan(ω·ts/2)`.
fn warping(omega: f64, ts: f64) -> f64 {
    let h = omega * ts / 2.0;
    h.tan() / h - 1.0
}

/// The deployed Tustin law at e^(jω·ts) is C0(jω') exactly (the warped
/// frequency), and at low frequency it is C0(jω) within the warping bound:
/// each of the n poles and zeros moves its factor by at most the relative
/// shift, so |ΔK|/|K| ≤ n·δ + O(δ²).
#[test]
fn deployed_law_is_the_warped_continuous_law() {
    for name in ["fig5-k50", "fig6-k10"] {
        let d = load(name);
        let syn = synthesize(&d.problem).unwrap();
        let g = generate_synthesis(&d, &syn).unwrap();
        let law = DeployedLaw::of(&g.set);
        let ts = g.set.ts;
        let c0 = &syn.controller;
        let n = (c0.num.degree() + c0.den.degree()) as f64;
        for w in [1e-4, 1e-3, 1e-2, 0.1, 1.0, 10.0] {
            let k = law.controller_at(w);
            let warped = 2.0 / ts * (w * ts / 2.0).tan();
            let exact = c0.eval_jw(warped);
            assert!(
                (k - exact).norm() <= SECTIONS_AGREEMENT * exact.norm(),
                "{name} at {w}: {k} vs C0(j{warped}) = {exact}"
            );
            let delta = warping(w, ts);
            let bound = n * delta * (1.0 + n * delta) + SECTIONS_AGREEMENT;
            let cont = c0.eval_jw(w);
            assert!(
                (k - cont).norm() <= bound * cont.norm(),
                "{name} at {w}: {k} vs {cont}, bound {bound}"
            );
        }
    }
}

/// Points of the grid on which the deployed |S| is maximised.
const SAMPLED_GRID_POINTS: usize = 20_000;
/// The sampled Nyquist test's modulus margin is the minimum of |1 + L| over
/// its contour points (4096 and more) at radius 1 + 1e-9, ours a maximum over
/// another grid: both sit within the grids' resolution of the true extremum.
const MODULUS_AGREEMENT: f64 = 1e-3;

/// The deployed response against code generation's sampled Nyquist test
/// (the exact discrete law with the sampled plant: a different evaluation of
/// the same loop). That test's modulus margin is min |1 + C0·(P + G0 −
/// z^(−d)·D)| = min |A + B|, with `A = 1 + C0·(G0 − z^(−d)·D) = C0/K` and
/// `S = A/(A + B)`: so min |C0/K|/|S| over our grid, and for a plain law
/// (A = 1) 1/max |S|, for plain and Smith designs.
#[test]
fn deployed_response_agrees_with_the_sampled_nyquist_test() {
    for name in ["fig5-k50", "fig6-k10", "smith-k0.5", "smith-robust"] {
        let d = load(name);
        let syn = synthesize(&d.problem).unwrap();
        let g = generate_synthesis(&d, &syn).unwrap();
        let ts = g.set.ts;
        let nyquist = std::f64::consts::PI / ts;
        let range = FrequencyRange::new(1e-4, nyquist, SAMPLED_GRID_POINTS).unwrap();
        let pts = discrete_response(&d, &g.set, &range).unwrap();
        let return_difference = pts
            .iter()
            .map(|p| {
                let k = num_complex::Complex64::new(p.controller_re, p.controller_im);
                let a = g.law.controller.freq(p.omega * ts) / k;
                a.norm() / p.s_abs
            })
            .fold(f64::INFINITY, f64::min);
        let mm = g.law.check.modulus_margin;
        assert!(
            (return_difference - mm).abs() <= MODULUS_AGREEMENT * mm,
            "{name}: min |A + B| {return_difference} vs modulus margin {mm}"
        );
        if g.set.smith.is_none() {
            let peak = pts.iter().map(|p| p.s_abs).fold(0.0, f64::max);
            assert!(
                (peak * mm - 1.0).abs() <= MODULUS_AGREEMENT,
                "{name}: {peak}"
            );
        }
        assert!(pts.iter().all(|p| p.omega <= nyquist));
        assert_eq!(pts.last().unwrap().omega, nyquist);
    }
}

#[test]
fn bad_ranges_are_refused_with_the_condition() {
    use ResponseError::*;
    assert!(matches!(
        FrequencyRange::new(f64::NAN, 1.0, 10),
        Err(NotFinite { .. })
    ));
    assert!(matches!(
        FrequencyRange::new(1.0, f64::INFINITY, 10),
        Err(NotFinite { .. })
    ));
    assert!(matches!(
        FrequencyRange::new(0.0, 1.0, 10),
        Err(NotPositive { .. })
    ));
    assert!(matches!(
        FrequencyRange::new(-1.0, 1.0, 10),
        Err(NotPositive { .. })
    ));
    assert!(matches!(
        FrequencyRange::new(2.0, 1.0, 10),
        Err(Empty { .. })
    ));
    assert!(matches!(
        FrequencyRange::new(1.0, 1.0, 10),
        Err(Empty { .. })
    ));
    assert!(matches!(
        FrequencyRange::new(1.0, 2.0, 1),
        Err(Points { .. })
    ));
    assert!(matches!(
        FrequencyRange::new(1.0, 2.0, MAX_RESPONSE_POINTS + 1),
        Err(Points { .. })
    ));
    let r = FrequencyRange::new(100.0, 1e3, 10).unwrap();
    assert!(matches!(r.up_to_nyquist(0.05), Err(AboveNyquist { .. })));
    let ok = FrequencyRange::new(1e-4, 1e4, 9).unwrap();
    let w = ok.omegas();
    assert_eq!((w[0], w[8], w.len()), (1e-4, 1e4, 9));
    assert!(w.windows(2).all(|p| p[1] > p[0]));
}

/// Largest phase step between neighbouring points of the continuity grid
/// below, rad: 10⁴ points per decade, while the fastest root (|Re r| = 0.1
/// at ω ≈ 1) turns by π over a few 0.1 rad/s, about 0.01 rad per step at most.
const PHASE_STEP: f64 = 0.05;

/// The continuous phase of a rational function is arg R(jω) modulo 2π and
/// has no jumps, also with roots in the right half plane (where atan2 alone
/// would jump by 2π at ω = Im r) and on the axis.
#[test]
fn rational_phase_is_continuous_and_is_the_argument() {
    // Poles 0.5 ± 2j, 0 and −0.1 ± 0.995j; a zero at s = 0.3.
    let den = &Poly::from_desc(&[1.0, -1.0, 4.25]) * &Poly::from_desc(&[1.0, 0.2, 1.0, 0.0]);
    let r = Rational::new(Poly::from_desc(&[-1.0, 0.3]), den);
    let w = FrequencyRange::new(1e-3, 1e2, 50_001).unwrap().omegas();
    let phase: Vec<f64> = w.iter().map(|&x| rational_phase(&r, x)).collect();
    for (i, (&x, &p)) in w.iter().zip(&phase).enumerate() {
        let d = (p - r.eval_jw(x).arg()).rem_euclid(std::f64::consts::TAU);
        assert!(d.min(std::f64::consts::TAU - d) < 1e-9, "ω = {x}: {p}");
        if i > 0 {
            assert!((p - phase[i - 1]).abs() < PHASE_STEP, "jump at ω = {x}");
        }
    }
}

/// The Bode phase of a design's loop is arg L modulo 2π, for plain and Smith designs.
#[test]
fn loop_phase_is_the_argument_of_the_loop() {
    for name in ["fig6-k10", "smith-k0.5"] {
        let d = load(name);
        let syn = synthesize(&d.problem).unwrap();
        let w = FrequencyRange::new(1e-4, 1e2, 2001).unwrap().omegas();
        for (x, p) in w.iter().zip(loop_phase(&syn, &w)) {
            let d = (p - loop_at(&syn, *x).loop_gain.arg()).rem_euclid(std::f64::consts::TAU);
            assert!(
                d.min(std::f64::consts::TAU - d) < 1e-9,
                "{name} at {x}: {p}"
            );
        }
    }
}
