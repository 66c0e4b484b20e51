//! The generated kiln controller on the host, against the kiln itself
//! (`1.5/(10s+1)·e^(−4s)`, sampled exactly here and not by `hinf`): the loop
//! settles on the reference and rejects a load, also with a delay error the
//! design tolerates, and the const tables equal their blob.

use controller_core::CoefficientSet;
use embedded_app::designs::{self, kiln};

/// Sample period, s (the design's `[discrete] ts`).
const TS: f64 = 0.1;
/// The kiln's gain and time constant, s.
const GAIN: f64 = 1.5;
const TAU: f64 = 10.0;
/// Samples simulated: 200 s.
const STEPS: usize = 2000;
/// When the load step enters at the plant input (sample), and its size in u units.
const LOAD_AT: usize = 1000;
const LOAD: f64 = 0.5;
/// Settled means within 2 % of the unit step (the usual settling band).
const SETTLED: f64 = 0.02;

/// y[k] of the loop with the plant delay `delay_samples`, reference 1 from k = 0.
fn closed_loop(delay_samples: usize) -> (Vec<f64>, Vec<f32>) {
    let (c, mut s) = embedded_app::kiln().expect("the generated set builds a predictor");
    // ZOH-exact first-order lag: x[k+1] = a·x[k] + GAIN·(1 − a)·v[k].
    let a = (-TS / TAU).exp();
    let mut x = 0.0;
    let mut pipe = vec![0.0f64; delay_samples];
    let (mut y, mut u) = (Vec::new(), Vec::new());
    for k in 0..STEPS {
        y.push(x);
        let uk = embedded_app::step(&c, &mut s, 1.0, x as f32);
        u.push(uk);
        let load = if k >= LOAD_AT { LOAD } else { 0.0 };
        pipe.push(f64::from(uk) + load);
        let v = pipe.remove(0);
        x = a * x + GAIN * (1.0 - a) * v;
    }
    (y, u)
}

fn assert_settles(delay_samples: usize) {
    let (y, u) = closed_loop(delay_samples);
    let limits = (kiln::SET.u_min as f32, kiln::SET.u_max as f32);
    assert!(
        u.iter()
            .all(|u| u.is_finite() && *u >= limits.0 && *u <= limits.1),
        "u leaves the actuator range"
    );
    // Before the load, and again at the end after rejecting it.
    for k in [LOAD_AT - 1, STEPS - 1] {
        assert!(
            (y[k] - 1.0).abs() < SETTLED,
            "delay {delay_samples}: y[{k}] = {}",
            y[k]
        );
    }
    // The load moved y (so the rejection was real work).
    let dip = y[LOAD_AT..]
        .iter()
        .fold(0.0f64, |m, y| m.max((y - 1.0).abs()));
    assert!(
        dip > SETTLED,
        "delay {delay_samples}: the load did not show ({dip})"
    );
}

#[test]
fn the_loop_settles_and_rejects_a_load_at_the_model_delay() {
    assert_settles(40);
}

#[test]
fn the_loop_tolerates_a_delay_error_within_the_design_bound() {
    // The design's delay_bound is 1 s; the real delay 3.5 s and 4.5 s.
    assert_settles(35);
    assert_settles(45);
}

// 4 s at 0.1 s needs 40 delay-line entries: checked when the test compiles.
const _: () = assert!(kiln::DELAY_LINE >= 40);

#[test]
fn the_const_tables_equal_their_blob() {
    assert_eq!(designs::NAMES, ["kiln"]);
    let decoded = CoefficientSet::from_blob(&kiln::BLOB).expect("the blob decodes");
    assert_eq!(decoded, kiln::SET);
    assert_eq!(designs::SETS[0], kiln::SET);
}
