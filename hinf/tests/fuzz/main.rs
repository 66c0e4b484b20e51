//! Fuzzing the two parsers of untrusted input with proptest: design files into
//! `Design::from_toml_str` and coefficient-set blobs into `CoefficientSet::from_blob`.
//!
//! The test run takes a short pass (a few thousand cases, about a second in release). A long
//! run, e.g. a million cases per target:
//! `PROPTEST_CASES=1000000 cargo test --release -p hinf --test fuzz`
//! (cargo-fuzz would need a nightly toolchain and a separate crate; these targets run on
//! stable, in CI, and shrink what they find to a small case).

mod fuzz_blob;
mod fuzz_design;

/// The case count: `PROPTEST_CASES` when set (a long run), else the short default of the
/// normal test run.
pub fn cases(ci_default: u32) -> u32 {
    std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(ci_default)
}

/// The proptest configuration of a fuzz target: `cases(ci_default)` cases, no regression
/// files (a failure prints its minimal case; add it to the target's fixed cases).
pub fn config(ci_default: u32) -> proptest::test_runner::Config {
    proptest::test_runner::Config {
        cases: cases(ci_default),
        failure_persistence: None,
        ..proptest::test_runner::Config::default()
    }
}
