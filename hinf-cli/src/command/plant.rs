//! `hinf plant FILE [--json] [--steps N] [--true-delay T1]`: the discrete
//! plant a foreign simulator needs to reproduce `plant-sim` exactly.
//!
//! Everything comes from the one plant model both `plant-sim` and the
//! in-process loop step ([`hinf::sim::plant::DiscretePlant`]): its ZOH-exact
//! matrices, delay line, initial state, the `[sim]` reference, load and the
//! noise table, and the order of the floating-point operations of a period,
//! so that a simulator that follows it gets the same `y` bits.

use std::path::PathBuf;

use clap::Args;
use serde_json::json;

use crate::{CmdResult, Failure};
use hinf::design::Design;
use hinf::sim::plant::{DiscretePlant, PlantOverrides};

/// Arguments of `hinf plant`.
#[derive(Debug, Args)]
pub struct PlantArgs {
    /// The design file (TOML).
    pub file: PathBuf,
    /// Print exactly one JSON object on stdout (for scripts and foreign plants).
    #[arg(long)]
    pub json: bool,
    /// Samples of the run the export is for (the noise table has steps + 1
    /// entries; default: the design's sim.t_end / ts, as `hinf run`).
    #[arg(long)]
    pub steps: Option<u64>,
    /// The plant's true delay T1, s (default: the design's plant.delay).
    #[arg(long)]
    pub true_delay: Option<f64>,
}

/// The safe actuation `plant-sim` applies by default (`--safe hold`), as the export names it.
const SAFE_ACTUATION: &str = "hold";

/// The order of operations of one period, as `plant-sim` (`plant_side::run`)
/// and `DiscretePlant` do them; every sum is left to right, no fused multiply-add.
const ORDER_OF_OPERATIONS: [&str; 9] = [
    "start: k = 0, x = initial_state, w_line = initial_inputs (oldest first, whole + 1 entries), u_applied = 0.0, y = noise[0]",
    "per sample k = 0 .. steps-1: t = float(k) * ts; r = reference",
    "publish the measurement (seq k, t, ts, y, r, u_applied) and wait for the actuation answering seq k",
    "u = the answer's u if it is finite, else u_applied (safe actuation 'hold'); the record of sample k is (k, t, r, y, u)",
    "d = load.step if float(k) * ts >= load.time else 0.0; w = u + d (always added, also when d = 0.0)",
    "append w to w_line; w_prev = w_line[0]; w_now = w_line[1]; drop w_line[0]",
    "x[i] = ((sum_j phi[i][j] * x[j]) + gamma_prev[i] * w_prev) + gamma_now[i] * w_now, with the sum starting at phi[i][0] * x[0] and adding phi[i][j] * x[j] for j = 1, 2, ... in order, from the old x",
    "k = k + 1; y = dot(c, x) + noise[k], dot = 0.0 + c[0]*x[0] + c[1]*x[1] + ... left to right (order < 8; from 8 on nalgebra's 8 partial sums: acc_m over i = m mod 8 in blocks of 8, res = ((((0 + (acc0 + acc4)) + (acc1 + acc5)) + (acc2 + acc6)) + (acc3 + acc7)), then the tail left to right)",
    "u_applied = u; after the last sample publish the FINAL measurement (seq = steps)",
];

/// What `hinf plant` exports: the plant of a design as `plant-sim` steps it.
pub struct Export {
    design: Design,
    plant: DiscretePlant,
    steps: u64,
    true_delay: f64,
    identity: u64,
    noise: Vec<f64>,
    load_from_k: Option<u64>,
}

impl Export {
    /// The export of `design`'s plant for a run of `steps` samples (default:
    /// the design's `t_end/ts`) with the true delay `true_delay` (default:
    /// the design's).
    pub fn new(
        design: &Design,
        steps: Option<u64>,
        true_delay: Option<f64>,
    ) -> Result<Export, Failure> {
        if let Some(t1) = true_delay
            && !(t1.is_finite() && t1 >= 0.0)
        {
            return Err(Failure::Invalid(format!(
                "--true-delay must be a finite delay ≥ 0 s, not {t1}"
            )));
        }
        let overrides = PlantOverrides {
            delay: true_delay,
            ..PlantOverrides::default()
        };
        let plant = DiscretePlant::from_design(design, &overrides)
            .map_err(|e| Failure::Invalid(format!("design `{}`: plant: {e}", design.name)))?;
        let ts = plant.ts();
        let steps = match steps {
            Some(n) => n,
            None => hinf::analysis::simulate::run_samples(design.sim.t_end, ts, 0)
                .map_err(|e| Failure::Invalid(format!("design `{}`: {e}", design.name)))?
                as u64,
        };
        // The noise table has one entry a sample: bounded as a simulation's run.
        let max = hinf::analysis::simulate::MAX_SIM_SAMPLES as u64;
        if steps >= max {
            return Err(Failure::Invalid(format!(
                "--steps {steps} is more than the {max} samples an export holds (MAX_SIM_SAMPLES): run fewer steps"
            )));
        }
        let identity = design.problem.plant.identity(ts).map_err(|e| {
            Failure::Invalid(format!("design `{}`: plant identity: {e}", design.name))
        })?;
        let noise = plant.noise_ahead(steps as usize + 1);
        let load_from_k = load_start(&plant, steps);
        Ok(Export {
            design: design.clone(),
            true_delay: true_delay.unwrap_or(design.problem.plant.delay),
            plant,
            steps,
            identity,
            noise,
            load_from_k,
        })
    }

