//! The discrete law and the sampled loop: stability with the true delay
//! against independent computations, convergence to the continuous loop, the
//! exact fractional model delay.

use hinf::analysis::delay_nyquist::{self, DelayLoop};
use hinf::deploy::discretise::{self, Discrete, DiscretiseError, SampledSmith};
use hinf::design::Design;
use hinf::model::poly::Poly;
use hinf::model::rational::Rational;
use hinf::sim::plant::{ContinuousModel, DiscretePlant, PlantOverrides};
use hinf::sim::stepper::{self, ReferenceLaw};
use nalgebra::DVector;
use num_complex::Complex64;

fn design(name: &str) -> Design {
    Design::load(format!("{}/../designs/{name}.toml", env!("CARGO_MANIFEST_DIR")).as_ref()).unwrap()
}

/// The note's check value for design (i): an independent input.
fn design_i() -> Rational {
    Rational::new(
        Poly::from_desc(&[1.0, 3.0, 2.0]).scale(0.156899),
        Poly::from_desc(&[1.0, 3.152733, 2.461738, 0.0]),
    )
}

fn plant_of(d: &Design) -> Rational {
    Rational::new(d.problem.plant.num.clone(), d.problem.plant.den.clone())
}

/// The closed-loop step response of `C0·G·e^(−s·delay)` by RK4 with step `h`
/// (delay a multiple of h), the delayed input at the half steps by cubic
/// Hermite interpolation of u and u̇ (O(h⁴), like RK4 itself). Returns y at
/// every multiple of h.
fn continuous_step(c0: &Rational, g: &Rational, delay: f64, h: f64, t_end: f64) -> Vec<f64> {
    let p = ContinuousModel::from_rational(g, "g").unwrap();
    let c = ContinuousModel::from_rational(c0, "c0").unwrap();
    let (np, nc) = (p.order(), c.order());
    let n = (t_end / h).round() as usize;
    let lag = (delay / h).round() as i64;
    let r = 1.0;
    let split = |x: &DVector<f64>| (x.rows(0, np).into_owned(), x.rows(np, nc).into_owned());
    let deriv = |x: &DVector<f64>, w: f64| -> DVector<f64> {
        let (xp, xc) = split(x);
        let e = r - p.c.dot(&xp);
        let mut d = DVector::zeros(np + nc);
        d.rows_mut(0, np).copy_from(&(&p.a * &xp + &p.b * w));
        d.rows_mut(np, nc).copy_from(&(&c.a * &xc + &c.b * e));
        d
    };
    let (mut u, mut du): (Vec<f64>, Vec<f64>) = (Vec::new(), Vec::new());
    // w at half-step index j2 of the delayed time.
    let w_at = |u: &[f64], du: &[f64], j2: i64| -> f64 {
        if j2 < 0 {
            return 0.0;
        }
        let j = (j2 / 2) as usize;
        if j2 % 2 == 0 {
            u[j]
        } else {
            (u[j] + u[j + 1]) / 2.0 + h / 8.0 * (du[j] - du[j + 1])
        }
    };
    let mut x = DVector::<f64>::zeros(np + nc);
    let mut y = Vec::with_capacity(n + 1);
    for k in 0..=n as i64 {
        let (xp, xc) = split(&x);
        y.push(p.c.dot(&xp));
        let w0 = w_at(&u, &du, 2 * k - 2 * lag);
        let dx = deriv(&x, w0);
        let (dxp, dxc) = split(&dx);
        u.push(c.c.dot(&xc) + c.d * (r - p.c.dot(&xp)));
        du.push(c.c.dot(&dxc) - c.d * p.c.dot(&dxp));
        let wm = w_at(&u, &du, 2 * k + 1 - 2 * lag);
        let w1 = w_at(&u, &du, 2 * k + 2 - 2 * lag);
        let k1 = dx;
        let k2 = deriv(&(&x + &k1 * (h / 2.0)), wm);
        let k3 = deriv(&(&x + &k2 * (h / 2.0)), wm);
        let k4 = deriv(&(&x + &k3 * h), w1);
        x += (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0);
    }
    y
}

