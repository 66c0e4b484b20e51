//! Other users on the same machine: each user's loop lives in its own
//! iceoryx2 domain (root directory and name prefix, `hinf_wire::domain`).
//! Root and `nobody` run lockstep loops at the same time and both complete
//! with the same records; `nobody` can neither join root's domain, nor read
//! or write what root's run has in its root and in `/dev/shm`; a segment it
//! places under root's names makes root's next run end at once with a typed
//! error instead of hanging; a truncated segment of our own is repaired.
//!
//! Switching uid needs root (CI runs as root): without it the tests that
//! need a second uid print "skipped: needs root to switch uid" and return.

use std::os::unix::fs::{MetadataExt, PermissionsExt};
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::time::Duration;

use hinf_loop::event::Event;
use hinf_loop::launch::Launch;
use hinf_loop::records::Record;
use hinf_wire::domain::{self, ROOT_ENV};
use integration_tests::{Proc, bin, scratch_dir, unique_run_id, workspace_root};

/// Bounds a hang (a failure guard, not a synchronisation).
const HANG_GUARD: Duration = Duration::from_secs(60);

/// The superuser's uid.
const ROOT_UID: u32 = 0;

/// The conventional uid and gid of `nobody`, the second user.
const NOBODY: u32 = 65534;

/// Samples of each run.
const STEPS: u64 = 120;

/// The exit status of invalid input (hinf_loop::exit::Exit::Invalid).
const EXIT_INVALID: i32 = 2;

/// Permission bits of group and others.
const GROUP_OTHER_BITS: u32 = 0o077;

/// The environment variable of the per-user runtime directory (removed for `nobody`).
const XDG_RUNTIME_DIR: &str = "XDG_RUNTIME_DIR";

/// The design every run here uses.
const DESIGN: &str = "smith-k0.5";

fn is_root() -> bool {
    // SAFETY: geteuid has no preconditions.
    let root = unsafe { libc::geteuid() } == ROOT_UID;
    if !root {
        println!("skipped: needs root to switch uid");
    }
    root
}

fn chown(path: &Path, uid: u32) {
    let c = std::ffi::CString::new(path.to_str().unwrap()).unwrap();
    // SAFETY: chown on a path of ours, with a valid C string.
    assert_eq!(
        unsafe { libc::chown(c.as_ptr(), uid, uid) },
        0,
        "chown {}",
        path.display()
    );
}

/// A scratch directory with a copy of the design and of both binaries that
/// `nobody` can read and run (the target dir may not be reachable for it).
struct Scratch {
    dir: PathBuf,
    design: PathBuf,
}

impl Scratch {
    fn new(tag: &str) -> Scratch {
        let dir = scratch_dir(&unique_run_id(tag));
        std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(0o755)).unwrap();
        let design = dir.join(format!("{DESIGN}.toml"));
        std::fs::copy(
            workspace_root()
                .join("designs")
                .join(format!("{DESIGN}.toml")),
            &design,
        )
        .unwrap();
        for name in ["plant-sim", "controller-node"] {
            let to = dir.join(name);
            std::fs::copy(bin(name), &to).unwrap();
            std::fs::set_permissions(&to, std::fs::Permissions::from_mode(0o755)).unwrap();
        }
        Scratch { dir, design }
    }

    /// A directory `uid` owns (records of its run).
    fn owned_by(&self, name: &str, uid: u32) -> PathBuf {
        let d = self.dir.join(name);
        std::fs::create_dir_all(&d).unwrap();
        chown(&d, uid);
        d
    }

    /// `name` (a loop binary) with `args`, as `user` (none: as we are), in
    /// the domain at `root` (none: the user's default).
    fn launch(&self, name: &str, args: &[String], user: Option<u32>, root: Option<&Path>) -> Proc {
        let mut l = Launch::new(name, self.dir.join(name), args.to_vec()).in_dir(&self.dir);
        l = match root {
            Some(r) => l.with_env(ROOT_ENV, r.display().to_string()),
            None => l.without_env(ROOT_ENV),
        };
        if let Some(uid) = user {
            // Nothing of root's environment may choose the other user's domain.
            l = l.as_user(uid, uid).without_env(XDG_RUNTIME_DIR);
        }
        Proc::launch(l)
    }

    fn plant(&self, run: &str, extra: &[&str], user: Option<u32>, root: Option<&Path>) -> Proc {
        let mut a = strings(&["--design", self.design.to_str().unwrap(), "--run-id", run]);
        a.extend(strings(extra));
        self.launch("plant-sim", &a, user, root)
    }

    fn controller(&self, run: &str, user: Option<u32>, root: Option<&Path>) -> Proc {
        self.launch(
            "controller-node",
            &strings(&["--design", DESIGN, "--run-id", run]),
            user,
            root,
        )
    }
}

fn strings(list: &[&str]) -> Vec<String> {
    list.iter().map(|s| s.to_string()).collect()
}

