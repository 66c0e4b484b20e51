//! `hinf synth`: JSON keys, exports, exit statuses, one-line errors.

use std::process::Command;

use crate::run_hinf::hinf_in_package as hinf;

fn design(name: &str) -> String {
    format!("{}/../designs/{name}.toml", env!("CARGO_MANIFEST_DIR"))
}

fn temp_file(tag: &str, text: &str) -> std::path::PathBuf {
    let p = std::env::temp_dir().join(format!("hinf-synth-cli-{}-{tag}.toml", std::process::id()));
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn json_is_one_object_with_the_issue_keys() {
    let out = hinf(&["synth", &design("fig5-k50"), "--json"]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    let v: serde_json::Value = serde_json::from_str(text.trim()).unwrap();
    assert_eq!(v["name"], "fig5-k50");
    assert_eq!(v["scenario"], "neglect");
    assert_eq!(v["generic"], true);
    let lambda = v["lambda"].as_f64().unwrap();
    assert!((lambda - 7.84496312).abs() < 1e-7 * 7.84496312);
    assert!(v["lambda_lo"].as_f64().unwrap() <= lambda);
    assert!(lambda <= v["lambda_hi"].as_f64().unwrap());
    let den: Vec<f64> = serde_json::from_value(v["controller"]["den"].clone()).unwrap();
    let num: Vec<f64> = serde_json::from_value(v["controller"]["num"].clone()).unwrap();
    assert_eq!((num.len(), den.len()), (3, 4));
    assert_eq!(den[3], 0.0, "integral action: den ends in s");
    assert!(v["cancelled_roots"].as_array().unwrap().is_empty());
    for p in v["closed_loop_poles"].as_array().unwrap() {
        assert!(p[0].as_f64().unwrap() < 0.0);
    }
    let (min, max) = (
        v["equalizing"]["min"].as_f64().unwrap(),
        v["equalizing"]["max"].as_f64().unwrap(),
    );
    assert!(max - min <= 1e-8 * max);
}

/// Both exports carry the controller of `synth --json` (the scripts
/// themselves run in the `export_cli` tests).
#[test]
fn exports_carry_the_synthesised_controller() {
    /// serde_json reads a float to within an ulp (no float_roundtrip
    /// feature); the scripts' numbers are read exactly by `str::parse`.
    const JSON_READ_REL_TOL: f64 = 4.0 * f64::EPSILON;
    let out = hinf(&["synth", &design("fig6-k10"), "--json"]);
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for (tool, first) in [
        ("matlab", "% Design `fig6-k10`"),
        ("python", "#!/usr/bin/env python3"),
    ] {
        let out = hinf(&["synth", &design("fig6-k10"), "--export", tool]);
        assert_eq!(out.status.code(), Some(0), "{tool}");
        let text = String::from_utf8(out.stdout).unwrap();
        assert!(text.starts_with(first), "{tool}: {text}");
        for (key, json_key) in [("C0_NUM = ", "num"), ("C0_DEN = ", "den")] {
            let line = text
                .lines()
                .find_map(|l| l.strip_prefix(key))
                .unwrap_or_else(|| panic!("{tool}: {key}"));
            let got: Vec<f64> = line
                .trim_end_matches(';')
                .trim_matches(|c| c == '[' || c == ']')
                .split(", ")
                .map(|x| x.parse().unwrap())
                .collect();
            let want: Vec<f64> = serde_json::from_value(v["controller"][json_key].clone()).unwrap();
            assert_eq!(got.len(), want.len(), "{tool} {key}");
            for (g, w) in got.iter().zip(&want) {
                assert!(
                    (g - w).abs() <= JSON_READ_REL_TOL * w.abs(),
                    "{tool} {key}: {g} vs {w}"
                );
            }
        }
        assert!(text.matches("C0_DEN").count() >= 2, "{tool}: C0 is used");
    }
    // --pade-order needs --export and stays in 1..=12.
    for args in [
        vec!["--pade-order", "3"],
        vec!["--export", "python", "--pade-order", "13"],
    ] {
        let mut all = vec!["synth".to_string(), design("fig6-k10")];
        all.extend(args.iter().map(|a| a.to_string()));
        let refs: Vec<&str> = all.iter().map(String::as_str).collect();
        assert_eq!(hinf(&refs).status.code(), Some(2), "{args:?}");
    }
}

#[test]
fn summary_without_flags() {
    let out = hinf(&["synth", &design("fig5-k50")]);
    assert_eq!(out.status.code(), Some(0));
    assert!(String::from_utf8(out.stdout).unwrap().contains("lambda"));
}

#[test]
fn invalid_designs_exit_2_with_one_line() {
    let missing = hinf(&["synth", "/nonexistent/design.toml"]);
    let bad_toml = temp_file("syntax", "name = \"x\"\n[plant\n");
    let hidden = temp_file(
        "hidden",
        "name = \"h\"\n[plant]\nnum = [1.0, 1.0]\nden = [1.0, 3.0, 2.0]\ndelay = 1.0\n\
         [weights]\ns_num = [1.0]\ns_den = [1.0, 0.0]\nm_num = [5.0, 0.0]\nm_den = [1.0]\n\
         [design]\nscenario = \"neglect\"\n",
    );
    for (out, what) in [
        (missing, "cannot read"),
        (hinf(&["synth", bad_toml.to_str().unwrap()]), "TOML syntax"),
        (
            hinf(&["synth", hidden.to_str().unwrap(), "--json"]),
            "common root",
        ),
    ] {
        assert_eq!(out.status.code(), Some(2));
        let err = String::from_utf8(out.stderr).unwrap();
        assert_eq!(err.trim_end().lines().count(), 1, "{err}");
        assert!(err.contains(what), "{err}");
        assert!(out.stdout.is_empty());
    }
    let _ = std::fs::remove_file(bad_toml);
    let _ = std::fs::remove_file(hidden);
}

#[test]
fn a_closed_stdout_pipe_ends_the_command_quietly() {
    use std::os::unix::process::ExitStatusExt;
    use std::process::Stdio;
    let mut child = Command::new(env!("CARGO_BIN_EXE_hinf"))
        .args(["synth", &design("fig5-k50"), "--json"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("run hinf");
    // Close the read end before hinf has synthesised anything: its first
    // write then meets a closed pipe.
    drop(child.stdout.take());
    let out = child.wait_with_output().expect("hinf ends");
    assert!(
        out.stderr.is_empty(),
        "no message: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    // Ended by SIGPIPE (what `| head` expects), or exit 0 had the write won
    // the race; never the panic's 101.
    assert!(
        out.status.signal() == Some(libc::SIGPIPE) || out.status.success(),
        "{:?}",
        out.status
    );
}
