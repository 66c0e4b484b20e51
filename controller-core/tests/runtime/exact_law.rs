//! The exact dead-time law (`finite_memory`): its impulse response against an independent
//! difference equation, Q31 against F64, the clamp and bad samples, invalid sets refused.

use controller_core::coefficients::*;
use controller_core::controller::ConfigError;
use controller_core::finite_memory::{ExactLaw, ExactState};
use controller_core::heapless::Vec;
use controller_core::kernel::{F32, F64, Q31};

/// Π's weights of the fixture (w_0 on the current x).
const TAPS: [f64; 5] = [0.3, 0.2, -0.1, 0.05, 0.02];
/// R's whole-sample delay.
const N: u32 = 3;
/// M = 2·(0.5 − 0.3 z⁻¹)/(1 − 0.9 z⁻¹); R = 0.5·(0.1 + 0.05 z⁻¹)/(1 − 0.8 z⁻¹).
const M_GAIN: f64 = 2.0;
const M_SEC: [f64; 5] = [0.5, -0.3, 0.0, -0.9, 0.0];
const R_GAIN: f64 = 0.5;
const R_SEC: [f64; 5] = [0.1, 0.05, 0.0, -0.8, 0.0];
/// Q31 full scales (r/y, u, x) and fractional bits (sections, taps).
const IN_FS: f64 = 2.0;
const OUT_FS: f64 = 4.0;
const X_FS: f64 = 4.0;
const SEC_BITS: u8 = 29;
const TAP_BITS: u8 = 28;

fn sec(c: [f64; 5]) -> Section {
    Section::new(c[0], c[1], c[2], c[3], c[4])
}

