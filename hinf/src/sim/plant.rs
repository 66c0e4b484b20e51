//! The exact (ZOH) discrete plant B/A·e^(−sT) with C/A noise.
//!
//! [`DiscretePlant`] is the one plant model that both the in-process loop
//! ([`crate::sim::stepper`]) and the plant process step, so that the two runs agree bit
//! for bit. It is exact for a zero-order-hold input: the sampled output equals
//! the continuous plant's output at the sampling instants, for any true delay
//! `T1 = (N + f)·ts` (whole samples `N`, fraction `0 ≤ f < 1`).
//!
//! # Timing
//! Sample `k` is the instant `t = k·ts`. One period is:
//! 1. `y[k]` is read ([`DiscretePlant::output`]): the plant output at `k·ts`
//!    plus the measurement noise `n[k]`;
//! 2. `u[k]` is applied and held over `[k·ts, (k+1)·ts)`
//!    ([`DiscretePlant::step`], which returns `y[k+1]`).
//!
//! `y[k]` never depends on `u[k]` (the plant must be strictly proper), so a
//! controller may compute `u[k]` from `y[k]`.
//!
//! # The exact sampled model
//! With the plant input `w(t) = u(t) + d(t)` (d: load disturbance) and
//! `T1 = (N + f)·ts`, the delayed input over `[k·ts, (k+1)·ts)` is `w[k−N−1]`
//! for the first `f·ts` and `w[k−N]` for the rest. The state update is
//!
//! `x[k+1] = Φ·x[k] + Γ_prev·w[k−N−1] + Γ_now·w[k−N]`,
//!
//! `Φ = e^(A·ts)`, `Γ_now = Γ((1−f)·ts)`, `Γ_prev = e^(A·(1−f)·ts)·Γ(f·ts)`,
//! `Γ(h) = ∫₀ʰ e^(Aσ) dσ·B`, all from one matrix exponential of the augmented
//! matrix `[[A, B], [0, 0]]` each (the modified z-transform in state-space form).
//!
//! # Noise and load
//! - Noise: `e[k] ~ N(0, noise_std²)` from a seeded `Xoshiro256PlusPlus`
//!   (portable, so a seed gives the same sequence on every machine), drawn
//!   once per sample in order `k = 0, 1, …`, held over the sample and filtered
//!   by the ZOH-exact discretisation of `C/A` (`n[k] = Cₙ·xₙ[k] + Dₙ·e[k]`);
//!   without a `[noise]` polynomial, `C/A = 1` and `n[k] = e[k]`.
//! - Load: a step of `load_step` at the plant input (before the delay),
//!   sampled at the hold instants: `d[k] = load_step` once `k·ts ≥ load_time`.
//!
//! The plant starts at rest: zero state, zero input before `t = 0`.

use std::collections::VecDeque;

use nalgebra::{DMatrix, DVector};
use rand::SeedableRng;
use rand::rngs::Xoshiro256PlusPlus;
use rand_distr::{Distribution, Normal};

use crate::analysis::metrics::LoadStep;
use crate::design::Design;
use crate::model::poly::Poly;
use crate::model::rational::Rational;

/// The matrix type of the sampled models (Φ).
pub type Matrix = DMatrix<f64>;

/// A delay of `T/ts` samples within this of an integer is that integer (the
/// issue's tolerance: closer than this is rounding noise of `T/ts` in f64,
/// farther is a real fraction that the modified z-transform handles).
pub const DELAY_INTEGER_TOL: f64 = 1e-9;

/// The largest delay in samples accepted (the delay line is a heap ring; this
/// keeps a typo such as `ts = 1e-9` from asking for gigabytes).
pub const MAX_DELAY_SAMPLES: usize = 10_000_000;

