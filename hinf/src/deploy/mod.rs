//! Deployment: from a synthesis to the coefficient set a runtime steps.
//!
//! One design becomes one [`Generated`]: the law discretised
//! ([`discretise`]), factored into second-order sections ([`sections`]) and
//! quantised with its report ([`quantise`]), then the `controller_core`
//! [`CoefficientSet`], its blob (controller-core's codec: magic, version,
//! CRC32), Rust source whose const items build the same set and its f64, f32
//! and Q31 section tables ([`emit_rust`]), and the quantisation report as JSON.
//!
//! | stage | module | result |
//! |---|---|---|
//! | C0(s) → C0(z), G0(z), the delay in samples, the sampled-loop check | [`discretise`] | [`discretise::Discrete`] |
//! | sections, scaling, Q31 tables, quantisation report | [`sections`], [`quantise`] | [`quantise::Realisation`] |
//! | the set, the blob, Rust source, the report file | this module, [`emit_rust`] | [`Generated`] |
//!
//! Build scripts use the façade [`crate::codegen`], which runs this pipeline
//! over a directory of design files.

pub mod discretise;
pub mod exact_law;
pub mod quantise;
pub mod response;
pub mod scaling;
pub mod sections;

pub mod emit_rust;

use std::path::{Path, PathBuf};

use controller_core::coefficients::{Cascade, FORMAT_VERSION, MAX_SECTIONS, Q31Tables, SmithModel};
use controller_core::{BlobError, CoefficientSet, NumberFormat, SetError};
use serde::Serialize;

use crate::analysis::certificate::{Certificate, Certificates};
use crate::design::{Design, DesignError};
use crate::synthesis::{self, SynthError, Synthesis};
use discretise::{Discrete, DiscretiseError};
use quantise::{QuantiseError, QuantiseOptions, Realisation, ScaledCascade};

/// Blob buffer size: controller-core's largest accepted blob.
const BLOB_BUFFER: usize = controller_core::blob::MAX_BLOB_LEN;

/// Why a design could not be turned into a coefficient set.
#[derive(Debug, thiserror::Error)]
pub enum DeployError {
    /// The design file is invalid (the error names the file).
    #[error(transparent)]
    Design(DesignError),
    /// Synthesis failed.
    #[error("design `{name}`: synthesis failed: {source}")]
    Synthesis {
        /// The design's name.
        name: String,
        /// The problem.
        source: SynthError,
    },
    /// Discretisation or the sampled-loop check failed.
    #[error("design `{name}`: {source}")]
    Discretise {
        /// The design's name.
        name: String,
        /// The problem.
        source: DiscretiseError,
    },
    /// Quantisation failed, or the quantised law is unstable.
    #[error("design `{name}`: {source}")]
    Quantise {
        /// The design's name.
        name: String,
        /// The problem.
        source: QuantiseError,
    },
    /// More sections than controller-core holds.
    #[error("design `{name}`: the {cascade} needs {needed} sections, controller-core holds {max}")]
    TooManySections {
        /// The design's name.
        name: String,
        /// Which cascade.
        cascade: &'static str,
        /// Sections needed.
        needed: usize,
        /// [`MAX_SECTIONS`].
        max: usize,
    },
    /// The set failed controller-core's validation.
    #[error("design `{name}`: coefficient set rejected: {source}")]
    Set {
        /// The design's name.
        name: String,
        /// The violated condition.
        source: SetError,
    },
    /// The plant has no identity (only a plant built in code can get here).
    #[error("design `{name}`: plant identity: {source}")]
    PlantIdentity {
        /// The design's name.
        name: String,
        /// The violated condition.
        source: controller_core::identity::IdentityError,
    },
    /// Encoding the blob failed.
    #[error("design `{name}`: blob encoding: {source}")]
    Blob {
        /// The design's name.
        name: String,
        /// The problem.
        source: BlobError,
    },
    /// A design of a directory failed (the path names the file).
    #[error("{path}: {source}")]
    File {
        /// The design file.
        path: String,
        /// What went wrong with it.
        source: Box<DeployError>,
    },
    /// The exact law of a `scenario = "exact"` design failed (its synthesis,
    /// discretisation, Nyquist test with the true delay or set).
    #[error("design `{name}`: scenario \"exact\": {source}")]
    Exact {
        /// The design's name.
        name: String,
        /// The problem.
        source: ExactDeployError,
    },
    /// Writing or listing files failed.
    #[error("{path}: {source}")]
    Io {
        /// The path.
        path: String,
        /// The I/O error.
        source: std::io::Error,
    },
}

