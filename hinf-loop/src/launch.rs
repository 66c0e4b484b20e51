//! Starting the loop's processes and collecting what they say: one launcher
//! for `hinf run`, the benchmarks and the tests.
//!
//! A [`Running`] process has its stdout read on a thread, line by line (the
//! [`Event`] lines are the protocol, see [`crate::event`]); its stderr is
//! inherited or captured. A [`Pair`] is a plant and a controller started
//! together and waited for together: when one fails, the other gets a grace
//! period to notice on its own, then is stopped with SIGTERM (SIGKILL if it
//! ignores that). Every wait has a deadline: each process must report
//! `ready` within [`READY_DEADLINE`] and the pair must end within the
//! caller's bound, else both are stopped and [`Pair::overdue`] says what
//! did not come.

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::mpsc::{Receiver, RecvTimeoutError, channel};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use crate::args::{ControllerArgs, PlantArgs, SETUP_HANG_LIMIT};
use crate::event::Event;
use crate::latency::pin_command;
use crate::summary::{ControllerSummary, PlantSummary, Summary};

/// How often [`Pair::wait`] and [`Running::wait_exit`] look for an exit
/// between stdout lines (a poll interval, not a synchronisation: every line
/// is still taken as it comes).
const EXIT_POLL: Duration = Duration::from_millis(5);

/// How long a process stopped with SIGTERM may take to flush and exit before
/// it is killed: the plant ends at its next period, which in lockstep can
/// wait up to the lockstep timeout (2 s by default) for an answer.
pub const TERM_GRACE: Duration = Duration::from_secs(5);

/// Time a loop process gets from its start to its `ready` event: its own
/// bound on the iceoryx2 set-up ([`SETUP_HANG_LIMIT`]) plus
/// [`START_ALLOWANCE`] for loading and checking its inputs.
pub const READY_DEADLINE: Duration = SETUP_HANG_LIMIT.saturating_add(START_ALLOWANCE);

/// Exec, design or blob loading before the set-up begins: milliseconds
/// normally; a generous allowance for a loaded machine.
pub const START_ALLOWANCE: Duration = Duration::from_secs(15);

/// What can go wrong launching or watching a process.
#[derive(Debug, thiserror::Error)]
pub enum LaunchError {
    /// A sibling binary is missing.
    #[error("{0} not found: build the processes first (cargo build --release --workspace --bins)")]
    Missing(PathBuf),
    /// The running executable's directory could not be found.
    #[error("locating this executable: {0}")]
    NoExe(std::io::Error),
    /// Starting the process failed.
    #[error("starting {path}: {source}")]
    Spawn {
        /// The program.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// Waiting for the process failed.
    #[error("waiting for {name}: {source}")]
    Wait {
        /// The process.
        name: String,
        /// Why.
        source: std::io::Error,
    },
    /// A line, an event or an exit did not come in time.
    #[error(
        "{name}: no {what} within {guard:?} (or it exited)\nstdout:\n{stdout}\nstderr:\n{stderr}"
    )]
    Timeout {
        /// The process.
        name: String,
        /// What was awaited.
        what: String,
        /// How long.
        guard: Duration,
        /// Its stdout so far.
        stdout: String,
        /// Its stderr so far (when captured).
        stderr: String,
    },
}

/// A binary next to the running executable (`target/<profile>/`; a test
/// executable in `target/<profile>/deps/` looks one directory up).
pub fn sibling(name: &str) -> Result<PathBuf, LaunchError> {
    let exe = std::env::current_exe().map_err(LaunchError::NoExe)?;
    let mut dir = exe
        .parent()
        .map(Path::to_path_buf)
        .ok_or_else(|| LaunchError::Missing(exe.clone()))?;
    if dir.file_name().is_some_and(|n| n == "deps") {
        dir.pop();
    }
    let path = dir.join(name);
    if path.exists() {
        Ok(path)
    } else {
        Err(LaunchError::Missing(path))
    }
}

