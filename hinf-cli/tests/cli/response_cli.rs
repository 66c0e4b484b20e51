//! `hinf response` through the binary, checked against the loop computed
//! here from the design file's plant and the controller `synth --json` prints.

use std::path::{Path, PathBuf};

use crate::run_hinf::{hinf, stdout};
use num_complex::Complex64;

/// Two evaluations of the same complex expression (the binary's and this
/// test's, in different orders, through shortest round-trip decimal text)
/// agree to this, relative.
const SAME_VALUE: f64 = 1e-9;

/// The JSON and CSV numbers agree to this many ulps (the JSON parser's error).
const PARSE_ULPS: f64 = 2.0;

/// A second-order lag with delay, designed with a second-order Padé model.
const LAG2_PADE: &str = r#"
name = "lag2-pade"
plant = { num = [1.0], den = [10.0, 7.0, 1.0], delay = 2.0 }
weights = { s_num = [1.0], s_den = [1.0, 0.0], m_num = [1.0, 1.0], m_den = [1.0] }
design = { scenario = "pade", pade_order = 2 }
discrete = { ts = 0.05 }
"#;

/// A lightly damped resonance with delay, designed with a Padé model.
const OSC_PADE: &str = r#"
name = "osc-pade"
plant = { num = [1.0], den = [1.0, 0.2, 1.0], delay = 1.0 }
weights = { s_num = [1.0], s_den = [1.0, 0.0], m_num = [1.0, 1.0], m_den = [1.0] }
design = { scenario = "pade", pade_order = 2 }
discrete = { ts = 0.02 }
"#;

