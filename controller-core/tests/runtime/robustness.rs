//! Bad samples and arbitrary inputs: rejected or clamped, never a panic.
//!
//! `PROPTEST_CASES=1000000 cargo test -p controller-core --release --test runtime robustness` for a
//! long run.

use crate::common;

use common::*;
use controller_core::controller::{
    Controller, ControllerState, Options, SmithPredictor, SmithState,
};
use controller_core::kernel::{F32, F64, Q31};
use proptest::prelude::*;

type Smith32 = SmithPredictor<F32, 2, 1>;
type SmithQ = SmithPredictor<Q31, 2, 1>;

/// 60 s: the fixture law settles in about 40 s.
const STEPS: usize = 1200;

#[test]
fn nan_and_infinite_samples_hold_u_and_count() {
    let set = with_q31(smith_set());
    let c = SmithPredictor::<F64, 2, 1>::new(&set, Options::default()).unwrap();
    let mut s = SmithState::<F64, 2, 1, 0, 60>::new(&c).unwrap();
    let mut plant = Plant::new(DELAY as usize, 0.0, TS);
    let mut last = 0.0;
    for k in 0..STEPS {
        let y = plant.output();
        let bad = [f64::NAN, f64::INFINITY, f64::NEG_INFINITY];
        let (r, y) = match k % 50 {
            10 => (1.0, bad[(k / 50) % 3]),
            20 => (bad[(k / 50) % 3], y),
            _ => (1.0, y),
        };
        let u = c.step(&mut s, r, y);
        if k % 50 == 10 || k % 50 == 20 {
            assert_eq!(u, last, "u held at step {k}");
        }
        assert!(u.is_finite());
        plant.apply(u);
        last = u;
    }
    assert_eq!(s.status().rejected, 2 * STEPS as u32 / 50);
    assert_eq!(s.status().steps, STEPS as u32);
    // The loop still converges after the rejected samples.
    assert!((plant.output() - 1.0).abs() < 0.05);

    let cq = SmithQ::new(&set, Options::default()).unwrap();
    let mut sq = SmithState::<Q31, 2, 1, 0, 60>::new(&cq).unwrap();
    let u0 = cq.step(&mut sq, 1.0, 0.0);
    assert_eq!(cq.step(&mut sq, f32::NAN, 0.0), u0);
    assert_eq!(cq.step(&mut sq, 1.0, f32::INFINITY), u0);
    assert_eq!(sq.status().rejected, 2);

    let cp = Controller::<F32, 2>::new(&set, Options::default()).unwrap();
    let mut sp = ControllerState::new(&cp);
    let u0 = cp.step(&mut sp, 1.0, 0.0);
    assert_eq!(cp.step(&mut sp, 1.0, f32::NEG_INFINITY), u0);
    assert_eq!(sp.status().rejected, 1);
}

/// Interesting f32 bit patterns: NaNs (quiet, signalling, negative), infinities, ±0,
/// subnormals, extremes, and anything else.
fn f32_bits() -> impl Strategy<Value = f32> {
    prop_oneof![
        any::<u32>().prop_map(f32::from_bits),
        prop::sample::select(vec![
            f32::NAN,
            f32::from_bits(0x7FA0_0000),
            f32::from_bits(0xFFC0_0001),
            f32::INFINITY,
            f32::NEG_INFINITY,
            0.0,
            -0.0,
            f32::MIN_POSITIVE,
            f32::from_bits(1),
            f32::MAX,
            f32::MIN,
            1e30,
            -1e30,
        ]),
        -20.0f32..20.0,
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: proptest_cases(64), failure_persistence: None, ..ProptestConfig::default() })]

    /// Any sequence of f32 bit patterns: no panic, u always finite and inside the limits (or
    /// the held previous u, which is inside too).
    #[test]
    fn any_f32_bits_never_panic(samples in proptest::collection::vec((f32_bits(), f32_bits()), 1..300)) {
        let set = with_q31(smith_set());
        let (lo, hi) = (set.u_min as f32, set.u_max as f32);
        let c = Smith32::new(&set, Options::default()).unwrap();
        let mut s = SmithState::<F32, 2, 1, 0, 60>::new(&c).unwrap();
        let cq = SmithQ::new(&set, Options::default()).unwrap();
        let mut sq = SmithState::<Q31, 2, 1, 0, 60>::new(&cq).unwrap();
        let cp = Controller::<F32, 2>::new(&set, Options::default()).unwrap();
        let mut sp = ControllerState::new(&cp);
        let mut rejected = 0;
        for &(r, y) in &samples {
            if !(r.is_finite() && y.is_finite()) {
                rejected += 1;
            }
            for u in [c.step(&mut s, r, y), cq.step(&mut sq, r, y), cp.step(&mut sp, r, y)] {
                prop_assert!(u.is_finite());
                // Q31's conversion of the limits rounds within one LSB of 16/2³¹.
                prop_assert!(u >= lo - 1e-6 && u <= hi + 1e-6, "u = {}", u);
            }
        }
        // Floats may in addition count internal overflows from huge finite inputs.
        prop_assert!(s.status().rejected >= rejected);
        prop_assert!(sp.status().rejected >= rejected);
        prop_assert_eq!(sq.status().rejected, rejected);
    }

    /// Raw Q31 signals at and near the i32 extremes: saturates, never wraps or panics.
    #[test]
    fn q31_extremes_never_panic(samples in proptest::collection::vec(
        (prop_oneof![Just(i32::MIN), Just(i32::MAX), Just(0), Just(-1), any::<i32>()],
         prop_oneof![Just(i32::MIN), Just(i32::MAX), Just(0), Just(1), any::<i32>()]),
        1..300,
    )) {
        let set = with_q31(smith_set());
        let cq = SmithQ::new(&set, Options::default()).unwrap();
        let mut sq = SmithState::<Q31, 2, 1, 0, 60>::new(&cq).unwrap();
        let cp = Controller::<Q31, 2>::new(&set, Options::default()).unwrap();
        let mut sp = ControllerState::new(&cp);
        let off = Options { anti_windup: false, ..Options::default() };
        let cw = SmithQ::new(&set, off).unwrap();
        let mut sw = SmithState::<Q31, 2, 1, 0, 60>::new(&cw).unwrap();
        // u limits in Q31: ±10 of full scale 16.
        let limit = (10.0 / FULL_SCALE * 2_147_483_648.0) as i64 + 1;
        for &(r, y) in &samples {
            for u in [cq.step_signal(&mut sq, r, y), cp.step_signal(&mut sp, r, y), cw.step_signal(&mut sw, r, y)] {
                prop_assert!(i64::from(u).abs() <= limit, "u = {}", u);
            }
        }
        prop_assert_eq!(sq.status().rejected, 0);
    }
}