/// How to start one process.
#[derive(Clone, Debug)]
pub struct Launch {
    /// A name for messages.
    pub name: String,
    /// The program.
    pub program: PathBuf,
    /// Its arguments.
    pub args: Vec<String>,
    /// Pin it to this CPU.
    pub cpu: Option<usize>,
    /// Capture stderr (tests) instead of passing it through (the CLI).
    pub capture_stderr: bool,
    /// Pass stdout through instead of reading it as event lines (a command
    /// handing over to a sibling binary; then no lines or events are read).
    pub pass_stdout: bool,
    /// Run as this (uid, gid) (needs the privilege to switch), with no
    /// supplementary groups.
    pub user: Option<(u32, u32)>,
    /// Environment changes: set (`Some`) or remove (`None`) each variable.
    pub env: Vec<(String, Option<String>)>,
    /// Working directory (default: this process's).
    pub dir: Option<PathBuf>,
}

impl Launch {
    /// A launch of `program` with `args`, unpinned, stderr passed through.
    pub fn new(name: impl Into<String>, program: impl Into<PathBuf>, args: Vec<String>) -> Launch {
        Launch {
            name: name.into(),
            program: program.into(),
            args,
            cpu: None,
            capture_stderr: false,
            pass_stdout: false,
            user: None,
            env: Vec::new(),
            dir: None,
        }
    }

    /// Run as user `uid`, group `gid` (a test of another user's run).
    pub fn as_user(mut self, uid: u32, gid: u32) -> Launch {
        self.user = Some((uid, gid));
        self
    }

    /// With `key` set to `value` in its environment.
    pub fn with_env(mut self, key: impl Into<String>, value: impl Into<String>) -> Launch {
        self.env.push((key.into(), Some(value.into())));
        self
    }

    /// With `key` removed from its environment.
    pub fn without_env(mut self, key: impl Into<String>) -> Launch {
        self.env.push((key.into(), None));
        self
    }

    /// Started in `dir`.
    pub fn in_dir(mut self, dir: impl Into<PathBuf>) -> Launch {
        self.dir = Some(dir.into());
        self
    }

    /// Pinned to `cpu` (none: unpinned).
    pub fn pinned(mut self, cpu: Option<usize>) -> Launch {
        self.cpu = cpu;
        self
    }

    /// With stderr captured.
    pub fn capturing_stderr(mut self) -> Launch {
        self.capture_stderr = true;
        self
    }

    /// With stdout passed through (not read as events).
    pub fn passing_stdout(mut self) -> Launch {
        self.pass_stdout = true;
        self
    }

    /// Start it.
    pub fn spawn(self) -> Result<Running, LaunchError> {
        let mut cmd = Command::new(&self.program);
        cmd.args(&self.args)
            .stdin(Stdio::null())
            .stdout(if self.pass_stdout {
                Stdio::inherit()
            } else {
                Stdio::piped()
            })
            .stderr(if self.capture_stderr {
                Stdio::piped()
            } else {
                Stdio::inherit()
            });
        pin_command(&mut cmd, self.cpu);
        for (k, v) in &self.env {
            match v {
                Some(v) => cmd.env(k, v),
                None => cmd.env_remove(k),
            };
        }
        if let Some(dir) = &self.dir {
            cmd.current_dir(dir);
        }
        if let Some((uid, gid)) = self.user {
            use std::os::unix::process::CommandExt;
            // std drops root's supplementary groups when it sets the uid.
            cmd.uid(uid).gid(gid);
        }
        stop_with_parent(&mut cmd);
        let mut child = cmd.spawn().map_err(|source| LaunchError::Spawn {
            path: self.program.clone(),
            source,
        })?;
        let (tx, lines) = channel();
        let out = child.stdout.take();
        let stdout_reader = out.map(|out| {
            std::thread::spawn(move || {
                for line in BufReader::new(out).lines().map_while(Result::ok) {
                    if tx.send(line).is_err() {
                        break;
                    }
                }
            })
        });
        let stderr = Arc::new(Mutex::new(String::new()));
        let stderr_reader = child.stderr.take().map(|err| {
            let sink = Arc::clone(&stderr);
            std::thread::spawn(move || {
                for line in BufReader::new(err).lines().map_while(Result::ok) {
                    if let Ok(mut s) = sink.lock() {
                        s.push_str(&line);
                        s.push('\n');
                    }
                }
            })
        });
        Ok(Running {
            name: self.name,
            child,
            lines,
            seen: Vec::new(),
            stderr,
            readers: [stdout_reader, stderr_reader],
            status: None,
            stopped: false,
        })
    }
}

