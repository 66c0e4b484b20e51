//! Exact stability tests with the true delay e^(−sT): Nyquist, delay margin.
//!
//! The real loop is `L(s) = R(s)·E(s)` with a rational part R (plant model
//! times controller) and an exponential polynomial `E(s) = Σ cₖ·e^(−s·τₖ)`:
//! `E = e^(−sT)` for a plain loop, `E = 1 + e^(−sT1) − e^(−sT2)` for the Smith
//! predictor. The closed loop is stable when `1 + L(s)` has no zeros in the
//! closed right half plane. Because R is strictly proper, `1 + L` is of
//! retarded type and the Nyquist criterion on the imaginary axis decides it:
//! `Z = P + N`, with P the right-half-plane poles of R (the controller's own
//! unstable poles included) and N the clockwise encirclements of the origin by
//! `1 + L(jω)`. Poles of R on the axis (the integrator) are passed on small
//! semicircles to their right, so they are not counted in P.

use num_complex::Complex64;

use crate::numeric::grid::log_grid;
use serde::Serialize;

use crate::design::Scenario;
use crate::model::rational::Rational;
use crate::synthesis::Synthesis;

/// Poles with |Re| below this (relative to max(1, |pole|)) count as on the
/// axis: the integrator of `Aq = s` is computed to about 1e-14.
pub const AXIS_POLE_TOL: f64 = 1e-9;
/// Radius of the indentation around an axis pole, relative to max(1, |pole|):
/// small against every other pole and zero of the paper's loops.
pub const INDENT_RADIUS: f64 = 1e-7;
/// Largest phase step of `1 + L` between neighbouring contour points, rad;
/// steps above it are subdivided, so no turn around the origin is missed.
pub const MAX_ARG_STEP: f64 = 0.3;
/// Deepest subdivision of one contour step.
pub const MAX_SUBDIVISION_DEPTH: u32 = 40;
/// Phase that the fastest delay term may turn between base grid points, rad.
pub const DELAY_PHASE_STEP: f64 = 0.05;
/// Around a lightly damped root r, the grid covers Im r ± this many |Re r|.
pub const RESONANCE_HALF_WIDTHS: f64 = 20.0;
/// Grid points on each side of a lightly damped root.
pub const RESONANCE_POINTS_PER_SIDE: usize = 40;
/// Base log grid density, points per decade.
pub const LOG_POINTS_PER_DECADE: f64 = 100.0;
/// Lowest frequency of the base log grid, rad/s.
pub const OMEGA_LOW: f64 = 1e-6;
/// The contour ends where `Σ|cₖ|·|R(jω)|` is below this: beyond it
/// `Re(1 + L) > 0`, so `1 + L` cannot wind around the origin any more.
pub const TAIL_LOOP_GAIN: f64 = 0.5;
/// A winding number must be this close to an integer, else the grid failed.
pub const WINDING_INTEGER_TOL: f64 = 1e-3;
/// Highest frequency the contour is allowed to reach, rad/s.
pub const OMEGA_CEILING: f64 = 1e9;
/// Relative precision of a gain crossing (bisection on log|L|).
pub const CROSSING_REL_TOL: f64 = 1e-13;
/// Step of the outward scan for the model-delay range, s.
pub const MODEL_DELAY_SCAN_STEP: f64 = 0.02;
/// The model-delay scan stops this far above the design's T2, s (relative to max(1, T1)).
pub const MODEL_DELAY_SCAN_SPAN: f64 = 3.0;
/// Precision of the bisection on the edges of the model-delay range, s.
pub const MODEL_DELAY_TOL: f64 = 1e-6;
/// Step of the outward scan for the true-delay range of a Smith design, s.
pub const TRUE_DELAY_SCAN_STEP: f64 = 0.02;
/// The true-delay scan stops this far above the design's T1, s (relative to max(1, T1)).
pub const TRUE_DELAY_SCAN_SPAN: f64 = 3.0;
/// Precision of the bisection on the edges of the true-delay range, s.
pub const TRUE_DELAY_TOL: f64 = 1e-6;
/// The most points the linear part of one Nyquist grid may have (the part
/// that resolves the delays: `ω_tail·τ/DELAY_PHASE_STEP` points).
///
/// Where the value comes from: time and memory. A contour point costs 0.1 µs
/// (90–140 ns measured on the paper's loops, subdivisions included), so one
/// test at the limit takes about 0.15 s and its grid 8 MiB; `analyze` runs
/// two per design (stability and the gain crossings). The paper's loops need
/// about 2500 points; the limit is τ·ω_tail ≈ 52 000 rad, about 2600 s of
/// delay for the paper's plant (its contour ends at ω_tail ≈ 20 rad/s). (A
/// 1e6 s delay asked for gigabytes here.)
pub const MAX_NYQUIST_GRID_POINTS: usize = 1 << 20;
/// The most contour points the model-delay scan of a Smith design may cost
/// in all: its stability tests times the points of the largest one.
///
/// Where the value comes from: time, as [`MAX_NYQUIST_GRID_POINTS`]. The
/// scan tests T2 every [`MODEL_DELAY_SCAN_STEP`] from the design's T2 down to
/// 0 and up by [`MODEL_DELAY_SCAN_SPAN`]·max(1, T1), and each test's grid
/// grows with the delay, so a full scan costs the square of the delay: at
/// 2^26 ≈ 6.7e7 points and 0.1 µs a point, about 8 s (the scan stops at the
/// first unstable T2 either way, so most designs take far less). The paper's
/// Smith designs bound at about 5e6 points and take 80 ms; T1 = T2 = 10 s on
/// the paper's plant bounds at 3.5e7 (measured 1.2 s); 30 s would bound at
/// 3e8 and is refused. (A 9000 s Smith delay took minutes.)
pub const MAX_MODEL_DELAY_SCAN_POINTS: usize = 1 << 26;
/// The most contour points the true-delay scan of a Smith design may cost in
/// all, for the same reason and at the same value as
/// [`MAX_MODEL_DELAY_SCAN_POINTS`]: the scan tests T1 every
/// [`TRUE_DELAY_SCAN_STEP`] from the design's T1 down to 0 and up by
/// [`TRUE_DELAY_SCAN_SPAN`]·max(1, T1), each grid growing with T1 (the
/// paper's Smith designs bound at about 4e6 points).
pub const MAX_TRUE_DELAY_SCAN_POINTS: usize = 1 << 26;

