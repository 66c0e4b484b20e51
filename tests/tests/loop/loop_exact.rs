//! `hinf run` of a `scenario = "exact"` design: the controller process runs the exact
//! law's set (through `runtime::from_set`), and in lockstep its records equal the
//! in-process loop of the same set with the same discrete plant bit for bit; the loop
//! tracks the reference.

use controller_core::CoefficientSet;
use hinf::design::{Design, Scenario};
use integration_tests::lockstep::{assert_bit_equal, in_process_loop, run_lockstep};
use integration_tests::{read_run_json, scratch_dir, unique_run_id, workspace_root};

/// The paper's figure-5 weights with the exact dead-time controller.
const DESIGN: &str = "fig5-exact";

/// Final |r − y| of the run must be below this: the exact law's integrator removes the
/// steady-state error (the law's DC balance holds to rounding), so 2 % of the unit step
/// is a loose bound that an idle or unstable loop cannot meet.
const TRACKING_TOL: f64 = 0.02;

#[test]
fn lockstep_run_of_the_exact_design_equals_the_in_process_loop() {
    let run_id = unique_run_id("lockstep-exact");
    let dir = scratch_dir(&run_id);
    let file = workspace_root()
        .join("designs")
        .join(format!("{DESIGN}.toml"));
    let design = Design::load(&file).unwrap();
    assert!(matches!(design.problem.scenario, Scenario::Exact { .. }));
    let out = dir.join("out");
    let rows = run_lockstep(&file, &out, &run_id, &[]);

    // The controller ran the exact law's set, the one deployment makes.
    let set =
        CoefficientSet::from_blob(&std::fs::read(out.join("controller.bin")).unwrap()).unwrap();
    let deployed = hinf::deploy::generate_exact(&design).unwrap();
    assert_eq!(set, deployed.generated.set);
    assert!(set.exact.is_some(), "the blob holds the exact law");

    let expected = in_process_loop(&design, set);
    assert_bit_equal(&rows, &expected, DESIGN);
    let last = rows.last().unwrap();
    assert!(
        (last.r - last.y).abs() < TRACKING_TOL,
        "the exact law's loop does not track: r = {}, y = {}",
        last.r,
        last.y
    );
    let summary = read_run_json(&out);
    assert!(summary.contiguous, "{summary:?}");
    assert_eq!(summary.lost, 0);
    assert_eq!(summary.step.map(|s| s.settled), Some(true));
    std::fs::remove_dir_all(&dir).ok();
}
