//! The exact dead-time controller as a discrete law: the discrete Nyquist test with the true
//! delay against a closed-loop simulation, the achieved cost against γ_exact as ts → 0, the
//! quadrature against an independent integration, the reduction against its bound, the
//! fractional delay, typed errors.

use hinf::deploy::discretise;
use hinf::deploy::exact_law::{
    self, ExactLaw, ExactLawError, HostStepper, Quadrature, balanced_residualisation, thiran,
};
use hinf::design::Design;
use hinf::exact::structure::{ExactController, exact_controller};
use num_complex::Complex64;

fn design(name: &str) -> Design {
    Design::load(format!("{}/../designs/{name}.toml", env!("CARGO_MANIFEST_DIR")).as_ref()).unwrap()
}

fn exact(d: &Design) -> ExactController {
    exact_controller(&d.problem).unwrap().1
}

const DESIGNS: [&str; 2] = ["fig5-k50", "fig6-k10"];

/// The continuous exact controller's true cost equals γ_exact to this (the figure).
const CONTINUOUS_COST_REL: f64 = 1e-6;

/// The discrete cost at ts/4 may exceed γ_exact by at most this, relative: the ZOH's
/// half-sample lag costs O(ω·ts/2) at the functional's peak (measured 8.6e-4 and 2.3e-3).
const COST_TS4_REL: f64 = 5e-3;

/// The step response of the stable sampled loop settles within this of r = 1 (its slowest
/// closed-loop pole decays over ~30 s; the horizon is 400 s).
const SETTLE_TOL: f64 = 1e-6;

/// A closed loop the count calls unstable: its deviation from r over the last tenth of the
/// horizon exceeds that over the fifth tenth by at least this factor.
const GROWN: f64 = 10.0;

/// The sampled closed loop (plant `z^(−lag)·P(z)` by its difference equation, the law by
/// [`HostStepper`]) from rest under a unit step of r: y at every sample.
fn closed_loop_step(law: &ExactLaw, plant: &discretise::Lagged, gain: f64, n: usize) -> Vec<f64> {
    let (b, a) = plant.tf.difference_equation();
    let mut k = HostStepper::new(law);
    let (mut u_hist, mut y_hist) = (vec![0.0; n + b.len()], vec![0.0; n]);
    for t in 0..n {
        // y[t] = Σ b_i u[t − lag − i] − Σ a_i y[t − i]: u is zero before t = 0.
        let mut y = 0.0;
        for (i, bi) in b.iter().enumerate() {
            if let Some(j) = t.checked_sub(plant.lag + i) {
                y += bi * u_hist[j];
            }
        }
        for (i, ai) in a.iter().enumerate().skip(1) {
            if let Some(j) = t.checked_sub(i) {
                y -= ai * y_hist[j];
            }
        }
        y_hist[t] = y;
        u_hist[t] = gain * k.step(1.0 - y);
    }
    y_hist
}

fn sampled_plant(d: &Design, ts: f64) -> discretise::Lagged {
    let mut d = d.clone();
    d.deploy.discrete.ts = ts;
    discretise::plant_term(&d, d.problem.plant.delay).unwrap()
}

