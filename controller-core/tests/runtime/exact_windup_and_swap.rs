//! The exact law with an integrator (D(1) = 0) in a loop with a delayed lag: anti-windup
//! against windup, unsaturated equality of the two, the bumpless swap and the preset.

use controller_core::coefficients::*;
use controller_core::controller::{ConfigError, Options};
use controller_core::finite_memory::{ExactKernel, ExactLaw, ExactState};
use controller_core::heapless::Vec;
use controller_core::kernel::{F32, F64, Q31};

/// Π's weights (w_0 on the current sample).
const TAPS: [f64; 5] = [0.3, 0.2, -0.1, 0.05, 0.02];
/// R's whole-sample delay.
const N: u32 = 3;
/// M = m·(0.5 − 0.3 z⁻¹)/(1 − 0.9 z⁻¹).
const M_SEC: [f64; 5] = [0.5, -0.3, 0.0, -0.9, 0.0];
/// R = R_GAIN·(0.1 + 0.05 z⁻¹)/(1 − 0.8 z⁻¹), R(1) = 0.75·R_GAIN.
const R_SEC: [f64; 5] = [0.1, 0.05, 0.0, -0.8, 0.0];
/// D(1) = 1 + Σw + R(1) = 0: the law's integrator. (D's other zeros have modulus ≤ 0.455.)
const R_GAIN: f64 = -(1.0 + 0.47) / 0.75;
/// Law A's M gain; law B has twice it (both loops stable, overshoot 47 % and 66 % unclamped).
const M_GAIN: f64 = 1.0;
/// Actuator limits: the steady u is 1 (unit DC gain plant), so a unit step saturates.
const U_LIM: f64 = 1.2;
/// Q31 full scales (r/y, u, x) and fractional bits (sections, taps).
const IN_FS: f64 = 4.0;
const OUT_FS: f64 = 4.0;
const X_FS: f64 = 8.0;
const SEC_BITS: u8 = 29;
const TAP_BITS: u8 = 28;
/// The plant: y[k+1] = A·y[k] + (1 − A)·u[k − PLANT_DELAY].
const A: f64 = 0.9;
const PLANT_DELAY: usize = 2;

fn sec(c: [f64; 5]) -> Section {
    Section::new(c[0], c[1], c[2], c[3], c[4])
}

fn q(x: f64, bits: u8) -> i32 {
    (x * f64::from(1u32 << bits)).round() as i32
}

fn q_sec(c: [f64; 5], num_gain: f64) -> SectionQ31 {
    SectionQ31 {
        b0: q(num_gain * c[0], SEC_BITS),
        b1: q(num_gain * c[1], SEC_BITS),
        b2: q(num_gain * c[2], SEC_BITS),
        a1: q(c[3], SEC_BITS),
        a2: q(c[4], SEC_BITS),
    }
}

/// The integrating law with M gain `m`, limits ±`lim`, Q31 tables included.
fn set(format: NumberFormat, m: f64, lim: f64) -> CoefficientSet {
    let g = 1.0 / (1.0 + TAPS[0]);
    CoefficientSet {
        version: FORMAT_VERSION,
        design_hash: 0xA,
        plant_identity: 0,
        ts: 0.05,
        format,
        controller: Cascade::from_array(m, [sec(M_SEC)]),
        smith: None,
        u_min: -lim,
        u_max: lim,
        q31: Some(Q31Tables {
            coeff_frac_bits: SEC_BITS,
            input_full_scale: IN_FS,
            output_full_scale: OUT_FS,
            controller: Vec::from_slice(&[q_sec(M_SEC, m * X_FS / OUT_FS)]).unwrap(),
            model: Vec::new(),
            delayed_model: None,
            exact: Some(ExactQ31 {
                tap_frac_bits: TAP_BITS,
                x_full_scale: X_FS,
                e_gain: q(g * IN_FS / X_FS, TAP_BITS),
                taps: TAPS[1..].iter().map(|w| q(g * w, TAP_BITS)).collect(),
                delayed_feedback: Vec::from_slice(&[q_sec(R_SEC, g * R_GAIN)]).unwrap(),
            }),
        }),
        exact: Some(ExactModel {
            taps: Vec::from_slice(&TAPS).unwrap(),
            delayed_feedback: Cascade::from_array(R_GAIN, [sec(R_SEC)]),
            delay_samples: N,
        }),
    }
}

struct Plant {
    y: f64,
    u: std::collections::VecDeque<f64>,
}

