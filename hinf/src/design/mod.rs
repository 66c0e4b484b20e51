//! The design file: TOML schema, parsing and validation into a [`Design`].
//!
//! ```toml
//! name = "fig5-k50"       # 1–64 of A–Z a–z 0–9 _ - . (no leading dot, no "..")
//! [plant]                 # the real process G = B/A · e^(−s·delay)
//! num = [2.0]             # B(s), highest power first
//! den = [1.0, 3.0, 2.0]   # A(s)
//! delay = 3.0             # s, ≥ 0
//! transport_delay = 0.0   # s, ≥ 0, optional: what a link adds to the loop (analysis only)
//! [noise]                 # optional: C(s), C/A the disturbance model. Absent: C = A
//! num = [1.0, 3.0, 2.0]
//! [weights]               # Wq = s_num/s_den weights S; Wr = m_num/m_den weights M = C0·S
//! s_num = [1.0]
//! s_den = [1.0, 0.0]
//! m_num = [50.0, 0.0]     # or, for the paper's two forms, instead of m_num/m_den:
//! m_den = [1.0]           # m = { form = "ks", k = 50.0 } (k·s) or { form = "pade", … } (k(1 + (π/T)s))
//! [design]
//! scenario = "neglect"    # "neglect" | "pade" | "smith" | "exact"
//! pade_order = 1          # pade only
//! model_delay = 3.0       # smith only (default: plant.delay)
//! delay_bound = 3.0       # K (defaults: neglect: delay + transport_delay; smith: |delay + transport_delay − model_delay|; pade: delay;
//!                         #    exact: transport_delay, the delay error its certificate covers)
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

pub mod builtin;
pub mod m_weight;

pub use m_weight::{MWeight, MWeightError, MWeightForm};

use std::fmt::Write as _;
use std::path::PathBuf;

use controller_core::NumberFormat;

use crate::model::poly::Poly;
use crate::model::rational::Rational;

/// The real process `G = B/A·e^(−s·delay)`.
#[derive(Clone, Debug, PartialEq)]
pub struct Plant {
    /// B(s).
    pub num: Poly,
    /// A(s).
    pub den: Poly,
    /// The true delay T, s: the process's own dead time, and the delay the
    /// synthesis models (Padé, Smith predictor, exact).
    pub delay: f64,
    /// The delay the loop adds outside the process, s (a network link's
    /// measured delay, `[plant] transport_delay`, default 0). The analysis
    /// of the real loop uses [`Plant::loop_delay`]; the synthesis model and
    /// the simulated process (plant-sim) do not include it, since a real
    /// link adds it.
    pub transport_delay: f64,
}

impl Plant {
    /// The real loop's delay, s: the process's delay plus the transport delay.
    /// Every analysis of the real loop (Nyquist tests, margins, the
    /// true-delay range, the true cost, γ_exact, the certificates' default
    /// K and their coverage) uses it.
    pub fn loop_delay(&self) -> f64 {
        self.delay + self.transport_delay
    }

    /// The [plant identity](controller_core::identity) of `B/A` sampled at
    /// `ts` s: what a coefficient set and the loop's handshake carry. The
    /// delay is not part of it.
    pub fn identity(&self, ts: f64) -> Result<u64, controller_core::identity::IdentityError> {
        controller_core::identity::plant_identity(&self.num.to_desc(), &self.den.to_desc(), ts)
    }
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
    /// The M weight's form, when the file gave it as `m = { form, k }`
    /// ([`MWeight`]): `m_num`/`m_den` hold its expansion, and `to_toml`
    /// writes the form back. `None` for coefficient lists.
    pub m_shorthand: Option<MWeight>,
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
    /// The exact dead-time optimum ([`crate::exact`]): the controller that
    /// attains γ_exact on the real plant, in the structure of a modified
    /// Smith predictor. Needs a stable G0.
    Exact {
        /// K, s: the delay error (true delay in [T − K, T + K]) its
        /// certificate covers.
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

/// The `[runtime]` section.
#[derive(Clone, Debug, PartialEq)]
pub struct RuntimeSpec {
    /// Number format (default f64).
    pub format: NumberFormat,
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

/// Values a command line sets in place of the design file's (`hinf analyze
/// --transport-delay S`), applied before the defaults that depend on them.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Overrides {
    /// `[plant] transport_delay`, s.
    pub transport_delay: Option<f64>,
}

/// A validated design.
#[derive(Clone, Debug, PartialEq)]
pub struct Design {
    /// The design's name.
    pub name: String,
    /// What the synthesis and the analysis solve: plant, noise, weights, scenario.
    pub problem: Problem,
    /// How the law is deployed: sampling and number format.
    pub deploy: DeploySpec,
    /// Simulation settings.
    pub sim: SimSpec,
}

/// The H∞ problem of a design: what the synthesis and the certificates take.
#[derive(Clone, Debug, PartialEq)]
pub struct Problem {
    /// The real process.
    pub plant: Plant,
    /// C(s), if given; `None` means C = the synthesis model's denominator (C/A = 1).
    pub noise: Option<Poly>,
    /// The weights.
    pub weights: Weights,
    /// The delay scenario.
    pub scenario: Scenario,
}

/// How a design's law is deployed: what discretisation and code generation take.
#[derive(Clone, Debug, PartialEq)]
pub struct DeploySpec {
    /// Discretisation.
    pub discrete: DiscreteSpec,
    /// Runtime format and limits.
    pub runtime: RuntimeSpec,
}

/// The largest Padé order accepted (the closed form is exact in f64 well past
/// it). Orders above [`crate::synthesis::PADE_ORDER_CERTIFIED`] are accepted
/// but may fail the synthesis' equalizing check (a typed error naming the
/// order, exit status 2).
pub const MAX_PADE_ORDER: usize = 12;

/// The longest design name, in bytes (the name is ASCII, so characters).
///
/// Where the value comes from: the name is the stem of the three files
/// `hinf codegen` writes (`<name>.report.json` adds 12 bytes) and of a Rust
/// module name; 64 keeps every file name far below the 255-byte limit of
/// common file systems (ext4, APFS, NTFS) and the module name readable. The
/// shipped names are at most 12 characters.
pub const MAX_NAME_LEN: usize = 64;

/// The highest polynomial degree accepted in a design file (each of
/// `plant.num`, `plant.den`, `noise.num` and the four weights).
///
/// Where the value comes from: controller-core holds at most
/// [`MAX_SECTIONS`](controller_core::coefficients::MAX_SECTIONS) = 8
/// second-order sections per cascade, a law of order 16 (code generation
/// checks the law's own order); twice that leaves room for designs that are
/// only synthesised and analysed. At that size the synthesis' matrices have a
/// few times the degree in rows and cost microseconds to milliseconds; past
/// it the degree only sizes work (a 100 000-degree `den` asked 80 GB for its
/// companion matrix).
pub const MAX_POLY_DEGREE: usize = 32;

/// The largest spread of one polynomial's coefficients accepted: the largest
/// nonzero |coefficient| over the smallest.
///
/// Where the value comes from: f64's resolution, 1/ε = 4.5e15, rounded up to
/// a power of ten. The synthesis scales s so that the roots' geometric mean
/// is 1; there, a coefficient smaller than ε times the largest one changes
/// the polynomial's values by less than their rounding, so a wider spread
/// only adds digits f64 cannot carry. Measured on the paper's plant with
/// `den = (s + 1)(s + 10⁻ᵏ)`: k = 16 (spread 1e16) still synthesises (λ
/// equal to the integrator's to 15 digits), k = 20 fails the closed-loop
/// certificate. Far beyond it, `den = [1, 1e300, 2]` spun in the balancing
/// of its companion matrix (now bounded in [`crate::model::roots`]).
pub const MAX_COEFF_RANGE: f64 = 1e16;

/// A place in a design's text: 1-based line and column (the column counts
/// characters, not bytes). Displays as `line:column`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Location {
    /// The line, from 1.
    pub line: usize,
    /// The column, from 1, in characters.
    pub column: usize,
}

impl Location {
    /// Where byte `offset` of `text` is. An offset past the end is the place
    /// just after the last character; one inside a character is that character.
    pub fn of_offset(text: &str, offset: usize) -> Location {
        let mut offset = offset.min(text.len());
        while !text.is_char_boundary(offset) {
            offset -= 1;
        }
        let before = &text[..offset];
        let line_start = before.rfind('\n').map_or(0, |i| i + 1);
        Location {
            line: before.bytes().filter(|&b| b == b'\n').count() + 1,
            column: before[line_start..].chars().count() + 1,
        }
    }
}

impl std::fmt::Display for Location {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}:{}", self.line, self.column)
    }
}

