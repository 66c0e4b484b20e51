//! The loop's admission rules with real processes: one plant and one
//! controller per run id, a second of either refused with the run id named
//! and the first run going on; a law for another plant refused with its
//! reason; two `hinf run`s on one run id never both succeed; a stalled
//! controller rejoins, a stalled plant is waited out (SIGSTOP/SIGCONT, a
//! deterministic stall).
//!
//! Every test synchronises on the processes' event lines; the durations below
//! only bound a hang.

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::Duration;

use hinf_loop::event::Event;
use hinf_loop::exit::Exit;
use hinf_loop::run_id::RunId;
use hinf_wire::clock::Monotonic;
use hinf_wire::transport::{self, ControllerPorts, PlantPorts};
use hinf_wire::{
    Actuation, Hello, Measurement, PROTOCOL_VERSION, Refusal, controller_status, plant_status,
};
use integration_tests::{Proc, bin, read_run_json, scratch_dir, unique_run_id, workspace_root};

use crate::loop_faults::{args, controller, design_file, plant};

/// Bounds a hang (a failure guard, not a synchronisation).
const HANG_GUARD: Duration = Duration::from_secs(60);

fn signal(p: &Proc, sig: i32) {
    // SAFETY: kill(2) on a child we started and have not reaped.
    let rc = unsafe { libc::kill(p.pid() as i32, sig) };
    assert_eq!(rc, 0, "kill({}, {sig})", p.pid());
}

fn refused_as_taken(p: &mut Proc, run: &str) {
    let status = p.wait_exit(HANG_GUARD);
    assert_eq!(
        status.code(),
        Some(i32::from(Exit::RunTaken.code())),
        "stderr: {}",
        p.stderr()
    );
    assert!(
        p.stderr().contains(&format!("run id {run} is taken")),
        "stderr: {}",
        p.stderr()
    );
}

#[test]
fn a_second_plant_on_a_run_id_is_refused_and_the_first_runs_on() {
    let run = unique_run_id("two-plants");
    let steps = 40;
    let mut p1 = plant(&run, &["--mode", "lockstep", "--steps", &steps.to_string()]);
    p1.event("ready", HANG_GUARD);
    let mut p2 = plant(&run, &["--mode", "lockstep", "--steps", "10"]);
    refused_as_taken(&mut p2, &run);
    let mut c = controller(&run, &[]);
    assert!(
        p1.wait_exit(HANG_GUARD).success(),
        "stderr: {}",
        p1.stderr()
    );
    assert!(c.wait_exit(HANG_GUARD).success(), "stderr: {}", c.stderr());
    let s = p1.plant_summary(HANG_GUARD);
    assert_eq!((s.answered, s.joins), (steps, 1), "{s:?}");
    assert!(s.contiguous, "{s:?}");
}

#[test]
fn a_second_controller_on_a_run_id_is_refused_and_the_first_runs_on() {
    let run = unique_run_id("two-controllers");
    let mut c1 = controller(&run, &[]);
    c1.event("ready", HANG_GUARD);
    let mut c2 = controller(&run, &[]);
    refused_as_taken(&mut c2, &run);
    let steps = 40;
    let mut p = plant(&run, &["--mode", "lockstep", "--steps", &steps.to_string()]);
    assert!(p.wait_exit(HANG_GUARD).success(), "stderr: {}", p.stderr());
    assert!(
        c1.wait_exit(HANG_GUARD).success(),
        "stderr: {}",
        c1.stderr()
    );
    let s = p.plant_summary(HANG_GUARD);
    assert_eq!((s.answered, s.joins), (steps, 1), "{s:?}");
    let Event::Joined { pid, .. } = p.event("joined", HANG_GUARD) else {
        unreachable!("event() returns the event named")
    };
    assert_eq!(pid, Some(c1.pid()), "the plant served the first controller");
}

/// The law of the same design with the plant's gain negated: the same ts,
/// weights and name, another plant.
fn blob_for_another_plant(dir: &Path) -> String {
    let mut design = hinf::design::Design::load(Path::new(&design_file())).unwrap();
    design.problem.plant.num = hinf::model::poly::Poly::from_desc(&[-2.0]);
    let generated = hinf::deploy::generate_design(&design).expect("the negated plant deploys");
    let path = dir.join("other-plant.bin");
    std::fs::write(&path, &generated.blob).unwrap();
    path.display().to_string()
}

