//! `hinf analyze FILE [--json]`.

use std::path::PathBuf;

use clap::Args;

use crate::{CmdResult, Failure};
use hinf::analysis::certificate::Certificate;
use hinf::analysis::{Analysis, AnalysisError, analyze};
use hinf::design::Design;
use hinf::synthesis::synthesize;

/// Arguments of `hinf analyze`.
#[derive(Debug, Args)]
pub struct AnalyzeArgs {
    /// The design file (TOML).
    pub file: PathBuf,
    /// Print exactly one JSON object on stdout.
    #[arg(long)]
    pub json: bool,
}

/// Map an analysis error onto the exit-status classes: the step response's
/// invalid settings (the design's `[sim]`) as `hinf simulate` does, and a
/// delay beyond a grid's or the model-delay scan's limit, as invalid input
/// (exit 2); any other certificate or Nyquist failure as a numerical one
/// (exit 1).
fn failure(e: AnalysisError) -> Failure {
    let invalid = match &e {
        AnalysisError::Sim(s) => crate::simulate::sim_is_invalid(s),
        AnalysisError::Certificate(c) => c.is_invalid_input(),
        AnalysisError::Nyquist(n) => n.is_invalid_input(),
    };
    if invalid {
        Failure::Invalid(e.to_string())
    } else {
        Failure::Other(anyhow::anyhow!("{e}"))
    }
}

/// Load, synthesise and analyse a design file, with the CLI's error classes.
pub(crate) fn load_and_analyze(file: &std::path::Path) -> Result<(Design, Analysis), Failure> {
    let design = Design::load(file)?;
    let syn = synthesize(&design.problem).map_err(crate::synth::failure)?;
    let a = analyze(&syn, &design.sim).map_err(failure)?;
    Ok((design, a))
}

/// `--json`: the analysis under the design's name.
#[derive(serde::Serialize)]
struct Named<'a> {
    name: &'a str,
    #[serde(flatten)]
    analysis: &'a Analysis,
}

fn cert_line(label: &str, c: &Certificate) -> String {
    let verdict = if c.holds { "holds" } else { "fails" };
    let k = if c.kind == hinf::analysis::certificate::Kind::Pade {
        "T"
    } else {
        "K"
    };
    let mut s = format!(
        "{label:<18} {verdict}: margin {:.4} at ω = {:.4} rad/s ({k} = {} s)",
        c.margin, c.worst_omega, c.delay_bound
    );
    if !c.covers_true_delay {
        s += " [K does not cover the real delay error]";
    }
    if let (Some(k1), Some(k2)) = (c.k1, c.k2) {
        s += &format!(", line k1 = {k1:.4}, k2 = {k2:.4} s");
    }
    if let Some(l) = &c.pade_lines {
        s += &format!(
            "\n{:<18} above |φ|: k1 = {:.4}, k2 = {:.4} s, margin {:.4}; above the chord: k1 = {:.4}, k2 = {:.4} s, margin {:.4}; certifying: {}",
            "",
            l.phase.k1,
            l.phase.k2,
            l.phase.margin,
            l.chord.k1,
            l.chord.k2,
            l.chord.margin,
            l.certifying
        );
    }
    s
}

/// The readable report; `sim` is the design's `[sim]` (for the note on a
/// step response that has not settled).
pub fn summary(name: &str, a: &Analysis, sim: &hinf::design::SimSpec) -> String {
    let mut out = format!("design             {name} (scenario {})\n", a.scenario);
    out += &format!("lambda             {:.8}\n", a.lambda);
    out += &cert_line("paper certificate", &a.certificates.paper);
    out += "\n";
    out += &cert_line("tight certificate", &a.certificates.tight);
    out += "\n";
    out += &format!(
        "true delay         {} (Nyquist: P = {}, N = {}, Z = {})\n",
        if a.stable_with_true_delay {
            "stable"
        } else {
            "UNSTABLE"
        },
        a.nyquist.open_loop_rhp_poles,
        a.nyquist.clockwise_encirclements,
        a.nyquist.unstable_roots
    );
    out += &format!(
        "delay margin       {} ({} gain crossing{})\n",
        if a.delay_margin.is_finite() {
            format!("{:.4} s", a.delay_margin)
        } else {
            "infinite".into()
        },
        a.gain_crossings.len(),
        if a.gain_crossings.len() == 1 { "" } else { "s" }
    );
    if let Some(r) = &a.model_delay_range {
        out += &format!(
            "model delay range  T2 in [{:.4}, {:.4}] s{}\n",
            r.lo,
            r.hi,
            if r.hi_at_scan_end {
                " (upper end: scan limit)"
            } else {
                ""
            }
        );
    }
    let s = &a.step;
    out += &format!(
        "step               overshoot {:.2} %, settling (2 %) {}, IAE {:.4}, steady-state error {:.2e}, peak |u| {:.4}{}\n",
        s.overshoot_pct,
        s.settling_time_2pct
            .map_or("never".into(), |t| format!("{t:.3} s")),
        s.iae,
        s.steady_state_error,
        s.peak_control,
        if s.diverged { ", DIVERGED" } else { "" }
    );
    let (end, by_load) = crate::simulate::window_end(sim, sim.t_end);
    if let Some(n) = crate::simulate::not_settled(s, end, by_load, "raise [sim] t_end") {
        out += &format!("{:<18} {n}\n", "NOTE");
    }
    out
}

/// Run `hinf analyze`.
pub fn run(args: AnalyzeArgs) -> CmdResult {
    let (design, a) = load_and_analyze(&args.file)?;
    if args.json {
        let named = Named {
            name: &design.name,
            analysis: &a,
        };
        let v = serde_json::to_value(&named).map_err(|e| Failure::Other(e.into()))?;
        println!("{v}");
    } else {
        print!("{}", summary(&design.name, &a, &design.sim));
    }
    Ok(())
}
