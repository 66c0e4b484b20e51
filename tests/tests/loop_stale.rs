//! A run after `kill -9` of both processes works without manual steps: the
//! next processes find the dead nodes and remove their resources.
//!
//! Alone in its test binary (not with the other loop tests in `loop/`):
//! every process cleans *all* dead nodes it finds, so a parallel test in the
//! same binary could clean these first, or this one clean theirs.

use std::time::Duration;

use integration_tests::{Proc, unique_run_id, workspace_root};

/// Bounds a hang (a failure guard, not a synchronisation).
const HANG_GUARD: Duration = Duration::from_secs(60);

/// The iceoryx2 nodes of one run: the plant's and the controller's.
const NODES_PER_RUN: usize = 2;

fn args(run: &str, extra: &[&str]) -> Vec<String> {
    let design = workspace_root()
        .join("designs/smith-k0.5.toml")
        .display()
        .to_string();
    let mut a: Vec<String> = ["--design", &design, "--run-id", run]
        .iter()
        .map(|s| s.to_string())
        .collect();
    a.extend(extra.iter().map(|s| s.to_string()));
    a
}

fn controller(run: &str) -> Proc {
    Proc::spawn(
        "controller-node",
        &["--design", "smith-k0.5", "--run-id", run].map(String::from),
    )
}

#[test]
fn a_run_after_kill_9_cleans_the_stale_resources_and_works() {
    hinf_wire::transport::quiet_iceoryx2_log();
    let run = unique_run_id("stale");
    let mut p = Proc::spawn(
        "plant-sim",
        &args(
            &run,
            &[
                "--mode",
                "realtime",
                "--steps",
                "100000",
                "--progress-every",
                "1",
            ],
        ),
    );
    let mut c = controller(&run);
    // A few periods.
    p.progressed(5, HANG_GUARD);
    c.kill9();
    p.kill9();
    assert_eq!(
        hinf_wire::transport::dead_nodes_named(&run).unwrap(),
        NODES_PER_RUN,
        "kill -9 leaves the nodes behind"
    );

    // The same run id again, no manual steps in between.
    let steps = 50;
    let mut p2 = Proc::spawn(
        "plant-sim",
        &args(&run, &["--mode", "lockstep", "--steps", &steps.to_string()]),
    );
    let mut c2 = controller(&run);
    assert!(
        p2.wait_exit(HANG_GUARD).success(),
        "stderr: {}",
        p2.stderr()
    );
    assert!(
        c2.wait_exit(HANG_GUARD).success(),
        "stderr: {}",
        c2.stderr()
    );
    let ps = p2.plant_summary(HANG_GUARD);
    let cs = c2.controller_summary(HANG_GUARD);
    // The plant starts first and removes both dead nodes before it opens the services.
    let cleaned = ps.stale_nodes_cleaned + cs.stale_nodes_cleaned;
    assert_eq!(
        cleaned, NODES_PER_RUN as u64,
        "plant {ps:?}, controller {cs:?}"
    );
    assert_eq!(ps.samples, steps);
    assert!(ps.contiguous, "{ps:?}");
    assert!(cs.contiguous, "{cs:?}");
    assert_eq!(hinf_wire::transport::dead_nodes_named(&run).unwrap(), 0);
}