/// Tustin's error is O(ts²) once the zero-order hold's half-sample delay is
/// accounted for: the sampled loop behaves like the continuous loop with the
/// delay T + ts/2 and the reference leading by ts/2 (the trapezoidal rule
/// sees the step half a sample early). So y[k] is compared with that loop at
/// k·ts + ts/2; without the correction the error is O(ts) (also checked).
#[test]
fn tustin_step_response_converges_at_second_order() {
    let base = design("fig5-k50");
    let c0 = design_i();
    let g = plant_of(&base);
    // RK4 step of the reference: ts/2 and T are multiples of it for every ts.
    const H: f64 = 0.0025;
    const T_END: f64 = 40.0;
    let (mut corrected, mut plain) = (Vec::new(), Vec::new());
    for ts in [0.04, 0.02, 0.01] {
        let mut d = base.clone();
        d.deploy.discrete.ts = ts;
        let law = Discrete::new(&d, &c0).unwrap();
        let mut plant = DiscretePlant::from_design(&d, &PlantOverrides::default()).unwrap();
        let res = stepper::step_response(&mut plant, &mut ReferenceLaw::new(&law), 1.0, T_END);
        let shifted = continuous_step(&c0, &g, d.problem.plant.delay + ts / 2.0, H, T_END + ts);
        let unshifted = continuous_step(&c0, &g, d.problem.plant.delay, H, T_END + ts);
        let err = |yc: &[f64], lead: f64| {
            res.records
                .iter()
                .map(|r| (r.y - yc[((r.t + lead) / H).round() as usize]).abs())
                .fold(0.0, f64::max)
        };
        corrected.push(err(&shifted, ts / 2.0));
        plain.push(err(&unshifted, 0.0));
    }
    for w in corrected.windows(2) {
        // Halving ts divides an O(ts²) error by 4; 3.5 leaves room for the
        // higher-order terms at the coarsest ts.
        assert!(w[0] / w[1] > 3.5, "not second order: {corrected:?}");
    }
    for w in plain.windows(2) {
        assert!(
            w[0] / w[1] > 1.8 && w[0] / w[1] < 2.2,
            "hold delay not O(ts): {plain:?}"
        );
    }
    assert!(corrected[2] < 1e-5, "{corrected:?}");
}

/// The discrete Nyquist count equals the roots of the characteristic
/// polynomial z^(N+1)·Dc·Dp + Nc·Np outside the unit circle (N = 60 samples).
#[test]
fn sampled_loop_stability_matches_the_characteristic_roots() {
    let d = design("fig5-k50");
    let mut seen = (false, false);
    for k in [0.5, 1.0, 2.0, 4.0, 8.0] {
        let mut c = design_i();
        c.num = c.num.scale(k);
        let cz = discretise::controller(&c, &d).unwrap();
        let term = discretise::plant_term(&d, d.problem.plant.delay).unwrap();
        let chk = discretise::sampled_nyquist(&cz, std::slice::from_ref(&term)).unwrap();
        let (nc, dc) = cz.polys();
        let (np, dp) = term.tf.polys();
        let chi = &(&Poly::monomial(term.lag, 1.0) * &(&dc * &dp)) + &(&nc * &np);
        let outside = chi.roots().iter().filter(|r| r.norm() > 1.0).count() as i64;
        assert_eq!(chk.closed_loop_unstable, outside, "gain ×{k}");
        if outside == 0 {
            seen.0 = true;
        } else {
            seen.1 = true;
        }
    }
    assert!(
        seen.0 && seen.1,
        "the gains should cover a stable and an unstable loop"
    );
}

/// With 3000 samples of delay (ts = 1 ms, T = 3 s) the discrete test agrees
/// with the continuous exact Nyquist test of the same loop.
#[test]
fn thousands_of_samples_of_delay_agree_with_the_continuous_test() {
    let mut d = design("fig5-k50");
    d.deploy.discrete.ts = 1e-3;
    let g = plant_of(&d);
    let mut outcomes = Vec::new();
    for k in [1.0, 6.0] {
        let mut c = design_i();
        c.num = c.num.scale(k);
        let cz = discretise::controller(&c, &d).unwrap();
        let term = discretise::plant_term(&d, d.problem.plant.delay).unwrap();
        assert_eq!(term.lag, 3001);
        let chk = discretise::sampled_nyquist(&cz, &[term]).unwrap();
        let cont =
            delay_nyquist::is_stable(&DelayLoop::plain(g.mul(&c), d.problem.plant.delay)).unwrap();
        assert_eq!(chk.stable(), cont, "gain ×{k}: {chk:?}");
        outcomes.push(cont);
    }
    assert_eq!(outcomes, [true, false], "one stable and one unstable loop");
}