/// The child gets SIGTERM when the thread that started it ends (its parent
/// killed, even with SIGKILL): no loop process outlives `hinf run`.
fn stop_with_parent(cmd: &mut Command) {
    use std::os::unix::process::CommandExt;
    let parent = libc::pid_t::try_from(std::process::id()).unwrap_or(0);
    // SAFETY: between fork and exec the closure makes only the prctl and
    // getppid syscalls and builds an io::Error from an errno (no allocation),
    // as pre_exec requires.
    unsafe {
        cmd.pre_exec(move || {
            if libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGTERM) != 0 {
                return Err(std::io::Error::last_os_error());
            }
            // The parent may have died before prctl: then nobody would stop us.
            if libc::getppid() != parent {
                return Err(std::io::Error::from_raw_os_error(libc::ESRCH));
            }
            Ok(())
        });
    }
}

/// A started process.
pub struct Running {
    name: String,
    child: Child,
    lines: Receiver<String>,
    seen: Vec<String>,
    stderr: Arc<Mutex<String>>,
    readers: [Option<JoinHandle<()>>; 2],
    status: Option<ExitStatus>,
    stopped: bool,
}

impl Running {
    /// The name given at launch.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The process id.
    pub fn pid(&self) -> u32 {
        self.child.id()
    }

    /// Every stdout line read so far.
    pub fn lines(&self) -> &[String] {
        &self.seen
    }

    /// The events among the stdout lines read so far.
    pub fn events(&self) -> Vec<Event> {
        self.seen.iter().filter_map(|l| Event::parse(l)).collect()
    }

    /// Captured stderr so far (empty when passed through).
    pub fn stderr(&self) -> String {
        self.stderr.lock().map(|s| s.clone()).unwrap_or_default()
    }

    /// The exit status, once it has exited.
    pub fn status(&self) -> Option<ExitStatus> {
        self.status
    }

    /// It was stopped by [`Running::terminate`] (SIGTERM, or SIGKILL after
    /// [`TERM_GRACE`]) rather than exiting on its own.
    pub fn was_stopped(&self) -> bool {
        self.stopped
    }

    fn timeout(&self, what: &str, guard: Duration) -> LaunchError {
        LaunchError::Timeout {
            name: self.name.clone(),
            what: what.into(),
            guard,
            stdout: self.seen.join("\n"),
            stderr: self.stderr(),
        }
    }

    /// Block until a stdout line satisfies `pred` and return it. `guard` only
    /// bounds a hang; the caller synchronises on the line.
    pub fn wait_line(
        &mut self,
        what: &str,
        guard: Duration,
        pred: impl Fn(&str) -> bool,
    ) -> Result<String, LaunchError> {
        if let Some(l) = self.seen.iter().find(|l| pred(l)) {
            return Ok(l.clone());
        }
        let end = Instant::now() + guard;
        loop {
            let left = end.saturating_duration_since(Instant::now());
            match self.lines.recv_timeout(left) {
                Ok(line) => {
                    self.seen.push(line.clone());
                    if pred(&line) {
                        return Ok(line);
                    }
                }
                Err(RecvTimeoutError::Timeout | RecvTimeoutError::Disconnected) => {
                    return Err(self.timeout(what, guard));
                }
            }
        }
    }

    /// Block until an event satisfies `pred` and return it.
    pub fn wait_event(
        &mut self,
        what: &str,
        guard: Duration,
        pred: impl Fn(&Event) -> bool,
    ) -> Result<Event, LaunchError> {
        let line = self.wait_line(what, guard, |l| Event::parse(l).is_some_and(|e| pred(&e)))?;
        Event::parse(&line).ok_or_else(|| self.timeout(what, guard))
    }

    /// Has it exited? Records the status.
    pub fn try_exit(&mut self) -> Result<Option<ExitStatus>, LaunchError> {
        if self.status.is_none() {
            self.status = self.child.try_wait().map_err(|source| LaunchError::Wait {
                name: self.name.clone(),
                source,
            })?;
        }
        Ok(self.status)
    }

    /// Read what is left of its output once it has exited.
    fn drain(&mut self) {
        for r in self.readers.iter_mut() {
            if let Some(h) = r.take() {
                let _ = h.join();
            }
        }
        while let Ok(line) = self.lines.try_recv() {
            self.seen.push(line);
        }
    }

