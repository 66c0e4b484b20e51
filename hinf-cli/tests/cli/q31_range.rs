//! Issue 13, item 1, as a user meets it: actuator limits or a blob full scale that the Q31 law
//! cannot carry are refused with exit status 2 and the resolution they would have, instead of
//! a "stable" report and a loop whose every u is NaN (∓1e50) or 0 (∓1e10).

use std::path::{Path, PathBuf};

use crate::run_hinf::{designs, hinf_in_package as hinf, scratch_dir};
use controller_core::blob::BLOB_CRC;

/// Exit status for invalid input (README, CLI reference).
const INVALID_INPUT: i32 = 2;

/// The crafted full scale.
const HUGE_FULL_SCALE: f64 = 1e300;

/// fig5-k50's output full scale: 2 (FULL_SCALE_HEADROOM) × 10 (its limits).
const FIG5_OUTPUT_FULL_SCALE: f64 = 20.0;

/// A fresh directory under the system temp dir, unique to this test process.
fn scratch(tag: &str) -> PathBuf {
    scratch_dir("q31range", tag)
}

/// designs/fig5-k50.toml with the limits ∓`limit`, written into `dir`.
fn fig5_with_limits(dir: &Path, limit: &str) -> PathBuf {
    let text = std::fs::read_to_string(designs().join("fig5-k50.toml")).unwrap();
    let text = text
        .replace("u_min = -10.0", &format!("u_min = -{limit}"))
        .replace("u_max = 10.0", &format!("u_max = {limit}"));
    assert!(text.contains(&format!("u_max = {limit}")));
    let path = dir.join(format!("fig5-{limit}.toml"));
    std::fs::write(&path, text).unwrap();
    path
}

fn codegen_refuses(limit: &str, expected: &[&str]) {
    let dir = scratch(limit);
    let design = fig5_with_limits(&dir, limit);
    let out = dir.join("out");
    let o = hinf(&[
        "codegen",
        design.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(INVALID_INPUT), "stderr: {err}");
    for e in expected {
        assert!(err.contains(e), "stderr lacks {e:?}: {err}");
    }
    assert!(!out.join("fig5-k50.bin").exists(), "no blob is written");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn codegen_refuses_limits_whose_full_scale_overflows_f32_naming_the_lsb() {
    codegen_refuses(
        "1e50",
        &[
            "output_full_scale = 2.000e50",
            "one LSB of u would be 9.313e40",
            "f32",
        ],
    );
}

/// The number after `prefix` in `text` (up to the next space).
fn number_after(text: &str, prefix: &str) -> f64 {
    let at = text
        .find(prefix)
        .unwrap_or_else(|| panic!("{prefix:?} in {text}"))
        + prefix.len();
    let word = text[at..].split(' ').next().unwrap();
    word.trim_end_matches([',', ')']).parse().unwrap()
}

#[test]
fn codegen_refuses_limits_whose_lsb_cannot_resolve_the_reference_naming_the_lsb() {
    codegen_refuses(
        "1e10",
        &["one LSB of the law's input (r, y) is ", "reference", "1e-3"],
    );
    // The LSB named is the input full scale named / 2^31, and coarser than
    // 1e-3 of the reference (1): the violated condition.
    let dir = scratch("1e10-lsb");
    let design = fig5_with_limits(&dir, "1e10");
    let o = hinf(&[
        "codegen",
        design.to_str().unwrap(),
        "--out",
        dir.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    let lsb = number_after(&err, "one LSB of the law's input (r, y) is ");
    let full_scale = number_after(&err, "(input_full_scale ");
    /// The message prints 4 significant digits.
    const PRINTED_REL: f64 = 1e-3;
    assert!(
        (lsb - full_scale / 2f64.powi(31)).abs() <= PRINTED_REL * lsb,
        "{err}"
    );
    assert!(lsb > 1e-3, "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn inspect_rejects_a_crc_valid_blob_with_a_huge_output_full_scale() {
    let dir = scratch("blob");
    let o = hinf(&[
        "codegen",
        designs().join("fig5-k50.toml").to_str().unwrap(),
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let mut blob = std::fs::read(dir.join("fig5-k50.bin")).unwrap();
    let needle = FIG5_OUTPUT_FULL_SCALE.to_le_bytes();
    let at: Vec<usize> = (0..blob.len() - needle.len())
        .filter(|&i| blob[i..i + needle.len()] == needle)
        .collect();
    assert_eq!(at.len(), 1, "the output full scale occurs once");
    blob[at[0]..at[0] + needle.len()].copy_from_slice(&HUGE_FULL_SCALE.to_le_bytes());
    let body = blob.len() - 4;
    let crc = BLOB_CRC.checksum(&blob[..body]);
    blob[body..].copy_from_slice(&crc.to_le_bytes());
    let crafted = dir.join("crafted.bin");
    std::fs::write(&crafted, &blob).unwrap();

    let o = hinf(&["inspect", crafted.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(INVALID_INPUT), "stderr: {err}");
    assert!(
        err.contains("output_full_scale is outside"),
        "stderr: {err}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
