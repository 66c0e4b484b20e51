//! Discretisation of C0(s) and of the Smith model G0(s), and the check of the
//! sampled loop with the true delay.
//!
//! A discrete transfer function is kept as zeros, poles and gain in z
//! ([`ZTf`]), because every map used here sends a continuous root to a
//! discrete root on its own: Tustin `z = (c + s)/(c − s)`, ZOH and matched
//! `z = e^(s·ts)`. The integrator `s = 0` goes to `z = 1` *exactly* under all
//! three (`(c + 0)/(c − 0) = 1`, `e^0 = 1`), which the fixed-point path then
//! keeps exact.
//!
//! For the Smith predictor, with the model delay `T2 = (d + f)·ts`:
//! - `ŷ = G0(z)·u`, the ZOH-exact, strictly proper model of B/A;
//! - `ŷ_d = z^(−(d+1))·H_f(z)·u`, the ZOH-exact model of `B/A·e^(−s·T2)`:
//!   `H_f` is the modified z-transform, with one numerator term more than
//!   `G0` when `f > 0`; for an integer delay `H_f = z·G0` and `ŷ_d[k] = ŷ[k−d]`.
//!
//! The fraction is never rounded: it is kept unless `T2/ts` is an integer
//! within [`DELAY_INTEGER_TOL`](crate::sim::plant::DELAY_INTEGER_TOL).

use num_complex::Complex64;
use serde::Serialize;

use controller_core::coefficients::MAX_DELAY_SAMPLES;

use crate::design::{Design, Method, Scenario};
use crate::model::poly::Poly;
use crate::model::rational::Rational;
use crate::sim::plant::{PlantError, SampleDelay, SampledModel};
use crate::synthesis::Synthesis;

/// A root within this distance of the imaginary axis' origin is treated as an
/// exact integrator / differentiator by the matched map's gain rule (roots of
/// `Aq = s` come out of the synthesis exactly 0; this only guards rounding).
const ORIGIN_ROOT_TOL: f64 = 1e-12;

/// The contour radius of the discrete Nyquist test, `1 + ε`: roots on the unit
/// circle (the integrator at z = 1) lie inside it, and a closed-loop root
/// would have to be within ε outside the circle to be missed. ε = 1e-9 keeps
/// `ρ^(−N)` ≈ 1 for millions of samples of delay.
pub const NYQUIST_RADIUS: f64 = 1.0 + 1e-9;

/// Largest change of arg(1 + L) accepted between neighbouring contour points
/// before the interval is bisected (well below π, so no winding is missed).
const MAX_ARG_STEP: f64 = 0.5;

/// Bisection depth limit per initial interval; 2^−60 of an interval is far
/// below f64 resolution in θ, so hitting it means 1 + L vanishes on the contour.
const MAX_BISECTIONS: u32 = 60;

/// Initial contour points per sample of delay (the phase of `z^(−N)` turns by
/// `N·Δθ` between points).
const POINTS_PER_DELAY_SAMPLE: usize = 8;

/// Minimum initial contour points over `[0, π]`.
const MIN_CONTOUR_POINTS: usize = 4096;

/// The most initial contour points the discrete Nyquist test may start from
/// (8 per sample of the loop's longest delay).
///
/// Where the value comes from: time. A contour point costs about 0.2 µs
/// (measured: 2.1e6 points, a 262 000-sample delay, in 0.4 s), and code
/// generation runs the test twice (the exact and the quantised law), so the
/// limit, 2^23 ≈ 8.4e6 points, costs about 3.5 s; it allows a true delay of
/// about 1.05e6 samples (17 min at ts = 1 ms, 14.5 h at 50 ms). The paper's
/// designs need the minimum, 4096.
pub const MAX_CONTOUR_POINTS: usize = 1 << 23;

/// Delay-line entries kept free, below controller-core's capacity, for the
/// taps of the fractional-delay FIR filter the true-delay issue adds to the
/// Smith predictor's delay line.
///
/// Where the value comes from: a margin, not a measurement. Fractional-delay
/// FIR filters (Lagrange, windowed sinc) typically take from 4 to 32 taps; 64
/// covers twice the longer end for 0.1 % of the capacity, so the sets this
/// release writes keep fitting when the filter arrives.
pub const FIR_TAP_RESERVE: u32 = 64;

/// The longest delay line a deployed Smith model may use, entries:
/// controller-core's [`MAX_DELAY_SAMPLES`] (60 000) less [`FIR_TAP_RESERVE`].
pub const MAX_DEPLOY_DELAY_LINE: u32 = MAX_DELAY_SAMPLES - FIR_TAP_RESERVE;

