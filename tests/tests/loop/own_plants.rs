//! A user's own plants end to end (issue 14, "deploy every plant the
//! synthesis accepts"): a second-order lag with delay (Smith), an integrating
//! process, a lightly damped resonance and an unstable pole (each with a Padé
//! model and its own `[noise]`), written into a temp dir, each through
//! `synth`, `analyze`, `codegen` (f64, f32 and q31 for the integrating and
//! the unstable plant), `simulate --discrete` and `run --mode lockstep`: the
//! loop across processes equals the in-process loop bit for bit, and its step
//! metrics equal `simulate --discrete`'s. Then the refusals, each exit 2 with
//! what to change.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use controller_core::CoefficientSet;
use hinf::analysis::metrics::StepMetrics;
use hinf::design::Design;
use integration_tests::lockstep::{assert_bit_equal, in_process_loop, step_bits};
use integration_tests::{bin, read_run_json, scratch_dir, unique_run_id};

/// Exit status for invalid input (README, CLI reference).
const INVALID_INPUT: i32 = 2;

/// Every loop tracks the unit step after its load is rejected: final |r − y|
/// below this (the resonance carries measurement noise of std 0.01, the rest
/// none): a check that the compared runs are real closed loops.
const TRACKING_TOL: f64 = 0.05;

/// A second-order lag with delay, Smith predictor.
const LAG2: &str = r#"
name = "lag2-smith"
plant = { num = [1.0], den = [10.0, 7.0, 1.0], delay = 1.5 }
weights = { s_num = [1.0], s_den = [1.0, 0.0], m_num = [1.0, 0.0], m_den = [1.0] }
design = { scenario = "smith", model_delay = 1.5, delay_bound = 0.5 }
discrete = { ts = 0.05 }
runtime = { format = "q31" }
sim = { t_end = 80.0, load_step = 0.2, load_time = 40.0 }
"#;

/// An integrating process `0.2/s·e^(−2s)`, Padé model.
const INTEGRATING: &str = r#"
name = "int-pade"
plant = { num = [0.2], den = [1.0, 0.0], delay = 2.0 }
noise = { num = [1.0, 0.5] }
weights = { s_num = [1.0], s_den = [1.0, 0.0], m_num = [0.7853981633974483, 1.0], m_den = [1.0] }
design = { scenario = "pade" }
discrete = { ts = 0.05 }
runtime = { format = "q31" }
sim = { t_end = 100.0, load_step = 0.1, load_time = 50.0 }
"#;

/// A lightly damped resonance `1/(s²+0.2s+1)·e^(−s)`, Padé model of order 2,
/// its own C (ζ = 0.7 instead of the plant's 0.1) and measurement noise
/// through C/A: the noise model as the plant process reads it.
const RESONANCE: &str = r#"
name = "osc-pade"
plant = { num = [1.0], den = [1.0, 0.2, 1.0], delay = 1.0 }
noise = { num = [1.0, 1.4, 1.0] }
weights = { s_num = [1.0], s_den = [1.0, 0.0], m_num = [1.5707963267948966, 1.0], m_den = [1.0] }
design = { scenario = "pade", pade_order = 2 }
discrete = { ts = 0.02 }
runtime = { format = "q31" }
sim = { t_end = 60.0, load_step = 0.2, load_time = 40.0, noise_std = 0.01, seed = 3 }
"#;

/// An unstable pole `1/(s−0.1)·e^(−s)`, Padé model.
const UNSTABLE: &str = r#"
name = "unst-pade"
plant = { num = [1.0], den = [1.0, -0.1], delay = 1.0 }
noise = { num = [1.0, 0.1] }
weights = { s_num = [1.0], s_den = [1.0, 0.0], m_num = [1.0, 1.0], m_den = [1.0] }
design = { scenario = "pade" }
discrete = { ts = 0.05 }
runtime = { format = "q31" }
sim = { t_end = 100.0, load_step = 0.1, load_time = 50.0 }
"#;

