//! `hinf analyze`'s true cost through the binary: against S and M rebuilt
//! from `hinf synth --json`'s controller, `null` for a loop unstable with
//! the true delay, the text line, and the achieved-cost figure of `hinf figures`.

use num_complex::Complex64;

use crate::run_hinf::{hinf, json};
use hinf::design::{Design, Scenario};

/// The sweep here samples every [`STEP`] rad/s without refinement: a peak of
/// relative curvature c ≲ T² ≈ 10 is missed by at most c·(STEP/2)² ≈ 2.5e-7;
/// allow four times that.
const SWEEP_AGREEMENT: f64 = 1e-6;
/// Shortest round-trip JSON numbers reproduce the f64s; the two computations
/// differ only in evaluation order.
const SAME_VALUE: f64 = 1e-12;
/// The figure's expanded weight k·π/T and the file's decimal may differ in
/// the last bit (1e-16); the synthesis moves λ and the cost by far less than
/// this for it (its λ bisection stops at 1e-12).
const WEIGHT_ROUNDING: f64 = 1e-9;
/// Linear step of the sweep, rad/s.
const STEP: f64 = 3e-4;
/// The sweep's linear part ends here, rad/s (the paper's loop gain is below
/// 1e-3 beyond, and the ripple with it), its log part at [`LOG_END`].
const LINEAR_END: f64 = 30.0;
/// The log part's end, rad/s.
const LOG_END: f64 = 1e6;
/// Log density above [`LINEAR_END`], points per decade.
const LOG_DENSITY: f64 = 1000.0;
/// The sweep's lowest frequency, rad/s: X is even in ω, so its value here is
/// its ω → 0 limit to ~1e-14.
const LOW: f64 = 1e-7;

