//! The blob codec: round trips, corruption, and validation of the decoded contents.
//!
//! The property tests run a modest number of cases in CI; for a million:
//! `PROPTEST_CASES=1000000 cargo test -p controller-core --release --test runtime blob`.

use crate::common;

use common::*;
use controller_core::blob::{BlobError, MAGIC, MAX_BLOB_LEN};
use controller_core::coefficients::*;
use proptest::prelude::*;

fn encode(set: &CoefficientSet) -> Vec<u8> {
    let mut buf = [0u8; MAX_BLOB_LEN];
    set.to_blob(&mut buf).expect("a valid set encodes").to_vec()
}

/// Every fixture variant: plain, Smith, Q31, fractional.
fn fixtures() -> Vec<CoefficientSet> {
    let mut fractional = smith_set();
    fractional.smith = Some(SmithModel {
        model: Cascade::from_array(1.0, [zoh_model(TS)]),
        delay_samples: DELAY,
        delayed_model: Some(fractional_model(0.3, TS)),
    });
    vec![
        plain_set(),
        smith_set(),
        with_q31(smith_set()),
        with_q31(plain_set()),
        with_q31(fractional),
    ]
}

#[test]
fn round_trip_is_identity() {
    for set in fixtures() {
        let blob = encode(&set);
        assert_eq!(&blob[..4], &MAGIC);
        assert_eq!(CoefficientSet::from_blob(&blob), Ok(set));
    }
}

#[test]
fn every_single_bit_flip_is_rejected() {
    for set in fixtures() {
        let blob = encode(&set);
        for byte in 0..blob.len() {
            for bit in 0..8 {
                let mut bad = blob.clone();
                bad[byte] ^= 1 << bit;
                let r = CoefficientSet::from_blob(&bad);
                assert!(r.is_err(), "flip of byte {byte} bit {bit} accepted");
                let expected = if byte < MAGIC.len() {
                    BlobError::BadMagic
                } else {
                    BlobError::CrcMismatch
                };
                assert_eq!(r, Err(expected));
            }
        }
    }
}

#[test]
fn truncated_and_oversized_blobs_are_rejected() {
    let blob = encode(&with_q31(smith_set()));
    for len in 0..blob.len() {
        assert!(
            CoefficientSet::from_blob(&blob[..len]).is_err(),
            "truncated to {len} accepted"
        );
    }
    for extra in [0u8, 0xFF] {
        let mut long = blob.clone();
        long.push(extra);
        assert_eq!(
            CoefficientSet::from_blob(&long),
            Err(BlobError::CrcMismatch)
        );
    }
}

/// A blob whose CRC covers extra bytes after the set: the CRC is fine, the structure is not.
#[test]
fn trailing_bytes_under_a_valid_crc_are_rejected() {
    let blob = encode(&plain_set());
    let mut body = blob[..blob.len() - 4].to_vec();
    body.push(0);
    let crc = controller_core::blob::BLOB_CRC.checksum(&body);
    body.extend_from_slice(&crc.to_le_bytes());
    assert_eq!(
        CoefficientSet::from_blob(&body),
        Err(BlobError::TrailingBytes)
    );
}

/// Re-encodes `set` bypassing `to_blob`'s validation, to test the decoder's checks.
fn encode_unchecked(set: &CoefficientSet) -> Vec<u8> {
    #[derive(serde::Serialize)]
    struct Env<'a> {
        magic: [u8; 4],
        set: &'a CoefficientSet,
    }
    let mut buf = [0u8; MAX_BLOB_LEN];
    postcard::to_slice_crc32(
        &Env { magic: MAGIC, set },
        &mut buf,
        controller_core::blob::BLOB_CRC.digest(),
    )
    .unwrap()
    .to_vec()
}

fn rejects(set: CoefficientSet, expected: SetError) {
    assert_eq!(set.validate(), Err(expected));
    let mut buf = [0u8; MAX_BLOB_LEN];
    assert_eq!(
        set.to_blob(&mut buf).map(|_| ()),
        Err(BlobError::Invalid(expected))
    );
    assert_eq!(
        CoefficientSet::from_blob(&encode_unchecked(&set)),
        Err(BlobError::Invalid(expected))
    );
}

