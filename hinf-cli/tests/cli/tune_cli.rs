//! `hinf tune` as a design tool: `--out` writes a design that synthesises to
//! the tuned λ, an existing file needs `--force`, `--margin` outside (0, 1]
//! is refused, a zero delay bound needs no tuning, and the JSON speaks the
//! vocabulary of `analyze` (`delay_bound`, `certificate`, `step`).

use crate::run_hinf::{hinf, json, scratch_dir};
use std::path::{Path, PathBuf};
use std::process::Output;

/// A fresh directory for one test.
fn temp_dir(tag: &str) -> PathBuf {
    scratch_dir("tune-cli", tag)
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// The written design parses back and synthesises to the λ tune reported,
/// bit for bit (the file is `to_toml` of the tuned design, which round-trips
/// exactly); analyze of the file gives tune's certificate, delay margin and
/// step metrics.
#[test]
fn tune_out_writes_the_tuned_design() {
    let dir = temp_dir("out");
    for (design, form) in [
        ("designs/smith-k0.5.toml", "paper"),
        ("designs/fig5-k50.toml", "tight"),
        ("designs/fig6-k10.toml", "paper"),
    ] {
        let out = dir.join(format!("{}.toml", form));
        let _ = std::fs::remove_file(&out);
        let t = json(&[
            "tune",
            design,
            "--certificate",
            form,
            "--out",
            s(&out),
            "--json",
        ]);
        let original = json(&["synth", design, "--json"])["name"].clone();
        let tuned_name = format!("{}-tuned", original.as_str().unwrap());
        assert_eq!(t["name"], original, "{design}");
        assert_eq!(t["out"]["name"], tuned_name.as_str(), "{design}");
        assert_eq!(t["out"]["path"], s(&out));
        let syn = json(&["synth", s(&out), "--json"]);
        assert_eq!(syn["name"], tuned_name.as_str());
        assert_eq!(
            syn["lambda"], t["lambda"],
            "{design}: λ of the written file"
        );
        let a = json(&["analyze", s(&out), "--json"]);
        assert_eq!(a["certificates"][form], t["certificate"], "{design}");
        assert_eq!(a["delay_margin"], t["delay_margin"], "{design}");
        assert_eq!(a["stable_with_true_delay"], t["stable_with_true_delay"]);
        assert_eq!(a["step"], t["step"], "{design}");
        // The weight is k times the file's.
        let k = t["k"].as_f64().unwrap();
        let m_num: Vec<f64> = serde_json::from_value(t["m_num"].clone()).unwrap();
        let text = std::fs::read_to_string(
            Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("..")
                .join(design),
        )
        .unwrap();
        let line = text.lines().find(|l| l.starts_with("m_num")).unwrap();
        let file_num: Vec<f64> =
            serde_json::from_str(line.split('=').nth(1).unwrap().trim()).unwrap();
        // serde_json reads floats to within an ulp (without its
        // float_roundtrip feature): k and m_num are each 1 ulp off at most.
        const JSON_READ_REL_TOL: f64 = 4.0 * f64::EPSILON;
        for (a, b) in m_num.iter().zip(&file_num) {
            assert!(
                (a - k * b).abs() <= JSON_READ_REL_TOL * a.abs(),
                "{design}: {a} against {k}·{b}"
            );
        }
    }
    std::fs::remove_dir_all(&dir).ok();
}

/// A weight given by its form is written back in its form, its k scaled.
#[test]
fn tune_out_keeps_the_weight_form() {
    let dir = temp_dir("form");
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../designs/fig6-k10.toml"
    ))
    .unwrap()
    .replace(
        "m_num = [10.471975511965978, 10.0]\nm_den = [1.0]",
        "m = { form = \"pade\", k = 10.0 }",
    );
    assert!(text.contains("form = \"pade\""));
    let file = dir.join("fig6-form.toml");
    std::fs::write(&file, text).unwrap();
    let out = dir.join("tuned.toml");
    let t = json(&["tune", s(&file), "--out", s(&out), "--json"]);
    let k = t["k"].as_f64().unwrap();
    assert_eq!(t["m_weight"]["form"], "pade");
    /// serde_json reads floats to within an ulp (see above).
    const JSON_READ_REL_TOL: f64 = 4.0 * f64::EPSILON;
    let m_k = t["m_weight"]["k"].as_f64().unwrap();
    assert!(
        (m_k - 10.0 * k).abs() <= JSON_READ_REL_TOL * m_k,
        "{m_k} against 10·{k}"
    );
    let written = std::fs::read_to_string(&out).unwrap();
    let line = written.lines().find(|l| l.starts_with("m = ")).unwrap();
    assert!(line.starts_with("m = { form = \"pade\", k = "), "{written}");
    let written_k: f64 = line
        .trim_start_matches("m = { form = \"pade\", k = ")
        .trim_end_matches(" }")
        .parse()
        .unwrap();
    assert!((written_k - m_k).abs() <= JSON_READ_REL_TOL * m_k, "{line}");
    assert!(!written.contains("m_num"), "{written}");
    assert_eq!(json(&["synth", s(&out), "--json"])["lambda"], t["lambda"]);
    std::fs::remove_dir_all(&dir).ok();
}