/// A whole count held in an f64, for a message: digits up to 10¹⁵, an
/// exponent beyond.
fn count(x: f64) -> String {
    /// Below this, an f64 count prints exactly as an integer.
    const EXACT_DIGITS_LIMIT: f64 = 1e15;
    if x.abs() < EXACT_DIGITS_LIMIT {
        format!("{x:.0}")
    } else {
        format!("{x:.3e}")
    }
}

/// A problem discretising a design.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DiscretiseError {
    /// Building a sampled model failed.
    #[error(transparent)]
    Plant(#[from] PlantError),
    /// C0(s) is improper.
    #[error("controller C0(s) is improper: deg num = {num} > deg den = {den}")]
    ImproperController {
        /// Numerator degree.
        num: usize,
        /// Denominator degree.
        den: usize,
    },
    /// A prewarp frequency that is not in `(0, π/ts)`.
    #[error("prewarp = {prewarp} rad/s must be in (0, π/ts) = (0, {limit})")]
    Prewarp {
        /// The value given.
        prewarp: f64,
        /// π/ts.
        limit: f64,
    },
    /// A Tustin pole or zero at `s = c` maps to infinity.
    #[error("a root of C0(s) at s = {0} rad/s maps to z = ∞ under Tustin")]
    TustinSingular(f64),
    /// The matched map's gain cannot be fixed (the DC-matching product is zero or infinite).
    #[error("matched discretisation: the low-frequency gain cannot be matched")]
    MatchedGain,
    /// The Nyquist contour passes through −1 (a closed-loop root on the unit circle).
    #[error("discrete Nyquist: 1 + L(z) vanishes on the unit circle (θ = {theta})")]
    Marginal {
        /// Where, rad/sample.
        theta: f64,
    },
    /// The Smith model's delay line would not fit the runtime's.
    #[error(
        "the Smith model delay T2 = {model_delay:?} s at ts = {ts:?} s needs {} delay-line entries, above the limit of {max} (controller-core's MAX_DELAY_SAMPLES = {MAX_DELAY_SAMPLES} less FIR_TAP_RESERVE = {FIR_TAP_RESERVE} entries kept for the fractional-delay filter)",
        count(*needed)
    )]
    DelayLine {
        /// T2, s.
        model_delay: f64,
        /// The sample period, s.
        ts: f64,
        /// The entries T2/ts needs (`⌈T2/ts⌉`, `T2/ts` for a whole number of samples).
        needed: f64,
        /// [`MAX_DEPLOY_DELAY_LINE`].
        max: u32,
    },
    /// The discrete Nyquist test would need more contour points than its limit.
    #[error(
        "the discrete Nyquist test of a loop with {lag} samples of delay needs {points:.3e} contour points ({POINTS_PER_DELAY_SAMPLE} per sample), above the limit of {max} (MAX_CONTOUR_POINTS): the delay/ts ratio is too large"
    )]
    ContourTooLarge {
        /// The loop's longest delay, samples.
        lag: usize,
        /// The initial contour points it needs.
        points: f64,
        /// [`MAX_CONTOUR_POINTS`].
        max: usize,
    },
    /// The Smith model has a pole on or outside the unit circle (an
    /// integrating plant; an unstable one is refused by the synthesis).
    #[error(
        "the Smith model G0(z) of the plant has a pole at z = {re} + {im}j, on or outside the \
         unit circle (the plant integrates): the runtime realises ŷ = G0·u and its delayed copy \
         ŷ_d separately, so ŷ grows without bound under a load (Q31 saturates, f32 loses \
         precision) although ŷ − ŷ_d stays bounded, and this release cannot deploy a Smith \
         predictor around such a plant; use scenario = \"pade\" or \"neglect\" to deploy it \
         (analyze still evaluates the Smith design)"
    )]
    SmithModelNotStable {
        /// Real part of the pole.
        re: f64,
        /// Imaginary part.
        im: f64,
    },
    /// The sampled loop with the true delay is unstable.
    #[error(
        "the sampled loop with the true delay of {delay_samples} samples is unstable: {unstable} closed-loop pole(s) outside the unit circle"
    )]
    Unstable {
        /// The true delay in samples.
        delay_samples: f64,
        /// Closed-loop poles outside the unit circle.
        unstable: usize,
    },
}

/// A discrete transfer function `gain·Π(z − zᵢ)/Π(z − pⱼ)` (proper: no more
/// zeros than poles). Complex roots come in exact conjugate pairs.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ZTf {
    /// Zeros in z.
    #[serde(serialize_with = "serialize_roots")]
    pub zeros: Vec<Complex64>,
    /// Poles in z.
    #[serde(serialize_with = "serialize_roots")]
    pub poles: Vec<Complex64>,
    /// Gain (the leading-coefficient ratio).
    pub gain: f64,
}

