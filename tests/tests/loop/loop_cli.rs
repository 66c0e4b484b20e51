//! `hinf run` and the two processes refuse bad input with exit status 2 and a
//! message naming the violated condition, before any loop starts.

use std::process::Command;

use integration_tests::{bin, scratch_dir, unique_run_id, workspace_root};

fn design(name: &str) -> String {
    workspace_root()
        .join("designs")
        .join(format!("{name}.toml"))
        .display()
        .to_string()
}

fn refused(program: &str, args: &[&str], needle: &str) {
    let out = Command::new(bin(program))
        .args(args)
        .output()
        .expect("run the binary");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{program} {args:?}: {stderr}");
    assert!(
        stderr.contains(needle),
        "{program} {args:?}: expected {needle:?} in: {stderr}"
    );
}

#[test]
fn bad_input_is_refused_with_the_condition_named() {
    let run = unique_run_id("cli");
    let dir = scratch_dir(&run);
    let out = dir.display().to_string();
    // A model delay only makes sense for a Smith predictor.
    refused(
        "hinf",
        &[
            "run",
            &design("fig5-k50"),
            "--model-delay",
            "3",
            "--out",
            &out,
        ],
        "smith",
    );
    refused(
        "hinf",
        &[
            "run",
            &design("smith-k0.5"),
            "--model-delay=-1",
            "--out",
            &out,
        ],
        "≥ 0",
    );
    refused(
        "hinf",
        &[
            "run",
            &dir.join("missing.toml").display().to_string(),
            "--out",
            &out,
        ],
        "missing.toml",
    );
    refused(
        "controller-node",
        &["--design", "no-such-design", "--run-id", &run],
        "no-such-design",
    );
    let blob = dir.join("bad.bin");
    std::fs::write(&blob, b"not a blob").unwrap();
    refused(
        "controller-node",
        &["--blob", &blob.display().to_string(), "--run-id", &run],
        "invalid coefficient blob",
    );
    refused(
        "plant-sim",
        &[
            "--design",
            &dir.join("missing.toml").display().to_string(),
            "--run-id",
            &run,
        ],
        "invalid design",
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// A run whose `--steps` end before the response settled says so: run.json's
/// `step.settled` is false and `problems` names the cause and the fix, and
/// the text output prints it; the default run (t_end/ts steps) settles and
/// has no such note.
#[test]
fn a_run_shorter_than_the_settling_is_flagged() {
    let run = |tag: &str, extra: &[&str]| -> (serde_json::Value, String) {
        let id = unique_run_id(tag);
        let dir = scratch_dir(&id);
        let mut args = vec![
            "run".to_string(),
            design("smith-k0.5"),
            "--mode".into(),
            "lockstep".into(),
            "--run-id".into(),
            id.clone(),
            "--out".into(),
            dir.display().to_string(),
        ];
        args.extend(extra.iter().map(|a| a.to_string()));
        let out = Command::new(bin("hinf"))
            .args(&args)
            .output()
            .expect("run hinf");
        assert!(
            out.status.success(),
            "{args:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let report: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("run.json")).unwrap()).unwrap();
        (report, String::from_utf8_lossy(&out.stdout).into_owned())
    };
    // 100 samples at ts = 50 ms: 4.95 s, about the 3 s delay plus 2 s.
    let (short, text) = run("short", &["--steps", "100"]);
    assert_eq!(short["step"]["settled"], false, "{short}");
    let problems = short["problems"].as_array().unwrap();
    assert!(
        problems
            .iter()
            .any(|p| p.as_str().unwrap().contains("not settled")
                && p.as_str().unwrap().contains("--steps")),
        "{short}"
    );
    assert!(text.contains("NOTE: not settled"), "{text}");
    let (full, text) = run("full", &[]);
    assert_eq!(full["step"]["settled"], true, "{full}");
    assert!(full["step"]["settling_time_2pct"].is_f64());
    assert_eq!(full["problems"], serde_json::json!([]), "{full}");
    assert!(!text.contains("not settled"), "{text}");
}