/// An unstable sampled loop is a typed error, not a law.
#[test]
fn an_unstable_sampled_loop_is_rejected() {
    let d = design("fig5-k50");
    let mut c = design_i();
    c.num = c.num.scale(8.0);
    assert!(matches!(
        Discrete::new(&d, &c),
        Err(DiscretiseError::Unstable { .. })
    ));
}

/// The step response of B/A = 2/((s+1)(s+2)): 1 − 2e^(−t) + e^(−2t).
fn plant_step(t: f64) -> f64 {
    if t <= 0.0 {
        0.0
    } else {
        1.0 - 2.0 * (-t).exp() + (-2.0 * t).exp()
    }
}

/// The fractional model delay is exact for a ZOH input: ŷ_d = z^(−(d+1))·H_f·u
/// equals the continuous model's output at the samples, by superposition of
/// step responses delayed by T2 (closed form, independent of the code).
#[test]
fn fractional_model_delay_is_exact() {
    let d = design("smith-k0.5");
    let ts = d.deploy.discrete.ts;
    for t2 in [3.52, 3.5 + 1e-6, 0.013] {
        let m = SampledSmith::new(&plant_of(&d), t2, ts).unwrap();
        let samples = t2 / ts;
        assert_eq!(m.delay_samples, samples.floor() as usize);
        assert!(
            (m.delay_fraction - samples.fract()).abs() < 1e-9,
            "{t2}: fraction kept"
        );
        assert_eq!(
            m.capacity,
            m.delay_samples + 1,
            "fractional: u line of d + 1"
        );
        let (b, a) = m.delayed.difference_equation();
        let lag = m.delay_samples + 1;
        let u: Vec<f64> = (0..400)
            .map(|k| ((k * 7919) % 13) as f64 / 6.0 - 1.0)
            .collect();
        let (mut x, mut y) = (vec![0.0; a.len()], vec![0.0; a.len()]);
        for k in 0..u.len() {
            let input = if k >= lag { u[k - lag] } else { 0.0 };
            x.rotate_right(1);
            x[0] = input;
            let mut acc: f64 = b.iter().zip(&x).map(|(b, x)| b * x).sum();
            for i in 1..a.len() {
                acc -= a[i] * y[i - 1];
            }
            y.rotate_right(1);
            y[0] = acc;
            let t = k as f64 * ts;
            let exact: f64 = (0..=k)
                .map(|j| {
                    let du = u[j] - if j > 0 { u[j - 1] } else { 0.0 };
                    du * plant_step(t - j as f64 * ts - t2)
                })
                .sum();
            assert!(
                (acc - exact).abs() < 1e-12,
                "T2 = {t2}, k = {k}: {acc} vs {exact}"
            );
        }
    }
}

/// T2/ts within 1e-9 of an integer is that integer; the integer model is z·G0.
#[test]
fn whole_sample_model_delay_is_recognised() {
    let d = design("smith-k0.5");
    let m = SampledSmith::new(&plant_of(&d), 3.5 + 1e-12, d.deploy.discrete.ts).unwrap();
    assert_eq!((m.delay_samples, m.delay_fraction), (70, 0.0));
    assert_eq!(m.capacity, 70, "whole samples: ŷ line of d");
    // H_f = z·G0 on the unit circle.
    for th in [0.01, 0.5, 2.0] {
        let z = num_complex::Complex64::from_polar(1.0, th);
        let diff = m.delayed.eval(z) - z * m.g0.eval(z);
        assert!(diff.norm() < 1e-12 * m.g0.eval(z).norm(), "θ = {th}");
    }
}

/// The frequency response of a deployed cascade at `theta` rad/sample: gain·Π sections, each
/// (b0 + b1 z⁻¹ + b2 z⁻²)/(1 + a1 z⁻¹ + a2 z⁻²) at z = e^(jθ).
fn cascade_response(c: &controller_core::coefficients::Cascade, theta: f64) -> Complex64 {
    let zi = Complex64::from_polar(1.0, -theta);
    c.sections
        .iter()
        .map(|s| (s.b0 + s.b1 * zi + s.b2 * zi * zi) / (1.0 + s.a1 * zi + s.a2 * zi * zi))
        .product::<Complex64>()
        * c.gain
}

/// The deployed law's sections reproduce C0(jω) at the relative accuracy of the pole-zero
/// grouping and the f64 sections (the roots of C0 are found, mapped and multiplied out).
const DEPLOYED_RESPONSE_REL: f64 = 1e-9;