/// What can go wrong in an exact test.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum NyquistError {
    /// The rational part must be strictly proper (a retarded loop).
    #[error("the loop's rational part must be strictly proper (relative degree {0} < 1)")]
    NotStrictlyProper(i64),
    /// Coefficients or delays are not finite, or a delay is negative.
    #[error("the loop has a non-finite coefficient or a negative/non-finite delay")]
    NotFinite,
    /// The Nyquist curve passes through the origin (marginal stability).
    #[error("1 + L(s) vanishes on the imaginary axis near ω = {0} rad/s (marginally stable)")]
    OnAxis(f64),
    /// The loop gain does not fall below the tail bound before the ceiling.
    #[error("the loop gain does not roll off below {TAIL_LOOP_GAIN} before {OMEGA_CEILING} rad/s")]
    NoRollOff,
    /// The winding number was not close to an integer.
    #[error("the Nyquist winding number {0} is not an integer: frequency grid too coarse")]
    Winding(f64),
    /// The delay is too long for the grid to resolve within its limit.
    #[error(
        "the Nyquist grid for a delay of {delay:?} s up to ω = {omega_tail:.4} rad/s needs {points:.3e} points, above the limit of {max} (MAX_NYQUIST_GRID_POINTS)"
    )]
    GridTooLarge {
        /// The longest delay of the loop, s.
        delay: f64,
        /// Where the contour ends, rad/s.
        omega_tail: f64,
        /// The points its linear part would need.
        points: f64,
        /// [`MAX_NYQUIST_GRID_POINTS`].
        max: usize,
    },
    /// A delay-range scan (model delay T2 or true delay T1) would cost more than its limit.
    #[error(
        "the {what} scan ({symbol} from 0 to {t_max:?} s in {step} s steps) needs {tests} stability tests of up to {points_per_test} contour points each ({total:.3e} in all), above the limit of {max} ({limit})"
    )]
    ScanTooLong {
        /// Which scan: "model-delay" or "true-delay".
        what: &'static str,
        /// The delay scanned: "T2" or "T1".
        symbol: &'static str,
        /// The largest delay scanned, s.
        t_max: f64,
        /// The scan's step, s.
        step: f64,
        /// The stability tests of a full scan.
        tests: usize,
        /// The grid points of the test at `t_max`.
        points_per_test: usize,
        /// `tests·points_per_test`.
        total: f64,
        /// The limit.
        max: usize,
        /// The limit's name.
        limit: &'static str,
    },
}

