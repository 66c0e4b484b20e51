//! Hostile design files and blobs, run through the released binary as an
//! attacker would: a design name is a plain name (it can neither leave
//! `--out` nor put lines into generated code), every size a design sets is
//! bounded at the stage that uses it with a typed error (exit 2) naming the
//! condition and its limit, and a blob file is measured before it is read.
//!
//! Before these bounds, the same inputs panicked (capacity overflow), aborted
//! (an 8 PB or 80 GB allocation), spun for ever, took minutes or wrote outside
//! `--out`: each test here failed on that code.

use crate::run_hinf::scratch_dir;
use controller_core::blob::MAX_BLOB_LEN;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::mpsc;
use std::time::Duration;

/// How long one command may take before the test kills it and fails. A guard
/// only, not a measurement: every refusal here takes milliseconds (a debug
/// build included), while the old code took from 38 s to for ever on these
/// inputs.
const GUARD: Duration = Duration::from_secs(60);

/// Run `hinf` with `args`; kill it and fail the test after [`GUARD`].
fn hinf(args: &[&str]) -> Output {
    let child = Command::new(env!("CARGO_BIN_EXE_hinf"))
        .args(args)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("start hinf");
    let pid = child.id();
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        let _ = tx.send(child.wait_with_output());
    });
    match rx.recv_timeout(GUARD) {
        Ok(out) => out.expect("wait for hinf"),
        Err(_) => {
            let _ = Command::new("kill")
                .args(["-KILL", &pid.to_string()])
                .status();
            panic!("hinf {args:?} still ran after {GUARD:?}");
        }
    }
}

/// A valid design (the paper's plant, neglect), one key per line.
const GOOD: &str = "name = \"b\"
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
    scratch_dir("bounds-cli", tag)
}

/// GOOD with each `(from, to)` replaced, written to `dir/file`; its path.
fn design(dir: &Path, file: &str, edits: &[(&str, &str)]) -> String {
    let mut text = GOOD.to_string();
    for (from, to) in edits {
        assert!(text.contains(from), "{from}");
        text = text.replacen(from, to, 1);
    }
    let p = dir.join(file);
    std::fs::write(&p, text).unwrap();
    p.to_str().unwrap().to_string()
}

/// Exit status 2 with one line on stderr that contains every `needle`; the line.
fn refused(out: &Output, what: &str, needles: &[&str]) -> String {
    let err = String::from_utf8_lossy(&out.stderr).trim_end().to_string();
    assert_eq!(out.status.code(), Some(2), "{what}: {err}");
    assert_eq!(err.lines().count(), 1, "{what}: {err}");
    for n in needles {
        assert!(err.contains(n), "{what}: `{n}` not in: {err}");
    }
    err
}

/// Exit status 0.
fn accepted(out: &Output, what: &str) {
    assert!(
        out.status.success(),
        "{what}: {:?} {}",
        out.status.code(),
        String::from_utf8_lossy(&out.stderr)
    );
}

/// Every file under `dir`, recursively.
fn files_under(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            out.extend(files_under(&p));
        } else {
            out.push(p);
        }
    }
    out
}

