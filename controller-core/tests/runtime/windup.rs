//! Anti-windup: a long saturation, then release.

use crate::common;

use common::*;
use controller_core::controller::{Options, SmithPredictor, SmithState};
use controller_core::kernel::{F64, Kernel, Q31};

struct Run {
    u: Vec<f64>,
    y: Vec<f64>,
}

fn run<K: Kernel>(
    set: &controller_core::CoefficientSet,
    opts: Options,
    r: impl Fn(usize) -> f64,
    load: impl Fn(usize) -> f64,
    n: usize,
    to: fn(f64) -> K::Phys,
    from: fn(K::Phys) -> f64,
) -> Run {
    let c = SmithPredictor::<K, 2, 1>::new(set, opts).unwrap();
    let mut s = SmithState::<K, 2, 1, 0, 60>::new(&c).unwrap();
    let mut plant = Plant::new(DELAY as usize, 0.0, TS);
    let mut out = Run {
        u: vec![],
        y: vec![],
    };
    for k in 0..n {
        let y = plant.output();
        let u = from(c.step(&mut s, to(r(k)), to(y)));
        plant.apply(u + load(k));
        out.u.push(u);
        out.y.push(y);
    }
    out
}

/// An aggressive variant of the fixture law (gain 2.5 instead of 0.157; the Smith loop is then
/// the delay-free loop s³ + 3.15 s² + 2.46 s + 2·gain, stable below gain 3.87), so that a unit
/// step drives u far beyond the actuator's 1.02 (the steady state needs u = 1).
const AGGRESSIVE_GAIN: f64 = 2.5;
const U_MAX: f64 = 1.02;
const STEPS: usize = 3000;
/// Several seconds: at least 3 s of saturation even with anti-windup.
const MIN_SATURATED_STEPS: usize = (3.0 / TS) as usize;
/// The stated bound: with anti-windup the overshoot stays below half the actuator headroom
/// u_max − r (y ≤ u_max always, the plant's DC gain being 1).
const OVERSHOOT_BOUND: f64 = 0.5 * (U_MAX - 1.0);

fn windup_case<K: Kernel>(to: fn(f64) -> K::Phys, from: fn(K::Phys) -> f64) {
    let mut set = with_q31(float_set(
        AGGRESSIVE_GAIN,
        3.15,
        2.46,
        Some(smith_model(DELAY)),
        controller_core::NumberFormat::F64,
    ));
    set.u_max = U_MAX;
    set.u_min = -U_MAX;
    let metrics = |anti_windup: bool| {
        let o = Options {
            anti_windup,
            ..Options::default()
        };
        let r = run::<K>(&set, o, |_| 1.0, |_| 0.0, STEPS, to, from);
        let saturated = r.u.iter().filter(|u| u.abs() >= U_MAX - 1e-6).count();
        let overshoot = r.y.iter().cloned().fold(f64::MIN, f64::max) - 1.0;
        let iae: f64 = r.y.iter().map(|y| (y - 1.0).abs() * TS).sum();
        (saturated, overshoot, iae, r.y[STEPS - 1])
    };
    let (sat_aw, over_aw, iae_aw, end_aw) = metrics(true);
    let (sat_no, over_no, iae_no, _) = metrics(false);
    eprintln!("anti-windup: saturated {sat_aw} steps, overshoot {over_aw:.4}, IAE {iae_aw:.3}");
    eprintln!("none:        saturated {sat_no} steps, overshoot {over_no:.4}, IAE {iae_no:.3}");
    assert!(
        sat_aw >= MIN_SATURATED_STEPS,
        "saturated only {sat_aw} steps"
    );
    assert!(
        over_aw < OVERSHOOT_BOUND,
        "overshoot {over_aw} with anti-windup"
    );
    assert!((end_aw - 1.0).abs() < 1e-3, "settles: {end_aw}");
    // Without anti-windup: overshoot at the actuator's limit, saturation five times longer,
    // and a larger integrated error.
    assert!(
        over_no > 2.0 * over_aw,
        "windup overshoot {over_no} vs {over_aw}"
    );
    assert!(
        sat_no > 5 * sat_aw,
        "windup saturation {sat_no} vs {sat_aw}"
    );
    assert!(iae_no > 1.1 * iae_aw, "IAE {iae_no} vs {iae_aw}");
}

#[test]
fn anti_windup_bounds_the_overshoot_f64() {
    windup_case::<F64>(|x| x, |x| x);
}

#[test]
fn anti_windup_bounds_the_overshoot_q31() {
    windup_case::<Q31>(|x| x as f32, f64::from);
}
