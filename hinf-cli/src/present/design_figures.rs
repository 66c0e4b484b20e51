//! The figures of any design file, as SVG with the CSV beside it, named
//! `<name>-<figure>` from the design's checked name (never from the path):
//!
//! - `bode`: |L(jω)| and the phase of L with the true delay (two panels);
//! - `sensitivities`: |S|, |T| and |M| of the real loop with the true delay;
//! - `certificates`: |T(jω)|·b(ω) of each certificate of the scenario against 1
//!   (T of the design loop G0·C0, as the certificates use it);
//! - `nyquist`: L(jω) of the real loop with the −1 point and the unit circle;
//! - `step`: the step response of the continuous loop with the exact delay
//!   and of the deployed law (controller-core's runtime against the sampled
//!   plant), when the design deploys.
//!
//! An exact design (scenario `exact`, [`exact_design_figures`]) has the
//! same five, of its loop with the structure's K (Π included): the
//! certificates are its delay-error bounds on the real loop's T, the step
//! the continuous loop by [`hinf::analysis::exact_step`] and the deployed
//! exact law.
//!
//! The numbers are the library's ([`hinf::analysis::response`],
//! [`hinf::analysis::certificate`], [`hinf::analysis::simulate`],
//! [`hinf::sim::stepper`]); this module only samples and draws them.

use std::path::{Path, PathBuf};

use crate::present::figures::{FigureError, PLOT_SAMPLE};
use crate::present::plot::{Legend, LinePlot, PlotError, Series, stacked_csv, stacked_svg};
use hinf::analysis::certificate::{Bound, Certificates, complementary_sensitivity};
use hinf::analysis::delay_nyquist::{DelayLoop, gain_crossings};
use hinf::analysis::response::{loop_at, loop_phase};
use hinf::analysis::simulate::simulate;
use hinf::design::Design;
use hinf::numeric::grid::log_grid;
use hinf::sim::stepper::deployed_step_response;
use hinf::synthesis::Synthesis;
use hinf::synthesis::designed::ExactSynthesis;
use num_complex::Complex64;

/// Decades drawn below the loop's first gain crossing (or 1 rad/s without one).
pub const DECADES_BELOW: f64 = 3.0;
/// Decades drawn above it.
pub const DECADES_ABOVE: f64 = 2.0;
/// Points per decade of the frequency plots: 400 resolve the delay's phase
/// turn (ω·T1 moves by 0.6 % of ω·T1 between points) and the Padé residual.
pub const POINTS_PER_DECADE: f64 = 400.0;
/// Half width of the Nyquist plot's window around the −1 point's region:
/// the plot shows Re, Im in [−NYQUIST_EXTENT, NYQUIST_EXTENT/2] (the
/// low-frequency part of an integrating loop is far outside and is cut).
pub const NYQUIST_EXTENT: f64 = 3.0;
/// Radius of the marker drawn around the −1 point.
pub const CRITICAL_MARKER_RADIUS: f64 = 0.05;
/// Points on the marker and on the unit circle.
pub const CIRCLE_POINTS: usize = 120;
/// The step plots show y in [−STEP_BELOW, STEP_ABOVE]·|reference| (a
/// diverging run is drawn up to the edge).
pub const STEP_BELOW: f64 = 0.5;
/// See [`STEP_BELOW`].
pub const STEP_ABOVE: f64 = 2.0;
/// Lowest magnitude shown on the certificate plot: far below the line at 1.
pub const CERTIFICATE_FLOOR: f64 = 1e-4;
/// The phase panel of the Bode plot shows the phase where |L| is at least
/// this (the margins' own floor, [`hinf::analysis::margins::MARGIN_GAIN_FLOOR`]):
/// beyond, the delay's phase runs to −10⁴ degrees and would flatten the rest.
/// The CSV has every point.
pub const PHASE_PANEL_GAIN: f64 = hinf::analysis::margins::MARGIN_GAIN_FLOOR;
/// The phase panel's range is rounded out to this many degrees.
pub const PHASE_TICK_DEG: f64 = 90.0;

