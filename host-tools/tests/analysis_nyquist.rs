//! Exact Nyquist tests and delay margins against independent computations.

use host_tools::nyquist::{DelayLoop, delay_margin, gain_crossings, model_delay_range, nyquist};
use host_tools::poly::Poly;
use host_tools::rational::Rational;

fn tf(num: &[f64], den: &[f64]) -> Rational {
    Rational::new(Poly::from_desc(num), Poly::from_desc(den))
}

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
                (dm - t_crit).abs() < 1e-9 * t_crit,
                "k = {k}: {dm} vs {t_crit}"
            );
        } else {
            assert!(dm.is_infinite());
        }
    }
}

#[test]
fn design_i_is_stable_with_the_true_delay() {
    let l = DelayLoop::plain(design_i_loop(), 3.0);
    let rep = nyquist(&l).unwrap();
    assert!(rep.stable, "{rep:?}");
    assert_eq!(rep.axis_poles, 1);
    let dm = delay_margin(&l).unwrap();
    eprintln!(
        "design (i) delay margin {dm}, crossings {:?}",
        gain_crossings(&l).unwrap()
    );
    assert!(dm > 1.0);
}
