//! The loop across two processes in lockstep equals the in-process discrete
//! simulation (`hinf::sim::stepper`) bit for bit over the whole run: the paper's
//! Smith design with T2 = 3.5 s, in f64 and in Q31, one with each wake-up
//! strategy; and `hinf run` reports the step metrics `hinf simulate
//! --discrete` does (the same samples through the same rule).

use std::path::{Path, PathBuf};
use std::process::Command;

use controller_core::{CoefficientSet, NumberFormat};
use hinf::analysis::metrics::{LoadStep, StepMetrics};
use hinf::design::{Design, Scenario};
use hinf::sim::stepper;
use integration_tests::lockstep::{assert_bit_equal, in_process_loop, run_lockstep, step_bits};
use integration_tests::{bin, read_run_json, scratch_dir, unique_run_id, workspace_root};

/// The paper's Smith design.
const DESIGN: &str = "smith-k0.5";

/// The predictor's model delay the test pins, s (the paper's T2 = 3.5 s).
const MODEL_DELAY: f64 = 3.5;

/// The loop must track the unit step: final |r − y| below this (a check that
/// the two runs compared are a real closed loop, not two idle ones).
const TRACKING_TOL: f64 = 0.02;

/// What `hinf simulate --json` prints, as far as this test reads it (the
/// object is the CLI's own output, not a `hinf-loop` type; other keys are
/// ignored).
#[derive(serde::Deserialize)]
struct SimulateOutput {
    /// The step metrics of the run.
    step: StepMetrics,
}

/// A copy of the design in `format`.
fn design_in(format: &str, dir: &Path) -> PathBuf {
    let text = std::fs::read_to_string(
        workspace_root()
            .join("designs")
            .join(format!("{DESIGN}.toml")),
    )
    .expect("the design file");
    let text = text.replace("format = \"q31\"", &format!("format = \"{format}\""));
    let path = dir.join(format!("{DESIGN}-{format}.toml"));
    std::fs::write(&path, text).expect("write the design copy");
    path
}

fn lockstep_equals_dsim(format: &str, wait: &str, model_delay: Option<f64>) {
    let run_id = unique_run_id(&format!("lockstep-{format}"));
    let dir = scratch_dir(&run_id);
    let file = design_in(format, &dir);
    let mut design = Design::load(&file).unwrap();
    assert!(
        matches!(design.problem.scenario, Scenario::Smith { model_delay, .. } if model_delay == MODEL_DELAY)
    );
    let mut extra = Vec::new();
    if let Some(t2) = model_delay {
        // hinf run generates the controller's blob for this T2.
        extra = vec!["--model-delay".to_string(), t2.to_string()];
        if let Scenario::Smith { model_delay, .. } = &mut design.problem.scenario {
            *model_delay = t2;
        }
    }
    let out = dir.join("out");
    extra.extend(["--wait".to_string(), wait.to_string()]);
    let rows = run_lockstep(&file, &out, &run_id, &extra);

    // The same loop in one process, from the same design through the same code.
    let generated = hinf::deploy::generate_design(&design).unwrap();
    let set =
        CoefficientSet::from_blob(&std::fs::read(out.join("controller.bin")).unwrap()).unwrap();
    assert_eq!(
        set, generated.set,
        "the controller ran the set codegen makes"
    );
    let expected_format = if format == "f64" {
        NumberFormat::F64
    } else {
        NumberFormat::Q31
    };
    assert_eq!(set.format, expected_format);
    let t2 = model_delay.unwrap_or(MODEL_DELAY);
    let delay = set.smith.as_ref().expect("a Smith model").delay_samples;
    assert_eq!(
        delay as f64,
        (t2 / design.deploy.discrete.ts).round(),
        "the predictor's delay is T2"
    );
    let reference = design.sim.reference;
    let expected = in_process_loop(&design, set);
    assert_bit_equal(&rows, &expected, format);
    let last = rows.last().unwrap();
    assert!(
        (last.r - last.y).abs() < TRACKING_TOL,
        "{format}: the loop does not track: y = {}",
        last.y
    );
    let summary = read_run_json(&out);
    assert!(summary.contiguous, "{summary:?}");
    assert_eq!(summary.lost, 0);
    let run_step = summary.step.as_ref().map(step_bits);

    // One vocabulary: the run's step metrics are those of the in-process
    // samples and, for the design's own T2, `hinf simulate --discrete`'s,
    // bit for bit. Through JSON text on every side: serde_json's default
    // float parser is not exact (it may miss the printed f64 by an ulp), so
    // the in-process metrics are printed and parsed like run.json, and the
    // parsed f64s are compared bit for bit.
    let in_process_step = stepper::metrics(&expected, reference, LoadStep::of(&design.sim));
    let in_process_step: StepMetrics =
        serde_json::from_str(&serde_json::to_string(&in_process_step).unwrap()).unwrap();
    assert_eq!(
        run_step,
        Some(step_bits(&in_process_step)),
        "{format}: hinf run's step metrics {:?}, in process {in_process_step:?}",
        summary.step
    );
    if model_delay.is_none() {
        let sim = Command::new(bin("hinf"))
            .args([
                "simulate",
                &file.display().to_string(),
                "--discrete",
                "--json",
            ])
            .output()
            .expect("run hinf simulate");
        assert!(sim.status.success(), "hinf simulate failed: {}", sim.status);
        let sim: SimulateOutput = serde_json::from_slice(&sim.stdout).unwrap_or_else(|e| {
            panic!(
                "hinf simulate --json ({e}): {}",
                String::from_utf8_lossy(&sim.stdout)
            )
        });
        assert_eq!(
            run_step,
            Some(step_bits(&sim.step)),
            "{format}: hinf run's step metrics {:?}, hinf simulate --discrete's {:?}",
            summary.step,
            sim.step
        );
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn lockstep_across_processes_equals_the_in_process_loop_in_f64() {
    lockstep_equals_dsim("f64", "poll", None);
}

#[test]
fn lockstep_across_processes_equals_the_in_process_loop_in_q31() {
    lockstep_equals_dsim("q31", "event", None);
}

/// The demo sweeps T2; `hinf run --model-delay` must run the law for that T2.
#[test]
fn lockstep_with_another_model_delay_equals_the_in_process_loop() {
    lockstep_equals_dsim("q31", "event", Some(4.0));
}
