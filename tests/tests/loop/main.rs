//! The loop across processes: the CLI, lockstep bit-exactness, realtime, faults, stale peers, and the loop benchmarks.

mod bench_cli;
mod loop_cli;
mod loop_faults;
mod loop_lockstep;
mod loop_realtime;
mod loop_stale;
