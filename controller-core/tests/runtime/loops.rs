//! Closed loops: the runtime against independent simulations.

use crate::common;

use common::*;
use controller_core::coefficients::*;
use controller_core::controller::{
    Controller, ControllerState, Options, SmithPredictor, SmithState,
};
use controller_core::kernel::{F32, F64, Kernel, Q31};

/// Deterministic pseudo-random numbers in [−1, 1) (xorshift64*).
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let x = self.0.wrapping_mul(0x2545_F491_4F6C_DD1D);
        (x >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    }
}

/// A reference sequence: steps every 10 s plus small noise.
fn reference(k: usize, rng: &mut Rng) -> f64 {
    let level = [1.0, -0.5, 2.0, 0.0][(k / 200) % 4];
    level + 0.01 * rng.next()
}

const STEPS: usize = 4000;

/// Agreement of the f64 runtime with an independent f64 DF1 cascade of the same law: a few
/// hundred rounding errors of 1e-16 relative on signals of order 1.
const F64_TOLERANCE: f64 = 1e-12;

/// For every tracking pole, the anti-windup form is exactly C0 while unsaturated.
#[test]
fn f64_controller_is_exactly_c0_when_unsaturated() {
    for tracking_pole in [0.0, 0.5, 0.9] {
        let set = plain_set();
        let o = Options {
            tracking_pole,
            ..Options::default()
        };
        let c = Controller::<F64, 2>::new(&set, o).unwrap();
        let mut s = ControllerState::new(&c);
        let mut reference_law = RefCascade::new(&set.controller);
        // The loop is closed through the reference law; the runtime sees the same r and y.
        let mut plant = Plant::new(0, 0.0, TS);
        let mut rng = Rng(1);
        let mut worst = 0.0f64;
        for k in 0..STEPS {
            let r = reference(k, &mut rng);
            let y = plant.output() + 0.01 * rng.next();
            let u = c.step(&mut s, r, y);
            let u_ref = reference_law.step(r - y);
            plant.apply(u_ref);
            assert!(u_ref.abs() < set.u_max, "the test must stay unsaturated");
            worst = worst.max((u - u_ref).abs());
        }
        eprintln!("ρ = {tracking_pole}: plain vs reference cascade: worst {worst:e}");
        assert!(
            worst < F64_TOLERANCE,
            "ρ = {tracking_pole}: max |u − u_ref| = {worst:e}"
        );
        assert_eq!(s.status().saturated, 0);
    }
}

/// Runs the Smith predictor against a plant with delay (d + θ)·ts and the plain controller
/// against the delay-free plant; returns the largest difference of u (physical).
fn smith_vs_delay_free<K: Kernel>(
    set: &CoefficientSet,
    theta: f64,
    to_phys: fn(f64) -> K::Phys,
    from_phys: fn(K::Phys) -> f64,
) -> (f64, f64)
where
    K::Phys: Copy,
{
    let smith = SmithPredictor::<K, 2, 2, 2>::new(set, Options::default()).unwrap();
    let mut ss = SmithState::<K, 2, 2, 2, 64>::new(&smith).unwrap();
    let plain = Controller::<K, 2>::new(set, Options::default()).unwrap();
    let mut ps = ControllerState::new(&plain);
    let mut delayed = Plant::new(DELAY as usize, theta, TS);
    let mut free = Plant::new(0, 0.0, TS);
    let mut rng = Rng(7);
    let (mut worst, mut peak) = (0.0f64, 0.0f64);
    for k in 0..STEPS {
        let r = reference(k, &mut rng);
        let u1 = from_phys(smith.step(&mut ss, to_phys(r), to_phys(delayed.output())));
        let u2 = from_phys(plain.step(&mut ps, to_phys(r), to_phys(free.output())));
        delayed.apply(u1);
        free.apply(u2);
        worst = worst.max((u1 - u2).abs());
        peak = peak.max(u2.abs());
    }
    (worst, peak)
}

/// With a matched model, y − ŷ_delayed = 0, so the Smith loop's u equals the delay-free
/// loop's u: the delay is taken out of the loop (the point of Figure 3).
#[test]
fn matched_smith_loop_equals_the_delay_free_loop_integer_delay() {
    let (worst, peak) = smith_vs_delay_free::<F64>(&smith_set(), 0.0, |x| x, |x| x);
    assert!(peak > 1.0, "the test must excite the loop");
    eprintln!("integer delay: worst {worst:e}");
    assert!(worst < F64_TOLERANCE, "f64: {worst:e}");
}

