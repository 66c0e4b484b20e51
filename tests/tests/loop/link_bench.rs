//! `hinf bench loop --link zenoh` (run by `loopbench`): the local loop, the
//! loop through two domains and two tunnels, and raw zenoh, in alternating
//! rounds. A tiny run's report is well-formed and counts every round trip
//! of every mode and round; `bench periodic --link` is refused with its
//! reason. No timing is asserted.
//!
//! Skips (saying how to build) without `hinf-link/`'s binaries; fails then
//! with `HINF_REQUIRE_LINK=1`, as `link_zenoh.rs`.

use std::process::Command;

use hinf_loop::bench::{CSV_FILE, LoopMode, LoopReport, Ratio, SVG_FILE};
use hinf_loop::latency::LatencySummary;
use hinf_loop::link::LinkKind;
use integration_tests::{bin, scratch_dir, unique_run_id};

/// Round trips per mode and round: every percentile a distinct sample.
const SAMPLES: u64 = 200;

/// Rounds: three, so the order flips and flips back.
const ROUNDS: usize = 3;

/// Set to 1 (CI does) and missing link binaries fail the test.
const REQUIRE_ENV: &str = "HINF_REQUIRE_LINK";

/// Whether the tunnel and the ping-pong are built; when not, how to build them.
fn link_ready() -> bool {
    let missing = match hinf_loop::link::pingpong_binary() {
        Ok(_) => return true,
        Err(e) => e.to_string(),
    };
    if std::env::var(REQUIRE_ENV).is_ok_and(|v| v == "1") {
        panic!("{REQUIRE_ENV}=1 and {missing}");
    }
    eprintln!("SKIPPED (the link benchmark needs hinf-link/'s binaries): {missing}");
    false
}

/// p50 ≤ p90 ≤ p99 ≤ p99.9 ≤ max, all positive, and `samples` as expected.
fn assert_summary(name: &str, s: &LatencySummary, samples: u64) {
    assert_eq!(s.samples, samples, "{name}: {s:?}");
    let v = [s.p50_us, s.p90_us, s.p99_us, s.p999_us, s.max_us];
    assert!(v[0] > 0.0, "{name}: {s:?}");
    assert!(v.windows(2).all(|w| w[0] <= w[1]), "{name}: {s:?}");
}

#[test]
fn bench_loop_link_counts_every_round_trip_of_every_mode() {
    if !link_ready() {
        return;
    }
    let _turn = integration_tests::both_cores();
    let dir = scratch_dir(&unique_run_id("bench-link"));
    let out = dir.display().to_string();
    let (n, rounds) = (SAMPLES.to_string(), ROUNDS.to_string());
    let o = Command::new(bin("hinf"))
        .args(["bench", "loop", "--link", "zenoh", "--placement", "none"])
        .args([
            "--rounds",
            &rounds,
            "--samples",
            &n,
            "--json",
            "--out",
            &out,
        ])
        .output()
        .expect("run hinf");
    assert!(
        o.status.success(),
        "hinf bench loop --link zenoh: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let stdout = String::from_utf8_lossy(&o.stdout);
    let line = stdout
        .lines()
        .rev()
        .find(|l| l.starts_with('{'))
        .unwrap_or_else(|| panic!("no JSON in {stdout}"));
    let report: LoopReport = serde_json::from_str(line).expect("a loop report");
    assert_eq!(report.link, Some(LinkKind::Zenoh));
    assert_eq!(
        (report.rounds, report.samples_per_round),
        (ROUNDS, SAMPLES as usize)
    );
    assert_eq!(
        report.payload_bytes,
        std::mem::size_of::<hinf_wire::Measurement>()
    );
    let modes: Vec<LoopMode> = report.modes.iter().map(|m| m.mode).collect();
    assert_eq!(modes, LoopMode::LINK);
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
    }
    let ratios: Vec<Ratio> = report.ratios.iter().map(|r| r.ratio).collect();
    assert_eq!(ratios, Ratio::LINK);
    for r in &report.ratios {
        assert_eq!(r.per_round.len(), ROUNDS, "{:?}", r.ratio);
        // Each round's ratio is that round's two p50s divided.
        let num = report.mode(r.numerator).unwrap();
        let den = report.mode(r.denominator).unwrap();
        for (k, q) in r.per_round.iter().enumerate() {
            assert_eq!(*q, num.rounds[k].p50_us / den.rounds[k].p50_us, "{r:?}");
        }
        let o = r.of_p50;
        assert!(o.min.is_finite() && o.min > 0.0, "{r:?}");
        assert!(o.min <= o.median && o.median <= o.max, "{r:?}");
    }
    assert_eq!(LoopReport::read(&dir).expect("latency.json"), report);
    let csv = std::fs::read_to_string(dir.join(CSV_FILE)).unwrap();
    assert!(
        LoopMode::LINK
            .iter()
            .all(|m| csv.contains(&format!("\n{m},")))
    );
    let svg = std::fs::read_to_string(dir.join(SVG_FILE)).unwrap();
    assert!(svg.contains("tunnel") && svg.contains("raw_zenoh"));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bench_periodic_refuses_a_link_saying_why() {
    let o = Command::new(bin("hinf"))
        .args(["bench", "periodic", "--link", "zenoh"])
        .output()
        .expect("run hinf");
    assert_eq!(o.status.code(), Some(2), "invalid input");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("does not take --link zenoh") && err.contains("bench loop --link zenoh"),
        "{err}"
    );
}
