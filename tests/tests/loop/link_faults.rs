//! Faults across the zenoh link (issue #17): a tunnel killed with SIGKILL
//! in the middle of a realtime `hinf run --link zenoh` is a lost controller
//! for the plant (safe actuation, counted); `hinf run` restarts the tunnel
//! (same endpoint, domain and arguments), the controller, which waits for
//! its plant with `--link`, rejoins through the plant's admission rules, and
//! the run completes. run.json's `link.restarts` names the dead tunnel and
//! its successor.
//!
//! Real processes; every wait is a poll with a hang guard. Like the other
//! link tests they pass, saying so, without the tunnel binary, and fail
//! under `HINF_REQUIRE_LINK=1`.

use std::process::{Command, Stdio};

use hinf_loop::event::Event;
use hinf_loop::link::{Side, TUNNEL_BIN};
use hinf_loop::report::{ChildExit, Outcome};
use hinf_wire::plant_status;
use integration_tests::{bin, read_run_json, scratch_dir, unique_run_id, workspace_root};

use crate::link_zenoh::link_ready;
use crate::loop_faults::{BUMP_TOL, CONTROLLER_LOSS_PERIODS};
use crate::run_faults::{ROWS_BEFORE_FAULT, assert_whole_records, finish, kill, until, wait_rows};

/// The paper's Smith design at its 20 Hz.
const DESIGN: &str = "designs/smith-k0.5.toml";

/// Samples of a run: 20 s, the kill comes after [`ROWS_BEFORE_FAULT`] and
/// leaves most of the run for the restart and the rejoin.
const STEPS: u64 = 400;

/// The pid of `hinf`'s tunnel child of `side` (the plant's listens, the
/// controller's connects), if it is running.
fn tunnel_of(hinf: u32, side: Side) -> Option<u32> {
    let role = match side {
        Side::Plant => "--listen=",
        Side::Controller => "--connect=",
    };
    std::fs::read_dir("/proc").ok()?.find_map(|e| {
        let pid: u32 = e.ok()?.file_name().to_str()?.parse().ok()?;
        let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
        // pid (comm) state ppid ...: split after the last ')'.
        let (head, tail) = stat.rsplit_once(')')?;
        let comm = head.split_once('(')?.1;
        let mut rest = tail.split_whitespace();
        let state = rest.next()?;
        let ppid: u32 = rest.next()?.parse().ok()?;
        let cmdline = std::fs::read(format!("/proc/{pid}/cmdline")).ok()?;
        let ours = ppid == hinf
            && state != "Z"
            && TUNNEL_BIN.starts_with(comm)
            && cmdline
                .split(|b| *b == 0)
                .any(|a| a.starts_with(role.as_bytes()));
        ours.then_some(pid)
    })
}

