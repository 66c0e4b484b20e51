//! `hinf plant FILE --json` exports the plant a foreign simulator needs: the
//! exported matrices, delay line, load and noise table, stepped here by the
//! stated order of operations with the u of `hinf simulate --discrete --csv`,
//! give that run's y bit for bit (an independent stepper: this test's own
//! arithmetic on the JSON, not the library's plant).

use std::path::{Path, PathBuf};

use crate::run_hinf::{hinf_in_package as hinf, scratch_dir, workspace_file};
use serde_json::Value;

/// A fresh directory under the system temp dir, unique to this test.
fn scratch(tag: &str) -> PathBuf {
    scratch_dir("plant-cli", tag)
}

/// smith-robust with a fractional true delay (3.02 s = 60.4 samples), white
/// measurement noise and a load step: every term of the exported model is used.
const FRACTIONAL: &str = "name = \"frac\"
[plant]
num = [2.0]
den = [1.0, 3.0, 2.0]
delay = 3.02
[weights]
s_num = [1.0]
s_den = [1.0, 0.0]
m_num = [1.17, 0.0]
m_den = [1.0]
[design]
scenario = \"smith\"
model_delay = 3.5
delay_bound = 1.5
[discrete]
ts = 0.05
method = \"tustin\"
[runtime]
format = \"f64\"
u_min = -10.0
u_max = 10.0
[sim]
t_end = 40.0
noise_std = 0.01
load_step = 0.2
load_time = 20.0
";

fn floats(v: &Value) -> Vec<f64> {
    v.as_array()
        .expect("an array")
        .iter()
        .map(|x| x.as_f64().expect("a number"))
        .collect()
}

/// The t, r, y, u columns of `simulate --csv`, parsed exactly.
fn read_sim_csv(path: &Path) -> Vec<[f64; 4]> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| {
            let v: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
            [v[0], v[1], v[2], v[3]]
        })
        .collect()
}

/// The export's plant, stepped by its order of operations.
struct Stepper {
    ts: f64,
    phi: Vec<Vec<f64>>,
    gamma_now: Vec<f64>,
    gamma_prev: Vec<f64>,
    c: Vec<f64>,
    x: Vec<f64>,
    line: std::collections::VecDeque<f64>,
    noise: Vec<f64>,
    load_step: f64,
    load_time: f64,
    k: usize,
    y: f64,
}

impl Stepper {
    fn new(e: &Value) -> Stepper {
        let m = &e["model"];
        let noise = floats(&e["noise"]);
        Stepper {
            ts: e["ts"].as_f64().unwrap(),
            phi: m["phi"].as_array().unwrap().iter().map(floats).collect(),
            gamma_now: floats(&m["gamma_now"]),
            gamma_prev: floats(&m["gamma_prev"]),
            c: floats(&m["c"]),
            x: floats(&e["initial_state"]),
            line: floats(&e["initial_inputs"]).into(),
            load_step: e["load"]["step"].as_f64().unwrap(),
            load_time: e["load"]["time"].as_f64().unwrap(),
            k: 0,
            y: noise[0],
            noise,
        }
    }

    fn step(&mut self, u: f64) {
        let t = self.k as f64 * self.ts;
        let d = if t >= self.load_time {
            self.load_step
        } else {
            0.0
        };
        self.line.push_back(u + d);
        let (w_prev, w_now) = (self.line[0], self.line[1]);
        self.line.pop_front();
        let n = self.x.len();
        let x: Vec<f64> = (0..n)
            .map(|i| {
                let row = &self.phi[i];
                let mut s = row[0] * self.x[0];
                for j in 1..n {
                    s += row[j] * self.x[j];
                }
                s + self.gamma_prev[i] * w_prev + self.gamma_now[i] * w_now
            })
            .collect();
        self.x = x;
        self.k += 1;
        // Order < 8: 0.0 + c0·x0 + c1·x1 + … left to right.
        let mut dot = 0.0;
        for (c, x) in self.c.iter().zip(&self.x) {
            dot += c * x;
        }
        self.y = dot + self.noise[self.k];
    }
}

fn export_reproduces_simulate(design: &Path, tag: &str) -> Value {
    let dir = scratch(tag);
    let d = design.display().to_string();
    let out = hinf(&["plant", &d, "--json"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let e: Value = serde_json::from_slice(&out.stdout).expect("one JSON object");
    let csv = dir.join("sim.csv");
    let sim = hinf(&[
        "simulate",
        &d,
        "--discrete",
        "--csv",
        &csv.display().to_string(),
    ]);
    assert!(sim.status.success());
    let rows = read_sim_csv(&csv);
    assert_eq!(e["steps"].as_u64(), Some(rows.len() as u64));
    assert!(
        e["model"]["order"].as_u64().unwrap() < 8,
        "the test's dot product is the short one"
    );
    let mut p = Stepper::new(&e);
    let reference = e["reference"].as_f64().unwrap();
    for (k, [t, r, y, u]) in rows.iter().copied().enumerate() {
        assert_eq!((k as f64 * p.ts).to_bits(), t.to_bits(), "t[{k}]");
        assert_eq!(reference.to_bits(), r.to_bits(), "r[{k}]");
        assert_eq!(
            p.y.to_bits(),
            y.to_bits(),
            "{tag}: y[{k}] = {} from the export, {y} from simulate --discrete",
            p.y
        );
        p.step(u);
    }
    std::fs::remove_dir_all(&dir).ok();
    e
}

#[test]
fn the_export_reproduces_simulate_discrete_bit_for_bit_on_smith_robust() {
    let e = export_reproduces_simulate(&workspace_file("designs/smith-robust.toml"), "smith");
    assert_eq!(e["delay"]["whole"].as_u64(), Some(60));
    assert_eq!(e["delay"]["frac"].as_f64(), Some(0.0));
    assert_eq!(e["name"].as_str(), Some("smith-robust"));
    assert_eq!(e["plant_identity"].as_str().map(str::len), Some(16));
}

#[test]
fn the_export_reproduces_a_fractional_delay_with_noise_and_load() {
    let dir = scratch("frac-design");
    let path = dir.join("frac.toml");
    std::fs::write(&path, FRACTIONAL).unwrap();
    let e = export_reproduces_simulate(&path, "frac");
    let frac = e["delay"]["frac"].as_f64().unwrap();
    assert!(frac > 0.0, "a fractional delay: {frac}");
    assert!(floats(&e["model"]["gamma_prev"]).iter().any(|g| *g != 0.0));
    assert!(floats(&e["noise"]).iter().any(|n| *n != 0.0));
    assert!(e["load"]["from_k"].as_u64().is_some());
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn bad_input_to_hinf_plant_exits_2_naming_the_condition() {
    let d = workspace_file("designs/smith-robust.toml")
        .display()
        .to_string();
    let out = hinf(&["plant", &d, "--true-delay=-1"]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("--true-delay must be a finite delay"), "{err}");
    let out = hinf(&["plant", "no-such-design.toml", "--json"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(out.stdout.is_empty());
    let out = hinf(&["plant", &d, "--steps", "99999999999"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("run fewer steps"));
}
