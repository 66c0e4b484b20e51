//! The deployed law's frequency response, for `hinf response --discrete`.
//!
//! # Conventions and units
//!
//! - The law is the coefficient set's **f64 cascades**, what code generation
//!   writes and every runtime format is checked against: C0(z), and for a
//!   Smith set the model G0(z) and the model delay (`z^(−d)·G0` for a whole
//!   number of samples, `z^(−d)·D(z)` with the fractional-delay model D
//!   otherwise). Each cascade is evaluated from its sections' roots
//!   ([`sections::to_ztf`]), so the integrator stays exactly at z = 1.
//! - The whole controller from `e = r − y` to `u`, at `z = e^(jω·ts)`:
//!   `K = C0` for a plain set, `K = C0/(1 + C0·(G0 − z^(−d)·D))` for a Smith set,
//!   `K = M/(1 + Σ w_i·z^(−i) + z^(−N)·R)` for the exact law (C0 is then M).
//! - The plant is the sampled one the discrete Nyquist test of code
//!   generation uses ([`discretise::plant_term`]): the design's true process
//!   and delay T1, ZOH-exact. `S`, `T` and `M` are those of this sampled loop.
//! - ω in rad/s, from the range's `from` up to the Nyquist frequency π/ts.
//!
//! At low frequency the deployed response approaches the continuous one
//! ([`crate::analysis::response`]): Tustin maps ω to `(2/ts)·tan(ω·ts/2)`
//! (relative shift ≈ (ω·ts)²/12), ZOH adds a lag of about half a sample.

use controller_core::CoefficientSet;
use controller_core::coefficients::Cascade;
use num_complex::Complex64;

use crate::analysis::response::{FrequencyRange, ResponseError, ResponsePoint};
use crate::deploy::discretise::{self, DiscretiseError, Lagged, ZTf};
use crate::deploy::sections;
use crate::design::Design;

/// The deployed law of a set, as transfer functions in z.
#[derive(Clone, Debug, PartialEq)]
pub struct DeployedLaw {
    /// The sample period, s.
    pub ts: f64,
    /// C0(z), in physical units.
    pub controller: ZTf,
    /// The Smith predictor's correction `G0 − z^(−d)·D`, as two lagged terms.
    pub predictor: Option<[Lagged; 2]>,
    /// The exact law's feedback parts: Π's taps, R(z) and N (`controller` is then M(z)).
    pub exact: Option<(Vec<f64>, Lagged)>,
}

fn cascade_tf(c: &Cascade) -> ZTf {
    sections::to_ztf(&c.sections, c.gain)
}

impl DeployedLaw {
    /// The law of a coefficient set (its f64 cascades).
    pub fn of(set: &CoefficientSet) -> DeployedLaw {
        let predictor = set.smith.as_ref().map(|m| {
            let g0 = cascade_tf(&m.model);
            let delayed = m.delayed_model.as_ref().map_or(g0.clone(), cascade_tf);
            [
                Lagged {
                    tf: g0,
                    lag: 0,
                    sign: 1.0,
                },
                Lagged {
                    tf: delayed,
                    lag: m.delay_samples as usize,
                    sign: -1.0,
                },
            ]
        });
        let exact = set.exact.as_ref().map(|x| {
            (
                x.taps.to_vec(),
                Lagged {
                    tf: cascade_tf(&x.delayed_feedback),
                    lag: x.delay_samples as usize,
                    sign: 1.0,
                },
            )
        });
        DeployedLaw {
            ts: set.ts,
            controller: cascade_tf(&set.controller),
            predictor,
            exact,
        }
    }

    /// The whole controller from e to u at ω, rad/s (`z = e^(jω·ts)`).
    pub fn controller_at(&self, omega: f64) -> Complex64 {
        let theta = omega * self.ts;
        let c = self.controller.freq(theta);
        if let Some((taps, r)) = &self.exact {
            // K = M/(1 + Σ w_i z^(−i) + z^(−N)·R).
            let q = Complex64::from_polar(1.0, -theta);
            let fir = taps
                .iter()
                .rev()
                .fold(Complex64::new(0.0, 0.0), |acc, &w| acc * q + w);
            return c / (1.0 + fir + r.eval_polar(1.0, theta));
        }
        match &self.predictor {
            None => c,
            Some(terms) => {
                let p: Complex64 = terms.iter().map(|t| t.eval_polar(1.0, theta)).sum();
                c / (1.0 + c * p)
            }
        }
    }
}

/// The sampled true plant of a design (ZOH-exact, with its delay T1) at the
/// design's sample period.
pub fn sampled_plant(design: &Design) -> Result<Lagged, DiscretiseError> {
    discretise::plant_term(design, design.problem.plant.loop_delay())
}

/// What can stop a deployed response.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DeployedResponseError {
    /// The frequency range is invalid for the set (e.g. starts above π/ts).
    #[error(transparent)]
    Range(#[from] ResponseError),
    /// The design's plant cannot be sampled at the set's period.
    #[error("sampled plant: {0}")]
    Plant(#[from] DiscretiseError),
}

/// The deployed law's response on `range` cut at the Nyquist frequency π/ts
/// (see the module docs): the controller and |S|, |T|, |M| of the sampled
/// loop with the true delay. `design` is the design the set was generated
/// from (its plant and delay).
pub fn discrete_response(
    design: &Design,
    set: &CoefficientSet,
    range: &FrequencyRange,
) -> Result<Vec<ResponsePoint>, DeployedResponseError> {
    let range = range.up_to_nyquist(set.ts)?;
    let law = DeployedLaw::of(set);
    let plant = sampled_plant(design)?;
    Ok(range
        .omegas()
        .into_iter()
        .map(|w| {
            let p = plant.eval_polar(1.0, w * set.ts);
            ResponsePoint::of(w, law.controller_at(w), p)
        })
        .collect())
}