impl NyquistError {
    /// True when the design's values are at fault (exit status 2): a delay
    /// beyond a grid's or the scan's limit. The other errors are numerical.
    pub fn is_invalid_input(&self) -> bool {
        matches!(
            self,
            NyquistError::GridTooLarge { .. } | NyquistError::ScanTooLong { .. }
        )
    }
}

/// One term `c·e^(−s·τ)` of the loop's exponential polynomial.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct DelayTerm {
    /// Coefficient c.
    pub coeff: f64,
    /// Delay τ, s.
    pub delay: f64,
    /// True when the term goes through the real process (gets any extra plant delay).
    pub through_plant: bool,
}

/// A loop `L(s) = R(s)·Σ cₖ·e^(−s·τₖ)`.
#[derive(Clone, Debug, PartialEq)]
pub struct DelayLoop {
    /// The rational part R (e.g. G0·C0).
    pub rational: Rational,
    /// The exponential polynomial's terms.
    pub terms: Vec<DelayTerm>,
}

/// The result of the Nyquist test.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct NyquistReport {
    /// No closed-loop zero of 1 + L in the closed right half plane.
    pub stable: bool,
    /// P: poles of R in the open right half plane.
    pub open_loop_rhp_poles: usize,
    /// Poles of R on the imaginary axis (indented).
    pub axis_poles: usize,
    /// N: clockwise encirclements of the origin by 1 + L(jω).
    pub clockwise_encirclements: i64,
    /// Z = P + N: closed-loop zeros in the right half plane.
    pub unstable_roots: i64,
}

/// A stable interval of a delay around a design's value: the predictor's
/// model delay T2 ([`model_delay_range`]) or the true plant delay T1
/// ([`true_delay_range`]).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct DelayRange {
    /// Smallest stable delay, s.
    pub lo: f64,
    /// Largest stable delay, s.
    pub hi: f64,
    /// True when `lo` is 0 (the scan reached a delay of 0 still stable).
    pub lo_at_zero: bool,
    /// True when `hi` is the end of the scan, not an edge of instability:
    /// the interval is open above, the loop may tolerate longer delays.
    pub hi_at_scan_end: bool,
    /// Where the upward scan stops, s.
    pub scan_end: f64,
}

/// The stable interval of predictor delays T2 around the design's T2.
pub type ModelDelayRange = DelayRange;

impl DelayLoop {
    /// The plain loop `R(s)·e^(−s·delay)`.
    pub fn plain(rational: Rational, delay: f64) -> Self {
        DelayLoop {
            rational,
            terms: vec![DelayTerm {
                coeff: 1.0,
                delay,
                through_plant: true,
            }],
        }
    }

    /// The Smith predictor loop `L0(s)·(1 + e^(−s·T1) − e^(−s·T2))`: real delay
    /// T1, the predictor's model delay T2.
    pub fn smith(l0: Rational, t1: f64, t2: f64) -> Self {
        DelayLoop {
            rational: l0,
            terms: vec![
                DelayTerm {
                    coeff: 1.0,
                    delay: 0.0,
                    through_plant: false,
                },
                DelayTerm {
                    coeff: 1.0,
                    delay: t1,
                    through_plant: true,
                },
                DelayTerm {
                    coeff: -1.0,
                    delay: t2,
                    through_plant: false,
                },
            ],
        }
    }

    /// The real loop of a synthesis: the true process `B/A·e^(−sT)` with the
    /// controller, and for `smith` the predictor with the design's model delay.
    pub fn from_synthesis(syn: &Synthesis) -> Self {
        Self::from_synthesis_with_model_delay(syn, None)
    }

    /// As [`DelayLoop::from_synthesis`], with the Smith model delay replaced by `t2`.
    pub fn from_synthesis_with_model_delay(syn: &Synthesis, t2: Option<f64>) -> Self {
        let p = &syn.problem;
        let plant = Rational::new(p.plant.num.clone(), p.plant.den.clone());
        match p.scenario {
            Scenario::Smith { model_delay, .. } => DelayLoop::smith(
                syn.g0.mul(&syn.controller),
                p.plant.loop_delay(),
                t2.unwrap_or(model_delay),
            ),
            _ => DelayLoop::plain(plant.mul(&syn.controller), p.plant.loop_delay()),
        }
    }