/// A problem with a design file: reading, TOML syntax, schema or values.
///
/// Every message is one line. [`Design::load`] wraps the problems found in
/// the text in [`DesignError::File`], which prints
/// `path:line:column: condition` when the place is known (TOML syntax and
/// schema errors) and `path: condition` otherwise; [`DesignError::cause`]
/// gives the condition itself, to match on.
#[derive(Debug, thiserror::Error)]
pub enum DesignError {
    /// The file could not be read.
    #[error("{}: cannot read the design file: {source}", path.display())]
    Read {
        /// The path given.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The text is not valid TOML.
    #[error("{}TOML syntax: {message}", at_prefix(*at))]
    Syntax {
        /// Where toml's parser stopped, if it says.
        at: Option<Location>,
        /// What is wrong, one line (toml's message without its source snippet).
        message: String,
    },
    /// Valid TOML that does not fit the schema (unknown key, missing key,
    /// wrong type, a value outside a list of names).
    #[error("{}design schema: {message}", at_prefix(*at))]
    Schema {
        /// The offending key or value, if toml says.
        at: Option<Location>,
        /// What is wrong, one line, after the key or table it is about when
        /// toml names it.
        message: String,
    },
    /// A problem in the text of a design file: the file, then the problem.
    #[error("{}", in_file(path, error))]
    File {
        /// The design file.
        path: PathBuf,
        /// The problem (never another `File`, nor `Read`).
        error: Box<DesignError>,
    },
    /// A polynomial with no coefficients.
    #[error("`{field}` is an empty polynomial")]
    EmptyPolynomial {
        /// The key.
        field: &'static str,
    },
    /// A polynomial whose highest-power coefficient is zero.
    #[error("`{field}` has a zero leading coefficient")]
    ZeroLeading {
        /// The key.
        field: &'static str,
    },
    /// A NaN or infinite coefficient.
    #[error("`{field}` has a non-finite coefficient")]
    NonFinite {
        /// The key.
        field: &'static str,
    },
    /// A delay that is negative or not finite.
    #[error("`{field}` = {value} must be a finite delay ≥ 0 s")]
    Delay {
        /// The key.
        field: &'static str,
        /// The value given.
        value: f64,
    },
    /// A Padé order outside 1..=MAX_PADE_ORDER.
    #[error("pade_order = {order} is outside 1..={max}")]
    PadeOrder {
        /// The order given.
        order: i64,
        /// The largest supported order.
        max: usize,
    },
    /// A key that belongs to another scenario.
    #[error("key `{key}` does not apply to scenario \"{scenario}\"")]
    MisplacedKey {
        /// The key.
        key: &'static str,
        /// The scenario of the design.
        scenario: &'static str,
    },
    /// A design name outside the alphabet or the length of [`check_name`].
    #[error(
        "`name` = {}: {rule}; a name is 1 to {MAX_NAME_LEN} characters from A–Z, a–z, 0–9, `_`, `-` and `.`, does not start with `.` and has no `..` (it names the generated files and Rust module)",
        shown_name(name)
    )]
    Name {
        /// The name given.
        name: String,
        /// Which rule it breaks.
        rule: NameRule,
    },
    /// A polynomial of a degree above [`MAX_POLY_DEGREE`].
    #[error("`{field}` has degree {degree}, above the limit of {max} (MAX_POLY_DEGREE)")]
    Degree {
        /// The key.
        field: &'static str,
        /// Its degree.
        degree: usize,
        /// [`MAX_POLY_DEGREE`].
        max: usize,
    },
    /// A polynomial whose coefficients spread by more than [`MAX_COEFF_RANGE`].
    #[error(
        "`{field}`: its nonzero coefficients spread by {range:.1e} (largest |c| over smallest), above the limit of {max:.0e} (MAX_COEFF_RANGE)"
    )]
    CoefficientRange {
        /// The key.
        field: &'static str,
        /// max |c| / min |c| over the nonzero coefficients.
        range: f64,
        /// [`MAX_COEFF_RANGE`].
        max: f64,
    },
    /// Any other out-of-range value.
    #[error("`{field}`: {reason}")]
    Value {
        /// The key.
        field: &'static str,
        /// What is wrong with it.
        reason: String,
    },
}

/// The rule of [`check_name`] a design name breaks.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NameRule {
    /// The name is empty.
    Empty,
    /// The name is longer than [`MAX_NAME_LEN`] bytes.
    TooLong {
        /// Its length in bytes.
        len: usize,
    },
    /// A character outside `A–Z a–z 0–9 _ - .`.
    Character {
        /// The first such character.
        ch: char,
    },
    /// The name starts with `.`.
    LeadingDot,
    /// The name contains `..`.
    DoubleDot,
}

impl std::fmt::Display for NameRule {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            NameRule::Empty => write!(f, "the name is empty"),
            NameRule::TooLong { len } => {
                write!(f, "{len} characters, above the limit of {MAX_NAME_LEN}")
            }
            NameRule::Character { ch } => write!(f, "the character {ch:?} is not allowed"),
            NameRule::LeadingDot => write!(f, "a name must not start with `.`"),
            NameRule::DoubleDot => write!(f, "a name must not contain `..`"),
        }
    }
}

/// How a refused name is shown in a message: quoted and escaped (one line,
/// whatever it holds), its first [`MAX_NAME_LEN`] characters only.
fn shown_name(name: &str) -> String {
    let mut head: String = name.chars().take(MAX_NAME_LEN).collect();
    let cut = head.len() < name.len();
    head = format!("\"{}\"", head.escape_default());
    if cut {
        head.push('…');
    }
    head
}