#[test]
fn a_law_for_another_plant_is_refused_and_the_plant_waits_for_its_own() {
    let run = unique_run_id("other-plant");
    let dir = scratch_dir(&run);
    let blob = blob_for_another_plant(&dir);
    let steps = 20;
    let mut p = plant(&run, &["--mode", "lockstep", "--steps", &steps.to_string()]);
    p.event("ready", HANG_GUARD);
    let mut wrong = Proc::spawn(
        "controller-node",
        &args(&["--blob", &blob, "--run-id", &run]),
    );
    assert_eq!(
        wrong.wait_exit(HANG_GUARD).code(),
        Some(i32::from(Exit::Incompatible.code())),
        "stderr: {}",
        wrong.stderr()
    );
    assert!(
        wrong.stderr().contains("designed for another plant"),
        "stderr: {}",
        wrong.stderr()
    );
    let Event::Rejected {
        reason, message, ..
    } = p.event("rejected", HANG_GUARD)
    else {
        unreachable!("event() returns the event named")
    };
    assert_eq!(reason, "design_identity");
    assert!(message.contains("plant identity"), "{message}");
    // The plant goes on: its own law runs it to the end.
    let mut c = controller(&run, &[]);
    assert!(p.wait_exit(HANG_GUARD).success(), "stderr: {}", p.stderr());
    assert!(c.wait_exit(HANG_GUARD).success(), "stderr: {}", c.stderr());
    let s = p.plant_summary(HANG_GUARD);
    assert_eq!((s.refused, s.joins, s.answered), (1, 1, steps), "{s:?}");
    std::fs::remove_dir_all(&dir).ok();
}

/// Tries of two concurrent runs (the issue saw the swap in 3 of 6).
const CONCURRENT_TRIES: usize = 4;

#[test]
fn two_hinf_runs_on_one_run_id_never_both_succeed() {
    let _cores = integration_tests::both_cores();
    for attempt in 0..CONCURRENT_TRIES {
        let run = unique_run_id(&format!("shared-{attempt}"));
        let dir = scratch_dir(&run);
        let start = |out: &str| {
            Command::new(bin("hinf"))
                .current_dir(workspace_root())
                .args(["run", &design_file(), "--mode", "lockstep"])
                .args(["--run-id", &run, "--out"])
                .arg(dir.join(out))
                .stdin(Stdio::null())
                .stdout(Stdio::null())
                .stderr(Stdio::piped())
                .spawn()
                .expect("start hinf run")
        };
        let (a, b) = (start("a"), start("b"));
        let outs = [a.wait_with_output().unwrap(), b.wait_with_output().unwrap()];
        let succeeded = outs.iter().filter(|o| o.status.success()).count();
        assert!(succeeded <= 1, "attempt {attempt}: both runs succeeded");
        for (o, out) in outs.iter().zip(["a", "b"]) {
            let err = String::from_utf8_lossy(&o.stderr);
            if o.status.success() {
                // The winner's plant was driven by its own controller only.
                let report = read_run_json(&dir.join(out));
                assert!(report.problems.is_empty(), "{:?}", report.problems);
                assert_eq!(report.plant.as_ref().map(|p| p.joins), Some(1));
            } else {
                assert_eq!(o.status.code(), Some(2), "attempt {attempt}: {err}");
                assert!(
                    err.contains(&format!("run id {run} is in use")),
                    "attempt {attempt}: {err}"
                );
            }
        }
        std::fs::remove_dir_all(&dir).ok();
    }
}

