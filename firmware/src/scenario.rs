//! The fixed run shared by the firmware and the host test (which includes this
//! file with `#[path]`): the inputs and the steps, so both run the same code on
//! the same inputs. `no_std`, no allocation.

use controller_core::CoefficientSet;
use controller_core::controller::{ConfigError, Options, SmithPredictor, SmithState, Status};
use controller_core::delay::DelayLine;
use controller_core::finite_memory::{ExactLaw, ExactState};
use controller_core::float::{Biquad, Df1};
use controller_core::kernel::{F32, Kernel, Q31};
use controller_core::q31::{self, Q31Section, Q31State};

/// Samples in the run (50 s at ts = 0.05 s).
pub const STEPS: usize = 1000;

/// Controller sections the runtime holds (the paper's law: an integrator section and one more).
pub const CONTROLLER_SECTIONS: usize = 2;
/// Model sections (G0 of the second-order plant).
pub const MODEL_SECTIONS: usize = 1;
/// Delay-line capacity, samples (T2 = 3.5 s is 70; room for T2 up to 6.4 s).
pub const DELAY_CAPACITY: usize = 128;

/// The Smith predictor configuration for kernel `K`.
pub type Smith<K> = SmithPredictor<K, CONTROLLER_SECTIONS, MODEL_SECTIONS>;
/// Its state.
pub type SmithHistory<K> = SmithState<K, CONTROLLER_SECTIONS, MODEL_SECTIONS, 0, DELAY_CAPACITY>;

/// Reference steps: (first sample, value).
const REFERENCE_STEPS: [(usize, f32); 3] = [(0, 0.0), (20, 1.0), (600, -0.5)];
/// The fake measurement follows the reference this many samples later (the 3 s plant delay).
const MEASUREMENT_LAG: usize = 60;
/// Its first-order response per sample: ts/τ with ts = 0.05 s, τ = 1.25 s.
const RESPONSE_PER_SAMPLE: f32 = 0.04;
/// Half-width of the uniform measurement noise, in the measurement's unit.
const NOISE_AMPLITUDE: f32 = 0.02;
/// A load upset that pins y far below r long enough to saturate u: (first, last, y).
const UPSET: (usize, usize, f32) = (300, 380, -8.0);
/// Bad samples: (index, r, y); NaN and infinities must be rejected (f32) or saturate (Q31).
pub const BAD_SAMPLES: [(usize, f32, f32); 4] = [
    (450, 1.0, f32::NAN),
    (451, 1.0, f32::INFINITY),
    (452, f32::NAN, 1.0),
    (453, 1.0, f32::NEG_INFINITY),
];

/// A 32-bit LCG (Numerical Recipes constants): the same noise on every platform.
struct Lcg(u32);

impl Lcg {
    /// Uniform in [−1, 1).
    fn next(&mut self) -> f32 {
        self.0 = self.0.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
        // The top 24 bits are exact in f32.
        (self.0 >> 8) as f32 / (1u32 << 23) as f32 - 1.0
    }
}

/// The physical inputs r and y, in the measurement's unit: reference steps, a
/// delayed first-order response with noise, a saturating upset and bad samples.
pub fn inputs_f32(r: &mut [f32; STEPS], y: &mut [f32; STEPS]) {
    let mut value = 0.0;
    for (k, rk) in r.iter_mut().enumerate() {
        for &(start, v) in &REFERENCE_STEPS {
            if k == start {
                value = v;
            }
        }
        *rk = value;
    }
    let mut noise = Lcg(0x2545_F491);
    let mut lag = 0.0f32;
    for k in 0..STEPS {
        let target = if k >= MEASUREMENT_LAG {
            r[k - MEASUREMENT_LAG]
        } else {
            0.0
        };
        lag += RESPONSE_PER_SAMPLE * (target - lag);
        y[k] = lag + NOISE_AMPLITUDE * noise.next();
    }
    let (first, last, upset) = UPSET;
    for yk in &mut y[first..=last] {
        *yk = upset;
    }
    for &(k, rk, yk) in &BAD_SAMPLES {
        r[k] = rk;
        y[k] = yk;
    }
}

