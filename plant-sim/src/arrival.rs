//! Apply-on-arrival: a real actuator takes u\[k\] when it arrives, not at the
//! next period boundary. Over `[k·ts, (k+1)·ts)` the plant input is u\[k−1\]
//! until `k·ts + τ_k` (τ_k: y\[k\] published → u\[k\] received) and u\[k\]
//! after; the true delay T1 acts on top. [`ArrivalPlant`] integrates the
//! continuous plant `B/A` exactly over each piece of that piecewise-constant
//! input (one matrix exponential a piece, [`ContinuousModel::hold`]), so the
//! transport's delay reaches the simulated plant as it would a real one.
//!
//! With τ = 0 it is [`DiscretePlant`] (to rounding); with a constant τ it is
//! `DiscretePlant` with the delay `T1 + τ` (both tested). Noise and load
//! are those of `DiscretePlant` (the same seeded sequence; the load at the
//! hold instants, before the delay).

use std::collections::VecDeque;

use hinf::model::rational::Rational;
use hinf::sim::plant::{ContinuousModel, DiscretePlant, PlantError, PlantSpec};
use nalgebra::DVector;

use crate::{LoopPlant, PlantSample};

/// The plant with apply-on-arrival input timing.
pub struct ArrivalPlant {
    model: ContinuousModel,
    delay: f64,
    ts: f64,
    x: DVector<f64>,
    k: u64,
    /// Changes of the plant input before the delay, (time s, value),
    /// increasing in time; the front is the value in force at the current
    /// integration time minus the delay.
    changes: VecDeque<(f64, f64)>,
    /// The last u applied.
    u_applied: f64,
    /// n\[0\], n\[1\], …: the measurement noise of `DiscretePlant`.
    noise: Vec<f64>,
    load_step: f64,
    load_time: f64,
    reference: f64,
}

impl ArrivalPlant {
    /// The plant of `spec` for `steps` samples (the noise table's length),
    /// tracking `reference`, at rest at k = 0.
    pub fn new(spec: &PlantSpec, steps: u64, reference: f64) -> Result<ArrivalPlant, PlantError> {
        // DiscretePlant checks the spec (strictly proper, finite noise and load).
        let discrete = DiscretePlant::new(spec)?;
        let g = Rational::new(spec.g.num.clone(), spec.g.den.clone());
        let model = ContinuousModel::from_rational(&g, "plant B/A")?;
        let samples = usize::try_from(steps).unwrap_or(usize::MAX - 1) + 1;
        Ok(ArrivalPlant {
            x: DVector::zeros(model.order()),
            model,
            delay: spec.delay,
            ts: spec.ts,
            k: 0,
            changes: VecDeque::from([(f64::NEG_INFINITY, 0.0)]),
            u_applied: 0.0,
            noise: discrete.noise_ahead(samples),
            load_step: spec.load_step,
            load_time: spec.load_time,
            reference,
        })
    }

    fn time(&self) -> f64 {
        self.k as f64 * self.ts
    }

    fn load_now(&self) -> f64 {
        if self.time() >= self.load_time {
            self.load_step
        } else {
            0.0
        }
    }

    fn noise_at(&self, k: u64) -> f64 {
        usize::try_from(k)
            .ok()
            .and_then(|i| self.noise.get(i).copied())
            .unwrap_or(0.0)
    }

    /// `y[k]`.
    pub fn output(&self) -> f64 {
        self.model.c.dot(&self.x) + self.noise_at(self.k)
    }

    /// Apply `u[k]` from `k·ts + after` on (`after` in s, clamped to
    /// `[0, ts]`), advance to k+1 and return y\[k+1\].
    pub fn step_after(&mut self, u: f64, after: f64) -> f64 {
        let t0 = self.time();
        let t1 = (self.k + 1) as f64 * self.ts;
        let after = if after.is_finite() {
            after.clamp(0.0, self.ts)
        } else {
            0.0
        };
        let d = self.load_now();
        self.changes.push_back((t0, self.u_applied + d));
        self.changes.push_back((t0 + after, u + d));
        // Integrate x over [t0, t1], the input w(t − T1) piecewise constant.
        let mut t = t0;
        while t < t1 {
            // Drop the changes that a later one supersedes by time t.
            while self.changes.len() > 1 && self.changes[1].0 + self.delay <= t {
                self.changes.pop_front();
            }
            let w = self.changes[0].1;
            let next = self
                .changes
                .get(1)
                .map_or(t1, |c| (c.0 + self.delay).min(t1));
            let h = next - t;
            if h > 0.0 {
                let (phi, gamma) = self.model.hold(h);
                self.x = &phi * &self.x + &gamma * w;
            }
            t = next;
        }
        self.u_applied = u;
        self.k += 1;
        self.output()
    }
}