/// Check a design name: 1 to [`MAX_NAME_LEN`] characters from `A–Z`, `a–z`,
/// `0–9`, `_`, `-` and `.`, not starting with `.` and without `..` — so that
/// `<name>.rs` and the other generated files are plain file names inside the
/// output directory, and the name is safe wherever it is printed.
///
/// ```
/// use hinf::design::{check_name, NameRule};
/// assert!(check_name("smith-k0.5").is_ok());
/// assert_eq!(check_name("../escaped"), Err(NameRule::Character { ch: '/' }));
/// assert_eq!(check_name(".hidden"), Err(NameRule::LeadingDot));
/// assert_eq!(check_name("a..b"), Err(NameRule::DoubleDot));
/// assert_eq!(check_name("a\nb"), Err(NameRule::Character { ch: '\n' }));
/// ```
pub fn check_name(name: &str) -> Result<(), NameRule> {
    if name.is_empty() {
        return Err(NameRule::Empty);
    }
    if let Some(ch) = name
        .chars()
        .find(|c| !(c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.')))
    {
        return Err(NameRule::Character { ch });
    }
    if name.len() > MAX_NAME_LEN {
        return Err(NameRule::TooLong { len: name.len() });
    }
    if name.starts_with('.') {
        return Err(NameRule::LeadingDot);
    }
    if name.contains("..") {
        return Err(NameRule::DoubleDot);
    }
    Ok(())
}

/// `line L, column C: ` for a located error in a text without a file name.
fn at_prefix(at: Option<Location>) -> String {
    at.map_or(String::new(), |l| {
        format!("line {}, column {}: ", l.line, l.column)
    })
}

/// `path:line:column: condition`, or `path: condition` without a place.
fn in_file(path: &std::path::Path, error: &DesignError) -> String {
    match error.location() {
        Some(l) => format!("{}:{l}: {}", path.display(), error.condition()),
        None => format!("{}: {error}", path.display()),
    }
}

/// One line, whatever the text holds.
fn one_line(text: &str) -> String {
    text.lines()
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .collect::<Vec<_>>()
        .join("; ")
}

/// The dotted keys a schema error is about (`plant.delay`, or `plant` for an
/// unknown or missing key of that table), if toml knows them. toml keeps them
/// private; its Display shows them on the line after the message, as
/// ``in `plant.delay` ``, when it has no input to quote a snippet from. Should
/// that form change, the keys are left out (the place is still given).
fn schema_keys(e: &toml::de::Error) -> Option<String> {
    let mut bare = e.clone();
    bare.set_input(None);
    let shown = bare.to_string();
    let keys = shown
        .strip_prefix(e.message())?
        .trim()
        .strip_prefix("in `")?
        .strip_suffix('`')?;
    (!keys.is_empty() && !keys.contains('\n')).then(|| keys.to_string())
}

impl DesignError {
    /// The design file the problem is in, when the design was loaded from one.
    pub fn path(&self) -> Option<&std::path::Path> {
        match self {
            DesignError::Read { path, .. } | DesignError::File { path, .. } => Some(path),
            _ => None,
        }
    }

    /// Where in the text the problem is, when toml's error gives a span.
    pub fn location(&self) -> Option<Location> {
        match self {
            DesignError::Syntax { at, .. } | DesignError::Schema { at, .. } => *at,
            DesignError::File { error, .. } => error.location(),
            _ => None,
        }
    }

    /// The problem without the file it is in (what to match on): the error
    /// inside [`DesignError::File`], any other error itself.
    pub fn cause(&self) -> &DesignError {
        match self {
            DesignError::File { error, .. } => error.cause(),
            other => other,
        }
    }

    /// The violated condition alone: the message without the file or the place.
    fn condition(&self) -> String {
        match self {
            DesignError::Syntax { message, .. } => format!("TOML syntax: {message}"),
            DesignError::Schema { message, .. } => format!("design schema: {message}"),
            DesignError::File { error, .. } => error.condition(),
            other => other.to_string(),
        }
    }

    /// A TOML syntax error of `text`, located by its span.
    fn syntax(text: &str, e: &toml::de::Error) -> DesignError {
        DesignError::Syntax {
            at: e.span().map(|s| Location::of_offset(text, s.start)),
            message: one_line(e.message()),
        }
    }

    /// A schema error of `text`, located by its span and naming the key
    /// (or table) toml says it is about.
    fn schema(text: &str, e: &toml::de::Error) -> DesignError {
        let message = one_line(e.message());
        DesignError::Schema {
            at: e.span().map(|s| Location::of_offset(text, s.start)),
            message: match schema_keys(e) {
                Some(keys) => format!("`{keys}`: {message}"),
                None => message,
            },
        }
    }
}

mod raw {
    //! The file as written, before validation.
    use serde::Deserialize;

    #[derive(Deserialize)]
    #[serde(deny_unknown_fields)]
    pub struct File {
        pub name: String,
        pub plant: Plant,
        pub noise: Option<Noise>,
        pub weights: Weights,
        pub design: DesignSection,
        pub discrete: Option<Discrete>,
        pub runtime: Option<Runtime>,
        pub sim: Option<Sim>,
    }

    #[derive(Deserialize)]
    #[serde(deny_unknown_fields)]
    pub struct Plant {
        pub num: Vec<f64>,
        pub den: Vec<f64>,
        pub delay: f64,
        pub transport_delay: Option<f64>,
    }

    #[derive(Deserialize)]
    #[serde(deny_unknown_fields)]
    pub struct Noise {
        pub num: Vec<f64>,
    }

    #[derive(Deserialize)]
    #[serde(deny_unknown_fields)]
    pub struct Weights {
        pub s_num: Vec<f64>,
        pub s_den: Vec<f64>,
        pub m_num: Option<Vec<f64>>,
        pub m_den: Option<Vec<f64>>,
        pub m: Option<MWeight>,
    }

    /// `m = { form = "ks" | "pade", k = … }`.
    #[derive(Deserialize)]
    #[serde(deny_unknown_fields)]
    pub struct MWeight {
        pub form: MWeightForm,
        pub k: f64,
    }

    #[derive(Deserialize, Clone, Copy)]
    #[serde(rename_all = "lowercase")]
    pub enum MWeightForm {
        Ks,
        Pade,
    }

    #[derive(Deserialize, Clone, Copy)]
    #[serde(rename_all = "lowercase")]
    pub enum Scenario {
        Neglect,
        Pade,
        Smith,
        Exact,
    }

    #[derive(Deserialize)]
    #[serde(deny_unknown_fields)]
    pub struct DesignSection {
        pub scenario: Scenario,
        pub pade_order: Option<i64>,
        pub model_delay: Option<f64>,
        pub delay_bound: Option<f64>,
    }

    #[derive(Deserialize, Clone, Copy)]
    #[serde(rename_all = "lowercase")]
    pub enum Method {
        Tustin,
        Zoh,
        Matched,
    }

    #[derive(Deserialize)]
    #[serde(deny_unknown_fields)]
    pub struct Discrete {
        pub ts: Option<f64>,
        pub method: Option<Method>,
        pub prewarp: Option<f64>,
    }

    #[derive(Deserialize, Clone, Copy)]
    #[serde(rename_all = "lowercase")]
    pub enum Format {
        F32,
        F64,
        Q31,
    }

    #[derive(Deserialize)]
    #[serde(deny_unknown_fields)]
    pub struct Runtime {
        pub format: Option<Format>,
        pub u_min: Option<f64>,
        pub u_max: Option<f64>,
    }

    #[derive(Deserialize)]
    #[serde(deny_unknown_fields)]
    pub struct Sim {
        pub t_end: Option<f64>,
        pub dt: Option<f64>,
        pub reference: Option<f64>,
        pub load_step: Option<f64>,
        pub load_time: Option<f64>,
        pub noise_std: Option<f64>,
        pub seed: Option<u64>,
    }
}

/// The M weight of `[weights]`: `m_num` and `m_den`, or `m = { form, k }`
/// expanded for a plant delay of `delay` s (never both, never neither).
fn m_weight_fields(
    w: &raw::Weights,
    delay: f64,
) -> Result<(Poly, Poly, Option<MWeight>), DesignError> {
    let both = |given: &str| DesignError::Value {
        field: "weights.m",
        reason: format!(
            "`m = {{ form, k }}` and `{given}` both give the M weight: keep one (the form, or the coefficient lists m_num and m_den)"
        ),
    };
    match (&w.m, &w.m_num, &w.m_den) {
        (Some(_), Some(_), _) => Err(both("m_num")),
        (Some(_), None, Some(_)) => Err(both("m_den")),
        (Some(m), None, None) => {
            let m = MWeight {
                form: match m.form {
                    raw::MWeightForm::Ks => MWeightForm::Ks,
                    raw::MWeightForm::Pade => MWeightForm::Pade,
                },
                k: m.k,
            };
            let (num, den) = m.expand(delay).map_err(|e| DesignError::Value {
                field: "weights.m",
                reason: e.to_string(),
            })?;
            check_size("weights.m", &num)?;
            Ok((num, den, Some(m)))
        }
        (None, Some(num), Some(den)) => Ok((
            poly_field("weights.m_num", num)?,
            poly_field("weights.m_den", den)?,
            None,
        )),
        (None, num, _) => Err(DesignError::Value {
            field: if num.is_none() {
                "weights.m_num"
            } else {
                "weights.m_den"
            },
            reason: "the M weight needs `m_num` and `m_den` (highest power first), or `m = { form = \"ks\" | \"pade\", k = … }`".into(),
        }),
    }
}

/// Check one polynomial of the file (highest power first) and convert it.
fn poly_field(field: &'static str, desc: &[f64]) -> Result<Poly, DesignError> {
    if desc.is_empty() {
        return Err(DesignError::EmptyPolynomial { field });
    }
    if desc.iter().any(|c| !c.is_finite()) {
        return Err(DesignError::NonFinite { field });
    }
    if desc[0] == 0.0 {
        return Err(DesignError::ZeroLeading { field });
    }
    let p = Poly::from_desc(desc);
    check_size(field, &p)?;
    Ok(p)
}

/// The degree and coefficient-spread bounds ([`MAX_POLY_DEGREE`],
/// [`MAX_COEFF_RANGE`]) of one polynomial (finite coefficients).
fn check_size(field: &'static str, p: &Poly) -> Result<(), DesignError> {
    if p.degree() > MAX_POLY_DEGREE {
        return Err(DesignError::Degree {
            field,
            degree: p.degree(),
            max: MAX_POLY_DEGREE,
        });
    }
    let nonzero = p.coeffs().iter().filter(|c| **c != 0.0).map(|c| c.abs());
    let (lo, hi) = nonzero.fold((f64::INFINITY, 0.0f64), |(lo, hi), c| {
        (lo.min(c), hi.max(c))
    });
    // hi/lo overflows to +inf for a spread beyond f64 (1e300 over 1e-10):
    // that is above the limit too.
    let range = if hi > 0.0 { hi / lo } else { 1.0 };
    if range > MAX_COEFF_RANGE {
        return Err(DesignError::CoefficientRange {
            field,
            range,
            max: MAX_COEFF_RANGE,
        });
    }
    Ok(())
}

/// Check an in-memory polynomial (lowest power first, as stored).
fn check_poly(field: &'static str, p: &Poly) -> Result<(), DesignError> {
    if p.is_zero() {
        return Err(DesignError::EmptyPolynomial { field });
    }
    if !p.is_finite() {
        return Err(DesignError::NonFinite { field });
    }
    check_size(field, p)
}

fn delay_field(field: &'static str, value: f64) -> Result<f64, DesignError> {
    if value.is_finite() && value >= 0.0 {
        Ok(value)
    } else {
        Err(DesignError::Delay { field, value })
    }
}

fn positive(field: &'static str, value: f64) -> Result<f64, DesignError> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(DesignError::Value {
            field,
            reason: format!("{value} must be finite and > 0"),
        })
    }
}

