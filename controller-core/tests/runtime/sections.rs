//! Section kernels against independent references: Q31 error feedback and saturation, DF1 vs
//! DF2T, and the state-space form.

use crate::common;

use common::*;
use controller_core::coefficients::*;
use controller_core::float::{Biquad, Df1, Df2t};
use controller_core::q31::{Q31Section, Q31State};
use controller_core::state_space::StateSpace;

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

const Q31_ONE: f64 = 2_147_483_648.0;

/// Two sections with poles near z = 1 (0.99 ± 0.005j and 0.995, 0.98), unit DC gain each, in
/// Q2.29 (the setting of `shared/notes/runtime-numerics.md`).
fn slow_sections() -> [SectionQ31; 2] {
    let f = FRAC;
    let make = |a1: f64, a2: f64| {
        let dc = 1.0 + a1 + a2;
        SectionQ31 {
            b0: q(dc / 4.0, f),
            b1: q(dc / 2.0, f),
            b2: q(dc / 4.0, f),
            a1: q(a1, f),
            a2: q(a2, f),
        }
    };
    [make(-1.98, 0.990_025), make(-(0.995 + 0.98), 0.995 * 0.98)]
}

/// The same integers as f64 coefficients: the exact law the Q31 kernel approximates.
fn dequantised(s: &SectionQ31) -> Section {
    let d = |c: i32| f64::from(c) / f64::from(1u32 << FRAC);
    Section::new(d(s.b0), d(s.b1), d(s.b2), d(s.a1), d(s.a2))
}

/// DC bias of the Q31 cascade's output error, in LSB, with and without error feedback.
fn q31_bias(error_feedback: bool) -> (f64, f64) {
    let secs = slow_sections();
    let kernels = secs.map(|s| Q31Section::new(&s, u32::from(FRAC)));
    let mut states = [Q31State::default(); 2];
    let mut reference = RefCascade::new(&Cascade::from_array(1.0, secs.map(|s| dequantised(&s))));
    let mut rng = Rng(11);
    let (mut sum, mut sum2) = (0.0, 0.0);
    const N: usize = 100_000;
    for _ in 0..N {
        let x = (0.25 * rng.next() * Q31_ONE) as i32;
        let mut y = x;
        for (k, st) in kernels.iter().zip(states.iter_mut()) {
            y = k.update(st, y);
            if !error_feedback {
                // Plain truncation: throw the fed-back bits away.
                st.err = 0;
            }
        }
        let e = f64::from(y) - reference.step(f64::from(x));
        sum += e;
        sum2 += e * e;
    }
    (sum / N as f64, (sum2 / N as f64).sqrt())
}

/// With error feedback the DC bias is a fraction of an LSB (measured −0.7 LSB in the notes);
/// truncation alone gives thousands of LSB.
const EF_BIAS_BOUND_LSB: f64 = 5.0;
const TRUNCATION_BIAS_MIN_LSB: f64 = 1000.0;

#[test]
fn error_feedback_removes_the_dc_bias() {
    let (bias, rms) = q31_bias(true);
    let (bias_trunc, _) = q31_bias(false);
    eprintln!(
        "Q31 error feedback: bias {bias:.2} LSB, RMS {rms:.1} LSB; truncation: bias {bias_trunc:.0} LSB"
    );
    assert!(bias.abs() < EF_BIAS_BOUND_LSB, "bias {bias}");
    assert!(
        bias_trunc.abs() > TRUNCATION_BIAS_MIN_LSB,
        "truncation bias {bias_trunc}"
    );
}

