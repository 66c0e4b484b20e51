//! `loopbench`: the loop's OS benchmarks, out of the `hinf` CLI (which
//! forwards `hinf bench loop|periodic` here and keeps the plotting).
//!
//! | module | what it holds |
//! |---|---|
//! | [`loop_bench`] | `loopbench loop`: the loop's round trip against raw iceoryx2, UDS and UDP, in alternating rounds |
//! | [`periodic_bench`] | `loopbench periodic`: the realtime loop across processes and the law's compute time |
//! | [`socket`] | the socket baselines and the echo end `loopbench echo` runs |
//! | [`periodic`] | the cyclictest-style in-process periodic loop, SCHED_FIFO |
//! | [`pool`] | pooling the rounds of a mode into one distribution |
//! | [`children`] | starting the processes of a benchmark and collecting what they report |
//!
//! Every mode runs across two processes pinned per the placement: the
//! project's `plant-sim` and `controller-node` (the real Smith law of
//! controller-core), the raw iceoryx2 `iox2-pingpong` (a binary of this
//! crate), and for the sockets `loopbench` itself with a re-spawned
//! `loopbench echo` as the peer. The command lines and the typed reports are
//! `hinf_loop::bench`'s. Nothing here asserts a speed.
#![deny(missing_docs)]

pub mod children;
pub mod loop_bench;
pub mod periodic;
pub mod periodic_bench;
pub mod pool;
pub mod socket;

use anyhow::anyhow;
use hinf::design::Design;

/// A failed benchmark: what the binary turns into an exit status.
#[derive(Debug)]
pub enum Failure {
    /// Invalid input (an argument this machine cannot run): exit status 2.
    Invalid(String),
    /// Anything else (a process failed, writing an output): exit status 1.
    Other(anyhow::Error),
}

impl From<anyhow::Error> for Failure {
    fn from(e: anyhow::Error) -> Self {
        Failure::Other(e)
    }
}

/// What a benchmark returns.
pub type BenchResult<T> = Result<T, Failure>;

/// The design the loop benchmarks run: the paper's Smith predictor (Figure 7).
pub const BENCH_DESIGN: &str = "smith-k0.5";

/// The built-in bench design's TOML text.
pub fn bench_design_text() -> anyhow::Result<&'static str> {
    let file = format!("{BENCH_DESIGN}.toml");
    hinf::design::builtin::DESIGN_FILES
        .iter()
        .find(|(f, _)| *f == file)
        .map(|(_, t)| *t)
        .ok_or_else(|| anyhow!("{file} is not built in"))
}

/// The built-in bench design.
pub fn bench_design() -> anyhow::Result<Design> {
    Design::from_toml_str(bench_design_text()?).map_err(|e| anyhow!("{BENCH_DESIGN}: {e}"))
}

/// The machine's load average (1, 5, 15 min), as `/proc/loadavg` says.
pub fn load_average() -> Option<String> {
    std::fs::read_to_string("/proc/loadavg")
        .ok()
        .map(|s| s.split_whitespace().take(3).collect::<Vec<_>>().join(" "))
}
