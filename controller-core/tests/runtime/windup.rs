//! Anti-windup: a long saturation, then release, on every path of the step.
//!
//! The Smith predictor with an integer delay and the default options runs the specialised
//! (fast) step; everything else runs the general step, whose clamp and tracking-lag update
//! are a separate piece of code (`Law::finish`). So the same scenario is run on each: the fast
//! Smith step, the plain [`Controller`], the fractional-delay Smith predictor (its delayed
//! model in use) and non-zero tracking poles, in F64 and Q31. Each case compares anti-windup
//! on against off: feeding the unclamped output to the tracking loop in the general step would
//! make "on" behave like "off", and these tests fail.

use crate::common;

use common::*;
use controller_core::CoefficientSet;
use controller_core::coefficients::{Cascade, SmithModel};
use controller_core::controller::{
    Controller, ControllerState, Options, SmithPredictor, SmithState,
};
use controller_core::kernel::{F64, Kernel, Q31};

struct Run {
    u: Vec<f64>,
    y: Vec<f64>,
}

/// The laws under test: which runtime type runs the set, against which plant.
#[derive(Clone, Copy, Debug)]
enum Law {
    /// [`SmithPredictor`] with the fixture's integer delay of [`DELAY`] samples.
    SmithInteger,
    /// [`SmithPredictor`] with a model delay of (DELAY + θ) samples: the delayed model is used.
    SmithFractional(f64),
    /// The plain [`Controller`] against the delay-free plant.
    Plain,
}

/// Delay-line capacity of the Smith states (≥ DELAY + 1, what the fractional model needs).
const LINE: usize = 64;

fn run<K: Kernel>(
    law: Law,
    set: &CoefficientSet,
    opts: Options,
    n: usize,
    to: fn(f64) -> K::Phys,
    from: fn(K::Phys) -> f64,
) -> Run {
    let mut out = Run {
        u: vec![],
        y: vec![],
    };
    // One step of the law: (r, y) → u.
    let mut drive = |step: &mut dyn FnMut(f64, f64) -> f64, plant: &mut Plant| {
        for _ in 0..n {
            let y = plant.output();
            let u = step(1.0, y);
            plant.apply(u);
            out.u.push(u);
            out.y.push(y);
        }
    };
    match law {
        Law::SmithInteger => {
            let c = SmithPredictor::<K, 2, 1>::new(set, opts).unwrap();
            let mut s = SmithState::<K, 2, 1, 0, LINE>::new(&c).unwrap();
            let mut plant = Plant::new(DELAY as usize, 0.0, TS);
            drive(&mut |r, y| from(c.step(&mut s, to(r), to(y))), &mut plant);
        }
        Law::SmithFractional(theta) => {
            let c = SmithPredictor::<K, 2, 1, 2>::new(set, opts).unwrap();
            let mut s = SmithState::<K, 2, 1, 2, LINE>::new(&c).unwrap();
            let mut plant = Plant::new(DELAY as usize, theta, TS);
            drive(&mut |r, y| from(c.step(&mut s, to(r), to(y))), &mut plant);
        }
        Law::Plain => {
            let c = Controller::<K, 2>::new(set, opts).unwrap();
            let mut s = ControllerState::new(&c);
            let mut plant = Plant::new(0, 0.0, TS);
            drive(&mut |r, y| from(c.step(&mut s, to(r), to(y))), &mut plant);
        }
    }
    out
}

/// An aggressive variant of the fixture law (gain 2.5 instead of 0.157; the Smith loop is then
/// the delay-free loop s³ + 3.15 s² + 2.46 s + 2·gain, stable below gain 3.87), so that a unit
/// step drives u far beyond the actuator's 1.02 (the steady state needs u = 1). The plain
/// controller runs against the delay-free plant, which is the same loop.
const AGGRESSIVE_GAIN: f64 = 2.5;
const U_MAX: f64 = 1.02;
const STEPS: usize = 3000;
/// Several seconds: at least 3 s of saturation even with anti-windup.
const MIN_SATURATED_STEPS: usize = (3.0 / TS) as usize;
/// The stated bound: with anti-windup the overshoot stays below half the actuator headroom
/// u_max − r (y ≤ u_max always, the plant's DC gain being 1).
const OVERSHOOT_BOUND: f64 = 0.5 * (U_MAX - 1.0);

