//! controller-core's runtime against host-tools' independent f64 law (direct
//! polynomial form of C0(z), G0(z) and the delayed model): f64 to 1e-12, f32
//! to 1e-5 relative or the f32 coefficient-rounding sensitivity if larger
//! (poles near z = 1 make it ~5e-5 here), Q31 within the quantisation
//! report's bound.
//!
//! The inputs are a realistic (r, y) record: a closed-loop run of the host law
//! on the exact discrete plant with measurement noise; both laws are then fed
//! the same record, so their outputs are comparable sample by sample.

use controller_core::NumberFormat;
use controller_core::coefficients::Cascade;
use host_tools::codegen::{self, Generated};
use host_tools::design::{Design, Scenario};
use host_tools::dsim::{self, DiscreteLaw, HostLaw, RuntimeLaw};
use host_tools::hinf;
use host_tools::plant::{DiscretePlant, PlantOverrides};

/// Samples compared: the report's error-bound horizon.
const STEPS: usize = host_tools::quantise::DEFAULT_HORIZON;

/// The f64 runtime (sections in a different realisation: anti-windup form,
/// scaled DF1) agrees with the direct form to rounding: 1e-12 absolute on |u| ≲ 2.
const F64_TOL: f64 = 1e-12;

/// f32 against f64, relative to max |u|: the figure, raised to the
/// coefficient-rounding sensitivity where that is larger (see `check`).
const F32_REL_TOL: f64 = 1e-5;

/// f32 unit roundoff: the Q31 kernel takes and returns f32 physical samples.
const F32_EPS: f64 = f32::EPSILON as f64;

fn design(name: &str) -> Design {
    Design::load(format!("{}/../designs/{name}.toml", env!("CARGO_MANIFEST_DIR")).as_ref()).unwrap()
}

fn generated(d: &Design) -> Generated {
    codegen::generate_synthesis(&hinf::synthesize(d).unwrap()).unwrap()
}

/// (r, y, u_host) of a closed-loop run of the host law with noise.
fn record(d: &Design, g: &Generated) -> Vec<(f64, f64, f64)> {
    let o = PlantOverrides {
        noise_std: Some(0.01),
        seed: Some(11),
        ..Default::default()
    };
    let mut plant = DiscretePlant::from_design(d, &o).unwrap();
    let mut law = HostLaw::new(&g.law);
    dsim::run(&mut plant, &mut law, |_| 1.0, STEPS)
        .iter()
        .map(|r| (r.r, r.y, r.u))
        .collect()
}

fn replay(g: &Generated, format: NumberFormat, rec: &[(f64, f64, f64)]) -> Vec<f64> {
    let mut law = RuntimeLaw::with_format(&g.set, format).unwrap();
    rec.iter().map(|&(r, y, _)| law.step(r, y)).collect()
}

/// Σ over the sections of every cascade of (Σ|b|)/|Σb| + (Σ|a|)/|1 + Σa|
/// (the integrator's exact denominator excluded): the relative DC-gain
/// sensitivity of the sections to relative coefficient errors.
fn f32_sensitivity(set: &controller_core::CoefficientSet) -> f64 {
    let sens = |c: &Cascade| -> f64 {
        c.sections
            .iter()
            .map(|s| {
                let nb = (s.b0 + s.b1 + s.b2).abs();
                let b = if nb > 0.0 {
                    (s.b0.abs() + s.b1.abs() + s.b2.abs()) / nb
                } else {
                    0.0
                };
                let a = if s.is_integrator() {
                    0.0
                } else {
                    (s.a1.abs() + s.a2.abs()) / ((1.0 + s.a1) + s.a2).abs()
                };
                b + a
            })
            .sum()
    };
    let mut k = sens(&set.controller);
    if let Some(m) = &set.smith {
        k += sens(&m.model);
        if let Some(dm) = &m.delayed_model {
            k += sens(dm);
        }
    }
    k
}

fn check(d: &Design) {
    let g = generated(d);
    let rec = record(d, &g);
    let u_peak = rec.iter().map(|x| x.2.abs()).fold(0.0, f64::max);
    assert!(
        u_peak < d.runtime.u_max && u_peak > 0.1,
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
    // Rounding the coefficients to f32 changes the law itself: to first
    // order, a half-ulp change of every coefficient moves the relative DC
    // gain of each section by up to ε/2·κ (κ: coefficient-sum / DC sum, large
    // for poles near z = 1). That, not the arithmetic, limits f32 here.
    let f32_tol = F32_REL_TOL.max(0.5 * F32_EPS * f32_sensitivity(&g.set));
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
        "{}: max |u| {u_peak:.4}; f64 {e64:.2e}, f32 {e32:.2e} ({:.2e} rel, tolerance {f32_tol:.2e}), Q31 {eq:.2e} (bound {bound:.2e})",
        d.name,
        e32 / u_peak
    );
    assert!(e64 <= F64_TOL, "{}: f64 runtime differs by {e64:e}", d.name);
    assert!(
        e32 <= f32_tol * u_peak,
        "{}: f32 runtime differs by {e32:e} (> {f32_tol:e} relative)",
        d.name
    );
    assert!(
        eq <= bound,
        "{}: Q31 runtime differs by {eq:e} > bound {bound:e}",
        d.name
    );
}

#[test]
fn plain_controller_runtime_matches_the_host_law() {
    check(&design("fig5-k50"));
}

#[test]
fn smith_runtime_matches_the_host_law() {
    check(&design("smith-k0.5"));
}

#[test]
fn fractional_smith_runtime_matches_the_host_law() {
    let mut d = design("smith-k0.5");
    if let Scenario::Smith { model_delay, .. } = &mut d.scenario {
        // 70.4 samples: the modified z-transform path.
        *model_delay = 3.52;
    }
    let g = generated(&d);
    assert!(g.set.smith.as_ref().unwrap().delayed_model.is_some());
    check(&d);
}