/// One figure's files' contents.
#[derive(Clone, Debug, PartialEq)]
pub struct FigureFiles {
    /// The file stem, `<name>-<figure>`.
    pub stem: String,
    /// The SVG text.
    pub svg: String,
    /// The CSV text.
    pub csv: String,
}

/// The figures of a design, with notes on what could not be drawn.
#[derive(Clone, Debug, PartialEq)]
pub struct DesignFigures {
    /// The figures, in the order of the module docs.
    pub figures: Vec<FigureFiles>,
    /// Why a part is missing (the deployed step response of a design that does not deploy).
    pub notes: Vec<String>,
}

/// The frequency range of a design's plots, rad/s: [`DECADES_BELOW`] below
/// and [`DECADES_ABOVE`] above the first gain crossing's decade.
pub fn frequency_range(syn: &Synthesis) -> (f64, f64) {
    let wc = gain_crossings(&DelayLoop::from_synthesis(syn))
        .ok()
        .and_then(|c| c.first().map(|c| c.omega))
        .unwrap_or(1.0);
    let d = wc.log10();
    (
        10f64.powf(d.floor() - DECADES_BELOW),
        10f64.powf(d.ceil() + DECADES_ABOVE),
    )
}

fn files(stem: String, plot: &LinePlot) -> Result<FigureFiles, PlotError> {
    Ok(FigureFiles {
        stem,
        svg: plot.to_svg()?,
        csv: plot.to_csv()?,
    })
}

/// The Bode plot of the real loop: |L| and its phase in degrees.
pub fn bode(name: &str, syn: &Synthesis, w: &[f64]) -> Result<FigureFiles, PlotError> {
    let mag: Vec<f64> = w
        .iter()
        .map(|&x| loop_at(syn, x).loop_gain.norm())
        .collect();
    let phase: Vec<f64> = loop_phase(syn, w)
        .into_iter()
        .map(f64::to_degrees)
        .collect();
    bode_plot(name, w, mag, phase)
}

/// The Bode figure from |L| and its unwrapped phase in degrees.
fn bode_plot(
    name: &str,
    w: &[f64],
    mag: Vec<f64>,
    phase: Vec<f64>,
) -> Result<FigureFiles, PlotError> {
    let unit = vec![1.0; w.len()];
    let gain = LinePlot::new(
        format!("{name}: loop gain |L(jω)| with the true delay"),
        "frequency ω (rad/s)",
        "|L(jω)|",
    )
    .log(true, true)
    .with_series(Series::new("|L|", w.to_vec(), mag.clone()))
    .with_series(Series::new("1", w.to_vec(), unit).dashed());
    let minus_180 = vec![-180.0; w.len()];
    let shown = phase
        .iter()
        .zip(&mag)
        .filter(|(p, m)| p.is_finite() && **m >= PHASE_PANEL_GAIN)
        .map(|(p, _)| *p);
    let (lo, hi) = shown.fold((-180.0f64, -180.0f64), |(a, b), p| (a.min(p), b.max(p)));
    let phase = LinePlot::new(
        format!("{name}: phase of L(jω) with the true delay"),
        "frequency ω (rad/s)",
        "arg L(jω) (degrees)",
    )
    .log(true, false)
    .y_range(
        (lo / PHASE_TICK_DEG).floor() * PHASE_TICK_DEG - PHASE_TICK_DEG,
        (hi / PHASE_TICK_DEG).ceil() * PHASE_TICK_DEG + PHASE_TICK_DEG,
    )
    .with_series(Series::new("arg L (degrees)", w.to_vec(), phase))
    .with_series(Series::new("−180°", w.to_vec(), minus_180).dashed());
    let plots = [gain, phase];
    Ok(FigureFiles {
        stem: format!("{name}-bode"),
        svg: stacked_svg(&plots)?,
        csv: stacked_csv(&plots)?,
    })
}

/// |S|, |T| and |M| of the real loop.
pub fn sensitivities(name: &str, syn: &Synthesis, w: &[f64]) -> Result<FigureFiles, PlotError> {
    let r: Vec<_> = w.iter().map(|&x| loop_at(syn, x)).collect();
    sensitivities_plot(name, w, &r)
}