fn finite(field: &'static str, value: f64) -> Result<f64, DesignError> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(DesignError::Value {
            field,
            reason: format!("{value} must be finite"),
        })
    }
}

impl Design {
    /// Parse and validate a design from TOML text. A TOML syntax or schema
    /// error carries its line and column in the text.
    pub fn from_toml_str(text: &str) -> Result<Design, DesignError> {
        Design::from_toml_str_with(text, &Overrides::default())
    }

    /// As [`Design::from_toml_str`], with the command line's [`Overrides`]
    /// applied to the file's values before the defaults that depend on them
    /// (the certificates' K) are derived.
    pub fn from_toml_str_with(text: &str, overrides: &Overrides) -> Result<Design, DesignError> {
        use serde::Deserialize as _;
        let de = toml::de::Deserializer::parse(text).map_err(|e| DesignError::syntax(text, &e))?;
        let mut file = raw::File::deserialize(de).map_err(|e| DesignError::schema(text, &e))?;
        if let Some(t) = overrides.transport_delay {
            file.plant.transport_delay = Some(t);
        }
        Design::from_raw(file)
    }

    /// Read, parse and validate a design file. Any error names the file
    /// ([`DesignError::Read`], or [`DesignError::File`] around the problem
    /// found in the text).
    pub fn load(path: &std::path::Path) -> Result<Design, DesignError> {
        Design::load_with(path, &Overrides::default())
    }

    /// As [`Design::load`], with [`Overrides`].
    pub fn load_with(path: &std::path::Path, overrides: &Overrides) -> Result<Design, DesignError> {
        let text = std::fs::read_to_string(path).map_err(|source| DesignError::Read {
            path: path.to_path_buf(),
            source,
        })?;
        Design::from_toml_str_with(&text, overrides).map_err(|error| DesignError::File {
            path: path.to_path_buf(),
            error: Box::new(error),
        })
    }

    fn from_raw(f: raw::File) -> Result<Design, DesignError> {
        let plant = Plant {
            num: poly_field("plant.num", &f.plant.num)?,
            den: poly_field("plant.den", &f.plant.den)?,
            delay: delay_field("plant.delay", f.plant.delay)?,
            transport_delay: match f.plant.transport_delay {
                Some(t) => delay_field("plant.transport_delay", t)?,
                None => 0.0,
            },
        };
        let noise = match f.noise {
            Some(n) => Some(poly_field("noise.num", &n.num)?),
            None => None,
        };
        let (m_num, m_den, m_shorthand) = m_weight_fields(&f.weights, plant.delay)?;
        let weights = Weights {
            s_num: poly_field("weights.s_num", &f.weights.s_num)?,
            s_den: poly_field("weights.s_den", &f.weights.s_den)?,
            m_num,
            m_den,
            m_shorthand,
        };
        let d = &f.design;
        let bound = |default: f64| match d.delay_bound {
            Some(k) => delay_field("design.delay_bound", k),
            None => Ok(default),
        };
        let scenario = match d.scenario {
            raw::Scenario::Neglect => {
                if d.pade_order.is_some() {
                    return Err(DesignError::MisplacedKey {
                        key: "pade_order",
                        scenario: "neglect",
                    });
                }
                if d.model_delay.is_some() {
                    return Err(DesignError::MisplacedKey {
                        key: "model_delay",
                        scenario: "neglect",
                    });
                }
                Scenario::Neglect {
                    delay_bound: bound(plant.loop_delay())?,
                }
            }
            raw::Scenario::Pade => {
                if d.model_delay.is_some() {
                    return Err(DesignError::MisplacedKey {
                        key: "model_delay",
                        scenario: "pade",
                    });
                }
                let order = d.pade_order.unwrap_or(1);
                if order < 1 || order > MAX_PADE_ORDER as i64 {
                    return Err(DesignError::PadeOrder {
                        order,
                        max: MAX_PADE_ORDER,
                    });
                }
                Scenario::Pade {
                    order: order as usize,
                    delay_bound: bound(plant.delay)?,
                }
            }
            raw::Scenario::Smith => {
                if d.pade_order.is_some() {
                    return Err(DesignError::MisplacedKey {
                        key: "pade_order",
                        scenario: "smith",
                    });
                }
                let model_delay = match d.model_delay {
                    Some(t) => delay_field("design.model_delay", t)?,
                    None => plant.delay,
                };
                Scenario::Smith {
                    model_delay,
                    delay_bound: bound((plant.loop_delay() - model_delay).abs())?,
                }
            }
            raw::Scenario::Exact => {
                for (key, given) in [
                    ("pade_order", d.pade_order.is_some()),
                    ("model_delay", d.model_delay.is_some()),
                ] {
                    if given {
                        return Err(DesignError::MisplacedKey {
                            key,
                            scenario: "exact",
                        });
                    }
                }
                Scenario::Exact {
                    delay_bound: bound(plant.transport_delay)?,
                }
            }
        };
        let discrete = match f.discrete {
            None => DiscreteSpec::default(),
            Some(r) => {
                let def = DiscreteSpec::default();
                let method = match r.method {
                    None => def.method,
                    Some(raw::Method::Tustin) => Method::Tustin,
                    Some(raw::Method::Zoh) => Method::Zoh,
                    Some(raw::Method::Matched) => Method::Matched,
                };
                let prewarp = match r.prewarp {
                    None => None,
                    Some(w) => {
                        if method != Method::Tustin {
                            return Err(DesignError::Value {
                                field: "discrete.prewarp",
                                reason: "prewarping applies to method \"tustin\" only".into(),
                            });
                        }
                        Some(positive("discrete.prewarp", w)?)
                    }
                };
                DiscreteSpec {
                    ts: positive("discrete.ts", r.ts.unwrap_or(def.ts))?,
                    method,
                    prewarp,
                }
            }
        };
        let runtime = match f.runtime {
            None => RuntimeSpec::default(),
            Some(r) => {
                let def = RuntimeSpec::default();
                let format = match r.format {
                    None => def.format,
                    Some(raw::Format::F32) => NumberFormat::F32,
                    Some(raw::Format::F64) => NumberFormat::F64,
                    Some(raw::Format::Q31) => NumberFormat::Q31,
                };
                let u_min = finite("runtime.u_min", r.u_min.unwrap_or(def.u_min))?;
                let u_max = finite("runtime.u_max", r.u_max.unwrap_or(def.u_max))?;
                if u_min >= u_max {
                    return Err(DesignError::Value {
                        field: "runtime.u_min",
                        reason: format!("u_min = {u_min} must be below u_max = {u_max}"),
                    });
                }
                RuntimeSpec {
                    format,
                    u_min,
                    u_max,
                }
            }
        };
        let sim = match f.sim {
            None => SimSpec::default(),
            Some(r) => {
                let def = SimSpec::default();
                let noise_std = finite("sim.noise_std", r.noise_std.unwrap_or(def.noise_std))?;
                if noise_std < 0.0 {
                    return Err(DesignError::Value {
                        field: "sim.noise_std",
                        reason: format!("{noise_std} must be ≥ 0"),
                    });
                }
                SimSpec {
                    t_end: positive("sim.t_end", r.t_end.unwrap_or(def.t_end))?,
                    dt: positive("sim.dt", r.dt.unwrap_or(def.dt))?,
                    reference: finite("sim.reference", r.reference.unwrap_or(def.reference))?,
                    load_step: finite("sim.load_step", r.load_step.unwrap_or(def.load_step))?,
                    load_time: delay_field("sim.load_time", r.load_time.unwrap_or(def.load_time))?,
                    noise_std,
                    seed: r.seed.unwrap_or(def.seed),
                }
            }
        };
        let design = Design {
            name: f.name,
            problem: Problem {
                plant,
                noise,
                weights,
                scenario,
            },
            deploy: DeploySpec { discrete, runtime },
            sim,
        };
        design.validate()?;
        Ok(design)
    }

