//! The blob decoder under arbitrary bytes and under CRC-valid mutations of the blobs codegen
//! writes for every shipped design (Q31, f32 and f64 sets, integer and fractional Smith
//! delays, the exact dead-time law of the paper's two designs in each format): never a panic; an accepted blob is a valid set whose canonical encoding decodes to
//! the same set, and its law runs.

use std::sync::OnceLock;

use controller_core::NumberFormat;
use controller_core::blob::{BLOB_CRC, MAGIC, MAX_BLOB_LEN};
use controller_core::coefficients::CoefficientSet;
use controller_core::controller::Options;
use hinf::design::builtin::DESIGN_FILES;
use hinf::design::{Design, Scenario};
use proptest::prelude::*;

use crate::config;

/// The blobs of every shipped design in its own format, in the two float formats, and with a
/// fractional model delay (the delayed-model tables).
fn seeds() -> &'static [Vec<u8>] {
    static SEEDS: OnceLock<Vec<Vec<u8>>> = OnceLock::new();
    SEEDS.get_or_init(|| {
        let mut designs: Vec<Design> = DESIGN_FILES
            .iter()
            .map(|(_, text)| Design::from_toml_str(text).unwrap())
            // Exact designs have no blob until their deployment is wired.
            .filter(|d| !matches!(d.problem.scenario, Scenario::Exact { .. }))
            .collect();
        let mut extra = Vec::new();
        for d in &designs {
            for format in [NumberFormat::F32, NumberFormat::F64] {
                let mut v = d.clone();
                v.deploy.runtime.format = format;
                extra.push(v);
            }
            if let Scenario::Smith { delay_bound, .. } = d.problem.scenario {
                let mut v = d.clone();
                v.problem.scenario = Scenario::Smith {
                    model_delay: 3.52,
                    delay_bound,
                };
                extra.push(v);
            }
        }
        designs.extend(extra);
        let mut blobs: Vec<Vec<u8>> = designs
            .iter()
            .map(|d| hinf::deploy::generate_design(d).unwrap().blob)
            .collect();
        // The exact dead-time law's sets (FIR taps, R, the Q31 tables) in every format.
        for d in designs
            .iter()
            .filter(|d| d.name == "fig5-k50" || d.name == "fig6-k10")
        {
            let k = hinf::exact::structure::exact_controller(&d.problem)
                .unwrap()
                .1;
            blobs.push(hinf::deploy::exact_law::generate(d, &k).unwrap().blob);
        }
        blobs
    })
}

/// Replaces the last four bytes by the CRC of the rest (a blob's CRC position).
fn fix_crc(blob: &mut [u8]) {
    if blob.len() >= 4 {
        let n = blob.len() - 4;
        let crc = BLOB_CRC.checksum(&blob[..n]);
        blob[n..].copy_from_slice(&crc.to_le_bytes());
    }
}

/// An edit of a valid blob's bytes.
#[derive(Clone, Debug)]
enum Edit {
    Set(usize, u8),
    Flip(usize, u8),
    Insert(usize, Vec<u8>),
    Delete(usize, usize),
    Truncate(usize),
    /// An f64 at an offset replaced (coefficients, ts, limits and full scales are f64s).
    Float(usize, f64),
}

fn special_f64() -> impl Strategy<Value = f64> {
    prop_oneof![
        any::<f64>(),
        prop::sample::select(vec![
            0.0,
            -0.0,
            1.0,
            -1.0,
            1e300,
            -1e300,
            1e-300,
            f64::MAX,
            f64::MIN_POSITIVE,
            f64::NAN,
            f64::INFINITY,
            1e10,
            1e50,
            2.0,
        ]),
    ]
}

fn edit() -> impl Strategy<Value = Edit> {
    prop_oneof![
        3 => (any::<usize>(), any::<u8>()).prop_map(|(i, b)| Edit::Set(i, b)),
        2 => (any::<usize>(), 0u8..8).prop_map(|(i, b)| Edit::Flip(i, 1 << b)),
        1 => (any::<usize>(), prop::collection::vec(any::<u8>(), 1..6)).prop_map(|(i, b)| Edit::Insert(i, b)),
        1 => (any::<usize>(), 1usize..6).prop_map(|(i, n)| Edit::Delete(i, n)),
        1 => any::<usize>().prop_map(Edit::Truncate),
        2 => (any::<usize>(), special_f64()).prop_map(|(i, x)| Edit::Float(i, x)),
    ]
}

fn apply(blob: &[u8], edits: &[Edit]) -> Vec<u8> {
    let mut b = blob.to_vec();
    for e in edits {
        let n = b.len().max(1);
        match e {
            Edit::Set(i, v) => {
                if let Some(x) = b.get_mut(i % n) {
                    *x = *v;
                }
            }
            Edit::Flip(i, m) => {
                if let Some(x) = b.get_mut(i % n) {
                    *x ^= m;
                }
            }
            Edit::Insert(i, bytes) => {
                let at = i % (b.len() + 1);
                b.splice(at..at, bytes.iter().copied());
            }
            Edit::Delete(i, k) => {
                let at = i % n;
                let end = (at + k).min(b.len());
                b.drain(at.min(end)..end);
            }
            Edit::Truncate(i) => b.truncate(i % n),
            Edit::Float(i, x) => {
                if b.len() >= 8 {
                    let at = i % (b.len() - 7);
                    b[at..at + 8].copy_from_slice(&x.to_le_bytes());
                }
            }
        }
    }
    b
}