/// The discrete Nyquist test passes with the true delay on both paper designs at their ts,
/// ts/2 and ts/4, for every quadrature rule, and a closed-loop simulation agrees: the step
/// response settles at r. With the law's gain raised until the count says unstable, the
/// simulation diverges.
#[test]
fn the_sampled_loop_is_stable_with_the_true_delay_and_a_simulation_agrees() {
    for name in DESIGNS {
        let d = design(name);
        let k = exact(&d);
        let ts0 = d.deploy.discrete.ts;
        for ts in [ts0, ts0 / 2.0, ts0 / 4.0] {
            for rule in [Quadrature::Centred, Quadrature::Forward, Quadrature::Hold] {
                let law = ExactLaw::new(&k, ts, d.deploy.discrete.method, None, rule).unwrap();
                let chk = exact_law::nyquist_with_delay(&law, &d, d.problem.plant.delay).unwrap();
                assert!(chk.stable(), "{name} ts {ts} {rule:?}: {chk:?}");
                assert_eq!(chk.controller_unstable, 0, "{name} ts {ts} {rule:?}");
            }
        }
        let law = ExactLaw::of_design(&k, &d).unwrap();
        let plant = sampled_plant(&d, ts0);
        let horizon = (400.0 / ts0) as usize;
        let y = closed_loop_step(&law, &plant, 1.0, horizon);
        let tail = y[horizon - 200..]
            .iter()
            .map(|v| (v - 1.0).abs())
            .fold(0.0, f64::max);
        assert!(tail < SETTLE_TOL, "{name}: |y − 1| = {tail:e} at the end");
        // An instability: the loop gain doubled until the count says unstable; the
        // simulation diverges there and stays bounded at half that gain.
        let unstable_at = (1..=8)
            .map(|i| f64::from(1u32 << i))
            .find(|&g| {
                let mut hot = law.clone();
                hot.forward.gain *= g;
                exact_law::nyquist(&hot, &plant)
                    .unwrap()
                    .closed_loop_unstable
                    > 0
            })
            .expect("some gain up to 256 destabilises");
        let growth = |g: f64| {
            let y = closed_loop_step(&law, &plant, g, horizon);
            let dev = |r: std::ops::Range<usize>| {
                y[r].iter().map(|v| (v - 1.0).abs()).fold(0.0, f64::max)
            };
            dev(horizon * 9 / 10..horizon) / dev(horizon * 4 / 10..horizon / 2)
        };
        let (hot, cool) = (growth(unstable_at), growth(unstable_at / 2.0));
        println!(
            "{name}: ×{unstable_at} growth {hot:e}, ×{} {cool:e}",
            unstable_at / 2.0
        );
        assert!(hot > GROWN, "{name} ×{unstable_at}: growth {hot:e}");
        assert!(cool < 1.0, "{name} ×{}: growth {cool:e}", unstable_at / 2.0);
    }
}

/// The continuous cost is γ_exact; the discrete law's cost (ZOH, continuous plant, true
/// delay) exceeds it and approaches it monotonically as ts → 0.
#[test]
fn the_discrete_cost_approaches_gamma_exact_as_ts_shrinks() {
    for name in DESIGNS {
        let d = design(name);
        let k = exact(&d);
        let gamma = k.gamma;
        let ts0 = d.deploy.discrete.ts;
        let cont = exact_law::continuous_cost(&k, &d.problem, ts0);
        assert!(
            (cont.value - gamma).abs() <= CONTINUOUS_COST_REL * gamma,
            "{name}: continuous {cont:?} vs γ {gamma}"
        );
        let costs: Vec<f64> = [1.0, 2.0, 4.0]
            .iter()
            .map(|div| {
                let law = ExactLaw::new(
                    &k,
                    ts0 / div,
                    d.deploy.discrete.method,
                    None,
                    Quadrature::Centred,
                )
                .unwrap();
                exact_law::discrete_cost(&law, &d.problem, d.problem.plant.delay).value
            })
            .collect();
        assert!(
            costs[0] > costs[1] && costs[1] > costs[2] && costs[2] > gamma,
            "{name}: {costs:?} vs γ {gamma}"
        );
        assert!(
            costs[2] - gamma <= COST_TS4_REL * gamma,
            "{name}: {costs:?}"
        );
    }
}

/// Each FIR tap against Simpson's rule on the block's sampled impulse response (an
/// independent integration of `FiniteMemory::impulse`), and their sum against Π(0) from
/// the resolvent form.
#[test]
fn the_taps_integrate_the_impulse_response() {
    /// Simpson with 64 panels on a sample of 0.05 s of a response whose fastest mode is
    /// ~10 1/s: error ~ (0.05/64·10)⁴/180 ≈ 2e-10 of the tap; 1e-8 leaves room.
    const SIMPSON_REL: f64 = 1e-8;
    /// Σ taps against Π(0): rounding of ~60 exponentials, ~1e-14 measured.
    const SUM_REL: f64 = 1e-11;
    const PANELS: usize = 64;
    let d = design("fig5-k50");
    let k = exact(&d);
    let fm = &k.finite_memory;
    let ts = d.deploy.discrete.ts;
    let law = ExactLaw::new(&k, ts, d.deploy.discrete.method, None, Quadrature::Centred).unwrap();
    let scale = law.taps.iter().fold(0.0f64, |m, w| m.max(w.abs()));
    for (i, w) in law.taps.iter().enumerate() {
        let a = ((i as f64 - 0.5) * ts).max(0.0);
        let b = ((i as f64 + 0.5) * ts).min(fm.delay);
        let h = (b - a) / PANELS as f64;
        let simpson: f64 = (0..=PANELS)
            .map(|j| {
                let c = if j == 0 || j == PANELS {
                    1.0
                } else if j % 2 == 1 {
                    4.0
                } else {
                    2.0
                };
                c * fm.impulse(a + j as f64 * h)
            })
            .sum::<f64>()
            * h
            / 3.0;
        assert!(
            (w - simpson).abs() <= SIMPSON_REL * scale,
            "tap {i}: {w} vs {simpson}"
        );
    }
    let sum: f64 = law.taps.iter().sum();
    let pi0 = fm.eval(Complex64::new(0.0, 0.0)).re;
    assert!((sum - pi0).abs() <= SUM_REL * pi0.abs(), "{sum} vs {pi0}");
}

