//! The loop across two processes in real time: 2 s at 100 Hz on absolute
//! monotonic deadlines, with events and with busy polling, loses no sample.

use std::process::Command;

use hinf::analysis::metrics::StepMetrics;
use hinf_loop::report::{ChildExit, RunReport};
use integration_tests::{bin, read_run_json, scratch_dir, unique_run_id, workspace_root};

/// The design (its ts is replaced by 10 ms).
const DESIGN: &str = "smith-k0.5";

/// 100 Hz.
const TS: &str = "0.01";

/// 2 s at 100 Hz.
const STEPS: u64 = 200;

/// Periods of silence before either side declares its peer lost: generous, so
/// that a stalled machine (FIFO wake-ups of 20–30 ms were measured on a loaded
/// 2-core VM) counts as late answers rather than aborting the run; the fault
/// tests check the default bounds.
const LOSS_TIMEOUT: &str = "50periods";

fn realtime_run(wait: &str) -> RunReport<StepMetrics> {
    // A busy-polling pair wants both cores.
    let _turn = integration_tests::both_cores();
    let run_id = unique_run_id(&format!("realtime-{wait}"));
    let dir = scratch_dir(&run_id);
    let text = std::fs::read_to_string(
        workspace_root()
            .join("designs")
            .join(format!("{DESIGN}.toml")),
    )
    .unwrap();
    let patched = text.replace("ts = 0.05 ", &format!("ts = {TS} "));
    assert_ne!(patched, text, "the design's ts line moved");
    let file = dir.join("design.toml");
    std::fs::write(&file, patched).unwrap();
    let out = dir.join("out");
    let file = file.display().to_string();
    let out_dir = out.display().to_string();
    let steps = STEPS.to_string();
    #[rustfmt::skip]
    let args = [
        "run", &file, "--mode", "realtime", "--wait", wait, "--steps", &steps,
        "--out", &out_dir, "--run-id", &run_id,
        // A stall of the machine shows as late answers, not as a lost peer.
        "--controller-timeout", LOSS_TIMEOUT,
        "--plant-timeout", LOSS_TIMEOUT,
    ];
    let status = Command::new(bin("hinf"))
        .args(args)
        .status()
        .expect("run hinf");
    assert!(status.success(), "hinf run failed: {status}");
    let report = read_run_json(&out);
    std::fs::remove_dir_all(&dir).ok();
    report
}

fn no_sample_lost(report: &RunReport<StepMetrics>) {
    assert_eq!(
        report.exit_status.plant,
        Some(ChildExit::Code(0)),
        "{report:?}"
    );
    assert_eq!(
        report.exit_status.controller,
        Some(ChildExit::Code(0)),
        "{report:?}"
    );
    assert_eq!(report.samples, Some(STEPS), "{report:?}");
    assert_eq!(report.lost, 0, "{report:?}");
    assert_eq!(report.duplicated, 0, "{report:?}");
    // The controller got every sample and answered each; answers after their
    // deadline are counted (late, superseded, deadline misses), not lost.
    let plant = report.plant.as_ref().expect("the plant's counters");
    assert_eq!(plant.controller_losses, 0, "{report:?}");
    let controller = report
        .controller
        .as_ref()
        .expect("the controller's counters");
    assert_eq!(controller.samples, STEPS, "{report:?}");
    // The round trips the demo reports: one per answered exchange from k = 1
    // (k = 0 may or may not be among the answered), in increasing percentiles.
    let rt = report.round_trip.as_ref().expect("the round trips");
    let answered = plant.answered;
    let n = rt.samples;
    assert!(n + 1 >= answered && n <= answered && n > 0, "{report:?}");
    let p = [rt.p50_us, rt.p99_us, rt.max_us];
    assert!(p[0] > 0.0 && p[0] <= p[1] && p[1] <= p[2], "{report:?}");
}

#[test]
fn two_seconds_at_100_hz_with_events_lose_no_sample() {
    no_sample_lost(&realtime_run("event"));
}

#[test]
fn two_seconds_at_100_hz_busy_polling_lose_no_sample() {
    no_sample_lost(&realtime_run("poll"));
}