impl ZTf {
    /// From numerator and denominator polynomials in z (lowest power first).
    pub fn from_polys(num: &Poly, den: &Poly) -> ZTf {
        ZTf {
            zeros: num.roots(),
            poles: den.roots(),
            gain: num.leading() / den.leading(),
        }
    }

    /// Evaluate at a complex z.
    pub fn eval(&self, z: Complex64) -> Complex64 {
        let n: Complex64 = self.zeros.iter().map(|&r| z - r).product();
        let d: Complex64 = self.poles.iter().map(|&r| z - r).product();
        n / d * self.gain
    }

    /// The frequency response at `θ` rad/sample (`z = e^(jθ)`).
    pub fn freq(&self, theta: f64) -> Complex64 {
        self.eval(Complex64::from_polar(1.0, theta))
    }

    /// The order (number of poles).
    pub fn order(&self) -> usize {
        self.poles.len()
    }

    /// Numerator and denominator in z, lowest power first.
    pub fn polys(&self) -> (Poly, Poly) {
        (
            Poly::from_roots(&self.zeros).scale(self.gain),
            Poly::from_roots(&self.poles),
        )
    }

    /// The difference-equation form `(b, a)` in powers of `z^(−1)`:
    /// `H = (b₀ + b₁z⁻¹ + …)/(1 + a₁z⁻¹ + …)`, `a[0] = 1`, `b.len() == a.len()`.
    pub fn difference_equation(&self) -> (Vec<f64>, Vec<f64>) {
        let (num, den) = self.polys();
        let n = self.order();
        let a: Vec<f64> = (0..=n).map(|i| den.coeff(n - i)).collect();
        let b: Vec<f64> = (0..=n).map(|i| num.coeff(n - i)).collect();
        (b, a)
    }

    /// The DC gain `H(1)` (infinite with a pole at z = 1).
    pub fn dc_gain(&self) -> Complex64 {
        self.eval(Complex64::new(1.0, 0.0))
    }
}

/// Roots as `[re, im]` pairs (num-complex is built without serde here).
pub fn serialize_roots<S: serde::Serializer>(roots: &[Complex64], s: S) -> Result<S::Ok, S::Error> {
    use serde::ser::SerializeSeq;
    let mut seq = s.serialize_seq(Some(roots.len()))?;
    for r in roots {
        seq.serialize_element(&[r.re, r.im])?;
    }
    seq.end()
}

/// A discrete transfer function behind a delay of `lag` samples: `z^(−lag)·tf`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Lagged {
    /// The rational part.
    pub tf: ZTf,
    /// Whole samples of delay.
    pub lag: usize,
    /// +1 or −1: the sign of this term in a sum.
    pub sign: f64,
}

impl Lagged {
    /// Evaluate at `z = ρ·e^(jθ)`.
    pub fn eval_polar(&self, rho: f64, theta: f64) -> Complex64 {
        let z = Complex64::from_polar(rho, theta);
        // z^(−lag) from the polar form, exact in phase for any lag.
        let shift = Complex64::from_polar(rho.powi(-(self.lag as i32)), -(self.lag as f64) * theta);
        self.tf.eval(z) * shift * self.sign
    }
}

/// Map roots one by one, keeping conjugate pairs exact: the root in the upper
/// half plane is mapped, its partner is the conjugate; real roots stay real.
fn map_roots(roots: &[Complex64], f: impl Fn(Complex64) -> Complex64) -> Vec<Complex64> {
    let mut out = Vec::with_capacity(roots.len());
    for &r in roots {
        if r.im == 0.0 {
            out.push(Complex64::new(f(r).re, 0.0));
        } else if r.im > 0.0 {
            let m = f(r);
            out.push(m);
            out.push(m.conj());
        }
    }
    out
}

/// `k` of `C(s) = k·Π(s − zᵢ)/Π(s − pⱼ)`.
fn zpk_gain(c: &Rational) -> f64 {
    c.num.leading() / c.den.leading()
}

/// The Tustin constant `c` of `s = c·(z − 1)/(z + 1)`: `2/ts`, or
/// `ω/tan(ω·ts/2)` prewarped at ω.
pub fn tustin_constant(ts: f64, prewarp: Option<f64>) -> Result<f64, DiscretiseError> {
    match prewarp {
        None => Ok(2.0 / ts),
        Some(w) => {
            let limit = std::f64::consts::PI / ts;
            if !(w.is_finite() && w > 0.0 && w < limit) {
                return Err(DiscretiseError::Prewarp { prewarp: w, limit });
            }
            Ok(w / (w * ts / 2.0).tan())
        }
    }
}