/// The reduction of M̃ and R_d: the response of the reduced part against the original on a
/// grid, within the reported bound plus evaluation rounding, and the DC gain kept.
#[test]
fn the_reduction_is_within_its_bound() {
    /// Beyond the Hankel bound (~1e-19 here: only non-minimal states go), the balancing of
    /// the order-12/14 companion realisations is accurate to ~ε·cond: measured up to 7e-7 of
    /// |G(0)| (M̃ of fig5-k50) on the structure as first formed, 1.1e-5 since the structure
    /// reuses the γ search's reduction (the same M̃ to 8e-12 in response, other non-minimal
    /// coefficients, a worse-conditioned companion form); 1e-4 bounds it with room.
    const EVAL_REL: f64 = 1e-4;
    for name in DESIGNS {
        let k = exact(&design(name));
        for (what, g) in [("M̃", &k.forward), ("R_d", &k.delayed_feedback)] {
            let r = balanced_residualisation(g, exact_law::REDUCTION_REL_TOL, "part").unwrap();
            assert!(r.kept < g.den.degree(), "{name} {what}: nothing removed");
            let top = g.eval_jw(0.0).norm();
            for i in 0..=400 {
                let w = 10f64.powf(-3.0 + 6.0 * i as f64 / 400.0);
                let err = (g.eval_jw(w) - r.model.eval_jw(w)).norm();
                assert!(
                    err <= r.error_bound + EVAL_REL * top,
                    "{name} {what} ω {w}: {err:e} > {:e} (|G(0)| {top:e})",
                    r.error_bound
                );
            }
        }
    }
}

/// A fractional T/ts: the Thiran all-pass has unit modulus and its DC group delay is d;
/// the law with it passes the Nyquist test and its cost stays near γ_exact.
#[test]
fn a_fractional_model_delay_is_carried_by_the_allpass() {
    /// The group delay by a central difference of the phase at θ = ±1e-4 rad/sample:
    /// O(θ²) = 1e-8 of a sample.
    const GROUP_DELAY_TOL: f64 = 1e-6;
    /// |A(e^(jθ))| = 1 to rounding.
    const ALLPASS_TOL: f64 = 1e-14;
    /// As [`COST_TS4_REL`] but at a ts 40 % above the design's: measured 6e-3.
    const COST_REL: f64 = 2e-2;
    for dd in [0.5, 0.8, 1.0, 1.3, 1.49] {
        let a = thiran(dd);
        let h = 1e-4;
        let gd = (a.freq(-h).arg() - a.freq(h).arg()) / (2.0 * h);
        assert!((gd - dd).abs() < GROUP_DELAY_TOL, "d = {dd}: {gd}");
        for th in [0.1, 1.0, 3.0] {
            assert!((a.freq(th).norm() - 1.0).abs() < ALLPASS_TOL);
        }
    }
    let d = design("fig5-k50");
    let k = exact(&d);
    let ts = 0.07; // T/ts = 42.857…
    let law = ExactLaw::new(&k, ts, d.deploy.discrete.method, None, Quadrature::Centred).unwrap();
    assert_eq!(law.delay_samples, 42);
    assert!((law.allpass_delay - (3.0 / 0.07 - 42.0)).abs() < 1e-12);
    let chk = exact_law::nyquist_with_delay(&law, &d, d.problem.plant.delay).unwrap();
    assert!(chk.stable(), "{chk:?}");
    let cost = exact_law::discrete_cost(&law, &d.problem, d.problem.plant.delay);
    assert!(
        (cost.value - k.gamma).abs() <= COST_REL * k.gamma,
        "{cost:?} vs {}",
        k.gamma
    );
}

