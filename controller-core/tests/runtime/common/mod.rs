//! Shared fixtures: a hand-made design, an independent plant simulation and reference filters.
//!
//! The coefficients are computed here from closed-form formulas, independently of the crate:
//! * controller C0(s) = 0.157 (s+1)(s+2) / (s (s² + 3.15 s + 2.46)), by Tustin at ts = 0.05 s,
//!   as the biquad (s²+3s+2)/(s²+3.15s+2.46) and the integrator 1/s → (ts/2)(1+z⁻¹)/(1−z⁻¹);
//! * model G0(s) = 2/((s+1)(s+2)) = 2/(s+1) − 2/(s+2), ZOH-exact per mode:
//!   a/(s+p) → (a/p)(1−e^{−p ts}) z⁻¹/(1 − e^{−p ts} z⁻¹);
//! * delay T = 3 s = 60 samples (the paper's example).
#![allow(dead_code)]

use controller_core::coefficients::*;

/// Sample period of the fixture design, s.
pub const TS: f64 = 0.05;
/// Controller gain of the fixture design.
pub const GAIN: f64 = 0.157;
/// Model delay of the fixture design, samples (T = 3 s).
pub const DELAY: u32 = 60;
/// Coefficient fractional bits of the fixture's Q31 tables (Q2.29).
pub const FRAC: u8 = 29;
/// Full scale of r, y and of u in the Q31 tables.
pub const FULL_SCALE: f64 = 16.0;

/// Tustin image of (n2 s² + n1 s + n0)/(d2 s² + d1 s + d0), normalised to a0 = 1.
pub fn tustin_biquad(n: [f64; 3], d: [f64; 3], ts: f64) -> Section {
    let k = 2.0 / ts;
    let poly = |c: [f64; 3]| {
        let [c2, c1, c0] = c;
        [
            c2 * k * k + c1 * k + c0,
            -2.0 * c2 * k * k + 2.0 * c0,
            c2 * k * k - c1 * k + c0,
        ]
    };
    let [nb0, nb1, nb2] = poly(n);
    let [da0, da1, da2] = poly(d);
    Section::new(nb0 / da0, nb1 / da0, nb2 / da0, da1 / da0, da2 / da0)
}

/// The Tustin integrator (ts/2)(1 + z⁻¹)/(1 − z⁻¹) with its pole exactly at 1.
pub fn tustin_integrator(ts: f64) -> Section {
    Section::new(ts / 2.0, ts / 2.0, 0.0, -1.0, 0.0)
}

/// The biquad of the controller with denominator s² + d1 s + d0.
pub fn controller_biquad(d1: f64, d0: f64) -> Section {
    tustin_biquad([1.0, 3.0, 2.0], [1.0, d1, d0], TS)
}

/// ZOH G0 = 2/(s+1) − 2/(s+2) at `ts` as one strictly proper section.
pub fn zoh_model(ts: f64) -> Section {
    let e1 = (-ts).exp();
    let e2 = (-2.0 * ts).exp();
    // 2(1−e1) z⁻¹/(1−e1 z⁻¹) − (1−e2) z⁻¹/(1−e2 z⁻¹) over a common denominator.
    let b1 = 2.0 * (1.0 - e1) - (1.0 - e2);
    let b2 = (1.0 - e2) * e1 - 2.0 * (1.0 - e1) * e2;
    Section::new(0.0, b1, b2, -(e1 + e2), e1 * e2)
}

/// The per-mode data of G0: residue and pole (s = −p).
pub const MODES: [(f64, f64); 2] = [(2.0, 1.0), (-2.0, 2.0)];

/// The float part of a fixture set.
pub fn float_set(
    gain: f64,
    d1: f64,
    d0: f64,
    smith: Option<SmithModel>,
    format: NumberFormat,
) -> CoefficientSet {
    CoefficientSet {
        exact: None,
        version: FORMAT_VERSION,
        design_hash: 0xC0FF_EE00_0000_0157,
        plant_identity: 0x0000_5EED_0000_0001,
        ts: TS,
        format,
        controller: Cascade::from_array(gain, [controller_biquad(d1, d0), tustin_integrator(TS)]),
        smith,
        u_min: -10.0,
        u_max: 10.0,
        q31: None,
    }
}

/// The integer-delay Smith model of the fixture.
pub fn smith_model(delay: u32) -> SmithModel {
    SmithModel {
        model: Cascade::from_array(1.0, [zoh_model(TS)]),
        delay_samples: delay,
        delayed_model: None,
    }
}

/// The paper-like Smith set (f64 only).
pub fn smith_set() -> CoefficientSet {
    float_set(
        GAIN,
        3.15,
        2.46,
        Some(smith_model(DELAY)),
        NumberFormat::F64,
    )
}

/// The plain-controller set (f64 only).
pub fn plain_set() -> CoefficientSet {
    float_set(GAIN, 3.15, 2.46, None, NumberFormat::F64)
}

/// Round-to-nearest quantisation to `frac` bits.
pub fn q(x: f64, frac: u8) -> i32 {
    (x * f64::from(1u32 << frac)).round() as i32
}

/// A Q31 section from a float one, numerator scaled by `gain`; keeps an integrator exact.
pub fn q_section(s: &Section, gain: f64, frac: u8) -> SectionQ31 {
    let a1 = q(s.a1, frac);
    let a2 = if s.is_integrator() {
        -((1i32 << frac) + a1)
    } else {
        q(s.a2, frac)
    };
    SectionQ31 {
        b0: q(gain * s.b0, frac),
        b1: q(gain * s.b1, frac),
        b2: q(gain * s.b2, frac),
        a1,
        a2,
    }
}