    /// The same loop with `extra` seconds added to the real process delay.
    pub fn with_extra_delay(&self, extra: f64) -> Self {
        let mut l = self.clone();
        for t in &mut l.terms {
            if t.through_plant {
                t.delay += extra;
            }
        }
        l
    }

    /// E(s) = Σ cₖ·e^(−s·τₖ).
    fn exp_poly(&self, s: Complex64) -> Complex64 {
        self.terms
            .iter()
            .map(|t| t.coeff * (-s * t.delay).exp())
            .sum()
    }

    /// L(s).
    pub fn eval(&self, s: Complex64) -> Complex64 {
        self.rational.eval_c(s) * self.exp_poly(s)
    }

    /// `1 + L(s)` as `(den + num·E)/den`, evaluated without the division so it
    /// stays finite at the poles of R.
    fn return_difference(&self, s: Complex64) -> Complex64 {
        let n = self.rational.num.eval_c(s);
        let d = self.rational.den.eval_c(s);
        (d + n * self.exp_poly(s)) / d
    }

    /// The split `1 + L = A(s) + B(s)` into the part that does not go through
    /// the plant (A, with the 1) and the part that does (B): the real loop
    /// seen through the plant is `B/A`, its sensitivity `A/(A + B)`.
    pub fn split(&self, s: Complex64) -> (Complex64, Complex64) {
        let r = self.rational.eval_c(s);
        let mut a = Complex64::new(1.0, 0.0);
        let mut b = Complex64::new(0.0, 0.0);
        for t in &self.terms {
            let v = r * t.coeff * (-s * t.delay).exp();
            if t.through_plant {
                b += v;
            } else {
                a += v;
            }
        }
        (a, b)
    }

    pub(crate) fn check(&self) -> Result<(), NyquistError> {
        let r = &self.rational;
        if !r.num.is_finite() || !r.den.is_finite() || r.den.is_zero() {
            return Err(NyquistError::NotFinite);
        }
        if self
            .terms
            .iter()
            .any(|t| !t.coeff.is_finite() || !t.delay.is_finite() || t.delay < 0.0)
        {
            return Err(NyquistError::NotFinite);
        }
        if !r.num.is_zero() && r.relative_degree() < 1 {
            return Err(NyquistError::NotStrictlyProper(r.relative_degree()));
        }
        Ok(())
    }

    fn max_delay(&self) -> f64 {
        self.terms.iter().map(|t| t.delay).fold(0.0, f64::max)
    }

    /// An upper bound of |L(jω)|.
    pub(crate) fn gain_bound(&self, omega: f64) -> f64 {
        let c: f64 = self.terms.iter().map(|t| t.coeff.abs()).sum();
        c * self.rational.eval_jw(omega).norm()
    }

    /// Highest root magnitude of R, rad/s (at least 1).
    fn root_scale(&self) -> f64 {
        let num = if self.rational.num.degree() > 0 {
            self.rational.num.roots()
        } else {
            Vec::new()
        };
        self.rational
            .poles()
            .iter()
            .chain(num.iter())
            .map(|z| z.norm())
            .fold(1.0, f64::max)
    }

    /// The frequency beyond which |L| stays below [`TAIL_LOOP_GAIN`].
    fn tail_frequency(&self) -> Result<f64, NyquistError> {
        self.frequency_below(TAIL_LOOP_GAIN)
    }

    /// A frequency beyond which the bound `Σ|cₖ|·|R(jω)|` of |L| stays below `gain`.
    pub(crate) fn frequency_below(&self, gain: f64) -> Result<f64, NyquistError> {
        let mut w = 10.0 * self.root_scale();
        loop {
            // Beyond ten times every root magnitude, |R| falls monotonically.
            if self.gain_bound(w) < gain {
                return Ok(w);
            }
            w *= 2.0;
            if w > OMEGA_CEILING {
                return Err(NyquistError::NoRollOff);
            }
        }
    }

