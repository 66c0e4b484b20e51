//! `scenario = "exact"` on the command line: `synth` (text, `--json`,
//! `--export`), `analyze`, `response`, and the typed refusals (a key of
//! another scenario, an integrating plant),
//! and the deploying verbs (codegen, inspect, response and simulate --discrete).

use crate::run_hinf::{hinf_in_package as hinf, scratch_dir, succeeded};
use std::path::{Path, PathBuf};
use std::process::Command;

fn ok_json(args: &[&str]) -> serde_json::Value {
    serde_json::from_slice(&succeeded(args, hinf(args))).unwrap()
}

fn repo_design() -> String {
    format!("{}/../designs/fig5-exact.toml", env!("CARGO_MANIFEST_DIR"))
}

fn scratch(tag: &str) -> PathBuf {
    scratch_dir("exact-cli", tag)
}

/// designs/fig5-exact.toml with `from` replaced by `to`, written into `dir`.
fn variant(dir: &Path, name: &str, from: &str, to: &str) -> String {
    let text = std::fs::read_to_string(repo_design()).unwrap();
    assert!(text.contains(from), "{from}");
    let p = dir.join(name);
    std::fs::write(&p, text.replacen(from, to, 1)).unwrap();
    p.display().to_string()
}

/// The target: the true cost equals γ_exact to 1e-6 relative.
const COST_REL: f64 = 1e-6;

/// r − y at the end of the design's run, for a unit step: a tenth of the 2 % settling
/// band (the loop has integral action; fig5-exact ends at 1.5e-5).
const SETTLED_ERROR: f64 = 2e-3;

#[test]
fn synth_json_describes_the_structure() {
    let v = ok_json(&["synth", &repo_design(), "--json"]);
    assert_eq!(v["name"], "fig5-exact");
    assert_eq!(v["scenario"], "exact");
    assert!(v.get("lambda").is_none(), "no λ of a model: {v}");
    let gamma = v["gamma_exact"].as_f64().unwrap();
    assert!(v["lambda_lo"].as_f64().unwrap() < gamma);
    assert!(gamma <= v["gamma_upper_bound"].as_f64().unwrap());
    for part in ["forward", "delayed_feedback"] {
        let num = v[part]["num"].as_array().unwrap();
        let den = v[part]["den"].as_array().unwrap();
        assert!(!den.is_empty() && num.len() <= den.len(), "{part}: proper");
    }
    let fm = &v["finite_memory"];
    let n = fm["b"].as_array().unwrap().len();
    assert!(n > 0);
    let a = fm["a"].as_array().unwrap();
    assert_eq!(a.len(), n);
    assert!(a.iter().all(|r| r.as_array().unwrap().len() == n));
    assert_eq!(fm["b_start"].as_array().unwrap().len(), n);
    assert_eq!(fm["c"].as_array().unwrap().len(), n);
    let window = fm["delay"].as_f64().unwrap();
    assert!(
        (window - 3.0).abs() <= 1e-12 * 3.0,
        "the plant's delay: {window}"
    );
    assert!(v["neutral_ratio"].as_f64().unwrap().abs() < 1.0);
    // The text summary: γ_exact instead of λ, the parts and the realisation.
    let out = hinf(&["synth", &repo_design()]);
    let text = String::from_utf8_lossy(&out.stdout);
    for key in [
        "gamma_exact ",
        "forward     M~ = ",
        "delayed fb  R_d = ",
        "  A         [",
        "  b_start   [",
        "  T         ",
        "neutral     ",
    ] {
        assert!(text.contains(key), "{key}:\n{text}");
    }
    assert!(!text.contains("lambda      "), "{text}");
}

#[test]
fn analyze_json_gives_gamma_exact_and_the_delay_error_it_tolerates() {
    let a = ok_json(&["analyze", &repo_design(), "--json"]);
    assert_eq!(a["scenario"], "exact");
    let gamma = a["gamma_exact"].as_f64().unwrap();
    let cost = a["true_cost"]["value"].as_f64().unwrap();
    assert!((cost / gamma - 1.0).abs() <= COST_REL, "{cost} vs {gamma}");
    assert!((a["suboptimality"].as_f64().unwrap() - 1.0).abs() <= COST_REL);
    assert_eq!(a["stable_with_true_delay"], true);
    assert_eq!(a["nyquist"]["unstable_roots"], 0);
    let margin = a["delay_margin"].as_f64().unwrap();
    let range = &a["true_delay_range"];
    assert_eq!(range["hi"].as_f64().unwrap(), 3.0 + margin);
    assert!(range["lo"].as_f64().unwrap() <= 3.0);
    for form in ["paper", "tight"] {
        let c = &a["certificates"][form];
        assert_eq!(c["kind"], "exact");
        assert_eq!(c["delay_bound"].as_f64().unwrap(), 0.15);
    }
    assert!(a["ms"].as_f64().unwrap() >= 1.0);
    // analyze gives the exact loop's step (as for the other scenarios): it settles on the
    // reference, and the "not simulated" note is gone.
    let step = &a["step"];
    assert!(step["settling_time_2pct"].as_f64().is_some(), "{step}");
    assert_eq!(step["diverged"], false);
    assert!(
        step["steady_state_error"].as_f64().unwrap().abs() <= SETTLED_ERROR,
        "{step}"
    );
    assert!(a.get("step_unavailable").is_none());
    // Text: γ_exact, the true cost and the suboptimality, then the delay lines.
    let out = hinf(&["analyze", &repo_design()]);
    let text = String::from_utf8_lossy(&out.stdout);
    let lines: Vec<&str> = text.lines().collect();
    let at = |key: &str| {
        lines
            .iter()
            .position(|l| l.starts_with(key))
            .unwrap_or_else(|| panic!("{key}:\n{text}"))
    };
    let order = [
        at("exact optimum"),
        at("true cost"),
        at("suboptimality"),
        at("true delay  "),
        at("delay margin"),
        at("true delay range"),
    ];
    assert!(order.windows(2).all(|w| w[0] < w[1]), "{text}");
}

