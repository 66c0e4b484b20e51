//! The Q31 full scales are bounded by set validation: a CRC-valid blob whose full scale the
//! runtime's `f32` physical units cannot carry is rejected by the decoder, and every set the
//! bounds admit converts every Q31 output to a finite physical value (issue 13, item 1: a blob
//! with `output_full_scale = 1e300` made every u NaN).

use controller_core::blob::{BLOB_CRC, BlobError, MAX_BLOB_LEN};
use controller_core::coefficients::*;
use controller_core::controller::{Controller, ControllerState, Options};
use controller_core::heapless::Vec;
use controller_core::kernel::{Q31, Q31Scale};

/// Fractional coefficient bits of the fixture (Q2.29).
const FRAC: u8 = 29;
/// The fixture's input full scale (r, y), distinct from the output's so that each can be found
/// in the blob's bytes.
const INPUT_FULL_SCALE: f64 = 4.0;
/// The fixture's output full scale (u).
const OUTPUT_FULL_SCALE: f64 = 2.0;
/// The full scale the crafted blob carried.
const HUGE: f64 = 1e300;
/// Below [`Q31_FULL_SCALE_MIN`]: one LSB would be a subnormal `f32`.
const TINY: f64 = 1e-35;
/// Steps that drive the fixture's integrator from rest onto its rail with an input at full
/// scale (0.5 of full scale per step).
const STEPS_TO_RAIL: usize = 8;

/// C0 = 0.5/(1 − z⁻¹) in Q2.29 (the integrator exact), limits ±1.
fn set() -> CoefficientSet {
    CoefficientSet {
        exact: None,
        version: FORMAT_VERSION,
        design_hash: 0x0123_4567_89AB_CDEF,
        plant_identity: 0,
        ts: 0.05,
        format: NumberFormat::Q31,
        controller: Cascade::from_array(0.5, [Section::new(1.0, 0.0, 0.0, -1.0, 0.0)]),
        smith: None,
        u_min: -1.0,
        u_max: 1.0,
        q31: Some(Q31Tables {
            exact: None,
            coeff_frac_bits: FRAC,
            input_full_scale: INPUT_FULL_SCALE,
            output_full_scale: OUTPUT_FULL_SCALE,
            controller: Vec::from_array([SectionQ31 {
                b0: 1 << (FRAC - 1),
                b1: 0,
                b2: 0,
                a1: -(1 << FRAC),
                a2: 0,
            }]),
            model: Vec::new(),
            delayed_model: None,
        }),
    }
}

/// The blob of the fixture with the full scale `old` replaced by `new` in its bytes and the
/// CRC recomputed: CRC-valid, and only the decoder's validation stands in the way.
fn crafted(old: f64, new: f64) -> std::vec::Vec<u8> {
    let mut buf = [0u8; MAX_BLOB_LEN];
    let mut blob = set().to_blob(&mut buf).unwrap().to_vec();
    let needle = old.to_le_bytes();
    let at: std::vec::Vec<usize> = (0..blob.len() - needle.len())
        .filter(|&i| blob[i..i + needle.len()] == needle)
        .collect();
    assert_eq!(at.len(), 1, "{old} occurs once in the blob");
    blob[at[0]..at[0] + needle.len()].copy_from_slice(&new.to_le_bytes());
    let body = blob.len() - 4;
    let crc = BLOB_CRC.checksum(&blob[..body]);
    blob[body..].copy_from_slice(&crc.to_le_bytes());
    blob
}

#[test]
fn the_crafting_keeps_the_blob_valid_when_the_value_is_in_range() {
    let blob = crafted(OUTPUT_FULL_SCALE, 3.0);
    let decoded = CoefficientSet::from_blob(&blob).unwrap();
    assert_eq!(decoded.q31.unwrap().output_full_scale, 3.0);
}

#[test]
fn a_crc_valid_blob_with_a_huge_output_full_scale_is_rejected() {
    let r = CoefficientSet::from_blob(&crafted(OUTPUT_FULL_SCALE, HUGE));
    assert_eq!(
        r,
        Err(BlobError::Invalid(SetError::FullScaleOutOfRange(
            "output_full_scale"
        )))
    );
    let msg = r.unwrap_err().to_string();
    assert!(
        msg.contains("output_full_scale is outside") && msg.contains("f32"),
        "{msg}"
    );
}

#[test]
fn a_crc_valid_blob_with_a_huge_or_tiny_input_full_scale_is_rejected() {
    for bad in [HUGE, TINY] {
        assert_eq!(
            CoefficientSet::from_blob(&crafted(INPUT_FULL_SCALE, bad)),
            Err(BlobError::Invalid(SetError::FullScaleOutOfRange(
                "input_full_scale"
            ))),
            "{bad}"
        );
    }
}

#[test]
fn full_scales_just_outside_the_bounds_are_rejected_and_the_bounds_accepted() {
    let with = |inp: f64, out: f64| {
        let mut s = set();
        let q = s.q31.as_mut().unwrap();
        q.input_full_scale = inp;
        q.output_full_scale = out;
        s.validate()
    };
    assert_eq!(with(Q31_FULL_SCALE_MIN, Q31_FULL_SCALE_MAX), Ok(()));
    assert_eq!(
        with(INPUT_FULL_SCALE, Q31_FULL_SCALE_MAX.next_up()),
        Err(SetError::FullScaleOutOfRange("output_full_scale"))
    );
    assert_eq!(
        with(Q31_FULL_SCALE_MIN.next_down(), OUTPUT_FULL_SCALE),
        Err(SetError::FullScaleOutOfRange("input_full_scale"))
    );
    // Not positive stays its own error.
    assert_eq!(
        with(0.0, OUTPUT_FULL_SCALE),
        Err(SetError::NonPositiveFullScale)
    );
}

#[test]
fn at_the_largest_full_scale_the_scale_factors_are_normal_and_u_stays_finite() {
    let scale = Q31Scale::new(Q31_FULL_SCALE_MAX, Q31_FULL_SCALE_MAX);
    for f in [scale.input, scale.output, scale.output_inv] {
        assert!(f.is_normal(), "{scale:?}");
    }
    let scale = Q31Scale::new(Q31_FULL_SCALE_MIN, Q31_FULL_SCALE_MIN);
    for f in [scale.input, scale.output, scale.output_inv] {
        assert!(f.is_normal(), "{scale:?}");
    }
    // The controller driven onto both rails: u is ±f32::MAX at worst, never ±∞ or NaN.
    let mut s = set();
    s.u_min = -Q31_FULL_SCALE_MAX;
    s.u_max = Q31_FULL_SCALE_MAX;
    let q = s.q31.as_mut().unwrap();
    q.input_full_scale = Q31_FULL_SCALE_MAX;
    q.output_full_scale = Q31_FULL_SCALE_MAX;
    let c = Controller::<Q31, 1>::new(&s, Options::default()).unwrap();
    let mut st = ControllerState::new(&c);
    for r in [f32::MAX, -f32::MAX] {
        for _ in 0..STEPS_TO_RAIL {
            let u = c.step(&mut st, r, 0.0);
            assert!(u.is_finite(), "u = {u} for r = {r}");
        }
        assert_eq!(c.step(&mut st, r, 0.0).abs(), f32::MAX, "on the rail");
    }
}
