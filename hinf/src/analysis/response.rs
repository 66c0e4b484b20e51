//! Frequency responses of a design: the whole controller and the real loop's
//! sensitivities, for `hinf response` and the design figures.
//!
//! # Conventions and units
//!
//! - ω in rad/s; responses are complex numbers (the controller) or
//!   magnitudes (factors, not dB).
//! - The **controller** is the whole law from the error `e = r − y` to `u`:
//!   `K = C0` for `neglect` and `pade`; for `smith` the predictor structure
//!   with the design's model delay T2 and model G0,
//!   `K = C0/(1 + C0·G0·(1 − e^(−jωT2)))`.
//! - The **plant** is the true process `P·e^(−jωT1)` (the design's `[plant]`
//!   with its delay), whatever model the synthesis used.
//! - `L = P·e^(−jωT1)·K`, `S = 1/(1 + L)`, `T = L/(1 + L) = 1 − S`,
//!   `M = K·S` (from the reference to u). These are the loop the exact
//!   Nyquist test decides ([`crate::analysis::delay_nyquist`]).
//! - The grid ([`FrequencyRange`]) is log spaced with both ends included.
//!   The deployed (discrete) law's response is
//!   [`crate::deploy::response`]'s.

use num_complex::Complex64;
use serde::Serialize;

use crate::design::Scenario;
use crate::model::rational::Rational;
use crate::synthesis::Synthesis;

/// The default lowest frequency of `hinf response`, rad/s.
pub const DEFAULT_FROM: f64 = 1e-4;
/// The default highest frequency of `hinf response`, rad/s.
pub const DEFAULT_TO: f64 = 1e4;
/// The default number of points: 100 per decade over the default 8 decades, both ends.
pub const DEFAULT_POINTS: usize = 801;
/// The most points a response may have.
///
/// Where the value comes from: output size. A CSV row of six shortest
/// round-trip f64 is about 120 bytes, so 10⁵ points are about 12 MB of text
/// (10⁴ points per decade over the default range), more than any plot or
/// check needs; the points cost 0.1–1 µs each to compute.
pub const MAX_RESPONSE_POINTS: usize = 100_000;

/// An invalid frequency range (the CLI's exit status 2).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ResponseError {
    /// A bound that is not a finite number.
    #[error("--{which} = {value} rad/s must be a finite frequency")]
    NotFinite {
        /// "from" or "to".
        which: &'static str,
        /// The value given.
        value: f64,
    },
    /// A bound that is not positive (the grid is logarithmic).
    #[error("--{which} = {value} rad/s must be > 0 (the grid is logarithmic)")]
    NotPositive {
        /// "from" or "to".
        which: &'static str,
        /// The value given.
        value: f64,
    },
    /// The range is empty.
    #[error("--from = {from} rad/s must be below --to = {to} rad/s")]
    Empty {
        /// The lower bound, rad/s.
        from: f64,
        /// The upper bound, rad/s.
        to: f64,
    },
    /// Too few or too many points.
    #[error(
        "--points = {points} must be between 2 and {max} (MAX_RESPONSE_POINTS); ask for a narrower range or fewer points"
    )]
    Points {
        /// The value given.
        points: usize,
        /// [`MAX_RESPONSE_POINTS`].
        max: usize,
    },
    /// A discrete response starting at or above the Nyquist frequency.
    #[error(
        "--from = {from} rad/s must be below the Nyquist frequency π/ts = {nyquist} rad/s of the deployed law (ts = {ts} s)"
    )]
    AboveNyquist {
        /// The lower bound, rad/s.
        from: f64,
        /// π/ts, rad/s.
        nyquist: f64,
        /// The sample period, s.
        ts: f64,
    },
}

/// A log-spaced frequency grid: `points` frequencies from `from` to `to`, both included.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct FrequencyRange {
    /// The lowest frequency, rad/s.
    pub from: f64,
    /// The highest frequency, rad/s.
    pub to: f64,
    /// The number of points.
    pub points: usize,
}

