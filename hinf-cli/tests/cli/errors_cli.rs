//! Error reports and exit statuses, the same in every command: a design file's
//! errors name the file (and the line and column when toml gives them), on one
//! line; invalid input exits 2, anything else 1.

use crate::run_hinf::{hinf_in_package as hinf, scratch_dir};
use std::path::PathBuf;
use std::process::Output;

/// A valid design, one key per line: line 5 is `delay = 3.0`.
const GOOD: &str = "name = \"e\"
[plant]
num = [2.0]
den = [1.0, 3.0, 2.0]
delay = 3.0
[weights]
s_num = [1.0]
s_den = [1.0, 0.0]
m_num = [50.0, 0.0]
m_den = [1.0]
[design]
scenario = \"neglect\"
";

/// A fresh directory under the system temp dir, unique to this test.
fn scratch(tag: &str) -> PathBuf {
    scratch_dir("errors-cli", tag)
}

/// GOOD with `from` replaced by `to`, written to `dir/name`.
fn design_with(dir: &std::path::Path, name: &str, from: &str, to: &str) -> String {
    assert!(GOOD.contains(from), "{from}");
    let p = dir.join(name);
    std::fs::write(&p, GOOD.replace(from, to)).unwrap();
    p.to_str().unwrap().to_string()
}

/// Exit status 2, nothing on stdout, one line on stderr; that line.
fn invalid_input_line(out: &Output, what: &str) -> String {
    let err = String::from_utf8_lossy(&out.stderr).to_string();
    assert_eq!(out.status.code(), Some(2), "{what}: {err}");
    assert!(out.stdout.is_empty(), "{what}: stdout not empty");
    assert_eq!(err.trim_end().lines().count(), 1, "{what}: {err}");
    err.trim_end().to_string()
}

