//! Random stable plants of order 1–4 (minimum- and non-minimum-phase zeros),
//! random weights of the paper's forms, white or coloured noise: either a
//! typed error or a result that passes every certificate; never a panic.

use hinf::design::{
    DeploySpec, Design, DiscreteSpec, Plant, Problem, RuntimeSpec, Scenario, SimSpec, Weights,
};
use hinf::model::poly::Poly;
use hinf::synthesis::synthesize;
use num_complex::Complex64;
use proptest::prelude::*;

/// Cases per property in CI: each synthesis is ~0.1 ms in release, more in
/// debug; 64 keeps the test under a few seconds.
const CASES: u32 = 64;

/// A root: real (re) or a conjugate pair (re ± j·im).
fn root_strategy(stable: bool, r: Ranges) -> impl Strategy<Value = (f64, f64, bool)> {
    let re = if stable {
        -r.root_max..-r.root_min
    } else {
        r.root_min..r.root_max
    };
    (re, 0.1..3.0f64, any::<bool>())
}

/// The parameter ranges of one property.
#[derive(Clone, Copy, Debug)]
struct Ranges {
    /// Smallest |Re| of a plant root, rad/s.
    root_min: f64,
    /// Largest |Re| of a plant root, rad/s.
    root_max: f64,
    /// Largest M-weight gain k.
    k_max: f64,
    /// Largest Padé order.
    pade_max: usize,
    /// Largest delay, s.
    delay_max: f64,
}

/// Ranges around the paper's example: nearly every synthesis succeeds
/// (seeded scan of 5000: 0.02 % certificate failures, one design; 0.06 %
/// before the quotients were corrected back onto the closed-loop identity;
/// 1.1 % before Dc was divided out through the closed-loop identity,
/// nearly all of them near-non-generic designs, see
/// `synth_regressions.rs`).
const PAPER_LIKE: Ranges = Ranges {
    root_min: 0.1,
    root_max: 5.0,
    k_max: 100.0,
    pade_max: 2,
    delay_max: 5.0,
};

/// Wider ranges (Dc up to degree 12): 2.8 % of these end in
/// `NotEqualizing` and 0.14 % in an unstable closed loop (seeded scan of
/// 5000: 97.06 % certified). Before the quotients Con/Dc, Cod/Dc were
/// corrected back onto the closed-loop identity A·Aq·Cod + B·Ar·Con = C·u*
/// it was 5.24 % `NotEqualizing` (8.7 % before Dc was divided out through
/// the identity): the two separate inexact divisions broke the identity
/// by ~1e-11, which the cancellation in the closed loop (a factor of about
/// λ) turned into a 1e-8…1e-7 drift of the cost. Of the 2.8 % left, most
/// have the identity exact to 1e-13 and the equalized numerator itself off
/// by 1e-8…1e-6 (u of step 4 not accurate enough: near-non-generic designs
/// with λ within 1e-6 of λ_lo and λ up to 1e6, or u with a root near 1e-3
/// in the scaled frequency); 0.6 % are far off (spread ≥ 1e-3),
/// non-generic designs with a badly conditioned undivided controller.
const WIDE: Ranges = Ranges {
    root_min: 0.01,
    root_max: 5.0,
    k_max: 1e3,
    pade_max: 6,
    delay_max: 10.0,
};

/// Harsher ranges (Dc up to degree 15, root spreads of 1e5): a certificate
/// failure is an acceptable, typed outcome here; a wrong answer is not.
/// Seeded scan of 5000: 54.8 % certified (50.8 % before the identity
/// correction), 5.5 % unstable closed loop (6.7 %), 30.0 % `NotEqualizing`
/// (32.9 %), the rest typed design errors (A·Aq and Dc* not coprime,
/// improper optimum) and 0.5 % inexact divisions.
const EXTREME: Ranges = Ranges {
    root_min: 0.001,
    root_max: 50.0,
    k_max: 1e4,
    pade_max: 10,
    delay_max: 30.0,
};

/// A monic polynomial from roots, degree at most `max_degree` (pairs count 2).
fn poly_from(roots: &[(f64, f64, bool)], max_degree: usize) -> Poly {
    let mut zs = Vec::new();
    for &(re, im, pair) in roots {
        if pair && zs.len() + 2 <= max_degree {
            zs.push(Complex64::new(re, im));
            zs.push(Complex64::new(re, -im));
        } else if zs.len() < max_degree {
            zs.push(Complex64::new(re, 0.0));
        }
    }
    Poly::from_roots(&zs)
}