impl DeployError {
    /// True when the design is at fault (exit status 2): the file is invalid,
    /// it violates an assumption of the synthesis, or its law fails a check of
    /// its own settings (sampling, number format, section count). False for
    /// numerical failures, blob encoding and I/O (exit status 1).
    pub fn is_invalid_design(&self) -> bool {
        match self {
            DeployError::Design(_)
            | DeployError::Discretise { .. }
            | DeployError::Quantise { .. }
            | DeployError::TooManySections { .. }
            | DeployError::Set { .. }
            | DeployError::PlantIdentity { .. } => true,
            DeployError::Synthesis { source, .. } => source.is_invalid_design(),
            DeployError::Exact { source, .. } => source.is_invalid_design(),
            DeployError::File { source, .. } => source.is_invalid_design(),
            DeployError::Blob { .. } | DeployError::Io { .. } => false,
        }
    }
}

/// Where an exact design's deployment failed.
#[derive(Debug, thiserror::Error)]
pub enum ExactDeployError {
    /// The exact theory refused the problem or failed.
    #[error(transparent)]
    Synthesis(crate::exact::ExactError),
    /// The discrete law, its loop check or its set failed.
    #[error(transparent)]
    Law(exact_law::ExactLawError),
}

impl ExactDeployError {
    /// True when the design must change: the theory refuses it, or its law
    /// fails a check of the design's settings (sampling, sizes, loop).
    pub fn is_invalid_design(&self) -> bool {
        match self {
            ExactDeployError::Synthesis(e) => e.is_invalid_design(),
            ExactDeployError::Law(e) => !matches!(
                e,
                exact_law::ExactLawError::Reduction { .. }
                    | exact_law::ExactLawError::NonFiniteTap { .. }
                    | exact_law::ExactLawError::Blob(_)
            ),
        }
    }
}

/// Everything generated for one exact design (`scenario = "exact"`).
#[derive(Clone, Debug)]
pub struct ExactDeployment {
    /// The design's name.
    pub name: String,
    /// The Rust identifier of its module.
    pub ident: String,
    /// γ_exact of the continuous optimum.
    pub gamma_exact: f64,
    /// The set, blob, source, discrete law, its Nyquist tests and cost.
    pub generated: exact_law::ExactGenerated,
    /// The report (γ_exact, the discrete cost, the Nyquist verdicts) as pretty JSON.
    pub report_json: String,
}

/// The JSON report of an exact design's deployment.
#[derive(Serialize)]
struct ExactReportFile<'a> {
    name: &'a str,
    design_hash: String,
    plant_identity: String,
    scenario: &'static str,
    ts: f64,
    format: String,
    gamma_exact: f64,
    discrete_cost: exact_law::Cost,
    nyquist: exact_law::ExactLoopCheck,
    nyquist_q31: exact_law::ExactLoopCheck,
    fir_taps: usize,
    delay_samples: usize,
    allpass_delay: f64,
}

/// A deployed design of either kind: the polynomial pipeline ([`Generated`])
/// or the exact law ([`ExactDeployment`]).
#[derive(Clone, Debug)]
pub enum Deployment {
    /// Scenarios neglect, pade, smith.
    Polynomial(Box<Generated>),
    /// Scenario exact.
    Exact(Box<ExactDeployment>),
}

impl Deployment {
    /// The design's name.
    pub fn name(&self) -> &str {
        match self {
            Deployment::Polynomial(g) => &g.name,
            Deployment::Exact(x) => &x.name,
        }
    }
    /// The Rust identifier of its module.
    pub fn ident(&self) -> &str {
        match self {
            Deployment::Polynomial(g) => &g.ident,
            Deployment::Exact(x) => &x.ident,
        }
    }
    /// The coefficient set.
    pub fn set(&self) -> &CoefficientSet {
        match self {
            Deployment::Polynomial(g) => &g.set,
            Deployment::Exact(x) => &x.generated.set,
        }
    }
    /// The blob of the set.
    pub fn blob(&self) -> &[u8] {
        match self {
            Deployment::Polynomial(g) => &g.blob,
            Deployment::Exact(x) => &x.generated.blob,
        }
    }
    /// The module body (const items).
    pub fn rust_source(&self) -> &str {
        match self {
            Deployment::Polynomial(g) => &g.rust_source,
            Deployment::Exact(x) => &x.generated.rust_source,
        }
    }
    /// The report as pretty JSON.
    pub fn report_json(&self) -> &str {
        match self {
            Deployment::Polynomial(g) => &g.report_json,
            Deployment::Exact(x) => &x.report_json,
        }
    }
}

