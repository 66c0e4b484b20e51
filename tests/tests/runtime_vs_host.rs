//! controller-core's runtime against hinf's independent f64 law (direct
//! polynomial form of C0(z), G0(z) and the delayed model), on every design in
//! designs/: f64 to 1e-12, f32 to 1e-5 of max |u|, Q31 within the quantisation
//! report's bound.
//!
//! The inputs are a realistic (r, y) record: a closed-loop run of the host law
//! on the exact discrete plant with measurement noise; both laws are then fed
//! the same record, so their outputs are comparable sample by sample.

use controller_core::NumberFormat;
use hinf::deploy::{self, Generated};
use hinf::design::{Design, Scenario};
use hinf::sim::plant::{DiscretePlant, PlantOverrides};
use hinf::sim::stepper::{self, ControlLaw, ReferenceLaw, RuntimeLaw};
use hinf::synthesis;

/// Samples compared: the report's error-bound horizon.
const STEPS: usize = hinf::deploy::quantise::DEFAULT_HORIZON;

/// The f64 runtime (sections in a different realisation: anti-windup form,
/// scaled DF1) agrees with the direct form to rounding: 1e-12 absolute on |u| ≲ 2.
const F64_TOL: f64 = 1e-12;

/// f32 against f64, relative to max |u|: the figure. (The f32
/// sections run in increment form; in textbook DF1 the paper's designs miss
/// this by up to 4×, see controller_core::float.)
const F32_REL_TOL: f64 = 1e-5;

/// f32 unit roundoff: the Q31 kernel takes and returns f32 physical samples.
const F32_EPS: f64 = f32::EPSILON as f64;

fn design(name: &str) -> Design {
    Design::load(format!("{}/../designs/{name}.toml", env!("CARGO_MANIFEST_DIR")).as_ref()).unwrap()
}

fn generated(d: &Design) -> Generated {
    deploy::generate_synthesis(d, &synthesis::synthesize(&d.problem).unwrap()).unwrap()
}

/// (r, y, u_host) of a closed-loop run of the host law with noise.
fn record(d: &Design, g: &Generated) -> Vec<(f64, f64, f64)> {
    let o = PlantOverrides {
        noise_std: Some(0.01),
        seed: Some(11),
        ..Default::default()
    };
    let mut plant = DiscretePlant::from_design(d, &o).unwrap();
    let mut law = ReferenceLaw::new(&g.law);
    stepper::run(&mut plant, &mut law, |_| 1.0, STEPS)
        .iter()
        .map(|r| (r.r, r.y, r.u))
        .collect()
}

fn replay(g: &Generated, format: NumberFormat, rec: &[(f64, f64, f64)]) -> Vec<f64> {
    let mut law = RuntimeLaw::with_format(&g.set, format).unwrap();
    rec.iter().map(|&(r, y, _)| law.step(r, y)).collect()
}

fn check(d: &Design) {
    let g = generated(d);
    let rec = record(d, &g);
    let u_peak = rec.iter().map(|x| x.2.abs()).fold(0.0, f64::max);
    assert!(
        u_peak < d.deploy.runtime.u_max && u_peak > 0.1,
        "{}: u stays inside the limits",
        d.name
    );
    let err = |u: &[f64]| {
        rec.iter()
            .zip(u)
            .map(|(x, u)| (x.2 - u).abs())
            .fold(0.0, f64::max)
    };

    let e64 = err(&replay(&g, NumberFormat::F64, &rec));
    let e32 = err(&replay(&g, NumberFormat::F32, &rec));
    let eq = err(&replay(&g, NumberFormat::Q31, &rec));

    let e_max = rec.iter().map(|x| (x.0 - x.1).abs()).fold(0.0, f64::max);
    let ry_max = rec
        .iter()
        .map(|x| x.0.abs() + x.1.abs())
        .fold(0.0, f64::max);
    let q = g.set.q31.as_ref().unwrap();
    let lsb_in = q.input_full_scale / 2f64.powi(31);
    // Input error per sample: r and y each rounded to f32, scaled in f32 and
    // rounded to Q31 (two f32 roundings and half an LSB each, generously 2 LSB).
    let input_error = 2.0 * F32_EPS * ry_max + 2.0 * lsb_in;
    // Output: Q31 → f32 physical, one scaling and one rounding.
    let output_error = 2.0 * F32_EPS * u_peak;
    let bound = g.realisation.report.error_bound.bound(e_max, input_error) + output_error;
    eprintln!(
        "{}: max |u| {u_peak:.4}; f64 {e64:.2e}, f32 {e32:.2e} ({:.2e} rel), Q31 {eq:.2e} (bound {bound:.2e})",
        d.name,
        e32 / u_peak
    );
    assert!(e64 <= F64_TOL, "{}: f64 runtime differs by {e64:e}", d.name);
    assert!(
        e32 <= F32_REL_TOL * u_peak,
        "{}: f32 runtime differs by {e32:e} (> {F32_REL_TOL:e} of max |u| {u_peak})",
        d.name
    );
    assert!(
        eq <= bound,
        "{}: Q31 runtime differs by {eq:e} > bound {bound:e}",
        d.name
    );
}

#[test]
fn every_design_runtime_matches_the_host_law() {
    let dir = format!("{}/../designs", env!("CARGO_MANIFEST_DIR"));
    let mut names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| {
            let p = e.unwrap().path();
            (p.extension()? == "toml")
                .then(|| p.file_stem().unwrap().to_string_lossy().into_owned())
        })
        .collect();
    names.sort();
    assert!(
        names.iter().any(|n| n.starts_with("smith")) && names.len() >= 9,
        "the paper's designs are in {dir}: {names:?}"
    );
    for n in &names {
        check(&design(n));
    }
}

#[test]
fn fractional_smith_runtime_matches_the_host_law() {
    let mut d = design("smith-k0.5");
    if let Scenario::Smith { model_delay, .. } = &mut d.problem.scenario {
        // 70.4 samples: the modified z-transform path.
        *model_delay = 3.52;
    }
    let g = generated(&d);
    assert!(g.set.smith.as_ref().unwrap().delayed_model.is_some());
    check(&d);
}