    /// The highest frequency whose grid stays within [`MAX_NYQUIST_GRID_POINTS`], rad/s
    /// (infinite without a delay).
    pub(crate) fn grid_frequency_limit(&self) -> f64 {
        let tau = self.max_delay();
        if tau <= 0.0 {
            return f64::INFINITY;
        }
        MAX_NYQUIST_GRID_POINTS as f64 * DELAY_PHASE_STEP / tau
    }

    /// The step and the number of points of the linear part of the grid
    /// on (0, ω_tail] (none without a delay), checked against
    /// [`MAX_NYQUIST_GRID_POINTS`] before anything is allocated.
    fn linear_part(&self, w_tail: f64) -> Result<Option<(f64, usize)>, NyquistError> {
        let tau = self.max_delay();
        if tau <= 0.0 {
            return Ok(None);
        }
        let step = DELAY_PHASE_STEP / tau;
        // In f64: a huge delay gives a huge count, not a wrapped one.
        let points = (w_tail / step).ceil();
        if points > MAX_NYQUIST_GRID_POINTS as f64 {
            return Err(NyquistError::GridTooLarge {
                delay: tau,
                omega_tail: w_tail,
                points,
                max: MAX_NYQUIST_GRID_POINTS,
            });
        }
        Ok(Some((step, points as usize)))
    }

    /// An upper bound of the points of the contour's base grid, without
    /// building it: the log part, the linear part (checked against
    /// [`MAX_NYQUIST_GRID_POINTS`]) and the points around every root that
    /// could be lightly damped.
    pub fn grid_points(&self) -> Result<usize, NyquistError> {
        self.check()?;
        let w_tail = self.tail_frequency()?;
        let linear = self.linear_part(w_tail)?.map_or(0, |(_, n)| n);
        let decades = (w_tail / OMEGA_LOW).log10().max(0.0);
        let log = (decades * LOG_POINTS_PER_DECADE).ceil() as usize + 1;
        let resonances = self.rational.poles().len() + self.rational.num.degree();
        Ok(log + linear + resonances * (2 * RESONANCE_POINTS_PER_SIDE + 1))
    }

    /// The base frequency grid on (0, ω_tail]: a log grid and, for the
    /// delays, a linear grid fine enough for e^(−jωτ) to turn slowly.
    pub(crate) fn base_grid(&self, w_tail: f64) -> Result<Vec<f64>, NyquistError> {
        let linear = self.linear_part(w_tail)?;
        let mut g = log_grid(OMEGA_LOW, w_tail, LOG_POINTS_PER_DECADE);
        if let Some((step, n)) = linear {
            g.extend((1..=n).map(|i| i as f64 * step));
        }
        // Lightly damped roots turn the phase by π within a few |Re r| of
        // Im r: resolve them, so neither a turn nor a pair of crossings hides
        // between two log points.
        let num_roots = if self.rational.num.degree() > 0 {
            self.rational.num.roots()
        } else {
            Vec::new()
        };
        for r in self.rational.poles().iter().chain(&num_roots) {
            if r.im > 0.0 && r.re.abs() < r.im {
                let half = RESONANCE_HALF_WIDTHS * r.re.abs();
                let n = 2 * RESONANCE_POINTS_PER_SIDE;
                g.extend((0..=n).map(|i| r.im - half + 2.0 * half * i as f64 / n as f64));
            }
        }
        g.retain(|w| *w > 0.0 && *w <= w_tail);
        g.sort_by(f64::total_cmp);
        g.dedup();
        Ok(g)
    }
}

/// The phase change of `f(path(t))` over consecutive parameters, subdividing
/// any step that turns more than [`MAX_ARG_STEP`].
fn arg_change<P, F>(path: P, f: &F, params: &[f64]) -> Result<f64, NyquistError>
where
    P: Fn(f64) -> Complex64,
    F: Fn(Complex64) -> Complex64,
{
    let mut total = 0.0;
    let mut prev = f(path(params[0]));
    for w in params.windows(2) {
        let next = f(path(w[1]));
        total += step_arg(&path, f, w[0], w[1], prev, next, 0)?;
        prev = next;
    }
    Ok(total)
}

