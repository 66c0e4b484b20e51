//! The paper's figures 5–8 and the |T| against 1/b plots, as SVG and CSV.
//!
//! - Fig 5: design (i), the delay neglected, M weight k·s, k = 50, 70, 80, 100;
//! - Fig 6: design (ii), a first-order Padé model, M weight k·(1 + (π/3)·s), k = 5, 10, 20;
//! - Figs 7 and 8: the Smith predictor against the real 3 s delay with model
//!   delays T2 = 3, 3.5, 4, 4.5 s, for the weight 0.5·s (not robust to a 1.5 s
//!   error) and for the tuned weight of `designs/smith-robust.toml`;
//! - `bound-*`: |T(jω)| of each scenario against 1/b(ω), the geometry of the
//!   paper's Figures 2 and 4 as a Bode-style plot;
//! - `true-cost-vs-k`: the cost each scenario's design achieves on the real
//!   plant against the M weight's gain k, for both weights (two panels).

use std::path::{Path, PathBuf};

use crate::present::cost_figures::{STEM, paper_sweeps, true_cost_vs_k};
use crate::present::plot::{Legend, LinePlot, PlotError, Series, stacked_csv, stacked_svg};
use hinf::analysis::certificate::{Bound, Form, certificate, complementary_sensitivity};
use hinf::analysis::simulate::{LoopSpec, SimError, SimOptions, simulate_loop};
use hinf::design::builtin::{SMITH_MODEL_DELAYS, SMITH_ROBUST_TOML};
use hinf::design::{Design, DesignError};
use hinf::numeric::grid::log_grid;
use hinf::synthesis::{SynthError, Synthesis, synthesize};

/// Spacing of the plotted step-response samples, s (the simulation runs at 1 ms).
pub const PLOT_SAMPLE: f64 = 0.02;
/// Frequency range of the bound plots, rad/s.
pub const BOUND_OMEGA: (f64, f64) = (1e-2, 1e2);
/// Points per decade of the bound plots: 1000 resolves the ripple of the Padé
/// residual (period 2π/T ≈ 2 rad/s) up to 100 rad/s.
pub const BOUND_POINTS_PER_DECADE: f64 = 1000.0;
/// Magnitude range of the bound plots.
pub const BOUND_MAGNITUDE: (f64, f64) = (1e-3, 1e2);
/// Output range of the step plots (a diverging run is drawn up to its edge).
pub const STEP_RANGE: (f64, f64) = (-0.2, 2.0);

