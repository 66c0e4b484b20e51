//! Faults of the loop across processes, with real processes and `kill -9`:
//! a dead plant, a dead controller and its replacement, incompatible peers,
//! sequence gaps and duplicates. Detection times are asserted in periods.
//!
//! Every test synchronises on the processes' event lines; the durations below
//! only bound a hang so that a broken build fails instead of hanging CI.

use std::time::Duration;

use hinf_loop::event::Event;
use hinf_loop::run_id::RunId;
use hinf_wire::clock::Monotonic;
use hinf_wire::transport::{self, ControllerPorts, PlantPorts};
use hinf_wire::{
    Hello, Measurement, PROTOCOL_VERSION, Refusal, controller_status, hello_flags, plant_status,
};
use integration_tests::{Proc, scratch_dir, unique_run_id, workspace_root};

/// Bounds a hang (a failure guard, not a synchronisation).
const HANG_GUARD: Duration = Duration::from_secs(60);

/// The design every fault and admission test runs (through `plant` and `controller`): ts = 0.05 s.
const DESIGN: &str = "smith-k0.5";

/// Its sample period, s (designs/smith-k0.5.toml).
const TS: f64 = 0.05;

/// The controller's own deadline on the plant (controller-node's default): it
/// must notice a dead plant within two periods.
const PLANT_LOSS_BOUND_PERIODS: f64 = 2.0;

/// Missed answers after which the plant declares its controller lost
/// (plant-sim's default).
pub(crate) const CONTROLLER_LOSS_PERIODS: u64 = 2;

/// How close a rejoining controller's first actuation comes to the held one,
/// relative to max(1, |u|): Q31 output rounding (±10 full scale: 5e-9) and the
/// preset's pin window, with margin. A restart from rest misses by O(0.1–1).
pub(crate) const BUMP_TOL: f64 = 1e-6;

pub(crate) fn design_file() -> String {
    workspace_root()
        .join("designs")
        .join(format!("{DESIGN}.toml"))
        .display()
        .to_string()
}

pub(crate) fn args(list: &[&str]) -> Vec<String> {
    list.iter().map(|s| s.to_string()).collect()
}

pub(crate) fn plant(run: &str, extra: &[&str]) -> Proc {
    let mut a = args(&["--design", &design_file(), "--run-id", run]);
    a.extend(args(extra));
    Proc::spawn("plant-sim", &a)
}

pub(crate) fn controller(run: &str, extra: &[&str]) -> Proc {
    let mut a = args(&["--design", DESIGN, "--run-id", run]);
    a.extend(args(extra));
    Proc::spawn("controller-node", &a)
}

#[test]
fn the_controller_notices_a_dead_plant_within_two_periods() {
    let run = unique_run_id("plant-dies");
    let mut p = plant(
        &run,
        &[
            "--mode",
            "realtime",
            "--steps",
            "100000",
            "--progress-every",
            "1",
        ],
    );
    let mut c = controller(&run, &["--on-plant-lost", "exit"]);
    c.event("joined", HANG_GUARD);
    p.progressed(10, HANG_GUARD);
    p.kill9();
    let Event::PlantLost {
        silent_periods: periods,
        ..
    } = c.event("plant_lost", HANG_GUARD)
    else {
        unreachable!("event() returns the event named")
    };
    assert!(
        periods <= PLANT_LOSS_BOUND_PERIODS,
        "dead plant noticed after {periods} periods, bound {PLANT_LOSS_BOUND_PERIODS}"
    );
    // Not before its own deadline of 1.5 periods: silence of one period is normal.
    assert!(
        periods > 1.0,
        "plant declared lost after only {periods} periods"
    );
    let status = c.wait_exit(HANG_GUARD);
    assert_eq!(status.code(), Some(3), "stderr: {}", c.stderr());
    assert!(c.stderr().contains("plant lost"), "stderr: {}", c.stderr());
}

#[test]
fn a_controller_told_to_wait_serves_the_next_plant() {
    let run = unique_run_id("plant-replaced");
    let mut p1 = plant(
        &run,
        &[
            "--mode",
            "realtime",
            "--steps",
            "100000",
            "--progress-every",
            "1",
        ],
    );
    let mut c = controller(&run, &["--on-plant-lost", "wait"]);
    c.event("joined", HANG_GUARD);
    p1.progressed(5, HANG_GUARD);
    p1.kill9();
    let Event::PlantLost { silent_periods, .. } = c.event("plant_lost", HANG_GUARD) else {
        unreachable!("event() returns the event named")
    };
    assert!(silent_periods <= PLANT_LOSS_BOUND_PERIODS);
    let steps = 30;
    let mut p2 = plant(&run, &["--mode", "realtime", "--steps", &steps.to_string()]);
    assert!(
        p2.wait_exit(HANG_GUARD).success(),
        "stderr: {}",
        p2.stderr()
    );
    let summary = p2.plant_summary(HANG_GUARD);
    assert_eq!(summary.samples, steps);
    // The waiting controller answered the new plant (and ended with it: exit 0 below).
    assert!(summary.answered > 0, "{summary:?}");
    assert!(c.wait_exit(HANG_GUARD).success(), "stderr: {}", c.stderr());
    let cs = c.controller_summary(HANG_GUARD);
    // At least the loss and the new plant (a stalled machine may add a false loss and rejoin).
    assert!(cs.joins >= 2, "{cs:?}");
    assert!(cs.plant_losses >= 1, "{cs:?}");
}

