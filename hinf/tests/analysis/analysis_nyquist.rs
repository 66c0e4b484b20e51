//! Exact Nyquist tests and delay margins against independent computations.

use hinf::analysis::delay_nyquist::{
    DelayLoop, delay_margin, gain_crossings, model_delay_range, nyquist,
};
use hinf::model::poly::Poly;
use hinf::model::rational::Rational;

fn tf(num: &[f64], den: &[f64]) -> Rational {
    Rational::new(Poly::from_desc(num), Poly::from_desc(den))
}

/// Gain crossings are bisected to 1e-13 relative; a closed-form delay margin
/// agrees to round-off of atan and sqrt on top of that.
const CROSSING_AGREEMENT: f64 = 1e-9;
/// The brute-force search bisects the extra delay to this, s.
const BRUTE_FORCE_RESOLUTION: f64 = 1e-7;
/// Crossing and brute force agree to the brute force's resolution plus the
/// Nyquist test's own decision near the edge (a root within ~1e-6 of the axis).
const BRUTE_FORCE_AGREEMENT: f64 = 1e-5;
/// Distance from an edge of the model-delay range at which the exact test
/// must already give the other answer, s (the range is bisected to 1e-6 s).
const EDGE_PROBE: f64 = 1e-4;

/// Design (i), k = 50 (hinf-algorithm.md): 0.156899·(s+1)(s+2)/(s·(s²+3.152733s+2.461738)).
fn design_i_loop() -> Rational {
    let g0 = tf(&[2.0], &[1.0, 3.0, 2.0]);
    let c0 = tf(
        &[0.156899, 0.470697, 0.313798],
        &[1.0, 3.152733, 2.461738, 0.0],
    );
    g0.mul(&c0)
}

/// k·e^(−sT)/(s+1): the crossing is at ω = sqrt(k² − 1), the closed loop is
/// stable for T < (π − atan ω)/ω (the classical first-order-plus-delay result).
#[test]
fn first_order_plus_delay_matches_closed_form() {
    for &k in &[0.5, 2.0, 5.0] {
        let r = tf(&[k], &[1.0, 1.0]);
        let t_crit = if k > 1.0 {
            let w = (k * k - 1.0_f64).sqrt();
            (std::f64::consts::PI - w.atan()) / w
        } else {
            f64::INFINITY
        };
        for &t in &[0.1, 0.5, 1.0, 2.0] {
            let rep = nyquist(&DelayLoop::plain(r.clone(), t)).unwrap();
            assert_eq!(rep.stable, t < t_crit, "k = {k}, T = {t}: {rep:?}");
        }
        let dm = delay_margin(&DelayLoop::plain(r.clone(), 0.0)).unwrap();
        if k > 1.0 {
            assert!(
                (dm - t_crit).abs() < CROSSING_AGREEMENT * t_crit,
                "k = {k}: {dm} vs {t_crit}"
            );
        } else {
            assert!(dm.is_infinite());
        }
    }
}

/// k·e^(−sT)/s: the closed loop is stable iff k·T < π/2 (crossing at ω = k,
/// phase −π/2 − kT).
#[test]
fn integrator_plus_delay_matches_closed_form() {
    let k = 0.8;
    let r = tf(&[k], &[1.0, 0.0]);
    let t_crit = std::f64::consts::FRAC_PI_2 / k;
    for &t in &[0.5, 1.5, 1.9, 2.0, 3.0] {
        let rep = nyquist(&DelayLoop::plain(r.clone(), t)).unwrap();
        assert_eq!(rep.stable, t < t_crit, "T = {t}: {rep:?}");
    }
    let dm = delay_margin(&DelayLoop::plain(r, 0.5)).unwrap();
    assert!((dm - (t_crit - 0.5)).abs() < CROSSING_AGREEMENT, "{dm}");
}

