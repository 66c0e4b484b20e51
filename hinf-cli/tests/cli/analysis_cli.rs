//! `hinf analyze`, `tune`, `simulate` and `figures` through the binary.

use crate::run_hinf::{hinf, json};

#[test]
fn analyze_json_has_the_issue_keys() {
    let v = json(&["analyze", "designs/fig5-k50.toml", "--json"]);
    let c = &v["certificates"]["paper"];
    assert_eq!(c["kind"], "neglect");
    for k in ["holds", "margin", "worst_omega", "k1", "k2"] {
        assert!(c.get(k).is_some(), "certificate.{k}");
    }
    for k in ["holds", "margin", "worst_omega"] {
        assert!(
            v["certificates"]["tight"].get(k).is_some(),
            "certificates.tight.{k}"
        );
    }
    assert_eq!(v["stable_with_true_delay"], true);
    assert!(v["delay_margin"].as_f64().unwrap() > 3.0);
    assert!(v["model_delay_range"].is_null());
    for k in [
        "overshoot_pct",
        "settling_time_2pct",
        "iae",
        "steady_state_error",
        "diverged",
    ] {
        assert!(v["step"].get(k).is_some(), "step.{k}");
    }
    let s = json(&["analyze", "designs/smith-k0.5.toml", "--json"]);
    let r = &s["model_delay_range"];
    assert!(r["lo"].as_f64().unwrap() < 3.5 && r["hi"].as_f64().unwrap() > 3.5);
    assert!(
        r["hi"].as_f64().unwrap() < 4.5,
        "T2 = 4.5 s is unstable for 0.5·s"
    );
    let p = json(&["analyze", "designs/fig6-k10.toml", "--json"]);
    let paper = &p["certificates"]["paper"];
    assert!(paper["k1"].is_f64() && paper["k2"].is_f64());
}