/// The sensitivities figure from the loop's responses on `w`.
fn sensitivities_plot(
    name: &str,
    w: &[f64],
    r: &[hinf::analysis::response::LoopResponse],
) -> Result<FigureFiles, PlotError> {
    let col = |f: fn(&hinf::analysis::response::LoopResponse) -> f64| r.iter().map(f).collect();
    let plot = LinePlot::new(
        format!("{name}: sensitivities of the real loop (true delay)"),
        "frequency ω (rad/s)",
        "magnitude",
    )
    .log(true, true)
    .legend_at(Legend::LowerLeft)
    .with_series(Series::new("|S|", w.to_vec(), col(|p| p.s.norm())))
    .with_series(Series::new("|T|", w.to_vec(), col(|p| p.t.norm())))
    .with_series(Series::new("|M| = |K·S|", w.to_vec(), col(|p| p.m.norm())));
    files(format!("{name}-sensitivities"), &plot)
}

fn bound_label(b: &Bound) -> String {
    match *b {
        Bound::Arc { k } => format!("ω·K, K = {k} s"),
        Bound::Chord { k } => format!("2 sin(min(ωK, π)/2), K = {k} s"),
        Bound::Line { k1, k2 } => format!("(k1 + k2·ω), k1 = {k1:.4}, k2 = {k2:.4} s"),
        Bound::PadeResidual { order, delay } => {
            format!("|e^(−jωT)P(jω)/P(−jω) − 1|, order {order}, T = {delay} s")
        }
    }
}

/// |T(jω)|·b(ω) for each certificate of the scenario (the paper's, the
/// tight one and, for pade, both fitted lines) against 1.
pub fn certificates(
    name: &str,
    syn: &Synthesis,
    certs: &Certificates,
    w: &[f64],
) -> Result<FigureFiles, PlotError> {
    let t = complementary_sensitivity(syn);
    let t_mag: Vec<f64> = w.iter().map(|&x| t.eval_jw(x).norm()).collect();
    certificates_plot(name, certs, w, &t_mag)
}

/// The certificates figure from |T| on `w`.
fn certificates_plot(
    name: &str,
    certs: &Certificates,
    w: &[f64],
    t_mag: &[f64],
) -> Result<FigureFiles, PlotError> {
    let mut bounds: Vec<(String, Bound)> = vec![
        (
            format!("paper: |T|·{}", bound_label(&certs.paper.bound)),
            certs.paper.bound,
        ),
        (
            format!("tight: |T|·{}", bound_label(&certs.tight.bound)),
            certs.tight.bound,
        ),
    ];
    if let Some(l) = &certs.paper.pade_lines {
        for (label, line) in [
            ("line above |φ|", l.phase),
            ("line above the chord", l.chord),
        ] {
            let b = Bound::Line {
                k1: line.k1,
                k2: line.k2,
            };
            bounds.push((format!("{label}: |T|·{}", bound_label(&b)), b));
        }
    }
    let mut plot = LinePlot::new(
        format!("{name}: certificates |T(jω)|·b(ω) against 1 (holds below 1)"),
        "frequency ω (rad/s)",
        "|T(jω)|·b(ω)",
    )
    .log(true, true)
    .legend_at(Legend::LowerLeft);
    let mut top: f64 = 1.0;
    for (label, b) in &bounds {
        let y: Vec<f64> = w.iter().zip(t_mag).map(|(&x, t)| t * b.eval(x)).collect();
        top = y
            .iter()
            .copied()
            .filter(|v| v.is_finite())
            .fold(top, f64::max);
        plot = plot.with_series(Series::new(label.clone(), w.to_vec(), y));
    }
    plot = plot
        .with_series(Series::new("1", w.to_vec(), vec![1.0; w.len()]).dashed())
        .y_range(CERTIFICATE_FLOOR, 10f64.powf((2.0 * top).log10().ceil()));
    files(format!("{name}-certificates"), &plot)
}

fn circle(label: &str, centre: f64, radius: f64) -> Series {
    let (x, y) = (0..=CIRCLE_POINTS)
        .map(|i| {
            let a = std::f64::consts::TAU * i as f64 / CIRCLE_POINTS as f64;
            (centre + radius * a.cos(), radius * a.sin())
        })
        .unzip();
    Series::new(label, x, y).dashed()
}

