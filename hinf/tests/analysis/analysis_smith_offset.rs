//! The classic Smith predictor's load offset on an integrating plant: the
//! final-value formula −k'·T2·d against a long continuous simulation of the
//! loop, for a model delay equal to and different from the true delay; no
//! offset reported for a stable plant or another scenario.

use hinf::analysis::simulate::simulate;
use hinf::analysis::smith_offset::smith_load_offset;
use hinf::design::Design;
use hinf::synthesis::synthesize;

/// The loop settles (slowest closed-loop pole −0.2 rad/s: e^(−0.2·150) ≈
/// 1e-13 of the load transient left) well before t_end; the simulation's
/// fixed step (1 ms, RK4 with the delay interpolated) is accurate to far
/// better than this share of the offset.
const OFFSET_REL_TOL: f64 = 1e-4;

fn int_smith(model_delay: f64) -> Design {
    Design::from_toml_str(&format!(
        r#"
name = "int-smith"
plant = {{ num = [0.2], den = [1.0, 0.0], delay = 2.0 }}
noise = {{ num = [1.0, 0.2] }}
weights = {{ s_num = [1.0], s_den = [1.0, 0.0], m_num = [1.0, 0.0], m_den = [1.0] }}
design = {{ scenario = "smith", model_delay = {model_delay:?}, delay_bound = 0.5 }}
sim = {{ t_end = 250.0, load_step = 0.1, load_time = 50.0 }}
"#
    ))
    .unwrap()
}

#[test]
fn the_final_value_offset_matches_the_simulated_steady_state() {
    for t2 in [2.0, 2.3] {
        let d = int_smith(t2);
        let syn = synthesize(&d.problem).unwrap();
        let o = smith_load_offset(&syn, &d.sim).unwrap();
        assert_eq!(o.integrating_gain, 0.2);
        assert_eq!(o.error_per_unit_load, -0.2 * t2);
        let sim = simulate(&syn, &d.sim).unwrap();
        let last = sim.r.last().unwrap() - sim.y.last().unwrap();
        assert!(
            (last - o.steady_state_error).abs() <= OFFSET_REL_TOL * o.steady_state_error.abs(),
            "T2 = {t2}: simulated {last} vs −k'·T2·d = {}",
            o.steady_state_error
        );
    }
}

#[test]
fn no_offset_is_reported_for_a_stable_plant_or_outside_smith() {
    let stable =
        Design::load(format!("{}/../designs/smith-k0.5.toml", env!("CARGO_MANIFEST_DIR")).as_ref())
            .unwrap();
    let syn = synthesize(&stable.problem).unwrap();
    assert_eq!(smith_load_offset(&syn, &stable.sim), None);
    let text = int_smith(2.0)
        .to_toml()
        .replace("scenario = \"smith\"", "scenario = \"pade\"");
    let pade = Design::from_toml_str(&text.replace("model_delay = 2.0\n", "")).unwrap();
    let syn = synthesize(&pade.problem).unwrap();
    assert_eq!(smith_load_offset(&syn, &pade.sim), None);
}
