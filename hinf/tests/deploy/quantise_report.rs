//! Fixed point: the exact integrator, the report's error bound against
//! controller-core's Q31 kernel, and unstable quantised laws reported as such.

use controller_core::q31::{Q31Section, Q31State};
use hinf::deploy::discretise::{self, Discrete, Lagged};
use hinf::deploy::quantise::{
    self, Coefficients, ErrorSim, Q31_LSB, QuantiseError, QuantiseOptions,
};
use hinf::deploy::sections;
use hinf::design::Design;
use hinf::model::poly::Poly;
use hinf::synthesis;
use rand::rngs::Xoshiro256PlusPlus;
use rand::{RngExt, SeedableRng};

fn design(name: &str) -> Design {
    Design::load(format!("{}/../designs/{name}.toml", env!("CARGO_MANIFEST_DIR")).as_ref()).unwrap()
}

fn law(d: &Design) -> Discrete {
    Discrete::from_synthesis(d, &synthesis::synthesize(&d.problem).unwrap()).unwrap()
}

#[test]
fn the_tustin_integrator_is_exactly_at_one_in_f64_and_q31() {
    for name in ["fig5-k50", "fig6-k10", "smith-k0.5"] {
        let d = design(name);
        let r = quantise::realise(&d, &law(&d), &QuantiseOptions::default()).unwrap();
        let f = r.frac_bits;
        let float: Vec<_> = r
            .controller
            .sections
            .iter()
            .filter(|s| s.is_integrator())
            .collect();
        assert_eq!(float.len(), 1, "{name}: one f64 integrator section");
        assert_eq!((1.0 + float[0].a1) + float[0].a2, 0.0);
        let q: Vec<_> = r
            .controller
            .q31
            .iter()
            .filter(|s| s.is_integrator(f))
            .collect();
        assert_eq!(q.len(), 1, "{name}: one Q31 integrator section");
        assert_eq!((1i64 << f) + i64::from(q[0].a1) + i64::from(q[0].a2), 0);
        assert!(
            r.report.cascades[0]
                .poles
                .contains(&num_complex::Complex64::new(1.0, 0.0))
        );
    }
}

/// controller-core's Q31 kernel (DF1, i64 accumulator, error feedback) run on
/// the report's integer tables stays within the report's bound of the exact
/// discrete law over the bound's whole horizon, for a random input.
#[test]
fn the_q31_response_stays_inside_the_reported_bound() {
    let d = design("fig5-k50");
    let r = quantise::realise(&d, &law(&d), &QuantiseOptions::default()).unwrap();
    let f = u32::from(r.frac_bits);
    let kernel: Vec<Q31Section> = r
        .controller
        .q31
        .iter()
        .map(|s| Q31Section::new(s, f))
        .collect();
    let mut states = vec![Q31State::default(); kernel.len()];
    let mut exact = ErrorSim::new(&r, Coefficients::Exact);
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(7);
    // |r − y| ≤ E: a random error signal of the size a unit step produces.
    const E: f64 = 1.0;
    let (inp, out) = (r.input_full_scale, r.output_full_scale);
    let (mut worst, mut u_peak) = (0.0f64, 0.0f64);
    for _ in 0..r.report.error_bound.horizon {
        let e: f64 = rng.random_range(-E..=E);
        let mut x = (e / inp / Q31_LSB).round() as i32;
        for (k, s) in kernel.iter().zip(states.iter_mut()) {
            x = k.update(s, x);
        }
        let u_q = f64::from(x) * Q31_LSB * out;
        let u = exact.step(e, None);
        worst = worst.max((u_q - u).abs());
        u_peak = u_peak.max(u.abs());
    }
    // The input was rounded to the nearest Q31 step: half an LSB of input full scale.
    let bound = r.report.error_bound.bound(E, 0.5 * Q31_LSB * inp);
    eprintln!("Q31 kernel vs exact law: worst {worst:e}, bound {bound:e}, max |u| {u_peak}");
    assert!(
        worst <= bound,
        "error {worst:e} exceeds the bound {bound:e}"
    );
    assert!(
        worst > 0.0,
        "a Q31 run that is exact proves nothing about the bound"
    );
    assert!(
        bound < 1e-3 * u_peak,
        "bound {bound:e} is vacuous against |u| ≤ {u_peak}"
    );
}

/// Too few fractional bits make the quantised loop unstable: the report says
/// so (typed error), and the characteristic roots of the rounded law agree.
#[test]
fn an_unstable_quantised_loop_is_an_error() {
    let d = design("fig5-k50");
    let l = law(&d);
    // 8 fractional bits: Q23.8, far too coarse for poles near z = 1 (coarser
    // formats lose the integrator first, a different error).
    const COARSE: u8 = 8;
    let err = quantise::realise(
        &d,
        &l,
        &QuantiseOptions {
            frac_bits: Some(COARSE),
            ..Default::default()
        },
    );
    let unstable = match err {
        Err(QuantiseError::UnstableLoop { unstable, frac, .. }) => {
            assert_eq!(frac, COARSE);
            unstable
        }
        other => panic!("expected an unstable quantised loop, got {other:?}"),
    };
    // Independent count: round the same sections, form z^lag·Dc·Dp + Nc·Np.
    let scales = quantise::full_scales(&d, &l).unwrap();
    let (inp, out) = (scales.input, scales.output);
    let sos = sections::build(&l.controller, inp / out).unwrap();
    let q: Vec<_> = sos
        .sections
        .iter()
        .map(|s| {
            let qs = quantise::round_section(s, COARSE);
            let k = (-(COARSE as f64)).exp2();
            controller_core::coefficients::Section::new(
                qs.b0 as f64 * k,
                qs.b1 as f64 * k,
                qs.b2 as f64 * k,
                qs.a1 as f64 * k,
                qs.a2 as f64 * k,
            )
        })
        .collect();
    let cz = sections::to_ztf(&q, out / inp);
    let term: Lagged = discretise::plant_term(&d, d.problem.plant.delay).unwrap();
    let (nc, dc) = cz.polys();
    let (np, dp) = term.tf.polys();
    let chi = &(&Poly::monomial(term.lag, 1.0) * &(&dc * &dp)) + &(&nc * &np);
    // The coarse numerator puts a zero exactly at z = 1, cancelling the
    // integrator: χ keeps that hidden mode as a root at 1 (to root-finding
    // accuracy), marginal rather than outside; the rest must agree.
    const ROOT_TOL: f64 = 1e-6;
    let outside = chi
        .roots()
        .iter()
        .filter(|r| r.norm() > 1.0 + ROOT_TOL)
        .count() as i64;
    assert_eq!(outside, unstable);
    // The default format is stable.
    assert!(quantise::realise(&d, &l, &QuantiseOptions::default()).is_ok());
}

/// A rounded section that loses stability is reported with its cascade.
#[test]
fn an_unstable_rounded_section_is_an_error() {
    let d = design("smith-k0.5");
    let e = quantise::realise(
        &d,
        &law(&d),
        &QuantiseOptions {
            frac_bits: Some(6),
            ..Default::default()
        },
    );
    assert!(
        matches!(
            e,
            Err(QuantiseError::UnstableSection {
                cascade: "model",
                ..
            })
        ),
        "{e:?}"
    );
}