/// An unstable open loop: k·e^(−sT)/(s − 1). Without delay the closed-loop
/// pole is 1 − k; with delay the crossing is at ω = sqrt(k² − 1) and the loop
/// is stable iff ω·T < atan(ω). P = 1 must be counted.
#[test]
fn open_loop_rhp_pole_is_counted() {
    let k = 2.0_f64;
    let r = tf(&[k], &[1.0, -1.0]);
    let w = (k * k - 1.0).sqrt();
    let t_crit = w.atan() / w;
    for &t in &[0.0, 0.3, 0.6, 0.7, 1.0] {
        let rep = nyquist(&DelayLoop::plain(r.clone(), t)).unwrap();
        assert_eq!(rep.open_loop_rhp_poles, 1);
        assert_eq!(rep.stable, t < t_crit, "T = {t}: {rep:?}");
    }
    let weak = nyquist(&DelayLoop::plain(tf(&[0.5], &[1.0, -1.0]), 0.0)).unwrap();
    assert!(!weak.stable);
    assert_eq!(weak.unstable_roots, 1);
}

/// Poles on the axis away from 0: k/((s² + 1)(s + 1)). Routh on
/// s³ + s² + s + (1 + k): stable iff −1 < k < 0; for k > 0 two roots in the RHP.
#[test]
fn axis_poles_are_indented() {
    for (k, stable) in [(-0.5, true), (0.5, false), (2.0, false)] {
        let r = tf(&[k], &[1.0, 1.0, 1.0, 1.0]);
        let rep = nyquist(&DelayLoop::plain(r, 0.0)).unwrap();
        assert_eq!(rep.axis_poles, 2);
        assert_eq!(rep.stable, stable, "k = {k}: {rep:?}");
        if !stable {
            assert_eq!(rep.unstable_roots, 2, "k = {k}: {rep:?}");
        }
    }
}

/// The first extra delay at which the exact Nyquist test fails, found without
/// gain crossings: a scan by `step`, then bisection.
fn brute_force_delay_margin(l: &DelayLoop, limit: f64, step: f64) -> f64 {
    let stable = |d: f64| nyquist(&l.with_extra_delay(d)).unwrap().stable;
    let mut good = 0.0;
    let mut bad = loop {
        let next = good + step;
        if next > limit {
            return f64::INFINITY;
        }
        if !stable(next) {
            break next;
        }
        good = next;
    };
    while bad - good > BRUTE_FORCE_RESOLUTION {
        let m = 0.5 * (good + bad);
        if stable(m) {
            good = m;
        } else {
            bad = m;
        }
    }
    good
}

/// A loop with three gain crossings: 0.5/(s(s+1)) with a lightly damped
/// resonance at 5 rad/s that lifts |L| above 1 again. The low crossing has the
/// smallest phase margin in radians, but the resonance crossings, being fast,
/// bind: the delay margin is min PMᵢ/ωᵢ, not PM_min/ω(PM_min).
#[test]
fn delay_margin_takes_every_crossing() {
    let (wn, zeta) = (5.0_f64, 0.004);
    let l = DelayLoop::plain(
        tf(&[0.5], &[1.0, 1.0, 0.0]).mul(&tf(&[wn * wn], &[1.0, 2.0 * zeta * wn, wn * wn])),
        0.0,
    );
    assert!(nyquist(&l).unwrap().stable);
    let cs = gain_crossings(&l).unwrap();
    assert!(cs.len() >= 3, "{cs:?}");
    let smallest_pm = cs
        .iter()
        .min_by(|a, b| a.phase_margin.total_cmp(&b.phase_margin))
        .unwrap();
    let dm = delay_margin(&l).unwrap();
    assert!(dm < smallest_pm.delay_margin * 0.5, "{dm} vs {cs:?}");
    let brute = brute_force_delay_margin(&l, 10.0, 0.005);
    assert!(
        (dm - brute).abs() < BRUTE_FORCE_AGREEMENT,
        "crossings {dm}, brute force {brute}"
    );
}