fn hinf(args: &[&str]) -> Output {
    Command::new(bin("hinf"))
        .args(args)
        .output()
        .expect("run hinf")
}

fn ok(args: &[&str]) -> Output {
    let o = hinf(args);
    assert!(
        o.status.success(),
        "hinf {args:?}: {}\n{}",
        o.status,
        String::from_utf8_lossy(&o.stderr)
    );
    o
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let path = dir.join(format!("{name}.toml"));
    std::fs::write(&path, text).expect("write the design");
    path
}

#[derive(serde::Deserialize)]
struct SimulateOutput {
    step: StepMetrics,
}

fn end_to_end(text: &str, formats: &[&str]) {
    let design = Design::from_toml_str(text).unwrap();
    let run_id = unique_run_id(&format!("own-{}", design.name));
    let dir = scratch_dir(&run_id);
    let file = write(&dir, &design.name, text);
    let f = file.to_str().unwrap();

    ok(&["synth", f]);
    let analysis: serde_json::Value =
        serde_json::from_slice(&ok(&["analyze", f, "--json"]).stdout).unwrap();
    assert_eq!(analysis["stable_with_true_delay"], true, "{analysis}");

    for format in formats {
        let copy = write(
            &dir,
            &format!("{}-{format}", design.name),
            &text.replace("format = \"q31\"", &format!("format = \"{format}\"")),
        );
        let out = dir.join(format!("coeff-{format}"));
        ok(&[
            "codegen",
            copy.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        let blob = std::fs::read(out.join(format!("{}.bin", design.name))).unwrap();
        let set = CoefficientSet::from_blob(&blob).unwrap();
        assert_eq!(set.format.to_string(), *format);
    }

    let sim: SimulateOutput =
        serde_json::from_slice(&ok(&["simulate", f, "--discrete", "--json"]).stdout).unwrap();
    let out = dir.join("run");
    ok(&[
        "run",
        f,
        "--mode",
        "lockstep",
        "--out",
        out.to_str().unwrap(),
        "--run-id",
        &run_id,
    ]);
    let rows = hinf_loop::records::read(&out.join("run.csv")).unwrap();
    let summary = read_run_json(&out);
    assert!(summary.contiguous && summary.lost == 0, "{summary:?}");
    assert_eq!(
        summary.step.as_ref().map(step_bits),
        Some(step_bits(&sim.step)),
        "{}: hinf run's step metrics {:?}, simulate --discrete's {:?}",
        design.name,
        summary.step,
        sim.step
    );

    // The plant process stepped the plant (integrating, resonant, unstable)
    // exactly as the in-process loop does.
    let set =
        CoefficientSet::from_blob(&std::fs::read(out.join("controller.bin")).unwrap()).unwrap();
    assert_eq!(set, hinf::deploy::generate_design(&design).unwrap().set);
    let expected = in_process_loop(&design, set);
    assert_bit_equal(&rows, &expected, &design.name);
    let last = rows.last().unwrap();
    assert!(
        (last.r - last.y).abs() < TRACKING_TOL,
        "{}: y = {} at the end",
        design.name,
        last.y
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_second_order_lag_with_delay_runs_end_to_end() {
    end_to_end(LAG2, &["q31"]);
}

#[test]
fn an_integrating_process_runs_end_to_end_in_every_format() {
    end_to_end(INTEGRATING, &["f64", "f32", "q31"]);
}

#[test]
fn a_lightly_damped_resonance_with_its_own_noise_model_runs_end_to_end() {
    end_to_end(RESONANCE, &["q31"]);
}

#[test]
fn an_unstable_pole_runs_end_to_end_in_every_format() {
    end_to_end(UNSTABLE, &["f64", "f32", "q31"]);
}

fn refused(dir: &Path, name: &str, text: &str, commands: &[&[&str]], expected: &[&str]) {
    let file = write(dir, name, text);
    let f = file.to_str().unwrap();
    for cmd in commands {
        let mut args = cmd.to_vec();
        args.insert(1, f);
        let o = hinf(&args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(INVALID_INPUT), "hinf {args:?}: {err}");
        for e in expected {
            assert!(err.contains(e), "hinf {args:?}: stderr lacks {e:?}: {err}");
        }
    }
}

#[test]
fn the_refusals_exit_2_and_say_what_to_change() {
    let run_id = unique_run_id("own-refusals");
    let dir = scratch_dir(&run_id);
    let out = dir.join("coeff");
    let o = out.to_str().unwrap();
    let all: [&[&str]; 4] = [
        &["synth"],
        &["analyze"],
        &["codegen", "--out", o],
        &["simulate", "--discrete"],
    ];
    // Smith around a pole in the open right half-plane.
    let unstable_smith = UNSTABLE
        .replace("name = \"unst-pade\"", "name = \"unst-smith\"")
        .replace(
            "design = { scenario = \"pade\" }",
            "design = { scenario = \"smith\", model_delay = 1.0, delay_bound = 0.2 }",
        )
        .replace("m_num = [1.0, 1.0]", "m_num = [1.0, 0.0]");
    refused(
        &dir,
        "unst-smith",
        &unstable_smith,
        &all,
        &[
            "open right half-plane",
            "\"pade\"",
            "\"neglect\"",
            "diverges",
        ],
    );
    // No `[noise]` for an integrating or an unstable plant: `[noise]` named,
    // a value proposed (the one the integrating design above uses).
    refused(
        &dir,
        "int-no-noise",
        &INTEGRATING.replace("noise = { num = [1.0, 0.5] }\n", ""),
        &all,
        &["without `[noise]`", "add `[noise] num = [1.0, 0.5]`"],
    );
    refused(
        &dir,
        "unst-no-noise",
        &UNSTABLE.replace("noise = { num = [1.0, 0.1] }\n", ""),
        &all,
        &["without `[noise]`", "add `[noise] num = [1.0, 0.1]`"],
    );
    // A C written over A·P (the synthesis model) instead of the plant's A.
    refused(
        &dir,
        "osc-c-over-ap",
        &RESONANCE.replace("num = [1.0, 1.4, 1.0]", "num = [1.0, 2.0, 2.4, 1.6, 1.0]"),
        &all,
        &["noise model C/A", "over the plant's A"],
    );
    // The classic Smith predictor on an integrating plant: analyze says what
    // it leaves under a load, deployment refuses it naming the scenarios that deploy.
    let int_smith = INTEGRATING
        .replace("name = \"int-pade\"", "name = \"int-smith\"")
        .replace(
            "design = { scenario = \"pade\" }",
            "design = { scenario = \"smith\", model_delay = 2.0, delay_bound = 0.5 }",
        )
        .replace("m_num = [0.7853981633974483, 1.0]", "m_num = [1.0, 0.0]");
    let file = write(&dir, "int-smith", &int_smith);
    let f = file.to_str().unwrap();
    let text = String::from_utf8(ok(&["analyze", f]).stdout).unwrap();
    assert!(
        text.contains("load offset") && text.contains("steady-state error"),
        "{text}"
    );
    let json: serde_json::Value =
        serde_json::from_slice(&ok(&["analyze", f, "--json"]).stdout).unwrap();
    let offset = &json["smith_load_offset"];
    // −k'·T2·d = −0.2·2·0.1.
    let expected = -0.2 * 2.0 * 0.1;
    /// The JSON value is the product in f64.
    const PRODUCT_TOL: f64 = 1e-15;
    assert!(
        (offset["steady_state_error"].as_f64().unwrap() - expected).abs() < PRODUCT_TOL,
        "{json}"
    );
    refused(
        &dir,
        "int-smith",
        &int_smith,
        &[&["codegen", "--out", o], &["simulate", "--discrete"]],
        &["Smith model G0(z) of the plant", "integrates", "\"pade\""],
    );
    std::fs::remove_dir_all(&dir).ok();
}
