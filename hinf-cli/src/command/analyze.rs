//! `hinf analyze FILE [--json]`.

use std::path::PathBuf;

use clap::Args;

use crate::{CmdResult, Failure};
use hinf::analysis::certificate::Certificate;
use hinf::analysis::exact_loop::{ExactAnalysis, ExactAnalysisError, analyze_exact_with_step};
use hinf::analysis::smith_offset::{SmithLoadOffset, smith_load_offset};
use hinf::analysis::true_cost::TrueCost;
use hinf::analysis::{Analysis, AnalysisError, analyze};
use hinf::design::{Design, Overrides};
use hinf::synthesis::designed::Designed;

/// Arguments of `hinf analyze`.
#[derive(Debug, Args)]
pub struct AnalyzeArgs {
    /// The design file (TOML).
    pub file: PathBuf,
    /// Print exactly one JSON object on stdout.
    #[arg(long)]
    pub json: bool,
    /// A delay the loop adds outside the process, s (a network link's
    /// measured maximum): replaces the design's `[plant] transport_delay`
    /// in every analysis of the real loop (certificates' default K, Nyquist
    /// tests, margins, ranges, true cost, γ_exact); the synthesis model is
    /// unchanged.
    #[arg(long, value_name = "S")]
    pub transport_delay: Option<f64>,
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
        AnalysisError::TrueCost(t) => t.is_invalid_input(),
    };
    if invalid {
        Failure::Invalid(e.to_string())
    } else {
        Failure::Other(anyhow::anyhow!("{e}"))
    }
}

/// The exact design's analysis errors: a delay beyond the grid's limit is
/// invalid input (exit 2), a failed Nyquist count numerical (exit 1).
fn exact_failure(e: ExactAnalysisError) -> Failure {
    if e.is_invalid_input() {
        Failure::Invalid(e.to_string())
    } else {
        Failure::Other(anyhow::anyhow!("{e}"))
    }
}

/// The analysis of either kind of design.
pub(crate) enum Analysed {
    /// A polynomial design and its analysis; the Smith load offset.
    Polynomial(Box<Analysis>, Option<SmithLoadOffset>),
    /// An exact design.
    Exact(Box<ExactAnalysis>),
}

/// Load, synthesise and analyse a design file by its scenario, with the
/// CLI's error classes.
pub(crate) fn load_and_analyze(
    file: &std::path::Path,
    overrides: &Overrides,
) -> Result<(Design, Analysed), Failure> {
    let (design, designed) = crate::synth::load_designed_with(file, overrides)?;
    let a = match designed {
        Designed::Polynomial(syn) => {
            let a = analyze(&syn, &design.sim).map_err(failure)?;
            let offset = smith_load_offset(&syn, &design.sim);
            Analysed::Polynomial(Box::new(a), offset)
        }
        Designed::Exact(e) => Analysed::Exact(Box::new(
            analyze_exact_with_step(&e, &design.sim).map_err(exact_failure)?,
        )),
    };
    Ok((design, a))
}

/// `--json`: the analysis under the design's name.
#[derive(serde::Serialize)]
struct Named<'a> {
    name: &'a str,
    #[serde(flatten)]
    analysis: &'a Analysis,
    /// The classic Smith predictor's steady-state error under a load on an
    /// integrating plant (absent otherwise).
    #[serde(skip_serializing_if = "Option::is_none")]
    smith_load_offset: Option<SmithLoadOffset>,
}

/// `--json` of an exact design.
#[derive(serde::Serialize)]
struct NamedExact<'a> {
    name: &'a str,
    #[serde(flatten)]
    analysis: &'a ExactAnalysis,
}

/// The text line of a [`SmithLoadOffset`].
fn offset_line(o: &SmithLoadOffset) -> String {
    format!(
        "load offset        the classic Smith predictor on an integrating plant leaves a \
         steady-state error of {:.4e} per unit load at the plant input (−k'·T2, k' = {:.4}, \
         T2 = {} s): {:.4e} for load_step = {}\n",
        o.error_per_unit_load, o.integrating_gain, o.model_delay, o.steady_state_error, o.load_step
    )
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

/// What a margin of an unstable loop reads.
const UNSTABLE: &str = "n/a (unstable)";

/// What the text report says of the real loop, the same in either kind of
/// analysis.
struct RealLoop<'a> {
    transport_delay: f64,
    loop_delay: f64,
    certificates: &'a hinf::analysis::certificate::Certificates,
    stable: bool,
    nyquist: &'a hinf::analysis::delay_nyquist::NyquistReport,
    margins: &'a hinf::analysis::margins::Margins,
    gain_crossings: &'a [hinf::analysis::delay_nyquist::GainCrossing],
    delay_margin: Option<f64>,
}