#[test]
fn a_dead_controller_gets_the_safe_actuation_and_a_successor_reenters_without_a_bump() {
    let run = unique_run_id("controller-dies");
    let dir = scratch_dir(&run);
    let records = dir.join("records.csv");
    let steps = 80;
    let mut p = plant(
        &run,
        &[
            "--mode",
            "realtime",
            "--steps",
            &steps.to_string(),
            "--progress-every",
            "1",
            "--records",
            &records.display().to_string(),
        ],
    );
    let mut c1 = controller(&run, &[]);
    c1.event("joined", HANG_GUARD);
    p.progressed(20, HANG_GUARD);
    c1.kill9();
    let Event::ControllerLost {
        k: k_lost,
        last_answered,
        safe_u: held,
        ..
    } = p.event("controller_lost", HANG_GUARD)
    else {
        unreachable!("event() returns the event named")
    };
    let last = last_answered.expect("the lost controller had answered");
    assert!(
        k_lost - last <= CONTROLLER_LOSS_PERIODS,
        "controller loss noticed {} periods after its last answer (bound {CONTROLLER_LOSS_PERIODS})",
        k_lost - last
    );
    // Not the subject here: a stall of the machine must not end the successor.
    let mut c2 = controller(&run, &["--plant-timeout", "10periods"]);
    let Event::Joined {
        k: k_join, u_hold, ..
    } = p.wait_for("the successor's join", HANG_GUARD, |e| {
        matches!(e, Event::Joined { resume: true, .. })
    })
    else {
        unreachable!("wait_for returns a join")
    };
    let c2_joined = c2.event("joined", HANG_GUARD);
    assert!(
        matches!(
            c2_joined,
            Event::Joined {
                preset: Some(true),
                ..
            }
        ),
        "{c2_joined:?}"
    );
    assert!(p.wait_exit(HANG_GUARD).success(), "stderr: {}", p.stderr());
    assert!(
        c2.wait_exit(HANG_GUARD).success(),
        "stderr: {}",
        c2.stderr()
    );

    let rows = hinf_loop::records::read(&records).unwrap();
    assert_eq!(rows.len(), steps);
    assert_eq!(u_hold, held, "the held u is what the successor is told");
    // From the first miss to the join, the plant holds the last u exactly.
    for r in &rows[(last + 1) as usize..k_join as usize] {
        assert_eq!(r.u, held, "k = {}: the safe actuation is the held u", r.k);
        assert_ne!(r.status & plant_status::SAFE_ACTUATION, 0, "k = {}", r.k);
    }
    // The successor answers its first sample in time, continuing from the held u.
    let first = &rows[k_join as usize];
    assert_ne!(first.status & plant_status::RESUME, 0);
    assert_eq!(
        first.status & plant_status::SAFE_ACTUATION,
        0,
        "the successor's first answer was late"
    );
    assert!(
        (first.u - held).abs() <= BUMP_TOL * held.abs().max(1.0),
        "bump at re-entry: u[{k_join}] = {} after holding {held}",
        first.u
    );
    let summary = p.plant_summary(HANG_GUARD);
    assert_eq!(summary.controller_losses, 1, "{summary:?}");
    assert_eq!(summary.joins, 2, "{summary:?}");
    std::fs::remove_dir_all(&dir).ok();
}

