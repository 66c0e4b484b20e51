//! Foreign peers (issue 15): the Python examples in `examples/python/`, on
//! iceoryx2 0.10's Python bindings, against our processes.
//!
//! (a) `hinf run --plant-cmd 'python3 examples/python/plant.py'` in lockstep
//! on the paper's Smith design: its run.csv (the controller's records) and
//! the Python plant's own records equal `hinf run --mode lockstep`'s (plant-sim's)
//! bit for bit. (b) `examples/python/controller.py` against plant-sim: the
//! plant's y equals `hinf simulate --discrete` within [`CONTROLLER_Y_TOL`].
//!
//! Without python3 or the `iceoryx2` wheel the tests say what is missing and
//! how to install it, and pass; with `HINF_REQUIRE_FOREIGN=1` (CI) they fail.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

use hinf_loop::event::Event;
use hinf_loop::launch::Launch;
use hinf_loop::records::{self, Record};
use integration_tests::{Proc, bin, read_run_json, scratch_dir, unique_run_id, workspace_root};

/// The paper's Smith design (Figure 8, T2 = 3.5 s: an integer 70-sample model delay).
const DESIGN: &str = "smith-robust";

/// Set to 1 (CI does) and a missing python3 or iceoryx2 wheel fails the tests.
const REQUIRE_ENV: &str = "HINF_REQUIRE_FOREIGN";

/// The wheel the examples need.
const WHEEL: &str = "iceoryx2==0.10.0";

/// How far plant-sim's y under the Python controller may be from `simulate
/// --discrete`'s, absolute (y is of the order of the unit reference): the
/// Python law runs controller-core's f64 law in direct form I instead of its
/// increment form with the integrator as feedback; the two differ by rounding
/// only (9.5e-15 measured on this design), far below this.
const CONTROLLER_Y_TOL: f64 = 1e-12;

/// Bounds a hang (a failure guard, not a synchronisation).
const HANG_GUARD: Duration = Duration::from_secs(120);

/// Whether the foreign peers can run here; when not, why and how to fix it
/// (a failure under [`REQUIRE_ENV`]).
fn python_ready() -> bool {
    let probe = Command::new("python3")
        .args(["-c", "import iceoryx2"])
        .output();
    let missing = match probe {
        Err(e) => format!("python3 cannot be started ({e}): install Python 3.8 or newer"),
        Ok(o) if !o.status.success() => format!(
            "python3 has no iceoryx2 module ({}): install it with `python3 -m pip install '{WHEEL}'`",
            String::from_utf8_lossy(&o.stderr)
                .trim()
                .lines()
                .last()
                .unwrap_or("")
        ),
        Ok(_) => return true,
    };
    if std::env::var(REQUIRE_ENV).is_ok_and(|v| v == "1") {
        panic!("{REQUIRE_ENV}=1 and {missing}");
    }
    eprintln!("SKIPPED (the foreign-peer test needs it): {missing}");
    false
}

fn design_file() -> PathBuf {
    workspace_root()
        .join("designs")
        .join(format!("{DESIGN}.toml"))
}

fn example(name: &str) -> PathBuf {
    workspace_root().join("examples/python").join(name)
}

