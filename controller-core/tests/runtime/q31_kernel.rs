//! The Q31 section kernel against an independent `i128` reference: every variant (run-time
//! shift, compile-time shift, chained input history) gives the floor of the accumulator
//! shifted by f, saturated, and keeps the shifted-out bits, for any coefficients within the
//! validated bound and any signals. And the conversion of physical values to Q31: round half
//! away from zero, saturated, against `f64::round`.

use crate::common;

use common::proptest_cases;
use controller_core::coefficients::{Q31_COEFF_ABS_SUM_LIMIT, SectionQ31};
use controller_core::q31::{self, Q31Section, Q31State};
use proptest::prelude::*;

/// y and the new error of one sample, computed in i128 from the definition.
fn reference(ba: [i32; 5], s: &Q31State, xh: [i32; 2], x: i32, f: u32) -> (i32, u32) {
    let [b0, b1, b2, na1, na2] = ba.map(i128::from);
    let acc = i128::from(s.err)
        + b0 * i128::from(x)
        + b1 * i128::from(xh[0])
        + b2 * i128::from(xh[1])
        + na1 * i128::from(s.y[0])
        + na2 * i128::from(s.y[1]);
    let y = (acc >> f).clamp(i128::from(i32::MIN), i128::from(i32::MAX)) as i32;
    let err = (acc & ((1i128 << f) - 1)) as u32;
    (y, err)
}

/// Signals biased towards the extremes, where saturation happens.
fn signal() -> impl Strategy<Value = i32> {
    prop_oneof![
        2 => any::<i32>(),
        1 => Just(i32::MAX),
        1 => Just(i32::MIN),
        1 => -4096i32..4096,
    ]
}

/// A coefficient of at most `2^(31 − 1)` in magnitude: five of them stay below the limit.
fn coefficient() -> impl Strategy<Value = i32> {
    prop_oneof![
        2 => -(1i32 << 30)..(1i32 << 30),
        1 => Just(0),
        1 => Just(1 << 29),
        1 => Just(-(1 << 30)),
    ]
}

fn check<const F: u32>(
    c: [i32; 5],
    hist: [i32; 4],
    err: u32,
    xh: [i32; 2],
    x: i32,
) -> Result<(), TestCaseError> {
    let table = SectionQ31 {
        b0: c[0],
        b1: c[1],
        b2: c[2],
        a1: c[3],
        a2: c[4],
    };
    let abs_sum: i64 = c.iter().map(|&v| i64::from(v).abs()).sum();
    prop_assume!(abs_sum < Q31_COEFF_ABS_SUM_LIMIT);
    let sec = Q31Section::new(&table, F);
    let state = Q31State {
        x: [hist[0], hist[1]],
        y: [hist[2], hist[3]],
        err: err & ((1 << F) - 1),
    };
    let (y_ref, err_ref) = reference(sec.ba, &state, state.x, x, F);
    let mut s1 = state;
    let mut s2 = state;
    prop_assert_eq!(sec.update(&mut s1, x), y_ref);
    prop_assert_eq!(sec.update_fixed::<F>(&mut s2, x), y_ref);
    prop_assert_eq!(s1, s2);
    prop_assert_eq!(s1.err, err_ref);
    prop_assert_eq!(s1.x, [x, state.x[0]]);
    prop_assert_eq!(s1.y, [y_ref, state.y[0]]);

    let (yc_ref, errc_ref) = reference(sec.ba, &state, xh, x, F);
    let mut s3 = state;
    let mut s4 = state;
    prop_assert_eq!(sec.update_chained(&mut s3, xh, x), yc_ref);
    prop_assert_eq!(sec.update_chained_fixed::<F>(&mut s4, xh, x), yc_ref);
    prop_assert_eq!(s3, s4);
    prop_assert_eq!(s3.err, errc_ref);
    prop_assert_eq!(s3.x, state.x, "the chained form leaves x alone");
    Ok(())
}

/// Sections for a cascade: coefficients within the bound (zeroed otherwise).
fn sections<const F: u32>(c: &[[i32; 5]; 3]) -> [Q31Section; 3] {
    c.map(|c| {
        let abs_sum: i64 = c.iter().map(|&v| i64::from(v).abs()).sum();
        let c = if abs_sum < Q31_COEFF_ABS_SUM_LIMIT {
            c
        } else {
            [0; 5]
        };
        Q31Section::new(
            &SectionQ31 {
                b0: c[0],
                b1: c[1],
                b2: c[2],
                a1: c[3],
                a2: c[4],
            },
            F,
        )
    })
}

