//! `hinf synth FILE [--json] [--export matlab|python [--pade-order N]]`.

use std::path::PathBuf;

use clap::{Args, ValueEnum};
use num_complex::Complex64;
use serde_json::json;

use crate::export::{
    DEFAULT_EXPORT_PADE_ORDER, ExportModel, exact_matlab_script, exact_python_script,
    matlab_script, python_script,
};
use crate::{CmdResult, Failure, one_line};
use hinf::design::{Design, MAX_PADE_ORDER};
use hinf::exact::structure::FiniteMemory;
use hinf::synthesis::Synthesis;
use hinf::synthesis::designed::{Designed, DesignedError, ExactSynthesis, design};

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

/// Map an error of either kind of synthesis onto the exit-status classes.
pub(crate) fn designed_failure(e: DesignedError) -> Failure {
    if e.is_invalid_design() {
        Failure::Invalid(one_line(e))
    } else {
        Failure::Other(anyhow::anyhow!(one_line(e)))
    }
}

/// Load a design file and synthesise it by its scenario, with the CLI's error classes.
pub(crate) fn load_designed(file: &std::path::Path) -> Result<(Design, Designed), Failure> {
    load_designed_with(file, &hinf::design::Overrides::default())
}

/// As [`load_designed`], with the command line's overrides of the file.
pub(crate) fn load_designed_with(
    file: &std::path::Path,
    overrides: &hinf::design::Overrides,
) -> Result<(Design, Designed), Failure> {
    let d = Design::load_with(file, overrides)?;
    let designed = design(&d.problem).map_err(designed_failure)?;
    Ok((d, designed))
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

/// The finite-memory block's A as rows of numbers.
fn rows(fm: &FiniteMemory) -> Vec<Vec<f64>> {
    fm.a.row_iter()
        .map(|r| r.iter().copied().collect())
        .collect()
}

/// Numbers in `{:.6e}`, comma separated.
fn joined<'a>(v: impl Iterator<Item = &'a f64>) -> String {
    v.map(|x| format!("{x:.6e}")).collect::<Vec<_>>().join(", ")
}

/// The JSON object of `--json` for an exact design: γ_exact in place of λ,
/// the rational parts, the finite-memory block's realisation and delay.
pub fn exact_to_json(name: &str, e: &ExactSynthesis) -> serde_json::Value {
    let k = &e.controller;
    let fm = &k.finite_memory;
    let g = &e.gamma;
    json!({
        "name": name,
        "scenario": e.problem.scenario_name(),
        "gamma_exact": g.value,
        "lambda_lo": g.lambda_lo,
        "gamma_upper_bound": g.upper_bound,
        "generic": g.generic,
        "proper_parameter": g.proper_parameter,
        "structure": "K = M/(1 + Pi + e^(-sT)·R_d)",
        "forward": {"num": k.forward.num.to_desc(), "den": k.forward.den.to_desc()},
        "delayed_feedback": {"num": k.delayed_feedback.num.to_desc(), "den": k.delayed_feedback.den.to_desc()},
        "finite_memory": {
            "a": rows(fm),
            "b": fm.b.iter().copied().collect::<Vec<f64>>(),
            "b_start": fm.b_start.iter().copied().collect::<Vec<f64>>(),
            "c": fm.c.iter().copied().collect::<Vec<f64>>(),
            "delay": fm.delay,
        },
        "delay": k.delay,
        "neutral_ratio": k.neutral_ratio,
        "search": {"evaluations": g.evaluations, "segments": g.segments},
    })
}

/// The readable summary of an exact design.
fn exact_summary(name: &str, e: &ExactSynthesis) -> String {
    let k = &e.controller;
    let fm = &k.finite_memory;
    let g = &e.gamma;
    let mut out = format!(
        "design      {} (scenario {})\n",
        name,
        e.problem.scenario_name()
    );
    out += &format!("G0          ({}) / ({})\n", e.g0.num, e.g0.den);
    out += &format!(
        "gamma_exact {:.10} (the least cost of any controller on the real plant)\n",
        g.value
    );
    out += &format!(
        "bounds      {:.10} <= gamma_exact <= {:.10}\n",
        g.lambda_lo, g.upper_bound
    );
    if !g.generic {
        out += "non-generic: the optimum is lambda_lo itself\n";
    }
    out += "structure   K = M~/(1 + Pi + e^(-sT)·R_d)  (a modified Smith predictor)\n";
    out += &format!(
        "forward     M~ = ({}) / ({})\n",
        k.forward.num, k.forward.den
    );
    out += &format!(
        "delayed fb  R_d = ({}) / ({})\n",
        k.delayed_feedback.num, k.delayed_feedback.den
    );
    out += &format!("delay       T = {} s\n", k.delay);
    out += &format!(
        "finite mem  Pi(s) = c·(sI - A)^-1·(b_start - e^(-sT)·b), impulse response c·e^(A(t-T))·b on [0, T]; order {}\n",
        fm.a.nrows()
    );
    for (i, r) in rows(fm).iter().enumerate() {
        out += &format!(
            "{}[{}]\n",
            if i == 0 {
                "  A         "
            } else {
                "            "
            },
            joined(r.iter())
        );
    }
    out += &format!("  b         [{}]\n", joined(fm.b.iter()));
    out += &format!("  b_start   [{}]\n", joined(fm.b_start.iter()));
    out += &format!("  c         [{}]\n", joined(fm.c.iter()));
    out += &format!("  T         {} s\n", fm.delay);
    out += &format!(
        "neutral     kappa1/kappa0 = {:.6e} (|.| < 1: no neutral instability)\n",
        k.neutral_ratio
    );
    out
}

/// The export script of an exact design for `tool`.
pub fn exact_export_script(design: &Design, e: &ExactSynthesis, tool: Export) -> String {
    match tool {
        Export::Matlab => exact_matlab_script(design, e),
        Export::Python => exact_python_script(design, e),
    }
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
    let (design, designed) = load_designed(&args.file)?;
    let s = match designed {
        Designed::Polynomial(s) => *s,
        Designed::Exact(e) => {
            if args.json {
                println!("{}", exact_to_json(&design.name, &e));
            } else if let Some(tool) = args.export {
                print!("{}", exact_export_script(&design, &e, tool));
            } else {
                print!("{}", exact_summary(&design.name, &e));
            }
            return Ok(());
        }
    };
    if args.json {
        println!("{}", to_json(&design.name, &s));
    } else if let Some(tool) = args.export {
        print!("{}", export_script(&design, &s, tool, args.pade_order));
    } else {
        print!("{}", summary(&design.name, &s));
    }
    Ok(())
}