/// The Nyquist curve of the real loop, L(jω) over the plot range, with the
/// −1 point and the unit circle. Its CSV is `omega,re,im`.
pub fn nyquist(name: &str, syn: &Synthesis, w: &[f64]) -> Result<FigureFiles, PlotError> {
    let l: Vec<_> = w.iter().map(|&x| loop_at(syn, x).loop_gain).collect();
    nyquist_plot(name, w, &l)
}

/// The Nyquist figure from L on `w`.
fn nyquist_plot(name: &str, w: &[f64], l: &[Complex64]) -> Result<FigureFiles, PlotError> {
    let plot = LinePlot::new(
        format!("{name}: Nyquist curve of the real loop L(jω) (true delay)"),
        "Re L(jω)",
        "Im L(jω)",
    )
    .x_range(-NYQUIST_EXTENT, NYQUIST_EXTENT / 2.0)
    .y_range(-NYQUIST_EXTENT, NYQUIST_EXTENT / 2.0)
    .legend_at(Legend::LowerLeft)
    .with_series(Series::new(
        "L(jω), ω > 0",
        l.iter().map(|v| v.re).collect(),
        l.iter().map(|v| v.im).collect(),
    ))
    .with_series(circle("the −1 point", -1.0, CRITICAL_MARKER_RADIUS))
    .with_series(circle("|L| = 1", 0.0, 1.0));
    let mut csv = String::from("omega,re,im\n");
    for (x, v) in w.iter().zip(l) {
        csv += &format!("{x},{},{}\n", v.re, v.im);
    }
    Ok(FigureFiles {
        stem: format!("{name}-nyquist"),
        svg: plot.to_svg()?,
        csv,
    })
}

/// The step response: continuous with the exact delay, and the deployed law
/// when the design deploys (else a note says why not).
pub fn step(
    design: &Design,
    syn: &Synthesis,
    notes: &mut Vec<String>,
) -> Result<FigureFiles, FigureError> {
    let name = &design.name;
    let run = simulate(syn, &design.sim).map_err(|source| FigureError::Sim {
        name: name.clone(),
        source,
    })?;
    let deployed = hinf::deploy::generate_synthesis(design, syn)
        .map(|g| g.set)
        .map_err(crate::one_line);
    step_plot(design, &run, deployed, notes)
}

/// The step figure from the continuous run and the deployed set (or why
/// there is none).
fn step_plot(
    design: &Design,
    run: &hinf::analysis::simulate::SimResult,
    deployed: Result<controller_core::CoefficientSet, String>,
    notes: &mut Vec<String>,
) -> Result<FigureFiles, FigureError> {
    let name = &design.name;
    let every = ((PLOT_SAMPLE / design.sim.dt).round() as usize).max(1);
    let pick = |v: &[f64]| v.iter().step_by(every).copied().collect::<Vec<f64>>();
    let r = design.sim.reference.abs();
    let mut plot = LinePlot::new(
        format!("{name}: step response, continuous and deployed"),
        "time t (s)",
        "process output y",
    )
    .with_series(Series::new(
        "continuous (exact delay)",
        pick(&run.t),
        pick(&run.y),
    ));
    if r > 0.0 {
        plot = plot.y_range(-STEP_BELOW * r, STEP_ABOVE * r);
    }
    match deployed {
        Ok(set) => match deployed_step_response(design, &set) {
            Ok(d) => {
                let t = d.records.iter().map(|x| x.t).collect();
                let y = d.records.iter().map(|x| x.y).collect();
                plot = plot.with_series(Series::new(
                    format!("deployed ({}, ts = {} s)", set.format, set.ts),
                    t,
                    y,
                ));
            }
            Err(e) => notes.push(format!("{name}: deployed step response omitted: {e}")),
        },
        Err(e) => notes.push(format!("{name}: deployed step response omitted: {e}")),
    }
    Ok(files(format!("{name}-step"), &plot)?)
}