fn step_arg<P, F>(
    path: &P,
    f: &F,
    t0: f64,
    t1: f64,
    f0: Complex64,
    f1: Complex64,
    depth: u32,
) -> Result<f64, NyquistError>
where
    P: Fn(f64) -> Complex64,
    F: Fn(Complex64) -> Complex64,
{
    let d = (f1 / f0).arg();
    if !d.is_finite() || f0.norm() == 0.0 {
        return Err(NyquistError::OnAxis(path(t0).im));
    }
    if d.abs() <= MAX_ARG_STEP {
        return Ok(d);
    }
    if depth >= MAX_SUBDIVISION_DEPTH {
        return Err(NyquistError::OnAxis(path(t0).im));
    }
    let tm = 0.5 * (t0 + t1);
    let fm = f(path(tm));
    Ok(step_arg(path, f, t0, tm, f0, fm, depth + 1)?
        + step_arg(path, f, tm, t1, fm, f1, depth + 1)?)
}

/// The Nyquist test of the loop with its exact delays.
pub fn nyquist(l: &DelayLoop) -> Result<NyquistReport, NyquistError> {
    l.check()?;
    let poles = l.rational.poles();
    let is_axis = |p: &Complex64| p.re.abs() <= AXIS_POLE_TOL * p.norm().max(1.0);
    let open_loop_rhp_poles = poles.iter().filter(|p| !is_axis(p) && p.re > 0.0).count();
    let axis_poles: Vec<Complex64> = poles.iter().copied().filter(is_axis).collect();
    // The distinct axis frequencies ≥ 0 to indent around.
    let mut indents: Vec<f64> = axis_poles
        .iter()
        .filter(|p| p.im >= -AXIS_POLE_TOL)
        .map(|p| p.im.abs())
        .collect();
    indents.sort_by(f64::total_cmp);
    indents.dedup_by(|a, b| (*a - *b).abs() <= AXIS_POLE_TOL * a.abs().max(1.0));

    let w_tail = l
        .tail_frequency()?
        .max(indents.last().map_or(0.0, |w| 2.0 * w + 1.0));
    let f = |s: Complex64| l.return_difference(s);
    let axis = |w: f64| Complex64::new(0.0, w);

    let mut total = 0.0;
    let mut w_start = 0.0;
    let grid = l.base_grid(w_tail)?;
    if indents.first().is_some_and(|w| *w == 0.0) {
        // Quarter circle s = ρ·e^(jθ), θ from 0 to π/2, around the pole at 0.
        let rho = INDENT_RADIUS;
        let arc = |th: f64| Complex64::from_polar(rho, th);
        total += arg_change(arc, &f, &angles(0.0, std::f64::consts::FRAC_PI_2))?;
        w_start = rho;
        indents.remove(0);
    }
    // The axis in segments between the indentations, semicircles between them.
    let mut lo = w_start;
    for wp in &indents {
        let rho = INDENT_RADIUS * wp.max(1.0);
        total += arg_change(axis, &f, &segment(&grid, lo, wp - rho))?;
        let arc = |th: f64| Complex64::new(0.0, *wp) + Complex64::from_polar(rho, th);
        let half = std::f64::consts::FRAC_PI_2;
        total += arg_change(arc, &f, &angles(-half, half))?;
        lo = wp + rho;
    }
    total += arg_change(axis, &f, &segment(&grid, lo, w_tail))?;
    // Tail: Re(1 + L) > 0 beyond ω_tail, so the rest is a principal-value step to 1.
    let f_tail = f(axis(w_tail));
    total += (Complex64::new(1.0, 0.0) / f_tail).arg();

    let winding = 2.0 * total / std::f64::consts::TAU; // counter-clockwise turns
    let rounded = winding.round();
    if (winding - rounded).abs() > WINDING_INTEGER_TOL {
        return Err(NyquistError::Winding(winding));
    }
    let clockwise = -(rounded as i64);
    let z = open_loop_rhp_poles as i64 + clockwise;
    Ok(NyquistReport {
        stable: z == 0,
        open_loop_rhp_poles,
        axis_poles: axis_poles.len(),
        clockwise_encirclements: clockwise,
        unstable_roots: z,
    })
}

/// Base points of an indentation arc from `from` to `to`, rad.
fn angles(from: f64, to: f64) -> Vec<f64> {
    const ARC_POINTS: usize = 16;
    (0..=ARC_POINTS)
        .map(|i| from + (to - from) * i as f64 / ARC_POINTS as f64)
        .collect()
}

/// The grid points strictly inside (lo, hi), with both ends.
fn segment(grid: &[f64], lo: f64, hi: f64) -> Vec<f64> {
    std::iter::once(lo)
        .chain(grid.iter().copied().filter(|w| *w > lo && *w < hi))
        .chain(std::iter::once(hi))
        .collect()
}

