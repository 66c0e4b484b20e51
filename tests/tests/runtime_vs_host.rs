//! controller-core's runtime against hinf's independent f64 law (direct
//! polynomial form of C0(z), G0(z) and the delayed model), on every design in
//! designs/: f64 to 1e-12, f32 to 1e-5 of max |u|, Q31 within the quantisation
//! report's bound; an exact design's set against hinf's stepper of its discrete law, each
//! in its own closed loop.
//!
//! The inputs are a realistic (r, y) record: a closed-loop run of the host law
//! on the exact discrete plant with measurement noise; both laws are then fed
//! the same record, so their outputs are comparable sample by sample.
//!
//! Both of those laws come from the same discretisation, so the last test checks the deployed
//! law against a Tustin discretisation of C0(s) done here by hand.

use controller_core::NumberFormat;
use hinf::deploy::exact_law::HostStepper;
use hinf::deploy::{self, Generated};
use hinf::design::{Design, Scenario};
use hinf::sim::plant::{DiscretePlant, PlantOverrides};
use hinf::sim::stepper::{self, ControlLaw, ReferenceLaw, RuntimeLaw};
use hinf::synthesis;
use num_complex::Complex64;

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

/// hinf's exact-law stepper as a loop law (it takes e = r − y).
struct HostExact(HostStepper);

impl ControlLaw for HostExact {
    fn step(&mut self, r: f64, y: f64) -> f64 {
        self.0.step(r - y)
    }
}