/// The [`RealLoop`] of an [`Analysis`] or an [`ExactAnalysis`]: their fields
/// of the same names.
macro_rules! real_loop {
    ($a:expr) => {
        RealLoop {
            transport_delay: $a.transport_delay,
            loop_delay: $a.loop_delay,
            certificates: &$a.certificates,
            stable: $a.stable_with_true_delay,
            nyquist: &$a.nyquist,
            margins: &$a.margins,
            gain_crossings: &$a.gain_crossings,
            delay_margin: $a.delay_margin,
        }
    };
}

impl RealLoop<'_> {
    /// The loop delay line when a transport delay adds to the plant's
    /// (empty without one); `model` says what the design keeps of it.
    fn loop_delay_line(&self, model: &str) -> String {
        if self.transport_delay > 0.0 {
            format!(
                "loop delay         {} s (the plant's {} s + transport {} s; {model})\n",
                self.loop_delay,
                self.loop_delay - self.transport_delay,
                self.transport_delay
            )
        } else {
            String::new()
        }
    }

    /// The two certificates, the true delay's Nyquist verdict (`test` names
    /// the test) and the margins.
    fn check_lines(&self, test: &str) -> String {
        let mut out = cert_line("paper certificate", &self.certificates.paper);
        out += "\n";
        out += &cert_line("tight certificate", &self.certificates.tight);
        out += "\n";
        out += &format!(
            "true delay         {} ({test}: P = {}, N = {}, Z = {})\n",
            if self.stable { "stable" } else { "UNSTABLE" },
            self.nyquist.open_loop_rhp_poles,
            self.nyquist.clockwise_encirclements,
            self.nyquist.unstable_roots
        );
        out + &self.margin_lines()
    }

    /// Ms, the gain, phase and delay margins: `n/a (unstable)` for an unstable loop.
    fn margin_lines(&self) -> String {
        let (m, stable, gain_crossings) = (self.margins, self.stable, self.gain_crossings);
        let or_unstable = |v: Option<String>| v.unwrap_or_else(|| UNSTABLE.to_string());
        let ms = or_unstable(
            m.ms.zip(m.ms_omega)
                .map(|(ms, w)| format!("{ms:.4} at ω = {w:.4} rad/s")),
        );
        let gm = match (m.gain_margin, m.gain_margin_db, m.gain_margin_omega) {
            (Some(gm), Some(db), Some(w)) => format!("{gm:.4} ({db:.2} dB) at ω = {w:.4} rad/s"),
            _ if stable => format!(
                "infinite (no phase crossing up to {:.4} rad/s, where |L| < {})",
                m.phase_crossings_searched_to,
                hinf::analysis::margins::MARGIN_GAIN_FLOOR
            ),
            _ => UNSTABLE.to_string(),
        };
        let pm = match (m.phase_margin, m.phase_margin_omega) {
            (Some(pm), Some(w)) => format!("{pm:.2}° at ω = {w:.4} rad/s"),
            _ if stable => "infinite (no gain crossing)".to_string(),
            _ => UNSTABLE.to_string(),
        };
        let crossings = format!(
            "{} gain crossing{}",
            gain_crossings.len(),
            if gain_crossings.len() == 1 { "" } else { "s" }
        );
        let dm = match self.delay_margin {
            Some(d) if d.is_finite() => format!("{d:.4} s ({crossings})"),
            Some(_) => format!("infinite ({crossings})"),
            None => UNSTABLE.to_string(),
        };
        format!(
            "Ms                 {ms}\ngain margin        {gm}\nphase margin       {pm}\ndelay margin       {dm}\n"
        )
    }
}

/// The true cost as the text report and the demo show it: the value and
/// where, `n/a (unstable)` for an unstable real loop.
pub(crate) fn true_cost_text(t: Option<&TrueCost>) -> String {
    match t {
        None => UNSTABLE.to_string(),
        Some(t) if t.value.is_infinite() => "∞ (X diverges as ω → 0)".to_string(),
        Some(t) if t.omega == 0.0 => format!("{:.4} as ω → 0", t.value),
        Some(t) if t.omega.is_infinite() => format!("{:.4} as ω → ∞", t.value),
        Some(t) => format!("{:.4} at ω = {:.4} rad/s", t.value, t.omega),
    }
}

/// γ_exact as the text report shows it, or why the exact theory was not applied.
pub(crate) fn gamma_exact_text(a: &Analysis) -> String {
    match (a.gamma_exact, &a.gamma_exact_unavailable) {
        (Some(g), _) => {
            format!("{g:.8} (γ_exact: the least cost of any controller on the real plant)")
        }
        (None, Some(why)) => format!("n/a ({why})"),
        (None, None) => "n/a".to_string(),
    }
}

/// true cost / γ_exact as the text report and the demo show it.
pub(crate) fn suboptimality_text(a: &Analysis) -> String {
    match a.suboptimality {
        Some(r) => format!("{r:.4} (true cost / γ_exact; 1 is the best possible)"),
        None => "n/a".to_string(),
    }
}