impl Plant {
    fn new() -> Self {
        Plant {
            y: 0.0,
            u: std::iter::repeat_n(0.0, PLANT_DELAY + 1).collect(),
        }
    }
    fn apply(&mut self, u: f64) {
        self.u.push_front(u);
        let late = self.u.pop_back().unwrap_or(0.0);
        self.y = A * self.y + (1.0 - A) * late;
    }
}

/// Delay-line capacity of the states (≥ max(L − 1, N)).
const LINE: usize = 8;

type Law<K> = ExactLaw<K, 1, 1>;
type State<K> = ExactState<K, 1, 1, LINE>;

/// The loop under r(k) from rest: (u, y) per sample.
fn run<K: ExactKernel>(
    set: &CoefficientSet,
    anti_windup: bool,
    r: impl Fn(usize) -> f64,
    n: usize,
    to: fn(f64) -> K::Phys,
    from: fn(K::Phys) -> f64,
) -> (std::vec::Vec<f64>, std::vec::Vec<f64>) {
    let o = Options {
        anti_windup,
        ..Options::default()
    };
    let law = Law::<K>::with_options(set, o).unwrap();
    let mut s = State::<K>::new(&law).unwrap();
    let mut p = Plant::new();
    let (mut us, mut ys) = (vec![], vec![]);
    for k in 0..n {
        let u = from(law.step(&mut s, to(r(k)), to(p.y)));
        ys.push(p.y);
        us.push(u);
        p.apply(u);
    }
    (us, ys)
}

fn to_f32(x: f64) -> f32 {
    x as f32
}

/// Samples of the loop.
const STEPS: usize = 1500;

/// A unit step with limits that bind: anti-windup bounds the overshoot below the windup's,
/// and after a long saturation against an unreachable reference u leaves the limit within
/// a sample of the error changing sign, where the wound-up law stays for hundreds.
fn windup_case<K: ExactKernel>(
    fmt: NumberFormat,
    to: fn(f64) -> K::Phys,
    from: fn(K::Phys) -> f64,
) {
    /// The unclamped step response overshoots 47 %; clamped with anti-windup 15.7 %, with
    /// windup 19.8 % (measured, every format).
    const OVERSHOOT_AW: f64 = 0.2;
    /// Samples an anti-windup law may stay at the limit once the error has changed sign: M
    /// (pole 0.9, before the limit) still remembers the held error r − y ≈ 3.8 against the
    /// new ≈ −1.2, 0.9^k·5 < 1.2 for k ≥ 14; one sample of slack. (Measured: 12, Q31 9.)
    const RELEASE_AW: usize = 15;
    // The wound-up float law has integrated (r − y) over the hold and needs at least 100
    // samples to unwind it (measured: it has not within 1500); in Q31 v̄ saturates at the
    // output full scale (4 = 3.3·U_LIM), which caps the windup (measured 22 samples): at
    // least twice what the anti-windup law took in the same run.
    let mut release_windup = 100;
    /// The windup's overshoot exceeds the anti-windup's at least by this factor.
    const WINDUP_RATIO: f64 = 1.2;
    let s = set(fmt, M_GAIN, U_LIM);
    let over = |y: &[f64]| y.iter().fold(f64::MIN, |m, &v| m.max(v)) - 1.0;
    let (u_on, y_on) = run::<K>(&s, true, |_| 1.0, STEPS, to, from);
    let (u_off, y_off) = run::<K>(&s, false, |_| 1.0, STEPS, to, from);
    let (o_on, o_off) = (over(&y_on), over(&y_off));
    eprintln!(
        "{:?}: overshoot {o_on:.4} (anti-windup) vs {o_off:.4} (windup)",
        fmt
    );
    assert!(
        u_on.iter()
            .any(|&u| u == U_LIM as f32 as f64 || u >= U_LIM - 1e-6)
    );
    assert!(o_on < OVERSHOOT_AW, "anti-windup overshoot {o_on}");
    assert!(o_off > WINDUP_RATIO * o_on, "windup {o_off} vs {o_on}");
    // Both settle at the set point with u = 1.
    for (u, y) in [(&u_on, &y_on), (&u_off, &y_off)] {
        assert!((y[STEPS - 1] - 1.0).abs() < 1e-3 && (u[STEPS - 1] - 1.0).abs() < 1e-3);
    }
    // r = 5 (unreachable: y ≤ U_LIM) for HOLD samples, then 0.
    const HOLD: usize = 1000;
    let r = |k: usize| if k < HOLD { 5.0 } else { 0.0 };
    for aw in [true, false] {
        let limit = if aw { RELEASE_AW } else { release_windup };
        let (u, y) = run::<K>(&s, aw, r, HOLD + STEPS, to, from);
        assert!(u[HOLD - 1] >= U_LIM - 1e-6, "held at the limit");
        // The first sample with a negative error: r = 0, y > 0.
        assert!(y[HOLD] > 0.0);
        let at_limit = u[HOLD..].iter().take_while(|&&v| v >= U_LIM - 1e-6).count();
        eprintln!(
            "{:?} anti-windup {aw}: {at_limit} samples at the limit after release",
            fmt
        );
        if aw {
            assert!(
                at_limit <= limit,
                "anti-windup stays at the limit {at_limit}"
            );
            if fmt == NumberFormat::Q31 {
                release_windup = 2 * at_limit;
            }
            // The state stayed bounded: the loop settles back to 0.
            let (ye, ue) = (y[HOLD + STEPS - 1], u[HOLD + STEPS - 1]);
            assert!(
                ye.abs() < 1e-3 && ue.abs() < 1e-3,
                "settles to 0: y {ye}, u {ue}"
            );
        } else {
            assert!(at_limit >= limit, "windup released after {at_limit}");
        }
    }
}