/// A prewarped Tustin law, as deployed (the coefficient set's sections), matches the
/// continuous C0(jω₀) at the prewarp frequency ω₀, for several ω₀ up to half of Nyquist,
/// while the plain Tustin law is off there by the frequency warping
/// (2/ts)·tan(ω₀ts/2) ≠ ω₀.
#[test]
fn a_prewarped_law_matches_c0_at_the_prewarp_frequency() {
    for name in ["fig5-k50", "fig6-k10", "smith-robust"] {
        let base = design(name);
        let syn = hinf::synthesis::synthesize(&base.problem).unwrap();
        let ts = base.deploy.discrete.ts;
        let nyquist = std::f64::consts::PI / ts;
        for w0 in [0.3, 2.0, 0.5 * nyquist] {
            let want = syn.controller.eval_jw(w0);
            let deployed = |prewarp: Option<f64>| {
                let mut d = base.clone();
                d.deploy.discrete.method = hinf::design::Method::Tustin;
                d.deploy.discrete.prewarp = prewarp;
                let g = hinf::deploy::generate_synthesis(&d, &syn).unwrap();
                cascade_response(&g.set.controller, w0 * ts)
            };
            let pre = deployed(Some(w0));
            let rel = (pre - want).norm() / want.norm();
            assert!(
                rel < DEPLOYED_RESPONSE_REL,
                "{name}, ω₀ = {w0}: prewarped {pre} vs C0(jω₀) {want} ({rel:.1e})"
            );
            // Without the prewarp the law is evaluated at the warped frequency: visibly off.
            let plain = deployed(None);
            let warped = 2.0 / ts * (w0 * ts / 2.0).tan();
            let rel_plain = (plain - want).norm() / want.norm();
            let rel_warped = (plain - syn.controller.eval_jw(warped)).norm() / want.norm();
            assert!(rel_warped < DEPLOYED_RESPONSE_REL, "{name}: plain Tustin");
            assert!(
                rel_plain > 1e3 * DEPLOYED_RESPONSE_REL,
                "{name}, ω₀ = {w0}: the warping ({rel_plain:.1e}) must show"
            );
        }
    }
}

/// The Smith model's delay line is bounded below controller-core's capacity
/// by the FIR reserve, and checked before anything is discretised: the last
/// whole-sample delay that fits is accepted, a fraction more (one entry
/// more) is refused with both figures.
#[test]
fn the_delay_line_is_checked_first_at_its_limit() {
    use controller_core::coefficients::MAX_DELAY_SAMPLES;
    use discretise::{FIR_TAP_RESERVE, MAX_DEPLOY_DELAY_LINE, check_delay_line};
    assert_eq!(MAX_DEPLOY_DELAY_LINE, MAX_DELAY_SAMPLES - FIR_TAP_RESERVE);
    // ts = 0.5 s: T2/ts is exact in f64 for these delays.
    const TS: f64 = 0.5;
    let with_t2 = |t2: f64| {
        let text = std::fs::read_to_string(format!(
            "{}/../designs/smith-k0.5.toml",
            env!("CARGO_MANIFEST_DIR")
        ))
        .unwrap()
        .replace("model_delay = 3.5", &format!("model_delay = {t2:?}"))
        .replace("ts = 0.05", &format!("ts = {TS:?}"));
        Design::from_toml_str(&text).unwrap()
    };
    let last = f64::from(MAX_DEPLOY_DELAY_LINE) * TS;
    assert_eq!(check_delay_line(&with_t2(last)), Ok(MAX_DEPLOY_DELAY_LINE));
    let e = check_delay_line(&with_t2(last + 0.25 * TS)).unwrap_err();
    assert!(
        matches!(e, DiscretiseError::DelayLine { needed, max, .. } if needed == f64::from(MAX_DEPLOY_DELAY_LINE) + 1.0 && max == MAX_DEPLOY_DELAY_LINE),
        "{e}"
    );
    // Discrete::new refuses it too, before discretising (no sampled loop
    // check of a 60 000-sample delay is run).
    let d = with_t2(last + 0.25 * TS);
    let syn = hinf::synthesis::synthesize(&d.problem).unwrap();
    assert!(matches!(
        Discrete::from_synthesis(&d, &syn),
        Err(DiscretiseError::DelayLine { .. })
    ));
    // Other scenarios have no delay line.
    assert_eq!(check_delay_line(&design("fig5-k50")), Ok(0));
}