/// The aggressive set for `law`, in F64 with Q31 tables.
fn aggressive_set(law: Law) -> CoefficientSet {
    let smith = match law {
        Law::SmithInteger => Some(smith_model(DELAY)),
        Law::SmithFractional(theta) => Some(SmithModel {
            model: Cascade::from_array(1.0, [zoh_model(TS)]),
            delay_samples: DELAY,
            delayed_model: Some(fractional_model(theta, TS)),
        }),
        Law::Plain => None,
    };
    let mut set = with_q31(float_set(
        AGGRESSIVE_GAIN,
        3.15,
        2.46,
        smith,
        controller_core::NumberFormat::F64,
    ));
    set.u_max = U_MAX;
    set.u_min = -U_MAX;
    set
}

fn windup_case<K: Kernel>(
    law: Law,
    tracking_pole: f64,
    to: fn(f64) -> K::Phys,
    from: fn(K::Phys) -> f64,
) {
    let set = aggressive_set(law);
    let metrics = |anti_windup: bool| {
        let o = Options {
            anti_windup,
            tracking_pole,
        };
        let r = run::<K>(law, &set, o, STEPS, to, from);
        let saturated = r.u.iter().filter(|u| u.abs() >= U_MAX - 1e-6).count();
        let overshoot = r.y.iter().cloned().fold(f64::MIN, f64::max) - 1.0;
        let iae: f64 = r.y.iter().map(|y| (y - 1.0).abs() * TS).sum();
        (saturated, overshoot, iae, r.y[STEPS - 1])
    };
    let (sat_aw, over_aw, iae_aw, end_aw) = metrics(true);
    let (sat_no, over_no, iae_no, _) = metrics(false);
    let case = format!("{law:?}, ρ = {tracking_pole}");
    eprintln!(
        "{case}: anti-windup: saturated {sat_aw} steps, overshoot {over_aw:.4}, IAE {iae_aw:.3}"
    );
    eprintln!(
        "{case}: none:        saturated {sat_no} steps, overshoot {over_no:.4}, IAE {iae_no:.3}"
    );
    assert!(
        sat_aw >= MIN_SATURATED_STEPS,
        "{case}: saturated only {sat_aw} steps"
    );
    assert!(
        over_aw < OVERSHOOT_BOUND,
        "{case}: overshoot {over_aw} with anti-windup"
    );
    assert!((end_aw - 1.0).abs() < 1e-3, "{case}: settles: {end_aw}");
    // Without anti-windup: overshoot at the actuator's limit, saturation five times longer,
    // and a larger integrated error.
    assert!(
        over_no > 2.0 * over_aw,
        "{case}: windup overshoot {over_no} vs {over_aw}"
    );
    assert!(
        sat_no > 5 * sat_aw,
        "{case}: windup saturation {sat_no} vs {sat_aw}"
    );
    assert!(iae_no > 1.1 * iae_aw, "{case}: IAE {iae_no} vs {iae_aw}");
}

fn f64_case(law: Law, tracking_pole: f64) {
    windup_case::<F64>(law, tracking_pole, |x| x, |x| x);
}

fn q31_case(law: Law, tracking_pole: f64) {
    windup_case::<Q31>(law, tracking_pole, |x| x as f32, f64::from);
}

/// The fractional part of the model delay of the fractional-delay cases, samples.
const THETA: f64 = 0.4;

/// Non-zero tracking poles: ρ = 0.5 and 0.9 (the module docs of `controller` compare them).
const TRACKING_POLES: [f64; 2] = [0.5, 0.9];

// The specialised step (integer delay, ρ = 0, anti-windup on).

#[test]
fn anti_windup_bounds_the_overshoot_f64() {
    f64_case(Law::SmithInteger, 0.0);
}

#[test]
fn anti_windup_bounds_the_overshoot_q31() {
    q31_case(Law::SmithInteger, 0.0);
}

// The general step.

#[test]
fn plain_controller_anti_windup_f64() {
    f64_case(Law::Plain, 0.0);
}

#[test]
fn plain_controller_anti_windup_q31() {
    q31_case(Law::Plain, 0.0);
}

#[test]
fn fractional_delay_smith_anti_windup_f64() {
    f64_case(Law::SmithFractional(THETA), 0.0);
}

#[test]
fn fractional_delay_smith_anti_windup_q31() {
    q31_case(Law::SmithFractional(THETA), 0.0);
}

#[test]
fn tracking_pole_anti_windup_f64() {
    for rho in TRACKING_POLES {
        f64_case(Law::SmithInteger, rho);
        f64_case(Law::Plain, rho);
    }
}

#[test]
fn tracking_pole_anti_windup_q31() {
    for rho in TRACKING_POLES {
        q31_case(Law::SmithInteger, rho);
        q31_case(Law::Plain, rho);
    }
}
