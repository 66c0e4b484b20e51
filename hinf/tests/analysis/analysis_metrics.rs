//! One step-metrics rule (`hinf::analysis::metrics`) for the continuous
//! simulation, the discrete one and the records of a run across processes.

use hinf::analysis::metrics::{
    DIVERGENCE_FACTOR, LoadStep, SETTLING_BAND, StepMetrics, divergence_limit, step_metrics,
};
use hinf::analysis::simulate::{LoopSpec, SimOptions, SimResult, simulate, simulate_loop};
use hinf::deploy;
use hinf::design::Design;
use hinf::model::poly::Poly;
use hinf::model::rational::Rational;
use hinf::sim::plant::{DiscretePlant, PlantOverrides};
use hinf::sim::stepper::{self, DsimResult, Record, RuntimeLaw};
use hinf::synthesis::synthesize;

fn design(name: &str) -> Design {
    Design::load(format!("{}/../designs/{name}.toml", env!("CARGO_MANIFEST_DIR")).as_ref()).unwrap()
}

/// `d` with a load step of `amplitude` at `time`.
fn with_load(d: &Design, amplitude: f64, time: f64) -> Design {
    let mut d = d.clone();
    d.sim.load_step = amplitude;
    d.sim.load_time = time;
    d
}

/// The continuous loop of a design with its `[sim]` settings.
fn continuous(d: &Design) -> SimResult {
    simulate(&synthesize(&d.problem).unwrap(), &d.sim).unwrap()
}

/// The deployed discrete law against the exact plant, as `hinf simulate --discrete`.
fn discrete(d: &Design) -> DsimResult {
    let g = deploy::generate_design(d).unwrap();
    let mut plant = DiscretePlant::from_design(d, &PlantOverrides::default()).unwrap();
    let mut law = RuntimeLaw::new(&g.set).unwrap();
    stepper::step_response(&mut plant, &mut law, d.sim.reference, d.sim.t_end)
}

/// The t, r, y, u columns of records (what `hinf run` reads from run.csv).
fn columns(rec: &[Record]) -> [Vec<f64>; 4] {
    let col = |f: fn(&Record) -> f64| rec.iter().map(f).collect::<Vec<f64>>();
    [col(|x| x.t), col(|x| x.r), col(|x| x.y), col(|x| x.u)]
}

fn metrics_of_records(rec: &[Record], d: &Design) -> StepMetrics {
    let [t, r, y, u] = columns(rec);
    step_metrics(&t, &r, &y, &u, d.sim.reference, LoadStep::of(&d.sim))
}

/// The band around the reference of a design, in units of y.
fn band(d: &Design) -> f64 {
    SETTLING_BAND * d.sim.reference.abs()
}

/// Both simulations of a design report the metrics the one function computes
/// from their own samples, with and without a load step.
#[test]
fn continuous_and_discrete_runs_report_the_metrics_of_their_samples() {
    for name in ["fig5-k50", "smith-k0.5"] {
        for d in [design(name), with_load(&design(name), 0.5, 40.0)] {
            let load = LoadStep::of(&d.sim);
            let c = continuous(&d);
            assert_eq!(
                c.metrics,
                step_metrics(&c.t, &c.r, &c.y, &c.u, d.sim.reference, load),
                "{name}: continuous"
            );
            let q = discrete(&d);
            assert_eq!(
                q.metrics,
                metrics_of_records(&q.records, &d),
                "{name}: discrete"
            );
            // The same design, the same rule: both stable, both settled.
            assert!(!c.metrics.diverged && !q.metrics.diverged, "{name}");
            assert!(c.metrics.settling_time_2pct.is_some(), "{name}");
            assert!(q.metrics.settling_time_2pct.is_some(), "{name}");
        }
    }
}

/// `hinf simulate --discrete` and `hinf run` see the same samples: the
/// discrete simulation of `t_end` has `round(t_end/ts)` records (the plant
/// process's `steps`), record k at t = k·ts, equal to a plain run of that
/// many steps; so the records of a run give the same metrics.
#[test]
fn the_discrete_simulation_has_the_samples_of_a_run() {
    for name in ["fig5-k50", "smith-k0.5"] {
        let d = design(name);
        let ts = d.deploy.discrete.ts;
        let sim = discrete(&d);
        // What plant-sim and `hinf run` step by default.
        let steps = (d.sim.t_end / ts).round() as usize;
        assert_eq!(sim.records.len(), steps, "{name}");
        for (k, rec) in sim.records.iter().enumerate() {
            assert_eq!(rec.k, k as u64);
            assert_eq!(rec.t, k as f64 * ts, "{name}: record {k}");
        }
        let g = deploy::generate_design(&d).unwrap();
        let mut plant = DiscretePlant::from_design(&d, &PlantOverrides::default()).unwrap();
        let mut law = RuntimeLaw::new(&g.set).unwrap();
        let run = stepper::run(&mut plant, &mut law, |_| d.sim.reference, steps);
        assert_eq!(run, sim.records, "{name}");
        assert_eq!(metrics_of_records(&run, &d), sim.metrics, "{name}");
    }
}