/// A fake controller speaking another protocol version is refused by the
/// real plant, with the reason code; the plant's run goes on, and a real
/// controller that comes next runs it to the end.
#[test]
fn a_plant_refuses_a_controller_of_another_protocol_version_and_goes_on() {
    let run = unique_run_id("bad-controller");
    let steps = 10;
    let mut p = plant(&run, &["--mode", "lockstep", "--steps", &steps.to_string()]);
    // The plant's hello subscriber exists once it reports ready.
    p.event("ready", HANG_GUARD);
    transport::quiet_iceoryx2_log();
    let ports = ControllerPorts::open(&run.parse::<RunId>().unwrap()).unwrap();
    let hello = Hello {
        version: PROTOCOL_VERSION + 1,
        flags: 0,
        session: 7,
        pid: std::process::id(),
        reserved: 0,
        ts: TS,
        plant_identity: hinf_wire::NO_IDENTITY,
    };
    transport::publish(&ports.hellos, hello).unwrap();
    let Event::Rejected {
        reason, message, ..
    } = p.event("rejected", HANG_GUARD)
    else {
        unreachable!("event() returns the event named")
    };
    assert_eq!(reason, "version");
    assert!(
        message.contains("incompatible wire protocol")
            && message.contains(&format!("version {}", PROTOCOL_VERSION + 1))
            && message.contains(&format!("version {PROTOCOL_VERSION}")),
        "{message}"
    );
    // The refusal reached the controller's side as a measurement of its session.
    let m = transport::take(&ports.measurements)
        .unwrap()
        .expect("a refusal");
    assert_eq!(
        (m.session, m.status & plant_status::REJECTED, m.reason),
        (7, plant_status::REJECTED, Refusal::Version.code())
    );
    drop(ports);
    // The plant still waits for a controller: a real one runs it to the end.
    let mut c = controller(&run, &[]);
    assert!(p.wait_exit(HANG_GUARD).success(), "stderr: {}", p.stderr());
    assert!(c.wait_exit(HANG_GUARD).success(), "stderr: {}", c.stderr());
    let summary = p.plant_summary(HANG_GUARD);
    assert_eq!((summary.refused, summary.joins), (1, 1), "{summary:?}");
    assert_eq!(summary.answered, steps, "{summary:?}");
}

/// Wait for a hello on the fake plant's ports (the controller repeats it).
fn await_hello(ports: &PlantPorts) -> Hello {
    let give_up = Monotonic::now().after(HANG_GUARD);
    loop {
        if let Some(h) = transport::take(&ports.hellos).unwrap() {
            return h;
        }
        assert!(!give_up.has_passed(), "no hello from the controller");
        std::thread::yield_now();
    }
}

/// A fake plant speaking another protocol version is refused by the real
/// controller, which tells it why (an actuation with the reason code) and
/// goes on looking; when no compatible plant comes, it says that this is why.
#[test]
fn a_controller_refuses_a_plant_of_another_protocol_version() {
    let run = unique_run_id("bad-plant");
    transport::quiet_iceoryx2_log();
    let ports = PlantPorts::open(&run.parse::<RunId>().unwrap()).unwrap();
    let mut c = controller(&run, &["--hello-timeout=1s"]);
    let h = await_hello(&ports);
    let m = Measurement {
        version: PROTOCOL_VERSION + 1,
        status: plant_status::LOCKSTEP,
        pid: std::process::id(),
        session: h.session,
        plant: FAKE_PLANT,
        ts: TS,
        ..Default::default()
    };
    transport::publish(&ports.measurements, m).unwrap();
    transport::notify(&ports.y_ready, h.flags & hello_flags::EVENT_WAKE != 0).unwrap();
    let Event::Refused { plant, reason, .. } = c.event("refused", HANG_GUARD) else {
        unreachable!("event() returns the event named")
    };
    assert_eq!((plant, reason.as_str()), (FAKE_PLANT, "version"));
    let give_up = Monotonic::now().after(HANG_GUARD);
    let a = loop {
        if let Some(a) = transport::take(&ports.actuations).unwrap() {
            break a;
        }
        assert!(!give_up.has_passed(), "no refusal from the controller");
        std::thread::yield_now();
    };
    assert_eq!(
        (a.plant, a.status & controller_status::REFUSED, a.reason),
        (
            FAKE_PLANT,
            controller_status::REFUSED,
            Refusal::Version.code()
        )
    );
    assert_eq!(
        c.wait_exit(HANG_GUARD).code(),
        Some(4),
        "stderr: {}",
        c.stderr()
    );
    let err = c.stderr();
    assert!(
        err.contains("the plant speaks version")
            && err.contains(&format!("{}", PROTOCOL_VERSION + 1))
            && err.contains("no plant answered"),
        "stderr: {err}"
    );
}

#[test]
fn a_service_with_another_payload_type_is_a_clear_error() {
    use hinf_wire::iceoryx2::prelude::*;
    let run = unique_run_id("bad-type");
    transport::quiet_iceoryx2_log();
    let node = NodeBuilder::new()
        .config(transport::config().unwrap())
        .create::<ipc::Service>()
        .unwrap();
    let name = ServiceName::new(&run.parse::<RunId>().unwrap().service("y")).unwrap();
    let _other = node
        .service_builder(&name)
        .publish_subscribe::<[u64; 3]>()
        .open_or_create()
        .unwrap();
    let mut p = plant(&run, &["--steps", "10"]);
    assert_eq!(
        p.wait_exit(HANG_GUARD).code(),
        Some(4),
        "stderr: {}",
        p.stderr()
    );
    assert!(
        p.stderr().contains("incompatible wire type"),
        "stderr: {}",
        p.stderr()
    );
}