/// C0(s) → C0(z) by Tustin: each root `a` goes to `(c + a)/(c − a)`, the
/// excess poles bring zeros at `z = −1`, and the gain is `k·Π(c − zᵢ)/Π(c − pⱼ)`.
pub fn tustin(c0: &Rational, ts: f64, prewarp: Option<f64>) -> Result<ZTf, DiscretiseError> {
    let c = tustin_constant(ts, prewarp)?;
    let zs = c0.num.roots();
    let ps = c0.den.roots();
    if zs.len() > ps.len() {
        return Err(DiscretiseError::ImproperController {
            num: zs.len(),
            den: ps.len(),
        });
    }
    for r in zs.iter().chain(&ps) {
        if r.im == 0.0 && r.re == c {
            return Err(DiscretiseError::TustinSingular(c));
        }
    }
    let map = |a: Complex64| (c + a) / (c - a);
    let mut zeros = map_roots(&zs, map);
    zeros.extend(std::iter::repeat_n(
        Complex64::new(-1.0, 0.0),
        ps.len() - zs.len(),
    ));
    let poles = map_roots(&ps, map);
    let num: Complex64 = zs.iter().map(|&z| c - z).product();
    let den: Complex64 = ps.iter().map(|&p| c - p).product();
    Ok(ZTf {
        zeros,
        poles,
        gain: zpk_gain(c0) * (num / den).re,
    })
}

/// C0(s) → C0(z) by zero-order hold (exact for a piecewise-constant input):
/// poles `e^(p·ts)` (the integrator exactly at 1), zeros from the sampled
/// state-space model.
pub fn zoh(c0: &Rational, ts: f64) -> Result<ZTf, DiscretiseError> {
    let m = SampledModel::new(c0, 0.0, ts, "controller C0").map_err(|e| improper_or(e, c0))?;
    let (num, _den) = m.transfer();
    // G(z) = z^(−1)·num/den and num has no constant term: drop one power of z.
    let shifted = Poly::new(num.coeffs().iter().skip(1).copied().collect());
    let ps = c0.den.roots();
    Ok(ZTf {
        zeros: shifted.roots(),
        poles: map_roots(&ps, |p| (p * ts).exp()),
        gain: shifted.leading(),
    })
}

fn improper_or(e: PlantError, c0: &Rational) -> DiscretiseError {
    match e {
        PlantError::Improper { .. } => DiscretiseError::ImproperController {
            num: c0.num.degree(),
            den: c0.den.degree(),
        },
        other => DiscretiseError::Plant(other),
    }
}

/// C0(s) → C0(z) by matched pole-zero: every finite root `a` goes to
/// `e^(a·ts)`, every zero at infinity to `z = −1`, and the gain matches the
/// low-frequency behaviour `lim s^m·C0(s)` (m = integrators) with
/// `lim ((z−1)/ts)^m·C0(z)` at z = 1.
pub fn matched(c0: &Rational, ts: f64) -> Result<ZTf, DiscretiseError> {
    let zs = c0.num.roots();
    let ps = c0.den.roots();
    if zs.len() > ps.len() {
        return Err(DiscretiseError::ImproperController {
            num: zs.len(),
            den: ps.len(),
        });
    }
    let exp = |a: Complex64| (a * ts).exp();
    let mut zeros = map_roots(&zs, exp);
    zeros.extend(std::iter::repeat_n(
        Complex64::new(-1.0, 0.0),
        ps.len() - zs.len(),
    ));
    let poles = map_roots(&ps, exp);
    let at_origin = |r: &Complex64| r.norm() <= ORIGIN_ROOT_TOL;
    let m = ps.iter().filter(|r| at_origin(r)).count() as i32
        - zs.iter().filter(|r| at_origin(r)).count() as i32;
    let cont: Complex64 = zs
        .iter()
        .filter(|r| !at_origin(r))
        .map(|&r| -r)
        .product::<Complex64>()
        / ps.iter()
            .filter(|r| !at_origin(r))
            .map(|&r| -r)
            .product::<Complex64>()
        * zpk_gain(c0);
    let one = Complex64::new(1.0, 0.0);
    let disc: Complex64 = zeros
        .iter()
        .filter(|r| **r != one)
        .map(|&r| one - r)
        .product::<Complex64>()
        / poles
            .iter()
            .filter(|r| **r != one)
            .map(|&r| one - r)
            .product::<Complex64>()
        * ts.powi(-m);
    let gain = cont.re / disc.re;
    if !gain.is_finite() || gain == 0.0 {
        return Err(DiscretiseError::MatchedGain);
    }
    Ok(ZTf { zeros, poles, gain })
}