/// Bad settings are refused with the violated condition named.
#[test]
fn bad_settings_are_typed_errors() {
    let d = design("fig5-k50");
    let k = exact(&d);
    let m = d.deploy.discrete.method;
    assert!(matches!(
        ExactLaw::new(&k, 0.0, m, None, Quadrature::Centred),
        Err(ExactLawError::SamplePeriod(_))
    ));
    // T/ts = 1.2: fewer than 1.5 samples with a fraction.
    let e = ExactLaw::new(&k, 2.5, m, None, Quadrature::Centred).unwrap_err();
    assert!(matches!(e, ExactLawError::DelayTooShort { .. }), "{e}");
    assert!(e.to_string().contains("at least 1 whole sample"), "{e}");
}

/// The time-domain stepper against the frequency-domain formula `M/D`: the z-transform of
/// its impulse response at |z| = 1.02 (outside every pole, the integrator included).
#[test]
fn the_stepper_is_the_transfer_function() {
    /// Truncating the z-transform after n samples leaves ρ^(−n)·(tail size): at ρ = 1.02 and
    /// n = 4000, 1.02^(−4000) ≈ 5e-35; rounding of the sums dominates (~1e-12).
    const ZT_REL: f64 = 1e-9;
    const RHO: f64 = 1.02;
    const N: usize = 4000;
    for name in DESIGNS {
        let d = design(name);
        let law = ExactLaw::of_design(&exact(&d), &d).unwrap();
        let mut e = vec![0.0; N];
        e[0] = 1.0;
        let u = law.simulate(&e);
        for theta in [0.0, 0.01, 0.3, 2.0] {
            let z = Complex64::from_polar(RHO, theta);
            let zt: Complex64 = u
                .iter()
                .rev()
                .fold(Complex64::new(0.0, 0.0), |acc, &v| acc / z + v);
            let want = law.controller_polar(RHO, theta);
            assert!(
                (zt - want).norm() <= ZT_REL * want.norm(),
                "{name} θ {theta}: {zt} vs {want}"
            );
        }
    }
}

/// The plant `z^(−lag)·P(z)` stepped by its difference equation.
struct PlantStepper {
    b: Vec<f64>,
    a: Vec<f64>,
    lag: usize,
    u: std::collections::VecDeque<f64>,
    y: std::collections::VecDeque<f64>,
}

impl PlantStepper {
    fn new(p: &discretise::Lagged) -> PlantStepper {
        let (b, a) = p.tf.difference_equation();
        let n = p.lag + b.len() + 1;
        PlantStepper {
            u: std::iter::repeat_n(0.0, n).collect(),
            y: std::iter::repeat_n(0.0, a.len()).collect(),
            b,
            a,
            lag: p.lag,
        }
    }
    /// y[t] from the inputs so far (u up to t − 1).
    fn output(&mut self) -> f64 {
        let mut y = 0.0;
        for (i, bi) in self.b.iter().enumerate() {
            y += bi * self.u[self.lag + i - 1];
        }
        for (i, ai) in self.a.iter().enumerate().skip(1) {
            y -= ai * self.y[i - 1];
        }
        self.y.push_front(y);
        self.y.pop_back();
        y
    }
    fn input(&mut self, u: f64) {
        self.u.push_front(u);
        self.u.pop_back();
    }
}

