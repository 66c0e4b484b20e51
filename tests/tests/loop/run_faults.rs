//! `hinf run` after a failure (issue #13, item 6): it always writes a run.json
//! that says what happened and where the records stop; records survive a
//! kill -9 up to a bounded tail and end on a whole row; nothing of an earlier
//! run in `--out` passes as this run's; a survivor is stopped with SIGTERM and
//! flushes; a second run on the same `--out` is refused; killing `hinf` stops
//! its children.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use hinf_loop::exit::Exit;
use hinf_loop::records::{self, FLUSH_EVERY_ROWS};
use hinf_loop::report::{ChildExit, Outcome};
use integration_tests::{bin, read_run_json, scratch_dir, unique_run_id, workspace_root};

/// The paper's Smith design at its 20 Hz: 400 samples is 20 s, far longer
/// than any of these tests lets a run go.
const DESIGN: &str = "designs/smith-k0.5.toml";
const LONG_STEPS: &str = "400";

/// Rows the plant must have written before a test kills a process: well past
/// the first flush, so the records have something to show.
pub(crate) const ROWS_BEFORE_FAULT: usize = 3 * FLUSH_EVERY_ROWS as usize;

/// Bounds every wait (a failure guard, not a synchronisation).
const HANG_GUARD: Duration = Duration::from_secs(60);

/// How often the tests look at /proc or a file while waiting for a state the
/// processes reach on their own (a poll interval, not a synchronisation).
const POLL: Duration = Duration::from_millis(20);

/// A `hinf run` in the background, realtime, into `dir`.
fn start_run(dir: &Path, run_id: &str, extra: &[&str]) -> Child {
    Command::new(bin("hinf"))
        .current_dir(workspace_root())
        .args(["run", DESIGN, "--mode", "realtime", "--steps", LONG_STEPS])
        .args(["--run-id", run_id, "--out"])
        .arg(dir)
        .args(extra)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start hinf run")
}

/// Poll until `f` gives a value, within [`HANG_GUARD`].
pub(crate) fn until<T>(what: &str, mut f: impl FnMut() -> Option<T>) -> T {
    let end = Instant::now() + HANG_GUARD;
    loop {
        if let Some(v) = f() {
            return v;
        }
        assert!(Instant::now() < end, "no {what} within {HANG_GUARD:?}");
        std::thread::sleep(POLL);
    }
}

/// The pid of the child of `parent` whose command name is `name`.
fn child_named(parent: u32, name: &str) -> Option<u32> {
    std::fs::read_dir("/proc").ok()?.find_map(|e| {
        let pid: u32 = e.ok()?.file_name().to_str()?.parse().ok()?;
        let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
        // pid (comm) state ppid ...: comm may hold spaces, so split after ')'.
        let (head, tail) = stat.rsplit_once(')')?;
        let comm = head.split_once('(')?.1;
        let ppid: u32 = tail.split_whitespace().nth(1)?.parse().ok()?;
        (ppid == parent && name.starts_with(comm)).then_some(pid)
    })
}

fn alive(pid: u32) -> bool {
    // A zombie (exited, not yet reaped) counts as gone.
    std::fs::read_to_string(format!("/proc/{pid}/stat")).is_ok_and(|s| {
        s.rsplit_once(')')
            .is_some_and(|(_, t)| !t.trim_start().starts_with('Z'))
    })
}

pub(crate) fn kill(pid: u32, signal: i32) {
    let pid = libc::pid_t::try_from(pid).expect("a pid");
    // SAFETY: kill(2) on a child of a process this test started.
    assert_eq!(unsafe { libc::kill(pid, signal) }, 0, "kill {pid}");
}

/// Rows in run.csv so far (0 while it does not exist).
fn rows(csv: &Path) -> usize {
    std::fs::read_to_string(csv).map_or(0, |t| t.lines().count().saturating_sub(1))
}

pub(crate) fn wait_rows(csv: &Path, n: usize) {
    until(&format!("{n} rows in {}", csv.display()), || {
        (rows(csv) >= n).then_some(())
    });
}

pub(crate) fn finish(mut hinf: Child) -> std::process::Output {
    let end = Instant::now() + HANG_GUARD;
    while hinf.try_wait().expect("try_wait").is_none() {
        assert!(Instant::now() < end, "hinf run did not end");
        std::thread::sleep(POLL);
    }
    hinf.wait_with_output().expect("hinf output")
}

/// The records file parses, ends on a whole row, and holds the samples
/// 0..rows in order.
pub(crate) fn assert_whole_records(csv: &Path) -> usize {
    let rows = records::read(csv).unwrap_or_else(|e| panic!("{}: {e}", csv.display()));
    for (i, r) in rows.iter().enumerate() {
        assert_eq!(r.k, i as u64, "row {i} of {}", csv.display());
    }
    rows.len()
}

fn fake_earlier_run(dir: &Path) {
    let fake: String = std::iter::once("k,t,r,y,u,status".to_string())
        .chain((0..5000).map(|k| format!("{k},0,0,0,0,0")))
        .collect::<Vec<_>>()
        .join("\n");
    std::fs::write(dir.join("run.csv"), fake + "\n").unwrap();
    std::fs::write(dir.join("run.json"), "{\"name\": \"an earlier run\"}\n").unwrap();
}