/// C0(s) → C0(z) by the method of a design's `[discrete]` section.
pub fn controller(c0: &Rational, design: &Design) -> Result<ZTf, DiscretiseError> {
    let d = &design.deploy.discrete;
    match d.method {
        Method::Tustin => tustin(c0, d.ts, d.prewarp),
        Method::Zoh => zoh(c0, d.ts),
        Method::Matched => matched(c0, d.ts),
    }
}

/// The Smith predictor's internal model, discretised ZOH-exactly.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SampledSmith {
    /// G0(z): ŷ = G0·u, strictly proper.
    pub g0: ZTf,
    /// H_f(z): ŷ_d = z^(−(d+1))·H_f·u, the modified z-transform of the
    /// fractional part (equal to z·G0 when the delay is whole samples).
    pub delayed: ZTf,
    /// d: whole samples of the model delay.
    pub delay_samples: usize,
    /// f: the fraction of a sample, `0 ≤ f < 1`.
    pub delay_fraction: f64,
    /// Entries the runtime's delay line needs: `d` for a whole-sample delay
    /// (it holds ŷ), `d + 1` for a fractional one (it holds u for the
    /// strictly proper `z⁻¹·H_f`), as controller-core's `delay_line_len`.
    pub capacity: usize,
}

impl SampledSmith {
    /// The ZOH-exact model of `g` with model delay `t2` at `ts`.
    pub fn new(g: &Rational, t2: f64, ts: f64) -> Result<SampledSmith, DiscretiseError> {
        let free = SampledModel::new(g, 0.0, ts, "Smith model B/A")?;
        if !g.num.is_zero() && g.num.degree() >= g.den.degree() {
            return Err(PlantError::NotStrictlyProper {
                what: "Smith model B/A",
                num: g.num.degree(),
                den: g.den.degree(),
            }
            .into());
        }
        let (num0, _) = free.transfer();
        // G0(z) = z^(−1)·num0/den0 with num0 = z·(C·adj·Γ): drop the z.
        let g0_num = Poly::new(num0.coeffs().iter().skip(1).copied().collect());
        let poles = map_roots(&g.den.roots(), |p| (p * ts).exp());
        let g0 = ZTf {
            zeros: g0_num.roots(),
            poles: poles.clone(),
            gain: g0_num.leading(),
        };
        let dm = SampledModel::new(g, t2, ts, "Smith model B/A")?;
        let (numd, _) = dm.transfer();
        let delayed = ZTf {
            zeros: numd.roots(),
            poles,
            gain: numd.leading(),
        };
        Ok(SampledSmith {
            g0,
            delayed,
            delay_samples: dm.delay.whole,
            delay_fraction: dm.delay.frac,
            capacity: if dm.delay.is_integer() {
                dm.delay.whole
            } else {
                dm.delay.whole + 1
            },
        })
    }

    /// `G0(z) − z^(−(d+1))·H_f(z)`: what the predictor adds to the plant.
    pub fn correction(&self) -> Vec<Lagged> {
        vec![
            Lagged {
                tf: self.g0.clone(),
                lag: 0,
                sign: 1.0,
            },
            Lagged {
                tf: self.delayed.clone(),
                lag: self.delay_samples + 1,
                sign: -1.0,
            },
        ]
    }
}

/// The ZOH-exact plant `B/A·e^(−s·T1)` as a lagged discrete term.
pub fn plant_term(design: &Design, t1: f64) -> Result<Lagged, DiscretiseError> {
    let g = Rational::new(
        design.problem.plant.num.clone(),
        design.problem.plant.den.clone(),
    );
    let m = SampledModel::new(&g, t1, design.deploy.discrete.ts, "plant B/A")?;
    let (num, den) = m.transfer();
    let poles = map_roots(&g.den.roots(), |p| (p * design.deploy.discrete.ts).exp());
    Ok(Lagged {
        tf: ZTf {
            zeros: num.roots(),
            poles,
            gain: num.leading() / den.leading(),
        },
        lag: m.delay.whole + 1,
        sign: 1.0,
    })
}

/// The outcome of the discrete Nyquist test.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct LoopCheck {
    /// Open-loop poles outside the contour.
    pub open_loop_unstable: usize,
    /// Counter-clockwise encirclements of −1 by L(z).
    pub encirclements: i64,
    /// Closed-loop poles outside the unit circle (`open_loop_unstable − encirclements`).
    pub closed_loop_unstable: i64,
    /// min over the unit circle of |1 + L| (= 1/‖S‖∞, the modulus margin).
    pub modulus_margin: f64,
    /// Where the minimum is, rad/sample.
    pub modulus_margin_theta: f64,
    /// Contour points evaluated.
    pub points: usize,
}

