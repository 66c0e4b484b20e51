//! Every violated condition gets its own typed error.

use hinf::design::{Design, DesignError};
use hinf::synthesis::{SynthError, synthesize};

/// Design (i) as a template; `edit` swaps whole lines.
const BASE: &str = r#"name = "t"
[plant]
num = [2.0]
den = [1.0, 3.0, 2.0]
delay = 3.0
[weights]
s_num = [1.0]
s_den = [1.0, 0.0]
m_num = [50.0, 0.0]
m_den = [1.0]
[design]
scenario = "neglect"
"#;

fn edit(pairs: &[(&str, &str)]) -> String {
    let mut s = BASE.to_string();
    for (from, to) in pairs {
        assert!(s.contains(from), "template has no `{from}`");
        s = s.replacen(from, to, 1);
    }
    s
}

fn design_err(text: &str) -> DesignError {
    Design::from_toml_str(text).expect_err("the design must be rejected")
}

fn synth_err(text: &str) -> SynthError {
    let d = Design::from_toml_str(text).unwrap_or_else(|e| panic!("parse: {e}"));
    let e = synthesize(&d.problem).expect_err("synthesis must be refused");
    assert!(!e.to_string().contains('\n'), "one line: {e}");
    e
}

#[test]
fn the_template_itself_synthesises() {
    synthesize(&Design::from_toml_str(BASE).unwrap().problem).unwrap();
}

#[test]
fn unreadable_file() {
    let e = Design::load(std::path::Path::new("/nonexistent/design.toml")).unwrap_err();
    assert!(matches!(e, DesignError::Read { .. }), "{e}");
}

#[test]
fn toml_syntax() {
    assert!(matches!(
        design_err("name = \"t\"\n[plant\nnum = [2.0]"),
        DesignError::Syntax { .. }
    ));
}

#[test]
fn unknown_key() {
    let e = design_err(&edit(&[("delay = 3.0", "delay = 3.0\ngain = 1.0")]));
    assert!(
        matches!(&e, DesignError::Schema { message, .. } if message.contains("gain")),
        "{e}"
    );
}

#[test]
fn missing_key() {
    let e = design_err(&edit(&[("delay = 3.0\n", "")]));
    assert!(
        matches!(&e, DesignError::Schema { message, .. } if message.contains("delay")),
        "{e}"
    );
}

#[test]
fn empty_polynomial() {
    let e = design_err(&edit(&[("num = [2.0]", "num = []")]));
    assert!(
        matches!(e, DesignError::EmptyPolynomial { field: "plant.num" }),
        "{e}"
    );
}

#[test]
fn zero_leading_coefficient() {
    let e = design_err(&edit(&[("den = [1.0, 3.0, 2.0]", "den = [0.0, 3.0, 2.0]")]));
    assert!(
        matches!(e, DesignError::ZeroLeading { field: "plant.den" }),
        "{e}"
    );
}

#[test]
fn non_finite_coefficient() {
    let e = design_err(&edit(&[("m_num = [50.0, 0.0]", "m_num = [nan, 0.0]")]));
    assert!(
        matches!(
            e,
            DesignError::NonFinite {
                field: "weights.m_num"
            }
        ),
        "{e}"
    );
    let e = design_err(&edit(&[("s_den = [1.0, 0.0]", "s_den = [inf, 0.0]")]));
    assert!(
        matches!(
            e,
            DesignError::NonFinite {
                field: "weights.s_den"
            }
        ),
        "{e}"
    );
}

#[test]
fn negative_or_non_finite_delay() {
    let e = design_err(&edit(&[("delay = 3.0", "delay = -1.0")]));
    assert!(
        matches!(
            e,
            DesignError::Delay {
                field: "plant.delay",
                ..
            }
        ),
        "{e}"
    );
    let e = design_err(&edit(&[("delay = 3.0", "delay = inf")]));
    assert!(
        matches!(
            e,
            DesignError::Delay {
                field: "plant.delay",
                ..
            }
        ),
        "{e}"
    );
}

#[test]
fn pade_order_out_of_range() {
    for order in ["0", "13", "-1"] {
        let text = edit(&[(
            "scenario = \"neglect\"",
            &format!("scenario = \"pade\"\npade_order = {order}"),
        )]);
        assert!(
            matches!(design_err(&text), DesignError::PadeOrder { .. }),
            "order {order}"
        );
    }
    // Built in code, past the parser: synthesize re-validates.
    let mut d = Design::from_toml_str(BASE).unwrap();
    d.problem.scenario = hinf::design::Scenario::Pade {
        order: 40,
        delay_bound: 3.0,
    };
    assert!(matches!(
        synthesize(&d.problem),
        Err(SynthError::Design(DesignError::PadeOrder { .. }))
    ));
}

#[test]
fn key_of_another_scenario() {
    let e = design_err(&edit(&[(
        "scenario = \"neglect\"",
        "scenario = \"neglect\"\npade_order = 2",
    )]));
    assert!(
        matches!(
            e,
            DesignError::MisplacedKey {
                key: "pade_order",
                ..
            }
        ),
        "{e}"
    );
}