#[test]
fn a_stalled_controller_rejoins_after_sigcont() {
    let run = unique_run_id("controller-stall");
    let steps: u64 = 80;
    let mut p = plant(
        &run,
        &[
            "--mode",
            "realtime",
            "--steps",
            &steps.to_string(),
            "--progress-every",
            "1",
        ],
    );
    let mut c = controller(&run, &[]);
    c.event("joined", HANG_GUARD);
    p.progressed(10, HANG_GUARD);
    signal(&c, libc::SIGSTOP);
    // The plant declares it lost after its timeout and holds u.
    p.event("controller_lost", HANG_GUARD);
    signal(&c, libc::SIGCONT);
    let Event::Joined { k, pid, .. } = p.wait_for("the rejoin", HANG_GUARD, |e| {
        matches!(e, Event::Joined { resume: true, .. })
    }) else {
        unreachable!("wait_for returns a joined event")
    };
    assert_eq!(pid, Some(c.pid()), "the same process rejoined");
    assert!(k < steps, "rejoined at k = {k}");
    assert!(p.wait_exit(HANG_GUARD).success(), "stderr: {}", p.stderr());
    assert!(c.wait_exit(HANG_GUARD).success(), "stderr: {}", c.stderr());
    let s = p.plant_summary(HANG_GUARD);
    assert_eq!((s.controller_losses, s.joins), (1, 2), "{s:?}");
    let cs = c.controller_summary(HANG_GUARD);
    assert_eq!((cs.joins, cs.plant_losses), (2, 0), "{cs:?}");
}

#[test]
fn a_stalled_plant_is_waited_out_not_declared_lost() {
    let run = unique_run_id("plant-stall");
    let steps: u64 = 60;
    let mut p = plant(
        &run,
        &[
            "--mode",
            "realtime",
            "--steps",
            &steps.to_string(),
            "--progress-every",
            "1",
        ],
    );
    // The default: a silent plant is lost after 1.5 periods unless it is alive.
    let mut c = controller(&run, &["--on-plant-lost", "exit"]);
    c.event("joined", HANG_GUARD);
    p.progressed(10, HANG_GUARD);
    signal(&p, libc::SIGSTOP);
    let Event::PeerStalled { peer, .. } = c.event("peer_stalled", HANG_GUARD) else {
        unreachable!("event() returns the event named")
    };
    assert_eq!(peer, "plant");
    signal(&p, libc::SIGCONT);
    assert!(p.wait_exit(HANG_GUARD).success(), "stderr: {}", p.stderr());
    assert!(c.wait_exit(HANG_GUARD).success(), "stderr: {}", c.stderr());
    let cs = c.controller_summary(HANG_GUARD);
    assert_eq!(cs.plant_losses, 0, "{cs:?}");
    assert!(cs.peer_stalls >= 1, "{cs:?}");
    let s = p.plant_summary(HANG_GUARD);
    assert_eq!(s.joins, 1, "{s:?}");
}

/// What a relay or a foreign creator may do: create the run's services with
/// room for more than one sender a side. The port count then claims nothing,
/// and the handshake alone binds one plant to one controller.
fn wide_services(run: &RunId) -> (WideNode, Vec<Box<dyn std::any::Any>>) {
    use hinf_wire::iceoryx2::prelude::*;
    /// Senders a side the "relay" allows.
    const WIDE_PUBLISHERS: usize = 2;
    /// Receivers a side it allows (the real peer, a fake one, spares).
    const WIDE_SUBSCRIBERS: usize = 4;
    transport::quiet_iceoryx2_log();
    let node = NodeBuilder::new()
        .name(&NodeName::new(&format!("relay-{run}")).unwrap())
        // This user's domain, as every node of ours (iceoryx2's default would
        // also become this test process's global config).
        .config(transport::config().unwrap())
        .create::<ipc::Service>()
        .unwrap();
    let mut keep: Vec<Box<dyn std::any::Any>> = Vec::new();
    macro_rules! wide {
        ($t:ty, $what:literal) => {
            keep.push(Box::new(
                node.service_builder(&ServiceName::new(&run.service($what)).unwrap())
                    .publish_subscribe::<$t>()
                    .history_size(0)
                    .subscriber_max_buffer_size(transport::MEASUREMENT_QUEUE)
                    .enable_safe_overflow(true)
                    .max_publishers(WIDE_PUBLISHERS)
                    .max_subscribers(WIDE_SUBSCRIBERS)
                    .create()
                    .unwrap(),
            ))
        };
    }
    wide!(Measurement, "y");
    wide!(Actuation, "u");
    wide!(Hello, "hello");
    (node, keep)
}