#[test]
fn contents_are_validated() {
    let mut s = smith_set();
    s.version = FORMAT_VERSION + 1;
    // The decoder reports the version before parsing the rest.
    assert_eq!(
        CoefficientSet::from_blob(&encode_unchecked(&s)),
        Err(BlobError::UnsupportedVersion(FORMAT_VERSION + 1))
    );

    let mut s = smith_set();
    s.controller.sections[0].b1 = f64::NAN;
    rejects(s, SetError::NonFinite("controller"));

    let mut s = smith_set();
    s.ts = 0.0;
    rejects(s, SetError::NonPositiveSampleTime);

    let mut s = smith_set();
    s.u_min = s.u_max;
    rejects(s, SetError::InvalidLimits);

    // A pole at 1.0001 in the controller biquad.
    let mut s = smith_set();
    s.controller.sections[0] = Section::new(1.0, 0.0, 0.0, -(1.0001 + 0.5), 1.0001 * 0.5);
    rejects(
        s,
        SetError::UnstableSection {
            cascade: CascadeKind::Controller,
            index: 0,
        },
    );

    // The model may not have an integrator.
    let mut s = smith_set();
    s.smith.as_mut().unwrap().model.sections[0] = Section::new(0.0, 1.0, 0.0, -1.0, 0.0);
    rejects(
        s,
        SetError::UnstableSection {
            cascade: CascadeKind::Model,
            index: 0,
        },
    );

    let mut s = smith_set();
    s.controller.sections[0] = tustin_integrator(TS);
    rejects(s, SetError::MultipleIntegrators);

    let mut s = smith_set();
    s.smith.as_mut().unwrap().model.sections[0].b0 = 0.1;
    rejects(s, SetError::ModelNotStrictlyProper(CascadeKind::Model));

    let mut s = smith_set();
    s.smith.as_mut().unwrap().delay_samples = MAX_DELAY_SAMPLES + 1;
    rejects(
        s,
        SetError::DelayExceedsCapacity {
            needed: MAX_DELAY_SAMPLES + 1,
            capacity: MAX_DELAY_SAMPLES,
        },
    );
    // The caller's capacity is honoured.
    let blob = encode(&smith_set());
    assert_eq!(
        CoefficientSet::from_blob_with_capacity(&blob, DELAY - 1),
        Err(BlobError::Invalid(SetError::DelayExceedsCapacity {
            needed: DELAY,
            capacity: DELAY - 1
        }))
    );
    assert!(CoefficientSet::from_blob_with_capacity(&blob, DELAY).is_ok());

    let mut s = smith_set();
    s.format = NumberFormat::Q31;
    rejects(s, SetError::MissingQ31Tables);

    let mut s = with_q31(smith_set());
    s.q31.as_mut().unwrap().coeff_frac_bits = 31;
    rejects(s, SetError::FracBitsOutOfRange(31));

    let mut s = with_q31(smith_set());
    s.q31.as_mut().unwrap().controller[0].b0 = i32::MAX;
    s.q31.as_mut().unwrap().controller[0].b1 = i32::MAX;
    s.q31.as_mut().unwrap().controller[0].b2 = i32::MAX;
    rejects(
        s,
        SetError::Q31AccumulatorOverflow {
            cascade: CascadeKind::Controller,
            index: 0,
        },
    );

    // The Q31 integrator must be exact: one LSB off puts the pole outside.
    let mut s = with_q31(smith_set());
    s.q31.as_mut().unwrap().controller[1].a1 -= 1;
    rejects(
        s,
        SetError::UnstableSection {
            cascade: CascadeKind::Controller,
            index: 1,
        },
    );

    let mut s = with_q31(smith_set());
    s.q31.as_mut().unwrap().model.clear();
    rejects(s, SetError::EmptyCascade(CascadeKind::Model));

    let mut s = with_q31(smith_set());
    s.q31.as_mut().unwrap().input_full_scale = -1.0;
    rejects(s, SetError::NonPositiveFullScale);

    let mut s = with_q31(plain_set());
    s.q31
        .as_mut()
        .unwrap()
        .model
        .push(SectionQ31 {
            b0: 0,
            b1: 1,
            b2: 0,
            a1: 0,
            a2: 0,
        })
        .unwrap();
    rejects(s, SetError::Q31StructureMismatch);

    // A fractional model with feedthrough needs at least one sample of delay.
    let mut s = smith_set();
    s.smith = Some(SmithModel {
        model: Cascade::from_array(1.0, [zoh_model(TS)]),
        delay_samples: 0,
        delayed_model: Some(Cascade::from_array(
            1.0,
            [fractional_model(0.3, TS).sections[0]],
        )),
    });
    rejects(s, SetError::AlgebraicLoop);
}

#[test]
fn a_small_output_buffer_is_an_error() {
    let mut buf = [0u8; 16];
    assert_eq!(
        smith_set().to_blob(&mut buf).map(|_| ()),
        Err(BlobError::BufferTooSmall)
    );
}

