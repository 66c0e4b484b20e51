//! SVG plots with plotters: line plots of named series, with CSV beside them.
//!
//! ```text
//! use hinf_cli::present::plot::{LinePlot, Series};
//! let t: Vec<f64> = (0..100).map(|i| i as f64 * 0.1).collect();
//! let y: Vec<f64> = t.iter().map(|t| 1.0 - (-t).exp()).collect();
//! LinePlot::new("Step response", "time t (s)", "output y")
//!     .with_series(Series::new("y", t, y))
//!     .write_svg(std::path::Path::new("step.svg"))
//!     .unwrap();
//! ```

use std::path::Path;

use plotters::coord::ranged1d::{AsRangedCoord, ValueFormatter};
use plotters::prelude::*;

/// Width of a plot, px.
pub const WIDTH: u32 = 960;
/// Height of a plot, px.
pub const HEIGHT: u32 = 600;
/// Line width of a series, px.
const STROKE: u32 = 2;
/// The series colours, in order (a colour-blind-safe palette, Okabe–Ito).
const PALETTE: [RGBColor; 8] = [
    RGBColor(0, 114, 178),
    RGBColor(213, 94, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(230, 159, 0),
    RGBColor(86, 180, 233),
    RGBColor(0, 0, 0),
    RGBColor(240, 228, 66),
];
/// Relative padding of an automatic axis range.
const RANGE_PAD: f64 = 0.05;

/// A problem writing a plot.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// The plot has nothing to draw.
    #[error("plot \"{0}\" has no finite data to draw")]
    Empty(String),
    /// A series whose x and y lengths differ.
    #[error("series \"{name}\" has {x} x values and {y} y values")]
    Length {
        /// The series.
        name: String,
        /// Number of x values.
        x: usize,
        /// Number of y values.
        y: usize,
    },
    /// A log axis with a non-positive range.
    #[error("log axis of plot \"{0}\" needs a positive range")]
    LogRange(String),
    /// Drawing failed.
    #[error("drawing plot \"{title}\": {msg}")]
    Draw {
        /// The plot.
        title: String,
        /// The backend's message.
        msg: String,
    },
    /// Writing a file failed.
    #[error("writing {path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The I/O error.
        source: std::io::Error,
    },
}

/// Line style of a series.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Style {
    /// A solid line.
    Solid,
    /// A dashed line (bounds, references).
    Dashed,
}

/// One named series of (x, y) points.
#[derive(Clone, Debug, PartialEq)]
pub struct Series {
    /// The legend label.
    pub name: String,
    /// x values.
    pub x: Vec<f64>,
    /// y values.
    pub y: Vec<f64>,
    /// Solid or dashed.
    pub style: Style,
}

impl Series {
    /// A solid series.
    pub fn new(name: impl Into<String>, x: Vec<f64>, y: Vec<f64>) -> Self {
        Series {
            name: name.into(),
            x,
            y,
            style: Style::Solid,
        }
    }

    /// The same series, dashed.
    pub fn dashed(mut self) -> Self {
        self.style = Style::Dashed;
        self
    }
}

/// A line plot of several named series.
#[derive(Clone, Debug, PartialEq)]
pub struct LinePlot {
    /// Title (what is shown).
    pub title: String,
    /// x-axis label with units.
    pub x_label: String,
    /// y-axis label with units.
    pub y_label: String,
    /// Logarithmic x axis.
    pub log_x: bool,
    /// Logarithmic y axis.
    pub log_y: bool,
    /// Fixed x range; automatic when `None`.
    pub x_range: Option<(f64, f64)>,
    /// Fixed y range; automatic when `None`.
    pub y_range: Option<(f64, f64)>,
    /// The series.
    pub series: Vec<Series>,
    /// Where the legend goes.
    pub legend: Legend,
}

/// The corner of the legend.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Legend {
    /// Upper right (the default).
    UpperRight,
    /// Lower left.
    LowerLeft,
}

impl LinePlot {
    /// An empty plot with a title and axis labels.
    pub fn new(
        title: impl Into<String>,
        x_label: impl Into<String>,
        y_label: impl Into<String>,
    ) -> Self {
        LinePlot {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            log_x: false,
            log_y: false,
            x_range: None,
            y_range: None,
            series: Vec::new(),
            legend: Legend::UpperRight,
        }
    }

    /// Add a series.
    pub fn with_series(mut self, s: Series) -> Self {
        self.series.push(s);
        self
    }

    /// Logarithmic axes.
    pub fn log(mut self, x: bool, y: bool) -> Self {
        self.log_x = x;
        self.log_y = y;
        self
    }

    /// Fix the y range.
    pub fn y_range(mut self, lo: f64, hi: f64) -> Self {
        self.y_range = Some((lo, hi));
        self
    }

    /// Fix the x range.
    pub fn x_range(mut self, lo: f64, hi: f64) -> Self {
        self.x_range = Some((lo, hi));
        self
    }