impl LoopPlant for ArrivalPlant {
    fn ts(&self) -> f64 {
        self.ts
    }
    fn sample(&self) -> PlantSample {
        PlantSample {
            t: self.time(),
            r: self.reference,
            y: self.output(),
        }
    }
    fn apply(&mut self, u: f64) {
        self.step_after(u, 0.0);
    }
    fn apply_after(&mut self, u: f64, after: f64) {
        self.step_after(u, after);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hinf::design::Design;
    use hinf::sim::plant::PlantOverrides;

    /// Agreement of two exact discretisations of one ZOH input that split
    /// the period differently: each matrix exponential is exact to ~1e-15,
    /// and the stable plant does not amplify the rounding over the run.
    const SAME_PLANT_TOL: f64 = 1e-10;

    /// Samples compared (30 s at the design's ts = 0.05 s: the step response settles).
    const STEPS: u64 = 600;

    fn spec() -> PlantSpec {
        let path =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../designs/smith-k0.5.toml");
        let design = Design::load(&path).unwrap();
        let mut spec = PlantSpec::from_design(&design, &PlantOverrides::default());
        spec.noise_std = 0.0;
        spec.load_step = 0.0;
        spec
    }

    /// A varied input (a step and a slow sine), known to both plants.
    fn u(k: u64) -> f64 {
        1.0 + 0.3 * (k as f64 * 0.07).sin()
    }

    fn max_gap(extra: f64) -> f64 {
        let s = spec();
        let mut later = s.clone();
        later.delay += extra;
        let mut arrival = ArrivalPlant::new(&s, STEPS, 1.0).unwrap();
        let mut shifted = DiscretePlant::new(&later).unwrap();
        let mut gap: f64 = 0.0;
        for k in 0..STEPS {
            gap = gap.max((arrival.output() - shifted.output()).abs());
            arrival.step_after(u(k), extra);
            shifted.step(u(k));
        }
        gap
    }

    #[test]
    fn arrival_at_the_boundary_is_the_discrete_plant() {
        assert!(max_gap(0.0) < SAME_PLANT_TOL, "{}", max_gap(0.0));
    }

    #[test]
    fn a_known_extra_delay_gives_the_output_of_the_plant_with_that_delay() {
        let ts = spec().ts;
        for extra in [0.25 * ts, 0.5 * ts, 0.9 * ts] {
            let gap = max_gap(extra);
            assert!(gap < SAME_PLANT_TOL, "extra {extra} s: {gap}");
        }
        // And the delay matters: the plant without it differs by far more.
        let s = spec();
        let mut arrival = ArrivalPlant::new(&s, STEPS, 1.0).unwrap();
        let mut nominal = DiscretePlant::new(&s).unwrap();
        let mut gap: f64 = 0.0;
        for k in 0..STEPS {
            gap = gap.max((arrival.output() - nominal.output()).abs());
            arrival.step_after(u(k), 0.5 * ts);
            nominal.step(u(k));
        }
        assert!(gap > 1e3 * SAME_PLANT_TOL, "{gap}");
    }

    #[test]
    fn noise_is_the_discrete_plants_sequence() {
        let mut s = spec();
        s.noise_std = 0.01;
        let mut arrival = ArrivalPlant::new(&s, STEPS, 1.0).unwrap();
        let mut discrete = DiscretePlant::new(&s).unwrap();
        for k in 0..STEPS {
            let gap = (arrival.output() - discrete.output()).abs();
            assert!(gap < SAME_PLANT_TOL, "k = {k}: {gap}");
            arrival.step_after(u(k), 0.0);
            discrete.step(u(k));
        }
    }
}
