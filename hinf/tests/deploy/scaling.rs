//! The deployed loop's signal ranges that size the Q31 input full scale:
//! the closed-loop ℓ1 norms against an independent simulation (the exact
//! state-space plant and the host reference law), finite for integrating and
//! unstable plants, and the full scale the set carries sized from them.

use hinf::deploy::discretise::Discrete;
use hinf::deploy::quantise::{self, FULL_SCALE_HEADROOM};
use hinf::deploy::scaling;
use hinf::design::Design;
use hinf::sim::plant::{DiscretePlant, PlantOverrides};
use hinf::sim::stepper::{self, ReferenceLaw};
use hinf::synthesis;

/// Samples of the independent impulse responses: every loop here decays by
/// e^(−40) or more within them (slowest closed-loop pole −0.1 rad/s at
/// ts = 0.05 s: e^(−0.1·0.05·8000) = e^(−40)).
const SAMPLES: usize = 8000;

/// Agreement of the two ℓ1 sums: both add the same samples in f64 (up to
/// 1e4 terms of size ≤ 1, so ~1e-12 of rounding), the tail the independent
/// one leaves out is below e^(−40) of the sum; the state-space and transfer
/// function forms of the plant differ by rounding of their coefficients
/// (~1e-12 relative through the loop's sensitivity).
const L1_REL_TOL: f64 = 1e-8;

fn design(text: &str) -> Design {
    Design::from_toml_str(text).unwrap()
}

const INTEGRATING: &str = r#"
name = "int-pade"
plant = { num = [0.2], den = [1.0, 0.0], delay = 2.0 }
noise = { num = [1.0, 0.5] }
weights = { s_num = [1.0], s_den = [1.0, 0.0], m_num = [0.7853981633974483, 1.0], m_den = [1.0] }
design = { scenario = "pade" }
discrete = { ts = 0.05 }
runtime = { format = "q31" }
"#;

const UNSTABLE: &str = r#"
name = "unst-pade"
plant = { num = [1.0], den = [1.0, -0.1], delay = 1.0 }
noise = { num = [1.0, 0.1] }
weights = { s_num = [1.0], s_den = [1.0, 0.0], m_num = [1.0, 1.0], m_den = [1.0] }
design = { scenario = "pade" }
discrete = { ts = 0.05 }
runtime = { format = "q31" }
"#;

fn paper(name: &str) -> Design {
    Design::load(format!("{}/../designs/{name}.toml", env!("CARGO_MANIFEST_DIR")).as_ref()).unwrap()
}

fn law(d: &Design) -> Discrete {
    Discrete::from_synthesis(d, &synthesis::synthesize(&d.problem).unwrap()).unwrap()
}

/// ℓ1 of y's response to a reference impulse, and of y's and u's response
/// to an impulse at the plant input (the difference of the responses to a
/// unit load step at t = 0), by the stepper on the state-space plant.
fn independent_l1(d: &Design, l: &Discrete) -> (f64, f64, f64) {
    let mut quiet = d.clone();
    quiet.sim.load_step = 0.0;
    let mut plant = DiscretePlant::from_design(&quiet, &PlantOverrides::default()).unwrap();
    let mut host = ReferenceLaw::new(l);
    let rec = stepper::run(
        &mut plant,
        &mut host,
        |k| if k == 0 { 1.0 } else { 0.0 },
        SAMPLES,
    );
    let r_to_y = rec.iter().map(|x| x.y.abs()).sum();
    let mut loaded = d.clone();
    loaded.sim.load_step = 1.0;
    loaded.sim.load_time = 0.0;
    let mut plant = DiscretePlant::from_design(&loaded, &PlantOverrides::default()).unwrap();
    let mut host = ReferenceLaw::new(l);
    let rec = stepper::run(&mut plant, &mut host, |_| 0.0, SAMPLES);
    let diff = |f: fn(&stepper::Record) -> f64| -> f64 {
        let mut prev = 0.0;
        rec.iter()
            .map(|x| {
                let v = f(x) - prev;
                prev = f(x);
                v.abs()
            })
            .sum()
    };
    (r_to_y, diff(|x| x.y), diff(|x| x.u))
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= L1_REL_TOL * a.abs().max(b.abs())
}

#[test]
fn closed_loop_l1_norms_agree_with_an_independent_simulation() {
    for d in [
        design(INTEGRATING),
        design(UNSTABLE),
        paper("fig5-k50"),
        paper("fig6-k10"),
    ] {
        let l = law(&d);
        let ranges = scaling::loop_ranges(&d, &l).unwrap();
        let (r_to_y, d_to_y, d_to_u) = independent_l1(&d, &l);
        assert!(
            close(ranges.y.from_reference, r_to_y),
            "{}: {ranges:?} vs {r_to_y}",
            d.name
        );
        assert!(
            close(ranges.y.from_disturbance, d_to_y),
            "{}: {ranges:?} vs {d_to_y}",
            d.name
        );
        assert!(
            close(ranges.u.from_disturbance, d_to_u),
            "{}: {ranges:?} vs {d_to_u}",
            d.name
        );
        // Without a Smith model, u's response to the load is −T, y's to r is T.
        assert!(
            close(ranges.u.from_disturbance, ranges.y.from_reference),
            "{}: {ranges:?}",
            d.name
        );
        assert!(ranges.input_peak.is_finite() && ranges.input_peak > 0.0);
    }
}

#[test]
fn a_stable_plant_keeps_the_open_loop_bound_where_it_is_tighter() {
    let d = paper("fig5-k50");
    let ranges = scaling::loop_ranges(&d, &law(&d)).unwrap();
    // fig5's plant 2/((s+1)(s+2)) has a positive impulse response: ‖g‖₁ = G(0) = 1.
    let u_abs = 10.0;
    assert!(
        (ranges.open_loop_y - u_abs).abs() <= 1e-9 * u_abs,
        "{ranges:?}"
    );
    assert!(
        ranges.y.bound(1.0, u_abs) > ranges.open_loop_y,
        "{ranges:?}"
    );
    assert_eq!(ranges.y_peak, ranges.open_loop_y);
}

#[test]
fn the_input_full_scale_is_the_loop_range_with_headroom_for_integrating_and_unstable_plants() {
    for d in [design(INTEGRATING), design(UNSTABLE)] {
        let l = law(&d);
        let g = hinf::deploy::generate_design(&d).unwrap();
        let q = g.set.q31.as_ref().unwrap();
        let ranges = scaling::loop_ranges(&d, &l).unwrap();
        // The largest input-unit signal: y (or e) under the reference and an
        // input disturbance as large as the actuator's reach.
        let u_abs = d
            .deploy
            .runtime
            .u_max
            .abs()
            .max(d.deploy.runtime.u_min.abs());
        let e_peak =
            ranges.e.from_reference * d.sim.reference.abs() + ranges.e.from_disturbance * u_abs;
        assert_eq!(ranges.open_loop_y, f64::INFINITY, "{}: ‖g‖₁ = ∞", d.name);
        // The same products summed in another order: a rounding or two apart.
        const ROUNDING_REL: f64 = 4.0 * f64::EPSILON;
        assert!((ranges.e_peak - e_peak).abs() <= ROUNDING_REL * e_peak);
        assert!(ranges.input_peak >= ranges.e_peak);
        assert_eq!(q.input_full_scale, FULL_SCALE_HEADROOM * ranges.input_peak);
        assert_eq!(q.output_full_scale, FULL_SCALE_HEADROOM * u_abs);
        let scales = quantise::full_scales(&d, &l).unwrap();
        assert_eq!(scales.input, q.input_full_scale);
    }
}