/// Two gain crossings, the second binding, in closed form: L = k·s/(s+1)²·e^(−sT0) has
/// |L| = kω/(1 + ω²), which crosses 1 at ω₁,₂ = (k ∓ √(k² − 4))/2 (ω₁ω₂ = 1), and
/// arg L = π/2 − 2·atan ω − ωT0. The extra lag that puts L on −1 is φ = arg L + π:
/// φ₁ = 3π/2 − 2·atan ω₁ − ω₁T0 at the slow crossing, φ₂ = π/2 + 2·atan ω₁ − ω₂T0 at the fast
/// one (atan ω₂ = π/2 − atan ω₁). The delay margin is the smaller φᵢ/ωᵢ, the second's; the
/// first is many times larger, so a margin taken from the first crossing alone (or from the
/// largest) fails here.
#[test]
fn delay_margin_is_the_smaller_of_two_crossings() {
    use std::f64::consts::PI;
    for (k, t0) in [(3.0_f64, 0.0), (3.0, 0.3), (5.0, 0.1)] {
        let l = DelayLoop::plain(tf(&[k, 0.0], &[1.0, 2.0, 1.0]), t0);
        let root = (k * k - 4.0).sqrt();
        let (w1, w2) = ((k - root) / 2.0, (k + root) / 2.0);
        let dm1 = (1.5 * PI - 2.0 * w1.atan() - w1 * t0) / w1;
        let dm2 = (0.5 * PI + 2.0 * w1.atan() - w2 * t0) / w2;
        assert!(dm2 > 0.0 && dm1 > 5.0 * dm2, "k = {k}: {dm1} vs {dm2}");
        let cs = gain_crossings(&l).unwrap();
        assert_eq!(cs.len(), 2, "k = {k}: {cs:?}");
        for (c, (w, dm)) in cs.iter().zip([(w1, dm1), (w2, dm2)]) {
            assert!(
                (c.omega - w).abs() < CROSSING_AGREEMENT * w,
                "{c:?} vs ω = {w}"
            );
            assert!(
                (c.delay_margin - dm).abs() < CROSSING_AGREEMENT * dm,
                "{c:?} vs {dm}"
            );
        }
        let margin = delay_margin(&l).unwrap();
        assert!(
            (margin - dm2).abs() < CROSSING_AGREEMENT * dm2,
            "k = {k}, T0 = {t0}: {margin} vs {dm2} (first crossing {dm1})"
        );
        // The exact test flips there.
        let stable = |d: f64| nyquist(&l.with_extra_delay(d)).unwrap().stable;
        assert!(stable(0.999 * dm2) && !stable(1.001 * dm2), "k = {k}");
    }
}

/// Design (i) with k = 50 is conservative, as the paper says: stable with
/// the true 3 s delay and tolerating more than as much again.
#[test]
fn design_i_is_stable_with_the_true_delay() {
    let l = DelayLoop::plain(design_i_loop(), 3.0);
    let rep = nyquist(&l).unwrap();
    assert!(rep.stable, "{rep:?}");
    assert_eq!(rep.axis_poles, 1);
    let dm = delay_margin(&l).unwrap();
    assert!(dm > 3.0, "{dm}");
    let brute = brute_force_delay_margin(&l, 20.0, 0.05);
    assert!(
        (dm - brute).abs() < BRUTE_FORCE_AGREEMENT,
        "crossings {dm}, brute force {brute}"
    );
}

/// The model-delay range of a Smith loop ends where the exact test flips.
#[test]
fn model_delay_range_edges_flip_the_exact_test() {
    let l0 = design_i_loop();
    let r = model_delay_range(&l0, 3.0, 3.0).unwrap().unwrap();
    assert!(r.lo < 3.0 && r.hi > 3.0, "{r:?}");
    let stable = |t2: f64| {
        nyquist(&DelayLoop::smith(l0.clone(), 3.0, t2))
            .unwrap()
            .stable
    };
    if !r.lo_at_zero {
        assert!(
            stable(r.lo + EDGE_PROBE) && !stable(r.lo - EDGE_PROBE),
            "{r:?}"
        );
    }
    if !r.hi_at_scan_end {
        assert!(
            stable(r.hi - EDGE_PROBE) && !stable(r.hi + EDGE_PROBE),
            "{r:?}"
        );
    }
}