/// `hinf response`: with Wq = 1/s and Wr = 50·s (no noise model), the
/// cost from the printed |S| and |M| is γ_exact at every frequency.
#[test]
fn response_columns_give_the_equalised_cost() {
    let gamma = ok_json(&["synth", &repo_design(), "--json"])["gamma_exact"]
        .as_f64()
        .unwrap();
    let v = ok_json(&["response", &repo_design(), "--json", "--points", "41"]);
    assert_eq!(v["scenario"], "exact");
    let points = v["points"].as_array().unwrap();
    assert_eq!(points.len(), 41);
    for p in points {
        let w = p["omega"].as_f64().unwrap();
        let (s, m) = (p["s_abs"].as_f64().unwrap(), p["m_abs"].as_f64().unwrap());
        let cost = ((s / w).powi(2) + (50.0 * w * m).powi(2)).sqrt();
        assert!((cost / gamma - 1.0).abs() <= COST_REL, "ω = {w}: {cost}");
    }
}

#[test]
fn a_key_of_another_scenario_is_refused_by_name() {
    let dir = scratch("keys");
    for key in ["pade_order = 2", "model_delay = 3.0"] {
        let p = variant(
            &dir,
            "k.toml",
            "scenario = \"exact\"\n",
            &format!("scenario = \"exact\"\n{key}\n"),
        );
        let out = hinf(&["synth", &p]);
        assert_eq!(out.status.code(), Some(2));
        let err = String::from_utf8_lossy(&out.stderr);
        let name = key.split(' ').next().unwrap();
        assert!(
            err.contains(&p)
                && err.contains(&format!(
                    "key `{name}` does not apply to scenario \"exact\""
                )),
            "{err}"
        );
        assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn an_integrating_plant_is_refused_with_the_theory_s_reason() {
    let dir = scratch("integrating");
    let p = variant(
        &dir,
        "i.toml",
        "den = [1.0, 3.0, 2.0]",
        "den = [1.0, 1.0, 0.0]",
    );
    for verb in ["synth", "analyze", "response"] {
        let out = hinf(&[verb, &p]);
        assert_eq!(out.status.code(), Some(2), "{verb}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.contains("scenario \"exact\"") && err.contains("needs a stable plant G0 = B/A"),
            "{verb}: {err}"
        );
    }
    std::fs::remove_dir_all(&dir).ok();
}

/// The deploying verbs take an exact design: codegen writes a version-3 blob with the
/// exact law (`hinf inspect` decodes it), its JSON puts the discrete cost beside
/// γ_exact, `response --discrete` and `simulate --discrete` run the deployed set, and the
/// continuous `simulate` runs the loop with Π (its run agrees with the deployed law's to
/// the sampling's size).
#[test]
fn the_deploying_verbs_deploy_an_exact_design() {
    /// The discrete law's cost against γ_exact, relative: the ZOH's half-sample lag costs
    /// O(ω·ts/2) at the functional's peak, 0.22 rad/s · 0.025 s ≈ 5e-3 (measured 3.4e-3).
    const COST_REL: f64 = 1e-2;
    let dir = scratch("deploy");
    let out_dir = dir.join("out");
    let d = repo_design();
    let out = hinf(&["codegen", &d, "--out", out_dir.to_str().unwrap(), "--json"]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["scenario"], "exact");
    assert_eq!(v["nyquist_stable"], true);
    assert_eq!(v["quantised_loop_stable"], true);
    let (gamma, cost) = (
        v["gamma_exact"].as_f64().unwrap(),
        v["discrete_cost"].as_f64().unwrap(),
    );
    // The deployed law's cost is the optimum's to the sampling's size.
    assert!(
        (cost - gamma).abs() <= COST_REL * gamma,
        "{cost} vs γ_exact {gamma}"
    );
    let blob = out_dir.join("fig5-exact.bin");
    let out = hinf(&["inspect", blob.to_str().unwrap(), "--json"]);
    assert_eq!(out.status.code(), Some(0));
    let set: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(set["valid"], true);
    assert_eq!(set["version"], 3);
    assert_eq!(
        set["exact"]["taps"].as_array().unwrap().len() as u64,
        v["fir_taps"].as_u64().unwrap()
    );
    assert_eq!(set["exact"]["delay_samples"], v["delay_samples"]);
    assert!(
        set["q31"]["exact"].is_object(),
        "Q31 tables of the exact law"
    );

    let out = hinf(&["response", &d, "--discrete", "--json", "--points", "20"]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let r: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(r["discrete"], true);
    assert_eq!(r["points"].as_array().unwrap().len(), 20);

    let out = hinf(&["simulate", &d, "--discrete", "--json"]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let s: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(s["step"]["settled"], true, "{s}");

    let out = hinf(&["simulate", &d, "--json"]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let c: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(c["controller"], "continuous");
    assert_eq!(c["step"]["settled"], true, "{c}");
    assert_eq!(c["step"]["diverged"], false, "{c}");
    // The deployed law at ts = 0.05 s lags the continuous loop by about
    // half a sample (ZOH), which adds ≈ r·ts/2 = 0.025 to the IAE of 9.54;
    // 1 % of it is four times that.
    const IAE_REL: f64 = 1e-2;
    let (iae_c, iae_d) = (
        c["step"]["iae"].as_f64().unwrap(),
        s["step"]["iae"].as_f64().unwrap(),
    );
    assert!(
        (iae_c - iae_d).abs() <= IAE_REL * iae_c,
        "continuous IAE {iae_c} vs deployed {iae_d}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// The exported scripts: both whole (their checks and their last line),
/// the python one run by python3 (plain Python; python-control only adds
/// the check of the rational parts), and a tampered γ fails it.
#[test]
fn exports_are_whole_and_the_python_one_checks_itself() {
    let dir = scratch("export");
    let script = |tool: &str| {
        let out = hinf(&["synth", &repo_design(), "--export", tool]);
        assert_eq!(out.status.code(), Some(0), "{tool}");
        String::from_utf8(out.stdout).unwrap()
    };
    let m = script("matlab");
    for needed in [
        "FM_A = [",
        "Pi_jw = @(w)",
        "internally",
        "exp(-s * T)",
        "fprintf('all checks passed\\n');",
    ] {
        assert!(m.contains(needed), "matlab: {needed}");
    }
    // Every block (`if`, `for`) opened on a line of its own is closed by an `end` line.
    let trimmed = || m.lines().map(str::trim);
    let opened = trimmed()
        .filter(|l| l.starts_with("if ") || l.starts_with("for "))
        .count();
    let closed = trimmed().filter(|l| *l == "end").count();
    assert_eq!(opened, closed, "matlab: blocks opened and closed");
    // Octave runs the MATLAB script (all but MATLAB's internal-delay structure).
    let mpath = dir.join("x_exact.m");
    std::fs::write(&mpath, &m).unwrap();
    match Command::new("octave-cli")
        .arg("--no-gui")
        .arg(&mpath)
        .output()
    {
        Ok(out) => {
            let stdout = String::from_utf8_lossy(&out.stdout);
            assert!(
                out.status.code() == Some(0) && stdout.contains("all checks passed"),
                "octave: {stdout}\n{}",
                String::from_utf8_lossy(&out.stderr)
            );
            assert!(stdout.contains("M~ and R_d: stable"), "{stdout}");
        }
        Err(_) => println!("octave-cli is not installed: the MATLAB export is not run"),
    }
    let py = script("python");
    let path = dir.join("exact.py");
    std::fs::write(&path, &py).unwrap();
    let Ok(out) = Command::new("python3").arg(&path).output() else {
        println!("python3 is not installed: the python export is not run");
        return;
    };
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(stdout.contains("all checks passed"), "{stdout}");
    if stdout.contains("python-control is not installed") {
        println!(
            "python-control is not importable: the script's check of the rational parts was skipped"
        );
    }
    // γ off by 1e-4: the cost is then not flat at it.
    let gamma: f64 = py
        .lines()
        .find_map(|l| l.strip_prefix("GAMMA = "))
        .and_then(|l| l.split_whitespace().next())
        .unwrap()
        .parse()
        .unwrap();
    let bad = dir.join("bad.py");
    let line = py.lines().find(|l| l.starts_with("GAMMA = ")).unwrap();
    std::fs::write(
        &bad,
        py.replacen(line, &format!("GAMMA = {:?}", gamma * (1.0 + 1e-4)), 1),
    )
    .unwrap();
    let out = Command::new("python3").arg(&bad).output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        out.status.code() == Some(1) && stderr.contains("FAILED") && stderr.contains("not flat"),
        "{stderr}"
    );
    std::fs::remove_dir_all(&dir).ok();
}