/// A load step after the reference step has settled moves neither the
/// overshoot nor the settling time, in either simulation; judged over the
/// whole run, the same samples settle later or never.
#[test]
fn overshoot_and_settling_are_judged_before_the_load_step() {
    // The load starts after the loop has settled (≈26 s) and pushes y out of
    // the band: 0.5 at the input of a process with DC gain 1.
    const LOAD: f64 = 0.5;
    const LOAD_TIME: f64 = 40.0;
    let base = design("fig5-k50");
    let loaded = with_load(&base, LOAD, LOAD_TIME);
    let (c0, c1) = (continuous(&base), continuous(&loaded));
    let (q0, q1) = (discrete(&base), discrete(&loaded));
    let [qt, qr, qy, qu] = columns(&q1.records);
    for (what, free, load, t, r, y, u) in [
        (
            "continuous",
            c0.metrics,
            c1.metrics,
            &c1.t,
            &c1.r,
            &c1.y,
            &c1.u,
        ),
        ("discrete", q0.metrics, q1.metrics, &qt, &qr, &qy, &qu),
    ] {
        let settled = free.settling_time_2pct.expect("settles without load");
        assert!(settled < LOAD_TIME, "{what}: settles at {settled} s");
        // The load does leave the band and passes above the reference by
        // more than the step's own overshoot.
        let after: Vec<f64> = (0..t.len())
            .filter(|&i| t[i] >= LOAD_TIME)
            .map(|i| y[i] - base.sim.reference)
            .collect();
        assert!(after.iter().any(|e| e.abs() > band(&base)), "{what}");
        let peak_pct = after.iter().fold(0.0, |m: f64, e| m.max(*e)) * 100.0;
        assert!(peak_pct > free.overshoot_pct, "{what}");
        // Before the load step the runs are the same samples, so the same
        // overshoot and settling time.
        assert_eq!(load.overshoot_pct, free.overshoot_pct, "{what}");
        assert_eq!(load.settling_time_2pct, Some(settled), "{what}");
        assert!(!load.diverged, "{what}");
        // Without the setpoint window the load's transient would count.
        let whole = step_metrics(t, r, y, u, base.sim.reference, None);
        assert!(whole.overshoot_pct > free.overshoot_pct, "{what}");
        assert!(
            whole.settling_time_2pct.is_none_or(|s| s > LOAD_TIME),
            "{what}: {:?}",
            whole.settling_time_2pct
        );
    }
}

/// A load step in the last fifth of the run is a disturbance, not a growing
/// oscillation: the growth test is judged in the setpoint window too.
#[test]
fn a_late_load_step_is_not_a_divergence() {
    let d = with_load(&design("fig5-k50"), 0.5, 55.0);
    let c = continuous(&d);
    let q = discrete(&d);
    for (what, m) in [("continuous", c.metrics), ("discrete", q.metrics)] {
        assert!(!m.diverged, "{what}: {m:?}");
        assert!(m.settling_time_2pct.is_some_and(|s| s < 55.0), "{what}");
    }
}

/// A unit step that settles by 5 s, then, after a load step at 30 s, leaves
/// for infinity: y = r − e^(−t) before 30 s and r + e^(t−30) − 1 after, on
/// t = k·0.05, 60 s.
fn runaway() -> [Vec<f64>; 4] {
    const TS: f64 = 0.05;
    let t: Vec<f64> = (0..1200).map(|k| k as f64 * TS).collect();
    let y: Vec<f64> = t
        .iter()
        .map(|&t| {
            if t < 30.0 {
                1.0 - (-t).exp()
            } else {
                (t - 30.0).exp()
            }
        })
        .collect();
    let r = vec![1.0; t.len()];
    let u = y.clone();
    [t, r, y, u]
}

