//! The continuous step response of the exact loop
//! (`hinf::analysis::exact_step`, docs/exact-dead-time.md §11): against
//! an independent inversion of the loop's frequency response, its order of
//! convergence, integral action, and the same stepper on rational
//! controllers against the RK4 simulation.

use std::sync::OnceLock;

use hinf::analysis::exact_loop::loop_at;
use hinf::analysis::exact_step::{
    DistributedLoop, MIN_STEPS_PER_WINDOW, exact_step, simulate_distributed,
};
use hinf::analysis::simulate::{LoopSpec, SimOptions, SimResult, simulate_loop};
use hinf::design::Scenario;
use hinf::synthesis::designed::{ExactSynthesis, exact_synthesis};
use hinf::synthesis::synthesize;

use crate::common::load;

/// The exact designs: designs/fig5-exact.toml, design (ii)'s weights
/// (fig6-k10) with scenario exact, and fig5-exact behind a transport delay
/// of [`TRANSPORT_DELAY`] (the loop's delay off the internal grid: the
/// plant's step is split at the kink of its delayed input).
fn designs() -> &'static [(&'static str, ExactSynthesis)] {
    static SYN: OnceLock<Vec<(&'static str, ExactSynthesis)>> = OnceLock::new();
    SYN.get_or_init(|| {
        let fig5 = load("fig5-exact").problem;
        let mut fig6 = load("fig6-k10").problem;
        fig6.scenario = Scenario::Exact { delay_bound: 0.15 };
        let mut linked = fig5.clone();
        linked.plant.transport_delay = TRANSPORT_DELAY;
        [
            ("fig5-exact", fig5),
            ("fig6-k10 as exact", fig6),
            ("fig5-exact with a transport delay", linked),
        ]
        .into_iter()
        .map(|(n, p)| (n, exact_synthesis(&p).expect("exact design")))
        .collect()
    })
}

/// A transport delay, s: 0.37 of the default internal step h = 1 ms past
/// a whole number of steps, far inside the loop's 11.47 s delay margin.
const TRANSPORT_DELAY: f64 = 0.01237;

/// The independent step response: for the stable loop,
/// `y(t) = (2/π)∫₀^∞ Re T(jω)·sin(ωt)/ω dω` with T(jω) from
/// [`loop_at`] (the controller evaluated from its structure, Π by eq. (24),
/// the plant with e^(−jωT)); composite Simpson on [0, FOURIER_OMEGA_MAX].
fn fourier_step(syn: &ExactSynthesis, times: &[f64]) -> Vec<f64> {
    let n = 2 * (FOURIER_OMEGA_MAX / FOURIER_DOMEGA / 2.0).ceil() as usize;
    let dw = FOURIER_OMEGA_MAX / n as f64;
    // Re T(0) = 1: the integrator.
    let re_t: Vec<f64> = (0..=n)
        .map(|i| {
            if i == 0 {
                1.0
            } else {
                loop_at(syn, i as f64 * dw).t.re
            }
        })
        .collect();
    times
        .iter()
        .map(|&t| {
            let sum: f64 = re_t
                .iter()
                .enumerate()
                .map(|(i, rt)| {
                    let w = i as f64 * dw;
                    let f = if i == 0 {
                        rt * t
                    } else {
                        rt * (w * t).sin() / w
                    };
                    let c = if i == 0 || i == n {
                        1.0
                    } else if i % 2 == 1 {
                        4.0
                    } else {
                        2.0
                    };
                    c * f
                })
                .sum();
            sum * dw / 3.0 * 2.0 / std::f64::consts::PI
        })
        .collect()
}

/// The inversion's upper frequency, rad/s: |T(jω)| falls as ω⁻³ beyond the
/// loop's bandwidth (~0.1 rad/s); measured, 30, 60 and 240 rad/s give the
/// same y(10 s), y(20 s) to 1.5e-8.
const FOURIER_OMEGA_MAX: f64 = 60.0;

/// The inversion's frequency step, rad/s: sin(ωt) for t ≤ 40 s turns by
/// 0.08 rad a step; halving it changed y by 1e-12 (measured).
const FOURIER_DOMEGA: f64 = 2e-3;

/// Where the step responses are compared, s: the rise, the approach and
/// the tail (the loop settles by ~25 s).
fn probe_times() -> Vec<f64> {
    (0..=20).map(|i| 2.0 * i as f64).collect()
}

/// Agreement of the simulation with the inversion at the default step
/// h = T/3000 = 1 ms: measured 4.1e-9 (fig5-exact) and 3.0e-8 (fig6-k10),
/// the inversion itself good to ~1.5e-8 (above); ten times the larger. The
/// transport-delay case (the kinked plant step) is held to the same bounds.
const FOURIER_TOL_FINE: f64 = 3e-7;

/// The same at the coarsest step the stepper picks, h = T/200 = 15 ms,
/// read on the 1 ms output grid: the O(h²) of the scheme and of the linear
/// interpolation between its samples (h²/8·|y''| ≈ 1.4e-6); measured
/// 1.8e-6 and 4.7e-6, about twice the larger.
const FOURIER_TOL_COARSE: f64 = 1e-5;

fn opts(t_end: f64, dt: f64) -> SimOptions {
    SimOptions {
        t_end,
        dt,
        reference: 1.0,
        load_step: 0.0,
        load_time: t_end,
    }
}

fn at(run: &SimResult, t: f64) -> f64 {
    let dt = run.t[1] - run.t[0];
    run.y[(t / dt).round() as usize]
}

fn max_error(run: &SimResult, times: &[f64], reference: &[f64]) -> f64 {
    times
        .iter()
        .zip(reference)
        .map(|(&t, r)| (at(run, t) - r).abs())
        .fold(0.0, f64::max)
}

#[test]
fn the_step_response_agrees_with_the_inversion_of_the_frequency_response() {
    let times = probe_times();
    for (name, syn) in designs() {
        let reference = fourier_step(syn, &times);
        let spec = DistributedLoop::of_exact(syn).unwrap();
        let o = opts(40.0, 1e-3);
        let t = syn.controller.delay;
        for (h, tol) in [
            (spec.internal_step(o.dt), FOURIER_TOL_FINE),
            (t / MIN_STEPS_PER_WINDOW as f64, FOURIER_TOL_COARSE),
        ] {
            let run = simulate_distributed(&spec, &o, h).unwrap();
            let err = max_error(&run, &times, &reference);
            assert!(err <= tol, "{name}, h = {h}: {err:e}");
        }
        // Not a trivially small response: it rises to the reference.
        assert!(reference.iter().any(|y| *y > 0.9), "{name}: {reference:?}");
    }
}

#[test]
fn the_error_falls_as_the_square_of_the_internal_step() {
    // Coarse steps, where the scheme's own error is far above the
    // inversion's: doubling n must cut it by about 4 (3 allows for the
    // inversion's error and the next order's term).
    const SECOND_ORDER_MIN_RATIO: f64 = 3.0;
    let times = probe_times();
    let (name, syn) = &designs()[0];
    let reference = fourier_step(syn, &times);
    let spec = DistributedLoop::of_exact(syn).unwrap();
    let o = opts(40.0, 0.05);
    let t = syn.controller.delay;
    let errs: Vec<f64> = [25.0, 50.0, 100.0]
        .iter()
        .map(|n| {
            let run = simulate_distributed(&spec, &o, t / n).unwrap();
            max_error(&run, &times, &reference)
        })
        .collect();

    for w in errs.windows(2) {
        assert!(
            w[0] / w[1] >= SECOND_ORDER_MIN_RATIO,
            "{name}: errors {errs:?}"
        );
    }
}

/// What integral action leaves after 60 s (the slowest closed-loop mode's
/// tail, measured 1.5e-5 for fig5-exact): below 0.1 % of the step.
const OFFSET_TOL: f64 = 1e-3;

#[test]
fn integral_action_brings_y_to_the_reference_and_rejects_a_load_step() {
    for (name, syn) in designs() {
        let mut sim = load("fig5-exact").sim;
        sim.reference = 2.0;
        let run = exact_step(syn, &sim).unwrap();
        let m = &run.metrics;
        assert!(m.settled && !m.diverged, "{name}: {m:?}");
        let y_end = *run.y.last().unwrap();
        assert!(
            (y_end - 2.0).abs() <= 2.0 * OFFSET_TOL,
            "{name}: y = {y_end}"
        );
        // With a load step of 0.5 at the plant input at 60 s, y comes back.
        sim.t_end = 150.0;
        sim.load_step = 0.5;
        sim.load_time = 60.0;
        let run = exact_step(syn, &sim).unwrap();
        let y_end = *run.y.last().unwrap();
        let dip = run
            .y
            .iter()
            .zip(&run.t)
            .filter(|(_, t)| **t > 60.0)
            .map(|(y, _)| (y - 2.0).abs())
            .fold(0.0, f64::max);
        assert!(dip > 0.05, "{name}: the load moved y by only {dip}");
        assert!(
            (y_end - 2.0).abs() <= 2.0 * OFFSET_TOL,
            "{name}: y = {y_end}"
        );
        // The control settles at the value that cancels the load: u = r/G0(0) − load.
        let g0 = syn.g0.eval_jw(0.0).re;
        let u_end = *run.u.last().unwrap();
        assert!(
            (u_end - (2.0 / g0 - 0.5)).abs() <= OFFSET_TOL,
            "{name}: u = {u_end}"
        );
    }
}

/// The stepper and the RK4 simulation on the same rational loop: both are
/// consistent (RK4's delayed samples are linearly interpolated, O(dt²); the
/// stepper's signals are linear between samples, O(h²)); measured at
/// dt = h = 1 ms, with a load step: |Δy| ≤ 8.1e-9, |Δu| ≤ 1.6e-8
/// (fig6-k10; fig5-k50 and fig5-k100 below 2e-9); about six times that.
const RK4_AGREEMENT_TOL: f64 = 1e-7;

#[test]
fn on_a_rational_controller_the_stepper_agrees_with_the_rk4_simulation() {
    for name in ["fig5-k50", "fig6-k10", "fig5-k100"] {
        let d = load(name);
        let syn = synthesize(&d.problem).unwrap();
        let spec = LoopSpec::from_synthesis(&syn);
        let mut o = SimOptions::from(&d.sim);
        o.load_step = 0.3;
        o.load_time = 40.0;
        let rk4 = simulate_loop(&spec, &o).unwrap();
        let dl = DistributedLoop::rational(spec.plant.clone(), spec.delay, spec.controller.clone());
        let run = simulate_distributed(&dl, &o, dl.internal_step(o.dt)).unwrap();
        assert_eq!(run.t.len(), rk4.t.len(), "{name}");
        let scale = rk4.u.iter().map(|u| u.abs()).fold(1.0, f64::max);
        for i in 0..run.t.len() {
            assert!(
                (run.y[i] - rk4.y[i]).abs() <= RK4_AGREEMENT_TOL,
                "{name}, t = {}: y {} vs {}",
                run.t[i],
                run.y[i],
                rk4.y[i]
            );
            assert!(
                (run.u[i] - rk4.u[i]).abs() <= RK4_AGREEMENT_TOL * scale,
                "{name}, t = {}: u {} vs {}",
                run.t[i],
                run.u[i],
                rk4.u[i]
            );
        }
        assert_eq!(run.metrics.settled, rk4.metrics.settled, "{name}");
    }
}

#[test]
fn a_delay_shorter_than_the_internal_step_is_refused_by_name() {
    let d = load("fig5-k50");
    let syn = synthesize(&d.problem).unwrap();
    let spec = LoopSpec::from_synthesis(&syn);
    let dl = DistributedLoop::rational(spec.plant, 0.0, spec.controller);
    let e = simulate_distributed(&dl, &opts(10.0, 1e-3), 1e-3).unwrap_err();
    assert!(e.is_invalid_input());
    assert!(e.to_string().contains("plant delay"), "{e}");
}