/// A problem building a sampled model or a plant.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlantError {
    /// The sample period is not a positive finite number.
    #[error("sample period ts = {0} s must be finite and > 0")]
    SamplePeriod(f64),
    /// A delay that is negative or not finite.
    #[error("delay = {0} s must be finite and ≥ 0")]
    Delay(f64),
    /// The delay is more samples than [`MAX_DELAY_SAMPLES`].
    #[error("delay of {samples} samples exceeds the limit of {max}")]
    DelayTooLong {
        /// T/ts.
        samples: f64,
        /// [`MAX_DELAY_SAMPLES`].
        max: usize,
    },
    /// The transfer function is not strictly proper (`y[k]` would depend on `u[k]`).
    #[error("{what} must be strictly proper: deg num = {num} is not < deg den = {den}")]
    NotStrictlyProper {
        /// Which transfer function.
        what: &'static str,
        /// Numerator degree.
        num: usize,
        /// Denominator degree.
        den: usize,
    },
    /// The transfer function is improper (deg num > deg den).
    #[error("{what} must be proper: deg num = {num} > deg den = {den}")]
    Improper {
        /// Which transfer function.
        what: &'static str,
        /// Numerator degree.
        num: usize,
        /// Denominator degree.
        den: usize,
    },
    /// A zero denominator or non-finite coefficients.
    #[error("{what}: denominator is zero or a coefficient is not finite")]
    BadPolynomial {
        /// Which transfer function.
        what: &'static str,
    },
    /// A noise standard deviation that is negative or not finite.
    #[error("noise_std = {0} must be finite and ≥ 0")]
    NoiseStd(f64),
    /// A load step or time that is not finite.
    #[error("load step {step} at {time} s must be finite")]
    Load {
        /// Amplitude.
        step: f64,
        /// Time, s.
        time: f64,
    },
}

/// A delay `T = (whole + frac)·ts` split into samples.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SampleDelay {
    /// Whole samples `N`.
    pub whole: usize,
    /// The fraction `f`, `0 ≤ f < 1` (exactly 0 when `T/ts` is an integer
    /// within [`DELAY_INTEGER_TOL`]).
    pub frac: f64,
}

impl SampleDelay {
    /// Split `delay` (s) into samples of `ts`.
    pub fn new(delay: f64, ts: f64) -> Result<Self, PlantError> {
        check_ts(ts)?;
        if !delay.is_finite() || delay < 0.0 {
            return Err(PlantError::Delay(delay));
        }
        let samples = delay / ts;
        if samples > MAX_DELAY_SAMPLES as f64 {
            return Err(PlantError::DelayTooLong {
                samples,
                max: MAX_DELAY_SAMPLES,
            });
        }
        let nearest = samples.round();
        if (samples - nearest).abs() <= DELAY_INTEGER_TOL {
            return Ok(SampleDelay {
                whole: nearest as usize,
                frac: 0.0,
            });
        }
        let whole = samples.floor();
        Ok(SampleDelay {
            whole: whole as usize,
            frac: samples - whole,
        })
    }

    /// True when the delay is a whole number of samples.
    pub fn is_integer(&self) -> bool {
        self.frac == 0.0
    }

    /// The delay in samples, `N + f`.
    pub fn samples(&self) -> f64 {
        self.whole as f64 + self.frac
    }
}

fn check_ts(ts: f64) -> Result<(), PlantError> {
    if ts.is_finite() && ts > 0.0 {
        Ok(())
    } else {
        Err(PlantError::SamplePeriod(ts))
    }
}

/// A continuous state-space realisation `(A, B, C, D)` of a proper SISO
/// rational in controllable canonical form.
#[derive(Clone, Debug, PartialEq)]
pub struct ContinuousModel {
    /// State matrix.
    pub a: DMatrix<f64>,
    /// Input vector.
    pub b: DVector<f64>,
    /// Output row, stored as a column vector.
    pub c: DVector<f64>,
    /// Feedthrough.
    pub d: f64,
}