    /// Wait for it to exit (`guard` bounds a hang: then it is killed), reading
    /// the rest of its stdout.
    pub fn wait_exit(&mut self, guard: Duration) -> Result<ExitStatus, LaunchError> {
        let end = Instant::now() + guard;
        loop {
            if let Some(s) = self.try_exit()? {
                self.drain();
                return Ok(s);
            }
            if Instant::now() > end {
                let e = self.timeout("exit", guard);
                self.kill();
                return Err(e);
            }
            match self.lines.recv_timeout(EXIT_POLL) {
                Ok(line) => self.seen.push(line),
                Err(RecvTimeoutError::Timeout) => {}
                // Stdout closed or passed through: nothing to read, just wait.
                Err(RecvTimeoutError::Disconnected) => std::thread::sleep(EXIT_POLL),
            }
        }
    }

    /// Ask it to stop (SIGTERM), so it can flush what it holds; kill it if it
    /// has not exited after [`TERM_GRACE`].
    pub fn terminate(&mut self) -> Result<ExitStatus, LaunchError> {
        if let Some(s) = self.try_exit()? {
            self.drain();
            return Ok(s);
        }
        self.stopped = true;
        if let Ok(pid) = libc::pid_t::try_from(self.child.id()) {
            // SAFETY: kill(2) with a pid of our own child that has not been
            // reaped (try_exit saw it running), so the pid is not reused.
            unsafe {
                libc::kill(pid, libc::SIGTERM);
            }
        }
        match self.wait_exit(TERM_GRACE) {
            Ok(s) => Ok(s),
            Err(LaunchError::Timeout { .. }) => self.wait_exit(TERM_GRACE),
            Err(e) => Err(e),
        }
    }

    /// `kill -9` it and reap it.
    pub fn kill(&mut self) {
        if matches!(self.try_exit(), Ok(None)) {
            let _ = self.child.kill();
            self.status = self.child.wait().ok();
        }
        self.drain();
    }
}

impl Drop for Running {
    fn drop(&mut self) {
        if matches!(self.child.try_wait(), Ok(None)) {
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
    }
}

/// A plant and a controller, started together.
pub struct Pair {
    /// `plant-sim`.
    pub plant: Running,
    /// `controller-node`.
    pub controller: Running,
    /// What [`Pair::wait`] waited for in vain before it stopped both (a
    /// `ready` event or the end of the run), if anything.
    pub overdue: Option<String>,
    /// Whether (plant, controller) must report `ready` within
    /// [`READY_DEADLINE`]: a foreign plant (`hinf run --plant-cmd`) reports
    /// no events.
    pub expect_ready: [bool; 2],
}

impl Pair {
    /// Start the sibling binaries `plant-sim` and `controller-node` with these
    /// arguments, pinned to `cpus` (plant, controller).
    pub fn start(
        plant: &PlantArgs,
        controller: &ControllerArgs,
        cpus: [Option<usize>; 2],
    ) -> Result<Pair, LaunchError> {
        let plant = Launch::new("plant-sim", sibling("plant-sim")?, plant.to_args())
            .pinned(cpus[0])
            .spawn()?;
        let controller = Launch::new(
            "controller-node",
            sibling("controller-node")?,
            controller.to_args(),
        )
        .pinned(cpus[1])
        .spawn()?;
        Ok(Pair {
            plant,
            controller,
            overdue: None,
            expect_ready: [true, true],
        })
    }

    /// [`Pair::start`] with each process in its own iceoryx2 domain (`roots`:
    /// plant's, controller's, given as `HINF_IOX2_ROOT`).
    pub fn start_in(
        plant: &PlantArgs,
        controller: &ControllerArgs,
        cpus: [Option<usize>; 2],
        roots: [&Path; 2],
    ) -> Result<Pair, LaunchError> {
        let root_env = crate::link::ROOT_ENV;
        let plant = Launch::new("plant-sim", sibling("plant-sim")?, plant.to_args())
            .pinned(cpus[0])
            .with_env(root_env, roots[0].display().to_string())
            .spawn()?;
        let controller = Launch::new(
            "controller-node",
            sibling("controller-node")?,
            controller.to_args(),
        )
        .pinned(cpus[1])
        .with_env(root_env, roots[1].display().to_string())
        .spawn()?;
        Ok(Pair {
            plant,
            controller,
            overdue: None,
            expect_ready: [true, true],
        })
    }