#[test]
fn anti_windup_bounds_overshoot_and_release_f64() {
    windup_case::<F64>(NumberFormat::F64, |x| x, |x| x);
}

#[test]
fn anti_windup_bounds_overshoot_and_release_f32() {
    windup_case::<F32>(NumberFormat::F32, to_f32, f64::from);
}

#[test]
fn anti_windup_bounds_overshoot_and_release_q31() {
    windup_case::<Q31>(NumberFormat::Q31, to_f32, f64::from);
}

/// Never saturated, anti-windup on and off are the same arithmetic: bit for bit.
#[test]
fn unsaturated_anti_windup_changes_nothing() {
    fn case<K: ExactKernel>(fmt: NumberFormat, to: fn(f64) -> K::Phys, from: fn(K::Phys) -> f64) {
        let s = set(fmt, M_GAIN, 3.0);
        let r = |k: usize| if k < 700 { 1.0 } else { -0.5 };
        let (on, _) = run::<K>(&s, true, r, STEPS, to, from);
        let (off, _) = run::<K>(&s, false, r, STEPS, to, from);
        assert!(
            on.iter().all(|u| u.abs() < 3.0),
            "the test must not saturate"
        );
        assert_eq!(
            on.iter().map(|u| u.to_bits()).collect::<std::vec::Vec<_>>(),
            off.iter()
                .map(|u| u.to_bits())
                .collect::<std::vec::Vec<_>>()
        );
    }
    case::<F64>(NumberFormat::F64, |x| x, |x| x);
    case::<F32>(NumberFormat::F32, to_f32, f64::from);
    case::<Q31>(NumberFormat::Q31, to_f32, f64::from);
}

/// Sample of the swap: mid-transient.
const SWAP_AT: usize = 30;

/// Largest sample-to-sample change of u over a window.
fn max_increment(u: &[f64]) -> f64 {
    u.windows(2)
        .map(|w| (w[1] - w[0]).abs())
        .fold(0.0, f64::max)
}

/// Rounding slack on the swap step's u against the old law's: f64/f32 one rounding of u,
/// Q31 the saturating integer difference (exact) plus u's conversion to f32 (~1e-7 of it).
const JUMP_SLACK: f64 = 1e-6;

/// Law B has twice A's M gain: after the swap u may move up to twice as fast.
const GAIN_RATIO: f64 = 2.0;