/// Everything generated for one design.
#[derive(Clone, Debug)]
pub struct Generated {
    /// The design's name.
    pub name: String,
    /// The Rust identifier of its module (`fig5-k50` → `fig5_k50`).
    pub ident: String,
    /// The coefficient set.
    pub set: CoefficientSet,
    /// The postcard blob of `set`.
    pub blob: Vec<u8>,
    /// The module body: const items.
    pub rust_source: String,
    /// The quantisation report (and the law's summary) as pretty JSON.
    pub report_json: String,
    /// The realisation (sections, Q31 tables, report).
    pub realisation: Realisation,
    /// The discrete law.
    pub law: Discrete,
}

/// The JSON report written next to the blob.
#[derive(Serialize)]
struct ReportFile<'a> {
    name: &'a str,
    design_hash: String,
    plant_identity: String,
    scenario: &'static str,
    lambda: f64,
    ts: f64,
    method: String,
    prewarp: Option<f64>,
    format: String,
    certificates: Option<Certificates>,
    discrete: &'a Discrete,
    quantisation: &'a quantise::Report,
}

/// FNV-1a (64 bit) of the design's full debug form: every field that shapes
/// the law changes the hash; stable for a given design and crate version.
pub fn design_hash(design: &Design) -> u64 {
    const OFFSET: u64 = 0xcbf2_9ce4_8422_2325;
    const PRIME: u64 = 0x0000_0100_0000_01b3;
    format!("{design:?}")
        .bytes()
        .fold(OFFSET, |h, b| (h ^ u64::from(b)).wrapping_mul(PRIME))
}

/// Rust's strict and reserved keywords (2015–2024 editions): a design name
/// that maps to one gets a trailing `_` as its module name.
const RUST_KEYWORDS: &[&str] = &[
    "abstract", "as", "async", "await", "become", "box", "break", "const", "continue", "crate",
    "do", "dyn", "else", "enum", "extern", "false", "final", "fn", "for", "gen", "if", "impl",
    "in", "let", "loop", "macro", "match", "mod", "move", "mut", "override", "priv", "pub", "ref",
    "return", "self", "static", "struct", "super", "trait", "true", "try", "type", "typeof",
    "unsafe", "unsized", "use", "virtual", "where", "while", "yield",
];

/// A Rust identifier for a design name: lowercase, `[a-z0-9_]`, not starting
/// with a digit, not a keyword (`fn` → `fn_`) and not the lone `_`. Distinct
/// names can map to one identifier (`a-b`, `a.b`, `A_B`): code generation of
/// a directory refuses that ([`crate::codegen::CodegenError::DuplicateIdent`]).
pub fn ident(name: &str) -> String {
    let mut s: String = name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() {
                c.to_ascii_lowercase()
            } else {
                '_'
            }
        })
        .collect();
    if s.is_empty() || s.starts_with(|c: char| c.is_ascii_digit()) {
        s.insert(0, '_');
    }
    if s == "_" || RUST_KEYWORDS.contains(&s.as_str()) {
        s.push('_');
    }
    s
}

fn heap<T: Copy>(
    name: &str,
    cascade: &'static str,
    v: &[T],
) -> Result<heapless::Vec<T, MAX_SECTIONS>, DeployError> {
    heapless::Vec::from_slice(v).map_err(|_| DeployError::TooManySections {
        name: name.to_string(),
        cascade,
        needed: v.len(),
        max: MAX_SECTIONS,
    })
}

/// The float cascade of a set: the scaled sections with the full-scale ratio
/// as gain in a Q31 set (the Q31 tables are their rounding), the physical
/// sections with gain 1 in an f32 or f64 set (no Q scaling).
fn cascade(
    name: &str,
    what: &'static str,
    c: &ScaledCascade,
    format: NumberFormat,
) -> Result<Cascade, DeployError> {
    Ok(match format {
        NumberFormat::Q31 => Cascade {
            gain: c.physical_gain,
            sections: heap(name, what, &c.sections)?,
        },
        NumberFormat::F32 | NumberFormat::F64 => Cascade {
            gain: 1.0,
            sections: heap(name, what, &c.physical_sections)?,
        },
    })
}