#[test]
fn a_toml_syntax_error_names_the_file_line_and_column_in_every_command() {
    let dir = scratch("syntax");
    // Line 5 loses its `=`: toml expects it at column 7, after `delay `.
    let p = design_with(&dir, "syntax.toml", "delay = 3.0", "delay 3.0");
    let out_dir = dir.join("out");
    let out_dir = out_dir.to_str().unwrap();
    let runs: [(&str, Vec<&str>); 5] = [
        ("synth", vec!["synth", &p]),
        ("analyze", vec!["analyze", &p, "--json"]),
        ("tune", vec!["tune", &p, "--json"]),
        ("simulate", vec!["simulate", &p, "--discrete"]),
        ("codegen", vec!["codegen", &p, "--out", out_dir]),
    ];
    for (what, args) in runs {
        let line = invalid_input_line(&hinf(&args), what);
        assert!(line.contains(&format!("{p}:5:7: ")), "{what}: {line}");
        assert!(line.contains("TOML syntax"), "{what}: {line}");
        // The path once, not repeated by a caller's prefix.
        assert_eq!(line.matches(p.as_str()).count(), 1, "{what}: {line}");
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn an_unknown_key_names_the_file_and_the_key() {
    let dir = scratch("unknown");
    // `gain` becomes line 6, under [plant].
    let p = design_with(
        &dir,
        "unknown.toml",
        "delay = 3.0\n",
        "delay = 3.0\ngain = 1.0\n",
    );
    let line = invalid_input_line(&hinf(&["synth", &p]), "synth");
    assert!(line.contains(&format!("{p}:6:1: ")), "{line}");
    assert!(line.contains("unknown field `gain`"), "{line}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_wrong_typed_value_names_the_file() {
    let dir = scratch("type");
    // Line 5: a string where a number goes; the value starts at column 9.
    let p = design_with(&dir, "type.toml", "delay = 3.0", "delay = \"3.0\"");
    let line = invalid_input_line(&hinf(&["analyze", &p]), "analyze");
    assert!(line.contains(&format!("{p}:5:9: ")), "{line}");
    assert!(line.contains("plant.delay"), "{line}");
    // A list where a number goes (line 3, `num`, its value at column 7).
    let p = design_with(&dir, "list.toml", "num = [2.0]", "num = 2.0");
    let line = invalid_input_line(&hinf(&["synth", &p]), "synth");
    assert!(line.contains(&format!("{p}:3:7: ")), "{line}");
    // A value out of range has no place in toml's terms: `path: condition`.
    let p = design_with(&dir, "range.toml", "delay = 3.0", "delay = -1.0");
    let line = invalid_input_line(&hinf(&["synth", &p]), "synth");
    assert!(line.contains(&format!("{p}: `plant.delay` = -1")), "{line}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn an_unreadable_input_file_is_invalid_input_in_every_command() {
    let dir = scratch("missing");
    let design = dir.join("missing.toml");
    let design = design.to_str().unwrap();
    let blob = dir.join("missing.bin");
    let blob = blob.to_str().unwrap();
    let out_dir = dir.join("out");
    let out_dir = out_dir.to_str().unwrap();
    let runs: [(&str, Vec<&str>, &str); 6] = [
        ("synth", vec!["synth", design], design),
        ("analyze", vec!["analyze", design], design),
        ("tune", vec!["tune", design], design),
        ("simulate", vec!["simulate", design], design),
        ("codegen", vec!["codegen", design, "--out", out_dir], design),
        ("inspect", vec!["inspect", blob], blob),
    ];
    for (what, args, path) in runs {
        let line = invalid_input_line(&hinf(&args), what);
        assert!(
            line.contains(&format!("{path}: cannot read")),
            "{what}: {line}"
        );
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn sim_settings_that_cannot_be_simulated_are_invalid_input_in_analyze_too() {
    let dir = scratch("sim");
    // A step longer than the run: the design parses, the simulation refuses it.
    let p = design_with(
        &dir,
        "sim.toml",
        "scenario = \"neglect\"\n",
        "scenario = \"neglect\"\n[sim]\nt_end = 1.0\ndt = 2.0\n",
    );
    for cmd in ["simulate", "analyze"] {
        let line = invalid_input_line(&hinf(&[cmd, &p]), cmd);
        assert!(line.contains("dt = 2"), "{cmd}: {line}");
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_law_codegen_rejects_is_invalid_input_in_simulate_discrete_too() {
    let dir = scratch("prewarp");
    // Tustin prewarped beyond π/ts = 62.8 rad/s at ts = 0.05 s.
    let p = design_with(
        &dir,
        "prewarp.toml",
        "scenario = \"neglect\"\n",
        "scenario = \"neglect\"\n[discrete]\nts = 0.05\nprewarp = 100.0\n",
    );
    let out_dir = dir.join("out");
    for (what, args) in [
        (
            "codegen",
            vec!["codegen", &p, "--out", out_dir.to_str().unwrap()],
        ),
        ("simulate --discrete", vec!["simulate", &p, "--discrete"]),
    ] {
        let line = invalid_input_line(&hinf(&args), what);
        assert!(line.contains("prewarp = 100"), "{what}: {line}");
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn failing_to_write_an_output_is_exit_1() {
    let dir = scratch("write");
    let good = dir.join("good.toml");
    std::fs::write(&good, GOOD).unwrap();
    let good = good.to_str().unwrap();
    // Outputs under a regular file cannot be created.
    let file = dir.join("a-file");
    std::fs::write(&file, "").unwrap();
    let under = file.join("sub");
    let under = under.to_str().unwrap();
    let csv = file.join("run.csv");
    for (what, args) in [
        ("codegen", vec!["codegen", good, "--out", under]),
        (
            "simulate --csv",
            vec!["simulate", good, "--csv", csv.to_str().unwrap()],
        ),
        ("figures", vec!["figures", "--out", under]),
    ] {
        let out = hinf(&args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{what}: {err}");
        assert!(err.contains("a-file"), "{what}: {err}");
    }
    std::fs::remove_dir_all(&dir).ok();
}
