//! The design file: TOML schema, parsing and validation into a [`Design`].
//!
//! ```toml
//! name = "fig5-k50"
//! [plant]                 # the real process G = B/A · e^(−s·delay)
//! num = [2.0]             # B(s), highest power first
//! den = [1.0, 3.0, 2.0]   # A(s)
//! delay = 3.0             # s, ≥ 0
//! [noise]                 # optional: C(s). Absent: C = the synthesis model's denominator
//! num = [1.0, 3.0, 2.0]
//! [weights]               # Wq = s_num/s_den weights S; Wr = m_num/m_den weights M = C0·S
//! s_num = [1.0]
//! s_den = [1.0, 0.0]
//! m_num = [50.0, 0.0]
//! m_den = [1.0]
//! [design]
//! scenario = "neglect"    # "neglect" | "pade" | "smith"
//! pade_order = 1          # pade only
//! model_delay = 3.0       # smith only (default: plant.delay)
//! delay_bound = 3.0       # K (defaults: neglect: delay; smith: |delay − model_delay|; pade: delay)
//! [discrete]              # optional
//! ts = 0.05               # s
//! method = "tustin"       # "tustin" | "zoh" | "matched"
//! prewarp = 0.3           # optional, rad/s (tustin only)
//! [runtime]               # optional
//! format = "q31"          # "f32" | "f64" | "q31"
//! u_min = -10.0
//! u_max = 10.0
//! [sim]                   # optional
//! t_end = 60.0            # s
//! dt = 0.001              # s, fixed step of the continuous simulation
//! reference = 1.0         # reference step amplitude (at t = 0)
//! load_step = 0.0         # load disturbance step at the plant input
//! load_time = 30.0        # s, when the load step starts
//! noise_std = 0.0         # std of the white noise through C/A
//! seed = 1                # noise seed
//! ```

use crate::poly::Poly;

/// The real process `G = B/A·e^(−s·delay)`.
#[derive(Clone, Debug, PartialEq)]
pub struct Plant {
    /// B(s).
    pub num: Poly,
    /// A(s).
    pub den: Poly,
    /// The true delay T, s.
    pub delay: f64,
}

/// The weights `Wq = s_num/s_den` on S and `Wr = m_num/m_den` on M.
#[derive(Clone, Debug, PartialEq)]
pub struct Weights {
    /// Bq.
    pub s_num: Poly,
    /// Aq.
    pub s_den: Poly,
    /// Br.
    pub m_num: Poly,
    /// Ar.
    pub m_den: Poly,
}

/// The delay scenario of the design.
#[derive(Clone, Debug, PartialEq)]
pub enum Scenario {
    /// The delay is neglected in the design; certificate |T| < 1/(ωK).
    Neglect {
        /// K, s.
        delay_bound: f64,
    },
    /// A Padé model of the delay in the synthesis model.
    Pade {
        /// Order n of the [n/n] approximant.
        order: usize,
        /// K, s (the delay the Padé model stands for).
        delay_bound: f64,
    },
    /// A Smith predictor with model delay T2.
    Smith {
        /// T2, s.
        model_delay: f64,
        /// K, s: the largest delay error to tolerate.
        delay_bound: f64,
    },
}

/// How C0(s) is discretised.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Method {
    /// Bilinear (Tustin), optionally prewarped.
    Tustin,
    /// Zero-order hold.
    Zoh,
    /// Matched pole-zero.
    Matched,
}

/// The `[discrete]` section.
#[derive(Clone, Debug, PartialEq)]
pub struct DiscreteSpec {
    /// Sample period, s (default 0.05).
    pub ts: f64,
    /// Method (default Tustin).
    pub method: Method,
    /// Prewarp frequency, rad/s (Tustin only).
    pub prewarp: Option<f64>,
}

/// The runtime's number format.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// f32 sections.
    F32,
    /// f64 sections.
    F64,
    /// Q31 sections with an i64 accumulator and error feedback.
    Q31,
}

/// The `[runtime]` section.
#[derive(Clone, Debug, PartialEq)]
pub struct RuntimeSpec {
    /// Number format (default f64).
    pub format: Format,
    /// Lower actuator limit (default −10).
    pub u_min: f64,
    /// Upper actuator limit (default 10).
    pub u_max: f64,
}

/// The `[sim]` section.
#[derive(Clone, Debug, PartialEq)]
pub struct SimSpec {
    /// Simulated time, s (default 60).
    pub t_end: f64,
    /// Fixed step of the continuous simulation, s (default 1e-3).
    pub dt: f64,
    /// Reference step amplitude (default 1).
    pub reference: f64,
    /// Load disturbance step at the plant input (default 0).
    pub load_step: f64,
    /// When the load step starts, s (default 30).
    pub load_time: f64,
    /// Standard deviation of the white noise through C/A (default 0).
    pub noise_std: f64,
    /// Noise seed (default 1).
    pub seed: u64,
}

/// A validated design.
#[derive(Clone, Debug, PartialEq)]
pub struct Design {
    /// The design's name.
    pub name: String,
    /// The real process.
    pub plant: Plant,
    /// C(s), if given; `None` means C = the synthesis model's denominator (C/A = 1).
    pub noise: Option<Poly>,
    /// The weights.
    pub weights: Weights,
    /// The delay scenario.
    pub scenario: Scenario,
    /// Discretisation.
    pub discrete: DiscreteSpec,
    /// Runtime format and limits.
    pub runtime: RuntimeSpec,
    /// Simulation settings.
    pub sim: SimSpec,
}