#[test]
fn q31_saturates_and_never_wraps() {
    // Gain 3.9 on a large input: saturates at the rails; a wrap would flip the sign.
    let g = Q31Section::new(
        &SectionQ31 {
            b0: q(3.9, FRAC),
            b1: 0,
            b2: 0,
            a1: 0,
            a2: 0,
        },
        u32::from(FRAC),
    );
    let mut s = Q31State::default();
    for x in [i32::MAX, i32::MIN, 1 << 30, -(1 << 30), 1 << 28] {
        let y = g.update(&mut s, x);
        let exact = (3.9 * f64::from(x)).clamp(f64::from(i32::MIN), f64::from(i32::MAX));
        assert!(
            (f64::from(y) - exact).abs() <= 3.9 * 2.0 + 1.0,
            "x = {x}: y = {y}, exact {exact}"
        );
    }
    // An integrator driven to the rail stays there and comes back linearly.
    let int = Q31Section::new(
        &SectionQ31 {
            b0: 1 << FRAC,
            b1: 0,
            b2: 0,
            a1: -(1 << FRAC),
            a2: 0,
        },
        u32::from(FRAC),
    );
    let mut s = Q31State::default();
    for _ in 0..10 {
        assert!(int.update(&mut s, i32::MAX) >= 0);
    }
    assert_eq!(s.y[0], i32::MAX);
    assert_eq!(int.update(&mut s, -(1 << 20)), i32::MAX - (1 << 20));
}

#[test]
fn q31_integrator_is_exact() {
    // (1 − z⁻¹)⁻¹ with an exact pole: n steps of x sum to exactly n·x.
    let int = Q31Section::new(
        &SectionQ31 {
            b0: 1 << FRAC,
            b1: 0,
            b2: 0,
            a1: -(1 << FRAC),
            a2: 0,
        },
        u32::from(FRAC),
    );
    let mut s = Q31State::default();
    let mut y = 0;
    for _ in 0..1000 {
        y = int.update(&mut s, 12_345);
    }
    assert_eq!(y, 12_345_000);
}

/// DF1 and DF2T compute the same function; in f64 they agree to rounding.
const FORM_TOLERANCE: f64 = 1e-12;

#[test]
fn df1_df2t_and_reference_agree() {
    let set = smith_set();
    let secs: Vec<Biquad<f64>> = set
        .controller
        .sections
        .iter()
        .map(|s| Biquad::from_section(s, 1.0))
        .collect();
    let mut df1 = vec![Df1::default(); secs.len()];
    let mut df2t = vec![Df2t::default(); secs.len()];
    let mut reference = RefCascade::new(&Cascade {
        gain: 1.0,
        sections: set.controller.sections.clone(),
    });
    let mut rng = Rng(5);
    for _ in 0..2000 {
        let x = rng.next();
        let (mut a, mut b) = (x, x);
        for ((c, s1), s2) in secs.iter().zip(&mut df1).zip(&mut df2t) {
            a = c.update(s1, a);
            b = c.update_df2t(s2, b);
        }
        let r = reference.step(x);
        assert!(
            (a - r).abs() < FORM_TOLERANCE * (1.0 + r.abs()),
            "DF1 {a} vs {r}"
        );
        assert!(
            (b - r).abs() < FORM_TOLERANCE * (1.0 + r.abs()),
            "DF2T {b} vs {r}"
        );
    }
}

#[test]
fn state_space_matches_the_sections() {
    // Stable sections only (the integrator makes the comparison drift-free but unbounded).
    let c = Cascade::from_array(
        GAIN,
        [
            controller_biquad(3.15, 2.46),
            zoh_model(TS),
            Section::new(0.5, 0.5, 0.0, -0.9, 0.0),
        ],
    );
    let mut ss64 = StateSpace::<f64, 6>::from_cascade(&c).unwrap();
    let mut ss32 = StateSpace::<f32, 6>::from_cascade(&c).unwrap();
    let mut reference = RefCascade::new(&c);
    let mut rng = Rng(9);
    let (mut worst64, mut worst32, mut peak) = (0.0f64, 0.0f64, 0.0f64);
    for _ in 0..4000 {
        let x = rng.next();
        let r = reference.step(x);
        worst64 = worst64.max((ss64.step(x) - r).abs());
        worst32 = worst32.max((f64::from(ss32.step(x as f32)) - r).abs());
        peak = peak.max(r.abs());
    }
    eprintln!("state space: f64 {worst64:e}, f32 {worst32:e} (peak {peak})");
    assert!(worst64 < FORM_TOLERANCE * peak.max(1.0));
    // f32: ε·(condition of the realisation); 1e-5 relative, as for the f32 sections.
    assert!(worst32 < 1e-5 * peak.max(1.0));
    // Too small a realisation is an error, not a panic.
    assert!(StateSpace::<f64, 4>::from_cascade(&c).is_err());
}