impl LoopCheck {
    /// True when no closed-loop pole lies outside the unit circle.
    pub fn stable(&self) -> bool {
        self.closed_loop_unstable == 0
    }
}

/// Distinct roots (within `tol`) of `roots` outside radius `rho`.
fn count_outside(roots: impl IntoIterator<Item = Complex64>, rho: f64) -> usize {
    /// Two poles closer than this are the same pole of a shared denominator.
    const SAME_POLE_TOL: f64 = 1e-9;
    let mut seen: Vec<Complex64> = Vec::new();
    for r in roots {
        if r.norm() > rho && !seen.iter().any(|s| (s - r).norm() <= SAME_POLE_TOL) {
            seen.push(r);
        }
    }
    seen.len()
}

/// The discrete Nyquist test of `1 + C(z)·Σ terms` on `|z| = ρ` (see
/// [`NYQUIST_RADIUS`]): the argument of `1 + L` is tracked over `θ ∈ [0, π]`
/// (conjugate symmetry gives the rest), bisecting wherever it turns by more
/// than `MAX_ARG_STEP` (0.5 rad), so thousands of samples of delay are resolved.
/// Poles shared by several terms (one plant denominator) are counted once.
pub fn sampled_nyquist(controller: &ZTf, terms: &[Lagged]) -> Result<LoopCheck, DiscretiseError> {
    let rho = NYQUIST_RADIUS;
    let open = count_outside(
        controller
            .poles
            .iter()
            .copied()
            .chain(terms.iter().flat_map(|t| t.tf.poles.iter().copied())),
        rho,
    );
    let f = |theta: f64| -> Complex64 {
        let z = Complex64::from_polar(rho, theta);
        let p: Complex64 = terms.iter().map(|t| t.eval_polar(rho, theta)).sum();
        Complex64::new(1.0, 0.0) + controller.eval(z) * p
    };
    let max_lag = terms.iter().map(|t| t.lag).max().unwrap_or(0);
    // In f64: the count is checked before anything is allocated or stepped.
    let wanted =
        POINTS_PER_DELAY_SAMPLE as f64 * (max_lag as f64 + controller.order() as f64 + 1.0);
    if wanted > MAX_CONTOUR_POINTS as f64 {
        return Err(DiscretiseError::ContourTooLarge {
            lag: max_lag,
            points: wanted,
            max: MAX_CONTOUR_POINTS,
        });
    }
    let n0 = MIN_CONTOUR_POINTS.max(POINTS_PER_DELAY_SAMPLE * (max_lag + controller.order() + 1));
    let pi = std::f64::consts::PI;
    let mut total = 0.0;
    let mut points = 1;
    let mut min = (f64::INFINITY, 0.0);
    let mut prev_theta = 0.0;
    let mut prev = f(0.0);
    let note = |v: Complex64, th: f64, min: &mut (f64, f64)| {
        if v.norm() < min.0 {
            *min = (v.norm(), th);
        }
    };
    note(prev, 0.0, &mut min);
    for i in 1..=n0 {
        let theta = pi * i as f64 / n0 as f64;
        let v = f(theta);
        // Bisect [prev_theta, theta] until every step turns by ≤ MAX_ARG_STEP.
        let mut stack = vec![(prev_theta, prev, theta, v, 0u32)];
        while let Some((t0, v0, t1, v1, depth)) = stack.pop() {
            let step = (v1 / v0).arg();
            if !step.is_finite() || v0.norm() == 0.0 || v1.norm() == 0.0 {
                return Err(DiscretiseError::Marginal { theta: t1 });
            }
            if step.abs() <= MAX_ARG_STEP {
                total += step;
                continue;
            }
            if depth >= MAX_BISECTIONS {
                return Err(DiscretiseError::Marginal { theta: t0 });
            }
            let tm = 0.5 * (t0 + t1);
            let vm = f(tm);
            points += 1;
            note(vm, tm, &mut min);
            // Push the right half first so the left half is summed first.
            stack.push((tm, vm, t1, v1, depth + 1));
            stack.push((t0, v0, tm, vm, depth + 1));
        }
        note(v, theta, &mut min);
        points += 1;
        prev_theta = theta;
        prev = v;
    }
    let encirclements = (total / pi).round() as i64;
    Ok(LoopCheck {
        open_loop_unstable: open,
        encirclements,
        closed_loop_unstable: open as i64 - encirclements,
        modulus_margin: min.0,
        modulus_margin_theta: min.1,
        points,
    })
}