impl ContinuousModel {
    /// The controllable canonical realisation of a proper `g`.
    pub fn from_rational(g: &Rational, what: &'static str) -> Result<Self, PlantError> {
        if g.den.is_zero() || !g.den.is_finite() || !g.num.is_finite() {
            return Err(PlantError::BadPolynomial { what });
        }
        let n = g.den.degree();
        let m = g.num.degree();
        if !g.num.is_zero() && m > n {
            return Err(PlantError::Improper {
                what,
                num: m,
                den: n,
            });
        }
        let lead = g.den.leading();
        let den: Vec<f64> = (0..=n).map(|i| g.den.coeff(i) / lead).collect();
        let num: Vec<f64> = (0..=n).map(|i| g.num.coeff(i) / lead).collect();
        let d = num[n];
        let mut a = DMatrix::zeros(n, n);
        for i in 0..n.saturating_sub(1) {
            a[(i, i + 1)] = 1.0;
        }
        for j in 0..n {
            a[(n - 1, j)] = -den[j];
        }
        let mut b = DVector::zeros(n);
        if n > 0 {
            b[n - 1] = 1.0;
        }
        let c = DVector::from_iterator(n, (0..n).map(|j| num[j] - d * den[j]));
        Ok(ContinuousModel { a, b, c, d })
    }

    /// The state dimension.
    pub fn order(&self) -> usize {
        self.b.len()
    }

    /// `(e^(A·h), Γ(h) = ∫₀ʰ e^(Aσ)dσ·B)` from one exponential of the
    /// augmented matrix.
    pub fn hold(&self, h: f64) -> (DMatrix<f64>, DVector<f64>) {
        let n = self.order();
        let mut m = DMatrix::zeros(n + 1, n + 1);
        m.view_mut((0, 0), (n, n)).copy_from(&(&self.a * h));
        m.view_mut((0, n), (n, 1)).copy_from(&(&self.b * h));
        let e = m.exp();
        (
            e.view((0, 0), (n, n)).into_owned(),
            e.view((0, n), (n, 1)).column(0).into_owned(),
        )
    }
}

/// The ZOH-exact sampled model of `g·e^(−s·delay)` in state-space form (see
/// the module docs): `x[k+1] = Φx[k] + Γ_prev·w[k−N−1] + Γ_now·w[k−N]`,
/// `y[k] = C·x[k] + D·w[k−N]` (D is zero for a strictly proper `g`).
#[derive(Clone, Debug, PartialEq)]
pub struct SampledModel {
    /// Φ = e^(A·ts).
    pub phi: DMatrix<f64>,
    /// Γ_now: the input that is current at the end of the period.
    pub gamma_now: DVector<f64>,
    /// Γ_prev: the input still acting during the first `f·ts`.
    pub gamma_prev: DVector<f64>,
    /// Output row.
    pub c: DVector<f64>,
    /// Feedthrough of `g`.
    pub d: f64,
    /// The delay in samples.
    pub delay: SampleDelay,
    /// Sample period, s.
    pub ts: f64,
}

impl SampledModel {
    /// The ZOH-exact sampled model of `g·e^(−s·delay)` at `ts`.
    pub fn new(g: &Rational, delay: f64, ts: f64, what: &'static str) -> Result<Self, PlantError> {
        let sd = SampleDelay::new(delay, ts)?;
        let ss = ContinuousModel::from_rational(g, what)?;
        let f = sd.frac;
        let (phi, gamma) = ss.hold(ts);
        let (gamma_now, gamma_prev) = if f == 0.0 {
            (gamma, DVector::zeros(ss.order()))
        } else {
            let (phi_rest, gamma_rest) = ss.hold((1.0 - f) * ts);
            let (_, gamma_first) = ss.hold(f * ts);
            (gamma_rest, phi_rest * gamma_first)
        };
        Ok(SampledModel {
            phi,
            gamma_now,
            gamma_prev,
            c: ss.c,
            d: ss.d,
            delay: sd,
            ts,
        })
    }

    /// The state dimension.
    pub fn order(&self) -> usize {
        self.c.len()
    }