#[test]
fn a_plant_killed_mid_run_leaves_its_records_and_a_run_json_that_says_so() {
    let _turn = integration_tests::both_cores();
    let run_id = unique_run_id("kill-plant");
    let dir = scratch_dir(&run_id);
    fake_earlier_run(&dir);
    let hinf = start_run(&dir, &run_id, &[]);
    let plant = until("plant-sim under hinf", || {
        child_named(hinf.id(), "plant-sim")
    });
    let csv = dir.join("run.csv");
    wait_rows(&csv, ROWS_BEFORE_FAULT);
    kill(plant, libc::SIGKILL);
    let out = finish(hinf);
    assert!(!out.status.success(), "hinf run reports the failure");

    let report = read_run_json(&dir);
    assert_eq!(report.outcome, Outcome::Failed, "{report:?}");
    assert_eq!(
        report.exit_status.plant,
        Some(ChildExit::Signal {
            signal: libc::SIGKILL
        }),
        "{report:?}"
    );
    assert_eq!(
        report.exit_status.controller,
        Some(ChildExit::Code(i32::from(Exit::PeerLost.code()))),
        "the controller saw its plant go: {report:?}"
    );
    // The records are this run's (not the earlier 5000 rows), whole, and
    // lose at most one flush interval of the rows seen before the kill.
    let n = assert_whole_records(&csv);
    assert!(
        n >= ROWS_BEFORE_FAULT + 1 - FLUSH_EVERY_ROWS as usize,
        "{n} rows"
    );
    assert!(n < 5000, "{n} rows: the earlier run's file");
    let extent = report
        .records
        .expect("run.json says where the records stop");
    assert_eq!(extent.rows, n as u64);
    assert_eq!(extent.last_k, Some(n as u64 - 1));
    assert!(report.step.is_none(), "no step metrics for a cut run");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_killed_controller_gets_its_plant_stopped_with_sigterm_and_flushed() {
    let _turn = integration_tests::both_cores();
    let run_id = unique_run_id("kill-ctl");
    let dir = scratch_dir(&run_id);
    // The plant holds u for a lost controller and waits for it to rejoin;
    // hinf stops it after its grace period.
    let hinf = start_run(&dir, &run_id, &["--controller-timeout", "2periods"]);
    let ctl = until("controller-node under hinf", || {
        child_named(hinf.id(), "controller-node")
    });
    let csv = dir.join("run.csv");
    wait_rows(&csv, ROWS_BEFORE_FAULT);
    kill(ctl, libc::SIGKILL);
    let out = finish(hinf);
    assert!(!out.status.success());

    let report = read_run_json(&dir);
    assert_eq!(report.outcome, Outcome::Failed);
    assert_eq!(report.stopped_by_hinf, ["plant-sim"], "{report:?}");
    assert_eq!(
        report.exit_status.plant,
        Some(ChildExit::Code(i32::from(Exit::Stopped.code()))),
        "the plant ended on SIGTERM, not SIGKILL: {report:?}"
    );
    let plant = report.plant.as_ref().expect("the stopped plant reports");
    let stopped_at = plant.stopped_at.expect("where it stopped");
    let n = assert_whole_records(&csv);
    assert_eq!(
        n as u64, stopped_at,
        "every period before the stop is recorded"
    );
    assert_eq!(report.records.map(|r| r.rows), Some(n as u64));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_second_run_on_the_same_out_is_refused_and_the_first_goes_on() {
    let _turn = integration_tests::both_cores();
    let run_id = unique_run_id("out-lock");
    let dir = scratch_dir(&run_id);
    let first = start_run(&dir, &run_id, &[]);
    until("the first run's plant", || {
        child_named(first.id(), "plant-sim")
    });
    let second = Command::new(bin("hinf"))
        .current_dir(workspace_root())
        .args(["run", DESIGN, "--steps", "10", "--out"])
        .arg(&dir)
        .output()
        .expect("run hinf");
    let stderr = String::from_utf8_lossy(&second.stderr);
    assert_eq!(second.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("in use"), "{stderr}");
    // The refusal touched nothing of the first run, which is still running.
    let plant = child_named(first.id(), "plant-sim").expect("the first run goes on");
    wait_rows(&dir.join("run.csv"), FLUSH_EVERY_ROWS as usize);
    // End it by killing hinf (the next test's property); its children follow.
    kill(first.id(), libc::SIGKILL);
    let _ = finish(first);
    until("the plant to end with its hinf", || {
        (!alive(plant)).then_some(())
    });
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn killing_hinf_stops_both_processes() {
    let _turn = integration_tests::both_cores();
    let run_id = unique_run_id("kill-hinf");
    let dir: PathBuf = scratch_dir(&run_id);
    let hinf = start_run(&dir, &run_id, &[]);
    let plant = until("plant-sim", || child_named(hinf.id(), "plant-sim"));
    let ctl = until("controller-node", || {
        child_named(hinf.id(), "controller-node")
    });
    wait_rows(&dir.join("run.csv"), FLUSH_EVERY_ROWS as usize);
    kill(hinf.id(), libc::SIGKILL);
    let _ = finish(hinf);
    until("both children to end", || {
        (!alive(plant) && !alive(ctl)).then_some(())
    });
    // The plant ended on SIGTERM: its records are whole.
    assert_whole_records(&dir.join("run.csv"));
    let _ = std::fs::remove_dir_all(&dir);
}
