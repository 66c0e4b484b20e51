//! Cross-crate and cross-process integration tests live in `tests/`.
//! This library holds what they share: finding the workspace's built binaries,
//! and running them as child processes whose stdout lines a test waits on.
#![deny(missing_docs)]

use std::io::{BufRead, BufReader};
use std::path::PathBuf;
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::atomic::{AtomicU32, Ordering};
use std::sync::mpsc::{Receiver, RecvTimeoutError, channel};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// The directory holding the workspace's built binaries (`target/<profile>/`),
/// found from the running test executable (`target/<profile>/deps/<test>`).
pub fn bin_dir() -> PathBuf {
    let exe = std::env::current_exe().expect("the test executable has a path");
    let deps = exe.parent().expect("the test executable lives in deps/");
    deps.parent()
        .expect("deps/ lives in the profile directory")
        .to_path_buf()
}

/// The path of a workspace binary, with a clear message when it was not built.
pub fn bin(name: &str) -> PathBuf {
    let path = bin_dir().join(name);
    assert!(
        path.exists(),
        "{} not built: run `cargo build --release --workspace --bins` first (README)",
        path.display()
    );
    path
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

/// A child process whose stdout lines are collected as they come.
pub struct Proc {
    name: String,
    child: Child,
    lines: Receiver<String>,
    seen: Vec<String>,
    stderr: Arc<Mutex<String>>,
    stderr_reader: Option<std::thread::JoinHandle<()>>,
}

impl Proc {
    /// Start workspace binary `name` with `args`; stdout and stderr are captured.
    pub fn spawn(name: &str, args: &[String]) -> Proc {
        let mut child = Command::new(bin(name))
            .args(args)
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap_or_else(|e| panic!("starting {name}: {e}"));
        let (tx, rx) = channel();
        let out = child.stdout.take().expect("stdout is piped");
        std::thread::spawn(move || {
            for line in BufReader::new(out).lines().map_while(Result::ok) {
                if tx.send(line).is_err() {
                    break;
                }
            }
        });
        let stderr = Arc::new(Mutex::new(String::new()));
        let err = child.stderr.take().expect("stderr is piped");
        let sink = Arc::clone(&stderr);
        let stderr_reader = std::thread::spawn(move || {
            for line in BufReader::new(err).lines().map_while(Result::ok) {
                let mut s = sink.lock().expect("stderr buffer");
                s.push_str(&line);
                s.push('\n');
            }
        });
        Proc {
            name: name.to_string(),
            child,
            lines: rx,
            seen: Vec::new(),
            stderr,
            stderr_reader: Some(stderr_reader),
        }
    }

    /// The process id.
    pub fn pid(&self) -> u32 {
        self.child.id()
    }

    /// What the process wrote to stderr so far.
    pub fn stderr(&self) -> String {
        self.stderr.lock().expect("stderr buffer").clone()
    }

    /// Every stdout line read so far.
    pub fn lines(&self) -> &[String] {
        &self.seen
    }

    /// Block until a stdout line satisfies `pred` and return it. `guard` only
    /// bounds a hang (the test fails with the process's output), it is not
    /// what the test synchronises on.
    pub fn wait_line(
        &mut self,
        what: &str,
        guard: Duration,
        pred: impl Fn(&str) -> bool,
    ) -> String {
        if let Some(l) = self.seen.iter().find(|l| pred(l)) {
            return l.clone();
        }
        let end = Instant::now() + guard;
        loop {
            let left = end.saturating_duration_since(Instant::now());
            match self.lines.recv_timeout(left) {
                Ok(line) => {
                    self.seen.push(line.clone());
                    if pred(&line) {
                        return line;
                    }
                }
                Err(RecvTimeoutError::Timeout) | Err(RecvTimeoutError::Disconnected) => panic!(
                    "{}: no {what} within {guard:?} (or it exited)\nstdout:\n{}\nstderr:\n{}",
                    self.name,
                    self.seen.join("\n"),
                    self.stderr()
                ),
            }
        }
    }

    /// Block until the event line `"event":"NAME"` appears and return it.
    pub fn wait_event(&mut self, event: &str, guard: Duration) -> String {
        let needle = format!("\"event\":\"{event}\"");
        self.wait_line(&format!("event {event}"), guard, |l| l.contains(&needle))
    }

    /// Wait for the process to exit (`guard` bounds a hang), reading the rest of its stdout.
    pub fn wait_exit(&mut self, guard: Duration) -> ExitStatus {
        let end = Instant::now() + guard;
        loop {
            if let Some(status) = self.child.try_wait().expect("try_wait") {
                // The reader thread ends at EOF; collect what is left.
                while let Ok(line) = self.lines.recv_timeout(Duration::from_secs(5)) {
                    self.seen.push(line);
                }
                // All of stderr is read once its reader sees end-of-file.
                if let Some(reader) = self.stderr_reader.take() {
                    let _ = reader.join();
                }
                return status;
            }
            match self.lines.recv_timeout(Duration::from_millis(50)) {
                Ok(line) => self.seen.push(line),
                Err(_) if Instant::now() > end => {
                    let _ = self.child.kill();
                    panic!(
                        "{}: did not exit within {guard:?}\nstdout:\n{}\nstderr:\n{}",
                        self.name,
                        self.seen.join("\n"),
                        self.stderr()
                    );
                }
                Err(_) => {}
            }
        }
    }

    /// `kill -9` the process and reap it.
    pub fn kill9(&mut self) {
        // Child::kill sends SIGKILL on Unix.
        self.child.kill().expect("kill -9");
        let _ = self.child.wait();
    }
}

impl Drop for Proc {
    fn drop(&mut self) {
        if matches!(self.child.try_wait(), Ok(None)) {
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
    }
}

/// Tests that want both cores (busy-polling pairs, benchmarks) take turns
/// through this lock: they share one test binary and would otherwise run at
/// once.
pub fn both_cores() -> std::sync::MutexGuard<'static, ()> {
    static BOTH_CORES: std::sync::Mutex<()> = std::sync::Mutex::new(());
    BOTH_CORES.lock().unwrap_or_else(|e| e.into_inner())
}