/// The plant-side terms of the sampled loop with true delay `t1`: the plant,
/// plus the Smith correction when there is a model.
pub fn loop_terms(
    design: &Design,
    smith: Option<&SampledSmith>,
    t1: f64,
) -> Result<Vec<Lagged>, DiscretiseError> {
    let mut terms = vec![plant_term(design, t1)?];
    if let Some(m) = smith {
        terms.extend(m.correction());
    }
    Ok(terms)
}

/// The delay-line entries a Smith design's model delay needs at its ts,
/// checked against [`MAX_DEPLOY_DELAY_LINE`] (Ok(0) for the other scenarios):
/// `T2/ts` for a whole number of samples, `⌊T2/ts⌋ + 1` otherwise, as
/// controller-core's `delay_line_len`.
pub fn check_delay_line(design: &Design) -> Result<u32, DiscretiseError> {
    let Scenario::Smith { model_delay, .. } = design.problem.scenario else {
        return Ok(0);
    };
    let ts = design.deploy.discrete.ts;
    let needed = match SampleDelay::new(model_delay, ts) {
        Ok(d) if d.is_integer() => d.whole as f64,
        Ok(d) => d.whole as f64 + 1.0,
        // Beyond the sampled plant's own limit: still a delay-line problem.
        Err(PlantError::DelayTooLong { samples, .. }) => samples.floor() + 1.0,
        Err(e) => return Err(e.into()),
    };
    if needed > f64::from(MAX_DEPLOY_DELAY_LINE) {
        return Err(DiscretiseError::DelayLine {
            model_delay,
            ts,
            needed,
            max: MAX_DEPLOY_DELAY_LINE,
        });
    }
    Ok(needed as u32)
}

/// The discrete law of a design: C0(z), the Smith model, and the check of the
/// sampled loop with the true delay.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Discrete {
    /// Sample period, s.
    pub ts: f64,
    /// C0(z).
    pub controller: ZTf,
    /// The Smith model (scenario smith only).
    pub smith: Option<SampledSmith>,
    /// The true delay T1 in samples.
    pub true_delay_samples: f64,
    /// The discrete Nyquist test with the true delay.
    pub check: LoopCheck,
}

impl Discrete {
    /// Discretise `c0` for `design` and check the sampled loop with the
    /// design's true delay; an unstable sampled loop is an error. The Smith
    /// model's delay line is checked first, before anything is built
    /// ([`check_delay_line`]).
    pub fn new(design: &Design, c0: &Rational) -> Result<Discrete, DiscretiseError> {
        let ts = design.deploy.discrete.ts;
        check_delay_line(design)?;
        let controller = controller(c0, design)?;
        let smith = match design.problem.scenario {
            Scenario::Smith { model_delay, .. } => Some(SampledSmith::new(
                &Rational::new(
                    design.problem.plant.num.clone(),
                    design.problem.plant.den.clone(),
                ),
                model_delay,
                ts,
            )?),
            _ => None,
        };
        if let Some(p) = smith
            .as_ref()
            .and_then(|m| m.g0.poles.iter().find(|p| p.norm() >= 1.0))
        {
            return Err(DiscretiseError::SmithModelNotStable { re: p.re, im: p.im });
        }
        let t1 = design.problem.plant.loop_delay();
        let terms = loop_terms(design, smith.as_ref(), t1)?;
        let check = sampled_nyquist(&controller, &terms)?;
        let true_delay_samples = SampleDelay::new(t1, ts)?.samples();
        if !check.stable() {
            return Err(DiscretiseError::Unstable {
                delay_samples: true_delay_samples,
                unstable: check.closed_loop_unstable.max(0) as usize,
            });
        }
        Ok(Discrete {
            ts,
            controller,
            smith,
            true_delay_samples,
            check,
        })
    }

