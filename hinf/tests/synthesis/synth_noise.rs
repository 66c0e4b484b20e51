//! The noise model C has one meaning everywhere: C/A is the process's
//! disturbance model (C = A without `[noise]`), and the Padé synthesis
//! carries it over its own denominator as C·P over A·P. A C that is not
//! strictly stable (the default C = A of an integrating or unstable plant)
//! is refused naming `[noise]` with a proposal that synthesises; a Smith
//! predictor around a plant with a pole in Re s > 0 is refused naming the
//! scenarios that can.

use hinf::design::Design;
use hinf::model::pade::pade_denominator;
use hinf::model::poly::Poly;
use hinf::synthesis::{SynthError, synthesize};
use num_complex::Complex64;

/// The resonance of the issue with its own C, designed two ways.
fn resonance(scenario: &str, noise: &str) -> Design {
    Design::from_toml_str(&format!(
        r#"
name = "osc"
plant = {{ num = [1.0], den = [1.0, 0.2, 1.0], delay = 1.0 }}
{noise}
weights = {{ s_num = [1.0], s_den = [1.0, 0.0], m_num = [1.0, 0.0], m_den = [1.0] }}
design = {{ {scenario} }}
discrete = {{ ts = 0.02 }}
"#
    ))
    .unwrap()
}

const OWN_C: &str = "noise = { num = [1.0, 1.4, 1.0] }";

/// The synthesis' closed-loop poles are roots of a polynomial of degree ≤ 6,
/// found to about 1e-10; C's roots are among them to this.
const POLE_TOL: f64 = 1e-6;

/// |C(jω)/A(jω)| of two descriptions agree to rounding.
const SAME_TF_REL: f64 = 1e-12;

#[test]
fn pade_carries_c_over_a_as_c_times_p_over_a_times_p() {
    let pade = resonance(r#"scenario = "pade", pade_order = 2"#, OWN_C);
    let s = synthesize(&pade.problem).unwrap();
    let c = Poly::from_desc(&[1.0, 1.4, 1.0]);
    let p = pade_denominator(2, 1.0);
    assert_eq!(s.c, &c * &p);
    assert_eq!(s.g0.den, &pade.problem.plant.den * &p);
    // The same disturbance model C/A as the plant process reads (C over the plant's A).
    let a = &pade.problem.plant.den;
    for w in [1e-3, 0.3, 1.0, 4.0, 100.0] {
        let jw = Complex64::new(0.0, w);
        let synth = s.c.eval_c(jw) / s.g0.den.eval_c(jw);
        let process = c.eval_c(jw) / a.eval_c(jw);
        assert!(
            (synth - process).norm() <= SAME_TF_REL * process.norm(),
            "ω = {w}"
        );
    }
    // neglect reads the same C over A.
    let neglect = resonance(r#"scenario = "neglect""#, OWN_C);
    let s = synthesize(&neglect.problem).unwrap();
    assert_eq!(s.c, c);
    // C's roots are closed-loop poles: −0.7 ± 0.714j replace the plant's −0.1 ± 0.995j.
    let root = Complex64::new(-0.7, (1.0f64 - 0.49).sqrt());
    assert!(
        s.closed_loop_poles
            .iter()
            .any(|p| (p - root).norm() < POLE_TOL),
        "{:?}",
        s.closed_loop_poles
    );
}

fn plant(den: &str, delay: f64, scenario: &str, noise: &str) -> Design {
    Design::from_toml_str(&format!(
        r#"
name = "own"
plant = {{ num = [0.2], den = {den}, delay = {delay} }}
{noise}
weights = {{ s_num = [1.0], s_den = [1.0, 0.0], m_num = [0.7853981633974483, 1.0], m_den = [1.0] }}
design = {{ {scenario} }}
"#
    ))
    .unwrap()
}

/// The proposal printed in the message, parsed back.
fn proposal(msg: &str) -> Vec<f64> {
    let at = msg
        .find("`[noise] num = [")
        .unwrap_or_else(|| panic!("{msg}"))
        + "`[noise] num = [".len();
    let end = at + msg[at..].find(']').unwrap();
    msg[at..end]
        .split(", ")
        .map(|x| x.parse().unwrap())
        .collect()
}

#[test]
fn an_integrating_plant_without_noise_names_noise_and_a_c_that_synthesises() {
    let d = plant("[1.0, 0.0]", 2.0, r#"scenario = "pade""#, "");
    let e = synthesize(&d.problem).unwrap_err();
    let msg = e.to_string();
    assert!(
        matches!(e, SynthError::NoiseNotStable { given: false, .. }),
        "{msg}"
    );
    assert!(e.is_invalid_design());
    assert!(
        msg.contains("without `[noise]`") && msg.contains("add `[noise] num = "),
        "{msg}"
    );
    // The integrator's root moves to −1/T = −0.5 for the delay of 2 s.
    let c = proposal(&msg);
    assert_eq!(c, vec![1.0, 0.5]);
    let fixed = plant(
        "[1.0, 0.0]",
        2.0,
        r#"scenario = "pade""#,
        "noise = { num = [1.0, 0.5] }",
    );
    let s = synthesize(&fixed.problem).unwrap();
    assert!(
        s.closed_loop_poles
            .iter()
            .any(|p| (p + 0.5).norm() < POLE_TOL)
    );
}

#[test]
fn an_unstable_plant_without_noise_gets_its_pole_mirrored() {
    let d = plant("[1.0, -0.1]", 1.0, r#"scenario = "pade""#, "");
    let e = synthesize(&d.problem).unwrap_err();
    let msg = e.to_string();
    assert_eq!(proposal(&msg), vec![1.0, 0.1], "{msg}");
    let fixed = plant(
        "[1.0, -0.1]",
        1.0,
        r#"scenario = "pade""#,
        "noise = { num = [1.0, 0.1] }",
    );
    synthesize(&fixed.problem).unwrap();
}

#[test]
fn a_given_c_that_is_not_stable_is_named_as_the_noise_model() {
    let d = plant(
        "[1.0, 1.0]",
        1.0,
        r#"scenario = "neglect""#,
        "noise = { num = [1.0, -0.3] }",
    );
    let e = synthesize(&d.problem).unwrap_err();
    let msg = e.to_string();
    assert!(
        matches!(e, SynthError::NoiseNotStable { given: true, .. }),
        "{msg}"
    );
    assert!(msg.contains("`[noise] num`"), "{msg}");
    assert_eq!(proposal(&msg), vec![1.0, 0.3]);
}

#[test]
fn smith_around_an_unstable_plant_is_refused_naming_pade_and_neglect() {
    let d = plant(
        "[1.0, -0.1]",
        1.0,
        r#"scenario = "smith", model_delay = 1.0, delay_bound = 0.2"#,
        "noise = { num = [1.0, 0.1] }",
    );
    let e = synthesize(&d.problem).unwrap_err();
    let msg = e.to_string();
    assert!(matches!(e, SynthError::SmithUnstablePlant { .. }), "{msg}");
    assert!(e.is_invalid_design());
    for word in [
        "open right half-plane",
        "\"pade\"",
        "\"neglect\"",
        "diverges",
    ] {
        assert!(msg.contains(word), "{word}: {msg}");
    }
    // An integrating plant is not refused for Smith.
    let int = plant(
        "[1.0, 0.0]",
        2.0,
        r#"scenario = "smith", model_delay = 2.0, delay_bound = 0.5"#,
        "noise = { num = [1.0, 0.5] }",
    );
    synthesize(&int.problem).unwrap();
}