/// Wait for a pair and check that both completed; the plant's records.
fn completed(mut plant: Proc, mut controller: Proc, records: Option<&Path>) -> Vec<Record> {
    let ps = plant.wait_exit(HANG_GUARD);
    let cs = controller.wait_exit(HANG_GUARD);
    assert!(ps.success(), "plant {ps}: {}", plant.stderr());
    assert!(cs.success(), "controller {cs}: {}", controller.stderr());
    let summary = plant.plant_summary(HANG_GUARD);
    assert!(summary.contiguous, "{summary:?}");
    assert_eq!(summary.samples, STEPS);
    records.map_or_else(Vec::new, |r| hinf_loop::records::read(r).unwrap())
}

/// The message of a process's `error` event.
fn error_message(p: &Proc) -> String {
    p.events()
        .iter()
        .rev()
        .find_map(|e| match e {
            Event::Error { message, .. } => Some(message.clone()),
            _ => None,
        })
        .unwrap_or_else(|| panic!("no error event; stderr: {}", p.stderr()))
}

/// The entries of `/dev/shm` with `prefix`.
fn segments(prefix: &str) -> Vec<PathBuf> {
    std::fs::read_dir(domain::SHM_DIR)
        .unwrap()
        .filter_map(Result::ok)
        .filter(|e| e.file_name().to_string_lossy().starts_with(prefix))
        .map(|e| e.path())
        .collect()
}

/// Remove what a test's own domain leaves once none of its processes run:
/// iceoryx2 keeps the management segment for the next node, and a test's
/// root is never used again.
fn forget_domain(prefix: &str, scratch: &Scratch) {
    for f in segments(prefix) {
        std::fs::remove_file(f).unwrap();
    }
    std::fs::remove_dir_all(&scratch.dir).unwrap();
}

/// Everything under `dir`, `dir` included.
fn tree(dir: &Path) -> Vec<PathBuf> {
    let mut out = vec![dir.to_path_buf()];
    if std::fs::symlink_metadata(dir).is_ok_and(|m| m.is_dir()) {
        for e in std::fs::read_dir(dir).unwrap().filter_map(Result::ok) {
            out.extend(tree(&e.path()));
        }
    }
    out
}

/// Run `script` with `sh` as `nobody` and return its stdout (the script
/// prints a line for each thing it managed to do).
fn as_nobody_sh(script: &str, args: &[PathBuf]) -> String {
    let out = std::process::Command::new("/bin/sh")
        .arg("-c")
        .arg(script)
        .arg("sh")
        .args(args)
        .uid(NOBODY)
        .gid(NOBODY)
        .output()
        .expect("run sh as nobody");
    String::from_utf8_lossy(&out.stdout).into_owned()
}

#[test]
fn root_and_nobody_run_lockstep_loops_at_the_same_time_with_the_same_records() {
    if !is_root() {
        return;
    }
    let s = Scratch::new("two-users");
    let ours = s.owned_by("root-out", ROOT_UID).join("run.csv");
    let theirs = s.owned_by("nobody-out", NOBODY).join("run.csv");
    let (run_a, run_b) = (unique_run_id("users-root"), unique_run_id("users-nobody"));
    let rec = |p: &Path| p.to_str().unwrap().to_string();
    // The same run id would be the same service names: separate domains keep them apart.
    let pa = s.plant(
        &run_a,
        &["--steps", &STEPS.to_string(), "--records", &rec(&ours)],
        None,
        None,
    );
    let pb = s.plant(
        &run_a,
        &["--steps", &STEPS.to_string(), "--records", &rec(&theirs)],
        Some(NOBODY),
        None,
    );
    let ca = s.controller(&run_a, None, None);
    let cb = s.controller(&run_a, Some(NOBODY), None);
    let a = completed(pa, ca, Some(&ours));
    let b = completed(pb, cb, Some(&theirs));
    assert_eq!(a.len() as u64, STEPS);
    assert_eq!(
        a, b,
        "one design, one seed: the two users' loops are the same loop"
    );
    // And a second run of nobody's with its own run id, after root's.
    let pb = s.plant(&run_b, &["--steps", &STEPS.to_string()], Some(NOBODY), None);
    let cb = s.controller(&run_b, Some(NOBODY), None);
    completed(pb, cb, None);
    std::fs::remove_dir_all(&s.dir).unwrap();
}

