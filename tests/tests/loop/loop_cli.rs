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