type WideNode = hinf_wire::iceoryx2::node::Node<hinf_wire::iceoryx2::prelude::ipc::Service>;

/// Poll `take` until it yields a sample that `want` accepts.
fn await_sample<T>(
    what: &str,
    mut take: impl FnMut() -> Option<T>,
    want: impl Fn(&T) -> bool,
) -> T {
    let give_up = Monotonic::now().after(HANG_GUARD);
    loop {
        if let Some(s) = take().filter(|s| want(s)) {
            return s;
        }
        assert!(!give_up.has_passed(), "no {what}");
        std::thread::yield_now();
    }
}

/// The plant instance a fake second plant calls itself.
const FAKE_PLANT: u64 = 0x005E_C00D;

/// The session a fake second controller announces.
const FAKE_SESSION: u64 = 0x005E_C00D;

#[test]
fn where_ports_claim_nothing_the_handshake_refuses_a_second_plant_and_a_second_controller() {
    let run_text = unique_run_id("wide");
    let run: RunId = run_text.parse().unwrap();
    let (_node, _services) = wide_services(&run);
    let steps: u64 = 60;
    let mut p = plant(
        &run_text,
        &["--mode", "realtime", "--steps", &steps.to_string()],
    );
    let mut c = controller(&run_text, &[]);
    let Event::Joined { session, .. } = c.event("joined", HANG_GUARD) else {
        unreachable!("event() returns the event named")
    };

    // A second controller announces itself: the plant refuses it, run taken.
    let fake_c = ControllerPorts::open(&run).unwrap();
    let hello = Hello {
        version: PROTOCOL_VERSION,
        flags: 0,
        session: FAKE_SESSION,
        pid: std::process::id(),
        reserved: 0,
        ts: 0.05,
        plant_identity: hinf_wire::NO_IDENTITY,
    };
    transport::publish(&fake_c.hellos, hello).unwrap();
    let Event::Rejected { reason, .. } = p.event("rejected", HANG_GUARD) else {
        unreachable!("event() returns the event named")
    };
    assert_eq!(reason, "run_taken");
    let m = await_sample(
        "refusal of the second controller",
        || transport::take(&fake_c.measurements).unwrap(),
        |m| m.session == FAKE_SESSION,
    );
    assert_eq!(
        (m.status & plant_status::REJECTED, m.reason),
        (plant_status::REJECTED, Refusal::RunTaken.code())
    );

    // A second plant answers the controller's hello: the controller refuses it.
    let fake_p = PlantPorts::open(&run).unwrap();
    let m = Measurement {
        version: PROTOCOL_VERSION,
        pid: std::process::id(),
        session,
        plant: FAKE_PLANT,
        ts: 0.05,
        ..Default::default()
    };
    transport::publish(&fake_p.measurements, m).unwrap();
    transport::notify(&fake_p.y_ready, true).unwrap();
    let Event::Refused { plant, reason, .. } = c.event("refused", HANG_GUARD) else {
        unreachable!("event() returns the event named")
    };
    assert_eq!((plant, reason.as_str()), (FAKE_PLANT, "run_taken"));
    let a = await_sample(
        "refusal of the second plant",
        || transport::take(&fake_p.actuations).unwrap(),
        |a| a.plant == FAKE_PLANT,
    );
    assert_eq!(
        (a.status & controller_status::REFUSED, a.reason),
        (controller_status::REFUSED, Refusal::RunTaken.code())
    );

    // Neither refusal ended the first pair's run.
    assert!(p.wait_exit(HANG_GUARD).success(), "stderr: {}", p.stderr());
    assert!(c.wait_exit(HANG_GUARD).success(), "stderr: {}", c.stderr());
    let s = p.plant_summary(HANG_GUARD);
    assert_eq!((s.refused, s.joins, s.samples), (1, 1, steps), "{s:?}");
    let cs = c.controller_summary(HANG_GUARD);
    assert_eq!((cs.refused, cs.joins), (1, 1), "{cs:?}");
}
