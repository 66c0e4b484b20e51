//! `hinf synth FILE [--json] [--export matlab|python [--pade-order N]]`.

use std::path::PathBuf;

use clap::{Args, ValueEnum};
use num_complex::Complex64;
use serde_json::json;

use crate::export::{DEFAULT_EXPORT_PADE_ORDER, ExportModel, matlab_script, python_script};
use crate::{CmdResult, Failure, one_line};
use hinf::design::{Design, MAX_PADE_ORDER};
use hinf::synthesis::{SynthError, Synthesis, synthesize};

/// A tool the design can be exported to, as a script that runs as it is
/// and checks itself against hinf (see [`crate::export`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Export {
    /// A MATLAB / GNU Octave script (`tf`, `'InputDelay'` or the Padé
    /// closed form under Octave, `feedback`).
    Matlab,
    /// A python-control 0.10 script (`control.tf`, `control.pade`, `control.feedback`).
    Python,
}

/// Arguments of `hinf synth`.
#[derive(Debug, Args)]
pub struct SynthArgs {
    /// The design file (TOML).
    pub file: PathBuf,
    /// Print exactly one JSON object on stdout.
    #[arg(long, conflicts_with = "export")]
    pub json: bool,
    /// Print the design as a script for MATLAB/Octave or python-control:
    /// the plant, the weights, the controller, the loop (with the Smith
    /// structure for smith), λ, and checks of its closed-loop poles and of
    /// the equalizing cost against hinf's (exit status 1 when one fails).
    #[arg(long, value_enum)]
    pub export: Option<Export>,
    /// The order of the Padé models of the delays in the exported script
    /// (the synthesis model of a pade design keeps the design's order).
    #[arg(long, requires = "export", default_value_t = DEFAULT_EXPORT_PADE_ORDER,
          value_parser = clap::builder::TypedValueParser::map(
              clap::value_parser!(u16).range(1..=MAX_PADE_ORDER as i64), usize::from))]
    pub pade_order: usize,
}

/// Map a synthesis error onto the exit-status classes.
pub(crate) fn failure(e: SynthError) -> Failure {
    if e.is_invalid_design() {
        Failure::Invalid(one_line(e))
    } else {
        Failure::Other(anyhow::anyhow!(one_line(e)))
    }
}

fn pairs(roots: &[Complex64]) -> Vec<[f64; 2]> {
    roots.iter().map(|z| [z.re, z.im]).collect()
}

/// The JSON object of `--json`.
pub fn to_json(name: &str, s: &Synthesis) -> serde_json::Value {
    json!({
        "name": name,
        "scenario": s.problem.scenario_name(),
        "lambda": s.lambda,
        "lambda_lo": s.lambda_lo,
        "lambda_hi": s.lambda_hi,
        "generic": s.generic,
        "controller": {"num": s.controller.num.to_desc(), "den": s.controller.den.to_desc()},
        "cancelled_roots": pairs(&s.cancelled_roots),
        "closed_loop_poles": pairs(&s.closed_loop_poles),
        "equalizing": {"min": s.equalizing.min, "max": s.equalizing.max},
    })
}

/// The export script for `tool`.
pub fn export_script(design: &Design, s: &Synthesis, tool: Export, pade_order: usize) -> String {
    let m = ExportModel {
        design,
        syn: s,
        pade_order,
    };
    match tool {
        Export::Matlab => matlab_script(&m),
        Export::Python => python_script(&m),
    }
}

fn summary(name: &str, s: &Synthesis) -> String {
    let mut out = String::new();
    let roots = |r: &[Complex64]| {
        r.iter()
            .map(|z| format!("{:.6}{:+.6}j", z.re, z.im))
            .collect::<Vec<_>>()
            .join(", ")
    };
    out += &format!(
        "design      {} (scenario {})\n",
        name,
        s.problem.scenario_name()
    );
    out += &format!("G0          ({}) / ({})\n", s.g0.num, s.g0.den);
    out += &format!("lambda      {:.10}\n", s.lambda);
    out += &format!(
        "bounds      {:.10} <= lambda <= {:.10}\n",
        s.lambda_lo, s.lambda_hi
    );
    if !s.generic {
        out += "non-generic: the optimum is at lambda_lo; controller computed at lambda_lo(1 + 1e-8)\n";
    }
    out += &format!(
        "controller  C0 = ({}) / ({})\n",
        s.controller.num, s.controller.den
    );
    out += &format!("order       {}\n", s.controller.den.degree());
    if s.cancelled_roots.is_empty() {
        out += "cancelled   none beyond Dc\n";
    } else {
        out += &format!("cancelled   {}\n", roots(&s.cancelled_roots));
    }
    out += &format!("closed loop {}\n", roots(&s.closed_loop_poles));
    out += &format!(
        "equalizing  sqrt(X) in [{:.10}, {:.10}] on 1e-4..1e4 rad/s (spread {:.1e})\n",
        s.equalizing.min,
        s.equalizing.max,
        (s.equalizing.max - s.equalizing.min) / s.equalizing.max
    );
    out
}

/// Run `hinf synth`.
pub fn run(args: SynthArgs) -> CmdResult {
    let design = Design::load(&args.file)?;
    let s = synthesize(&design.problem).map_err(failure)?;
    if args.json {
        println!("{}", to_json(&design.name, &s));
    } else if let Some(tool) = args.export {
        print!("{}", export_script(&design, &s, tool, args.pade_order));
    } else {
        print!("{}", summary(&design.name, &s));
    }
    Ok(())
}
