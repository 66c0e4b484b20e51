//! Bumpless coefficient change from a validated blob, in a running loop.

use crate::common;

use common::*;
use controller_core::blob::MAX_BLOB_LEN;
use controller_core::coefficients::*;
use controller_core::controller::{Options, SmithPredictor, SmithState};
use controller_core::kernel::{F64, Kernel, Q31};

/// Set A: the fixture law. Set B: a different law (gain ×2, other denominator), both valid.
fn sets() -> (CoefficientSet, CoefficientSet) {
    let a = with_q31(smith_set());
    let b = with_q31(float_set(
        2.0 * GAIN,
        2.8,
        2.0,
        Some(smith_model(DELAY)),
        NumberFormat::F64,
    ));
    (a, b)
}

/// Sample at which the swap happens: mid-transient, 4 s after the reference step.
const SWAP_AT: usize = 80;
const STEPS: usize = 400;

/// Rounding slack on the stated bound, in units of u (f64 and Q31 with LSB 16/2³¹ ≈ 7.5e-9;
/// a few LSB of the Q31 error feedback).
const JUMP_SLACK: f64 = 1e-7;

/// Runs the loop; at `SWAP_AT` installs B (bumpless or by replacing the configuration only).
/// Returns (u with the swap, u the old law would have given at SWAP_AT, e at SWAP_AT, D_A, D_B).
fn run<K: Kernel>(
    bumpless: bool,
    to: fn(f64) -> K::Phys,
    from: fn(K::Phys) -> f64,
    sig: fn(K::Signal) -> f64,
) -> (Vec<f64>, f64, f64, f64, f64) {
    let (a, b) = sets();
    // B arrives as a blob and is decoded and validated before use.
    let mut buf = [0u8; MAX_BLOB_LEN];
    let blob = b.to_blob(&mut buf).unwrap();
    let b = CoefficientSet::from_blob_with_capacity(blob, 64).unwrap();
    let mut c = SmithPredictor::<K, 2, 1>::new(&a, Options::default()).unwrap();
    let cb = SmithPredictor::<K, 2, 1>::new(&b, Options::default()).unwrap();
    let (da, db) = (c.feedthrough(), cb.feedthrough());
    let mut s = SmithState::<K, 2, 1, 0, 64>::new(&c).unwrap();
    let mut plant = Plant::new(DELAY as usize, 0.0, TS);
    let mut us = Vec::new();
    let (mut u_old, mut e_swap) = (0.0, 0.0);
    for k in 0..STEPS {
        let r = 1.0;
        let y = plant.output();
        if k == SWAP_AT {
            // What the old law would give now, on a copy of the state.
            let mut probe = s;
            u_old = from(c.step(&mut probe, to(r), to(y)));
            // With the matched plant y = ŷ_delayed, so the Smith error is r − ŷ.
            e_swap = r - sig(s.prediction());
            let u = if bumpless {
                from(c.step_swap(&mut s, &cb, to(r), to(y)).unwrap())
            } else {
                c = cb;
                from(c.step(&mut s, to(r), to(y)))
            };
            plant.apply(u);
            us.push(u);
            continue;
        }
        let u = from(c.step(&mut s, to(r), to(y)));
        plant.apply(u);
        us.push(u);
    }
    (us, u_old, e_swap, da, db)
}

/// Largest sample-to-sample change of u over the window after the swap.
fn max_increment(u: &[f64]) -> f64 {
    u.windows(2)
        .map(|w| (w[1] - w[0]).abs())
        .fold(0.0, f64::max)
}

/// Law B has twice A's gain, so after the swap u may legitimately move up to twice as fast.
const GAIN_RATIO: f64 = 2.0;

/// The stated bounds: the swap step's u equals the old law's within `JUMP_SLACK`; the change
/// of u into the swap step is no larger than the old law's changes in the second before; over
/// the next second u moves at most `GAIN_RATIO` times as fast as before: no bump.
fn check<K: Kernel>(to: fn(f64) -> K::Phys, from: fn(K::Phys) -> f64, sig: fn(K::Signal) -> f64) {
    let (smooth, u_old, e, da, db) = run::<K>(true, to, from, sig);
    let (naive, _, _, _, _) = run::<K>(false, to, from, sig);
    let jump = (smooth[SWAP_AT] - u_old).abs();
    let naive_jump = (naive[SWAP_AT] - u_old).abs();
    let window = (1.0 / TS) as usize;
    let before = max_increment(&smooth[SWAP_AT - window..SWAP_AT]);
    let after = max_increment(&smooth[SWAP_AT - 1..SWAP_AT + window]);
    let after_naive = max_increment(&naive[SWAP_AT - 1..SWAP_AT + window]);
    eprintln!(
        "swap jump {jump:e}; replacing the configuration only: {naive_jump:e} (|ΔD·e| = {:e}); \
         max increment before {before:e}, after {after:e}, naive after {after_naive:e}",
        (db - da).abs() * e.abs()
    );
    assert!(jump <= JUMP_SLACK, "jump {jump}");
    let into_swap = (smooth[SWAP_AT] - smooth[SWAP_AT - 1]).abs();
    assert!(
        into_swap <= before + JUMP_SLACK,
        "step into the swap {into_swap} vs {before}"
    );
    assert!(
        after <= GAIN_RATIO * before,
        "u moves too fast after the swap: {after} vs {before}"
    );
    assert!(
        naive_jump > 10.0 * JUMP_SLACK,
        "the test must be able to tell: naive jump {naive_jump}"
    );
    // After the swap the law is B: it settles to the set point.
    let end = *smooth.last().unwrap();
    assert!((end - 1.0).abs() < 0.05, "u settles near 1: {end}");
}

#[test]
fn swap_is_bumpless_f64() {
    check::<F64>(|x| x, |x| x, |x| x);
}

#[test]
fn swap_is_bumpless_q31() {
    check::<Q31>(
        |x| x as f32,
        f64::from,
        |q| f64::from(q) * FULL_SCALE / 2_147_483_648.0,
    );
}

#[test]
fn swap_checks_capacity_and_scale() {
    let (a, b) = sets();
    let mut c = SmithPredictor::<Q31, 2, 1>::new(&a, Options::default()).unwrap();
    let mut s = SmithState::<Q31, 2, 1, 0, 60>::new(&c).unwrap();
    let mut longer = b.clone();
    longer.smith.as_mut().unwrap().delay_samples = 61;
    let cl = SmithPredictor::<Q31, 2, 1>::new(&longer, Options::default()).unwrap();
    assert_eq!(
        c.step_swap(&mut s, &cl, 0.0, 0.0),
        Err(
            controller_core::controller::ConfigError::DelayExceedsCapacity {
                needed: 61,
                capacity: 60
            }
        )
    );
    let mut rescaled = b;
    rescaled.q31.as_mut().unwrap().input_full_scale = 8.0;
    let cr = SmithPredictor::<Q31, 2, 1>::new(&rescaled, Options::default()).unwrap();
    assert_eq!(
        c.step_swap(&mut s, &cr, 0.0, 0.0),
        Err(controller_core::controller::ConfigError::ScaleMismatch)
    );
}