prop_compose! {
    fn design_strategy(r: Ranges)(
        a_order in 1usize..=4,
        a_roots in prop::collection::vec(root_strategy(true, r), 4),
        b_degree in 0usize..=3,
        b_min_phase in prop::collection::vec(any::<bool>(), 3),
        b_stable in prop::collection::vec(root_strategy(true, r), 3),
        b_unstable in prop::collection::vec(root_strategy(false, r), 3),
        gain in 0.1..10.0f64,
        k in 0.01..r.k_max,
        tau in prop::option::of(0.1..5.0f64),
        coloured in prop::option::of(prop::collection::vec(root_strategy(true, r), 8)),
        pade in prop::option::of(1usize..=r.pade_max),
        delay in 0.1..r.delay_max,
    ) -> Design {
        let den = poly_from(&a_roots, a_order);
        let b_roots: Vec<_> = (0..b_degree.min(den.degree()))
            .map(|i| if b_min_phase[i] { b_stable[i] } else { b_unstable[i] })
            .map(|(re, _, _)| (re, 0.0, false))
            .collect();
        let num = poly_from(&b_roots, b_roots.len()).scale(gain);
        // Coloured noise C/A biproper on the plant (deg C = deg A; the Padé
        // synthesis carries it as C·P over A·P): a C/A that rolls off makes
        // the equalized optimum improper.
        let model_degree = den.degree();
        let noise = coloured.map(|r| {
            let c = poly_from(&r, model_degree);
            let extra = vec![Complex64::new(-1.0, 0.0); model_degree - c.degree()];
            &c * &Poly::from_roots(&extra)
        });
        let m_num = match tau {
            Some(t) => Poly::from_desc(&[k * t, k]),
            None => Poly::from_desc(&[k, 0.0]),
        };
        let scenario = match pade {
            Some(order) => Scenario::Pade { order, delay_bound: delay },
            None => Scenario::Neglect { delay_bound: delay },
        };
        Design {
            name: "prop".into(),
            problem: Problem {
                plant: Plant { num, den, delay, transport_delay: 0.0 },
                noise,
                weights: Weights {
                    s_num: Poly::one(),
                    s_den: Poly::from_desc(&[1.0, 0.0]),
                    m_num,
                    m_den: Poly::one(),
                    m_shorthand: None,
                },
                scenario,
            },
            deploy: DeploySpec {
                discrete: DiscreteSpec::default(),
                runtime: RuntimeSpec::default(),
            },
            sim: SimSpec::default(),
        }
    }
}

/// The property: a typed one-line error, or a result whose certificates
/// hold when re-checked and whose cost is flat at λ off the check grid too.
/// Returns whether a certified result came back.
fn certified_or_typed(design: &Design) -> Result<bool, TestCaseError> {
    match synthesize(&design.problem) {
        Ok(s) => {
            prop_assert!(s.verify().is_ok(), "{:?}", s.verify());
            prop_assert!(s.closed_loop_polynomial().is_hurwitz());
            prop_assert!(s.lambda_lo <= s.lambda && s.lambda <= s.lambda_hi * (1.0 + 1e-12));
            if s.generic {
                for w in [1.3e-3, 0.37, 2.9, 41.0] {
                    let x = s.cost_at(w);
                    prop_assert!(
                        (x - s.lambda).abs() <= 1e-8 * s.lambda,
                        "X({w}) = {x}, λ = {}",
                        s.lambda
                    );
                }
            }
        }
        Err(e) => {
            let msg = e.to_string();
            prop_assert!(!msg.is_empty() && !msg.contains('\n'));
            return Ok(false);
        }
    }
    Ok(true)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(CASES))]

    #[test]
    fn paper_like_random_designs_are_certified_or_refused(design in design_strategy(PAPER_LIKE)) {
        certified_or_typed(&design)?;
    }

    #[test]
    fn wide_random_designs_are_certified_or_refused(design in design_strategy(WIDE)) {
        certified_or_typed(&design)?;
    }

    #[test]
    fn extreme_random_designs_are_certified_or_refused(design in design_strategy(EXTREME)) {
        certified_or_typed(&design)?;
    }
}

/// Designs drawn from a fixed seed, so the count is reproducible.
const SAMPLE: usize = 200;

