//! The loop across processes: the CLI, lockstep bit-exactness, realtime, faults, and the loop benchmarks (the stale-node test is a binary of its own, `loop_stale`).

mod bench_cli;
mod loop_cli;
mod loop_faults;
mod loop_lockstep;
mod loop_realtime;
mod own_plants;
mod plant_nonfinite;
mod run_faults;