    /// The transfer function as `z^(−(N+1))·num(z)/den(z)` in z (polynomials
    /// lowest power first): `den = det(zI − Φ)`,
    /// `num = C·adj(zI − Φ)·(Γ_now·z + Γ_prev) + D·z·den` (Faddeev–LeVerrier;
    /// fine for the low orders of a plant model). `deg num ≤ deg den`.
    pub fn transfer(&self) -> (Poly, Poly) {
        let n = self.order();
        // adj(zI − Φ) = Σ_{k<n} z^(n−1−k)·M_k; det = Σ c_k z^(n−k).
        let mut mk = DMatrix::<f64>::identity(n, n);
        let mut char_c = vec![1.0];
        let mut adj_terms = Vec::with_capacity(n);
        for k in 1..=n {
            adj_terms.push(mk.clone());
            let am = &self.phi * &mk;
            let ck = -am.trace() / k as f64;
            char_c.push(ck);
            mk = am + DMatrix::identity(n, n) * ck;
        }
        // char_c[k] multiplies z^(n−k).
        let den = Poly::new(char_c.iter().rev().copied().collect());
        let mut num = vec![0.0; n + 2];
        for (k, m) in adj_terms.iter().enumerate() {
            let p = n - 1 - k; // power of z
            let cm = m.transpose() * &self.c; // (C·M_k)ᵀ
            num[p + 1] += cm.dot(&self.gamma_now);
            num[p] += cm.dot(&self.gamma_prev);
        }
        for (i, &c) in den.coeffs().iter().enumerate() {
            num[i + 1] += self.d * c;
        }
        (Poly::new(num), den)
    }
}

/// Values that replace the design's for one plant run.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PlantOverrides {
    /// The true delay T1, s (default: `plant.delay`).
    pub delay: Option<f64>,
    /// Noise standard deviation (default: `sim.noise_std`).
    pub noise_std: Option<f64>,
    /// Noise seed (default: `sim.seed`).
    pub seed: Option<u64>,
    /// Sample period, s (default: `discrete.ts`).
    pub ts: Option<f64>,
}

/// Everything that defines a [`DiscretePlant`].
#[derive(Clone, Debug, PartialEq)]
pub struct PlantSpec {
    /// B(s)/A(s), strictly proper.
    pub g: Rational,
    /// The true delay T1, s.
    pub delay: f64,
    /// Sample period, s.
    pub ts: f64,
    /// The noise colouring C/A (proper); `None` is white measurement noise.
    pub noise_filter: Option<Rational>,
    /// Standard deviation of `e[k]`.
    pub noise_std: f64,
    /// Noise seed.
    pub seed: u64,
    /// Load step at the plant input.
    pub load_step: f64,
    /// When the load step starts, s.
    pub load_time: f64,
}

impl PlantSpec {
    /// The spec of a design's plant, with overrides applied.
    pub fn from_design(design: &Design, o: &PlantOverrides) -> Self {
        PlantSpec {
            g: Rational::new(
                design.problem.plant.num.clone(),
                design.problem.plant.den.clone(),
            ),
            delay: o.delay.unwrap_or(design.problem.plant.delay),
            ts: o.ts.unwrap_or(design.deploy.discrete.ts),
            noise_filter: design
                .problem
                .noise
                .as_ref()
                .map(|c| Rational::new(c.clone(), design.problem.plant.den.clone())),
            noise_std: o.noise_std.unwrap_or(design.sim.noise_std),
            seed: o.seed.unwrap_or(design.sim.seed),
            load_step: design.sim.load_step,
            load_time: design.sim.load_time,
        }
    }
}

/// The C/A noise generator.
#[derive(Clone, Debug)]
struct Noise {
    rng: Xoshiro256PlusPlus,
    normal: Option<Normal<f64>>,
    filter: Option<SampledModel>,
    x: DVector<f64>,
}

