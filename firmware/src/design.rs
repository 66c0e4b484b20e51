//! The coefficient set the firmware runs when no blob is handed in (the QEMU test
//! hands in the same set, made by this same file): a law with the structure of the
//! paper's Smith design (`designs/smith-k0.5.toml`).
//!
//! - Process model G0(s) = 2/((s+1)(s+2)), ZOH-exact at ts = 0.05 s: one section;
//!   model delay T2 = 3.5 s = 70 samples.
//! - Controller C0(s) = K·(s+1)(s+2)/(s(s+3)) · 1/(τs+1), Tustin: an integrator
//!   section and a first-order roll-off, with K = 1.5 (delay-free crossover
//!   near 1 rad/s).
//!
//! Host-side only (std, `f64::exp`); the firmware receives the set as a blob.

use controller_core::coefficients::{
    Cascade, CoefficientSet, FORMAT_VERSION, NumberFormat, Q31Tables, Section, SectionQ31,
    SmithModel,
};

/// Sample period, s (the design file's `ts`).
const TS: f64 = 0.05;
/// Model delay T2, s.
const MODEL_DELAY: f64 = 3.5;
/// Controller gain K.
const GAIN: f64 = 1.5;
/// Roll-off time constant τ, s.
const ROLL_OFF: f64 = 0.1;
/// Plant numerator gain and poles: 2/((s+1)(s+2)).
const PLANT_GAIN: f64 = 2.0;
const PLANT_POLES: (f64, f64) = (1.0, 2.0);
/// The integrator section's second pole, rad/s: s(s+3).
const CONTROLLER_POLE: f64 = 3.0;
/// Actuator limits, in the actuator's unit (the design file's).
const U_LIMIT: f64 = 10.0;
/// Physical value of r, y, ŷ at Q31 full scale (ŷ follows u: the same range).
const INPUT_FULL_SCALE: f64 = 16.0;
/// Physical value of u at Q31 full scale (above the limits, so saturation is the law's own).
const OUTPUT_FULL_SCALE: f64 = 16.0;
/// Q2.29 coefficients: range [−4, 4), enough for a1 ≈ −2.
const FRAC_BITS: u8 = 29;
/// A tag to tell this set apart from generated ones.
const DESIGN_HASH: u64 = 0x5EED_0000_0000_0005;

/// Tustin of (n2 s² + n1 s + n0)/(d2 s² + d1 s + d0), c = 2/ts, normalised so a0 = 1.
fn tustin(n: [f64; 3], d: [f64; 3], c: f64) -> Section {
    let map = |[p2, p1, p0]: [f64; 3]| {
        [
            p2 * c * c + p1 * c + p0,
            2.0 * (p0 - p2 * c * c),
            p2 * c * c - p1 * c + p0,
        ]
    };
    let (nb, da) = (map(n), map(d));
    Section::new(
        nb[0] / da[0],
        nb[1] / da[0],
        nb[2] / da[0],
        da[1] / da[0],
        da[2] / da[0],
    )
}

/// Tustin of (n1 s + n0)/(d1 s + d0), c = 2/ts: a first-order section.
fn tustin1([n1, n0]: [f64; 2], [d1, d0]: [f64; 2], c: f64) -> Section {
    let a0 = d1 * c + d0;
    Section::new(
        (n1 * c + n0) / a0,
        (n0 - n1 * c) / a0,
        0.0,
        (d0 - d1 * c) / a0,
        0.0,
    )
}

/// Rounds a coefficient to Q(31−f).f.
fn q(x: f64) -> i32 {
    (x * f64::from(1u32 << FRAC_BITS)).round() as i32
}

fn q_section(s: &Section, scale: f64) -> SectionQ31 {
    SectionQ31 {
        b0: q(s.b0 * scale),
        b1: q(s.b1 * scale),
        b2: q(s.b2 * scale),
        a1: q(s.a1),
        a2: q(s.a2),
    }
}

/// The set, validated by its constructor's caller through `to_blob`.
pub fn coefficient_set() -> CoefficientSet {
    let c = 2.0 / TS;
    let (p1, p2) = PLANT_POLES;
    // Integrator section: the pole at z = 1 made exact in f64, as the convention asks.
    let mut integ = tustin([1.0, p1 + p2, p1 * p2], [1.0, CONTROLLER_POLE, 0.0], c);
    integ.a2 = -(1.0 + integ.a1);
    let roll_off = tustin1([0.0, 1.0], [ROLL_OFF, 1.0], c);
    // ZOH of 2/((s+1)(s+2)) = 2/(s+1) − 2/(s+2).
    let (e1, e2) = ((-p1 * TS).exp(), (-p2 * TS).exp());
    let (k1, k2) = (PLANT_GAIN / (p2 - p1) / p1, PLANT_GAIN / (p2 - p1) / p2);
    let (g1, g2) = (k1 * (1.0 - e1), k2 * (1.0 - e2));
    let model = Section::new(0.0, g1 - g2, g2 * e1 - g1 * e2, -(e1 + e2), e1 * e2);

    // Q31: the controller maps e/in_fs to u/out_fs, the model u/out_fs to ŷ/in_fs;
    // the gains fold into the roll-off section and the model.
    let mut q_integ = q_section(&integ, 1.0);
    q_integ.a2 = -((1i32 << FRAC_BITS) + q_integ.a1);
    let q31 = Q31Tables {
        coeff_frac_bits: FRAC_BITS,
        input_full_scale: INPUT_FULL_SCALE,
        output_full_scale: OUTPUT_FULL_SCALE,
        controller: [
            q_section(&roll_off, GAIN * INPUT_FULL_SCALE / OUTPUT_FULL_SCALE),
            q_integ,
        ]
        .into_iter()
        .collect(),
        model: [q_section(&model, OUTPUT_FULL_SCALE / INPUT_FULL_SCALE)]
            .into_iter()
            .collect(),
        delayed_model: None,
    };
    CoefficientSet {
        version: FORMAT_VERSION,
        design_hash: DESIGN_HASH,
        ts: TS,
        format: NumberFormat::Q31,
        controller: Cascade::from_array(GAIN, [roll_off, integ]),
        smith: Some(SmithModel {
            model: Cascade::from_array(1.0, [model]),
            delay_samples: (MODEL_DELAY / TS).round() as u32,
            delayed_model: None,
        }),
        u_min: -U_LIMIT,
        u_max: U_LIMIT,
        q31: Some(q31),
    }
}