/// An exact design's deployed set, run by controller-core's runtime in each format in a
/// closed loop with the noise-free sampled plant, against hinf's independent stepper of the
/// discrete law ([`HostStepper`]) in a loop of its own (the law's integrator is implicit: a
/// law fed another loop's steady error would ramp). Tolerances are those of
/// hinf/tests/deploy/exact_law.rs (same law structure, same sensitivity near z = 1).
fn check_exact(d: &Design) {
    /// f64: increment-form sections against textbook DF1 (fig5-exact: 1.6e-12 of max |u|).
    const F64_REL: f64 = 1e-11;
    /// f32: coefficient sensitivity of M's and R's poles near z = 1 (fig5-exact: 6.8e-4).
    const F32_REL: f64 = 1e-3;
    /// Q31: the same sensitivity in Q2.29 (fig5-exact: 1.2e-3).
    const Q31_REL: f64 = 5e-3;
    let x = deploy::generate_exact(d).unwrap();
    let g = &x.generated;
    let run = |law: &mut dyn ControlLaw| -> Vec<f64> {
        let mut plant = DiscretePlant::from_design(d, &PlantOverrides::default()).unwrap();
        stepper::run(&mut plant, law, |_| 1.0, STEPS)
            .iter()
            .map(|r| r.u)
            .collect()
    };
    let host = run(&mut HostExact(HostStepper::new(&g.law)));
    let u_peak = host.iter().map(|u| u.abs()).fold(0.0, f64::max);
    assert!(u_peak > 0.1, "{}: the loop is driven", d.name);
    for (format, rel) in [
        (NumberFormat::F64, F64_REL),
        (NumberFormat::F32, F32_REL),
        (NumberFormat::Q31, Q31_REL),
    ] {
        let u = run(&mut RuntimeLaw::with_format(&g.set, format).unwrap());
        let e = host
            .iter()
            .zip(&u)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        eprintln!(
            "{} {format}: max |u − u_host| = {:.2e} of max |u| {u_peak:.4}",
            d.name,
            e / u_peak
        );
        assert!(
            e <= rel * u_peak,
            "{} {format}: {e:e} > {rel:e}·{u_peak}",
            d.name
        );
    }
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
        let d = design(n);
        if matches!(d.problem.scenario, Scenario::Exact { .. }) {
            check_exact(&d);
        } else {
            check(&d);
        }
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

// ---------------------------------------------------------------------------------------------
// The deployed law against an independent discretisation. Both sides above come from the same
// code generation (C0(z) from `hinf::deploy::discretise`), so a discretisation bug would show
// on neither; here C0(z) is computed by hand from C0(s) with plain polynomial arithmetic.

/// a·b, coefficients lowest power first.
fn poly_mul(a: &[f64], b: &[f64]) -> Vec<f64> {
    let mut out = vec![0.0; a.len() + b.len() - 1];
    for (i, x) in a.iter().enumerate() {
        for (j, y) in b.iter().enumerate() {
            out[i + j] += x * y;
        }
    }
    out
}

/// Σₖ pₖ·cᵏ·(z − 1)ᵏ·(z + 1)ⁿ⁻ᵏ: p(s) under s = c·(z − 1)/(z + 1), times (z + 1)ⁿ.
fn bilinear(p: &[f64], c: f64, n: usize) -> Vec<f64> {
    let mut out = vec![0.0; n + 1];
    for (k, &pk) in p.iter().enumerate() {
        let mut term = vec![pk * c.powi(k as i32)];
        for _ in 0..k {
            term = poly_mul(&term, &[-1.0, 1.0]);
        }
        for _ in k..n {
            term = poly_mul(&term, &[1.0, 1.0]);
        }
        for (o, t) in out.iter_mut().zip(&term) {
            *o += t;
        }
    }
    out
}

/// C0(z) = B(z)/A(z) by Tustin (prewarped at ω when given), lowest power of z first.
fn tustin_by_hand(
    c0: &hinf::model::rational::Rational,
    ts: f64,
    prewarp: Option<f64>,
) -> (Vec<f64>, Vec<f64>) {
    let c = match prewarp {
        None => 2.0 / ts,
        Some(w) => w / (w * ts / 2.0).tan(),
    };
    let n = c0.den.degree();
    (
        bilinear(c0.num.coeffs(), c, n),
        bilinear(c0.den.coeffs(), c, n),
    )
}

fn eval(p: &[f64], z: Complex64) -> Complex64 {
    p.iter()
        .rev()
        .fold(Complex64::new(0.0, 0.0), |acc, &c| acc * z + c)
}

/// The deployed cascade gain·Π (b0 + b1 z⁻¹ + b2 z⁻²)/(1 + a1 z⁻¹ + a2 z⁻²) at z.
fn cascade_at(c: &controller_core::coefficients::Cascade, z: Complex64) -> Complex64 {
    let zi = 1.0 / z;
    c.sections
        .iter()
        .map(|s| (s.b0 + s.b1 * zi + s.b2 * zi * zi) / (1.0 + s.a1 * zi + s.a2 * zi * zi))
        .product::<Complex64>()
        * c.gain
}

/// The impulse response of B(z)/A(z) (lowest power first) by its difference equation.
fn impulse_by_hand(b: &[f64], a: &[f64], steps: usize) -> Vec<f64> {
    let n = a.len() - 1;
    let lead = a[n];
    let mut u = vec![0.0; steps];
    for k in 0..steps {
        // z⁻ⁱ has coefficient b[n − i] (a[n − i]) after dividing by zⁿ; the input is δ[k].
        let mut acc = if k <= n { b[n - k] } else { 0.0 };
        for i in 1..=n.min(k) {
            acc -= a[n - i] * u[k - i];
        }
        u[k] = acc / lead;
    }
    u
}

/// Frequency-response agreement of the deployed sections with the hand-made C0(z): the roots
/// of C0 are found, mapped, grouped and multiplied out on one side, the polynomials expanded
/// on the other.
const INDEPENDENT_FREQ_REL: f64 = 1e-9;
/// The f64 runtime's impulse response against the hand-made difference equation, relative to
/// its peak (the direct form of a 4th-order law near z = 1 loses a few digits).
const INDEPENDENT_IMPULSE_REL: f64 = 1e-8;
/// 20 s at ts = 0.05 s: past every transient of the paper's laws.
const IMPULSE_STEPS: usize = 400;

fn check_against_hand_tustin(d: &Design) {
    let syn = synthesis::synthesize(&d.problem).unwrap();
    let g = deploy::generate_synthesis(d, &syn).unwrap();
    let spec = &d.deploy.discrete;
    assert_eq!(spec.method, hinf::design::Method::Tustin, "{}", d.name);
    let ts = spec.ts;
    let (b, a) = tustin_by_hand(&syn.controller, ts, spec.prewarp);
    // Frequency response, from below the law's corners to 0.9 of Nyquist. (Not much lower:
    // the expanded polynomials cancel near their root z = 1, about 1e-11/|z − 1| relative.)
    for w in [
        0.03,
        0.1,
        0.3,
        1.0,
        5.0,
        20.0,
        0.9 * std::f64::consts::PI / ts,
    ] {
        let z = Complex64::from_polar(1.0, w * ts);
        let want = eval(&b, z) / eval(&a, z);
        let got = cascade_at(&g.set.controller, z);
        let rel = (got - want).norm() / want.norm();
        assert!(
            rel < INDEPENDENT_FREQ_REL,
            "{}: at ω = {w} the deployed law gives {got}, Tustin by hand {want} ({rel:.1e})",
            d.name
        );
    }
    // The f64 runtime (anti-windup form, sections in increment form) driven by an impulse
    // in r, with y = 0: its output is C0(z)'s impulse response (unsaturated).
    use controller_core::controller::{Controller, ControllerState, Options};
    let c = Controller::<controller_core::kernel::F64, 8>::new(&g.set, Options::default()).unwrap();
    let mut s = ControllerState::new(&c);
    let want = impulse_by_hand(&b, &a, IMPULSE_STEPS);
    let peak = want.iter().fold(0.0f64, |m, u| m.max(u.abs()));
    assert!(
        peak > 0.0 && peak < d.deploy.runtime.u_max,
        "{}: unsaturated",
        d.name
    );
    let worst = want
        .iter()
        .enumerate()
        .map(|(k, w)| (c.step(&mut s, if k == 0 { 1.0 } else { 0.0 }, 0.0) - w).abs())
        .fold(0.0f64, f64::max);
    eprintln!(
        "{}: runtime vs hand-made Tustin impulse response: {:.1e} of peak",
        d.name,
        worst / peak
    );
    assert!(
        worst <= INDEPENDENT_IMPULSE_REL * peak,
        "{}: runtime impulse response off by {worst:e} (peak {peak})",
        d.name
    );
    assert_eq!(s.status().saturated, 0);
}

/// Every kind of design (neglect, Padé, Smith) and a prewarped Tustin law.
#[test]
fn the_deployed_law_matches_an_independent_tustin_discretisation() {
    for name in ["fig5-k50", "fig6-k10", "smith-robust"] {
        check_against_hand_tustin(&design(name));
    }
    let mut d = design("fig6-k5");
    d.deploy.discrete.prewarp = Some(2.0);
    check_against_hand_tustin(&d);
}