/// The step line (and the note on a response that has not settled) of
/// either analysis; `sim` is the design's `[sim]`.
fn step_lines(s: &hinf::analysis::metrics::StepMetrics, sim: &hinf::design::SimSpec) -> String {
    let mut out = format!(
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

/// The readable report; `sim` is the design's `[sim]` (for the note on a
/// step response that has not settled).
pub fn summary(name: &str, a: &Analysis, sim: &hinf::design::SimSpec) -> String {
    let mut out = format!("design             {name} (scenario {})\n", a.scenario);
    out += &format!("lambda             {:.8}\n", a.lambda);
    let real = real_loop!(a);
    out += &real.loop_delay_line("the synthesis model keeps the plant's");
    out += &format!(
        "true cost          {} (λ's functional on the real plant, delay exact)\n",
        true_cost_text(a.true_cost.as_ref())
    );
    out += &format!("exact optimum      {}\n", gamma_exact_text(a));
    out += &format!("suboptimality      {}\n", suboptimality_text(a));
    out += &real.check_lines("Nyquist");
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
    if let (Some(t2), Some(r)) = (a.model_delay, &a.true_delay_range) {
        out += &format!(
            "true delay range   T1 in [{}, {}] s with the model delay T2 = {t2} s\n",
            if r.lo_at_zero {
                "0 (every shorter delay)".to_string()
            } else {
                format!("{:.4}", r.lo)
            },
            if r.hi_at_scan_end {
                format!("{:.4}+ (open: the scan stops there)", r.hi)
            } else {
                format!("{:.4}", r.hi)
            }
        );
    } else if a.model_delay.is_some() {
        out += &format!("true delay range   {UNSTABLE}\n");
    }
    out += &step_lines(&a.step, sim);
    out
}

/// The readable report of an exact design: γ_exact beside the true cost
/// and the suboptimality, then what a delay error does to it.
pub fn exact_summary(name: &str, a: &ExactAnalysis, sim: &hinf::design::SimSpec) -> String {
    let mut out = format!("design             {name} (scenario {})\n", a.scenario);
    let real = real_loop!(a);
    out += &real.loop_delay_line("the controller is designed for the plant's");
    if a.transport_delay > 0.0 {
        out += &format!(
            "exact optimum      {:.8} (γ_exact of the loop's delay: the least cost of any controller on the real loop)\n",
            a.gamma_exact
        );
    } else {
        out += &format!(
            "exact optimum      {:.8} (γ_exact: the least cost of any controller on the real plant; this controller attains it)\n",
            a.gamma_exact
        );
    }
    out += &format!(
        "true cost          {} (the functional on the real plant, delay exact)\n",
        true_cost_text(a.true_cost.as_ref())
    );
    out += &format!(
        "suboptimality      {}\n",
        a.suboptimality.map_or("n/a".to_string(), |r| format!(
            "{r:.10} (true cost / γ_exact; 1 is the best possible)"
        ))
    );
    out += &real.check_lines("Nyquist with the true delay");
    match &a.true_delay_range {
        Some(r) => {
            out += &format!(
                "true delay range   T1 in [{}, {}] s with the controller's model delay T = {:.4} s\n",
                if r.lo_at_zero {
                    "0 (every shorter delay)".to_string()
                } else {
                    format!("{:.4}", r.lo)
                },
                if r.hi_at_scan_end {
                    "∞ (no gain crossing)".to_string()
                } else {
                    format!("{:.4}", r.hi)
                },
                a.model_delay
            );
        }
        None => out += &format!("true delay range   {UNSTABLE}\n"),
    }
    out += &format!(
        "neutral ratio      κ₁/κ₀ = {:.3e} (the delayed feedback's feedthrough, |·| < 1)\n",
        a.neutral_ratio
    );
    match &a.step {
        Some(m) => out += &step_lines(m, sim),
        None => out += &format!("step               n/a ({})\n", a.step_unavailable),
    }
    out
}

/// Run `hinf analyze`.
pub fn run(args: AnalyzeArgs) -> CmdResult {
    let overrides = Overrides {
        transport_delay: args.transport_delay,
    };
    let (design, analysed) = load_and_analyze(&args.file, &overrides)?;
    let (a, smith_load_offset) = match analysed {
        Analysed::Polynomial(a, offset) => (a, offset),
        Analysed::Exact(a) => {
            if args.json {
                let named = NamedExact {
                    name: &design.name,
                    analysis: &a,
                };
                let v = serde_json::to_value(&named).map_err(|e| Failure::Other(e.into()))?;
                println!("{v}");
            } else {
                print!("{}", exact_summary(&design.name, &a, &design.sim));
            }
            return Ok(());
        }
    };
    let a = &*a;
    if args.json {
        let named = Named {
            name: &design.name,
            analysis: a,
            smith_load_offset,
        };
        let v = serde_json::to_value(&named).map_err(|e| Failure::Other(e.into()))?;
        println!("{v}");
    } else {
        print!("{}", summary(&design.name, a, &design.sim));
        if let Some(o) = &smith_load_offset {
            print!("{}", offset_line(o));
        }
    }
    Ok(())
}