impl Default for FrequencyRange {
    fn default() -> Self {
        FrequencyRange {
            from: DEFAULT_FROM,
            to: DEFAULT_TO,
            points: DEFAULT_POINTS,
        }
    }
}

impl FrequencyRange {
    /// A checked range: finite, positive, `from < to`, 2 ≤ points ≤ [`MAX_RESPONSE_POINTS`].
    pub fn new(from: f64, to: f64, points: usize) -> Result<Self, ResponseError> {
        for (which, value) in [("from", from), ("to", to)] {
            if !value.is_finite() {
                return Err(ResponseError::NotFinite { which, value });
            }
            if value <= 0.0 {
                return Err(ResponseError::NotPositive { which, value });
            }
        }
        if from >= to {
            return Err(ResponseError::Empty { from, to });
        }
        if !(2..=MAX_RESPONSE_POINTS).contains(&points) {
            return Err(ResponseError::Points {
                points,
                max: MAX_RESPONSE_POINTS,
            });
        }
        Ok(FrequencyRange { from, to, points })
    }

    /// The same range ending at `min(to, π/ts)`: a discrete law's frequency
    /// axis stops at the Nyquist frequency. `from` must be below it.
    pub fn up_to_nyquist(&self, ts: f64) -> Result<Self, ResponseError> {
        let nyquist = std::f64::consts::PI / ts;
        if self.from >= nyquist {
            return Err(ResponseError::AboveNyquist {
                from: self.from,
                nyquist,
                ts,
            });
        }
        Ok(FrequencyRange {
            to: self.to.min(nyquist),
            ..*self
        })
    }

    /// The frequencies, rad/s: `10^(log10 from + i·(log10 to − log10 from)/(points − 1))`,
    /// the first exactly `from` and the last exactly `to` (whole decades come out exact).
    pub fn omegas(&self) -> Vec<f64> {
        let n = self.points.max(2);
        let (lo, hi) = (self.from.log10(), self.to.log10());
        (0..n)
            .map(|i| match i {
                0 => self.from,
                _ if i + 1 == n => self.to,
                _ => 10f64.powf(lo + (hi - lo) * i as f64 / (n - 1) as f64),
            })
            .collect()
    }
}

/// One point of a response: what `hinf response` prints.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct ResponsePoint {
    /// ω, rad/s.
    pub omega: f64,
    /// Re K(jω) (or of the deployed law at e^(jω·ts)).
    pub controller_re: f64,
    /// Im K.
    pub controller_im: f64,
    /// |S| with the true delay.
    pub s_abs: f64,
    /// |T|.
    pub t_abs: f64,
    /// |M| = |K·S|.
    pub m_abs: f64,
}

impl ResponsePoint {
    /// The point of a controller value `k` and a plant value `p` (the true plant, delay included).
    pub fn of(omega: f64, k: Complex64, p: Complex64) -> ResponsePoint {
        let l = p * k;
        let s = 1.0 / (1.0 + l);
        ResponsePoint {
            omega,
            controller_re: k.re,
            controller_im: k.im,
            s_abs: s.norm(),
            t_abs: (l * s).norm(),
            m_abs: (k * s).norm(),
        }
    }
}

/// The values of the real loop at one frequency.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LoopResponse {
    /// ω, rad/s.
    pub omega: f64,
    /// The whole controller K(jω).
    pub controller: Complex64,
    /// The true plant P(jω)·e^(−jωT1).
    pub plant: Complex64,
    /// L = P·e^(−jωT1)·K.
    pub loop_gain: Complex64,
    /// S = 1/(1 + L).
    pub s: Complex64,
    /// T = L/(1 + L).
    pub t: Complex64,
    /// M = K·S.
    pub m: Complex64,
}

/// The delay-free true process B/A.
fn process(syn: &Synthesis) -> Rational {
    let p = &syn.problem.plant;
    Rational::new(p.num.clone(), p.den.clone())
}