/// The inputs with the bad samples replaced by 0, for kernels without the law's
/// rejection: x86 and Arm make different NaNs from inf − inf (sign bit), so only
/// finite arithmetic is the same bit for bit everywhere.
pub fn finite_inputs_f32(r: &mut [f32; STEPS], y: &mut [f32; STEPS]) {
    inputs_f32(r, y);
    for x in r.iter_mut().chain(y.iter_mut()) {
        if !x.is_finite() {
            *x = 0.0;
        }
    }
}

/// The same inputs in Q31 for `set`'s input full scale (controller-core's rounding
/// and saturation; a NaN maps to 0, an infinity to full scale).
pub fn inputs_q31(set: &CoefficientSet, r: &mut [i32; STEPS], y: &mut [i32; STEPS]) {
    let full_scale = set.q31.as_ref().map_or(1.0, |q| q.input_full_scale);
    let scale = (f64::from(1u32 << 31) / full_scale) as f32;
    let (mut rf, mut yf) = ([0.0; STEPS], [0.0; STEPS]);
    inputs_f32(&mut rf, &mut yf);
    for k in 0..STEPS {
        r[k] = q31::from_phys(rf[k], scale);
        y[k] = q31::from_phys(yf[k], scale);
    }
}

/// One Q31 section alone, fed with r − y: the cost of a section.
pub struct SectionRun {
    /// The section: the set's first controller section.
    pub section: Q31Section,
    /// Its history.
    pub state: Q31State,
}

impl SectionRun {
    /// The first Q31 controller section of `set` (identity if it has none).
    pub fn new(set: &CoefficientSet) -> Self {
        let section = set
            .q31
            .as_ref()
            .and_then(|q| {
                q.controller
                    .first()
                    .map(|s| Q31Section::new(s, u32::from(q.coeff_frac_bits)))
            })
            .unwrap_or(Q31Section::identity(30));
        SectionRun {
            section,
            state: Q31State::default(),
        }
    }

    /// One sample.
    #[inline(always)]
    pub fn step(&mut self, r: i32, y: i32) -> i32 {
        self.section.update(&mut self.state, r.saturating_sub(y))
    }
}

/// A Smith predictor and its state: one run of the design.
pub struct SmithRun<K: Kernel> {
    /// The configuration, from the coefficient set.
    pub law: Smith<K>,
    /// Its history.
    pub state: SmithHistory<K>,
}

impl<K: Kernel> SmithRun<K> {
    /// The design's predictor with the default options (anti-windup on), zero state.
    pub fn new(set: &CoefficientSet) -> Result<Self, ConfigError> {
        let law = Smith::<K>::new(set, Options::default())?;
        let state = SmithHistory::<K>::new(&law)?;
        Ok(SmithRun { law, state })
    }

    /// One step in physical units.
    #[inline(always)]
    pub fn step(&mut self, r: K::Phys, y: K::Phys) -> K::Phys {
        self.law.step(&mut self.state, r, y)
    }

    /// One step in signal units (Q31 integers for [`Q31`]).
    #[inline(always)]
    pub fn step_signal(&mut self, r: K::Signal, y: K::Signal) -> K::Signal {
        self.law.step_signal(&mut self.state, r, y)
    }

    /// The counters after the run.
    pub fn status(&self) -> Status {
        *self.state.status()
    }
}

/// The exact dead-time law of fig5-k50 at ts = 0.05 s: M of order 7 and R of order 8
/// (4 sections each), 61 FIR taps, N = 60 (a delay line of 64 entries of x).
pub const EXACT_SECTIONS: usize = 4;
/// Delay-line capacity of the exact law's x.
pub const EXACT_DELAY_CAPACITY: usize = 64;