impl Noise {
    /// Draw e[k] and return n[k] = Cₙxₙ[k] + Dₙe[k]; advance xₙ.
    fn next(&mut self) -> f64 {
        let e = match &self.normal {
            Some(n) => n.sample(&mut self.rng),
            None => return 0.0,
        };
        match &self.filter {
            None => e,
            Some(f) => {
                let n = f.c.dot(&self.x) + f.d * e;
                self.x = &f.phi * &self.x + &f.gamma_now * e;
                n
            }
        }
    }
}

/// The exact discrete plant `B/A·e^(−s·T1)` with noise and load (see the
/// module docs for the timing and the model).
///
/// ```
/// use hinf::sim::plant::{DiscretePlant, PlantSpec};
/// use hinf::model::poly::Poly;
/// use hinf::model::rational::Rational;
/// let spec = PlantSpec {
///     g: Rational::new(Poly::from_desc(&[1.0]), Poly::from_desc(&[1.0, 1.0])),
///     delay: 0.0, ts: 0.1, noise_filter: None, noise_std: 0.0, seed: 1,
///     load_step: 0.0, load_time: 0.0,
/// };
/// let mut p = DiscretePlant::new(&spec).unwrap();
/// assert_eq!(p.output(), 0.0);          // y[0]: at rest
/// let y1 = p.step(1.0);                 // u[0] = 1 held over [0, 0.1)
/// assert!((y1 - (1.0 - (-0.1f64).exp())).abs() < 1e-15);
/// ```
#[derive(Clone, Debug)]
pub struct DiscretePlant {
    model: SampledModel,
    x: DVector<f64>,
    /// w[k−N−1] … w[k−1] (front oldest).
    history: VecDeque<f64>,
    noise: Noise,
    load_step: f64,
    load_time: f64,
    k: u64,
    y: f64,
    /// n[k]: the measurement noise in `y`.
    n: f64,
}

impl DiscretePlant {
    /// The plant of a spec, at rest at `k = 0`.
    pub fn new(spec: &PlantSpec) -> Result<Self, PlantError> {
        let (m, n) = (spec.g.num.degree(), spec.g.den.degree());
        if !spec.g.num.is_zero() && m >= n {
            return Err(PlantError::NotStrictlyProper {
                what: "plant B/A",
                num: m,
                den: n,
            });
        }
        if !spec.noise_std.is_finite() || spec.noise_std < 0.0 {
            return Err(PlantError::NoiseStd(spec.noise_std));
        }
        if !spec.load_step.is_finite() || !spec.load_time.is_finite() {
            return Err(PlantError::Load {
                step: spec.load_step,
                time: spec.load_time,
            });
        }
        let model = SampledModel::new(&spec.g, spec.delay, spec.ts, "plant B/A")?;
        let filter = match &spec.noise_filter {
            Some(f) => Some(SampledModel::new(f, 0.0, spec.ts, "noise C/A")?),
            None => None,
        };
        let normal = if spec.noise_std > 0.0 {
            // Infallible for a finite std ≥ 0; mapped anyway rather than unwrapped.
            Some(
                Normal::new(0.0, spec.noise_std)
                    .map_err(|_| PlantError::NoiseStd(spec.noise_std))?,
            )
        } else {
            None
        };
        let nx = filter.as_ref().map_or(0, |f| f.order());
        let mut noise = Noise {
            rng: Xoshiro256PlusPlus::seed_from_u64(spec.seed),
            normal,
            filter,
            x: DVector::zeros(nx),
        };
        let history = VecDeque::from(vec![0.0; model.delay.whole + 1]);
        // At rest y[0] is the noise alone: n[0].
        let y = noise.next();
        Ok(DiscretePlant {
            x: DVector::zeros(model.order()),
            model,
            history,
            noise,
            load_step: spec.load_step,
            load_time: spec.load_time,
            k: 0,
            y,
            n: y,
        })
    }