#[test]
fn a_name_that_is_a_path_is_refused_and_nothing_is_written() {
    let dir = scratch("path-name");
    let p = design(
        &dir,
        "esc.toml",
        &[("name = \"b\"", "name = \"../escaped\"")],
    );
    let out = dir.join("out").join("sub");
    let o = hinf(&["codegen", &p, "--out", out.to_str().unwrap()]);
    refused(&o, "../escaped", &["`name`", "\"../escaped\"", "'/'"]);
    // The old code wrote out/escaped.{rs,bin,report.json}, beside --out.
    assert_eq!(files_under(&dir), vec![dir.join("esc.toml")]);
    assert!(!dir.join("out").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_name_with_a_newline_is_refused() {
    let dir = scratch("newline-name");
    // A TOML basic string: the name holds two line breaks and a Rust item.
    let p = design(
        &dir,
        "nl.toml",
        &[("name = \"b\"", "name = \"a\\npub fn evil() {}\\n//\"")],
    );
    let out = dir.join("out");
    let o = hinf(&["codegen", &p, "--out", out.to_str().unwrap()]);
    let line = refused(&o, "newline", &["`name`", "'\\n'"]);
    // The name is shown escaped, on the one line.
    assert!(line.contains("\"a\\npub fn evil() {}\\n//\""), "{line}");
    assert!(!out.exists());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn names_follow_the_alphabet_and_the_length() {
    let dir = scratch("names");
    let longest = "n".repeat(hinf::design::MAX_NAME_LEN);
    let too_long = "n".repeat(hinf::design::MAX_NAME_LEN + 1);
    for ok in ["smith-k0.5", "fig5_k50", "A.b-C_9", longest.as_str()] {
        let p = design(&dir, "ok.toml", &[("\"b\"", &format!("\"{ok}\""))]);
        accepted(&hinf(&["synth", &p]), ok);
    }
    for (bad, why) in [
        ("", "empty"),
        (".hidden", "start with `.`"),
        ("a..b", "contain `..`"),
        ("a/b", "'/'"),
        ("a b", "' '"),
        ("caf\u{e9}", "'é'"),
        ("x\u{202e}y", "'\\u{202e}'"),
        (too_long.as_str(), "above the limit of 64"),
    ] {
        let p = design(&dir, "bad.toml", &[("\"b\"", &format!("\"{bad}\""))]);
        refused(&hinf(&["synth", &p]), bad, &["`name`", why]);
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_delay_bound_of_1e300_is_refused_where_the_certificate_grid_is_sized() {
    let dir = scratch("delay-bound");
    let p = design(
        &dir,
        "k.toml",
        &[(
            "scenario = \"neglect\"\n",
            "scenario = \"neglect\"\ndelay_bound = 1e300\n",
        )],
    );
    // The certificates are sized by K: analyze and tune refuse it…
    for cmd in ["analyze", "tune"] {
        refused(
            &hinf(&[cmd, &p]),
            cmd,
            &[
                "K = 1e300 s",
                "above the limit of 1048576",
                "MAX_CERTIFICATE_GRID_POINTS",
            ],
        );
    }
    // …synth and the simulations do not use K; codegen deploys without the
    // certificates (its report says so). All of them panicked before.
    accepted(&hinf(&["synth", &p]), "synth");
    accepted(&hinf(&["simulate", &p]), "simulate");
    accepted(
        &hinf(&["simulate", "--discrete", &p]),
        "simulate --discrete",
    );
    let out = dir.join("out");
    accepted(
        &hinf(&["codegen", &p, "--out", out.to_str().unwrap()]),
        "codegen",
    );
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("b.report.json")).unwrap()).unwrap();
    assert!(
        report["certificates"].is_null(),
        "{}",
        report["certificates"]
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_run_of_1e12_s_is_refused_before_it_is_allocated() {
    let dir = scratch("t-end");
    let p = design(&dir, "t.toml", &[]);
    std::fs::write(&p, format!("{GOOD}[sim]\nt_end = 1e12\n")).unwrap();
    for args in [
        vec!["simulate", p.as_str()],
        vec!["analyze", p.as_str()],
        vec!["simulate", "--discrete", p.as_str()],
    ] {
        refused(
            &hinf(&args),
            &args.join(" "),
            &["t_end/dt = 1000000000000.0 s", "MAX_SIM_SAMPLES", "4194304"],
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_polynomial_of_100000_degrees_is_refused() {
    let dir = scratch("degree");
    let den = format!("den = [{}]", vec!["1.0"; 100_001].join(", "));
    let p = design(&dir, "d.toml", &[("den = [1.0, 3.0, 2.0]", &den)]);
    refused(
        &hinf(&["synth", &p]),
        "degree",
        &[
            "`plant.den` has degree 100000",
            "above the limit of 32",
            "MAX_POLY_DEGREE",
        ],
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn coefficients_spread_by_1e300_are_refused_instead_of_spinning() {
    let dir = scratch("range");
    let p = design(
        &dir,
        "r.toml",
        &[("den = [1.0, 3.0, 2.0]", "den = [1.0, 1e300, 2.0]")],
    );
    refused(
        &hinf(&["synth", &p]),
        "range",
        &["`plant.den`", "spread by 1.0e300", "MAX_COEFF_RANGE"],
    );
    // A spread of 1e8, a near-integrator (s + 1)(s + 1e-8), still synthesises.
    let p = design(
        &dir,
        "r.toml",
        &[("den = [1.0, 3.0, 2.0]", "den = [1.0, 1.00000001, 1e-8]")],
    );
    accepted(&hinf(&["synth", &p]), "spread 1e8");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_delay_of_1e6_s_is_refused_by_analyze_and_not_by_synth() {
    let dir = scratch("long-delay");
    let p = design(&dir, "l.toml", &[("delay = 3.0", "delay = 1e6")]);
    refused(
        &hinf(&["analyze", &p]),
        "analyze",
        &["delay of 1000000.0 s", "MAX_NYQUIST_GRID_POINTS"],
    );
    // The synthesis never looks at the delay of a neglect design.
    accepted(&hinf(&["synth", &p]), "synth");
    let _ = std::fs::remove_dir_all(&dir);
}

/// GOOD as a Smith design whose real and model delay are `delay` s.
fn smith(dir: &Path, file: &str, delay: &str, discrete: &str) -> String {
    let p = design(
        dir,
        file,
        &[
            ("delay = 3.0", &format!("delay = {delay}")),
            ("\"neglect\"", "\"smith\""),
        ],
    );
    let text = std::fs::read_to_string(&p).unwrap();
    std::fs::write(&p, format!("{text}{discrete}")).unwrap();
    p
}

#[test]
fn a_9000_s_smith_delay_is_refused_by_its_delay_line_first() {
    let dir = scratch("smith-9000");
    // Without [discrete]: synth needs no ts and accepts it; codegen's
    // default ts = 0.05 s makes 180 000 entries.
    let p = smith(&dir, "s.toml", "9000.0", "");
    accepted(&hinf(&["synth", &p]), "synth");
    let out = dir.join("out");
    refused(
        &hinf(&["codegen", &p, "--out", out.to_str().unwrap()]),
        "codegen",
        &[
            "needs 180000 delay-line entries",
            "limit of 59936",
            "MAX_DELAY_SAMPLES = 60000",
            "FIR_TAP_RESERVE = 64",
        ],
    );
    assert!(!out.exists());
    // At ts = 1 ms (9e6 samples, inside the sampled plant's own limit) the
    // old code ran the sampled loop check for 38 s before the set's
    // validation refused it.
    let p = smith(&dir, "s.toml", "9000.0", "[discrete]\nts = 0.001\n");
    for args in [
        vec!["codegen", p.as_str(), "--out", out.to_str().unwrap()],
        vec!["simulate", "--discrete", p.as_str()],
    ] {
        refused(
            &hinf(&args),
            &args.join(" "),
            &["needs 9000000 delay-line entries", "limit of 59936"],
        );
    }
    refused(
        &hinf(&["analyze", &p]),
        "analyze",
        &["delay of 9000.0 s", "MAX_NYQUIST_GRID_POINTS"],
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_smith_scan_of_quadratic_cost_is_refused_up_front() {
    let dir = scratch("smith-scan");
    // T1 = T2 = 30 s: the model-delay scan tests 6000 values of T2 on grids
    // of 50 000 points.
    let p = smith(&dir, "s.toml", "30.0", "");
    refused(
        &hinf(&["analyze", &p]),
        "analyze",
        &["model-delay scan", "MAX_MODEL_DELAY_SCAN_POINTS"],
    );
    // The paper's Smith designs are analysed.
    let paper = Path::new(env!("CARGO_MANIFEST_DIR")).join("../designs/smith-k0.5.toml");
    accepted(&hinf(&["analyze", paper.to_str().unwrap()]), "smith-k0.5");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_true_delay_of_nine_million_samples_is_refused_by_the_loop_check() {
    let dir = scratch("true-delay");
    let p = design(&dir, "n.toml", &[("delay = 3.0", "delay = 9000.0")]);
    let text = std::fs::read_to_string(&p).unwrap();
    std::fs::write(&p, format!("{text}[discrete]\nts = 0.001\n")).unwrap();
    let out = dir.join("out");
    refused(
        &hinf(&["codegen", &p, "--out", out.to_str().unwrap()]),
        "codegen",
        &["9000001 samples of delay", "MAX_CONTOUR_POINTS", "8388608"],
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn pade_orders_that_cannot_be_certified_are_invalid_input_naming_the_order() {
    let dir = scratch("pade");
    let fig = |file: &str, order: usize| {
        let text = std::fs::read_to_string(
            Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("../designs/{file}")),
        )
        .unwrap();
        // Keep the weights; the scenario becomes pade of the given order.
        let mut lines: Vec<String> = text
            .lines()
            .filter(|l| !l.starts_with("delay_bound") && !l.starts_with("pade_order"))
            .map(str::to_string)
            .collect();
        let at = lines
            .iter()
            .position(|l| l.starts_with("scenario"))
            .unwrap();
        lines[at] = format!("scenario = \"pade\"\npade_order = {order}");
        let p = dir.join(format!("{order}-{file}"));
        std::fs::write(&p, lines.join("\n")).unwrap();
        p.to_str().unwrap().to_string()
    };
    // fig5-k50's weights certify up to order 9, fig6-k10's up to 11 (measured).
    accepted(
        &hinf(&["synth", &fig("fig5-k50.toml", 9)]),
        "fig5-k50 N = 9",
    );
    accepted(
        &hinf(&["synth", &fig("fig6-k10.toml", 11)]),
        "fig6-k10 N = 11",
    );
    for (file, order) in [
        ("fig5-k50.toml", 10),
        ("fig5-k50.toml", 12),
        ("fig6-k10.toml", 12),
    ] {
        // Exit 1 (a numerical failure) before.
        refused(
            &hinf(&["synth", &fig(file, order)]),
            &format!("{file} N = {order}"),
            &[
                &format!("pade_order = {order} cannot be certified"),
                "not flat to 1e-8",
                "above order 9",
            ],
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_blob_file_is_measured_before_it_is_read() {
    let dir = scratch("blob-len");
    // A 100 MB file (sparse: no disk is used): refused by its length.
    let big = dir.join("big.bin");
    std::fs::File::create(&big)
        .unwrap()
        .set_len(100_000_000)
        .unwrap();
    refused(
        &hinf(&["inspect", big.to_str().unwrap()]),
        "100 MB",
        &[
            "100000000 bytes (not read)",
            &format!("MAX_BLOB_LEN = {MAX_BLOB_LEN}"),
        ],
    );
    // An endless input without a length: read up to one byte past the limit.
    // The old code read /dev/zero until memory ran out.
    let o = hinf(&["inspect", "/dev/zero", "--json"]);
    refused(
        &o,
        "/dev/zero",
        &[&format!("read stopped at {}", MAX_BLOB_LEN + 1)],
    );
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["valid"], false);
    assert_eq!(v["kind"], "TooLong");
    let _ = std::fs::remove_dir_all(&dir);
}

/// `simulate --discrete` of a run that diverges prints no settling time
/// beside `diverged true` (the issue saw `settling 3.050 s` there; the one
/// step-metrics implementation has fixed it, this guards it). Measurement
/// noise of σ = 1e4 puts |y| far above the divergence bound of 1e3.
#[test]
fn a_diverged_discrete_run_has_no_settling_time() {
    let dir = scratch("diverged");
    let p = design(&dir, "n.toml", &[]);
    std::fs::write(&p, format!("{GOOD}[sim]\nnoise_std = 1e4\n")).unwrap();
    let o = hinf(&["simulate", "--discrete", &p, "--json"]);
    accepted(&o, "simulate --discrete");
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["step"]["diverged"], true, "{v}");
    assert!(v["step"]["settling_time_2pct"].is_null(), "{v}");
    let o = hinf(&["simulate", "--discrete", &p]);
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("settling (2 %)     never"), "{text}");
    assert!(text.contains("diverged           true"), "{text}");
    let _ = std::fs::remove_dir_all(&dir);
}