/// How many of the [`SAMPLE`] designs drawn from `ranges` with the deterministic seed come back
/// certified (each outcome checked by [`certified_or_typed`]).
fn certified_count(ranges: Ranges) -> usize {
    use proptest::strategy::ValueTree;
    use proptest::test_runner::TestRunner;
    let mut runner = TestRunner::deterministic();
    let strategy = design_strategy(ranges);
    let mut certified = 0;
    for _ in 0..SAMPLE {
        let design = strategy.new_tree(&mut runner).unwrap().current();
        if certified_or_typed(&design).unwrap() {
            certified += 1;
        }
    }
    certified
}

/// Least share of certified results on the paper-like sample: all 200
/// certify now (0.02 % failures in the seeded scan of 5000); before the
/// fix three of these 200 failed (#11, #34, #84), below this share.
const MIN_CERTIFIED: f64 = 0.99;

/// Least share of certified results on the wide sample. The seeded scan of
/// 5000 certifies 97.06 % (see [`WIDE`]) and this sample of 200 certifies
/// 194 (97 %); 90 % leaves room for a few more refusals (three binomial
/// standard deviations at 97 % are ±3.6 %), while a synthesis that refuses
/// what it should solve fails it: with a loosened λ stopping rule 56 of 200
/// designs were refused (72 %), and "certified or a typed error" alone
/// passed.
const MIN_CERTIFIED_WIDE: f64 = 0.90;

#[test]
fn paper_like_designs_are_nearly_all_certified() {
    let certified = certified_count(PAPER_LIKE);
    let share = certified as f64 / SAMPLE as f64;
    assert!(
        share >= MIN_CERTIFIED,
        "only {certified} of {SAMPLE} certified"
    );
}

#[test]
fn wide_designs_are_mostly_certified() {
    let certified = certified_count(WIDE);
    let share = certified as f64 / SAMPLE as f64;
    eprintln!("wide: {certified} of {SAMPLE} certified");
    assert!(
        share >= MIN_CERTIFIED_WIDE,
        "only {certified} of {SAMPLE} certified"
    );
}

/// Seeded scan of the outcome classes (not run in CI):
/// `SCAN_N=20000 SCAN_RANGES=wide cargo test --release -p hinf --test synthesis -- --ignored scan --nocapture`
/// (`SCAN_RANGES=paper|wide|extreme`). `SCAN_LIST=1` prints each design's
/// outcome (to compare two builds seed by seed), `SCAN_VERBOSE=1` the
/// spread of each `NotEqualizing`, and `SCAN_DUMP=DIR` writes every
/// failing design as a design file (`failN.toml` for `NotEqualizing`,
/// `errorN.toml` for the other errors) that `hinf synth` reads.
#[test]
#[ignore = "a measurement, run by hand"]
fn scan() {
    use proptest::strategy::ValueTree;
    use proptest::test_runner::TestRunner;
    use std::collections::BTreeMap;
    let n: usize = std::env::var("SCAN_N")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(2000);
    let ranges = match std::env::var("SCAN_RANGES").as_deref() {
        Ok("paper") => PAPER_LIKE,
        Ok("extreme") => EXTREME,
        _ => WIDE,
    };
    let verbose = std::env::var("SCAN_VERBOSE").is_ok();
    let mut runner = TestRunner::deterministic();
    let strategy = design_strategy(ranges);
    let mut counts: BTreeMap<String, usize> = BTreeMap::new();
    for i in 0..n {
        let design = strategy.new_tree(&mut runner).unwrap().current();
        let key = match synthesize(&design.problem) {
            Ok(_) => "ok".to_string(),
            Err(hinf::synthesis::SynthError::NotEqualizing { spread, .. }) => {
                if verbose {
                    println!("#{i}: spread {spread:.2e}");
                }
                if let Ok(dir) = std::env::var("SCAN_DUMP") {
                    std::fs::write(format!("{dir}/fail{i}.toml"), design.to_toml()).unwrap();
                }
                format!("not equalizing, spread 1e{}", spread.log10().floor())
            }
            Err(e) => {
                if let Ok(dir) = std::env::var("SCAN_DUMP") {
                    std::fs::write(format!("{dir}/error{i}.toml"), design.to_toml()).unwrap();
                }
                let msg = e.to_string();
                msg.split(['=', '('])
                    .next()
                    .unwrap_or("")
                    .trim()
                    .to_string()
            }
        };
        if std::env::var("SCAN_LIST").is_ok() {
            println!("#{i} {key}");
        }
        *counts.entry(key).or_default() += 1;
    }
    for (k, v) in &counts {
        println!("{v:6} {:6.2}% {k}", 100.0 * *v as f64 / n as f64);
    }
}