/// True when the loop is stable with its exact delays.
pub fn is_stable(l: &DelayLoop) -> Result<bool, NyquistError> {
    Ok(nyquist(l)?.stable)
}

/// A gain crossing of the plant path: `|B(jω)| = |A(jω)|`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct GainCrossing {
    /// ωᵢ, rad/s.
    pub omega: f64,
    /// PMᵢ in [0, 2π), rad: the extra phase lag that puts the loop on −1.
    pub phase_margin: f64,
    /// PMᵢ/ωᵢ, s.
    pub delay_margin: f64,
}

/// The gain crossings of the loop seen through the plant, `L_eff = B/A` where
/// `1 + L = A + B` and B holds the terms through the real process.
pub fn gain_crossings(l: &DelayLoop) -> Result<Vec<GainCrossing>, NyquistError> {
    l.check()?;
    let w_tail = l.tail_frequency()?;
    let grid = l.base_grid(w_tail)?;
    let h = |w: f64| {
        let (a, b) = l.split(Complex64::new(0.0, w));
        (b.norm() / a.norm()).ln()
    };
    let mut out = Vec::new();
    let mut prev = (grid[0], h(grid[0]));
    for &w in &grid[1..] {
        let hw = h(w);
        if prev.1.is_finite() && hw.is_finite() && (prev.1 > 0.0) != (hw > 0.0) {
            let wc = bisect(&h, prev.0, w);
            let (a, b) = l.split(Complex64::new(0.0, wc));
            let pm = ((b / a).arg() + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU);
            out.push(GainCrossing {
                omega: wc,
                phase_margin: pm,
                delay_margin: pm / wc,
            });
        }
        prev = (w, hw);
    }
    Ok(out)
}

/// Bisection for the sign change of `h` on `[lo, hi]`, to [`CROSSING_REL_TOL`]
/// (the gain crossings here, the phase crossings of [`crate::analysis::margins`]).
pub(crate) fn bisect<H: Fn(f64) -> f64>(h: &H, mut lo: f64, mut hi: f64) -> f64 {
    let s_lo = h(lo) > 0.0;
    while hi - lo > CROSSING_REL_TOL * hi {
        let m = 0.5 * (lo + hi);
        if (h(m) > 0.0) == s_lo {
            lo = m;
        } else {
            hi = m;
        }
    }
    0.5 * (lo + hi)
}

/// The delay margin, s: the largest extra process delay δ such that the loop
/// stays stable for every extra delay in [0, δ). It is the minimum of PMᵢ/ωᵢ
/// over *all* gain crossings; 0 when the loop is already unstable, infinite
/// when there is no crossing.
pub fn delay_margin(l: &DelayLoop) -> Result<f64, NyquistError> {
    if !is_stable(l)? {
        return Ok(0.0);
    }
    Ok(gain_crossings(l)?
        .iter()
        .map(|c| c.delay_margin)
        .fold(f64::INFINITY, f64::min))
}

/// The interval of Smith model delays T2 around `t2_design` for which the loop
/// with the real delay `t1` is stable: an outward scan by
/// [`MODEL_DELAY_SCAN_STEP`] then bisection. `None` when the design's own T2 is unstable.
/// The cost of a full scan is checked first, against
/// [`MAX_MODEL_DELAY_SCAN_POINTS`] ([`NyquistError::ScanTooLong`]).
pub fn model_delay_range(
    l0: &Rational,
    t1: f64,
    t2_design: f64,
) -> Result<Option<ModelDelayRange>, NyquistError> {
    let scan = Scan {
        what: "model-delay",
        symbol: "T2",
        step: MODEL_DELAY_SCAN_STEP,
        tol: MODEL_DELAY_TOL,
        span: MODEL_DELAY_SCAN_SPAN * t1.max(1.0),
        max: MAX_MODEL_DELAY_SCAN_POINTS,
        limit: "MAX_MODEL_DELAY_SCAN_POINTS",
    };
    scan.run(t2_design, |t2| DelayLoop::smith(l0.clone(), t1, t2))
}