/// The exact law (Q31) and its state: one run of the exact design.
pub struct ExactRunQ31 {
    /// The configuration, from the coefficient set.
    pub law: ExactLaw<Q31, EXACT_SECTIONS, EXACT_SECTIONS>,
    /// Its history.
    pub state: ExactState<Q31, EXACT_SECTIONS, EXACT_SECTIONS, EXACT_DELAY_CAPACITY>,
}

impl ExactRunQ31 {
    /// The set's exact law, zero state.
    pub fn new(set: &CoefficientSet) -> Result<Self, ConfigError> {
        let law = ExactLaw::new(set)?;
        let state = ExactState::new(&law)?;
        Ok(ExactRunQ31 { law, state })
    }

    /// One step in signal units (Q31 integers).
    #[inline(always)]
    pub fn step_signal(&mut self, r: i32, y: i32) -> i32 {
        self.law.step_signal(&mut self.state, r, y)
    }

    /// The counters after the run.
    pub fn status(&self) -> Status {
        *self.state.status()
    }
}

/// The Q31 predictor.
pub type SmithRunQ31 = SmithRun<Q31>;
/// The f32 predictor.
pub type SmithRunF32 = SmithRun<F32>;

/// One f32 DF1 section alone, fed with r − y: the cost of a float section.
pub struct SectionRunF32 {
    /// The set's first controller section, with the cascade gain.
    pub section: Biquad<f32>,
    /// Its history.
    pub state: Df1<f32>,
}

impl SectionRunF32 {
    /// The first float controller section of `set` (identity if it has none).
    pub fn new(set: &CoefficientSet) -> Self {
        let c = &set.controller;
        let section = c
            .sections
            .first()
            .map_or(Biquad::identity(), |s| Biquad::from_section(s, c.gain));
        SectionRunF32 {
            section,
            state: Df1::default(),
        }
    }

    /// One sample.
    #[inline(always)]
    pub fn step(&mut self, r: f32, y: f32) -> f32 {
        self.section.update(&mut self.state, r - y)
    }
}

/// The delay line alone, as the integer-delay Smith step uses it: read the
/// oldest entry, push the newest.
pub struct DelayRun {
    /// The line.
    pub line: DelayLine<i32, DELAY_CAPACITY>,
    /// The lag read (the design's delay less one).
    pub lag: usize,
}

impl DelayRun {
    /// A line of the design's length.
    pub fn new(set: &CoefficientSet) -> Self {
        let delay = set.smith.as_ref().map_or(1, |s| s.delay_samples as usize);
        DelayRun {
            line: DelayLine::new(0),
            lag: delay.saturating_sub(1),
        }
    }

    /// One sample: the value `lag` pushes back, then push `r` (y is unused), in one
    /// masked read and write as the Smith step does.
    #[inline(always)]
    pub fn step(&mut self, r: i32, _y: i32) -> i32 {
        self.line.delay_lag(r, self.lag)
    }
}

/// The output saturation alone: clamp to the design's limits in Q31.
pub struct ClampRun {
    /// Lower limit, Q31.
    pub lo: i32,
    /// Upper limit, Q31.
    pub hi: i32,
    /// Steps that were clamped.
    pub saturated: u32,
}

impl ClampRun {
    /// The limits of `set` in its output full scale.
    pub fn new(set: &CoefficientSet) -> Self {
        let full_scale = set.q31.as_ref().map_or(1.0, |q| q.output_full_scale);
        let scale = (f64::from(1u32 << 31) / full_scale) as f32;
        ClampRun {
            lo: q31::from_phys(set.u_min as f32, scale),
            hi: q31::from_phys(set.u_max as f32, scale),
            saturated: 0,
        }
    }

    /// One sample: clamp r·2 (y is unused), count saturation.
    #[inline(always)]
    pub fn step(&mut self, r: i32, _y: i32) -> i32 {
        let (u, sat) = Q31::clamp(r.saturating_mul(2), self.lo, self.hi);
        self.saturated += u32::from(sat);
        u
    }
}
