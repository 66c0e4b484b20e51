//! Cross-crate and cross-process integration tests live in `tests/`.
//! This library holds what they share: finding the workspace's built binaries,
//! running them as child processes whose events a test waits on, and reading
//! what they write. Everything the processes say is read through the typed
//! contract of `hinf-loop` ([`Event`], [`PlantSummary`], [`RunReport`]), never
//! by JSON key.
#![deny(missing_docs)]

pub mod lockstep;

use std::path::{Path, PathBuf};
use std::process::ExitStatus;
use std::sync::atomic::{AtomicU32, Ordering};
use std::time::Duration;

use hinf::analysis::metrics::StepMetrics;
use hinf_loop::event::Event;
use hinf_loop::launch::{Launch, Running};
use hinf_loop::report::RunReport;
use hinf_loop::summary::{ControllerSummary, PlantSummary, Summary};

/// The path of a workspace binary (`target/<profile>/`, found from the test
/// executable in `deps/` as every launcher finds it), with a clear message
/// when it was not built.
pub fn bin(name: &str) -> PathBuf {
    hinf_loop::launch::sibling(name).unwrap_or_else(|e| panic!("{e} (README)"))
}

/// The workspace root (for `designs/`).
pub fn workspace_root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("tests/ is in the workspace")
        .to_path_buf()
}

static RUN_COUNTER: AtomicU32 = AtomicU32::new(0);

/// A run id no other test thread or test process uses at the same time.
pub fn unique_run_id(tag: &str) -> String {
    let n = RUN_COUNTER.fetch_add(1, Ordering::Relaxed);
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.subsec_nanos())
        .unwrap_or(0);
    format!("t-{tag}-{}-{n}-{nanos:x}", std::process::id())
}

/// A fresh scratch directory under the system temp dir.
pub fn scratch_dir(run_id: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("hinf-{run_id}"));
    std::fs::create_dir_all(&dir).expect("create a scratch directory");
    dir
}

/// A workspace binary run by a test: `hinf_loop::launch::Running` with its
/// stderr captured, whose waits fail the test with the process's output.
pub struct Proc(Running);

impl Proc {
    /// Start workspace binary `name` with `args`; stdout and stderr are captured.
    pub fn spawn(name: &str, args: &[String]) -> Proc {
        Proc::launch(Launch::new(name, bin(name), args.to_vec()))
    }

    /// Start `launch` (another user, environment or directory) with stderr captured.
    pub fn launch(launch: Launch) -> Proc {
        launch
            .capturing_stderr()
            .spawn()
            .map(Proc)
            .unwrap_or_else(|e| panic!("{e}"))
    }

    /// Every event among the stdout lines read so far.
    pub fn events(&self) -> Vec<Event> {
        self.0.events()
    }

    /// The process id.
    pub fn pid(&self) -> u32 {
        self.0.pid()
    }

    /// What the process wrote to stderr so far.
    pub fn stderr(&self) -> String {
        self.0.stderr()
    }

    /// Every stdout line read so far.
    pub fn lines(&self) -> &[String] {
        self.0.lines()
    }

    /// Block until the event called `name` appears and return it, typed.
    pub fn event(&mut self, name: &str, guard: Duration) -> Event {
        self.wait_for(&format!("event {name}"), guard, |e| e.name() == name)
    }

    /// Block until an event satisfies `pred` and return it (`what` names it
    /// in the failure message). Events already read count: the first match
    /// since the start is returned. `guard` only bounds a hang (the test
    /// fails with the process's output), it is not what the test
    /// synchronises on.
    pub fn wait_for(
        &mut self,
        what: &str,
        guard: Duration,
        pred: impl Fn(&Event) -> bool,
    ) -> Event {
        self.0
            .wait_event(what, guard, pred)
            .unwrap_or_else(|e| panic!("{e}"))
    }

    /// Block until a `progress` event with k ≥ `k` appears; its k.
    pub fn progressed(&mut self, k: u64, guard: Duration) -> u64 {
        match self.wait_for(
            &format!("progress to k = {k}"),
            guard,
            |e| matches!(e, Event::Progress { k: at, .. } if *at >= k),
        ) {
            Event::Progress { k, .. } => k,
            other => unreachable!("not a progress event: {other:?}"),
        }
    }

    /// Block until the `summary` event appears; the plant's counters (the
    /// test fails if it is another process's summary).
    pub fn plant_summary(&mut self, guard: Duration) -> PlantSummary {
        match self.event("summary", guard) {
            Event::Summary(Summary::Plant(p)) => *p,
            other => panic!("expected a plant summary, got {other:?}"),
        }
    }

    /// Block until the `summary` event appears; the controller's counters
    /// (the test fails if it is another process's summary).
    pub fn controller_summary(&mut self, guard: Duration) -> ControllerSummary {
        match self.event("summary", guard) {
            Event::Summary(Summary::Controller(c)) => c,
            other => panic!("expected a controller summary, got {other:?}"),
        }
    }

    /// Wait for the process to exit (`guard` bounds a hang), reading the rest of its stdout.
    pub fn wait_exit(&mut self, guard: Duration) -> ExitStatus {
        self.0.wait_exit(guard).unwrap_or_else(|e| panic!("{e}"))
    }

    /// `kill -9` the process and reap it.
    pub fn kill9(&mut self) {
        self.0.kill();
    }
}

/// `DIR/run.json`, the report `hinf run --out DIR` writes, typed (the test
/// fails with the file's text when it does not parse).
///
/// Its floats are read by serde_json's default parser, which is not exact
/// (it may miss the written f64 by an ulp): compare them bit for bit only with
/// values that went through JSON text the same way.
pub fn read_run_json(dir: &Path) -> RunReport<StepMetrics> {
    let path = dir.join("run.json");
    let text = std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("reading {}: {e}", path.display()));
    serde_json::from_str(&text)
        .unwrap_or_else(|e| panic!("{} is not a run report ({e}):\n{text}", path.display()))
}

/// Tests that want both cores (busy-polling pairs, benchmarks) take turns
/// through this lock: they share one test binary and would otherwise run at
/// once.
pub fn both_cores() -> std::sync::MutexGuard<'static, ()> {
    static BOTH_CORES: std::sync::Mutex<()> = std::sync::Mutex::new(());
    BOTH_CORES.lock().unwrap_or_else(|e| e.into_inner())
}