/// The interval of true plant delays T1 around `t1_design` for which the
/// Smith loop with the predictor's model delay `t2` is stable (the plant's
/// delay drifts in practice, the model's does not): an outward scan by
/// [`TRUE_DELAY_SCAN_STEP`] down to 0 and up by
/// [`TRUE_DELAY_SCAN_SPAN`]·max(1, T1), each edge bisected to
/// [`TRUE_DELAY_TOL`] with the exact Nyquist test. `hi_at_scan_end` says the
/// upward scan reached its end still stable (an open end). `None` when the
/// design's own T1 is unstable. The cost of a full scan is checked first,
/// against [`MAX_TRUE_DELAY_SCAN_POINTS`] ([`NyquistError::ScanTooLong`]).
pub fn true_delay_range(
    l0: &Rational,
    t1_design: f64,
    t2: f64,
) -> Result<Option<DelayRange>, NyquistError> {
    let scan = Scan {
        what: "true-delay",
        symbol: "T1",
        step: TRUE_DELAY_SCAN_STEP,
        tol: TRUE_DELAY_TOL,
        span: TRUE_DELAY_SCAN_SPAN * t1_design.max(1.0),
        max: MAX_TRUE_DELAY_SCAN_POINTS,
        limit: "MAX_TRUE_DELAY_SCAN_POINTS",
    };
    scan.run(t1_design, |t1| DelayLoop::smith(l0.clone(), t1, t2))
}

/// An outward scan of one delay from a design's value: down to 0 and up by
/// `span`, by `step`, with the edges bisected to `tol`.
struct Scan {
    what: &'static str,
    symbol: &'static str,
    step: f64,
    tol: f64,
    span: f64,
    max: usize,
    limit: &'static str,
}

impl Scan {
    /// The stable interval of the delay around `design` for the loops `at(delay)`.
    fn run<F>(&self, design: f64, at: F) -> Result<Option<DelayRange>, NyquistError>
    where
        F: Fn(f64) -> DelayLoop,
    {
        let scan_end = design + self.span;
        self.cost(design, &at(scan_end))?;
        let stable = |d: f64| is_stable(&at(d));
        if !stable(design)? {
            return Ok(None);
        }
        let edge = |dir: f64, limit: f64| -> Result<(f64, bool), NyquistError> {
            let mut good = design;
            loop {
                let next = good + dir * self.step;
                if (dir < 0.0 && next <= limit) || (dir > 0.0 && next >= limit) {
                    if stable(limit)? {
                        return Ok((limit, true));
                    }
                    return bisect_edge(&stable, good, limit, self.tol).map(|e| (e, false));
                }
                if !stable(next)? {
                    return bisect_edge(&stable, good, next, self.tol).map(|e| (e, false));
                }
                good = next;
            }
        };
        let (lo, lo_at_zero) = edge(-1.0, 0.0)?;
        let (hi, hi_at_scan_end) = edge(1.0, scan_end)?;
        Ok(Some(DelayRange {
            lo,
            hi,
            lo_at_zero,
            hi_at_scan_end,
            scan_end,
        }))
    }

    /// The contour points of a full scan (every step down to 0 and up to
    /// `design + span`, both edges bisected), checked against the scan's
    /// limit: the test at the largest delay, `top`, has the largest grid, so
    /// it bounds every test's.
    fn cost(&self, design: f64, top: &DelayLoop) -> Result<f64, NyquistError> {
        let t_max = design + self.span;
        let steps = |length: f64| (length / self.step).ceil();
        let bisections = (self.step / self.tol).log2().ceil();
        let tests_f = 1.0 + steps(design) + steps(self.span) + 2.0 * bisections;
        let points_per_test = top.grid_points()?;
        let total = tests_f * points_per_test as f64;
        if total > self.max as f64 {
            return Err(NyquistError::ScanTooLong {
                what: self.what,
                symbol: self.symbol,
                t_max,
                step: self.step,
                tests: tests_f as usize,
                points_per_test,
                total,
                max: self.max,
                limit: self.limit,
            });
        }
        Ok(total)
    }
}

fn bisect_edge<S>(stable: &S, mut good: f64, mut bad: f64, tol: f64) -> Result<f64, NyquistError>
where
    S: Fn(f64) -> Result<bool, NyquistError>,
{
    while (bad - good).abs() > tol {
        let m = 0.5 * (good + bad);
        if stable(m)? {
            good = m;
        } else {
            bad = m;
        }
    }
    Ok(good)
}
