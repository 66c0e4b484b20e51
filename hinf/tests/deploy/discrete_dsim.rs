//! The in-process discrete loop: repeatable bit for bit, stable, and the
//! runtime's closed loop equal to the host law's closed loop.

use controller_core::NumberFormat;
use hinf::deploy;
use hinf::design::Design;
use hinf::sim::plant::{DiscretePlant, PlantOverrides};
use hinf::sim::stepper::{self, Record, ReferenceLaw, RuntimeLaw};

fn design(name: &str) -> Design {
    Design::load(format!("{}/../designs/{name}.toml", env!("CARGO_MANIFEST_DIR")).as_ref()).unwrap()
}

/// 60 s of the loop at the design's ts, unit step, with noise.
fn run(d: &Design, law: &mut dyn stepper::ControlLaw) -> Vec<Record> {
    let o = PlantOverrides {
        noise_std: Some(0.01),
        seed: Some(3),
        ..Default::default()
    };
    let mut plant = DiscretePlant::from_design(d, &o).unwrap();
    stepper::step_response(&mut plant, law, 1.0, 60.0).records
}

#[test]
fn runs_repeat_bit_for_bit() {
    for name in ["fig5-k50", "smith-k0.5"] {
        let d = design(name);
        let g = deploy::generate_design(&d).unwrap();
        let a = run(&d, &mut RuntimeLaw::new(&g.set).unwrap());
        let b = run(&d, &mut RuntimeLaw::new(&g.set).unwrap());
        let bits = |r: &[Record]| {
            r.iter()
                .map(|x| (x.y.to_bits(), x.u.to_bits()))
                .collect::<Vec<_>>()
        };
        assert_eq!(bits(&a), bits(&b), "{name}");
    }
}

#[test]
fn the_runtime_closed_loop_equals_the_host_law_and_settles() {
    for name in ["fig5-k50", "smith-k0.5"] {
        let d = design(name);
        let g = deploy::generate_design(&d).unwrap();
        let host = run(&d, &mut ReferenceLaw::new(&g.law));
        let rt = run(
            &d,
            &mut RuntimeLaw::with_format(&g.set, NumberFormat::F64).unwrap(),
        );
        let diff = host
            .iter()
            .zip(&rt)
            .map(|(a, b)| (a.y - b.y).abs().max((a.u - b.u).abs()))
            .fold(0.0, f64::max);
        // Both loops are stable, so rounding differences stay at rounding size.
        assert!(diff < 1e-11, "{name}: closed loops differ by {diff:e}");
        let q = run(
            &d,
            &mut RuntimeLaw::with_format(&g.set, NumberFormat::Q31).unwrap(),
        );
        let m = stepper::metrics(&q, 1.0, None);
        assert!(!m.diverged, "{name}");
        // Unit step with 1 % noise: the last 10 s average within 1 % of r.
        let tail: Vec<f64> = q.iter().filter(|x| x.t >= 50.0).map(|x| x.y).collect();
        let mean = tail.iter().sum::<f64>() / tail.len() as f64;
        assert!((mean - 1.0).abs() < 0.01, "{name}: settles at {mean}");
    }
}