    /// Re-check the values a design built in code must satisfy (the same
    /// conditions the parser enforces on the name, polynomials, delays and
    /// the Padé order).
    pub fn validate(&self) -> Result<(), DesignError> {
        self.check_name()?;
        self.problem.validate()
    }

    /// The name rule of [`check_name`], as a [`DesignError::Name`].
    pub fn check_name(&self) -> Result<(), DesignError> {
        check_name(&self.name).map_err(|rule| DesignError::Name {
            name: self.name.clone(),
            rule,
        })
    }

    /// The same design with the M weight's numerator multiplied by `k`. A
    /// weight given by its form keeps the form, with its gain multiplied by
    /// `k` (the numerator is then the form's expansion, so the design equals
    /// the one its `to_toml` describes).
    pub fn with_m_scale(&self, k: f64) -> Design {
        let mut d = self.clone();
        let delay = d.problem.plant.delay;
        let w = &mut d.problem.weights;
        match w.shorthand_in_use(delay) {
            Some(m) => {
                let m = m.scaled(k);
                // A gain that scaling made 0 or infinite cannot be written as
                // a form: fall back to the scaled coefficients.
                match m.expand(delay) {
                    Ok((num, den)) => {
                        (w.m_num, w.m_den, w.m_shorthand) = (num, den, Some(m));
                    }
                    Err(_) => {
                        w.m_num = w.m_num.scale(k);
                        w.m_shorthand = None;
                    }
                }
            }
            None => {
                w.m_num = w.m_num.scale(k);
                w.m_shorthand = None;
            }
        }
        d
    }

    /// The design as a design file (every section written out, defaults
    /// included): `Design::from_toml_str(&d.to_toml())` gives `d` back.
    pub fn to_toml(&self) -> String {
        design_toml(self)
    }
}

impl Weights {
    /// The M weight's form, when it is given (`m_shorthand`) and `m_num`/
    /// `m_den` still are its expansion for a plant delay of `delay` s; `None`
    /// when the polynomials were changed since (they then speak for the weight).
    pub fn shorthand_in_use(&self, delay: f64) -> Option<MWeight> {
        let m = self.m_shorthand?;
        let (num, den) = m.expand(delay).ok()?;
        (num == self.m_num && den == self.m_den).then_some(m)
    }
}

impl Problem {
    /// Re-check the values a design built in code must satisfy (the same
    /// conditions the parser enforces on polynomials — finite, nonzero, of
    /// degree at most [`MAX_POLY_DEGREE`] and spread at most
    /// [`MAX_COEFF_RANGE`] — delays and the Padé order).
    pub fn validate(&self) -> Result<(), DesignError> {
        check_poly("plant.num", &self.plant.num)?;
        check_poly("plant.den", &self.plant.den)?;
        delay_field("plant.delay", self.plant.delay)?;
        delay_field("plant.transport_delay", self.plant.transport_delay)?;
        if let Some(c) = &self.noise {
            check_poly("noise.num", c)?;
        }
        check_poly("weights.s_num", &self.weights.s_num)?;
        check_poly("weights.s_den", &self.weights.s_den)?;
        check_poly("weights.m_num", &self.weights.m_num)?;
        check_poly("weights.m_den", &self.weights.m_den)?;
        if let Some(m) = &self.weights.m_shorthand {
            m.expand(self.plant.delay).map_err(|e| DesignError::Value {
                field: "weights.m",
                reason: e.to_string(),
            })?;
        }
        match self.scenario {
            Scenario::Neglect { delay_bound } => {
                delay_field("design.delay_bound", delay_bound)?;
            }
            Scenario::Pade { order, delay_bound } => {
                if !(1..=MAX_PADE_ORDER).contains(&order) {
                    return Err(DesignError::PadeOrder {
                        order: order as i64,
                        max: MAX_PADE_ORDER,
                    });
                }
                delay_field("design.delay_bound", delay_bound)?;
            }
            Scenario::Smith {
                model_delay,
                delay_bound,
            } => {
                delay_field("design.model_delay", model_delay)?;
                delay_field("design.delay_bound", delay_bound)?;
            }
            Scenario::Exact { delay_bound } => {
                delay_field("design.delay_bound", delay_bound)?;
            }
        }
        Ok(())
    }