/// Kill `side`'s tunnel mid-run, let `hinf run` restart it, and check the
/// outage and the rejoin in run.json and run.csv.
fn a_killed_tunnel_is_a_lost_controller_and_its_restart_a_rejoin(side: Side) {
    if !link_ready() {
        return;
    }
    let _turn = integration_tests::both_cores();
    let run_id = unique_run_id(match side {
        Side::Plant => "kill-ptunnel",
        Side::Controller => "kill-ctunnel",
    });
    let dir = scratch_dir(&run_id);
    let hinf = Command::new(bin("hinf"))
        .current_dir(workspace_root())
        .args(["run", DESIGN, "--mode", "realtime", "--link", "zenoh"])
        .args(["--steps", &STEPS.to_string(), "--run-id", &run_id, "--out"])
        .arg(&dir)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start hinf run");
    let victim = until("the tunnel under hinf", || tunnel_of(hinf.id(), side));
    let csv = dir.join("run.csv");
    wait_rows(&csv, ROWS_BEFORE_FAULT);
    // Rows written before the kill: the kill comes at k >= seen - 1.
    let seen = std::fs::read_to_string(&csv).map_or(0, |t| t.lines().count() - 1) as u64;
    kill(victim, libc::SIGKILL);
    let successor = until("the restarted tunnel", || {
        tunnel_of(hinf.id(), side).filter(|p| *p != victim)
    });
    let out = finish(hinf);
    let stderr = String::from_utf8_lossy(&out.stderr);
    let report = read_run_json(&dir);
    assert_eq!(
        report.outcome,
        Outcome::Completed,
        "{stderr}\n{:?}",
        report.problems
    );
    assert!(out.status.success(), "{stderr}");

    // run.json's link section names the dead tunnel and its successor.
    let link = report.link.as_ref().expect("run.json has `link`");
    assert_eq!(link.restarts.len(), 1, "{:?}", link.restarts);
    let r = &link.restarts[0];
    assert_eq!((r.side, r.pid), (side, victim), "{r:?}");
    assert_eq!(
        r.exit,
        ChildExit::Signal {
            signal: libc::SIGKILL
        }
    );
    assert_eq!(r.new_pid, Some(successor), "{r:?}");
    assert!(r.attempts >= 1, "{r:?}");

    // Every sample is accounted for: answered, or the safe actuation, counted.
    let plant = report.plant.as_ref().expect("the plant's summary");
    assert_eq!(plant.samples, STEPS);
    assert_eq!(
        plant.answered + plant.safe_periods,
        plant.samples,
        "{plant:?}"
    );
    let rows = hinf_loop::records::read(&csv).unwrap();
    assert_eq!(assert_whole_records(&csv) as u64, STEPS);
    let safe = |r: &hinf_loop::records::Record| r.status & plant_status::SAFE_ACTUATION != 0;
    assert_eq!(
        rows.iter().filter(|r| safe(r)).count() as u64,
        plant.safe_periods,
        "the records mark every safe actuation the summary counts"
    );

    // The outage: the plant declared its controller lost and held u. The
    // kill's loss is the first whose missed periods reach the kill (a
    // loaded machine may add losses of its own before and after).
    assert!(plant.controller_losses >= 1, "{plant:?}");
    let (k_lost, last, held) = report
        .faults
        .iter()
        .find_map(|e| match e {
            Event::ControllerLost {
                k,
                last_answered,
                safe_u,
                ..
            } if k + CONTROLLER_LOSS_PERIODS >= seen => {
                Some((*k, last_answered.expect("answered before"), *safe_u))
            }
            _ => None,
        })
        .expect("run.json's faults hold the loss the kill caused");
    assert!(k_lost - last <= CONTROLLER_LOSS_PERIODS, "{k_lost} {last}");
    // The rejoin: the first row after the loss whose measurement said RESUME.
    let k_join = rows[k_lost as usize..]
        .iter()
        .find(|r| r.status & plant_status::RESUME != 0)
        .map(|r| r.k)
        .expect("a controller rejoined after the loss");
    let outage = &rows[(last + 1) as usize..k_join as usize];
    for r in outage {
        assert!(safe(r), "k = {}: no controller, the safe actuation", r.k);
        assert_eq!(r.u, held, "k = {}: the held u", r.k);
    }
    // The rejoined controller's first answer continues from the held u.
    let first = rows[k_join as usize..]
        .iter()
        .find(|r| !safe(r))
        .expect("answered after the rejoin");
    assert_ne!(first.status & plant_status::RESUME, 0, "k = {}", first.k);
    assert!(
        (first.u - held).abs() <= BUMP_TOL * held.abs().max(1.0),
        "bump at re-entry: u[{}] = {} after holding {held}",
        first.k,
        first.u
    );
    let answered_after = rows[k_join as usize..].iter().filter(|r| !safe(r)).count();
    assert!(answered_after > 0);
    assert!(plant.joins >= 2, "{plant:?}");
    let ctl = report
        .controller
        .as_ref()
        .expect("the controller's summary");
    assert!(ctl.joins >= 2, "the controller rejoined: {ctl:?}");
    eprintln!(
        "{side:?} tunnel killed: last answer k = {last}, lost at k = {k_lost}, rejoined at k = {k_join} ({} safe actuations in the outage, {} samples from the last answer to the rejoin), {answered_after} answered after it; the run: {} answered, {} safe, {} deadline misses, restart after {} launch(es)",
        outage.len(),
        k_join - last,
        plant.answered,
        plant.safe_periods,
        plant.deadline_misses,
        r.attempts
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn killing_the_plants_tunnel_is_a_lost_controller_and_its_restart_a_rejoin() {
    a_killed_tunnel_is_a_lost_controller_and_its_restart_a_rejoin(Side::Plant);
}

#[test]
fn killing_the_controllers_tunnel_is_a_lost_controller_and_its_restart_a_rejoin() {
    a_killed_tunnel_is_a_lost_controller_and_its_restart_a_rejoin(Side::Controller);
}