/// The whole controller from e to u at ω (see the module docs).
pub fn controller_at(syn: &Synthesis, omega: f64) -> Complex64 {
    let c0 = syn.controller.eval_jw(omega);
    match syn.problem.scenario {
        Scenario::Smith { model_delay, .. } => {
            let jw = Complex64::new(0.0, omega);
            let predictor = syn.g0.eval_jw(omega) * (1.0 - (-jw * model_delay).exp());
            c0 / (1.0 + c0 * predictor)
        }
        _ => c0,
    }
}

/// The true plant `P(jω)·e^(−jωT1)`.
pub fn plant_at(syn: &Synthesis, omega: f64) -> Complex64 {
    let jw = Complex64::new(0.0, omega);
    process(syn).eval_jw(omega) * (-jw * syn.problem.plant.loop_delay()).exp()
}

/// The real loop at ω.
pub fn loop_at(syn: &Synthesis, omega: f64) -> LoopResponse {
    let controller = controller_at(syn, omega);
    let plant = plant_at(syn, omega);
    let loop_gain = plant * controller;
    let s = 1.0 / (1.0 + loop_gain);
    LoopResponse {
        omega,
        controller,
        plant,
        loop_gain,
        s,
        t: loop_gain * s,
        m: controller * s,
    }
}

/// The continuous response of a design on a grid (what `hinf response` prints).
pub fn continuous_response(syn: &Synthesis, range: &FrequencyRange) -> Vec<ResponsePoint> {
    range
        .omegas()
        .into_iter()
        .map(|w| ResponsePoint::of(w, controller_at(syn, w), plant_at(syn, w)))
        .collect()
}

/// arg of `k·Π(s − zᵢ)/Π(s − pⱼ)` at s = jω as a continuous function of ω:
/// each root r adds arg(jω − r) = `atan2(ω − Im r, −Re r)`, taken in
/// (0, 2π) for a root in the right half plane (there `jω − r` passes left of
/// the origin, where atan2 jumps by 2π), so no unwrapping is needed.
pub fn rational_phase(r: &Rational, omega: f64) -> f64 {
    let root_phase = |roots: Vec<Complex64>| -> f64 {
        roots
            .iter()
            .map(|z| {
                let a = (omega - z.im).atan2(-z.re);
                if z.re > 0.0 {
                    a.rem_euclid(std::f64::consts::TAU)
                } else {
                    a
                }
            })
            .sum()
    };
    let zeros = if r.num.degree() > 0 {
        root_phase(r.num.roots())
    } else {
        0.0
    };
    let gain = r.num.leading() / r.den.leading();
    let sign = if gain < 0.0 {
        std::f64::consts::PI
    } else {
        0.0
    };
    sign + zeros - root_phase(r.den.roots())
}

/// The phase of L(jω) on an increasing grid, rad, continuous in ω: the
/// rational parts' phases exactly ([`rational_phase`]), the delay `−ωT1`
/// exactly, and for smith the predictor's `arg(1 + C0·G0·(1 − e^(−jωT2)))`
/// unwrapped along the grid (steps of more than π between two grid points
/// would be misread).
pub fn loop_phase(syn: &Synthesis, omegas: &[f64]) -> Vec<f64> {
    let p = process(syn);
    let t1 = syn.problem.plant.loop_delay();
    let predictor = |w: f64| -> Complex64 {
        match syn.problem.scenario {
            Scenario::Smith { model_delay, .. } => {
                let jw = Complex64::new(0.0, w);
                1.0 + syn.controller.eval_jw(w)
                    * syn.g0.eval_jw(w)
                    * (1.0 - (-jw * model_delay).exp())
            }
            _ => Complex64::new(1.0, 0.0),
        }
    };
    let mut unwrapped = 0.0;
    let mut prev: Option<Complex64> = None;
    omegas
        .iter()
        .map(|&w| {
            let a = predictor(w);
            unwrapped += match prev {
                Some(q) => (a / q).arg(),
                None => a.arg(),
            };
            prev = Some(a);
            rational_phase(&p, w) + rational_phase(&syn.controller, w) - w * t1 - unwrapped
        })
        .collect()
}
