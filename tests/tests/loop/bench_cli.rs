//! `hinf bench loop` and `hinf bench periodic` run every mode across
//! processes and report what they promise: the sample counts asked for, and
//! percentiles in order. No timing is asserted (speed is the command's output,
//! not a test's).

use std::process::Command;

use integration_tests::{bin, scratch_dir, unique_run_id};
use serde_json::Value;

/// Round trips per mode: enough for every percentile to be a distinct sample,
/// few enough for CI (plus the fixed warm-up of each mode).
const SAMPLES: u64 = 500;

fn run_json(args: &[&str]) -> Value {
    let out = Command::new(bin("hinf"))
        .args(args)
        .output()
        .expect("run hinf");
    assert!(
        out.status.success(),
        "hinf {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    let line = stdout
        .lines()
        .rev()
        .find(|l| l.starts_with('{'))
        .unwrap_or_else(|| panic!("hinf {args:?}: no JSON in {stdout}"));
    serde_json::from_str(line).expect("the report is JSON")
}

/// p50 ≤ p90 ≤ p99 ≤ p99.9 ≤ max, all positive, and `samples` as expected.
fn assert_summary(name: &str, s: &Value, samples: u64) {
    assert_eq!(s["samples"].as_u64(), Some(samples), "{name}: {s}");
    let keys = ["p50_us", "p90_us", "p99_us", "p999_us", "max_us"];
    let v: Vec<f64> = keys
        .iter()
        .map(|k| {
            s[k].as_f64()
                .unwrap_or_else(|| panic!("{name}: no {k} in {s}"))
        })
        .collect();
    assert!(v[0] > 0.0, "{name}: {s}");
    assert!(v.windows(2).all(|w| w[0] <= w[1]), "{name}: {s}");
}

#[test]
fn bench_loop_measures_every_mode_across_processes() {
    let _turn = integration_tests::both_cores();
    let dir = scratch_dir(&unique_run_id("bench-loop"));
    let n = SAMPLES.to_string();
    let out = dir.display().to_string();
    // `none`: no pinning, so the test runs on any machine; the poll modes then
    // may share a core and are slow, which is the point of the placement flag.
    let report = run_json(&[
        "bench",
        "loop",
        "--samples",
        &n,
        "--placement",
        "none",
        "--json",
        "--out",
        &out,
    ]);
    assert_eq!(report["placement"], "none");
    for mode in [
        "loop_poll",
        "loop_event",
        "raw_poll",
        "raw_event",
        "uds",
        "udp",
    ] {
        assert_summary(mode, &report["modes"][mode], SAMPLES);
    }
    let ratio = report["ratios"]["loop_poll_over_raw_poll"]
        .as_f64()
        .expect("a ratio");
    assert!(ratio.is_finite() && ratio > 0.0);
    let written: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("latency.json")).unwrap()).unwrap();
    assert_eq!(written["modes"], report["modes"]);
    let svg = std::fs::read_to_string(dir.join("latency.svg")).unwrap();
    assert!(svg.contains("<svg") && svg.contains("loop_poll") && svg.contains("udp"));
}

#[test]
fn bench_periodic_runs_the_realtime_loop_across_processes() {
    let _turn = integration_tests::both_cores();
    const RATE_HZ: u64 = 1_000;
    const PERIODS: u64 = 300;
    let seconds = (PERIODS as f64 / RATE_HZ as f64).to_string();
    let report = run_json(&[
        "bench",
        "periodic",
        "--rate",
        &RATE_HZ.to_string(),
        "--seconds",
        &seconds,
        "--json",
    ]);
    assert_eq!(report["periods"].as_u64(), Some(PERIODS));
    let lp = &report["loop"];
    assert_eq!(lp["samples"].as_u64(), Some(PERIODS));
    // The plant sleeps before every period but the first (the handshake);
    // a period it starts behind schedule is counted, not timed.
    let behind = lp["behind_schedule"].as_u64().expect("behind_schedule");
    assert_summary("loop wake-up", &lp["wakeup"], PERIODS - 1 - behind);
    let answered = lp["answered"].as_u64().expect("answered");
    let misses = lp["deadline_misses"].as_u64().expect("misses");
    assert_eq!(answered + misses, PERIODS, "{lp}");
    // Round trips are recorded for the answered periods after the first.
    assert_summary("loop round trip", &lp["round_trip"], answered - 1);
    assert_summary("compute", &report["compute"]["step"], PERIODS);
    assert!(report["sched_fifo"]["granted"].is_boolean());
}