/// The coefficient set of a realised law.
pub fn coefficient_set(
    design: &Design,
    law: &Discrete,
    r: &Realisation,
) -> Result<CoefficientSet, DeployError> {
    let name = &design.name;
    let format = design.deploy.runtime.format;
    let smith = match (&r.model, &law.smith) {
        (Some(m), Some(_)) => Some(SmithModel {
            model: cascade(name, "model", m, format)?,
            delay_samples: r.delay_samples as u32,
            delayed_model: match &r.delayed_model {
                Some(d) => Some(cascade(name, "delayed model", d, format)?),
                None => None,
            },
        }),
        _ => None,
    };
    // A design in another format whose limits the Q31 law cannot carry
    // deploys without Q31 tables (the report's resolution says why).
    let carried = r.report.resolution.q31_refused.is_none();
    let q31 = Q31Tables {
        exact: None,
        coeff_frac_bits: r.frac_bits,
        input_full_scale: r.input_full_scale,
        output_full_scale: r.output_full_scale,
        controller: heap(name, "controller", &r.controller.q31)?,
        model: match &r.model {
            Some(m) => heap(name, "model", &m.q31)?,
            None => heapless::Vec::new(),
        },
        delayed_model: match &r.delayed_model {
            Some(d) => Some(heap(name, "delayed model", &d.q31)?),
            None => None,
        },
    };
    let set = CoefficientSet {
        exact: None,
        version: FORMAT_VERSION,
        design_hash: design_hash(design),
        plant_identity: design.problem.plant.identity(law.ts).map_err(|source| {
            DeployError::PlantIdentity {
                name: name.clone(),
                source,
            }
        })?,
        ts: law.ts,
        format: design.deploy.runtime.format,
        controller: cascade(name, "controller", &r.controller, format)?,
        smith,
        u_min: design.deploy.runtime.u_min,
        u_max: design.deploy.runtime.u_max,
        q31: carried.then_some(q31),
    };
    set.validate().map_err(|source| DeployError::Set {
        name: name.clone(),
        source,
    })?;
    Ok(set)
}

/// The postcard blob of a set (validated by the codec).
pub fn blob(name: &str, set: &CoefficientSet) -> Result<Vec<u8>, DeployError> {
    let mut buf = vec![0u8; BLOB_BUFFER];
    let used = set.to_blob(&mut buf).map_err(|source| DeployError::Blob {
        name: name.to_string(),
        source,
    })?;
    Ok(used.to_vec())
}

/// Generate everything for `syn`, a synthesis of `design` (whose problem,
/// deployment spec and name the set carries). The name is checked first
/// ([`Design::check_name`]): a design built in code gets the parser's rule.
pub fn generate_synthesis(design: &Design, syn: &Synthesis) -> Result<Generated, DeployError> {
    design.check_name().map_err(DeployError::Design)?;
    let name = design.name.clone();
    let law = Discrete::from_synthesis(design, syn).map_err(|source| DeployError::Discretise {
        name: name.clone(),
        source,
    })?;
    let r = quantise::realise(design, &law, &QuantiseOptions::default()).map_err(|source| {
        DeployError::Quantise {
            name: name.clone(),
            source,
        }
    })?;
    let set = coefficient_set(design, &law, &r)?;
    let blob = blob(&name, &set)?;
    // Computed where they can be (a design whose certificate cannot be
    // evaluated still deploys; the report then has none).
    let certificates = Certificates::of(syn).ok();
    let report = ReportFile {
        name: &name,
        design_hash: format!("{:016x}", set.design_hash),
        plant_identity: format!("{:016x}", set.plant_identity),
        scenario: design.problem.scenario_name(),
        lambda: syn.lambda,
        ts: law.ts,
        method: format!("{:?}", design.deploy.discrete.method).to_lowercase(),
        prewarp: design.deploy.discrete.prewarp,
        format: set.format.to_string(),
        certificates,
        discrete: &law,
        quantisation: &r.report,
    };
    let report_json =
        serde_json::to_string_pretty(&report).unwrap_or_else(|e| format!("{{\"error\": \"{e}\"}}"));
    let certs: Vec<Certificate> = certificates.iter().flat_map(Certificates::both).collect();
    let rust_source = emit_rust::rust_source(design, syn, &set, &r, &blob, &certs);
    Ok(Generated {
        ident: ident(&name),
        name,
        set,
        blob,
        rust_source,
        report_json,
        realisation: r,
        law,
    })
}

/// Generate everything for a design.
pub fn generate_design(design: &Design) -> Result<Generated, DeployError> {
    let syn = synthesis::synthesize(&design.problem).map_err(|source| DeployError::Synthesis {
        name: design.name.clone(),
        source,
    })?;
    generate_synthesis(design, &syn)
}