/// A temporary directory of its own for one test.
fn temp(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("hinf-response-{}-{tag}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn write(dir: &Path, file: &str, text: &str) -> String {
    let p = dir.join(file);
    std::fs::write(&p, text).unwrap();
    p.display().to_string()
}

/// A polynomial with coefficients from the highest power down, at s.
fn poly(c: &[f64], s: Complex64) -> Complex64 {
    c.iter()
        .fold(Complex64::new(0.0, 0.0), |acc, &x| acc * s + x)
}

fn coeffs(v: &serde_json::Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

/// The plant and delay of a design, and its C0 from `synth --json`.
struct Loop {
    plant_num: Vec<f64>,
    plant_den: Vec<f64>,
    delay: f64,
    c0_num: Vec<f64>,
    c0_den: Vec<f64>,
    /// The Smith model delay T2.
    model_delay: Option<f64>,
}

impl Loop {
    fn of(file: &str, plant_num: &[f64], plant_den: &[f64], delay: f64, t2: Option<f64>) -> Loop {
        let s: serde_json::Value =
            serde_json::from_str(&stdout(&["synth", file, "--json"])).unwrap();
        Loop {
            plant_num: plant_num.to_vec(),
            plant_den: plant_den.to_vec(),
            delay,
            c0_num: coeffs(&s["controller"]["num"]),
            c0_den: coeffs(&s["controller"]["den"]),
            model_delay: t2,
        }
    }

    fn plant(&self, w: f64) -> Complex64 {
        let s = Complex64::new(0.0, w);
        poly(&self.plant_num, s) / poly(&self.plant_den, s)
    }

    /// The whole controller: C0, with the Smith predictor around it.
    fn controller(&self, w: f64) -> Complex64 {
        let s = Complex64::new(0.0, w);
        let c0 = poly(&self.c0_num, s) / poly(&self.c0_den, s);
        match self.model_delay {
            Some(t2) => c0 / (1.0 + c0 * self.plant(w) * (1.0 - (-s * t2).exp())),
            None => c0,
        }
    }
}

struct Row {
    omega: f64,
    k: Complex64,
    s: f64,
    t: f64,
    m: f64,
}

fn parse_csv(text: &str) -> Vec<Row> {
    let mut lines = text.lines();
    assert_eq!(
        lines.next().unwrap(),
        "omega,controller_re,controller_im,s_abs,t_abs,m_abs"
    );
    lines
        .map(|l| {
            let v: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
            assert_eq!(v.len(), 6, "{l}");
            Row {
                omega: v[0],
                k: Complex64::new(v[1], v[2]),
                s: v[3],
                t: v[4],
                m: v[5],
            }
        })
        .collect()
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= SAME_VALUE * b.abs().max(1e-300)
}

/// The printed |S|, |T|, |M| are those of the printed controller with the
/// true plant and delay computed here (S + T = 1, M = K·S), and the printed
/// controller is C0 (neglect, pade) or C0 inside the Smith predictor with the
/// design's model delay: for the paper's designs and two plants not in the repo.
#[test]
fn response_columns_are_the_loop_of_the_printed_controller() {
    let dir = temp("columns");
    let lag2 = write(&dir, "lag2.toml", LAG2_PADE);
    let osc = write(&dir, "osc.toml", OSC_PADE);
    let paper_plant = ([2.0], [1.0, 3.0, 2.0]);
    let cases = [
        (lag2.clone(), vec![1.0], vec![10.0, 7.0, 1.0], 2.0, None),
        (osc, vec![1.0], vec![1.0, 0.2, 1.0], 1.0, None),
        (
            "designs/fig5-k50.toml".to_string(),
            paper_plant.0.to_vec(),
            paper_plant.1.to_vec(),
            3.0,
            None,
        ),
        (
            "designs/smith-k0.5.toml".to_string(),
            paper_plant.0.to_vec(),
            paper_plant.1.to_vec(),
            3.0,
            Some(3.5),
        ),
    ];
    for (file, num, den, delay, t2) in cases {
        let l = Loop::of(&file, &num, &den, delay, t2);
        let rows = parse_csv(&stdout(&["response", &file]));
        assert_eq!(rows.len(), 801, "{file}: the default grid");
        assert_eq!((rows[0].omega, rows[800].omega), (1e-4, 1e4));
        for r in &rows {
            let w = r.omega;
            let k = l.controller(w);
            assert!(
                (r.k - k).norm() <= SAME_VALUE * k.norm(),
                "{file} at {w}: K {} vs {k}",
                r.k
            );
            let p = l.plant(w) * Complex64::new(0.0, -w * l.delay).exp();
            let s = 1.0 / (1.0 + p * r.k);
            let t = p * r.k * s;
            assert!((s + t - 1.0).norm() < SAME_VALUE);
            assert!(
                close(r.s, s.norm()),
                "{file} at {w}: |S| {} vs {}",
                r.s,
                s.norm()
            );
            assert!(
                close(r.t, t.norm()),
                "{file} at {w}: |T| {} vs {}",
                r.t,
                t.norm()
            );
            assert!(close(r.m, (r.k * s).norm()), "{file} at {w}: |M|");
        }
    }
    std::fs::remove_dir_all(dir).ok();
}

/// The discrete response ends at π/ts, and at low frequency it is the
/// continuous one within the Tustin warping: the deployed C0(e^(jωts)) is
/// C0(jω') with ω' = (2/ts)·tan(ωts/2), so each of the n poles and zeros
/// moves its factor by at most δ = tan(ωts/2)/(ωts/2) − 1.
#[test]
fn discrete_response_matches_the_continuous_one_at_low_frequency() {
    let dir = temp("discrete");
    let lag2 = write(&dir, "lag2.toml", LAG2_PADE);
    for (file, ts) in [(lag2.as_str(), 0.05), ("designs/fig6-k10.toml", 0.05)] {
        let s: serde_json::Value =
            serde_json::from_str(&stdout(&["synth", file, "--json"])).unwrap();
        let n = (coeffs(&s["controller"]["num"]).len() + coeffs(&s["controller"]["den"]).len() - 2)
            as f64;
        let args = [
            "response", file, "--from", "1e-4", "--to", "0.1", "--points", "31",
        ];
        let cont = parse_csv(&stdout(&args));
        let mut dargs = args.to_vec();
        dargs.push("--discrete");
        let disc = parse_csv(&stdout(&dargs));
        assert_eq!(cont.len(), disc.len());
        for (c, d) in cont.iter().zip(&disc) {
            assert_eq!(c.omega, d.omega);
            let h = c.omega * ts / 2.0;
            let delta = h.tan() / h - 1.0;
            let bound = n * delta * (1.0 + n * delta) + SAME_VALUE;
            assert!(
                (d.k - c.k).norm() <= bound * c.k.norm(),
                "{file} at {}: {} vs {}",
                c.omega,
                d.k,
                c.k
            );
        }
        let full = parse_csv(&stdout(&["response", file, "--discrete"]));
        let nyquist = std::f64::consts::PI / ts;
        assert_eq!(full.last().unwrap().omega, nyquist);
        assert!(full.iter().all(|r| r.omega <= nyquist));
    }
    std::fs::remove_dir_all(dir).ok();
}

/// `--json` carries the same numbers as the CSV, and the design's name.
#[test]
fn response_json_has_the_csv_numbers() {
    let args = ["response", "designs/smith-robust.toml", "--points", "50"];
    let rows = parse_csv(&stdout(&args));
    let mut jargs = args.to_vec();
    jargs.push("--json");
    let v: serde_json::Value = serde_json::from_str(&stdout(&jargs)).unwrap();
    assert_eq!(v["name"], "smith-robust");
    assert_eq!(v["discrete"], false);
    assert_eq!(v["model_delay"], 3.5);
    let pts = v["points"].as_array().unwrap();
    assert_eq!(pts.len(), rows.len());
    // serde_json's default float parser may be one ulp off the shortest
    // round-trip text both outputs print.
    let ulps = |a: f64, b: f64| (a - b).abs() <= PARSE_ULPS * f64::EPSILON * b.abs();
    for (p, r) in pts.iter().zip(&rows) {
        let f = |k: &str| p[k].as_f64().unwrap();
        assert!(ulps(f("omega"), r.omega));
        assert!(ulps(f("controller_re"), r.k.re), "{p} vs {}", r.k);
        assert!(ulps(f("controller_im"), r.k.im), "{p} vs {}", r.k);
        assert!(ulps(f("s_abs"), r.s) && ulps(f("t_abs"), r.t) && ulps(f("m_abs"), r.m));
    }
}

/// Bad ranges exit 2 with one line naming the violated condition.
#[test]
fn bad_ranges_exit_2_naming_the_condition() {
    let f = "designs/fig5-k50.toml";
    for (extra, says) in [
        (vec!["--from", "0"], "must be > 0"),
        (vec!["--from", "-1"], "must be > 0"),
        (vec!["--to", "inf"], "finite"),
        (vec!["--from", "NaN"], "finite"),
        (vec!["--from", "10", "--to", "1"], "must be below --to"),
        (vec!["--from", "1", "--to", "1"], "must be below --to"),
        (vec!["--points", "1"], "MAX_RESPONSE_POINTS"),
        (vec!["--points", "100001"], "MAX_RESPONSE_POINTS"),
        (vec!["--from", "100", "--discrete"], "Nyquist frequency"),
    ] {
        let mut args = vec!["response", f];
        args.extend(&extra);
        let out = hinf(&args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{extra:?}: {err}");
        assert!(err.contains(says), "{extra:?}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "{err}");
        assert!(out.stdout.is_empty());
    }
}
