//! Starting a benchmark's processes (through `hinf_loop::launch`) and
//! collecting what they report.

use std::path::{Path, PathBuf};
use std::time::Duration;

use anyhow::{Context, anyhow};
use hinf_loop::event::Event;
use hinf_loop::latency::LatencyDistribution;
use hinf_loop::launch::{self, Launch, Running};
use hinf_loop::run_id::RunId;
use hinf_loop::summary::PlantSummary;

/// Longest a benchmark child may run before it counts as hung (the
/// default runs take seconds; this only bounds a hang).
pub const CHILD_HANG_GUARD: Duration = Duration::from_secs(600);

/// A binary built next to this one.
pub fn sibling(name: &str) -> anyhow::Result<PathBuf> {
    Ok(launch::sibling(name)?)
}

/// A fresh scratch directory for one benchmark run (design copy, blob, socket paths).
pub fn scratch() -> anyhow::Result<PathBuf> {
    let dir = std::env::temp_dir().join(format!("loopbench-{}-{:x}", std::process::id(), nanos()));
    std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
    Ok(dir)
}

/// The sub-second part of the wall clock, ns: a cheap uniquifier.
fn nanos() -> u32 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.subsec_nanos())
        .unwrap_or(0)
}

/// A run id for the iceoryx2 service names of one mode run.
pub fn run_id(tag: &str) -> anyhow::Result<RunId> {
    let id = format!("bench-{tag}-{}-{:x}", std::process::id(), nanos());
    Ok(id.parse()?)
}

/// Start a child pinned to `cpu`, stdout read as event lines, stderr inherited.
pub fn start(path: &Path, args: &[String], cpu: Option<usize>) -> anyhow::Result<Running> {
    let name = path
        .file_name()
        .map_or("child".into(), |n| n.to_string_lossy().into_owned());
    Ok(Launch::new(name, path, args.to_vec()).pinned(cpu).spawn()?)
}

/// Wait for a child and return its events; an error names the child and its
/// last `error` event.
pub fn finish(name: &str, mut child: Running) -> anyhow::Result<Vec<Event>> {
    let status = child.wait_exit(CHILD_HANG_GUARD)?;
    let events = child.events();
    if !status.success() {
        let msg = launch::error_message(&events).unwrap_or_else(|| "no message".into());
        return Err(anyhow!("{name} failed ({status}): {msg}"));
    }
    Ok(events)
}

/// The plant's summary among its events.
pub fn plant_summary(events: &[Event]) -> anyhow::Result<PlantSummary> {
    launch::plant_summary(events).ok_or_else(|| anyhow!("plant-sim: no summary"))
}

/// A distribution the plant was asked for.
pub fn distribution(
    d: &Option<LatencyDistribution>,
    what: &str,
) -> anyhow::Result<LatencyDistribution> {
    d.clone()
        .ok_or_else(|| anyhow!("the plant reported no {what} distribution"))
}

/// Did the process report SCHED_FIFO?
pub fn granted_fifo(events: &[Event]) -> bool {
    events
        .iter()
        .any(|e| matches!(e, Event::RealtimeScheduling { .. }))
}

/// The running executable, to re-spawn as the socket echo peer
/// (`loopbench echo`): `/proc/self/exe` still runs it when a rebuild has
/// replaced the file on disk since.
pub fn own_executable() -> anyhow::Result<PathBuf> {
    let proc_exe = PathBuf::from("/proc/self/exe");
    if proc_exe.exists() {
        Ok(proc_exe)
    } else {
        std::env::current_exe().context("locating the loopbench executable")
    }
}