/// `--out` never overwrites an existing file without `--force` (exit 2,
/// naming the file, the file untouched); with `--force` it does.
#[test]
fn tune_out_refuses_an_existing_file_without_force() {
    let dir = temp_dir("force");
    let out = dir.join("exists.toml");
    std::fs::write(&out, "keep me\n").unwrap();
    let o = hinf(&["tune", "designs/smith-k0.5.toml", "--out", s(&out)]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(e.contains(s(&out)) && e.contains("--force"), "{e}");
    assert_eq!(e.trim_end().lines().count(), 1, "{e}");
    assert_eq!(std::fs::read_to_string(&out).unwrap(), "keep me\n");
    let o = hinf(&[
        "tune",
        "designs/smith-k0.5.toml",
        "--out",
        s(&out),
        "--force",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let written = std::fs::read_to_string(&out).unwrap();
    assert!(written.contains("name = \"smith-k0.5-tuned\""), "{written}");
    std::fs::remove_dir_all(&dir).ok();
}

/// `--margin` outside (0, 1] is invalid input (exit 2, the range named):
/// a certificate margin of 1 or more proves nothing (`--margin 1.5` used to
/// return a loop with no delay margin, silently).
#[test]
fn tune_refuses_a_margin_outside_zero_to_one() {
    for bad in ["1.5", "0", "-0.5", "NaN", "inf", "1.0000001"] {
        let o = hinf(&["tune", "designs/fig5-k50.toml", &format!("--margin={bad}")]);
        assert_eq!(o.status.code(), Some(2), "{bad}: {}", stderr(&o));
        assert!(stderr(&o).contains("(0, 1]"), "{bad}: {}", stderr(&o));
        assert!(o.stdout.is_empty(), "{bad}");
    }
    let half = json(&["tune", "designs/fig5-k50.toml", "--margin", "0.5", "--json"]);
    assert!(half["margin"].as_f64().unwrap() < 0.5);
    let one = json(&["tune", "designs/fig5-k50.toml", "--json"]);
    assert!(
        half["k"].as_f64().unwrap() > one["k"].as_f64().unwrap(),
        "more robustness asks for a larger M weight"
    );
}

/// K = 0 (the Smith predictor's model delay equal to the plant's, no
/// delay_bound): no tuning is needed, said with the reason, exit 0, and
/// `--json` says so in `tuning_needed`; nothing is written.
#[test]
fn tune_with_a_zero_delay_bound_says_no_tuning_is_needed() {
    let dir = temp_dir("k0");
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../designs/smith-k0.5.toml"
    ))
    .unwrap()
    .replace("model_delay = 3.5", "model_delay = 3.0")
    .lines()
    .filter(|l| !l.starts_with("delay_bound"))
    .collect::<Vec<_>>()
    .join("\n");
    let file = dir.join("k0.toml");
    std::fs::write(&file, text).unwrap();
    let out = dir.join("never.toml");
    let o = hinf(&["tune", s(&file), "--out", s(&out)]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let text = String::from_utf8(o.stdout).unwrap();
    assert!(
        text.contains("no tuning is needed") && text.contains("delay_bound"),
        "{text}"
    );
    assert!(!out.exists(), "nothing is written");
    let v = json(&["tune", s(&file), "--json"]);
    assert_eq!(v["tuning_needed"], false, "{v}");
    assert_eq!(v["delay_bound"], 0.0);
    assert!(v["reason"].as_str().unwrap().contains("model_delay"), "{v}");
    assert_eq!(
        json(&["tune", "designs/smith-k0.5.toml", "--json"])["tuning_needed"],
        true
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// Every key of `v` at every depth, dotted.
fn keys(v: &serde_json::Value, at: &str, into: &mut Vec<String>) {
    if let Some(o) = v.as_object() {
        for (k, x) in o {
            let path = if at.is_empty() {
                k.clone()
            } else {
                format!("{at}.{k}")
            };
            into.push(path.clone());
            keys(x, &path, into);
        }
    }
}

/// The delay bound is `delay_bound` everywhere (tune's `certificate.bound.k`
/// was K), and tune's certificate has the keys of analyze's; the only `k`
/// left is tune's scale factor.
#[test]
fn tune_and_analyze_call_the_delay_bound_delay_bound() {
    for file in [
        "designs/smith-k0.5.toml",
        "designs/fig5-k50.toml",
        "designs/fig6-k10.toml",
    ] {
        let t = json(&["tune", file, "--json"]);
        let a = json(&["analyze", file, "--json"]);
        let mut tk = Vec::new();
        keys(&t, "", &mut tk);
        let mut ak = Vec::new();
        keys(&a, "", &mut ak);
        for k in tk.iter().chain(&ak) {
            assert!(
                !(k.starts_with("certificate") && k.ends_with(".k")),
                "{file}: `{k}`: the delay bound is `delay_bound`"
            );
        }
        assert!(t["k"].is_f64(), "tune's scale factor stays `k`");
        let mut cert_t = Vec::new();
        keys(&t["certificate"], "", &mut cert_t);
        let mut cert_a = Vec::new();
        keys(&a["certificates"]["paper"], "", &mut cert_a);
        assert_eq!(cert_t, cert_a, "{file}: one certificate vocabulary");
        let k = t["certificate"]["delay_bound"].as_f64().unwrap();
        assert!(k > 0.0, "{file}");
        if let Some(b) = t["certificate"]["bound"]["delay_bound"].as_f64() {
            assert_eq!(b, k, "{file}: the bound's K is the certificate's");
        }
    }
}

/// tune prints the tuned design's Ms and step metrics beside the
/// certificate, in text and JSON.
#[test]
fn tune_reports_ms_and_the_step_of_the_tuned_design() {
    let o = hinf(&["tune", "designs/smith-k0.5.toml"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8(o.stdout).unwrap();
    for label in ["Ms ", "overshoot", "settling (2 %)", "true delay    stable"] {
        assert!(text.contains(label), "{label}: {text}");
    }
    let v = json(&["tune", "designs/smith-k0.5.toml", "--json"]);
    assert!(v["ms"].as_f64().unwrap() > 1.0, "{v}");
    assert!(v["ms_omega"].as_f64().unwrap() > 0.0, "{v}");
    assert!(v["step"]["overshoot_pct"].is_f64(), "{v}");
    assert_eq!(v["step"]["diverged"], false);
}
