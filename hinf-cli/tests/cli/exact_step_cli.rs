//! The exact design's step response, figures and tuning through the binary:
//! `figures FILE` draws the five figures of an exact design with the numbers
//! of `analyze` and `simulate`, and `tune` tunes its M weight against its
//! delay-error certificate, which `analyze` of the tuned file confirms.

use std::path::PathBuf;
use std::process::{Command, Output};

fn hinf(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_hinf"))
        .args(args)
        .output()
        .expect("run hinf")
}

fn ok(args: &[&str]) -> Output {
    let out = hinf(args);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

fn json(args: &[&str]) -> serde_json::Value {
    serde_json::from_slice(&ok(args).stdout).unwrap()
}

fn repo_design() -> String {
    format!("{}/../designs/fig5-exact.toml", env!("CARGO_MANIFEST_DIR"))
}

fn scratch(tag: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("hinf-exact-step-{}-{tag}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// A CSV line's fields (plain numbers or quoted labels).
fn fields(line: &str) -> Vec<String> {
    let (mut out, mut field, mut quoted) = (Vec::new(), String::new(), false);
    for c in line.chars() {
        match (c, quoted) {
            ('"', _) => quoted = !quoted,
            (',', false) => out.push(std::mem::take(&mut field)),
            (c, _) => field.push(c),
        }
    }
    out.push(field);
    out
}

/// Two evaluations of the same numbers (the figure's CSV, `simulate --csv`)
/// agree to the CSV's printing (shortest round-trip f64): exactly, less a
/// rounding allowance.
const SAME_VALUE: f64 = 1e-12;

#[test]
fn figures_draw_an_exact_design_with_the_numbers_of_analyze_and_simulate() {
    let dir = scratch("figures");
    let d = repo_design();
    ok(&["figures", &d, "--out", dir.to_str().unwrap()]);
    for fig in ["bode", "sensitivities", "certificates", "nyquist", "step"] {
        for ext in ["svg", "csv"] {
            let p = dir.join(format!("fig5-exact-{fig}.{ext}"));
            assert!(p.is_file(), "{}", p.display());
        }
    }
    // The step figure's continuous series is `simulate`'s run, subsampled.
    let sim_csv = dir.join("sim.csv");
    ok(&["simulate", &d, "--csv", sim_csv.to_str().unwrap()]);
    let sim: Vec<(f64, f64)> = std::fs::read_to_string(&sim_csv)
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| {
            let f = fields(l);
            (f[0].parse().unwrap(), f[2].parse().unwrap())
        })
        .collect();
    let dt = sim[1].0 - sim[0].0;
    let step = std::fs::read_to_string(dir.join("fig5-exact-step.csv")).unwrap();
    let (mut continuous, mut deployed) = (0, 0);
    for l in step.lines().skip(1) {
        let f = fields(l);
        let (t, y): (f64, f64) = (f[1].parse().unwrap(), f[2].parse().unwrap());
        if f[0].starts_with("continuous") {
            let (ts, ys) = sim[(t / dt).round() as usize];
            assert!(
                (ts - t).abs() <= SAME_VALUE && (ys - y).abs() <= SAME_VALUE,
                "t = {t}"
            );
            continuous += 1;
        } else if f[0].starts_with("deployed") {
            deployed += 1;
        }
    }
    assert!(
        continuous > 100 && deployed > 100,
        "{continuous}, {deployed}"
    );
    // The figure's certificate curve stays below analyze's refined margin,
    // which is its supremum.
    let a = json(&["analyze", &d, "--json"]);
    let margin = a["certificates"]["paper"]["margin"].as_f64().unwrap();
    let certs = std::fs::read_to_string(dir.join("fig5-exact-certificates.csv")).unwrap();
    let drawn = certs
        .lines()
        .skip(1)
        .map(|l| fields(l)[1].parse::<f64>().unwrap())
        .fold(0.0, f64::max);
    assert!(
        drawn <= margin * (1.0 + SAME_VALUE) && drawn >= 0.5 * margin,
        "drawn {drawn}, analyze {margin}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn tune_tunes_an_exact_design_against_its_delay_error_certificate() {
    let dir = scratch("tune");
    let out = dir.join("tuned.toml");
    let t = json(&[
        "tune",
        &repo_design(),
        "--json",
        "--out",
        out.to_str().unwrap(),
    ]);
    let (k, k_fail) = (t["k"].as_f64().unwrap(), t["k_fail"].as_f64().unwrap());
    let margin = t["margin"].as_f64().unwrap();
    assert!(margin < 1.0 && k_fail < k, "{t}");
    assert_eq!(t["certificate"]["kind"], "exact");
    // The scan's failing end fails.
    let scan = t["scan"].as_array().unwrap();
    let at_fail = scan
        .iter()
        .find(|s| s["k"].as_f64().unwrap() == k_fail)
        .expect("k_fail in the scan");
    assert!(at_fail["margin"].as_f64().unwrap() >= 1.0, "{at_fail}");
    // analyze of the written design gives the same certificate, passing,
    // and its λ is its γ_exact.
    let a = json(&["analyze", out.to_str().unwrap(), "--json"]);
    let c = &a["certificates"]["paper"];
    assert_eq!(c["holds"], true);
    let m = c["margin"].as_f64().unwrap();
    assert!((m - margin).abs() <= SAME_VALUE * margin, "{m} vs {margin}");
    let gamma = a["gamma_exact"].as_f64().unwrap();
    let lambda = t["lambda"].as_f64().unwrap();
    assert!(
        (gamma - lambda).abs() <= SAME_VALUE * gamma,
        "{gamma} vs {lambda}"
    );
    assert_eq!(t["stable_with_true_delay"], true);
    assert_eq!(t["step"]["settled"], true, "{t}");
    std::fs::remove_dir_all(&dir).ok();
}
