//! A lockstep run and its in-process twin: `hinf run --mode lockstep` of a design, the same
//! coefficient set and discrete plant stepped in this process ([`hinf::sim::stepper`]), and the
//! bit-for-bit comparison of their samples and step metrics.

use std::path::Path;
use std::process::Command;

use controller_core::CoefficientSet;
use hinf::analysis::metrics::StepMetrics;
use hinf::design::Design;
use hinf::sim::plant::{DiscretePlant, PlantOverrides};
use hinf::sim::stepper::{self, RuntimeLaw};
use hinf_loop::records::Record;

use crate::bin;

/// Stack of the thread that runs the in-process loop, bytes: the runtime builds its delay line
/// (`MAX_DELAY_SAMPLES` entries) on the stack first, more than a test thread's default stack in
/// a debug build.
pub const IN_PROCESS_STACK: usize = 64 << 20;

/// `hinf run FILE --mode lockstep --out OUT --run-id RUN_ID EXTRA…` across two processes; fails
/// the test unless it succeeds, and returns the records it wrote (`OUT/run.csv`).
pub fn run_lockstep(file: &Path, out: &Path, run_id: &str, extra: &[String]) -> Vec<Record> {
    let status = Command::new(bin("hinf"))
        .args(["run", &file.display().to_string(), "--mode", "lockstep"])
        .args(["--out", &out.display().to_string(), "--run-id", run_id])
        .args(extra)
        .status()
        .expect("run hinf");
    assert!(status.success(), "hinf run failed: {status}");
    hinf_loop::records::read(&out.join("run.csv")).unwrap()
}

/// `set` and the discrete plant of `design` stepped in this process for the design's `[sim]`
/// (its `t_end` at the deployed sample time, its constant reference).
pub fn in_process_loop(design: &Design, set: CoefficientSet) -> Vec<stepper::Record> {
    let steps = (design.sim.t_end / design.deploy.discrete.ts).round() as usize;
    let reference = design.sim.reference;
    let design = design.clone();
    std::thread::Builder::new()
        .stack_size(IN_PROCESS_STACK)
        .spawn(move || {
            let mut law = RuntimeLaw::new(&set).unwrap();
            let mut plant =
                DiscretePlant::from_design(&design, &PlantOverrides::default()).unwrap();
            stepper::run(&mut plant, &mut law, |_| reference, steps)
        })
        .unwrap()
        .join()
        .unwrap()
}

/// The records of a run equal the in-process loop's sample for sample: the same count, index,
/// and t, r, y, u to the bit. `context` starts each failure message.
pub fn assert_bit_equal(rows: &[Record], expected: &[stepper::Record], context: &str) {
    assert_eq!(rows.len(), expected.len(), "{context}: record count");
    for (got, want) in rows.iter().zip(expected) {
        assert_eq!(got.k, want.k, "{context}: sample index");
        for (what, a, b) in [
            ("t", got.t, want.t),
            ("r", got.r, want.r),
            ("y", got.y, want.y),
            ("u", got.u, want.u),
        ] {
            assert_eq!(
                a.to_bits(),
                b.to_bits(),
                "{context}: {what}[{}] = {a} across processes, {b} in process",
                got.k
            );
        }
    }
}

/// Every field of step metrics, the floats as their bits: equal only for identical metrics.
/// Exhaustive, so that a new field cannot be left out.
pub fn step_bits(m: &StepMetrics) -> (u64, Option<u64>, u64, u64, u64, bool, bool) {
    let StepMetrics {
        overshoot_pct,
        settling_time_2pct,
        iae,
        steady_state_error,
        peak_control,
        diverged,
        settled,
    } = *m;
    (
        overshoot_pct.to_bits(),
        settling_time_2pct.map(f64::to_bits),
        iae.to_bits(),
        steady_state_error.to_bits(),
        peak_control.to_bits(),
        diverged,
        settled,
    )
}