/// What an accepted blob must satisfy: its set is valid; the canonical encoding of the set
/// decodes to the same set and is the input itself, or shorter (postcard accepts overlong
/// varints, the only freedom of the format; see controller-core's blob tests).
fn check_accepted(bytes: &[u8], set: &CoefficientSet) -> Result<(), TestCaseError> {
    prop_assert_eq!(set.validate(), Ok(()));
    let mut buf = [0u8; MAX_BLOB_LEN];
    let re = set
        .to_blob(&mut buf)
        .expect("an accepted set encodes")
        .to_vec();
    prop_assert_eq!(CoefficientSet::from_blob(&re), Ok(set.clone()));
    if re.len() == bytes.len() {
        prop_assert_eq!(&re[..], bytes);
    } else {
        prop_assert!(re.len() < bytes.len());
    }
    Ok(())
}

/// Decodes `bytes`; an accepted set is checked and its law built and stepped (no panic).
/// Returns the accepted set.
fn check(bytes: &[u8]) -> Result<Option<CoefficientSet>, TestCaseError> {
    match CoefficientSet::from_blob(bytes) {
        Err(e) => {
            prop_assert!(!e.to_string().is_empty());
            Ok(None)
        }
        Ok(set) => {
            check_accepted(bytes, &set)?;
            if let Ok(mut law) = controller_core::runtime::from_set(set.clone(), Options::default())
            {
                for k in 0..50 {
                    let _ = law.step(1.0, 0.01 * k as f64);
                }
            }
            Ok(Some(set))
        }
    }
}

/// The actuator limits in the units u comes out in: the f64 limits, as the f32 the Q31
/// runtime returns them (rounded, with the Q31 LSB of the output full scale).
fn within_limits(set: &CoefficientSet, u: f64) -> bool {
    let slack = set
        .q31
        .as_ref()
        .map_or(0.0, |q| 2.0 * q.output_full_scale / 2f64.powi(31))
        + 1e-6 * set.u_min.abs().max(set.u_max.abs());
    u.is_finite() && u >= set.u_min - slack && u <= set.u_max + slack
}

proptest! {
    #![proptest_config(config(2000))]

    #[test]
    fn fuzz_blob_arbitrary_bytes(bytes in prop::collection::vec(any::<u8>(), 0..2000)) {
        check(&bytes)?;
    }

    /// Arbitrary bodies behind the magic with a valid CRC: the postcard structure decoder.
    #[test]
    fn fuzz_blob_arbitrary_body_valid_crc(body in prop::collection::vec(any::<u8>(), 0..1500)) {
        let mut b = MAGIC.to_vec();
        b.extend_from_slice(&body);
        b.extend_from_slice(&[0; 4]);
        fix_crc(&mut b);
        check(&b)?;
    }

    #[test]
    fn fuzz_blob_mutated_valid_crc(
        which in 0usize..64,
        edits in prop::collection::vec(edit(), 1..6),
    ) {
        let seeds = seeds();
        let mut b = apply(&seeds[which % seeds.len()], &edits);
        fix_crc(&mut b);
        check(&b)?;
    }

    /// The CRC alone: a mutation without fixing it is always refused.
    #[test]
    fn fuzz_blob_mutated_without_crc_is_refused(
        which in 0usize..64,
        edits in prop::collection::vec(edit(), 1..6),
    ) {
        let seeds = seeds();
        let seed = &seeds[which % seeds.len()];
        let b = apply(seed, &edits);
        prop_assume!(&b != seed);
        prop_assert!(check(&b)?.is_none());
    }
}

/// An accepted blob runs within its actuator limits: u is finite and clamped, whatever
/// coefficients, limits and full scales the blob carries.
#[test]
fn fuzz_blob_accepted_laws_stay_within_their_limits() {
    let mut runner = proptest::test_runner::TestRunner::new(config(2000));
    let strategy = (0usize..64, prop::collection::vec(edit(), 1..6));
    let result = runner.run(&strategy, |(which, edits)| {
        let seeds = seeds();
        let mut b = apply(&seeds[which % seeds.len()], &edits);
        fix_crc(&mut b);
        if let Some(set) = check(&b)?
            && let Ok(mut law) = controller_core::runtime::from_set(set.clone(), Options::default())
        {
            for k in 0..200 {
                let u = law.step(1.0, 0.01 * k as f64);
                prop_assert!(
                    within_limits(&set, u),
                    "step {}: u = {} outside [{}, {}] ({:?})",
                    k,
                    u,
                    set.u_min,
                    set.u_max,
                    set.q31
                        .as_ref()
                        .map(|q| (q.input_full_scale, q.output_full_scale))
                );
            }
        }
        Ok(())
    });
    if let Err(e) = result {
        panic!("{e}");
    }
}

/// The mutations reach the content checks and the runtime: a fixed-seed sample of CRC-valid
/// mutations is accepted often enough.
#[test]
fn fuzz_blob_mutations_are_often_accepted() {
    use proptest::strategy::ValueTree;
    use proptest::test_runner::TestRunner;
    let mut runner = TestRunner::deterministic();
    let strategy = (0usize..64, prop::collection::vec(edit(), 1..6));
    let seeds = seeds();
    assert!(seeds.len() >= 27, "{} seeds", seeds.len());
    let n = 500;
    let mut accepted = 0;
    for _ in 0..n {
        let (which, edits) = strategy.new_tree(&mut runner).unwrap().current();
        let mut b = apply(&seeds[which % seeds.len()], &edits);
        fix_crc(&mut b);
        if check(&b).unwrap().is_some() {
            accepted += 1;
        }
    }
    eprintln!("{accepted} of {n} CRC-valid mutated blobs accepted");
    assert!(accepted >= n / 20, "only {accepted} of {n} accepted");
}
