//! `hinf response FILE [--from W] [--to W] [--points N] [--discrete] [--json]`.

use std::path::PathBuf;

use clap::Args;
use serde::Serialize;

use crate::{CmdResult, Failure};
use hinf::analysis::response::{
    DEFAULT_FROM, DEFAULT_POINTS, DEFAULT_TO, FrequencyRange, ResponsePoint, continuous_response,
};
use hinf::deploy::response::{DeployedResponseError, discrete_response};
use hinf::synthesis::designed::Designed;

/// Arguments of `hinf response`.
#[derive(Debug, Args)]
pub struct ResponseArgs {
    /// The design file (TOML).
    pub file: PathBuf,
    /// The lowest frequency, rad/s.
    #[arg(long, default_value_t = DEFAULT_FROM, allow_negative_numbers = true)]
    pub from: f64,
    /// The highest frequency, rad/s (with --discrete, at most π/ts).
    #[arg(long, default_value_t = DEFAULT_TO, allow_negative_numbers = true)]
    pub to: f64,
    /// The number of log-spaced frequencies, both ends included.
    #[arg(long, default_value_t = DEFAULT_POINTS)]
    pub points: usize,
    /// The deployed law (the coefficient set's f64 cascades) at e^(jω·ts),
    /// with the sampled plant, up to the Nyquist frequency π/ts.
    #[arg(long)]
    pub discrete: bool,
    /// Print exactly one JSON object on stdout (else CSV with a header).
    #[arg(long)]
    pub json: bool,
}

/// The CSV header: the columns of [`ResponsePoint`], in order.
pub const CSV_HEADER: &str = "omega,controller_re,controller_im,s_abs,t_abs,m_abs";

/// `--json`.
#[derive(Serialize)]
struct Json<'a> {
    name: &'a str,
    scenario: &'static str,
    discrete: bool,
    /// The sample period of the deployed law, s (`--discrete` only).
    ts: Option<f64>,
    true_delay: f64,
    model_delay: Option<f64>,
    points: &'a [ResponsePoint],
}

fn csv(points: &[ResponsePoint]) -> String {
    let mut out = String::from(CSV_HEADER);
    out.push('\n');
    for p in points {
        out += &format!(
            "{},{},{},{},{},{}\n",
            p.omega, p.controller_re, p.controller_im, p.s_abs, p.t_abs, p.m_abs
        );
    }
    out
}

/// Run `hinf response`.
pub fn run(args: ResponseArgs) -> CmdResult {
    let range = FrequencyRange::new(args.from, args.to, args.points)
        .map_err(|e| Failure::Invalid(e.to_string()))?;
    let (design, designed) = crate::synth::load_designed(&args.file)?;
    let syn = match designed {
        Designed::Polynomial(syn) => syn,
        Designed::Exact(e) if !args.discrete => {
            let points = hinf::analysis::exact_loop::continuous_response(&e, &range);
            return print_points(&args, &design, &points, None, Some(e.controller.delay));
        }
        Designed::Exact(e) => {
            // The deployed exact law's set, evaluated like any other set.
            let x = hinf::deploy::generate_exact(&design).map_err(crate::codegen::failure)?;
            let set = &x.generated.set;
            let points = discrete_points(&design, set, &range)?;
            return print_points(
                &args,
                &design,
                &points,
                Some(set.ts),
                Some(e.controller.delay),
            );
        }
    };
    let (points, ts) = if args.discrete {
        let g = hinf::deploy::generate_synthesis(&design, &syn).map_err(crate::codegen::failure)?;
        (discrete_points(&design, &g.set, &range)?, Some(g.set.ts))
    } else {
        (continuous_response(&syn, &range), None)
    };
    print_points(
        &args,
        &design,
        &points,
        ts,
        design.problem.smith_model_delay(),
    )
}

/// The deployed set's sampled-loop response.
fn discrete_points(
    design: &hinf::design::Design,
    set: &controller_core::CoefficientSet,
    range: &FrequencyRange,
) -> Result<Vec<ResponsePoint>, Failure> {
    discrete_response(design, set, range).map_err(|e| match e {
        DeployedResponseError::Range(r) => Failure::Invalid(r.to_string()),
        DeployedResponseError::Plant(p) => Failure::Other(anyhow::anyhow!("{p}")),
    })
}

/// Print the points as `--json` or CSV; `model_delay` is the Smith
/// predictor's or the exact controller's model delay.
fn print_points(
    args: &ResponseArgs,
    design: &hinf::design::Design,
    points: &[ResponsePoint],
    ts: Option<f64>,
    model_delay: Option<f64>,
) -> CmdResult {
    if args.json {
        let j = Json {
            name: &design.name,
            scenario: design.problem.scenario_name(),
            discrete: args.discrete,
            ts,
            true_delay: design.problem.plant.loop_delay(),
            model_delay,
            points,
        };
        let v = serde_json::to_value(&j).map_err(|e| Failure::Other(e.into()))?;
        println!("{v}");
    } else {
        print!("{}", csv(points));
    }
    Ok(())
}