fn fractional_set(theta: f64) -> CoefficientSet {
    let mut set = smith_set();
    set.smith = Some(SmithModel {
        model: Cascade::from_array(1.0, [zoh_model(TS)]),
        delay_samples: DELAY,
        delayed_model: Some(fractional_model(theta, TS)),
    });
    set
}

#[test]
fn matched_smith_loop_equals_the_delay_free_loop_fractional_delay() {
    for theta in [0.25, 0.5, 0.9] {
        let (worst, _) = smith_vs_delay_free::<F64>(&fractional_set(theta), theta, |x| x, |x| x);
        eprintln!("θ = {theta}: worst {worst:e}");
        assert!(worst < F64_TOLERANCE, "θ = {theta}: {worst:e}");
    }
}

/// f32 against the f64 loop: relative to the peak u.
const F32_RELATIVE_TOLERANCE: f64 = 1e-5;

#[test]
fn f32_smith_loop_tracks_f64() {
    let set = smith_set();
    let run = |f32_mode: bool| -> Vec<f64> {
        let mut out = Vec::new();
        let mut plant = Plant::new(DELAY as usize, 0.0, TS);
        let mut rng = Rng(3);
        let c64 = SmithPredictor::<F64, 2, 1>::new(&set, Options::default()).unwrap();
        let mut s64 = SmithState::<F64, 2, 1, 0, 60>::new(&c64).unwrap();
        let c32 = SmithPredictor::<F32, 2, 1>::new(&set, Options::default()).unwrap();
        let mut s32 = SmithState::<F32, 2, 1, 0, 60>::new(&c32).unwrap();
        for k in 0..STEPS {
            let r = reference(k, &mut rng);
            let y = plant.output();
            let u = if f32_mode {
                f64::from(c32.step(&mut s32, r as f32, y as f32))
            } else {
                c64.step(&mut s64, r, y)
            };
            plant.apply(u);
            out.push(u);
        }
        out
    };
    let (u64s, u32s) = (run(false), run(true));
    let peak = u64s.iter().fold(0.0f64, |m, u| m.max(u.abs()));
    let worst = u64s
        .iter()
        .zip(&u32s)
        .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
    eprintln!("f32 vs f64: worst {worst:e}, peak {peak}");
    assert!(
        worst / peak < F32_RELATIVE_TOLERANCE,
        "relative {:e}",
        worst / peak
    );
}

/// Q31 against f64, relative to the peak u. The coefficient quantisation (Q2.29, 1e-9
/// relative) and the signal LSB (16/2³¹ ≈ 7.5e-9) give errors of order 1e-7 through the
/// loop's noise gain (measured: 3.7e-7); 2e-6 leaves a margin of five.
const Q31_RELATIVE_TOLERANCE: f64 = 2e-6;

#[test]
fn q31_smith_loop_tracks_f64() {
    // Integer delay, and a fractional one (θ = 0.4) through the delayed model.
    for theta in [0.0, 0.4] {
        let set = with_q31(if theta == 0.0 {
            smith_set()
        } else {
            fractional_set(theta)
        });
        let mut plant64 = Plant::new(DELAY as usize, theta, TS);
        let mut plantq = Plant::new(DELAY as usize, theta, TS);
        let c64 = SmithPredictor::<F64, 2, 1, 2>::new(&set, Options::default()).unwrap();
        let mut s64 = SmithState::<F64, 2, 1, 2, 61>::new(&c64).unwrap();
        let cq = SmithPredictor::<Q31, 2, 1, 2>::new(&set, Options::default()).unwrap();
        let mut sq = SmithState::<Q31, 2, 1, 2, 61>::new(&cq).unwrap();
        let mut rng = Rng(5);
        let (mut worst, mut peak) = (0.0f64, 0.0f64);
        for k in 0..STEPS {
            let r = reference(k, &mut rng);
            let u64 = c64.step(&mut s64, r, plant64.output());
            let uq = f64::from(cq.step(&mut sq, r as f32, plantq.output() as f32));
            plant64.apply(u64);
            plantq.apply(uq);
            worst = worst.max((u64 - uq).abs());
            peak = peak.max(u64.abs());
        }
        eprintln!("θ = {theta}: q31 vs f64: worst {worst:e}, peak {peak}");
        assert!(
            worst / peak < Q31_RELATIVE_TOLERANCE,
            "θ = {theta}: relative {:e}",
            worst / peak
        );
    }
}