/// Descending coefficients at s, by Horner.
fn horner_desc(c: &[f64], s: Complex64) -> Complex64 {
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

/// sup over the sweep of sqrt(|Wq·S|² + |Wr·M|²), the controller from
/// `synth --json`, the plant and weights from the design file, the Smith
/// predictor written out; C/A = 1 (the paper's designs have no `[noise]`).
fn independent_sup(file: &str) -> f64 {
    let design = Design::load(std::path::Path::new(&format!(
        "{}/../{file}",
        env!("CARGO_MANIFEST_DIR")
    )))
    .unwrap();
    let p = &design.problem;
    assert!(p.noise.is_none());
    let syn = json(&["synth", file, "--json"]);
    let (kn, kd) = (
        coeffs(&syn["controller"]["num"]),
        coeffs(&syn["controller"]["den"]),
    );
    let desc = |q: &hinf::model::poly::Poly| q.to_desc();
    let (bn, bd) = (desc(&p.plant.num), desc(&p.plant.den));
    let (qn, qd) = (desc(&p.weights.s_num), desc(&p.weights.s_den));
    let (rn, rd) = (desc(&p.weights.m_num), desc(&p.weights.m_den));
    let cost = |w: f64| {
        let s = Complex64::new(0.0, w);
        let g0 = horner_desc(&bn, s) / horner_desc(&bd, s);
        let c0 = horner_desc(&kn, s) / horner_desc(&kd, s);
        let k = match p.scenario {
            Scenario::Smith { model_delay, .. } => {
                c0 / (1.0 + c0 * g0 * (1.0 - (-s * model_delay).exp()))
            }
            _ => c0,
        };
        let sens = 1.0 / (1.0 + g0 * (-s * p.plant.delay).exp() * k);
        let wq = horner_desc(&qn, s) / horner_desc(&qd, s);
        let wr = horner_desc(&rn, s) / horner_desc(&rd, s);
        ((wq * sens).norm_sqr() + (wr * k * sens).norm_sqr()).sqrt()
    };
    let decades = (LOG_END / LINEAR_END).log10();
    let n = (decades * LOG_DENSITY) as usize;
    std::iter::once(LOW)
        .chain(
            (1..)
                .map(|i| i as f64 * STEP)
                .take_while(|w| *w <= LINEAR_END),
        )
        .chain((0..=n).map(|i| LINEAR_END * 10f64.powf(decades * i as f64 / n as f64)))
        .map(cost)
        .fold(f64::NEG_INFINITY, f64::max)
}

/// `analyze --json`'s true_cost is the supremum of the functional rebuilt
/// from `synth --json`'s controller on the real plant (no sample above it,
/// and it within the sweep's resolution of the sweep's largest), for each
/// scenario.
#[test]
fn analyze_true_cost_agrees_with_the_synth_controller_on_the_real_plant() {
    for file in [
        "designs/fig5-k50.toml",
        "designs/fig6-k10.toml",
        "designs/smith-k0.5.toml",
    ] {
        let v = json(&["analyze", file, "--json"]);
        let tc = &v["true_cost"];
        let value = tc["value"].as_f64().unwrap();
        assert!(tc.get("omega").is_some(), "{file}: true_cost.omega");
        let sup = independent_sup(file);
        assert!(
            sup <= value * (1.0 + SAME_VALUE),
            "{file}: {sup} above {value}"
        );
        assert!(
            value <= sup * (1.0 + SWEEP_AGREEMENT),
            "{file}: {value} vs {sup}"
        );
    }
}

/// A loop unstable with the true delay (Fig 7's weight with T2 = 4.5 s) has
/// `"true_cost": null`, and the text says so; a stable one prints the value
/// the JSON gives.
#[test]
fn true_cost_is_null_for_an_unstable_real_loop_and_printed_beside_lambda() {
    let dir = std::env::temp_dir().join(format!("hinf-true-cost-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../designs/smith-k0.5.toml"
    ))
    .unwrap();
    let file = dir.join("smith-t2-4.5.toml");
    std::fs::write(
        &file,
        text.replace("model_delay = 3.5", "model_delay = 4.5"),
    )
    .unwrap();
    let f = file.to_str().unwrap();
    let v = json(&["analyze", f, "--json"]);
    assert_eq!(v["stable_with_true_delay"], false);
    assert!(v["true_cost"].is_null(), "{}", v["true_cost"]);
    let out = String::from_utf8(hinf(&["analyze", f]).stdout).unwrap();
    assert!(
        out.lines()
            .any(|l| l.starts_with("true cost") && l.contains("n/a (unstable)")),
        "{out}"
    );

    let v = json(&["analyze", "designs/fig5-k50.toml", "--json"]);
    let value = v["true_cost"]["value"].as_f64().unwrap();
    let out = String::from_utf8(hinf(&["analyze", "designs/fig5-k50.toml"]).stdout).unwrap();
    let lines: Vec<&str> = out.lines().collect();
    let at = lines.iter().position(|l| l.starts_with("lambda")).unwrap();
    assert!(
        lines[at + 1].starts_with("true cost") && lines[at + 1].contains(&format!("{value:.4}")),
        "{out}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// `hinf figures` draws the achieved cost against k: a well-formed SVG with
/// lines, and a CSV whose Padé-form panel at k = 10 is fig6-k10's true cost.
#[test]
fn figures_draw_the_true_cost_against_k() {
    let dir = std::env::temp_dir().join(format!("hinf-true-cost-fig-{}", std::process::id()));
    let out = hinf(&["figures", "--out", dir.to_str().unwrap()]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let svg = std::fs::read_to_string(dir.join("true-cost-vs-k.svg")).unwrap();
    let doc = roxmltree::Document::parse(&svg).unwrap();
    let lines = doc
        .descendants()
        .filter(|n| n.has_tag_name("polyline") || n.has_tag_name("path"))
        .filter(|n| {
            let pts = n.attribute("points").or(n.attribute("d")).unwrap_or("");
            pts.split_whitespace().count() >= 10
        })
        .count();
    // Three scenarios in each of the two panels.
    assert!(lines >= 6, "{lines} lines drawn");
    let csv = std::fs::read_to_string(dir.join("true-cost-vs-k.csv")).unwrap();
    let fig6 = json(&["analyze", "designs/fig6-k10.toml", "--json"]);
    let expected = fig6["true_cost"]["value"].as_f64().unwrap();
    let row = csv
        .lines()
        .find(|l| l.starts_with("\"Padé 1, k·(1 + (π/3)·s)\",10,"))
        .unwrap_or_else(|| panic!("no Padé row at k = 10:\n{csv}"));
    let got: f64 = row.rsplit(',').next().unwrap().parse().unwrap();
    assert!(
        (got / expected - 1.0).abs() <= WEIGHT_ROUNDING,
        "{got} vs {expected}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// The exact dead-time optimum of the paper's weights (docs/exact-dead-time.md;
/// the Padé-N limit of the polynomial synthesis, N = 4…8, and an independent
/// slycot computation agree on these digits: /work/shared notes and issue #16).
const FIG5_K50_GAMMA_EXACT: f64 = 9.54268528;
/// The same for fig6-k10's weights.
const FIG6_K10_GAMMA_EXACT: f64 = 11.3114825;
/// The check values above are given to 9 significant digits.
const CHECK_DIGITS: f64 = 1e-8;

/// `analyze --json` gives γ_exact beside the true cost, and their ratio:
/// every design costs at least γ_exact on the real plant (it is the infimum
/// over all stabilising controllers), and the ratio is the two keys' ratio.
#[test]
fn analyze_gives_gamma_exact_and_the_suboptimality() {
    for (file, check) in [
        ("designs/fig5-k50.toml", Some(FIG5_K50_GAMMA_EXACT)),
        ("designs/fig6-k10.toml", Some(FIG6_K10_GAMMA_EXACT)),
        ("designs/smith-robust.toml", None),
    ] {
        let a = json(&["analyze", file, "--json"]);
        let gamma = a["gamma_exact"].as_f64().expect("gamma_exact is a number");
        if let Some(c) = check {
            assert!(
                (gamma - c).abs() <= CHECK_DIGITS * c,
                "{file}: γ_exact {gamma}, check {c}"
            );
        }
        let cost = a["true_cost"]["value"].as_f64().unwrap();
        assert!(
            cost >= gamma,
            "{file}: true cost {cost} below γ_exact {gamma}"
        );
        let r = a["suboptimality"].as_f64().unwrap();
        assert!((r - cost / gamma).abs() <= SAME_VALUE * r, "{file}: {r}");
        assert!(a["gamma_exact_unavailable"].is_null());
    }
    // Text: the three lines, in order, right after λ.
    let out = hinf(&["analyze", "designs/fig5-k50.toml"]);
    let text = String::from_utf8_lossy(&out.stdout);
    let lines: Vec<&str> = text.lines().collect();
    let at = |key: &str| lines.iter().position(|l| l.starts_with(key)).unwrap();
    assert_eq!(
        [at("true cost"), at("exact optimum"), at("suboptimality")],
        [at("lambda") + 1, at("lambda") + 2, at("lambda") + 3]
    );
}

/// Where the exact theory does not apply (here an integrating plant: its
/// delayed Youla parametrisation is not implemented), `gamma_exact` is `null`
/// and `gamma_exact_unavailable` names the assumption; the analysis goes on.
#[test]
fn gamma_exact_is_null_with_the_reason_where_the_theory_does_not_apply() {
    let dir = std::env::temp_dir().join(format!("hinf-gamma-null-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("integrating.toml");
    std::fs::write(
        &file,
        r#"
name = "integrating"
plant = { num = [0.2], den = [1.0, 0.0], delay = 2.0 }
weights = { s_num = [1.0], s_den = [1.0, 0.0], m_num = [1.0, 0.0], m_den = [1.0] }
noise = { num = [1.0, 0.5] }
design = { scenario = "pade", pade_order = 1, delay_bound = 2.0 }
"#,
    )
    .unwrap();
    let a = json(&["analyze", file.to_str().unwrap(), "--json"]);
    assert!(a["gamma_exact"].is_null() && a["suboptimality"].is_null());
    let why = a["gamma_exact_unavailable"].as_str().unwrap();
    assert!(why.contains("stable"), "{why}");
    std::fs::remove_dir_all(&dir).unwrap();
}