fn hinf(args: &[&str]) {
    let out = Command::new(bin("hinf"))
        .args(args)
        .output()
        .expect("run hinf");
    assert!(
        out.status.success(),
        "hinf {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// Every k, t, r, y, u of two record files equal, bit for bit.
fn assert_same_samples(what: &str, got: &[Record], want: &[Record]) {
    assert_eq!(got.len(), want.len(), "{what}: rows");
    for (g, w) in got.iter().zip(want) {
        assert_eq!(g.k, w.k, "{what}");
        for (col, a, b) in [
            ("t", g.t, w.t),
            ("r", g.r, w.r),
            ("y", g.y, w.y),
            ("u", g.u, w.u),
        ] {
            assert_eq!(
                a.to_bits(),
                b.to_bits(),
                "{what}: {col}[{}] = {a}, plant-sim's {b}",
                g.k
            );
        }
    }
}

#[test]
fn a_python_plant_under_hinf_run_plant_cmd_equals_plant_sim_bit_for_bit() {
    if !python_ready() {
        return;
    }
    let run = unique_run_id("foreign-plant");
    let dir = scratch_dir(&run);
    let design = design_file().display().to_string();
    let reference = dir.join("plant-sim");
    let foreign = dir.join("python");
    hinf(&[
        "run",
        &design,
        "--mode",
        "lockstep",
        "--out",
        &reference.display().to_string(),
        "--run-id",
        &format!("{run}-ref"),
    ]);
    let cmd = format!("python3 '{}'", example("plant.py").display());
    hinf(&[
        "run",
        &design,
        "--mode",
        "lockstep",
        "--plant-cmd",
        &cmd,
        "--out",
        &foreign.display().to_string(),
        "--run-id",
        &run,
    ]);
    let want = records::read(&reference.join("run.csv")).unwrap();
    assert!(!want.is_empty());
    // run.csv of a --plant-cmd run is the controller's side of the loop.
    let controller_side = records::read(&foreign.join("run.csv")).unwrap();
    assert_same_samples("controller's records", &controller_side, &want);
    // The Python plant's own records ($HINF_OUT/plant.csv).
    let python_side = records::read(&foreign.join("plant.csv")).unwrap();
    assert_same_samples("the Python plant's records", &python_side, &want);
    let report = read_run_json(&foreign);
    assert!(report.contiguous, "{:?}", report.problems);
    assert_eq!(report.samples, Some(want.len() as u64));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_failing_plant_cmd_fails_the_run_and_is_named_in_run_json() {
    // Needs neither python3 nor the wheel: the command is the shell's.
    let run = unique_run_id("foreign-fail");
    let dir = scratch_dir(&run);
    let out = dir.join("out");
    let status = Command::new(bin("hinf"))
        .args(["run", &design_file().display().to_string()])
        .args(["--plant-cmd", "exit 3", "--run-id", &run])
        .args(["--out", &out.display().to_string()])
        .output()
        .expect("run hinf");
    assert_eq!(status.status.code(), Some(1));
    let report = read_run_json(&out);
    assert_eq!(
        report.exit_status.plant,
        Some(hinf_loop::report::ChildExit::Code(3))
    );
    assert!(
        report
            .problems
            .iter()
            .any(|p| p.contains("the plant command `exit 3` exited with status 3")),
        "{:?}",
        report.problems
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// The design in f64 (the Python law runs the f64 sections; simulate
/// --discrete runs the set's own format).
fn f64_design(dir: &Path) -> PathBuf {
    let text = std::fs::read_to_string(design_file()).unwrap();
    assert!(text.contains("format = \"q31\""));
    let path = dir.join(format!("{DESIGN}-f64.toml"));
    std::fs::write(&path, text.replace("format = \"q31\"", "format = \"f64\"")).unwrap();
    path
}

#[test]
fn a_python_controller_against_plant_sim_gives_simulate_discretes_y() {
    if !python_ready() {
        return;
    }
    let run = unique_run_id("foreign-ctl");
    let dir = scratch_dir(&run);
    let design = f64_design(&dir);
    let d = design.display().to_string();
    // The coefficient set as hinf codegen makes it, as JSON.
    let generated = dir.join("codegen");
    hinf(&["codegen", &d, "--out", &generated.display().to_string()]);
    let blob = generated.join(format!("{DESIGN}.bin"));
    let set = Command::new(bin("hinf"))
        .args(["inspect", &blob.display().to_string(), "--json"])
        .output()
        .unwrap();
    assert!(set.status.success());
    let set_json = dir.join("set.json");
    std::fs::write(&set_json, &set.stdout).unwrap();
    let sim_csv = dir.join("sim.csv");
    hinf(&[
        "simulate",
        &d,
        "--discrete",
        "--csv",
        &sim_csv.display().to_string(),
    ]);

    let plant_records = dir.join("plant.csv");
    let mut plant = Proc::spawn(
        "plant-sim",
        &[
            "--design".into(),
            d.clone(),
            "--run-id".into(),
            run.clone(),
            "--mode=lockstep".into(),
            "--records".into(),
            plant_records.display().to_string(),
        ],
    );
    let config = match plant.event("ready", HANG_GUARD) {
        Event::Ready {
            iox2_config: Some(c),
            ..
        } => c,
        other => panic!("plant-sim's ready names no iceoryx2 config: {other:?}"),
    };
    let mut controller = Proc::launch(Launch::new(
        "controller.py",
        "python3",
        vec![
            example("controller.py").display().to_string(),
            "--set-json".into(),
            set_json.display().to_string(),
            "--run-id".into(),
            run.clone(),
            "--iox2-config".into(),
            config,
        ],
    ));
    let ctl = controller.wait_exit(HANG_GUARD);
    let ps = plant.wait_exit(HANG_GUARD);
    assert!(ctl.success(), "controller.py: {}", controller.stderr());
    assert!(ps.success(), "plant-sim: {}", plant.stderr());

    let got = records::read(&plant_records).unwrap();
    let text = std::fs::read_to_string(&sim_csv).unwrap();
    let want: Vec<(f64, f64)> = text
        .lines()
        .skip(1)
        .map(|l| {
            let v: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
            (v[0], v[2])
        })
        .collect();
    assert_eq!(got.len(), want.len());
    let mut worst = 0.0f64;
    for (g, (t, y)) in got.iter().zip(&want) {
        assert_eq!(g.t.to_bits(), t.to_bits(), "t[{}]", g.k);
        let dy = (g.y - y).abs();
        assert!(
            dy <= CONTROLLER_Y_TOL,
            "y[{}] = {} under the Python controller, {y} in simulate --discrete",
            g.k,
            g.y
        );
        worst = worst.max(dy);
    }
    // A real closed loop, not two idle ones: y reached the reference.
    let last = got.last().unwrap();
    assert!((last.y - last.r).abs() < 0.02, "y = {}", last.y);
    eprintln!("largest |y − y_simulate| {worst:e}");
    std::fs::remove_dir_all(&dir).ok();
}