    /// The export as one JSON object (`hinf plant --json`).
    pub fn to_json(&self) -> serde_json::Value {
        let (d, p) = (&self.design, &self.plant);
        let model = p.model();
        let (inputs, state) = p.pending();
        let delay = p.delay();
        json!({
            "name": d.name,
            "plant_identity": format!("{:016x}", self.identity),
            "plant": {
                "num": d.problem.plant.num.to_desc(),
                "den": d.problem.plant.den.to_desc(),
                "delay": d.problem.plant.delay,
            },
            "ts": p.ts(),
            "steps": self.steps,
            "reference": d.sim.reference,
            "delay": {
                "seconds": self.true_delay,
                "whole": delay.whole,
                "frac": delay.frac,
            },
            "model": {
                "order": model.order(),
                "phi": rows(&model.phi),
                "gamma_now": model.gamma_now.as_slice(),
                "gamma_prev": model.gamma_prev.as_slice(),
                "c": model.c.as_slice(),
                "d": model.d,
            },
            "initial_state": state,
            "initial_inputs": inputs,
            "load": {
                "step": d.sim.load_step,
                "time": d.sim.load_time,
                "from_k": self.load_from_k,
            },
            "noise_std": d.sim.noise_std,
            "noise_seed": d.sim.seed,
            "noise": self.noise,
            "safe_actuation": SAFE_ACTUATION,
            "order_of_operations": ORDER_OF_OPERATIONS,
        })
    }

    fn print_text(&self) {
        let (d, p) = (&self.design, &self.plant);
        let model = p.model();
        let delay = p.delay();
        let (inputs, _) = p.pending();
        println!("design            {}", d.name);
        println!("plant identity    {:016x}", self.identity);
        println!(
            "plant             B/A = {:?} / {:?}, true delay {} s",
            d.problem.plant.num.to_desc(),
            d.problem.plant.den.to_desc(),
            self.true_delay
        );
        println!(
            "sample period     ts = {} s, {} samples",
            p.ts(),
            self.steps
        );
        println!(
            "delay             {} whole samples + fraction {} (a line of {} inputs, all 0 at start)",
            delay.whole,
            delay.frac,
            inputs.len()
        );
        println!("reference         r[k] = {} from k = 0", d.sim.reference);
        match self.load_from_k {
            Some(k) => println!(
                "load              {} at the plant input from k = {k} (t ≥ {} s)",
                d.sim.load_step, d.sim.load_time
            ),
            None => println!("load              none in this run"),
        }
        if d.sim.noise_std > 0.0 {
            println!(
                "noise             std {} seed {}: a table of {} values n[k] in --json",
                d.sim.noise_std,
                d.sim.seed,
                self.noise.len()
            );
        } else {
            println!("noise             none (n[k] = 0)");
        }
        println!("state order       {} (initial state 0)", model.order());
        for (i, row) in rows(&model.phi).iter().enumerate() {
            println!("phi[{i}]            {row:?}");
        }
        println!("gamma_now         {:?}", model.gamma_now.as_slice());
        println!("gamma_prev        {:?}", model.gamma_prev.as_slice());
        println!("c                 {:?}", model.c.as_slice());
        println!(
            "safe actuation    {SAFE_ACTUATION} (a NaN or infinite u is replaced by the last u)"
        );
        println!("order of operations:");
        for (i, step) in ORDER_OF_OPERATIONS.iter().enumerate() {
            println!("  {}. {step}", i + 1);
        }
    }
}

/// A matrix as its rows.
fn rows(m: &hinf::sim::plant::Matrix) -> Vec<Vec<f64>> {
    (0..m.nrows())
        .map(|i| (0..m.ncols()).map(|j| m[(i, j)]).collect())
        .collect()
}

/// Run `hinf plant`.
pub fn run(args: PlantArgs) -> CmdResult {
    let design = Design::load(&args.file)?;
    let export = Export::new(&design, args.steps, args.true_delay)?;
    if args.json {
        println!("{}", export.to_json());
    } else {
        export.print_text();
    }
    Ok(())
}

/// The first sample of the run whose input carries the load, by the plant's
/// own rule ([`DiscretePlant::load_now`]); `None` when none does.
fn load_start(plant: &DiscretePlant, steps: u64) -> Option<u64> {
    plant.load()?;
    let mut p = plant.clone();
    for k in 0..steps {
        if p.load_now() != 0.0 {
            return Some(k);
        }
        p.step(0.0);
    }
    None
}