/// A → B mid-transient (unclamped limits): the swap step's u is the old law's, the step into
/// it and the next 20 samples move u no faster than the other swap tests allow, and replacing
/// the configuration alone does jump.
fn swap_case<K: ExactKernel>(fmt: NumberFormat, to: fn(f64) -> K::Phys, from: fn(K::Phys) -> f64) {
    let (a, b) = (set(fmt, M_GAIN, 3.0), set(fmt, 2.0 * M_GAIN, 3.0));
    // B arrives as a blob.
    let mut buf = [0u8; controller_core::blob::MAX_BLOB_LEN];
    let b = CoefficientSet::from_blob_with_capacity(b.to_blob(&mut buf).unwrap(), 64).unwrap();
    let lb = Law::<K>::new(&b).unwrap();
    let window = 20;
    let go = |bumpless: bool| {
        let mut la = Law::<K>::new(&a).unwrap();
        let mut s = State::<K>::new(&la).unwrap();
        let mut p = Plant::new();
        let (mut us, mut u_old) = (vec![], 0.0);
        for k in 0..SWAP_AT + 800 {
            let u = if k == SWAP_AT {
                let mut probe = s.clone();
                u_old = from(la.step(&mut probe, to(1.0), to(p.y)));
                if bumpless {
                    from(la.step_swap(&mut s, &lb, to(1.0), to(p.y)).unwrap())
                } else {
                    la = lb.clone();
                    from(la.step(&mut s, to(1.0), to(p.y)))
                }
            } else {
                from(la.step(&mut s, to(1.0), to(p.y)))
            };
            us.push(u);
            p.apply(u);
        }
        (us, u_old, p.y)
    };
    let (smooth, u_old, y_end) = go(true);
    let (naive, _, _) = go(false);
    let jump = (smooth[SWAP_AT] - u_old).abs();
    let naive_jump = (naive[SWAP_AT] - u_old).abs();
    let before = max_increment(&smooth[SWAP_AT - window..SWAP_AT]);
    let after = max_increment(&smooth[SWAP_AT - 1..SWAP_AT + window]);
    eprintln!(
        "{:?} swap jump {jump:e}, configuration only {naive_jump:e}; increments before {before:e}, after {after:e}",
        fmt
    );
    assert!(jump <= JUMP_SLACK, "jump {jump}");
    let into = (smooth[SWAP_AT] - smooth[SWAP_AT - 1]).abs();
    assert!(
        into <= before + JUMP_SLACK,
        "into the swap {into} vs {before}"
    );
    assert!(after <= GAIN_RATIO * before, "after {after} vs {before}");
    assert!(
        naive_jump > 100.0 * JUMP_SLACK,
        "the test must tell: {naive_jump}"
    );
    // B runs the loop to the set point.
    assert!((y_end - 1.0).abs() < 1e-2, "y settles: {y_end}");
}

#[test]
fn swap_between_exact_laws_is_bumpless() {
    swap_case::<F64>(NumberFormat::F64, |x| x, |x| x);
    swap_case::<F32>(NumberFormat::F32, to_f32, f64::from);
    swap_case::<Q31>(NumberFormat::Q31, to_f32, f64::from);
}

#[test]
fn swap_checks_scale_and_capacity() {
    let a = set(NumberFormat::Q31, M_GAIN, 3.0);
    let mut b = a.clone();
    b.q31.as_mut().unwrap().output_full_scale = 8.0;
    let mut la = Law::<Q31>::new(&a).unwrap();
    let lb = Law::<Q31>::new(&b).unwrap();
    let mut s = State::<Q31>::new(&la).unwrap();
    assert_eq!(
        la.step_swap(&mut s, &lb, 0.0, 0.0),
        Err(ConfigError::ScaleMismatch)
    );
    let mut long = set(NumberFormat::F64, M_GAIN, 3.0);
    long.exact.as_mut().unwrap().delay_samples = 12;
    let mut la = Law::<F64>::new(&set(NumberFormat::F64, M_GAIN, 3.0)).unwrap();
    let lb = Law::<F64>::new(&long).unwrap();
    let mut s = State::<F64>::new(&la).unwrap();
    assert_eq!(
        la.step_swap(&mut s, &lb, 0.0, 0.0),
        Err(ConfigError::DelayExceedsCapacity {
            needed: 12,
            capacity: LINE
        })
    );
}

/// The façade's preset of an exact law: resting at (r, y) with u, the next step gives u
/// (the law is linear off the limits), in every format. (The façade needs `alloc`:
/// `cargo test -p controller-core --features alloc`, and every workspace test run.)
#[cfg(feature = "alloc")]
#[test]
fn the_runtime_presets_an_exact_law() {
    /// f64: the two-pass preset is exact up to rounding; f32 and Q31 within their signal
    /// rounding through the loop's gains (~1e-6 of u's range).
    const PRESET_TOL: [(NumberFormat, f64); 3] = [
        (NumberFormat::F64, 1e-9),
        (NumberFormat::F32, 1e-4),
        (NumberFormat::Q31, 1e-4),
    ];
    for (format, tol) in PRESET_TOL {
        let mut law =
            controller_core::runtime::from_set(set(format, M_GAIN, 3.0), Options::default())
                .unwrap();
        for (r, y, u) in [(1.0, 1.0, 0.7), (1.0, 0.9, -0.4), (0.0, 0.0, 2.5)] {
            assert!(law.preset(r, y, u), "{format:?}: preset refused");
            let next = law.step(r, y);
            assert!(
                (next - u).abs() <= tol,
                "{format:?} ({r}, {y}, {u}): {next}"
            );
        }
    }
}