    /// The scenario's name as written in the file.
    pub fn scenario_name(&self) -> &'static str {
        match self.scenario {
            Scenario::Neglect { .. } => "neglect",
            Scenario::Pade { .. } => "pade",
            Scenario::Smith { .. } => "smith",
            Scenario::Exact { .. } => "exact",
        }
    }

    /// The synthesis model G0: B/A for neglect, smith and exact, B·P(−s)/(A·P(s)) for pade.
    pub fn synthesis_model(&self) -> Rational {
        let b = self.plant.num.clone();
        let a = self.plant.den.clone();
        match self.scenario {
            Scenario::Pade { order, .. } => {
                let p = crate::model::pade::pade_denominator(order, self.plant.delay);
                Rational::new(&b * &p.adjoint(), &a * &p)
            }
            _ => Rational::new(b, a),
        }
    }

    /// The noise numerator C over the synthesis model's denominator: C/A is
    /// the process's disturbance model (C = A without `[noise]`), carried
    /// over A·P(s) as C·P(s) for pade
    /// ([`crate::synthesis::plant_checks::noise_numerator`]).
    pub fn noise_numerator(&self) -> Poly {
        crate::synthesis::plant_checks::noise_numerator(self)
    }

    /// K, s: the delay bound of the scenario's certificate.
    pub fn delay_bound(&self) -> f64 {
        match self.scenario {
            Scenario::Neglect { delay_bound }
            | Scenario::Pade { delay_bound, .. }
            | Scenario::Smith { delay_bound, .. }
            | Scenario::Exact { delay_bound } => delay_bound,
        }
    }

    /// The same problem with the transport delay folded into the plant's
    /// delay: the real loop as the exact theory sees it (γ_exact of the
    /// loop a link closes).
    pub fn with_loop_delay(&self) -> Problem {
        let mut p = self.clone();
        p.plant.delay = p.plant.loop_delay();
        p.plant.transport_delay = 0.0;
        p
    }

    /// The Smith predictor's model delay T2, s (smith only).
    pub fn smith_model_delay(&self) -> Option<f64> {
        match self.scenario {
            Scenario::Smith { model_delay, .. } => Some(model_delay),
            _ => None,
        }
    }
}

fn toml_list(p: &Poly) -> String {
    let items: Vec<String> = p.to_desc().iter().map(|c| format!("{c:?}")).collect();
    format!("[{}]", items.join(", "))
}

/// The design as a TOML design file (every section written out).
fn design_toml(d: &Design) -> String {
    let mut s = format!("name = {:?}\n\n[plant]\n", d.name);
    let _ = writeln!(s, "num = {}", toml_list(&d.problem.plant.num));
    let _ = writeln!(s, "den = {}", toml_list(&d.problem.plant.den));
    let _ = writeln!(s, "delay = {:?}", d.problem.plant.delay);
    if d.problem.plant.transport_delay != 0.0 {
        let _ = writeln!(s, "transport_delay = {:?}", d.problem.plant.transport_delay);
    }
    s.push('\n');
    if let Some(c) = &d.problem.noise {
        let _ = writeln!(s, "[noise]\nnum = {}\n", toml_list(c));
    }
    let w = &d.problem.weights;
    let m = match w.shorthand_in_use(d.problem.plant.delay) {
        Some(m) => m.toml(),
        None => format!(
            "m_num = {}\nm_den = {}",
            toml_list(&w.m_num),
            toml_list(&w.m_den)
        ),
    };
    let _ = writeln!(
        s,
        "[weights]\ns_num = {}\ns_den = {}\n{m}\n",
        toml_list(&w.s_num),
        toml_list(&w.s_den),
    );
    match &d.problem.scenario {
        Scenario::Neglect { delay_bound } => {
            let _ = writeln!(
                s,
                "[design]\nscenario = \"neglect\"\ndelay_bound = {delay_bound:?}\n"
            );
        }
        Scenario::Pade { order, delay_bound } => {
            let _ = writeln!(
                s,
                "[design]\nscenario = \"pade\"\npade_order = {order}\ndelay_bound = {delay_bound:?}\n"
            );
        }
        Scenario::Smith {
            model_delay,
            delay_bound,
        } => {
            let _ = writeln!(
                s,
                "[design]\nscenario = \"smith\"\nmodel_delay = {model_delay:?}\ndelay_bound = {delay_bound:?}\n"
            );
        }
        Scenario::Exact { delay_bound } => {
            let _ = writeln!(
                s,
                "[design]\nscenario = \"exact\"\ndelay_bound = {delay_bound:?}\n"
            );
        }
    }
    let method = match d.deploy.discrete.method {
        Method::Tustin => "tustin",
        Method::Zoh => "zoh",
        Method::Matched => "matched",
    };
    let _ = writeln!(
        s,
        "[discrete]\nts = {:?}\nmethod = \"{method}\"",
        d.deploy.discrete.ts
    );
    if let Some(w) = d.deploy.discrete.prewarp {
        let _ = writeln!(s, "prewarp = {w:?}");
    }
    let format = match d.deploy.runtime.format {
        NumberFormat::F32 => "f32",
        NumberFormat::F64 => "f64",
        NumberFormat::Q31 => "q31",
    };
    let _ = writeln!(
        s,
        "\n[runtime]\nformat = \"{format}\"\nu_min = {:?}\nu_max = {:?}\n",
        d.deploy.runtime.u_min, d.deploy.runtime.u_max
    );
    let m = &d.sim;
    let _ = writeln!(
        s,
        "[sim]\nt_end = {:?}\ndt = {:?}\nreference = {:?}\nload_step = {:?}\nload_time = {:?}\nnoise_std = {:?}\nseed = {}",
        m.t_end, m.dt, m.reference, m.load_step, m.load_time, m.noise_std, m.seed
    );
    s
}

impl Default for DiscreteSpec {
    fn default() -> Self {
        DiscreteSpec {
            ts: 0.05,
            method: Method::Tustin,
            prewarp: None,
        }
    }
}

impl Default for RuntimeSpec {
    fn default() -> Self {
        RuntimeSpec {
            format: NumberFormat::F64,
            u_min: -10.0,
            u_max: 10.0,
        }
    }
}