/// The plant instance a fake plant of these tests calls itself.
const FAKE_PLANT: u64 = 0xFA4E;

/// A fake plant skips one sequence number and repeats another: the real
/// controller counts both and reports each as it happens.
#[test]
fn sequence_gaps_and_duplicates_are_counted_and_reported() {
    let run = unique_run_id("gaps");
    transport::quiet_iceoryx2_log();
    let ports = PlantPorts::open(&run.parse::<RunId>().unwrap()).unwrap();
    let mut c = controller(&run, &[]);
    let h = await_hello(&ports);
    let events = h.flags & hello_flags::EVENT_WAKE != 0;
    let send = |seq: u64, status: u32| {
        let m = Measurement {
            version: PROTOCOL_VERSION,
            status: plant_status::LOCKSTEP | status,
            reason: 0,
            pid: std::process::id(),
            seq,
            session: h.session,
            plant: FAKE_PLANT,
            t: seq as f64 * TS,
            ts: TS,
            y: 0.0,
            r: 1.0,
            u_applied: 0.0,
        };
        transport::publish(&ports.measurements, m).unwrap();
        transport::notify(&ports.y_ready, events).unwrap();
    };
    let answer = |seq: u64| {
        let give_up = Monotonic::now().after(HANG_GUARD);
        loop {
            if let Some(a) = transport::take(&ports.actuations).unwrap() {
                assert_eq!(a.seq, seq);
                return a;
            }
            assert!(!give_up.has_passed(), "no answer to {seq}");
            std::thread::yield_now();
        }
    };
    for seq in [0, 1] {
        send(seq, 0);
        answer(seq);
    }
    send(3, 0); // 2 is missing
    answer(3);
    let Event::Anomaly { seq, missing, .. } = c.wait_for(
        "a gap report",
        HANG_GUARD,
        |e| matches!(e, Event::Anomaly { kind, .. } if kind == "gap"),
    ) else {
        unreachable!("wait_for returns an anomaly")
    };
    assert_eq!((seq, missing), (3, Some(1)));
    send(3, 0); // again
    c.wait_for(
        "a duplicate report",
        HANG_GUARD,
        |e| matches!(e, Event::Anomaly { kind, .. } if kind == "duplicate"),
    );
    send(4, 0);
    answer(4);
    send(5, plant_status::FINAL);
    assert!(c.wait_exit(HANG_GUARD).success(), "stderr: {}", c.stderr());
    let s = c.controller_summary(HANG_GUARD);
    assert_eq!((s.samples, s.lost, s.duplicated), (4, 1, 1), "{s:?}");
    assert!(!s.contiguous, "{s:?}");
}

/// With a configured safe actuation the plant applies that value, not the last u.
#[test]
fn a_configured_safe_actuation_replaces_a_dead_controller() {
    let run = unique_run_id("safe-value");
    let dir = scratch_dir(&run);
    let records = dir.join("records.csv");
    let safe = 0.25;
    let steps = 40;
    let mut p = plant(
        &run,
        &[
            "--mode",
            "realtime",
            "--steps",
            &steps.to_string(),
            "--progress-every",
            "1",
            "--safe",
            &safe.to_string(),
            "--records",
            &records.display().to_string(),
        ],
    );
    let mut c = controller(&run, &[]);
    c.event("joined", HANG_GUARD);
    p.progressed(10, HANG_GUARD);
    c.kill9();
    let Event::ControllerLost {
        last_answered,
        safe_u,
        ..
    } = p.event("controller_lost", HANG_GUARD)
    else {
        unreachable!("event() returns the event named")
    };
    assert_eq!(safe_u, safe);
    assert!(p.wait_exit(HANG_GUARD).success(), "stderr: {}", p.stderr());
    let rows = hinf_loop::records::read(&records).unwrap();
    let last = last_answered.expect("the lost controller had answered") as usize;
    assert!(
        rows[..=last]
            .iter()
            .all(|r| r.status & plant_status::SAFE_ACTUATION == 0 || r.u == safe)
    );
    for r in &rows[last + 1..] {
        assert_eq!(r.u, safe, "k = {}", r.k);
        assert_ne!(r.status & plant_status::SAFE_ACTUATION, 0, "k = {}", r.k);
    }
    std::fs::remove_dir_all(&dir).ok();
}