#[test]
fn improper_plant_and_improper_a2_inverse() {
    let e = synth_err(&edit(&[("num = [2.0]", "num = [1.0, 0.0, 0.0, 1.0]")]));
    assert!(
        matches!(
            e,
            SynthError::NotProper {
                what: "G0 = B/A",
                ..
            }
        ),
        "{e}"
    );
    let e = synth_err(&edit(&[
        ("m_num = [50.0, 0.0]", "m_num = [50.0]"),
        ("m_den = [1.0]", "m_den = [1.0, 4.0, 6.0, 4.0, 1.0]"),
    ]));
    assert!(
        matches!(
            e,
            SynthError::NotProper {
                what: "A2⁻¹·B2",
                ..
            }
        ),
        "{e}"
    );
    // C/A over the plant's A (deg 2) with deg C = 5.
    let e = synth_err(&edit(&[(
        "[weights]",
        "[noise]\nnum = [1.0, 5.0, 10.0, 10.0, 5.0, 1.0]\n[weights]",
    )]));
    assert!(
        matches!(
            e,
            SynthError::NotProper {
                what: hinf::synthesis::plant_checks::NOISE_OVER_A,
                num_degree: 5,
                den_degree: 2,
            }
        ),
        "{e}"
    );
    assert!(e.is_invalid_design());
}

#[test]
fn hidden_mode() {
    let e = synth_err(&edit(&[("num = [2.0]", "num = [1.0, 1.0]")]));
    assert!(
        matches!(e, SynthError::HiddenMode { root } if (root.re + 1.0).abs() < 1e-9),
        "{e}"
    );
}

#[test]
fn noise_not_strictly_stable() {
    let e = synth_err(&edit(&[(
        "[weights]",
        "[noise]\nnum = [1.0, 0.0, 1.0]\n[weights]",
    )]));
    assert!(matches!(e, SynthError::NoiseNotStable { .. }), "{e}");
}

#[test]
fn weight_denominators_in_the_right_half_plane() {
    let e = synth_err(&edit(&[("s_den = [1.0, 0.0]", "s_den = [1.0, -1.0]")]));
    assert!(
        matches!(e, SynthError::UnstableWeight { which: "Aq", .. }),
        "{e}"
    );
    let e = synth_err(&edit(&[("m_den = [1.0]", "m_den = [1.0, -0.5]")]));
    assert!(
        matches!(e, SynthError::UnstableWeight { which: "Ar", .. }),
        "{e}"
    );
}

#[test]
fn dc_with_a_root_on_the_axis() {
    // Wq = s/s: A2 and B2 both vanish at s = 0.
    let e = synth_err(&edit(&[("s_num = [1.0]", "s_num = [1.0, 0.0]")]));
    assert!(matches!(e, SynthError::DcOnAxis { .. }), "{e}");
    // A jω pair shared by A2 (through Br) and B2 (through Bq).
    let e = synth_err(&edit(&[
        ("s_num = [1.0]", "s_num = [1.0, 0.0, 4.0]"),
        ("s_den = [1.0, 0.0]", "s_den = [1.0, 1.0, 0.0]"),
        ("m_num = [50.0, 0.0]", "m_num = [1.0, 0.0, 4.0]"),
        ("m_den = [1.0]", "m_den = [1.0, 2.0, 1.0]"),
    ]));
    assert!(matches!(e, SynthError::DcOnAxis { .. }), "{e}");
}

#[test]
fn a_aq_and_dc_adjoint_not_coprime() {
    // A has the root 1 and B the root −1: E(±1) = 0, so Dc* vanishes at 1.
    let e = synth_err(&edit(&[
        ("num = [2.0]", "num = [1.0, 1.0]"),
        ("den = [1.0, 3.0, 2.0]", "den = [1.0, 1.0, -2.0]"),
        ("[weights]", "[noise]\nnum = [1.0, 3.0, 2.0]\n[weights]"),
    ]));
    assert!(
        matches!(e, SynthError::NotCoprime { root } if (root.re - 1.0).abs() < 1e-6),
        "{e}"
    );
}

#[test]
fn tampered_results_fail_their_certificates() {
    let good = synthesize(&Design::from_toml_str(BASE).unwrap().problem).unwrap();
    good.verify().unwrap();

    let mut s = good.clone();
    s.controller.num = s.controller.num.scale(-1.0);
    assert!(matches!(
        s.verify(),
        Err(SynthError::ClosedLoopUnstable { .. })
    ));

    let mut s = good.clone();
    s.controller.num = s.controller.num.scale(1.01);
    assert!(matches!(s.verify(), Err(SynthError::NotEqualizing { .. })));

    let mut s = good.clone();
    let d = s.controller.den.coeffs().to_vec();
    s.controller.den = hinf::model::poly::Poly::new(vec![1e-3, d[1], d[2], d[3]]);
    assert!(matches!(
        s.verify(),
        Err(SynthError::NoAqInController { .. })
    ));

    let mut s = good.clone();
    s.lambda_lo = s.lambda * 1.001;
    assert!(matches!(s.verify(), Err(SynthError::OutOfBounds { .. })));
}