    /// The plant of a design (with `[sim]` noise and load), with overrides.
    pub fn from_design(design: &Design, overrides: &PlantOverrides) -> Result<Self, PlantError> {
        DiscretePlant::new(&PlantSpec::from_design(design, overrides))
    }

    /// The current sample index k.
    pub fn k(&self) -> u64 {
        self.k
    }

    /// The current time `k·ts`, s.
    pub fn time(&self) -> f64 {
        self.k as f64 * self.model.ts
    }

    /// Sample period, s.
    pub fn ts(&self) -> f64 {
        self.model.ts
    }

    /// The load step this plant applies (`None` when its amplitude is 0).
    pub fn load(&self) -> Option<LoadStep> {
        LoadStep::new(self.load_step, self.load_time)
    }

    /// The true delay in samples.
    pub fn delay(&self) -> SampleDelay {
        self.model.delay
    }

    /// The sampled model (Φ, Γ, C).
    pub fn model(&self) -> &SampledModel {
        &self.model
    }

    /// `y[k]`: the measured output at the current sample (noise included).
    pub fn output(&self) -> f64 {
        self.y
    }

    /// Apply `u[k]` over `[k·ts, (k+1)·ts)`, advance to `k+1` and return `y[k+1]`.
    pub fn step(&mut self, u: f64) -> f64 {
        let d = self.load_now();
        self.history.push_back(u + d);
        // After the push: front = w[k−N−1], next = w[k−N].
        let w_prev = self.history[0];
        let w_now = self.history[1];
        self.history.pop_front();
        let m = &self.model;
        self.x = &m.phi * &self.x + &m.gamma_prev * w_prev + &m.gamma_now * w_now;
        self.k += 1;
        self.n = self.noise.next();
        self.y = m.c.dot(&self.x) + self.n;
        self.y
    }

    /// The load `d[k]` added to the input `u[k]` at the current sample:
    /// `load_step` once `k·ts ≥ load_time`, else 0.
    pub fn load_now(&self) -> f64 {
        if self.time() >= self.load_time {
            self.load_step
        } else {
            0.0
        }
    }

    /// The measurement noise `n[k], n[k+1], …` (`count` values) from the
    /// current sample on: the seeded, C/A-filtered sequence, all 0 without
    /// noise. It does not depend on the input, so a simulator outside this
    /// crate can take it as a table (`hinf plant --json`).
    pub fn noise_ahead(&self, count: usize) -> Vec<f64> {
        let mut noise = self.noise.clone();
        std::iter::once(self.n)
            .chain(std::iter::repeat_with(|| noise.next()))
            .take(count)
            .collect()
    }