/// Deploy the exact controller of a design: [`exact_law::generate`] with the
/// controller of [`synthesis::designed::exact_synthesis`].
pub fn generate_exact(design: &Design) -> Result<ExactDeployment, DeployError> {
    design.check_name().map_err(DeployError::Design)?;
    let name = design.name.clone();
    let fail = |source| DeployError::Exact {
        name: name.clone(),
        source,
    };
    let syn = synthesis::designed::exact_synthesis(&design.problem)
        .map_err(|e| fail(ExactDeployError::Synthesis(e)))?;
    let g =
        exact_law::generate(design, &syn.controller).map_err(|e| fail(ExactDeployError::Law(e)))?;
    let report = ExactReportFile {
        name: &name,
        design_hash: format!("{:016x}", g.set.design_hash),
        plant_identity: format!("{:016x}", g.set.plant_identity),
        scenario: design.problem.scenario_name(),
        ts: g.law.ts,
        format: g.set.format.to_string(),
        gamma_exact: syn.gamma.value,
        discrete_cost: g.cost,
        nyquist: g.check,
        nyquist_q31: g.check_q31,
        fir_taps: g.law.taps.len(),
        delay_samples: g.law.delay_samples,
        allpass_delay: g.law.allpass_delay,
    };
    let report_json =
        serde_json::to_string_pretty(&report).unwrap_or_else(|e| format!("{{\"error\": \"{e}\"}}"));
    Ok(ExactDeployment {
        ident: ident(&name),
        name,
        gamma_exact: syn.gamma.value,
        generated: g,
        report_json,
    })
}

/// Deploy a design of any scenario: [`generate_exact`] for `exact`,
/// [`generate_design`] (unchanged) for the others.
pub fn deploy_design(design: &Design) -> Result<Deployment, DeployError> {
    match design.problem.scenario {
        crate::design::Scenario::Exact { .. } => {
            Ok(Deployment::Exact(Box::new(generate_exact(design)?)))
        }
        _ => Ok(Deployment::Polynomial(Box::new(generate_design(design)?))),
    }
}

/// [`deploy_design`] of a design file.
pub fn deploy(design_path: &Path) -> Result<Deployment, DeployError> {
    let design = Design::load(design_path).map_err(DeployError::Design)?;
    deploy_design(&design)
}

/// Generate everything for a design file (polynomial scenarios; an exact
/// design is refused by the synthesis, use [`deploy`]).
pub fn generate(design_path: &Path) -> Result<Generated, DeployError> {
    let design = Design::load(design_path).map_err(DeployError::Design)?;
    generate_design(&design)
}

pub(crate) fn io(path: &Path) -> impl FnOnce(std::io::Error) -> DeployError + '_ {
    move |source| DeployError::Io {
        path: path.display().to_string(),
        source,
    }
}

/// Write `DIR/<name>.rs`, `DIR/<name>.bin` and `DIR/<name>.report.json`;
/// returns the three paths. The name is checked again
/// ([`crate::design::check_name`], before anything is created): only a name
/// of that alphabet, which cannot hold a path separator or start with a dot,
/// becomes a file name, so the files land in `dir` itself.
pub fn write(g: &Generated, dir: &Path) -> Result<[PathBuf; 3], DeployError> {
    write_files(&g.name, &g.rust_source, &g.blob, &g.report_json, dir)
}

/// [`write()`] for a deployment of either kind.
pub fn write_deployment(d: &Deployment, dir: &Path) -> Result<[PathBuf; 3], DeployError> {
    write_files(d.name(), d.rust_source(), d.blob(), d.report_json(), dir)
}

fn write_files(
    name: &str,
    rust_source: &str,
    blob: &[u8],
    report_json: &str,
    dir: &Path,
) -> Result<[PathBuf; 3], DeployError> {
    crate::design::check_name(name).map_err(|rule| {
        DeployError::Design(DesignError::Name {
            name: name.to_string(),
            rule,
        })
    })?;
    std::fs::create_dir_all(dir).map_err(io(dir))?;
    let rs = dir.join(format!("{name}.rs"));
    let bin = dir.join(format!("{name}.bin"));
    let json = dir.join(format!("{name}.report.json"));
    std::fs::write(&rs, rust_source).map_err(io(&rs))?;
    std::fs::write(&bin, blob).map_err(io(&bin))?;
    std::fs::write(&json, report_json).map_err(io(&json))?;
    Ok([rs, bin, json])
}
