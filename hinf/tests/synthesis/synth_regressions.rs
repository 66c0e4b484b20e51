//! Random designs that once failed their own equalizing certificate, kept as
//! TOML in tests/data/regressions/ (as `hinf synth` reads them). Each must
//! certify, stay generic, and be flat at λ off the certificate's grid and
//! beyond its ends.
//!
//! - `paper-like-*`: near-non-generic (λ/λ_lo − 1 from 2e-8 to 3e-6), from
//!   the paper-like family of `synth_prop.rs` (deterministic runner, cases
//!   #11, #403, #738, #1490, #846, #1285, #325, #982 of the first 2000,
//!   before the fix). They failed with spreads of 1e-8…3e-7: Dc then divides
//!   Cod only to ~1e-11 (μ(λ) is so steep near λ_lo that the best double λ
//!   leaves μ − λ ≈ 1e-10·λ), and the least-squares quotient moved the
//!   high-frequency cost.
//! - `wide-*`: cases #106, #123, #124, #156 of the seeded `scan` in
//!   `synth_prop.rs` (`SCAN_RANGES=wide`), which failed with spreads of
//!   1e-8…1e-7 while the equalized numerator was flat to 1e-10: Con/Dc and
//!   Cod/Dc, divided separately, broke the closed-loop identity
//!   A·Aq·Cod + B·Ar·Con = C·u* by ~1e-11, and at costs λ of 1e2…1e4 the
//!   closed loop cancels by about λ. They certify once the quotients are
//!   corrected back onto the identity.

use hinf::design::Design;
use hinf::synthesis::{Synthesis, synthesize, synthesize_over_model};

const NEAR_NONGENERIC_CASES: [&str; 8] = [
    "paper-like-11",
    "paper-like-403",
    "paper-like-738",
    "paper-like-1490",
    "paper-like-846",
    "paper-like-1285",
    "paper-like-325",
    "paper-like-982",
];

const WIDE_CASES: [&str; 4] = ["wide-106", "wide-123", "wide-124", "wide-156"];

/// How close to the non-generic case the paper-like family is: every case has
/// λ/λ_lo − 1 below this (so the test keeps covering that regime).
const NEAR_NONGENERIC: f64 = 1e-5;

/// The flatness: sqrt(X) within 1e-8 of λ.
const FLAT: f64 = 1e-8;

/// The certified synthesis of a regression case.
fn certified(name: &str) -> Synthesis {
    let path = format!(
        "{}/tests/data/regressions/{name}.toml",
        env!("CARGO_MANIFEST_DIR")
    );
    let design = Design::load(path.as_ref()).unwrap();
    // The cases were recorded with C over the synthesis model's denominator
    // (A·P for pade), the synthesis problem itself; a design's `[noise]` is
    // C over the plant's A.
    let s = match &design.problem.noise {
        Some(c) => synthesize_over_model(&design.problem, c),
        None => synthesize(&design.problem),
    }
    .unwrap_or_else(|e| panic!("{name}: {e}"));
    assert!(s.generic, "{name}");
    assert!(s.closed_loop_polynomial().is_hurwitz(), "{name}");
    assert!(s.lambda_lo <= s.lambda && s.lambda <= s.lambda_hi);
    s
}

/// sqrt X within [`FLAT`] of λ at `intervals + 1` log-spaced frequencies over
/// 1e-5…1e6 rad/s (off the certificate's grid and beyond its ends, where the
/// failures showed: high frequency).
fn assert_flat(name: &str, s: &Synthesis, intervals: u32) {
    for i in 0..=intervals {
        let w = 10f64.powf(-5.0 + 11.0 * f64::from(i) / f64::from(intervals));
        let x = s.cost_at(w);
        assert!(
            (x - s.lambda).abs() <= FLAT * s.lambda,
            "{name}: sqrt X({w:.3e}) = {x} vs λ = {}",
            s.lambda
        );
    }
}

#[test]
fn near_nongeneric_paper_like_designs_certify() {
    for name in NEAR_NONGENERIC_CASES {
        let s = certified(name);
        assert!(
            s.lambda / s.lambda_lo - 1.0 < NEAR_NONGENERIC,
            "{name}: λ/λ_lo − 1 = {:e}",
            s.lambda / s.lambda_lo - 1.0
        );
        assert_flat(name, &s, 120);
    }
}

#[test]
fn wide_designs_with_large_cost_certify() {
    for name in WIDE_CASES {
        let s = certified(name);
        assert_flat(name, &s, 130);
    }
}
