//! `hinf analyze --transport-delay S`: the loop's delay in the JSON and
//! the text, the delay margin lowered by exactly S, the file's value
//! replaced, and a bad value refused as invalid input.

use crate::run_hinf::{hinf, json};

/// An extra delay keeps |L| and lowers each crossing's margin PM/ω by
/// exactly itself; the two runs differ only by rounding (the crossings are
/// found to ~1e-12), and the JSON carries shortest round-trip f64s.
const MARGIN_SHIFT_TOL: f64 = 1e-9;

#[test]
fn the_transport_delay_lowers_the_delay_margin_by_itself() {
    let base = json(&["analyze", "designs/fig5-k50.toml", "--json"]);
    assert_eq!(base["transport_delay"], 0.0);
    assert_eq!(base["loop_delay"], 3.0);
    let dm0 = base["delay_margin"].as_f64().expect("stable");
    let a = json(&[
        "analyze",
        "designs/fig5-k50.toml",
        "--json",
        "--transport-delay",
        "0.4",
    ]);
    assert_eq!(a["transport_delay"], 0.4);
    assert_eq!(a["loop_delay"], 3.4);
    assert_eq!(a["lambda"], base["lambda"], "the synthesis must not move");
    let dm = a["delay_margin"].as_f64().expect("stable");
    assert!(
        (dm - (dm0 - 0.4)).abs() <= MARGIN_SHIFT_TOL,
        "{dm} vs {dm0} − 0.4"
    );
    // K = 3 s is explicit in the file: it no longer covers the loop's 3.4 s.
    assert_eq!(a["certificates"]["paper"]["covers_true_delay"], false);
    assert_eq!(base["certificates"]["paper"]["covers_true_delay"], true);
    let text = hinf(&[
        "analyze",
        "designs/fig5-k50.toml",
        "--transport-delay",
        "0.4",
    ]);
    let text = String::from_utf8(text.stdout).unwrap();
    assert!(text.contains("loop delay         3.4 s"), "{text}");
}

#[test]
fn a_bad_transport_delay_is_invalid_input() {
    let out = hinf(&["analyze", "designs/fig5-k50.toml", "--transport-delay=-1"]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("plant.transport_delay"), "{err}");
}