/// Every figure of a design (see the module docs).
pub fn design_figures(design: &Design, syn: &Synthesis) -> Result<DesignFigures, FigureError> {
    design.check_name().map_err(|source| FigureError::Design {
        name: design.name.clone(),
        source,
    })?;
    let name = &design.name;
    let (lo, hi) = frequency_range(syn);
    let w = log_grid(lo, hi, POINTS_PER_DECADE);
    let certs = Certificates::of(syn).map_err(|e| FigureError::Certificate {
        name: name.clone(),
        msg: e.to_string(),
    })?;
    let mut notes = Vec::new();
    let figures = vec![
        bode(name, syn, &w)?,
        sensitivities(name, syn, &w)?,
        certificates(name, syn, &certs, &w)?,
        nyquist(name, syn, &w)?,
        step(design, syn, &mut notes)?,
    ];
    Ok(DesignFigures { figures, notes })
}

/// Every figure of an exact design (see the module docs): the loop from
/// [`hinf::analysis::exact_loop::loop_at`], the plot range around its first
/// gain crossing, the phase unwrapped from `arg(L·e^(jωτ))` (the delay's
/// `−ωτ` added exactly, so the grid need not resolve its turns).
pub fn exact_design_figures(
    design: &Design,
    syn: &ExactSynthesis,
) -> Result<DesignFigures, FigureError> {
    use hinf::analysis::exact_loop;
    design.check_name().map_err(|source| FigureError::Design {
        name: design.name.clone(),
        source,
    })?;
    let name = &design.name;
    let wc = hinf::exact::nyquist::delay_range(&syn.controller, &syn.g0)
        .crossings
        .first()
        .copied()
        .unwrap_or(1.0);
    let d = wc.log10();
    let w = log_grid(
        10f64.powf(d.floor() - DECADES_BELOW),
        10f64.powf(d.ceil() + DECADES_ABOVE),
        POINTS_PER_DECADE,
    );
    let r: Vec<_> = w.iter().map(|&x| exact_loop::loop_at(syn, x)).collect();
    let l: Vec<Complex64> = r.iter().map(|p| p.loop_gain).collect();
    let tau = syn.problem.plant.loop_delay();
    let mut unwrapped = 0.0;
    let mut prev: Option<Complex64> = None;
    let phase: Vec<f64> = w
        .iter()
        .zip(&l)
        .map(|(&x, &v)| {
            let a = v * Complex64::new(0.0, x * tau).exp();
            unwrapped += prev.map_or(a.arg(), |q| (a / q).arg());
            prev = Some(a);
            (unwrapped - x * tau).to_degrees()
        })
        .collect();
    let grid = exact_loop::analysis_grid(syn).map_err(|e| FigureError::Certificate {
        name: name.clone(),
        msg: e.to_string(),
    })?;
    let certs = exact_loop::certificates(syn, &grid);
    let t_mag: Vec<f64> = r.iter().map(|p| p.t.norm()).collect();
    let run = hinf::analysis::exact_step::exact_step(syn, &design.sim).map_err(|source| {
        FigureError::ExactStep {
            name: name.clone(),
            source,
        }
    })?;
    let deployed = hinf::deploy::generate_exact(design)
        .map(|g| g.generated.set)
        .map_err(crate::one_line);
    let mut notes = Vec::new();
    let figures = vec![
        bode_plot(name, &w, l.iter().map(|v| v.norm()).collect(), phase)?,
        sensitivities_plot(name, &w, &r)?,
        certificates_plot(name, &certs, &w, &t_mag)?,
        nyquist_plot(name, &w, &l)?,
        step_plot(design, &run, deployed, &mut notes)?,
    ];
    Ok(DesignFigures { figures, notes })
}

/// Write `<stem>.svg` and `<stem>.csv` of each figure into `out`; returns the paths.
pub fn write(figures: &[FigureFiles], out: &Path) -> Result<Vec<PathBuf>, FigureError> {
    std::fs::create_dir_all(out).map_err(|source| FigureError::Io {
        path: out.display().to_string(),
        source,
    })?;
    let mut paths = Vec::new();
    for f in figures {
        for (ext, text) in [("svg", &f.svg), ("csv", &f.csv)] {
            let path = out.join(format!("{}.{ext}", f.stem));
            std::fs::write(&path, text).map_err(|source| {
                FigureError::Plot(PlotError::Io {
                    path: path.display().to_string(),
                    source,
                })
            })?;
            paths.push(path);
        }
    }
    Ok(paths)
}