    fn check(&self) -> Result<(), PlotError> {
        for s in &self.series {
            if s.x.len() != s.y.len() {
                return Err(PlotError::Length {
                    name: s.name.clone(),
                    x: s.x.len(),
                    y: s.y.len(),
                });
            }
        }
        Ok(())
    }

    /// The range of finite (and, on a log axis, positive) values.
    fn auto_range(
        &self,
        pick: impl Fn(&Series) -> &[f64],
        log: bool,
    ) -> Result<(f64, f64), PlotError> {
        let vals = self
            .series
            .iter()
            .flat_map(|s| pick(s).iter().copied())
            .filter(|v| v.is_finite() && (!log || *v > 0.0));
        let (lo, hi) = vals.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
        if !lo.is_finite() {
            return Err(PlotError::Empty(self.title.clone()));
        }
        Ok(if log {
            let (l, h) = (lo.log10(), hi.log10().max(lo.log10() + 1.0));
            (10f64.powf(l.floor()), 10f64.powf(h.ceil()))
        } else {
            let span = (hi - lo).max(hi.abs().max(1.0) * 1e-9);
            (lo - RANGE_PAD * span, hi + RANGE_PAD * span)
        })
    }

    /// The plot as SVG text.
    pub fn to_svg(&self) -> Result<String, PlotError> {
        stacked_svg(std::slice::from_ref(self))
    }

    /// Draw the plot on one drawing area.
    fn draw_on(
        &self,
        root: &DrawingArea<SVGBackend<'_>, plotters::coord::Shift>,
    ) -> Result<(), PlotError> {
        self.check()?;
        let xr = match self.x_range {
            Some(r) => r,
            None => self.auto_range(|s| &s.x, self.log_x)?,
        };
        let yr = match self.y_range {
            Some(r) => r,
            None => self.auto_range(|s| &s.y, self.log_y)?,
        };
        if (self.log_x && xr.0 <= 0.0) || (self.log_y && yr.0 <= 0.0) {
            return Err(PlotError::LogRange(self.title.clone()));
        }
        let r = match (self.log_x, self.log_y) {
            (false, false) => self.draw(root, xr.0..xr.1, yr.0..yr.1),
            (true, false) => self.draw(root, (xr.0..xr.1).log_scale(), yr.0..yr.1),
            (false, true) => self.draw(root, xr.0..xr.1, (yr.0..yr.1).log_scale()),
            (true, true) => self.draw(root, (xr.0..xr.1).log_scale(), (yr.0..yr.1).log_scale()),
        };
        r.map_err(|msg| PlotError::Draw {
            title: self.title.clone(),
            msg,
        })
    }

    fn draw<XS, YS>(
        &self,
        root: &DrawingArea<SVGBackend<'_>, plotters::coord::Shift>,
        xs: XS,
        ys: YS,
    ) -> Result<(), String>
    where
        XS: AsRangedCoord<Value = f64>,
        YS: AsRangedCoord<Value = f64>,
        XS::CoordDescType: ValueFormatter<f64>,
        YS::CoordDescType: ValueFormatter<f64>,
    {
        let e = |e: &dyn std::fmt::Display| e.to_string();
        let mut chart = ChartBuilder::on(root)
            .caption(&self.title, ("sans-serif", 24))
            .margin(16)
            .x_label_area_size(56)
            .y_label_area_size(80)
            .build_cartesian_2d(xs, ys)
            .map_err(|x| e(&x))?;
        chart
            .configure_mesh()
            .x_desc(&self.x_label)
            .y_desc(&self.y_label)
            .axis_desc_style(("sans-serif", 18))
            .label_style(("sans-serif", 15))
            .light_line_style(RGBColor(235, 235, 235))
            .draw()
            .map_err(|x| e(&x))?;
        let (x_lo, x_hi) = (self.x_lo(), self.x_hi());
        for (i, s) in self.series.iter().enumerate() {
            let color = PALETTE[i % PALETTE.len()];
            let (y_lo, y_hi) = self.y_range.unwrap_or((f64::NEG_INFINITY, f64::INFINITY));
            let visible = |x: f64, y: f64| {
                x.is_finite()
                    && y.is_finite()
                    && (!self.log_x || x > 0.0)
                    && (!self.log_y || y > 0.0)
                    && (x_lo..=x_hi).contains(&x)
                    && (y_lo..=y_hi).contains(&y)
            };
            // Points outside the axes break the line into runs.
            let mut runs: Vec<Vec<(f64, f64)>> = vec![Vec::new()];
            for (&x, &y) in s.x.iter().zip(&s.y) {
                if visible(x, y) {
                    if let Some(run) = runs.last_mut() {
                        run.push((x, y));
                    }
                } else if runs.last().is_some_and(|r| !r.is_empty()) {
                    runs.push(Vec::new());
                }
            }
            let style = color.stroke_width(STROKE);
            for (j, run) in runs.into_iter().filter(|r| !r.is_empty()).enumerate() {
                let anno = match s.style {
                    Style::Solid => chart
                        .draw_series(LineSeries::new(run, style))
                        .map_err(|x| e(&x))?,
                    Style::Dashed => chart
                        .draw_series(DashedLineSeries::new(run, 8, 5, style))
                        .map_err(|x| e(&x))?,
                };
                if j == 0 {
                    anno.label(s.name.clone()).legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 24, y)], color.stroke_width(STROKE))
                    });
                }
            }
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", 15))
            .position(match self.legend {
                Legend::UpperRight => SeriesLabelPosition::UpperRight,
                Legend::LowerLeft => SeriesLabelPosition::LowerLeft,
            })
            .draw()
            .map_err(|x| e(&x))?;
        Ok(())
    }

    /// Place the legend.
    pub fn legend_at(mut self, at: Legend) -> Self {
        self.legend = at;
        self
    }

    fn x_lo(&self) -> f64 {
        self.x_range.map_or(f64::NEG_INFINITY, |r| r.0)
    }

    fn x_hi(&self) -> f64 {
        self.x_range.map_or(f64::INFINITY, |r| r.1)
    }

    /// Write the SVG.
    pub fn write_svg(&self, path: &Path) -> Result<(), PlotError> {
        let svg = self.to_svg()?;
        std::fs::write(path, svg).map_err(|source| PlotError::Io {
            path: path.display().to_string(),
            source,
        })
    }

    /// The data as CSV: one x column and a column per series when all series
    /// share their x values, else long form `series,x,y`.
    pub fn to_csv(&self) -> Result<String, PlotError> {
        self.check()?;
        Ok(series_csv(&self.x_label, &self.y_label, &self.series))
    }

    /// Write the CSV.
    pub fn write_csv(&self, path: &Path) -> Result<(), PlotError> {
        let csv = self.to_csv()?;
        std::fs::write(path, csv).map_err(|source| PlotError::Io {
            path: path.display().to_string(),
            source,
        })
    }

    /// Write `<stem>.svg` and `<stem>.csv` in `dir`; returns both paths.
    pub fn write_both(&self, dir: &Path, stem: &str) -> Result<[std::path::PathBuf; 2], PlotError> {
        let svg = dir.join(format!("{stem}.svg"));
        let csv = dir.join(format!("{stem}.csv"));
        self.write_svg(&svg)?;
        self.write_csv(&csv)?;
        Ok([svg, csv])
    }
}