/// Adds Q31 tables to a float set: gains folded into the last section (the integrator of
/// the controller, whose numerator is small), full scale 16 for
/// r, y and u (so the scale ratio is 1).
pub fn with_q31(mut set: CoefficientSet) -> CoefficientSet {
    let conv = |c: &Cascade| -> heapless::Vec<SectionQ31, MAX_SECTIONS> {
        c.sections
            .iter()
            .enumerate()
            .map(|(i, s)| {
                q_section(
                    s,
                    if i + 1 == c.sections.len() {
                        c.gain
                    } else {
                        1.0
                    },
                    FRAC,
                )
            })
            .collect()
    };
    let controller = conv(&set.controller);
    let (model, delayed_model) = match &set.smith {
        Some(sm) => (conv(&sm.model), sm.delayed_model.as_ref().map(conv)),
        None => (heapless::Vec::new(), None),
    };
    set.q31 = Some(Q31Tables {
        exact: None,
        coeff_frac_bits: FRAC,
        input_full_scale: FULL_SCALE,
        output_full_scale: FULL_SCALE,
        controller,
        model,
        delayed_model,
    });
    set.format = NumberFormat::Q31;
    set
}

/// A straightforward DF1 cascade in f64 (independent of the crate's kernels).
pub struct RefCascade {
    gain: f64,
    sections: Vec<Section>,
    state: Vec<[f64; 4]>,
}

impl RefCascade {
    pub fn new(c: &Cascade) -> Self {
        RefCascade {
            gain: c.gain,
            sections: c.sections.to_vec(),
            state: vec![[0.0; 4]; c.sections.len()],
        }
    }
    pub fn step(&mut self, x: f64) -> f64 {
        let mut x = self.gain * x;
        for (s, st) in self.sections.iter().zip(self.state.iter_mut()) {
            let y = s.b0 * x + s.b1 * st[0] + s.b2 * st[1] - s.a1 * st[2] - s.a2 * st[3];
            *st = [x, st[0], y, st[2]];
            x = y;
        }
        x
    }
}

/// The plant G0(s) e^{−sτ} with a ZOH input, simulated exactly per mode, with τ = (d + θ)·ts.
pub struct Plant {
    x: [f64; 2],
    /// Past inputs; after `apply(u[k])` index j holds u[k−j].
    history: std::collections::VecDeque<f64>,
    d: usize,
    theta: f64,
    ts: f64,
}

impl Plant {
    pub fn new(d: usize, theta: f64, ts: f64) -> Self {
        Plant {
            x: [0.0; 2],
            history: std::iter::repeat_n(0.0, d + 2).collect(),
            d,
            theta,
            ts,
        }
    }
    /// The measurement y(kT), before u[k] is applied.
    pub fn output(&self) -> f64 {
        MODES.iter().zip(self.x).map(|((r, _), x)| r * x).sum()
    }
    /// Applies u[k] over [kT, (k+1)T).
    pub fn apply(&mut self, u: f64) {
        self.history.push_front(u);
        self.history.truncate(self.d + 2);
        // Over this interval the plant sees u[k−d−1] for θT, then u[k−d].
        let u_new = self.history[self.d];
        let u_old = self.history[self.d + 1];
        for ((_, p), x) in MODES.iter().zip(self.x.iter_mut()) {
            let t1 = self.theta * self.ts;
            let t2 = (1.0 - self.theta) * self.ts;
            let mid = (-p * t1).exp() * *x + (1.0 - (-p * t1).exp()) / p * u_old;
            *x = (-p * t2).exp() * mid + (1.0 - (-p * t2).exp()) / p * u_new;
        }
    }
}

/// The modified z-transform of G0 for a fractional delay θ·ts on top of `d` samples, as the
/// crate expects it: D(z) applied to u[k−d], i.e. D = z⁻¹ (c0 + c1 z⁻¹ + c2 z⁻²)/A(z⁻¹),
/// as a biquad and a pure z⁻¹ section.
pub fn fractional_model(theta: f64, ts: f64) -> Cascade {
    // Per mode (a/(s+p)): x[k+1] = e x[k] + β v[k] + α v[k−1] with v = u delayed by d.
    let mut parts = [(0.0, 0.0, 0.0); 2];
    for (i, (_, p)) in MODES.iter().enumerate() {
        let e = (-p * ts).exp();
        let e2 = (-p * (1.0 - theta) * ts).exp();
        let beta = (1.0 - e2) / p;
        let alpha = e2 * (1.0 - (-p * theta * ts).exp()) / p;
        parts[i] = (e, beta, alpha);
    }
    let [(e1, b1, a1), (e2, b2, a2)] = parts;
    let [(r1, _), (r2, _)] = MODES;
    // r1 (b1 + a1 z⁻¹)(1 − e2 z⁻¹) + r2 (b2 + a2 z⁻¹)(1 − e1 z⁻¹)
    let c0 = r1 * b1 + r2 * b2;
    let c1 = r1 * (a1 - b1 * e2) + r2 * (a2 - b2 * e1);
    let c2 = -r1 * a1 * e2 - r2 * a2 * e1;
    Cascade::from_array(
        1.0,
        [
            Section::new(c0, c1, c2, -(e1 + e2), e1 * e2),
            Section::new(0.0, 1.0, 0.0, 0.0, 0.0),
        ],
    )
}

/// The proptest case count: `PROPTEST_CASES` if set (e.g. a million for a long run), else the
/// modest CI default.
pub fn proptest_cases(ci_default: u32) -> u32 {
    std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(ci_default)
}
