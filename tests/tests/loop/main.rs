//! The loop across processes: the CLI, admission (one plant and one controller per run id, refusals, stalls), services a foreign peer created, the protocol reference held to the code, lockstep bit-exactness, realtime, faults (local and across the link), other users, foreign (Python) peers, and the loop benchmarks (the stale-node test is a binary of its own, `loop_stale`).

mod admission;
mod bench_cli;
mod foreign;
mod foreign_services;
mod link_bench;
mod link_faults;
mod link_zenoh;
mod loop_cli;
mod loop_exact;
mod loop_faults;
mod loop_lockstep;
mod loop_realtime;
mod other_users;
mod own_plants;
mod plant_nonfinite;
mod protocol_doc;
mod run_faults;