    /// The inputs still to reach the plant, `w[k−N−1] … w[k−1]` (oldest
    /// first; `N` whole samples of delay), and the state `x[k]`.
    pub fn pending(&self) -> (Vec<f64>, Vec<f64>) {
        (
            self.history.iter().copied().collect(),
            self.x.iter().copied().collect(),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn first_order() -> Rational {
        Rational::new(Poly::from_desc(&[1.0]), Poly::from_desc(&[1.0, 1.0]))
    }

    #[test]
    fn integer_delay_within_tolerance_is_snapped() {
        let d = SampleDelay::new(3.0, 0.05).unwrap();
        assert_eq!(
            d,
            SampleDelay {
                whole: 60,
                frac: 0.0
            }
        );
        let d = SampleDelay::new(3.0125, 0.05).unwrap();
        assert_eq!(d.whole, 60);
        assert!((d.frac - 0.25).abs() < 1e-9);
    }

    #[test]
    fn fractional_delay_step_matches_closed_form() {
        // 1/(s+1)·e^(−0.25 s) at ts = 0.1: delay 2.5 samples. Unit step from k = 0:
        // y(t) = 1 − e^(−(t − 0.25)) for t ≥ 0.25.
        let spec = PlantSpec {
            g: first_order(),
            delay: 0.25,
            ts: 0.1,
            noise_filter: None,
            noise_std: 0.0,
            seed: 0,
            load_step: 0.0,
            load_time: 0.0,
        };
        let mut p = DiscretePlant::new(&spec).unwrap();
        for k in 1..50 {
            let y = p.step(1.0);
            let t = k as f64 * 0.1;
            let exact = if t >= 0.25 {
                1.0 - (-(t - 0.25f64)).exp()
            } else {
                0.0
            };
            assert!((y - exact).abs() < 1e-14, "k = {k}: {y} vs {exact}");
        }
    }

    #[test]
    fn transfer_matches_state_space_on_the_unit_circle() {
        let g = Rational::new(Poly::from_desc(&[2.0]), Poly::from_desc(&[1.0, 3.0, 2.0]));
        let m = SampledModel::new(&g, 0.37, 0.1, "g").unwrap();
        let (num, den) = m.transfer();
        let n = m.delay.whole;
        for th in [0.01, 0.3, 1.0, 2.5] {
            let z = num_complex::Complex64::from_polar(1.0, th);
            let tf = num.eval_c(z) / den.eval_c(z) * z.powi(-(n as i32 + 1));
            // Direct: z^(−N)·C(zI − Φ)^(−1)(Γ_now + Γ_prev z^(−1)).
            let k = m.order();
            let zi = DMatrix::<num_complex::Complex64>::identity(k, k) * z
                - m.phi.map(|v| num_complex::Complex64::new(v, 0.0));
            let rhs = (m.gamma_now.map(|v| v.into()) + m.gamma_prev.map(|v| v.into()) / z)
                as DVector<num_complex::Complex64>;
            let x = zi.lu().solve(&rhs).unwrap();
            let c: DVector<num_complex::Complex64> = m.c.map(|v| v.into());
            let direct = c.dot(&x) * z.powi(-(n as i32));
            assert!((tf - direct).norm() < 1e-12, "θ = {th}");
        }
    }

    #[test]
    fn seeded_noise_repeats() {
        let spec = PlantSpec {
            g: first_order(),
            delay: 0.0,
            ts: 0.1,
            noise_filter: Some(Rational::new(
                Poly::from_desc(&[1.0, 2.0]),
                Poly::from_desc(&[1.0, 1.0]),
            )),
            noise_std: 0.1,
            seed: 7,
            load_step: 0.5,
            load_time: 0.3,
        };
        let run = || {
            let mut p = DiscretePlant::new(&spec).unwrap();
            (0..20).map(|_| p.step(0.2)).collect::<Vec<_>>()
        };
        assert_eq!(run(), run());
    }

    #[test]
    fn the_noise_table_is_the_noise_the_plant_adds() {
        // At zero input the plant's output is 0, so y[k] is n[k] alone.
        let spec = PlantSpec {
            g: first_order(),
            delay: 0.3,
            ts: 0.1,
            noise_filter: Some(Rational::new(
                Poly::from_desc(&[1.0, 2.0]),
                Poly::from_desc(&[1.0, 1.0]),
            )),
            noise_std: 0.1,
            seed: 7,
            load_step: 0.0,
            load_time: 0.0,
        };
        let mut p = DiscretePlant::new(&spec).unwrap();
        let steps = 30;
        let table = p.noise_ahead(steps);
        let mut seen = vec![p.output()];
        seen.extend((1..steps).map(|_| p.step(0.0)));
        assert_eq!(table, seen);
        assert!(table.iter().any(|&n| n != 0.0));
    }

    #[test]
    fn biproper_plant_is_rejected() {
        let spec = PlantSpec {
            g: Rational::new(Poly::from_desc(&[1.0, 0.0]), Poly::from_desc(&[1.0, 1.0])),
            delay: 0.0,
            ts: 0.1,
            noise_filter: None,
            noise_std: 0.0,
            seed: 0,
            load_step: 0.0,
            load_time: 0.0,
        };
        assert!(matches!(
            DiscretePlant::new(&spec),
            Err(PlantError::NotStrictlyProper { .. })
        ));
    }
}