/// A three-section cascade (fixed shift `F`, and `F = 0`: each section's own shift) against
/// the reference run section by section, section i + 1 taking section i's old output
/// history as its input history.
fn check_cascade<const F: u32>(
    c: &[[i32; 5]; 3],
    hist: &[[i32; 4]; 3],
    err: &[u32; 3],
    x: i32,
) -> Result<(), TestCaseError> {
    let secs = sections::<F>(c);
    let states: [Q31State; 3] = core::array::from_fn(|i| Q31State {
        x: [hist[i][0], hist[i][1]],
        y: [hist[i][2], hist[i][3]],
        err: err[i] & ((1 << F) - 1),
    });
    let mut expected = states;
    let mut xh = states[0].x;
    let mut v = x;
    for (sec, s) in secs.iter().zip(expected.iter_mut()) {
        let (y, e) = reference(sec.ba, s, xh, v, F);
        xh = s.y;
        s.y = [y, s.y[0]];
        s.err = e;
        v = y;
    }
    expected[0].x = [x, states[0].x[0]];
    let mut fixed = states;
    prop_assert_eq!(q31::cascade_fixed::<3, F>(&secs, &mut fixed, x), v);
    prop_assert_eq!(fixed, expected);
    let mut own = states;
    prop_assert_eq!(q31::cascade_fixed::<3, 0>(&secs, &mut own, x), v);
    prop_assert_eq!(own, expected);
    Ok(())
}

/// `from_phys` by its definition: the f32 product `x·scale` rounded half away from zero
/// (`f64::round`, exact on an f32 value), saturated to `i32`; NaN is 0.
fn from_phys_reference(x: f32, scale: f32) -> i32 {
    let v = f64::from(x * scale);
    if v.is_nan() {
        0
    } else {
        v.round().clamp(f64::from(i32::MIN), f64::from(i32::MAX)) as i32
    }
}

/// Ties, exactly representable in f32 (|n| < 2^23), round away from zero, and the f32 just
/// inside a tie rounds towards it; at scale 1 and at the power-of-two scale of the fixture
/// (full scale 16: 2^27, so the product is exact).
#[test]
fn q31_ties_round_half_away_from_zero() {
    let mut n = 0i32;
    let mut checked = 0;
    while n < (1 << 23) {
        for scale in [1.0f32, (1u32 << 27) as f32] {
            let tie = (n as f32 + 0.5) / scale;
            assert_eq!(tie * scale, n as f32 + 0.5, "n = {n}: the tie is exact");
            assert_eq!(q31::from_phys(tie, scale), n + 1, "+{n}.5 at scale {scale}");
            assert_eq!(
                q31::from_phys(-tie, scale),
                -(n + 1),
                "-{n}.5 at scale {scale}"
            );
            let inside = (n as f32 + 0.5).next_down() / scale;
            assert_eq!(q31::from_phys(inside, scale), n, "below +{n}.5");
            assert_eq!(q31::from_phys(-inside, scale), -n, "above -{n}.5");
            checked += 1;
        }
        n = n * 3 + 1;
    }
    assert!(checked > 20);
    // The rails: 2^31 − 0.5 is not an f32, 2^31 is and saturates; −2^31 is exactly i32::MIN.
    assert_eq!(q31::from_phys(2_147_483_648.0, 1.0), i32::MAX);
    assert_eq!(q31::from_phys(-2_147_483_648.0, 1.0), i32::MIN);
    assert_eq!(q31::from_phys(-2_147_483_904.0, 1.0), i32::MIN);
    assert_eq!(q31::from_phys(f32::NAN, 1.0), 0);
}

/// Any finite or infinite f32 with any scale of the range full scales give.
fn phys() -> impl Strategy<Value = f32> {
    prop_oneof![
        3 => any::<f32>(),
        2 => (-8_388_608i32..8_388_608).prop_map(|n| n as f32 + 0.5),
        1 => -2.0f32..2.0,
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: proptest_cases(512), failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn from_phys_rounds_half_away_from_zero_and_saturates(
        x in phys(),
        scale_exp in -20i32..40,
        mantissa in 1.0f32..2.0,
    ) {
        for scale in [1.0f32, 2f32.powi(scale_exp), mantissa * 2f32.powi(scale_exp)] {
            prop_assert_eq!(q31::from_phys(x, scale), from_phys_reference(x, scale), "x = {}, scale = {}", x, scale);
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: proptest_cases(512), failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn the_cascade_matches_the_reference_section_by_section(
        c in proptest::array::uniform3(proptest::array::uniform5(coefficient())),
        hist in proptest::array::uniform3(proptest::array::uniform4(signal())),
        err in proptest::array::uniform3(any::<u32>()),
        x in signal(),
    ) {
        check_cascade::<28>(&c, &hist, &err, x)?;
        check_cascade::<29>(&c, &hist, &err, x)?;
        check_cascade::<30>(&c, &hist, &err, x)?;
    }

    #[test]
    fn saturating_steps_match_the_standard_library(a in signal(), b in signal()) {
        prop_assert_eq!(q31::sat_add(a, b), a.saturating_add(b));
        prop_assert_eq!(q31::sat_sub(a, b), a.saturating_sub(b));
    }

    #[test]
    fn every_variant_matches_the_reference(
        c in proptest::array::uniform5(coefficient()),
        hist in proptest::array::uniform4(signal()),
        err in any::<u32>(),
        xh in proptest::array::uniform2(signal()),
        x in signal(),
    ) {
        check::<1>(c, hist, err, xh, x)?;
        check::<28>(c, hist, err, xh, x)?;
        check::<29>(c, hist, err, xh, x)?;
        check::<30>(c, hist, err, xh, x)?;
    }
}