fn set(format: NumberFormat) -> CoefficientSet {
    CoefficientSet {
        version: FORMAT_VERSION,
        design_hash: 0xE,
        plant_identity: 0,
        ts: 0.05,
        format,
        controller: Cascade::from_array(M_GAIN, [sec(M_SEC)]),
        smith: None,
        u_min: -3.0,
        u_max: 3.0,
        q31: None,
        exact: Some(ExactModel {
            taps: Vec::from_slice(&TAPS).unwrap(),
            delayed_feedback: Cascade::from_array(R_GAIN, [sec(R_SEC)]),
            delay_samples: N,
        }),
    }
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

/// The fixture with Q31 tables rounded from it (ExactQ31's documented form).
fn q31_set() -> CoefficientSet {
    let mut s = set(NumberFormat::Q31);
    let g = 1.0 / (1.0 + TAPS[0]);
    s.q31 = Some(Q31Tables {
        coeff_frac_bits: SEC_BITS,
        input_full_scale: IN_FS,
        output_full_scale: OUT_FS,
        controller: Vec::from_slice(&[q_sec(M_SEC, M_GAIN * X_FS / OUT_FS)]).unwrap(),
        model: Vec::new(),
        delayed_model: None,
        exact: Some(ExactQ31 {
            tap_frac_bits: TAP_BITS,
            x_full_scale: X_FS,
            e_gain: q(g * IN_FS / X_FS, TAP_BITS),
            taps: TAPS[1..].iter().map(|w| q(g * w, TAP_BITS)).collect(),
            delayed_feedback: Vec::from_slice(&[q_sec(R_SEC, g * R_GAIN)]).unwrap(),
        }),
    });
    s
}

/// The law by its textbook difference equations (x solved for with 1 + w_0), from rest.
fn reference(e: &[f64]) -> std::vec::Vec<f64> {
    let n = e.len();
    let (mut x, mut rr, mut u) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    let at = |v: &[f64], k: usize, i: usize| if i <= k { v[k - i] } else { 0.0 };
    for k in 0..n {
        // R's output on x at sample k − N.
        let rho = if k >= N as usize {
            let j = k - N as usize;
            rr[j] = R_GAIN * (R_SEC[0] * at(&x, j, 0) + R_SEC[1] * at(&x, j, 1))
                - R_SEC[3] * if j >= 1 { rr[j - 1] } else { 0.0 };
            rr[j]
        } else {
            0.0
        };
        let fir: f64 = (1..TAPS.len()).map(|i| TAPS[i] * at(&x, k, i)).sum();
        x[k] = (e[k] - fir - rho) / (1.0 + TAPS[0]);
        u[k] = M_GAIN * (M_SEC[0] * x[k] + M_SEC[1] * at(&x, k, 1))
            - M_SEC[3] * if k >= 1 { u[k - 1] } else { 0.0 };
    }
    u
}

/// The F64 law's impulse response against the reference: different summation orders and
/// the increment-form sections, so a few ε of the largest |u| (1e-13 leaves room).
#[test]
fn the_impulse_response_is_the_difference_equation() {
    const F64_REL: f64 = 1e-13;
    /// f32 rounding of coefficients and signals: ~1e-7 relative, times the loop's gains.
    const F32_REL: f64 = 2e-6;
    let steps = 300;
    let mut e = vec![0.0; steps];
    e[0] = 1.0;
    let want = reference(&e);
    let peak = want.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let law = ExactLaw::<F64, 2, 2>::new(&set(NumberFormat::F64)).unwrap();
    let mut s = ExactState::<F64, 2, 2, 8>::new(&law).unwrap();
    let law32 = ExactLaw::<F32, 2, 2>::new(&set(NumberFormat::F32)).unwrap();
    let mut s32 = ExactState::<F32, 2, 2, 8>::new(&law32).unwrap();
    for (k, (&ek, &w)) in e.iter().zip(&want).enumerate() {
        let got = law.step(&mut s, ek, 0.0);
        assert!((got - w).abs() <= F64_REL * peak, "k {k}: {got} vs {w}");
        let got32 = f64::from(law32.step(&mut s32, ek as f32, 0.0));
        assert!(
            (got32 - w).abs() <= F32_REL * peak,
            "f32 k {k}: {got32} vs {w}"
        );
    }
    assert_eq!(s.status().steps, steps as u32);
    assert_eq!(s.status().saturated, 0);
}

/// Q31 against F64 under a step of r: within the bound of its roundings.
#[test]
fn q31_follows_f64() {
    /// Coefficients rounded to 2^−28…2^−29 (relative ~4e-9, times the loop's ℓ1 gains
    /// ~10) and signals to 2^−31 of their full scales: ~1e-7 of the output full scale;
    /// 2e-6 of it (≈ 8.6e3 LSB of u) bounds the sum with room.
    const Q31_VS_F64: f64 = 2e-6 * OUT_FS;
    let f = ExactLaw::<F64, 1, 1>::new(&set(NumberFormat::F64)).unwrap();
    let mut sf = ExactState::<F64, 1, 1, 8>::new(&f).unwrap();
    let qlaw = ExactLaw::<Q31, 1, 1>::new(&q31_set()).unwrap();
    let mut sq = ExactState::<Q31, 1, 1, 8>::new(&qlaw).unwrap();
    for k in 0..400 {
        let r = if k < 200 { 0.5 } else { -0.25 };
        let uf = f.step(&mut sf, r, 0.1);
        let uq = f64::from(qlaw.step(&mut sq, r as f32, 0.1f32));
        assert!((uf - uq).abs() <= Q31_VS_F64, "k {k}: {uq} vs {uf}");
    }
}

/// u is clamped to the limits and counted; a NaN holds u and leaves the state alone.
#[test]
fn the_clamp_and_bad_samples() {
    let law = ExactLaw::<F64, 1, 1>::new(&set(NumberFormat::F64)).unwrap();
    let mut s = ExactState::<F64, 1, 1, 8>::new(&law).unwrap();
    let u = law.step(&mut s, 100.0, 0.0);
    assert_eq!(u, 3.0);
    assert_eq!(s.status().saturated, 1);
    let before = s.clone();
    let held = law.step(&mut s, f64::NAN, 0.0);
    assert_eq!(held, 3.0);
    assert_eq!(s.status().rejected, 1);
    assert_eq!(s.last_output(), before.last_output());
    // The state itself did not move: the next step equals the one from the copy.
    let mut copy = before;
    assert_eq!(law.step(&mut s, 0.0, 0.0), law.step(&mut copy, 0.0, 0.0));
}

/// Invalid sets and capacities are refused with the violated condition.
#[test]
fn invalid_exact_sets_are_refused() {
    let bad = |f: &dyn Fn(&mut CoefficientSet)| {
        let mut s = set(NumberFormat::F64);
        f(&mut s);
        s.validate()
    };
    assert_eq!(
        bad(&|s| s.exact.as_mut().unwrap().taps[0] = -1.0),
        Err(SetError::ExactAlgebraicLoop)
    );
    assert_eq!(
        bad(&|s| s.exact.as_mut().unwrap().delay_samples = 0),
        Err(SetError::ExactAlgebraicLoop)
    );
    assert_eq!(
        bad(&|s| s.exact.as_mut().unwrap().taps.clear()),
        Err(SetError::ExactNoTaps)
    );
    assert_eq!(
        bad(&|s| s.exact.as_mut().unwrap().taps[2] = f64::NAN),
        Err(SetError::NonFinite("taps"))
    );
    assert_eq!(
        bad(&|s| s.exact.as_mut().unwrap().delayed_feedback.sections[0].a1 = -1.5),
        Err(SetError::UnstableSection {
            cascade: CascadeKind::DelayedFeedback,
            index: 0
        })
    );
    assert_eq!(
        bad(&|s| {
            s.smith = Some(SmithModel {
                model: Cascade::from_array(1.0, [Section::new(0.0, 0.5, 0.0, -0.5, 0.0)]),
                delay_samples: 2,
                delayed_model: None,
            })
        }),
        Err(SetError::ExactWithSmith)
    );
    let mut qs = q31_set();
    qs.q31.as_mut().unwrap().exact.as_mut().unwrap().taps.pop();
    assert_eq!(qs.validate(), Err(SetError::Q31StructureMismatch));
    let mut qs = q31_set();
    qs.q31.as_mut().unwrap().exact.as_mut().unwrap().e_gain = i32::MAX;
    qs.q31.as_mut().unwrap().exact.as_mut().unwrap().taps[0] = i32::MAX;
    qs.q31.as_mut().unwrap().exact.as_mut().unwrap().taps[1] = i32::MAX;
    assert_eq!(qs.validate(), Err(SetError::ExactQ31AccumulatorOverflow));
    let mut qs = q31_set();
    qs.q31.as_mut().unwrap().exact = None;
    assert_eq!(qs.validate(), Err(SetError::Q31StructureMismatch));
    // The state's delay line must hold max(L − 1, N) = 4 entries of x.
    let law = ExactLaw::<F64, 1, 1>::new(&set(NumberFormat::F64)).unwrap();
    assert_eq!(
        ExactState::<F64, 1, 1, 3>::new(&law).err(),
        Some(ConfigError::DelayExceedsCapacity {
            needed: 4,
            capacity: 3
        })
    );
    // More sections than the type holds; a set without the exact law.
    let mut two = set(NumberFormat::F64);
    two.controller = Cascade::from_array(1.0, [sec(M_SEC), sec(M_SEC)]);
    assert!(matches!(
        ExactLaw::<F64, 1, 1>::new(&two),
        Err(ConfigError::TooManySections { .. })
    ));
    let mut none = set(NumberFormat::F64);
    none.exact = None;
    assert!(ExactLaw::<F64, 1, 1>::new(&none).is_err());
}

/// A blob of the exact law round-trips; a version-2 blob is refused naming its version.
#[test]
fn the_exact_blob_round_trips_and_v2_is_refused() {
    let s = q31_set();
    let mut buf = [0u8; controller_core::blob::MAX_BLOB_LEN];
    let blob = s.to_blob(&mut buf).unwrap().to_vec();
    assert_eq!(CoefficientSet::from_blob(&blob), Ok(s.clone()));
    let mut old = s;
    old.version = 2;
    // Encode a v2 body by hand: validation would refuse to write it.
    let mut v2 = blob.clone();
    v2[4] = 2;
    let crc = controller_core::blob::BLOB_CRC.checksum(&v2[..v2.len() - 4]);
    let n = v2.len();
    v2[n - 4..].copy_from_slice(&crc.to_le_bytes());
    assert_eq!(
        CoefficientSet::from_blob(&v2),
        Err(controller_core::BlobError::UnsupportedVersion(2))
    );
    assert_eq!(old.validate(), Err(SetError::UnsupportedVersion(2)));
    assert!(
        controller_core::BlobError::UnsupportedVersion(2)
            .to_string()
            .contains("version 2")
    );
}