#[test]
fn invalid_designs_exit_2() {
    let dir = std::env::temp_dir().join(format!("hinf-analysis-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bad = dir.join("bad.toml");
    // A complete design whose only fault is a negative delay.
    let good = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../designs/fig5-k50.toml"
    ))
    .unwrap();
    std::fs::write(&bad, good.replace("delay = 3.0", "delay = -1.0")).unwrap();
    for cmd in ["analyze", "tune", "simulate"] {
        let out = hinf(&[cmd, bad.to_str().unwrap()]);
        assert_eq!(
            out.status.code(),
            Some(2),
            "{cmd}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn tune_json_keys() {
    let v = json(&["tune", "designs/smith-k0.5.toml", "--json"]);
    for k in ["k", "lambda", "margin", "delay_margin"] {
        assert!(v[k].is_f64(), "{k}: {v}");
    }
    assert!(v["margin"].as_f64().unwrap() < 1.0);
}

#[test]
fn simulate_json_and_csv() {
    let dir = std::env::temp_dir().join(format!("hinf-sim-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let csv = dir.join("run.csv");
    let v = json(&[
        "simulate",
        "designs/fig5-k50.toml",
        "--json",
        "--csv",
        csv.to_str().unwrap(),
    ]);
    assert_eq!(v["step"]["diverged"], false);
    let text = std::fs::read_to_string(&csv).unwrap();
    assert!(text.starts_with("t,r,y,u\n"));
    // 60 s at 1 ms: 60001 samples and the header.
    assert_eq!(text.lines().count(), 60_002);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn figures_write_svg_and_csv() {
    let dir = std::env::temp_dir().join(format!("hinf-figures-cli-{}", std::process::id()));
    let out = hinf(&["figures", "--out", dir.to_str().unwrap()]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for stem in [
        "fig5",
        "fig6",
        "fig7",
        "fig8",
        "bound-neglect",
        "bound-pade",
        "bound-smith",
    ] {
        let svg = std::fs::read_to_string(dir.join(format!("{stem}.svg"))).unwrap();
        assert!(
            svg.contains("<svg") && svg.contains("Fig") | svg.contains("|T"),
            "{stem}"
        );
        assert!(dir.join(format!("{stem}.csv")).exists(), "{stem}.csv");
    }
    std::fs::remove_dir_all(&dir).ok();
}

/// The deployed discrete law (Tustin at 50 ms, quantised, controller-core's
/// runtime) tracks the continuous loop: same stability, overshoot within a
/// couple of percentage points (the sampling adds a 25 ms lag).
#[test]
fn discrete_simulation_tracks_the_continuous_one() {
    /// Overshoot difference allowed, percentage points: the sampled law lags
    /// by about half a sample (25 ms), a few tenths of a degree at the
    /// crossovers (0.13 and 1.4 rad/s); the gaps seen are 0.2 to 0.6 points.
    const OVERSHOOT_GAP_PCT: f64 = 2.0;
    for f in ["designs/fig5-k50.toml", "designs/smith-k0.5.toml"] {
        let c = json(&["simulate", f, "--json"]);
        let d = json(&["simulate", f, "--json", "--discrete"]);
        assert_eq!(d["controller"], "discrete");
        assert_eq!(c["step"]["diverged"], d["step"]["diverged"]);
        let (oc, od) = (
            c["step"]["overshoot_pct"].as_f64().unwrap(),
            d["step"]["overshoot_pct"].as_f64().unwrap(),
        );
        assert!((oc - od).abs() < OVERSHOOT_GAP_PCT, "{f}: {oc} vs {od}");
    }
}

/// One vocabulary across the commands: the design name is `name`, the step
/// metrics are `step`, and the certificates are `{"paper": …, "tight": …}`
/// wherever they appear.
#[test]
fn every_json_output_speaks_one_vocabulary() {
    let file = "designs/smith-k0.5.toml";
    for args in [
        vec!["synth", file, "--json"],
        vec!["analyze", file, "--json"],
        vec!["tune", file, "--json"],
        vec!["simulate", file, "--json"],
        vec!["simulate", file, "--json", "--discrete"],
    ] {
        let v = json(&args);
        assert_eq!(v["name"], "smith-k0.5", "{args:?}: {v}");
        assert!(v.get("design").is_none(), "{args:?}: `design` is `name`");
        assert!(v.get("metrics").is_none(), "{args:?}: `metrics` is `step`");
    }
    for args in [
        vec!["analyze", file, "--json"],
        vec!["simulate", file, "--json"],
    ] {
        let v = json(&args);
        assert!(v["step"]["overshoot_pct"].is_f64(), "{args:?}: {v}");
    }
    let a = json(&["analyze", file, "--json"]);
    let out = std::env::temp_dir().join(format!("hinf-vocab-{}", std::process::id()));
    let g = hinf(&["codegen", file, "--out", out.to_str().unwrap()]);
    assert!(g.status.success(), "{}", String::from_utf8_lossy(&g.stderr));
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("smith-k0.5.report.json")).unwrap())
            .unwrap();
    assert_eq!(report["name"], "smith-k0.5");
    for v in [&a, &report] {
        for form in ["paper", "tight"] {
            let c = &v["certificates"][form];
            assert!(
                c["holds"].is_boolean() && c["margin"].is_f64(),
                "{form}: {v}"
            );
        }
    }
    let _ = std::fs::remove_dir_all(&out);
}

/// `analyze` reports Ms, the gain and the phase margin beside the delay
/// margin, and for smith the true-delay range around the real delay.
#[test]
fn analyze_reports_ms_and_the_gain_and_phase_margins() {
    for f in ["designs/fig5-k50.toml", "designs/smith-robust.toml"] {
        let v = json(&["analyze", f, "--json"]);
        assert!(v["ms"].as_f64().unwrap() >= 1.0, "{f}: {}", v["ms"]);
        assert!(v["ms_omega"].as_f64().unwrap() > 0.0);
        let gm = v["gain_margin"].as_f64().unwrap();
        let db = v["gain_margin_db"].as_f64().unwrap();
        assert!(gm > 1.0 && (db - 20.0 * gm.log10()).abs() < 1e-9, "{f}");
        let pm = v["phase_margin"].as_f64().unwrap();
        assert!(pm > 0.0 && pm < 180.0, "{f}: {pm}");
        assert!(v["phase_margin_omega"].as_f64().unwrap() > 0.0);
        let text = String::from_utf8(hinf(&["analyze", f]).stdout).unwrap();
        for label in ["Ms ", "gain margin ", "phase margin ", "delay margin "] {
            assert!(
                text.lines().any(|l| l.starts_with(label)),
                "{f}: {label}\n{text}"
            );
        }
    }
    let s = json(&["analyze", "designs/smith-k0.5.toml", "--json"]);
    let r = &s["true_delay_range"];
    let (lo, hi) = (r["lo"].as_f64().unwrap(), r["hi"].as_f64().unwrap());
    assert!(lo < 3.0 && 3.0 < hi, "{r}");
    // The upper edge is the real delay plus the delay margin.
    let dm = s["delay_margin"].as_f64().unwrap();
    assert!((hi - (3.0 + dm)).abs() < 1e-5, "{hi} vs 3 + {dm}");
    assert!(json(&["analyze", "designs/fig5-k50.toml", "--json"])["true_delay_range"].is_null());
}

/// An unstable loop (smith-k0.5 with the model delay 4.5 s, the paper's
/// Figure 7) shows `n/a (unstable)` and `null`, never a margin of 0.
#[test]
fn an_unstable_loop_shows_no_margins() {
    let dir = std::env::temp_dir().join(format!("hinf-unstable-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../designs/smith-k0.5.toml"
    ))
    .unwrap()
    .replace("model_delay = 3.5", "model_delay = 4.5");
    let f = dir.join("unstable.toml");
    std::fs::write(&f, text).unwrap();
    let f = f.to_str().unwrap();
    let v = json(&["analyze", f, "--json"]);
    assert_eq!(v["stable_with_true_delay"], false);
    for k in [
        "ms",
        "gain_margin",
        "phase_margin",
        "delay_margin",
        "true_delay_range",
    ] {
        assert!(v[k].is_null(), "{k}: {}", v[k]);
    }
    let out = hinf(&["analyze", f]);
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    for label in [
        "Ms ",
        "gain margin ",
        "phase margin ",
        "delay margin ",
        "true delay range ",
    ] {
        let line = text.lines().find(|l| l.starts_with(label)).unwrap();
        assert!(line.ends_with("n/a (unstable)"), "{line}");
    }
    assert!(!text.contains("0.0000 s"), "{text}");
    std::fs::remove_dir_all(dir).ok();
}