#[test]
fn another_user_can_neither_join_nor_read_nor_write_nor_hang_our_runs() {
    if !is_root() {
        return;
    }
    let s = Scratch::new("hostile");
    let root = s.dir.join("iox2-root");
    let prefix = domain::prefix_for(ROOT_UID, &root);
    let run = unique_run_id("users-hostile");
    // A realtime run long enough to look at it while it runs.
    let mut p = s.plant(
        &run,
        &[
            "--mode",
            "realtime",
            "--steps",
            &STEPS.to_string(),
            "--progress-every",
            "1",
        ],
        None,
        Some(&root),
    );
    let c = s.controller(&run, None, Some(&root));
    p.progressed(5, HANG_GUARD);

    // What the run has: owner-only, root's.
    let shm = segments(&prefix);
    assert!(
        shm.iter()
            .any(|f| f.to_string_lossy().ends_with(".global_mgmt")),
        "{shm:?}"
    );
    let files: Vec<PathBuf> = tree(&root).into_iter().chain(shm.clone()).collect();
    for f in &files {
        // A port's file may go between the listing and this look.
        let Ok(m) = std::fs::symlink_metadata(f) else {
            continue;
        };
        assert_eq!(m.uid(), ROOT_UID, "{}", f.display());
        if !m.is_dir() {
            assert_eq!(
                m.mode() & GROUP_OTHER_BITS,
                0,
                "{} has mode {:o}",
                f.display(),
                m.mode()
            );
        }
    }
    assert_eq!(std::fs::metadata(&root).unwrap().mode() & 0o777, 0o700);

    // nobody cannot list the root, nor read or write (truncate) any of it.
    let done = as_nobody_sh(
        r#"ls "$1" >/dev/null 2>&1 && echo "listed $1"
           for f in "$@"; do
             [ -d "$f" ] && continue
             cat "$f" >/dev/null 2>&1 && echo "read $f"
             (: >> "$f") 2>/dev/null && echo "opened for writing $f"
           done"#,
        &files,
    );
    assert_eq!(done, "", "nobody got at root's iceoryx2 files");

    // nobody pointed at our root is refused with the typed error, naming it.
    let mut foreign = s.plant(
        &run,
        &["--steps", &STEPS.to_string()],
        Some(NOBODY),
        Some(&root),
    );
    let mut foreign_c = s.controller(&run, Some(NOBODY), Some(&root));
    for f in [&mut foreign, &mut foreign_c] {
        assert_eq!(
            f.wait_exit(HANG_GUARD).code(),
            Some(EXIT_INVALID),
            "{}",
            f.stderr()
        );
        let m = error_message(f);
        assert!(
            m.contains(&root.display().to_string()) && m.contains("owned by uid 0"),
            "{m}"
        );
    }
    // Our run did not notice.
    completed(p, c, None);

    // nobody squats the management segment's name while no run of ours is on:
    // our next run ends at once with the typed error, it does not hang.
    let mgmt = segments(&prefix)
        .into_iter()
        .find(|f| f.to_string_lossy().ends_with(".global_mgmt"))
        .expect("iceoryx2 keeps its management segment");
    std::fs::remove_file(&mgmt).unwrap();
    let made = as_nobody_sh(
        r#": > "$1" && echo "created $1""#,
        std::slice::from_ref(&mgmt),
    );
    assert!(
        made.starts_with("created"),
        "nobody could not create {}",
        mgmt.display()
    );
    let mut blocked = s.plant(&run, &["--steps", &STEPS.to_string()], None, Some(&root));
    assert_eq!(
        blocked.wait_exit(HANG_GUARD).code(),
        Some(EXIT_INVALID),
        "{}",
        blocked.stderr()
    );
    let m = error_message(&blocked);
    assert!(
        m.contains(&mgmt.display().to_string()) && m.contains("owned by uid 65534"),
        "{m}"
    );
    // Removed (as root can), the next run works.
    std::fs::remove_file(&mgmt).unwrap();
    let p = s.plant(&run, &["--steps", &STEPS.to_string()], None, Some(&root));
    let c = s.controller(&run, None, Some(&root));
    completed(p, c, None);
    forget_domain(&prefix, &s);
}

#[test]
fn a_truncated_management_segment_of_ours_does_not_hang_the_next_run() {
    // No second uid needed: the truncation is ours (or happened while the
    // segment was still iceoryx2's 0666).
    let s = Scratch::new("truncated");
    let root = s.dir.join("iox2-root");
    // SAFETY: geteuid has no preconditions.
    let prefix = domain::prefix_for(unsafe { libc::geteuid() }, &root);
    let run = unique_run_id("users-truncated");
    let p = s.plant(&run, &["--steps", &STEPS.to_string()], None, Some(&root));
    let c = s.controller(&run, None, Some(&root));
    completed(p, c, None);
    let mgmt = segments(&prefix)
        .into_iter()
        .find(|f| f.to_string_lossy().ends_with(".global_mgmt"))
        .expect("iceoryx2 keeps its management segment");
    std::fs::OpenOptions::new()
        .write(true)
        .truncate(true)
        .open(&mgmt)
        .unwrap();
    assert_eq!(std::fs::metadata(&mgmt).unwrap().len(), 0);
    let p = s.plant(&run, &["--steps", &STEPS.to_string()], None, Some(&root));
    let c = s.controller(&run, None, Some(&root));
    completed(p, c, None);
    assert!(std::fs::metadata(&mgmt).unwrap().len() > 0, "recreated");
    forget_domain(&prefix, &s);
}