    /// [`Discrete::new`] for the controller of a synthesis of `design`.
    pub fn from_synthesis(design: &Design, s: &Synthesis) -> Result<Discrete, DiscretiseError> {
        Discrete::new(design, &s.controller)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn design_i_controller() -> Rational {
        // The note's check value for design (i).
        Rational::new(
            Poly::from_desc(&[1.0, 3.0, 2.0]).scale(0.156899),
            Poly::from_desc(&[1.0, 3.152733, 2.461738, 0.0]),
        )
    }

    #[test]
    fn the_integrator_lands_exactly_on_one() {
        let c = design_i_controller();
        for (name, tf) in [
            ("tustin", tustin(&c, 0.05, None).unwrap()),
            ("prewarped", tustin(&c, 0.05, Some(0.3)).unwrap()),
            ("zoh", zoh(&c, 0.05).unwrap()),
            ("matched", matched(&c, 0.05).unwrap()),
        ] {
            let ones = tf
                .poles
                .iter()
                .filter(|p| **p == Complex64::new(1.0, 0.0))
                .count();
            assert_eq!(ones, 1, "{name}: poles {:?}", tf.poles);
        }
    }

    #[test]
    fn tustin_matches_the_warped_frequency() {
        // C0(z) at e^(jωts) equals C0(s) at jω' with ω' = (2/ts)·tan(ωts/2).
        let c = design_i_controller();
        let ts = 0.05;
        let tf = tustin(&c, ts, None).unwrap();
        for w in [0.01, 0.3, 2.0, 20.0] {
            let wp = 2.0 / ts * (w * ts / 2.0).tan();
            let d = tf.freq(w * ts);
            let s = c.eval_jw(wp);
            assert!((d - s).norm() <= 1e-12 * s.norm(), "ω = {w}");
        }
    }

    #[test]
    fn prewarping_matches_the_response_at_the_prewarp_frequency() {
        let c = design_i_controller();
        let (ts, w0) = (0.05, 0.3);
        let tf = tustin(&c, ts, Some(w0)).unwrap();
        let d = tf.freq(w0 * ts);
        let s = c.eval_jw(w0);
        assert!((d - s).norm() <= 1e-12 * s.norm());
    }

    #[test]
    fn matched_keeps_the_low_frequency_gain() {
        // 1/(s+1): DC gain 1 must survive.
        let lag = Rational::new(Poly::from_desc(&[1.0]), Poly::from_desc(&[1.0, 1.0]));
        let tf = matched(&lag, 0.1).unwrap();
        assert!((tf.dc_gain().re - 1.0).abs() < 1e-14);
        assert!((tf.poles[0].re - (-0.1f64).exp()).abs() < 1e-16);
        // With the integrator: lim s·C0(s) = lim (z−1)/ts·C0(z) at z → 1.
        let c = design_i_controller();
        let ts = 0.05;
        let tf = matched(&c, ts).unwrap();
        // Both limits evaluated 1e-7 (1e-9) away from the pole: the neglected
        // first-order terms are ~1e-6 relative at most.
        let z = Complex64::new(1.0 + 1e-7, 0.0);
        let disc = tf.eval(z) * (z - 1.0) / ts;
        let s = Complex64::new(1e-9, 0.0);
        let cont = c.eval_c(s) * s;
        assert!(
            (disc - cont).norm() < 1e-5 * cont.norm(),
            "{disc} vs {cont}"
        );
    }

    #[test]
    fn zoh_matches_the_sampled_step_response() {
        // ZOH is exact for a step: compare with the continuous step response of
        // (s+1)/(s²+3s+2) = 1/(s+2): y(t) = (1 − e^(−2t))/2.
        let c = Rational::new(
            Poly::from_desc(&[1.0, 1.0]),
            Poly::from_desc(&[1.0, 3.0, 2.0]),
        );
        let ts = 0.1;
        let tf = zoh(&c, ts).unwrap();
        let (b, a) = tf.difference_equation();
        let n = a.len();
        let mut x = vec![0.0; n];
        let mut y = vec![0.0; n];
        for k in 0..40 {
            x.rotate_right(1);
            x[0] = 1.0;
            y.rotate_right(1);
            let mut acc = 0.0;
            for i in 0..n {
                acc += b[i] * x[i];
            }
            for i in 1..n {
                acc -= a[i] * y[i];
            }
            y[0] = acc;
            let t = k as f64 * ts;
            let exact = (1.0 - (-2.0 * t).exp()) / 2.0;
            assert!((acc - exact).abs() < 1e-12, "k = {k}");
        }
    }

    #[test]
    fn nyquist_agrees_with_the_roots_of_the_characteristic_polynomial() {
        // K·z^(−N)·(1−p)/(z−p) closed loop: z^N (z − p) + K(1 − p) has roots
        // computable directly for small N.
        let p = 0.9;
        for (k, n) in [(0.5, 3usize), (1.5, 3), (0.9, 10), (3.0, 1)] {
            let c = ZTf {
                zeros: vec![],
                poles: vec![],
                gain: k,
            };
            let term = Lagged {
                tf: ZTf {
                    zeros: vec![],
                    poles: vec![Complex64::new(p, 0.0)],
                    gain: 1.0 - p,
                },
                lag: n,
                sign: 1.0,
            };
            let chk = sampled_nyquist(&c, &[term]).unwrap();
            let mut coeffs = vec![0.0; n + 2];
            coeffs[n + 1] = 1.0;
            coeffs[n] = -p;
            coeffs[0] += k * (1.0 - p);
            let outside = Poly::new(coeffs)
                .roots()
                .iter()
                .filter(|r| r.norm() > 1.0)
                .count();
            assert_eq!(chk.closed_loop_unstable, outside as i64, "K = {k}, N = {n}");
        }
    }
}
