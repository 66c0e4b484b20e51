//! `hinf bench loop` and `hinf bench periodic` (run by `loopbench`) run every
//! mode across processes and report what they promise: the rounds and sample
//! counts asked for, percentiles in order, every ratio with its spread. The
//! reports are read through their types (`hinf_loop::bench`). No timing is
//! asserted (speed is the command's output, not a test's).

use std::process::Command;

use hinf_loop::bench::{
    CSV_FILE, LoopMode, LoopReport, PeriodicReport, REPORT_FILE, Ratio, SVG_FILE,
};
use hinf_loop::latency::{LatencySummary, Placement};
use integration_tests::{bin, scratch_dir, unique_run_id};
use serde::de::DeserializeOwned;

/// Round trips per mode and round: enough for every percentile to be a
/// distinct sample, few enough for CI (plus the fixed warm-up of each run).
const SAMPLES: u64 = 300;

/// Rounds: two, so that the order flips once and the medians are over rounds.
const ROUNDS: usize = 2;

/// Run `hinf` and parse the last JSON line of its stdout as a `T`.
fn run_report<T: DeserializeOwned>(args: &[&str]) -> T {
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
    serde_json::from_str(line).unwrap_or_else(|e| panic!("hinf {args:?}: {e}: {line}"))
}

/// p50 ≤ p90 ≤ p99 ≤ p99.9 ≤ max, all positive, and `samples` as expected.
fn assert_summary(name: &str, s: &LatencySummary, samples: u64) {
    assert_eq!(s.samples, samples, "{name}: {s:?}");
    let v = [s.p50_us, s.p90_us, s.p99_us, s.p999_us, s.max_us];
    assert!(v[0] > 0.0, "{name}: {s:?}");
    assert!(v.windows(2).all(|w| w[0] <= w[1]), "{name}: {s:?}");
}

#[test]
fn bench_loop_measures_every_mode_across_processes_in_rounds() {
    let _turn = integration_tests::both_cores();
    let dir = scratch_dir(&unique_run_id("bench-loop"));
    let (n, rounds) = (SAMPLES.to_string(), ROUNDS.to_string());
    let out = dir.display().to_string();
    // `none`: no pinning, so the test runs on any machine; the poll modes then
    // may share a core and are slow, which is the point of the placement flag.
    let report: LoopReport = run_report(&[
        "bench",
        "loop",
        "--rounds",
        &rounds,
        "--samples",
        &n,
        "--placement",
        "none",
        "--json",
        "--out",
        &out,
    ]);
    assert_eq!(report.placement, Placement::None);
    assert_eq!(
        (report.rounds, report.samples_per_round),
        (ROUNDS, SAMPLES as usize)
    );
    assert!(
        report.note.is_some(),
        "placement none carries the busy-polling caveat"
    );
    let modes: Vec<LoopMode> = report.modes.iter().map(|m| m.mode).collect();
    assert_eq!(modes, LoopMode::ALL);
    for m in &report.modes {
        let name = m.mode.as_str();
        assert_eq!(m.rounds.len(), ROUNDS, "{name}");
        for (k, s) in m.rounds.iter().enumerate() {
            assert_summary(&format!("{name} round {k}"), s, SAMPLES);
        }
        assert_summary(
            &format!("{name} pooled"),
            &m.pooled.summary,
            SAMPLES * ROUNDS as u64,
        );
        for o in [m.p50_us, m.p99_us] {
            assert!(o.min <= o.median && o.median <= o.max, "{name}: {o:?}");
        }
        assert!(m.p50_us.median <= m.p99_us.median, "{name}");
        assert!(
            m.pooled
                .cdf
                .windows(2)
                .all(|w| w[0].0 < w[1].0 && w[0].1 <= w[1].1),
            "{name}: the pooled CDF increases"
        );
    }
    let ratios: Vec<Ratio> = report.ratios.iter().map(|r| r.ratio).collect();
    assert_eq!(ratios, Ratio::ALL);
    for r in &report.ratios {
        assert_eq!(r.per_round.len(), ROUNDS, "{:?}", r.ratio);
        let o = r.of_p50;
        assert!(o.min.is_finite() && o.min > 0.0, "{r:?}");
        assert!(o.min <= o.median && o.median <= o.max, "{r:?}");
        assert_eq!(r.goal.is_some(), r.ratio.goal().is_some(), "{r:?}");
    }
    // The file is the report printed.
    assert_eq!(LoopReport::read(&dir).expect(REPORT_FILE), report);
    let csv = std::fs::read_to_string(dir.join(CSV_FILE)).unwrap();
    assert!(csv.starts_with("mode,round_trip_us,fraction_at_or_below\n"));
    assert!(
        LoopMode::ALL
            .iter()
            .all(|m| csv.contains(&format!("\n{m},")))
    );
    let svg = std::fs::read_to_string(dir.join(SVG_FILE)).unwrap();
    assert!(svg.contains("<svg") && svg.contains("loop_poll") && svg.contains("udp"));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bench_periodic_runs_the_realtime_loop_across_processes() {
    let _turn = integration_tests::both_cores();
    const RATE_HZ: u64 = 1_000;
    const PERIODS: u64 = 300;
    let seconds = (PERIODS as f64 / RATE_HZ as f64).to_string();
    let report: PeriodicReport = run_report(&[
        "bench",
        "periodic",
        "--rate",
        &RATE_HZ.to_string(),
        "--seconds",
        &seconds,
        "--json",
    ]);
    assert_eq!(report.periods, PERIODS);
    let lp = &report.across_processes;
    assert_eq!(lp.samples, PERIODS);
    // The plant sleeps before every period but the first (the handshake);
    // a period it starts behind schedule is counted, not timed.
    assert_summary("loop wake-up", &lp.wakeup, PERIODS - 1 - lp.behind_schedule);
    assert_eq!(lp.answered + lp.deadline_misses, PERIODS, "{lp:?}");
    // Round trips are recorded for the answered periods after the first.
    assert_summary("loop round trip", &lp.round_trip, lp.answered - 1);
    assert_summary("compute", &report.compute.step, PERIODS);
    assert_eq!(
        report.sched_fifo.granted,
        lp.sched_fifo.plant && lp.sched_fifo.controller && report.sched_fifo.error.is_none()
    );
}