/// A diverged run has no settling time, wherever the divergence is found
/// (here after the load step, outside the setpoint window), and through the
/// discrete path (records) as through the slices.
#[test]
fn a_diverging_run_has_no_settling_time() {
    let [t, r, y, u] = runaway();
    let load = LoadStep::new(0.1, 30.0);
    let limit = divergence_limit(1.0, load);
    assert!(
        y.iter().any(|y| y.abs() > limit),
        "the run leaves the bound"
    );
    // Up to the load step the same samples settle…
    let before = t.partition_point(|&t| t < 30.0);
    let calm = step_metrics(
        &t[..before],
        &r[..before],
        &y[..before],
        &u[..before],
        1.0,
        None,
    );
    assert!(!calm.diverged);
    let settled = calm.settling_time_2pct.expect("settles before the load");
    assert!(settled < 5.0);
    // …but the whole run diverged: no settling time.
    let m = step_metrics(&t, &r, &y, &u, 1.0, load);
    assert!(m.diverged);
    assert_eq!(m.settling_time_2pct, None);
    let records: Vec<Record> = (0..t.len())
        .map(|i| Record {
            k: i as u64,
            t: t[i],
            r: r[i],
            y: y[i],
            u: u[i],
            saturated: false,
            rejected: false,
        })
        .collect();
    assert_eq!(stepper::metrics(&records, 1.0, load), m);

    // A non-finite actuation is a divergence too, even with y in the band.
    let mut u_nan = vec![1.0; before];
    u_nan[before - 1] = f64::NAN;
    let m = step_metrics(&t[..before], &r[..before], &y[..before], &u_nan, 1.0, None);
    assert!(m.diverged);
    assert_eq!(m.settling_time_2pct, None);
}

/// An oscillation growing e^(0.1·t) that stays far below the divergence bound
/// and happens to end on a zero crossing (the last samples inside the band)
/// is diverged, and has no settling time.
#[test]
fn a_growing_oscillation_diverges_without_settling() {
    const DT: f64 = 0.01;
    const PERIOD: f64 = 4.0;
    const T_END: f64 = 60.0;
    // Amplitude 0.5 at the end: outside the band, inside the bound.
    let a0 = 0.5 * (-0.1 * T_END).exp();
    let n = (T_END / DT).round() as usize + 1;
    let t: Vec<f64> = (0..n).map(|k| k as f64 * DT).collect();
    let y: Vec<f64> = t
        .iter()
        .map(|&t| 1.0 + a0 * (0.1 * t).exp() * (std::f64::consts::TAU * t / PERIOD).sin())
        .collect();
    let r = vec![1.0; n];
    let u = r.clone();
    assert!(y.iter().all(|y| y.abs() < DIVERGENCE_FACTOR));
    assert!((y[n - 1] - 1.0).abs() < SETTLING_BAND, "ends in the band");
    let m = step_metrics(&t, &r, &y, &u, 1.0, None);
    assert!(m.diverged, "{m:?}");
    assert_eq!(m.settling_time_2pct, None);
}

/// The continuous simulation stops at the first sample beyond the bound, and
/// that run is diverged with no settling time.
#[test]
fn the_continuous_simulation_stops_at_the_divergence_bound() {
    let tf = |num: &[f64], den: &[f64]| Rational::new(Poly::from_desc(num), Poly::from_desc(den));
    // P control 10 of 1/(s+1) behind 1 s: loop gain 10 at the crossover
    // phase of −180° ⇒ unstable.
    let spec = LoopSpec {
        plant: tf(&[1.0], &[1.0, 1.0]),
        delay: 1.0,
        controller: tf(&[10.0], &[1.0]),
        smith: None,
    };
    let o = SimOptions {
        t_end: 60.0,
        dt: 1e-3,
        reference: 1.0,
        load_step: 0.0,
        load_time: 30.0,
    };
    let run = simulate_loop(&spec, &o).unwrap();
    let limit = divergence_limit(1.0, None);
    let (last, rest) = run.y.split_last().unwrap();
    assert!(last.abs() > limit);
    assert!(rest.iter().all(|y| y.abs() <= limit));
    assert!(*run.t.last().unwrap() < o.t_end, "the run stopped early");
    assert!(run.metrics.diverged);
    assert_eq!(run.metrics.settling_time_2pct, None);
}

/// `settled` says whether the settling time exists: a continuous run of the
/// paper's Smith design cut at 10 s (its step settles in about 19 s) has not
/// settled, the default 60 s run has.
#[test]
fn a_run_cut_before_the_settling_is_not_settled() {
    let d = hinf::design::builtin::design("smith-k0.5")
        .unwrap()
        .unwrap();
    let syn = hinf::synthesis::synthesize(&d.problem).unwrap();
    let full = hinf::analysis::simulate::simulate(&syn, &d.sim)
        .unwrap()
        .metrics;
    assert!(
        full.settled && full.settling_time_2pct.is_some(),
        "{full:?}"
    );
    let mut short = d.sim.clone();
    short.t_end = 10.0;
    let cut = hinf::analysis::simulate::simulate(&syn, &short)
        .unwrap()
        .metrics;
    assert!(!cut.settled && cut.settling_time_2pct.is_none(), "{cut:?}");
}
