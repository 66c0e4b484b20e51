//! A non-finite u never reaches the plant (issue 13, item 1): the real plant process in
//! lockstep, a fake controller that answers some samples with NaN or ±∞. The plant applies
//! the safe actuation for those periods, flags them `SAFE_ACTUATION` in its records, counts
//! them in its summary and does not call the run contiguous.
//!
//! The test synchronises on the plant's event lines and on its measurements; the duration
//! below only bounds a hang so that a broken build fails instead of hanging CI.

use std::time::Duration;

use hinf_loop::records::status;
use hinf_loop::run_id::RunId;
use hinf_wire::clock::Monotonic;
use hinf_wire::transport::{self, ControllerPorts};
use hinf_wire::{Actuation, Hello, PROTOCOL_VERSION, plant_status};
use integration_tests::{Proc, scratch_dir, unique_run_id, workspace_root};

/// Bounds a hang (a failure guard, not a synchronisation).
const HANG_GUARD: Duration = Duration::from_secs(60);

/// The design the plant runs: ts = 0.05 s.
const DESIGN: &str = "smith-k0.5";

/// Its sample period, s (designs/smith-k0.5.toml).
const TS: f64 = 0.05;

/// Periods the plant runs.
const STEPS: u64 = 10;

/// The fake controller's session (any non-zero number).
const SESSION: u64 = 0x5eed;

/// The fake controller's answer to sample k: NaN at 3 and 4, +∞ at 6, −∞ at 7, else a
/// finite ramp.
fn answer(k: u64) -> f64 {
    match k {
        3 | 4 => f64::NAN,
        6 => f64::INFINITY,
        7 => f64::NEG_INFINITY,
        _ => 0.1 * (k + 1) as f64,
    }
}

#[test]
fn a_plant_fed_nan_or_infinity_applies_the_safe_value_flags_and_counts_it() {
    let run = unique_run_id("nonfinite-u");
    let dir = scratch_dir(&run);
    let records = dir.join("records.csv");
    let design = workspace_root()
        .join("designs")
        .join(format!("{DESIGN}.toml"));
    let args: Vec<String> = [
        "--design",
        &design.display().to_string(),
        "--run-id",
        &run,
        "--mode",
        "lockstep",
        "--wait",
        "poll",
        "--steps",
        &STEPS.to_string(),
        "--records",
        &records.display().to_string(),
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    let mut p = Proc::spawn("plant-sim", &args);
    // The plant's hello subscriber exists once it reports ready.
    p.event("ready", HANG_GUARD);
    transport::quiet_iceoryx2_log();
    let ports = ControllerPorts::open(&run.parse::<RunId>().unwrap()).unwrap();
    let hello = Hello {
        version: PROTOCOL_VERSION,
        flags: 0,
        session: SESSION,
        pid: std::process::id(),
        reserved: 0,
        ts: TS,
        plant_identity: hinf_wire::NO_IDENTITY,
    };
    transport::publish(&ports.hellos, hello).unwrap();
    let give_up = Monotonic::now().after(HANG_GUARD);
    loop {
        assert!(!give_up.has_passed(), "the plant stopped measuring");
        let Some(m) = transport::take(&ports.measurements).unwrap() else {
            std::thread::yield_now();
            continue;
        };
        assert_eq!(m.session, SESSION, "{m:?}");
        if m.status & plant_status::FINAL != 0 {
            break;
        }
        let a = Actuation {
            version: PROTOCOL_VERSION,
            seq: m.seq,
            session: SESSION,
            plant: m.plant,
            u: answer(m.seq),
            ..Default::default()
        };
        transport::publish(&ports.actuations, a).unwrap();
    }
    let summary = p.plant_summary(HANG_GUARD);
    assert!(p.wait_exit(HANG_GUARD).success(), "stderr: {}", p.stderr());
    assert!(
        p.stderr().contains("applying the safe actuation"),
        "stderr: {}",
        p.stderr()
    );

    let bad: Vec<u64> = (0..STEPS).filter(|&k| !answer(k).is_finite()).collect();
    let bad_count = bad.len() as u64;
    assert_eq!(summary.nonfinite_actuations, bad_count, "{summary:?}");
    assert_eq!(summary.safe_periods, bad_count, "{summary:?}");
    assert_eq!(summary.answered, STEPS - bad_count, "{summary:?}");
    assert!(!summary.contiguous, "{summary:?}");

    let rows = hinf_loop::records::read(&records).unwrap();
    assert_eq!(rows.len() as u64, STEPS);
    let mut held = 0.0;
    for row in &rows {
        let safe = row.status & status::SAFE_ACTUATION != 0;
        assert!(row.u.is_finite(), "{row:?}");
        if bad.contains(&row.k) {
            // The default safe actuation holds the last applied u.
            assert!(safe, "{row:?}");
            assert_eq!(row.u, held, "{row:?}");
        } else {
            assert!(!safe, "{row:?}");
            assert_eq!(row.u, answer(row.k), "{row:?}");
        }
        assert!(row.y.is_finite(), "{row:?}");
        held = row.u;
    }
    std::fs::remove_dir_all(&dir).ok();
}