/// A problem producing the figures.
#[derive(Debug, thiserror::Error)]
pub enum FigureError {
    /// A built-in design did not parse.
    #[error("design {name}: {source}")]
    Design {
        /// Which.
        name: String,
        /// Why.
        source: DesignError,
    },
    /// A synthesis failed.
    #[error("synthesis of {name}: {source}")]
    Synth {
        /// Which.
        name: String,
        /// Why.
        source: SynthError,
    },
    /// A simulation failed.
    #[error("simulation of {name}: {source}")]
    Sim {
        /// Which.
        name: String,
        /// Why.
        source: SimError,
    },
    /// The continuous step response of an exact design failed.
    #[error("step response of {name}: {source}")]
    ExactStep {
        /// Which.
        name: String,
        /// Why.
        source: hinf::analysis::exact_step::ExactStepError,
    },
    /// A certificate failed.
    #[error("certificate of {name}: {msg}")]
    Certificate {
        /// Which.
        name: String,
        /// Why.
        msg: String,
    },
    /// The weight-gain sweep failed.
    #[error("the weight-gain sweep: {0}")]
    Sweep(#[from] hinf::analysis::true_cost::SweepError),
    /// Drawing or writing a plot failed.
    #[error(transparent)]
    Plot(#[from] PlotError),
    /// The output directory could not be created.
    #[error("creating {path}: {source}")]
    Io {
        /// The directory.
        path: String,
        /// The I/O error.
        source: std::io::Error,
    },
}

fn builtin(name: &str) -> Result<Design, FigureError> {
    let err = |source| FigureError::Design {
        name: name.to_string(),
        source,
    };
    if name == "smith-robust" {
        return Design::from_toml_str(SMITH_ROBUST_TOML).map_err(err);
    }
    match hinf::design::builtin::design(name) {
        Some(r) => r.map_err(err),
        None => Err(FigureError::Design {
            name: name.into(),
            source: DesignError::Value {
                field: "name",
                reason: "not a built-in design".into(),
            },
        }),
    }
}

fn synth(name: &str) -> Result<(Design, Synthesis), FigureError> {
    let d = builtin(name)?;
    let syn = synthesize(&d.problem).map_err(|source| FigureError::Synth {
        name: name.into(),
        source,
    })?;
    Ok((d, syn))
}

/// The step response of a loop as a series sampled every [`PLOT_SAMPLE`].
fn step_series(label: &str, spec: &LoopSpec, o: &SimOptions) -> Result<Series, FigureError> {
    let run = simulate_loop(spec, o).map_err(|source| FigureError::Sim {
        name: label.into(),
        source,
    })?;
    let every = ((PLOT_SAMPLE / o.dt).round() as usize).max(1);
    let pick = |v: &[f64]| v.iter().step_by(every).copied().collect::<Vec<f64>>();
    Ok(Series::new(label, pick(&run.t), pick(&run.y)))
}

fn step_plot(title: &str) -> LinePlot {
    LinePlot::new(
        title,
        "time t (s)",
        "process output y (unit reference step)",
    )
    .y_range(STEP_RANGE.0, STEP_RANGE.1)
}

/// A figure of step responses of several designs with their own `[sim]` settings.
pub fn step_figure(title: &str, designs: &[(&str, &str)]) -> Result<LinePlot, FigureError> {
    let mut p = step_plot(title);
    for (name, label) in designs {
        let (design, syn) = synth(name)?;
        let o = SimOptions::from(&design.sim);
        p = p.with_series(step_series(label, &LoopSpec::from_synthesis(&syn), &o)?);
    }
    Ok(p)
}

/// A figure of Smith predictor step responses for several model delays T2.
pub fn smith_figure(title: &str, name: &str, t2s: &[f64]) -> Result<LinePlot, FigureError> {
    let (design, syn) = synth(name)?;
    let o = SimOptions::from(&design.sim);
    let mut p = step_plot(title);
    for &t2 in t2s {
        let mut spec = LoopSpec::from_synthesis(&syn);
        spec.smith = Some((syn.g0.clone(), t2));
        p = p.with_series(step_series(&format!("T2 = {t2} s"), &spec, &o)?);
    }
    Ok(p)
}

fn bound_grid() -> Vec<f64> {
    log_grid(BOUND_OMEGA.0, BOUND_OMEGA.1, BOUND_POINTS_PER_DECADE)
}

fn t_series(label: &str, syn: &Synthesis, w: &[f64]) -> Series {
    let t = complementary_sensitivity(syn);
    Series::new(
        label,
        w.to_vec(),
        w.iter().map(|&x| t.eval_jw(x).norm()).collect(),
    )
}

fn inverse_bound(label: &str, b: &Bound, w: &[f64]) -> Series {
    Series::new(
        label,
        w.to_vec(),
        w.iter().map(|&x| 1.0 / b.eval(x)).collect(),
    )
    .dashed()
}

fn bound_plot(title: &str) -> LinePlot {
    LinePlot::new(
        title,
        "frequency ω (rad/s)",
        "magnitude (|T(jω)| solid, 1/b(ω) dashed)",
    )
    .log(true, true)
    .y_range(BOUND_MAGNITUDE.0, BOUND_MAGNITUDE.1)
    .legend_at(Legend::LowerLeft)
}

/// `p` with the two bounds of a delay error up to `k` s on `w`: the paper's
/// arc `ωK` and the tight chord.
fn with_delay_error_bounds(p: LinePlot, k: f64, w: &[f64]) -> LinePlot {
    p.with_series(inverse_bound("1/(ωK) (paper)", &Bound::Arc { k }, w))
        .with_series(inverse_bound(
            "1/(2 sin(min(ωK, π)/2)) (tight)",
            &Bound::Chord { k },
            w,
        ))
}

fn cert_err(name: &str, e: impl std::fmt::Display) -> FigureError {
    FigureError::Certificate {
        name: name.into(),
        msg: e.to_string(),
    }
}

/// |T| of design (i) for each k against the neglect bounds.
pub fn bound_neglect() -> Result<LinePlot, FigureError> {
    let w = bound_grid();
    let mut p = bound_plot("Delay neglected: |T(jω)| of design (i) against 1/b(ω), K = 3 s");
    let mut k_bound = 0.0;
    for k in [50, 70, 80, 100] {
        let (_, syn) = synth(&format!("fig5-k{k}"))?;
        k_bound = syn.problem.delay_bound();
        p = p.with_series(t_series(&format!("|T|, M weight {k}·s"), &syn, &w));
    }
    Ok(with_delay_error_bounds(p, k_bound, &w))
}

/// |T| of design (ii) for each k against the Padé bounds.
pub fn bound_pade() -> Result<LinePlot, FigureError> {
    let w = bound_grid();
    let mut p = bound_plot("Padé model: |T(jω)| of design (ii) against 1/b(ω), T = 3 s");
    let mut lines = None;
    let mut residual = None;
    for k in [5, 10, 20] {
        let name = format!("fig6-k{k}");
        let (_, syn) = synth(&name)?;
        p = p.with_series(t_series(
            &format!("|T|, M weight {k}·(1 + (π/3)s)"),
            &syn,
            &w,
        ));
        if k == 10 {
            let c = certificate(&syn, Form::Paper).map_err(|e| cert_err(&name, e))?;
            lines = c.pade_lines;
            residual = Some(
                certificate(&syn, Form::Tight)
                    .map_err(|e| cert_err(&name, e))?
                    .bound,
            );
        }
    }
    if let Some(l) = lines {
        p = p.with_series(inverse_bound(
            &format!("1/(k1 + k2ω) above |φ| (paper), k2 = {:.3} s", l.phase.k2),
            &Bound::Line {
                k1: l.phase.k1,
                k2: l.phase.k2,
            },
            &w,
        ));
        p = p.with_series(inverse_bound(
            &format!(
                "1/(k1 + k2ω) above the chord (k = 10), k2 = {:.3} s",
                l.chord.k2
            ),
            &Bound::Line {
                k1: l.chord.k1,
                k2: l.chord.k2,
            },
            &w,
        ));
    }
    if let Some(b) = residual {
        p = p.with_series(inverse_bound(
            "1/|e^(−jωT)P(jω)/P(−jω) − 1| (tight)",
            &b,
            &w,
        ));
    }
    Ok(p)
}

/// |T| of the two Smith designs against the Smith bounds.
pub fn bound_smith() -> Result<LinePlot, FigureError> {
    let w = bound_grid();
    let mut p = bound_plot("Smith predictor: |T(jω)| against 1/b(ω), delay error K = 1.5 s");
    let mut k_bound = 0.0;
    for (name, label) in [
        ("smith-k0.5", "|T|, M weight 0.5·s (not robust)"),
        ("smith-robust", "|T|, M weight 1.17·s (tuned)"),
    ] {
        let (_, syn) = synth(name)?;
        k_bound = syn.problem.delay_bound();
        p = p.with_series(t_series(label, &syn, &w));
    }
    Ok(with_delay_error_bounds(p, k_bound, &w))
}

/// Every figure, by file stem.
pub fn all_figures() -> Result<Vec<(&'static str, LinePlot)>, FigureError> {
    Ok(vec![
        (
            "fig5",
            step_figure(
                "Fig 5: delay neglected, G0 = B/A, M weight k·s (real delay 3 s)",
                &[
                    ("fig5-k50", "k = 50"),
                    ("fig5-k70", "k = 70"),
                    ("fig5-k80", "k = 80"),
                    ("fig5-k100", "k = 100"),
                ],
            )?,
        ),
        (
            "fig6",
            step_figure(
                "Fig 6: first-order Padé model, M weight k·(1 + (π/3)s) (real delay 3 s)",
                &[
                    ("fig6-k5", "k = 5"),
                    ("fig6-k10", "k = 10"),
                    ("fig6-k20", "k = 20"),
                ],
            )?,
        ),
        (
            "fig7",
            smith_figure(
                "Fig 7: Smith predictor, M weight 0.5·s (no robustness), real delay 3 s",
                "smith-k0.5",
                &SMITH_MODEL_DELAYS,
            )?,
        ),
        (
            "fig8",
            smith_figure(
                "Fig 8: Smith predictor, tuned M weight 1.17·s (robust to 1.5 s), real delay 3 s",
                "smith-robust",
                &SMITH_MODEL_DELAYS,
            )?,
        ),
        ("bound-neglect", bound_neglect()?),
        ("bound-pade", bound_pade()?),
        ("bound-smith", bound_smith()?),
    ])
}

/// Write every figure as `<stem>.svg` and `<stem>.csv` into `out`; returns the paths.
pub fn write_all(out: &Path) -> Result<Vec<PathBuf>, FigureError> {
    std::fs::create_dir_all(out).map_err(|source| FigureError::Io {
        path: out.display().to_string(),
        source,
    })?;
    let mut paths = Vec::new();
    for (stem, plot) in all_figures()? {
        paths.extend(plot.write_both(out, stem)?);
    }
    paths.extend(write_true_cost_vs_k(out)?);
    Ok(paths)
}

/// The achieved-cost panels of both paper weights (fig5-k50's plant), each
/// with the exact dead-time optimum as its dashed reference.
pub fn true_cost_panels() -> Result<Vec<LinePlot>, FigureError> {
    let base = builtin("fig5-k50")?.problem;
    Ok(paper_sweeps(&base)?
        .iter()
        .map(|(form, sweep, exact)| true_cost_vs_k(*form, base.plant.delay, sweep, Some(exact)))
        .collect())
}

/// Write `true-cost-vs-k.svg` (the panels stacked) and its CSV into `out`.
fn write_true_cost_vs_k(out: &Path) -> Result<[PathBuf; 2], FigureError> {
    let panels = true_cost_panels()?;
    let svg = out.join(format!("{STEM}.svg"));
    let csv = out.join(format!("{STEM}.csv"));
    for (path, text) in [(&svg, stacked_svg(&panels)?), (&csv, stacked_csv(&panels)?)] {
        std::fs::write(path, text).map_err(|source| PlotError::Io {
            path: path.display().to_string(),
            source,
        })?;
    }
    Ok([svg, csv])
}
