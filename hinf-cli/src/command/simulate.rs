//! `hinf simulate FILE [--csv OUT] [--json] [--discrete]`.

use std::path::PathBuf;

use clap::Args;
use serde_json::json;

use crate::{CmdResult, Failure};
use hinf::analysis::exact_step::{ExactStepError, exact_step};
use hinf::analysis::metrics::StepMetrics;
use hinf::analysis::simulate::{SimError, SimOptions, SimResult, simulate};
use hinf::design::Design;
use hinf::sim::stepper::{DeployedRunError, deployed_step_response};
use hinf::synthesis::designed::{Designed, design as design_of};

/// Arguments of `hinf simulate`.
#[derive(Debug, Args)]
pub struct SimulateArgs {
    /// The design file (TOML).
    pub file: PathBuf,
    /// Write the run (t, r, y, u) as CSV to this file.
    #[arg(long)]
    pub csv: Option<PathBuf>,
    /// Print exactly one JSON object on stdout.
    #[arg(long)]
    pub json: bool,
    /// Simulate the deployed discrete law instead of the continuous controller.
    #[arg(long)]
    pub discrete: bool,
}

/// True for settings of the design that cannot be simulated (invalid input,
/// exit 2); false for a block that cannot be realised (internal, exit 1).
pub(crate) fn sim_is_invalid(e: &SimError) -> bool {
    match e {
        SimError::Step { .. }
        | SimError::Delay { .. }
        | SimError::NotFinite(_)
        | SimError::TooManySamples { .. } => true,
        SimError::Realisation { .. } => false,
    }
}

/// The note for step metrics that have not settled
/// ([`StepMetrics::settled`]): the setpoint window ended at `window_end` s —
/// the end of the run (`end` says how to lengthen it) or the load step —
/// before y stayed within 2 % of the reference. `None` when it settled.
pub(crate) fn not_settled(
    m: &StepMetrics,
    window_end: f64,
    by_load: bool,
    end: &str,
) -> Option<String> {
    if m.settled {
        return None;
    }
    let (when, fix) = if by_load {
        ("the load step", "move [sim] load_time later")
    } else {
        ("the end of the run", end)
    };
    Some(format!(
        "not settled: y had not come to stay within 2 % of the reference by {when} (t = {window_end} s), so the step metrics (diverged included) describe a truncated response unless the loop is unstable; {fix}"
    ))
}

/// Where the setpoint window of a design's run of `t_end` s ends, and
/// whether the load step ends it.
pub(crate) fn window_end(sim: &hinf::design::SimSpec, t_end: f64) -> (f64, bool) {
    if sim.load_step != 0.0 && sim.load_time < t_end {
        (sim.load_time, true)
    } else {
        (t_end, false)
    }
}

fn sim_failure(e: SimError) -> Failure {
    if sim_is_invalid(&e) {
        Failure::Invalid(e.to_string())
    } else {
        Failure::Other(anyhow::anyhow!("{e}"))
    }
}

fn exact_step_failure(e: ExactStepError) -> Failure {
    match e {
        ExactStepError::Sim(e) => sim_failure(e),
        e if e.is_invalid_input() => Failure::Invalid(e.to_string()),
        e => Failure::Other(anyhow::anyhow!("{e}")),
    }
}

/// The deployed discrete law: the coefficient set codegen emits, stepped by
/// controller-core's runtime against the exact ZOH plant with the true delay
/// (the same stepper as the loop across processes). A design whose law
/// codegen rejects is invalid input here too (exit 2), as is a plant that
/// cannot be sampled at the design's ts or a run longer than
/// `MAX_SIM_SAMPLES` samples.
fn discrete_run(d: &Design, set: &controller_core::CoefficientSet) -> Result<SimResult, Failure> {
    let res = deployed_step_response(d, set).map_err(|e| match e {
        DeployedRunError::Plant(_) | DeployedRunError::TooLong(_) => {
            Failure::Invalid(format!("design `{}`: {e}", d.name))
        }
        DeployedRunError::Runtime(_) => Failure::Other(anyhow::anyhow!("{e}")),
    })?;
    let col =
        |f: fn(&hinf::sim::stepper::Record) -> f64| res.records.iter().map(f).collect::<Vec<f64>>();
    Ok(SimResult {
        t: col(|r| r.t),
        r: col(|r| r.r),
        y: col(|r| r.y),
        u: col(|r| r.u),
        metrics: res.metrics,
    })
}

/// Run `hinf simulate`.
pub fn run(args: SimulateArgs) -> CmdResult {
    let design = Design::load(&args.file)?;
    let run: SimResult = if args.discrete {
        // Either kind: the deployed set, stepped by controller-core's runtime.
        let d = hinf::deploy::deploy_design(&design).map_err(crate::codegen::failure)?;
        discrete_run(&design, d.set())?
    } else {
        // Either kind: the exact design's loop with its finite-memory block
        // by `hinf::analysis::exact_step`.
        match design_of(&design.problem).map_err(crate::synth::designed_failure)? {
            Designed::Polynomial(syn) => simulate(&syn, &design.sim).map_err(sim_failure)?,
            Designed::Exact(e) => exact_step(&e, &design.sim).map_err(exact_step_failure)?,
        }
    };
    let kind = if args.discrete {
        "discrete (controller-core runtime, quantised coefficients)"
    } else {
        "continuous"
    };
    if let Some(path) = &args.csv {
        std::fs::write(path, run.to_csv())
            .map_err(|e| Failure::Other(anyhow::anyhow!("writing {}: {e}", path.display())))?;
    }
    let mut o = SimOptions::from(&design.sim);
    if args.discrete {
        o.dt = design.deploy.discrete.ts;
    }
    let m = &run.metrics;
    let (end, by_load) = window_end(&design.sim, o.t_end);
    let note = not_settled(m, end, by_load, "raise [sim] t_end");
    if args.json {
        let v = json!({
            "name": design.name,
            "scenario": design.problem.scenario_name(),
            "controller": if args.discrete { "discrete" } else { "continuous" },
            "t_end": o.t_end,
            "dt": o.dt,
            "reference": o.reference,
            "load_step": o.load_step,
            "load_time": o.load_time,
            "step": m,
            "problems": note.iter().collect::<Vec<_>>(),
        });
        println!("{v}");
    } else {
        println!(
            "design             {} (scenario {}, {kind} controller)",
            design.name,
            design.problem.scenario_name()
        );
        println!(
            "run                {} s at dt = {} s, reference {}, load {} at {} s",
            o.t_end, o.dt, o.reference, o.load_step, o.load_time
        );
        println!("overshoot          {:.3} %", m.overshoot_pct);
        println!(
            "settling (2 %)     {}",
            m.settling_time_2pct
                .map_or("never".into(), |t| format!("{t:.3} s"))
        );
        println!("IAE                {:.6}", m.iae);
        println!("steady-state error {:.3e}", m.steady_state_error);
        println!("peak |u|           {:.6}", m.peak_control);
        println!("diverged           {}", m.diverged);
        println!("settled            {}", m.settled);
        if let Some(n) = &note {
            println!("NOTE               {n}");
        }
    }
    Ok(())
}