/// The deployed set of the exact law in every format, run by controller-core's façade in a
/// closed loop with the sampled plant (r: a step, then a step down), against the host's
/// independent stepper in a loop of its own (each law sees its own loop's error: the
/// integrator of a law is implicit, so a law fed another loop's steady error would ramp); the blob round-trips and a flipped bit is
/// refused; the generated source carries the tables.
#[test]
fn the_deployed_exact_law_runs_as_the_host_computes_it() {
    /// f64: controller-core's increment-form sections against hinf's textbook DF1 and
    /// another FIR order, on poles within 0.005 of z = 1: measured ≤ 9.3e-13 of max |u|.
    const F64_REL: f64 = 1e-11;
    /// f32 and Q31 are limited by coefficient sensitivity, not by signal rounding: M's and
    /// R's poles lie within 0.005 of z = 1, where one rounding of a1, a2 moves a section's
    /// DC gain 1/(1 + a1 + a2) by ~1e-4 relative in Q2.29 (~1e-5 in f32), and R enters
    /// `1/(1 + Π + z^(−N)·R)`, whose denominator nearly vanishes at low frequency (K's
    /// integrator), amplifying that by ~7 at 0.1 rad/s. Measured: f32 ≤ 4.2e-4, Q31 ≤ 4.5e-3
    /// of max |u| (the integer taps keep the integrator exact, see `exact_law`); 3.0e-4 and
    /// 2.1e-3 before the saturated-output form, which puts M's signal rounding (M's poles are
    /// the ones near z = 1) inside the integrator loop.
    const F32_REL: f64 = 1e-3;
    /// See [`F32_REL`].
    const Q31_REL: f64 = 5e-3;
    /// The Q31 law's modulus margin against the exact law's: the margin sits near the
    /// crossover, where the coefficient sensitivity above is ~1e-3 relative.
    const Q31_MARGIN_TOL: f64 = 1e-2;
    for name in DESIGNS {
        let d = design(name);
        let k = exact(&d);
        let g = exact_law::generate(&d, &k).unwrap();
        assert_eq!(g.set.version, controller_core::coefficients::FORMAT_VERSION);
        // The law the Q31 integers realise passes the Nyquist test with the true delay, and
        // its margin is that of the exact law to the quantisation's size.
        assert!(g.check_q31.stable(), "{name}: {:?}", g.check_q31);
        assert_eq!(g.check_q31.controller_unstable, 0);
        println!(
            "{name}: modulus margin {} exact, {} Q31",
            g.check.modulus_margin, g.check_q31.modulus_margin
        );
        assert!(
            (g.check_q31.modulus_margin - g.check.modulus_margin).abs() < Q31_MARGIN_TOL,
            "{name}: {:?} vs {:?}",
            g.check_q31,
            g.check
        );
        assert_eq!(
            controller_core::CoefficientSet::from_blob(&g.blob),
            Ok(g.set.clone())
        );
        let mut bad = g.blob.clone();
        bad[40] ^= 1;
        assert!(controller_core::CoefficientSet::from_blob(&bad).is_err());
        assert!(
            g.rust_source
                .contains("exact: Some(::controller_core::coefficients::ExactModel")
        );
        assert!(
            g.rust_source
                .contains(&format!("pub const BLOB: [u8; {}]", g.blob.len()))
        );
        let plant = sampled_plant(&d, d.deploy.discrete.ts);
        let steps = (200.0 / d.deploy.discrete.ts) as usize;
        for (format, rel) in [
            (controller_core::NumberFormat::F64, F64_REL),
            (controller_core::NumberFormat::F32, F32_REL),
            (controller_core::NumberFormat::Q31, Q31_REL),
        ] {
            let mut set = g.set.clone();
            set.format = format;
            let mut law = controller_core::runtime::from_set(set, Default::default()).unwrap();
            let mut host = HostStepper::new(&g.law);
            let (mut p, mut ph) = (PlantStepper::new(&plant), PlantStepper::new(&plant));
            let (mut worst, mut peak) = (0.0f64, 0.0f64);
            for t in 0..steps {
                let r = if t < steps / 2 { 1.0 } else { 0.5 };
                let (y, yh) = (p.output(), ph.output());
                let u = law.step(r, y);
                let uh = host.step(r - yh);
                worst = worst.max((u - uh).abs());
                peak = peak.max(uh.abs());
                p.input(u);
                ph.input(uh);
            }
            println!(
                "{name} {format}: max |u − u_host| = {:.2e} of max |u| {peak:.3}",
                worst / peak
            );
            assert!(worst <= rel * peak, "{name} {format}: {worst:e} of {peak}");
            assert_eq!(law.status().rejected, 0);
        }
    }
}

/// The deployed response of an exact set (its f64 sections, `hinf response --discrete`)
/// is the discrete law's K(e^(jω·ts)).
#[test]
fn the_deployed_response_of_an_exact_set_is_the_law() {
    /// The sections are the law's factors regrouped and rescaled: rounding only.
    const RESPONSE_REL: f64 = 1e-9;
    for name in DESIGNS {
        let d = design(name);
        let g = exact_law::generate(&d, &exact(&d)).unwrap();
        let deployed = hinf::deploy::response::DeployedLaw::of(&g.set);
        for w in [1e-3, 0.1, 1.0, 10.0, 60.0] {
            let (got, want) = (deployed.controller_at(w), g.law.controller_at(w));
            assert!(
                (got - want).norm() <= RESPONSE_REL * want.norm(),
                "{name} ω {w}: {got} vs {want}"
            );
        }
    }
}
