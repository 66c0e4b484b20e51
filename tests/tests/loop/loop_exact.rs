//! `hinf run` of a `scenario = "exact"` design: the controller process runs the exact
//! law's set (through `runtime::from_set`), and in lockstep its records equal the
//! in-process loop of the same set with the same discrete plant bit for bit; the loop
//! tracks the reference.

use std::process::Command;

use controller_core::CoefficientSet;
use hinf::design::{Design, Scenario};
use hinf::sim::plant::{DiscretePlant, PlantOverrides};
use hinf::sim::stepper::{self, RuntimeLaw};
use integration_tests::{bin, read_run_json, scratch_dir, unique_run_id, workspace_root};

/// The paper's figure-5 weights with the exact dead-time controller.
const DESIGN: &str = "fig5-exact";

/// Final |r − y| of the run must be below this: the exact law's integrator removes the
/// steady-state error (the law's DC balance holds to rounding), so 2 % of the unit step
/// is a loose bound that an idle or unstable loop cannot meet.
const TRACKING_TOL: f64 = 0.02;

/// Stack of the thread that runs the in-process loop, bytes (the runtime builds its
/// delay lines on the stack first).
const DSIM_STACK: usize = 64 << 20;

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
    let status = Command::new(bin("hinf"))
        .args(["run", &file.display().to_string(), "--mode", "lockstep"])
        .args(["--out", &out.display().to_string(), "--run-id", &run_id])
        .status()
        .expect("run hinf");
    assert!(status.success(), "hinf run failed: {status}");
    let rows = hinf_loop::records::read(&out.join("run.csv")).unwrap();

    // The controller ran the exact law's set, the one deployment makes.
    let set =
        CoefficientSet::from_blob(&std::fs::read(out.join("controller.bin")).unwrap()).unwrap();
    let deployed = hinf::deploy::generate_exact(&design).unwrap();
    assert_eq!(set, deployed.generated.set);
    assert!(set.exact.is_some(), "the blob holds the exact law");

    let steps = (design.sim.t_end / design.deploy.discrete.ts).round() as usize;
    let reference = design.sim.reference;
    let in_process = design.clone();
    let expected = std::thread::Builder::new()
        .stack_size(DSIM_STACK)
        .spawn(move || {
            let mut law = RuntimeLaw::new(&set).unwrap();
            let mut plant =
                DiscretePlant::from_design(&in_process, &PlantOverrides::default()).unwrap();
            stepper::run(&mut plant, &mut law, |_| reference, steps)
        })
        .unwrap()
        .join()
        .unwrap();

    assert_eq!(rows.len(), expected.len());
    for (got, want) in rows.iter().zip(&expected) {
        assert_eq!(got.k, want.k);
        for (what, a, b) in [
            ("t", got.t, want.t),
            ("r", got.r, want.r),
            ("y", got.y, want.y),
            ("u", got.u, want.u),
        ] {
            assert_eq!(
                a.to_bits(),
                b.to_bits(),
                "{what}[{}] = {a} across processes, {b} in process",
                got.k
            );
        }
    }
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