/// Series as CSV: one x column (headed `x_label`) and a column per series
/// when all series share their x values, else long form `series,x,y`.
fn series_csv<S: std::borrow::Borrow<Series>>(
    x_label: &str,
    y_label: &str,
    series: &[S],
) -> String {
    let series: Vec<&Series> = series.iter().map(|s| s.borrow()).collect();
    let quote = |s: &str| format!("\"{}\"", s.replace('"', "\"\""));
    let shared = series.windows(2).all(|w| w[0].x == w[1].x);
    let mut out = String::new();
    if shared && !series.is_empty() {
        out += &quote(x_label);
        for s in &series {
            out += ",";
            out += &quote(&s.name);
        }
        out += "\n";
        for i in 0..series[0].x.len() {
            out += &format!("{}", series[0].x[i]);
            for s in &series {
                out += &format!(",{}", s.y[i]);
            }
            out += "\n";
        }
    } else {
        out += &format!("series,{},{}\n", quote(x_label), quote(y_label));
        for s in &series {
            for (x, y) in s.x.iter().zip(&s.y) {
                out += &format!("{},{x},{y}\n", quote(&s.name));
            }
        }
    }
    out
}

/// Plots stacked top to bottom in one SVG, each [`HEIGHT`] px high.
pub fn stacked_svg(plots: &[LinePlot]) -> Result<String, PlotError> {
    let mut out = String::new();
    {
        let rows = plots.len().max(1);
        let root =
            SVGBackend::with_string(&mut out, (WIDTH, HEIGHT * rows as u32)).into_drawing_area();
        let draw_err = |msg: String| PlotError::Draw {
            title: plots.first().map_or(String::new(), |p| p.title.clone()),
            msg,
        };
        root.fill(&WHITE).map_err(|x| draw_err(x.to_string()))?;
        for (area, plot) in root.split_evenly((rows, 1)).iter().zip(plots) {
            plot.draw_on(area)?;
        }
        root.present().map_err(|x| draw_err(x.to_string()))?;
    }
    Ok(out)
}

/// The CSV of stacked plots: their series side by side under the first
/// plot's x label when they all share their x values, else long form.
pub fn stacked_csv(plots: &[LinePlot]) -> Result<String, PlotError> {
    for p in plots {
        p.check()?;
    }
    let series: Vec<&Series> = plots.iter().flat_map(|p| p.series.iter()).collect();
    let x_label = plots.first().map_or("x", |p| p.x_label.as_str());
    let y_label = plots
        .iter()
        .map(|p| p.y_label.as_str())
        .collect::<Vec<_>>()
        .join(" / ");
    Ok(series_csv(x_label, &y_label, &series))
}