impl Default for SimSpec {
    fn default() -> Self {
        SimSpec {
            t_end: 60.0,
            dt: 1e-3,
            reference: 1.0,
            load_step: 0.0,
            load_time: 30.0,
            noise_std: 0.0,
            seed: 1,
        }
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn to_toml_round_trips_every_shipped_design() {
        for (file, text) in crate::design::builtin::DESIGN_FILES {
            let d = Design::from_toml_str(text).unwrap();
            let back = Design::from_toml_str(&d.to_toml())
                .unwrap_or_else(|e| panic!("{file}: {e}\n{}", d.to_toml()));
            assert_eq!(back, d, "{file}");
            let scaled = d.with_m_scale(2.3351);
            assert_eq!(
                Design::from_toml_str(&scaled.to_toml()).unwrap(),
                scaled,
                "{file}"
            );
        }
    }

    use super::*;

    const PAPER: &str = r#"name = "x"
[plant]
num = [2.0]
den = [1.0, 3.0, 2.0]
delay = 3.0
[weights]
s_num = [1.0]
s_den = [1.0, 0.0]
m_num = [50.0, 0.0]
m_den = [1.0]
[design]
scenario = "neglect"
"#;

    fn with_design(section: &str) -> Design {
        let text = PAPER.replace("scenario = \"neglect\"\n", section);
        Design::from_toml_str(&text).unwrap()
    }

    #[test]
    fn delay_bound_defaults_follow_the_scenario() {
        assert_eq!(
            with_design("scenario = \"neglect\"\n")
                .problem
                .delay_bound(),
            3.0
        );
        assert_eq!(
            with_design("scenario = \"pade\"\n").problem.delay_bound(),
            3.0
        );
        let smith = with_design("scenario = \"smith\"\nmodel_delay = 3.5\n");
        assert_eq!(smith.problem.delay_bound(), 0.5);
        assert_eq!(smith.problem.smith_model_delay(), Some(3.5));
        let given = with_design("scenario = \"smith\"\nmodel_delay = 3.5\ndelay_bound = 1.5\n");
        assert_eq!(given.problem.delay_bound(), 1.5);
        assert_eq!(
            with_design("scenario = \"neglect\"\n")
                .problem
                .smith_model_delay(),
            None
        );
    }

    /// `scenario = "exact"`: its delay bound (default 0), B/A as its model,
    /// the round trip, and the other scenarios' keys refused by name.
    #[test]
    fn the_exact_scenario_parses_and_refuses_the_other_keys() {
        let d = with_design("scenario = \"exact\"\n");
        assert_eq!(d.problem.scenario, Scenario::Exact { delay_bound: 0.0 });
        assert_eq!(d.problem.scenario_name(), "exact");
        assert_eq!(d.problem.synthesis_model().den, d.problem.plant.den);
        let given = with_design("scenario = \"exact\"\ndelay_bound = 0.15\n");
        assert_eq!(given.problem.delay_bound(), 0.15);
        assert_eq!(Design::from_toml_str(&given.to_toml()).unwrap(), given);
        for key in ["pade_order = 1", "model_delay = 3.0"] {
            let text = PAPER.replace(
                "scenario = \"neglect\"\n",
                &format!("scenario = \"exact\"\n{key}\n"),
            );
            let e = Design::from_toml_str(&text).unwrap_err();
            let name = key.split(' ').next().unwrap();
            assert!(
                matches!(e, DesignError::MisplacedKey { key, scenario: "exact" } if key == name),
                "{e:?}"
            );
            assert_eq!(
                e.to_string(),
                format!("key `{name}` does not apply to scenario \"exact\"")
            );
        }
    }

    #[test]
    fn pade_model_and_default_noise() {
        let d = with_design("scenario = \"pade\"\npade_order = 1\n");
        let g0 = d.problem.synthesis_model();
        // B·P(−s) = 2(1 − 1.5 s), A·P(s) = (s² + 3s + 2)(1.5 s + 1).
        assert_eq!(g0.num.to_desc(), vec![-3.0, 2.0]);
        assert_eq!(g0.den.to_desc(), vec![1.5, 5.5, 6.0, 2.0]);
        assert_eq!(d.problem.noise_numerator(), g0.den);
        let neglect = with_design("scenario = \"neglect\"\n");
        assert_eq!(
            neglect.problem.synthesis_model().den,
            neglect.problem.plant.den
        );
        assert_eq!(neglect.problem.noise_numerator(), neglect.problem.plant.den);
    }

    #[test]
    fn m_scale_multiplies_the_m_numerator_only() {
        let d = with_design("scenario = \"neglect\"\n").with_m_scale(2.0);
        assert_eq!(d.problem.weights.m_num.to_desc(), vec![100.0, 0.0]);
        assert_eq!(d.problem.weights.m_den.to_desc(), vec![1.0]);
        assert_eq!(d.problem.weights.s_num.to_desc(), vec![1.0]);
    }

    /// The two forms as `m = { form, k }` give the shipped designs' own
    /// coefficient lists bit for bit (fig5-k50's `[50, 0]`, fig6-k10's
    /// `[10·π/3, 10]` as written there).
    #[test]
    fn m_weight_forms_expand_to_the_shipped_coefficients() {
        for (file, form) in [
            ("fig5-k50", "m = { form = \"ks\", k = 50.0 }"),
            ("fig6-k10", "m = { form = \"pade\", k = 10.0 }"),
            ("smith-k0.5", "m = { form = \"ks\", k = 0.5 }"),
        ] {
            let text = crate::design::builtin::DESIGN_FILES
                .iter()
                .find(|(f, _)| f.contains(file))
                .map(|(_, t)| *t)
                .unwrap();
            let explicit = Design::from_toml_str(text).unwrap();
            let lines: Vec<&str> = text
                .lines()
                .filter(|l| !l.starts_with("m_num") && !l.starts_with("m_den"))
                .collect();
            let short_text = lines
                .join("\n")
                .replace("[weights]", &format!("[weights]\n{form}"));
            let short =
                Design::from_toml_str(&short_text).unwrap_or_else(|e| panic!("{file}: {e}"));
            assert_eq!(
                short.problem.weights.m_num, explicit.problem.weights.m_num,
                "{file}"
            );
            assert_eq!(
                short.problem.weights.m_den, explicit.problem.weights.m_den,
                "{file}"
            );
            assert!(short.problem.weights.m_shorthand.is_some());
            // to_toml keeps the form; the round trip gives the same design.
            let back = short.to_toml();
            assert!(back.contains(form), "{back}");
            assert!(!back.contains("m_num"), "{back}");
            assert_eq!(Design::from_toml_str(&back).unwrap(), short);
            // Scaling keeps the form, with k scaled, and round-trips too.
            let scaled = short.with_m_scale(2.5);
            let m = scaled.problem.weights.m_shorthand.unwrap();
            assert_eq!(m.k, 2.5 * short.problem.weights.m_shorthand.unwrap().k);
            assert_eq!(Design::from_toml_str(&scaled.to_toml()).unwrap(), scaled);
            // The explicit form stays explicit.
            assert!(explicit.to_toml().contains("m_num = ["));
            assert!(
                explicit
                    .with_m_scale(2.5)
                    .problem
                    .weights
                    .m_shorthand
                    .is_none()
            );
        }
    }

    #[test]
    fn m_weight_form_refusals_name_the_fix() {
        let text = |weights: &str| PAPER.replace("m_num = [50.0, 0.0]\nm_den = [1.0]\n", weights);
        let refused = |weights: &str| -> String {
            match Design::from_toml_str(&text(weights)) {
                Err(
                    e @ DesignError::Value {
                        field: "weights.m" | "weights.m_num" | "weights.m_den",
                        ..
                    },
                ) => e.to_string(),
                other => panic!("{weights}: {other:?}"),
            }
        };
        let both = refused("m = { form = \"ks\", k = 1.0 }\nm_num = [1.0, 0.0]\nm_den = [1.0]\n");
        assert!(both.contains("keep one"), "{both}");
        let both = refused("m = { form = \"ks\", k = 1.0 }\nm_den = [1.0]\n");
        assert!(both.contains("`m_den`"), "{both}");
        let none = refused("");
        assert!(none.contains("m = { form"), "{none}");
        let half = refused("m_num = [1.0, 0.0]\n");
        assert!(half.starts_with("`weights.m_den`"), "{half}");
        for k in ["0.0", "-1.0", "nan", "inf"] {
            let bad = refused(&format!("m = {{ form = \"ks\", k = {k} }}\n"));
            assert!(bad.contains("must be finite and > 0"), "{bad}");
        }
        let no_delay = PAPER.replace("delay = 3.0", "delay = 0.0").replace(
            "m_num = [50.0, 0.0]\nm_den = [1.0]\n",
            "m = { form = \"pade\", k = 1.0 }\n",
        );
        let e = Design::from_toml_str(&no_delay).unwrap_err().to_string();
        assert!(e.contains("use form \"ks\""), "{e}");
        // An unknown form or key is a schema error.
        assert!(matches!(
            Design::from_toml_str(&text("m = { form = \"kss\", k = 1.0 }\n")),
            Err(DesignError::Schema { .. })
        ));
        assert!(matches!(
            Design::from_toml_str(&text("m = { form = \"ks\", k = 1.0, t = 2.0 }\n")),
            Err(DesignError::Schema { .. })
        ));
    }

    #[test]
    fn optional_sections_default_and_validate() {
        let d = with_design("scenario = \"neglect\"\n");
        assert_eq!(d.deploy.discrete, DiscreteSpec::default());
        assert_eq!(d.deploy.runtime, RuntimeSpec::default());
        assert_eq!(d.sim, SimSpec::default());
        let text = format!(
            "{PAPER}[discrete]\nts = 0.01\nmethod = \"zoh\"\n[runtime]\nformat = \"q31\"\n"
        );
        let d = Design::from_toml_str(&text).unwrap();
        assert_eq!(
            (d.deploy.discrete.ts, d.deploy.discrete.method),
            (0.01, Method::Zoh)
        );
        assert_eq!(d.deploy.runtime.format, NumberFormat::Q31);
        let bad = format!("{PAPER}[discrete]\nts = 0.0\n");
        assert!(matches!(
            Design::from_toml_str(&bad),
            Err(DesignError::Value {
                field: "discrete.ts",
                ..
            })
        ));
        let bad = format!("{PAPER}[runtime]\nu_min = 1.0\nu_max = -1.0\n");
        assert!(matches!(
            Design::from_toml_str(&bad),
            Err(DesignError::Value { .. })
        ));
        let bad = format!("{PAPER}[discrete]\nmethod = \"zoh\"\nprewarp = 1.0\n");
        assert!(matches!(
            Design::from_toml_str(&bad),
            Err(DesignError::Value { .. })
        ));
    }

    #[test]
    fn every_shipped_design_parses() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../designs");
        for entry in std::fs::read_dir(dir).unwrap() {
            let path = entry.unwrap().path();
            if path.extension().is_some_and(|e| e == "toml") {
                Design::load(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            }
        }
    }

    #[test]
    fn location_counts_lines_and_characters_from_one() {
        let text = "one\ntwo\nthree x\n";
        let at = |needle: &str| Location::of_offset(text, text.find(needle).unwrap());
        // `x` is the 7th character of the 3rd line.
        assert_eq!(at("x"), Location { line: 3, column: 7 });
        assert_eq!(at("one"), Location { line: 1, column: 1 });
        assert_eq!(at("two"), Location { line: 2, column: 1 });
        // The newline ending line 1 is its 4th column.
        assert_eq!(
            Location::of_offset(text, 3),
            Location { line: 1, column: 4 }
        );
        // Past the end: just after the last character (the start of line 4).
        assert_eq!(
            Location::of_offset(text, text.len() + 5),
            Location { line: 4, column: 1 }
        );
        assert_eq!(Location { line: 3, column: 7 }.to_string(), "3:7");
    }

    #[test]
    fn location_columns_are_characters_not_bytes() {
        // `é` and `ü` are two bytes each: `x` is byte 13 of line 2 but its 12th character.
        let text = "é = 1\nname = \"ü\" x";
        let x = text.find('x').unwrap();
        assert_eq!(
            Location::of_offset(text, x),
            Location {
                line: 2,
                column: 12
            }
        );
        // An offset inside `é` is `é`.
        assert_eq!(
            Location::of_offset(text, 1),
            Location { line: 1, column: 1 }
        );
        // CRLF line ends: the `\r` ends line 1, `b` starts line 2.
        let crlf = "a\r\nb";
        assert_eq!(
            Location::of_offset(crlf, crlf.find('b').unwrap()),
            Location { line: 2, column: 1 }
        );
    }

    #[test]
    fn a_toml_syntax_error_carries_its_line_and_column() {
        // Line 3, `num = @`: the bad value starts at column 7.
        let text = "name = \"x\"\n[plant]\nnum = @\n";
        let e = Design::from_toml_str(text).unwrap_err();
        assert!(matches!(e, DesignError::Syntax { .. }), "{e:?}");
        assert_eq!(e.location(), Some(Location { line: 3, column: 7 }), "{e}");
        assert!(e.path().is_none());
        let shown = e.to_string();
        assert!(
            shown.starts_with("line 3, column 7: TOML syntax: "),
            "{shown}"
        );
        assert_eq!(shown.lines().count(), 1, "{shown}");
        // An unclosed table header on line 2: toml stops at its end, column 7.
        let e = Design::from_toml_str("name = \"x\"\n[plant\n").unwrap_err();
        assert_eq!(e.location(), Some(Location { line: 2, column: 7 }), "{e}");
        // A key given twice: the second one, line 6 column 1.
        let twice = PAPER.replace("delay = 3.0\n", "delay = 3.0\ndelay = 2.0\n");
        let e = Design::from_toml_str(&twice).unwrap_err();
        assert_eq!(e.location(), Some(Location { line: 6, column: 1 }), "{e}");
    }

    #[test]
    fn a_schema_error_carries_its_place_and_names_the_key() {
        // PAPER line 3 is `num = [2.0]`: a number instead of a list, at column 7.
        let e = Design::from_toml_str(&PAPER.replace("num = [2.0]", "num = 2.0")).unwrap_err();
        assert!(
            matches!(&e, DesignError::Schema { message, .. } if message.contains("`plant.num`")),
            "{e:?}"
        );
        assert_eq!(e.location(), Some(Location { line: 3, column: 7 }), "{e}");
        // Line 5 is `delay = 3.0`: a string at column 9.
        let e = Design::from_toml_str(&PAPER.replace("delay = 3.0", "delay = \"3\"")).unwrap_err();
        assert_eq!(e.location(), Some(Location { line: 5, column: 9 }), "{e}");
        assert!(e.to_string().contains("`plant.delay`"), "{e}");
        // An unknown key added as line 6: named, with its table.
        let e = Design::from_toml_str(&PAPER.replace("delay = 3.0\n", "delay = 3.0\ngain = 1.0\n"))
            .unwrap_err();
        assert_eq!(e.location(), Some(Location { line: 6, column: 1 }), "{e}");
        let shown = e.to_string();
        assert!(
            shown.contains("unknown field `gain`") && shown.contains("`plant`"),
            "{shown}"
        );
        // A name outside the list (line 12, `scenario = "smyth"`, the value at column 12).
        let e = Design::from_toml_str(&PAPER.replace("\"neglect\"", "\"smyth\"")).unwrap_err();
        assert_eq!(
            e.location(),
            Some(Location {
                line: 12,
                column: 12
            }),
            "{e}"
        );
        assert!(e.to_string().contains("smyth"), "{e}");
        // A missing key: located at its table's header, `[plant]` on line 2.
        let e = Design::from_toml_str(&PAPER.replace("delay = 3.0\n", "")).unwrap_err();
        assert_eq!(e.location(), Some(Location { line: 2, column: 1 }), "{e}");
        assert!(e.to_string().contains("missing field `delay`"), "{e}");
    }

    #[test]
    fn load_names_the_file_in_one_line() {
        let dir = std::env::temp_dir().join(format!("hinf-design-errors-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        // Syntax error on line 5 (`delay 3.0`: `=` expected at column 7).
        let syntax = dir.join("syntax.toml");
        std::fs::write(&syntax, PAPER.replace("delay = 3.0", "delay 3.0")).unwrap();
        let e = Design::load(&syntax).unwrap_err();
        assert_eq!(e.path(), Some(syntax.as_path()));
        assert_eq!(e.location(), Some(Location { line: 5, column: 7 }));
        assert!(matches!(e.cause(), DesignError::Syntax { .. }), "{e:?}");
        let shown = e.to_string();
        let prefix = format!("{}:5:7: TOML syntax: ", syntax.display());
        assert!(shown.starts_with(&prefix), "{shown}");
        assert_eq!(shown.lines().count(), 1, "{shown}");
        // A value error has no place: `path: condition`.
        let value = dir.join("value.toml");
        std::fs::write(&value, PAPER.replace("delay = 3.0", "delay = -1.0")).unwrap();
        let e = Design::load(&value).unwrap_err();
        assert!(
            matches!(
                e.cause(),
                DesignError::Delay {
                    field: "plant.delay",
                    ..
                }
            ),
            "{e:?}"
        );
        assert_eq!(e.location(), None);
        assert_eq!(
            e.to_string(),
            format!(
                "{}: `plant.delay` = -1 must be a finite delay ≥ 0 s",
                value.display()
            )
        );
        // An unreadable file names itself.
        let missing = dir.join("missing.toml");
        let e = Design::load(&missing).unwrap_err();
        assert_eq!(e.path(), Some(missing.as_path()));
        assert!(
            e.to_string()
                .starts_with(&format!("{}: cannot read", missing.display())),
            "{e}"
        );
        std::fs::remove_dir_all(&dir).ok();
    }
}