    /// Wait for both. When one exits with a failure, the other has `grace`
    /// to notice on its own, then is stopped with SIGTERM. A process that
    /// has not reported `ready` within [`READY_DEADLINE`], or a pair still
    /// running `run_bound` after the start, is stopped the same way, and
    /// [`Pair::overdue`] names what did not come.
    pub fn wait(mut self, grace: Duration, run_bound: Duration) -> Result<Pair, LaunchError> {
        let started = Instant::now();
        let mut failed_at: Option<Instant> = None;
        // Per process: lines already looked at for `ready`, and whether it came.
        let mut scanned = [0usize; 2];
        let mut ready = [false; 2];
        loop {
            for (i, r) in [&mut self.plant, &mut self.controller]
                .into_iter()
                .enumerate()
            {
                if r.status.is_none()
                    && let Some(s) = r.try_exit()?
                {
                    r.drain();
                    if !s.success() && failed_at.is_none() {
                        failed_at = Some(Instant::now());
                    }
                }
                while let Ok(line) = r.lines.try_recv() {
                    r.seen.push(line);
                }
                ready[i] = ready[i]
                    || r.seen[scanned[i]..]
                        .iter()
                        .any(|l| matches!(Event::parse(l), Some(Event::Ready { .. })));
                scanned[i] = r.seen.len();
                if r.status.is_none()
                    && !ready[i]
                    && self.expect_ready[i]
                    && self.overdue.is_none()
                    && started.elapsed() > READY_DEADLINE
                {
                    self.overdue = Some(format!(
                        "{}: no ready event within {READY_DEADLINE:?}",
                        r.name
                    ));
                }
            }
            if self.plant.status.is_some() && self.controller.status.is_some() {
                return Ok(self);
            }
            if self.overdue.is_none() && started.elapsed() > run_bound {
                self.overdue = Some(format!("the run did not end within {run_bound:?}"));
            }
            let peer_failed = failed_at.is_some_and(|t| t.elapsed() > grace);
            if peer_failed || self.overdue.is_some() {
                for r in [&mut self.plant, &mut self.controller] {
                    if r.status.is_none() {
                        let why = self.overdue.as_deref().unwrap_or("its peer failed");
                        eprintln!("stopping {} ({why})", r.name);
                        r.terminate()?;
                    }
                }
                return Ok(self);
            }
            std::thread::sleep(EXIT_POLL);
        }
    }
}

/// The plant's summary among events, if it reported one.
pub fn plant_summary(events: &[Event]) -> Option<PlantSummary> {
    events.iter().rev().find_map(|e| match e {
        Event::Summary(Summary::Plant(p)) => Some((**p).clone()),
        _ => None,
    })
}

/// The controller's summary among events, if it reported one.
pub fn controller_summary(events: &[Event]) -> Option<ControllerSummary> {
    events.iter().rev().find_map(|e| match e {
        Event::Summary(Summary::Controller(c)) => Some(c.clone()),
        _ => None,
    })
}

/// The message of the last `error` event, if any.
pub fn error_message(events: &[Event]) -> Option<String> {
    events.iter().rev().find_map(|e| match e {
        Event::Error { message, .. } => Some(message.clone()),
        _ => None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Far longer than the test: a process that never ends on its own.
    const FOREVER_S: &str = "1000";

    /// The run bound of the test pair.
    const SHORT_BOUND: Duration = Duration::from_millis(200);

    fn forever(name: &str) -> Running {
        Launch::new(name, "/bin/sleep", vec![FOREVER_S.into()])
            .capturing_stderr()
            .spawn()
            .unwrap()
    }

    #[test]
    fn a_pair_that_outlives_its_bound_is_stopped_and_says_so() {
        let pair = Pair {
            plant: forever("plant-sim"),
            controller: forever("controller-node"),
            overdue: None,
            expect_ready: [true, true],
        };
        let pair = pair.wait(TERM_GRACE, SHORT_BOUND).unwrap();
        assert_eq!(
            pair.overdue.as_deref(),
            Some(format!("the run did not end within {SHORT_BOUND:?}").as_str())
        );
        for r in [&pair.plant, &pair.controller] {
            use std::os::unix::process::ExitStatusExt;
            assert!(r.was_stopped(), "{}", r.name());
            assert_eq!(r.status().and_then(|s| s.signal()), Some(libc::SIGTERM));
        }
    }
}