/// The CRC is compared in all 32 bits: a CRC that differs from the right one in any single
/// byte (every other value of that byte, the high byte included) is rejected, for the blob as
/// written and for a body changed under a recomputed CRC.
#[test]
fn the_crc_is_compared_in_full() {
    for set in fixtures() {
        let good = encode(&set);
        // A changed body (a flipped bit in the last byte of the set, a coefficient or a full
        // scale) with its own CRC: accepted or refused on its contents, never a CRC mismatch.
        let n = good.len() - 4;
        let mut changed = good.clone();
        changed[n - 1] ^= 0x01;
        let crc = controller_core::blob::BLOB_CRC.checksum(&changed[..n]);
        changed[n..].copy_from_slice(&crc.to_le_bytes());
        assert_ne!(
            CoefficientSet::from_blob(&changed),
            Err(BlobError::CrcMismatch)
        );
        for blob in [good, changed] {
            for byte in n..n + 4 {
                for value in 0..=255u8 {
                    if value == blob[byte] {
                        continue;
                    }
                    let mut bad = blob.clone();
                    bad[byte] = value;
                    assert_eq!(
                        CoefficientSet::from_blob(&bad),
                        Err(BlobError::CrcMismatch),
                        "CRC byte {} set to {value:#04x}",
                        byte - n
                    );
                }
            }
        }
    }
}

/// Re-encodes `bytes` with a varint of `at` written one byte longer (`0x80 | low bits`, then
/// the rest), and the CRC recomputed.
fn overlong_at(blob: &[u8], at: usize) -> Vec<u8> {
    let n = blob.len() - 4;
    assert!(blob[at] < 0x80, "a one-byte varint");
    let mut body = blob[..at].to_vec();
    body.extend_from_slice(&[0x80 | blob[at], 0x00]);
    body.extend_from_slice(&blob[at + 1..n]);
    let crc = controller_core::blob::BLOB_CRC.checksum(&body);
    body.extend_from_slice(&crc.to_le_bytes());
    body
}

/// The codec is not canonical: postcard's decoder accepts an overlong varint (here the format
/// version 1 written as `81 00`), so two blobs of one set can differ. The encoder writes the
/// shortest form, so re-encoding an accepted blob gives the canonical blob of its set. (The
/// other fields leave no freedom: floats are their 8 or 4 bytes, option tags and bools must be
/// 0 or 1.)
#[test]
fn an_overlong_varint_is_accepted_and_re_encodes_canonically() {
    for set in fixtures() {
        let blob = encode(&set);
        let long = overlong_at(&blob, MAGIC.len());
        assert_eq!(long.len(), blob.len() + 1);
        let decoded = CoefficientSet::from_blob(&long).expect("accepted");
        assert_eq!(decoded, set);
        assert_eq!(encode(&decoded), blob);
    }
}

/// What an accepted blob must satisfy: its set re-encodes to the canonical blob, which decodes
/// to the same set; that blob is the input itself unless the input used longer varints than
/// needed (the only freedom the format has, see above), which only makes it longer.
fn accepted_blob_re_encodes(bytes: &[u8], set: &CoefficientSet) -> Result<(), TestCaseError> {
    prop_assert_eq!(set.validate(), Ok(()));
    let re = encode(set);
    prop_assert_eq!(CoefficientSet::from_blob(&re), Ok(set.clone()));
    if re.len() == bytes.len() {
        prop_assert_eq!(&re[..], bytes);
    } else {
        prop_assert!(re.len() < bytes.len(), "{} vs {}", re.len(), bytes.len());
    }
    Ok(())
}

proptest! {
    // Modest in CI; see the module docs for a million.
    #![proptest_config(ProptestConfig { cases: proptest_cases(256), failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn arbitrary_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..600)) {
        if let Ok(set) = CoefficientSet::from_blob(&bytes) {
            accepted_blob_re_encodes(&bytes, &set)?;
        }
        // Also with the right magic in front, so the decoder gets past the first check.
        let mut framed = MAGIC.to_vec();
        framed.extend_from_slice(&bytes);
        if let Ok(set) = CoefficientSet::from_blob(&framed) {
            accepted_blob_re_encodes(&framed, &set)?;
        }
    }

    #[test]
    fn mutated_blobs_never_panic_and_accepted_ones_re_encode(
        which in 0usize..5,
        edits in proptest::collection::vec((any::<usize>(), any::<u8>()), 1..8),
        fix_crc in any::<bool>(),
    ) {
        let mut blob = encode(&fixtures()[which]);
        for (at, value) in edits {
            let n = blob.len();
            blob[at % n] = value;
        }
        if fix_crc {
            // Recompute the CRC so the mutation reaches the structural and content checks.
            let n = blob.len() - 4;
            let crc = controller_core::blob::BLOB_CRC.checksum(&blob[..n]);
            blob[n..].copy_from_slice(&crc.to_le_bytes());
        }
        if let Ok(set) = CoefficientSet::from_blob(&blob) {
            accepted_blob_re_encodes(&blob, &set)?;
        }
    }
}
