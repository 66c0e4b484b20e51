//! Code generation: Rust const tables and postcard blobs.
//!
//! One design file becomes one [`Generated`]: the `controller_core`
//! [`CoefficientSet`], its blob (controller-core's codec: magic, version,
//! CRC32), Rust source whose const items build the same set and its f64, f32
//! and Q31 section tables, and the quantisation report as JSON.
//!
//! ```no_run
//! // build.rs of a crate that runs the law:
//! let out = std::path::PathBuf::from(std::env::var("OUT_DIR").unwrap());
//! let files = host_tools::codegen::generate_dir("../designs".as_ref(), &out).unwrap();
//! for f in files { println!("cargo:rerun-if-changed={}", f.design.display()); }
//! ```
//!
//! The generated module body of a design `fig5-k50` is written to
//! `fig5_k50.rs`; [`generate_dir`] also writes `all.rs`, which holds every
//! design as `pub mod <ident> { … }` plus `NAMES`, `SETS` and `BLOBS`.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use controller_core::coefficients::{
    Cascade, FORMAT_VERSION, MAX_SECTIONS, NumberFormat, Q31Tables, Section, SectionQ31, SmithModel,
};
use controller_core::{BlobError, CoefficientSet, SetError};
use serde::Serialize;

use crate::certificate::{self, Certificate, Form};
use crate::design::{Design, DesignError, Format};
use crate::discretise::{Discrete, DiscretiseError};
use crate::hinf::{self, SynthError, Synthesis};
use crate::quantise::{self, QuantiseError, QuantiseOptions, Realisation, ScaledCascade};

/// Blob buffer size: controller-core's largest accepted blob.
const BLOB_BUFFER: usize = controller_core::blob::MAX_BLOB_LEN;

/// Why a design could not be turned into a coefficient set.
#[derive(Debug, thiserror::Error)]
pub enum CodegenError {
    /// The design file is invalid.
    #[error("{path}: {source}")]
    Design {
        /// The file.
        path: String,
        /// The problem.
        source: DesignError,
    },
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
        source: Box<CodegenError>,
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
    design: &'a str,
    design_hash: String,
    scenario: &'static str,
    lambda: f64,
    ts: f64,
    method: String,
    prewarp: Option<f64>,
    format: String,
    certificates: Vec<Certificate>,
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

/// A Rust identifier for a design name: lowercase, `[a-z0-9_]`, not starting with a digit.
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
    s
}

fn runtime_format(f: Format) -> NumberFormat {
    match f {
        Format::F32 => NumberFormat::F32,
        Format::F64 => NumberFormat::F64,
        Format::Q31 => NumberFormat::Q31,
    }
}

fn heap<T: Copy>(
    name: &str,
    cascade: &'static str,
    v: &[T],
) -> Result<heapless::Vec<T, MAX_SECTIONS>, CodegenError> {
    heapless::Vec::from_slice(v).map_err(|_| CodegenError::TooManySections {
        name: name.to_string(),
        cascade,
        needed: v.len(),
        max: MAX_SECTIONS,
    })
}

fn cascade(name: &str, what: &'static str, c: &ScaledCascade) -> Result<Cascade, CodegenError> {
    Ok(Cascade {
        gain: c.physical_gain,
        sections: heap(name, what, &c.sections)?,
    })
}

/// The coefficient set of a realised law.
pub fn coefficient_set(
    design: &Design,
    law: &Discrete,
    r: &Realisation,
) -> Result<CoefficientSet, CodegenError> {
    let name = &design.name;
    let smith = match (&r.model, &law.smith) {
        (Some(m), Some(_)) => Some(SmithModel {
            model: cascade(name, "model", m)?,
            delay_samples: r.delay_samples as u32,
            delayed_model: match &r.delayed_model {
                Some(d) => Some(cascade(name, "delayed model", d)?),
                None => None,
            },
        }),
        _ => None,
    };
    let q31 = Q31Tables {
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
        version: FORMAT_VERSION,
        design_hash: design_hash(design),
        ts: law.ts,
        format: runtime_format(design.runtime.format),
        controller: cascade(name, "controller", &r.controller)?,
        smith,
        u_min: design.runtime.u_min,
        u_max: design.runtime.u_max,
        q31: Some(q31),
    };
    set.validate().map_err(|source| CodegenError::Set {
        name: name.clone(),
        source,
    })?;
    Ok(set)
}

/// The postcard blob of a set (validated by the codec).
pub fn blob(name: &str, set: &CoefficientSet) -> Result<Vec<u8>, CodegenError> {
    let mut buf = vec![0u8; BLOB_BUFFER];
    let used = set.to_blob(&mut buf).map_err(|source| CodegenError::Blob {
        name: name.to_string(),
        source,
    })?;
    Ok(used.to_vec())
}

/// Generate everything for a synthesised design.
pub fn generate_synthesis(syn: &Synthesis) -> Result<Generated, CodegenError> {
    let design = &syn.design;
    let name = design.name.clone();
    let law = Discrete::from_synthesis(syn).map_err(|source| CodegenError::Discretise {
        name: name.clone(),
        source,
    })?;
    let r = quantise::realise(design, &law, &QuantiseOptions::default()).map_err(|source| {
        CodegenError::Quantise {
            name: name.clone(),
            source,
        }
    })?;
    let set = coefficient_set(design, &law, &r)?;
    let blob = blob(&name, &set)?;
    let certificates: Vec<Certificate> = [Form::Paper, Form::Tight]
        .into_iter()
        .filter_map(|f| certificate::certificate(syn, f).ok())
        .collect();
    let report = ReportFile {
        design: &name,
        design_hash: format!("{:016x}", set.design_hash),
        scenario: design.scenario_name(),
        lambda: syn.lambda,
        ts: law.ts,
        method: format!("{:?}", design.discrete.method).to_lowercase(),
        prewarp: design.discrete.prewarp,
        format: set.format.to_string(),
        certificates: certificates.clone(),
        discrete: &law,
        quantisation: &r.report,
    };
    let report_json =
        serde_json::to_string_pretty(&report).unwrap_or_else(|e| format!("{{\"error\": \"{e}\"}}"));
    let rust_source = rust_source(syn, &set, &r, &blob, &certificates);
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
pub fn generate_design(design: &Design) -> Result<Generated, CodegenError> {
    let syn = hinf::synthesize(design).map_err(|source| CodegenError::Synthesis {
        name: design.name.clone(),
        source,
    })?;
    generate_synthesis(&syn)
}

/// Generate everything for a design file.
pub fn generate(design_path: &Path) -> Result<Generated, CodegenError> {
    let design = Design::load(design_path).map_err(|source| CodegenError::Design {
        path: design_path.display().to_string(),
        source,
    })?;
    generate_design(&design)
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> CodegenError + '_ {
    move |source| CodegenError::Io {
        path: path.display().to_string(),
        source,
    }
}

/// Write `DIR/<name>.rs`, `DIR/<name>.bin` and `DIR/<name>.report.json`;
/// returns the three paths.
pub fn write(g: &Generated, dir: &Path) -> Result<[PathBuf; 3], CodegenError> {
    std::fs::create_dir_all(dir).map_err(io(dir))?;
    let rs = dir.join(format!("{}.rs", g.name));
    let bin = dir.join(format!("{}.bin", g.name));
    let json = dir.join(format!("{}.report.json", g.name));
    std::fs::write(&rs, &g.rust_source).map_err(io(&rs))?;
    std::fs::write(&bin, &g.blob).map_err(io(&bin))?;
    std::fs::write(&json, &g.report_json).map_err(io(&json))?;
    Ok([rs, bin, json])
}

/// One design generated by [`generate_dir`].
#[derive(Clone, Debug)]
pub struct GeneratedFile {
    /// The design file it came from.
    pub design: PathBuf,
    /// What was generated.
    pub generated: Generated,
}

/// The `*.toml` files of a directory, sorted by name.
pub fn design_files(dir: &Path) -> Result<Vec<PathBuf>, CodegenError> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(io(dir))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    v.sort();
    Ok(v)
}

/// Generate every `designs_dir/*.toml` into `out_dir` (the three files per
/// design, plus `all.rs`, see the module docs). The first failing design
/// stops it, with an error naming the file.
pub fn generate_dir(
    designs_dir: &Path,
    out_dir: &Path,
) -> Result<Vec<GeneratedFile>, CodegenError> {
    let mut out = Vec::new();
    for path in design_files(designs_dir)? {
        let generated = generate(&path).map_err(|e| match e {
            e @ CodegenError::Design { .. } => e,
            other => CodegenError::File {
                path: path.display().to_string(),
                source: Box::new(other),
            },
        })?;
        write(&generated, out_dir)?;
        out.push(GeneratedFile {
            design: path,
            generated,
        });
    }
    let all = all_source(&out);
    let p = out_dir.join("all.rs");
    std::fs::write(&p, all).map_err(io(&p))?;
    Ok(out)
}

/// `all.rs`: every design's module inline, `NAMES` and `SETS`.
fn all_source(files: &[GeneratedFile]) -> String {
    let mut s = String::from("// Generated by host-tools::codegen::generate_dir; do not edit.\n\n");
    for f in files {
        let g = &f.generated;
        let _ = writeln!(
            s,
            "/// Design `{}` (from `{}`).",
            g.name,
            f.design.display()
        );
        let _ = writeln!(s, "pub mod {} {{", g.ident);
        s.push_str(&g.rust_source);
        s.push_str("}\n\n");
    }
    s.push_str("/// The names of the generated designs, sorted.\n");
    let _ = writeln!(s, "pub const NAMES: [&str; {}] = [", files.len());
    for f in files {
        let _ = writeln!(s, "    {:?},", f.generated.name);
    }
    s.push_str("];\n\n/// The coefficient sets, in the order of [`NAMES`].\n");
    let _ = writeln!(
        s,
        "pub const SETS: [::controller_core::CoefficientSet; {}] = [",
        files.len()
    );
    for f in files {
        let _ = writeln!(s, "    {}::SET,", f.generated.ident);
    }
    s.push_str("];\n\n/// The blobs, in the order of [`NAMES`].\n");
    let _ = writeln!(s, "pub const BLOBS: [&[u8]; {}] = [", files.len());
    for f in files {
        let _ = writeln!(s, "    &{}::BLOB,", f.generated.ident);
    }
    s.push_str("];\n");
    s
}

fn lit(x: f64) -> String {
    // `{:?}` prints the shortest string that parses back to the same f64.
    let s = format!("{x:?}");
    if s.contains('.') || s.contains('e') || s.contains("inf") || s.contains("NaN") {
        s
    } else {
        format!("{s}.0")
    }
}

fn lit32(x: f64) -> String {
    let v = x as f32;
    let s = format!("{v:?}");
    if s.contains('.') || s.contains('e') {
        s
    } else {
        format!("{s}.0")
    }
}

fn section_lit(s: &Section) -> String {
    format!(
        "Section::new({}, {}, {}, {}, {})",
        lit(s.b0),
        lit(s.b1),
        lit(s.b2),
        lit(s.a1),
        lit(s.a2)
    )
}

fn q31_lit(s: &SectionQ31) -> String {
    format!(
        "SectionQ31 {{ b0: {}, b1: {}, b2: {}, a1: {}, a2: {} }}",
        s.b0, s.b1, s.b2, s.a1, s.a2
    )
}

fn cascade_lit(c: &Cascade) -> String {
    let secs: Vec<String> = c.sections.iter().map(section_lit).collect();
    format!(
        "Cascade::from_array({}, [{}])",
        lit(c.gain),
        secs.join(", ")
    )
}

fn q31_vec_lit(v: &[SectionQ31]) -> String {
    let secs: Vec<String> = v.iter().map(q31_lit).collect();
    format!("heapless::Vec::from_array([{}])", secs.join(", "))
}

fn tables(s: &mut String, prefix: &str, what: &str, c: &Cascade, q: &[SectionQ31], frac_bits: u8) {
    let n = c.sections.len();
    let _ = writeln!(
        s,
        "    /// {what}: overall gain of the f64/f32 sections (physical units)."
    );
    let _ = writeln!(s, "    pub const {prefix}_GAIN: f64 = {};", lit(c.gain));
    let _ = writeln!(
        s,
        "    /// {what}: f64 sections, full-scale units (controller-core sign convention)."
    );
    let _ = writeln!(s, "    pub const {prefix}_F64: [Section; {n}] = [");
    for sec in &c.sections {
        let _ = writeln!(s, "        {},", section_lit(sec));
    }
    s.push_str("    ];\n");
    let _ = writeln!(
        s,
        "    /// {what}: f32 sections `[b0, b1, b2, a1, a2]` (the f64 ones rounded)."
    );
    let _ = writeln!(s, "    pub const {prefix}_F32: [[f32; 5]; {n}] = [");
    for sec in &c.sections {
        let a: Vec<String> = sec.to_array().iter().map(|&x| lit32(x)).collect();
        let _ = writeln!(s, "        [{}],", a.join(", "));
    }
    s.push_str("    ];\n");
    let _ = writeln!(
        s,
        "    /// {what}: Q31 sections, Q{}.{frac_bits} coefficients.",
        31 - frac_bits
    );
    let _ = writeln!(
        s,
        "    pub const {prefix}_Q31: [SectionQ31; {}] = [",
        q.len()
    );
    for sec in q {
        let _ = writeln!(s, "        {},", q31_lit(sec));
    }
    s.push_str("    ];\n");
}

/// The module body for one design (const items; see the module docs).
fn rust_source(
    syn: &Synthesis,
    set: &CoefficientSet,
    r: &Realisation,
    blob: &[u8],
    certs: &[Certificate],
) -> String {
    let d = &syn.design;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "    // Generated by host-tools::codegen from design `{}`; do not edit.",
        d.name
    );
    let smith_import = if set.smith.is_some() {
        ", SmithModel"
    } else {
        ""
    };
    let _ = writeln!(
        s,
        "    use ::controller_core::coefficients::{{Cascade, NumberFormat, Q31Tables, Section, SectionQ31{smith_import}}};"
    );
    s.push_str("    use ::controller_core::CoefficientSet;\n\n");
    let _ = writeln!(s, "    /// The design's name.");
    let _ = writeln!(s, "    pub const NAME: &str = {:?};", d.name);
    let _ = writeln!(s, "    /// λ_opt of the synthesis.");
    let _ = writeln!(s, "    pub const LAMBDA: f64 = {};", lit(syn.lambda));
    let _ = writeln!(s, "    /// Sample period, s.");
    let _ = writeln!(s, "    pub const TS: f64 = {};", lit(set.ts));
    let _ = writeln!(s, "    /// Fractional bits of the Q31 coefficients.");
    let _ = writeln!(s, "    pub const FRAC_BITS: u8 = {};", r.frac_bits);
    let nm = r.model.as_ref().map_or(0, |m| m.sections.len());
    let nd = r.delayed_model.as_ref().map_or(0, |m| m.sections.len());
    let _ = writeln!(s, "    /// Controller sections (the runtime's `NC`).");
    let _ = writeln!(
        s,
        "    pub const NC: usize = {};",
        set.controller.sections.len()
    );
    let _ = writeln!(
        s,
        "    /// Smith model sections (`NM`; 0 without a predictor)."
    );
    let _ = writeln!(s, "    pub const NM: usize = {nm};");
    let _ = writeln!(
        s,
        "    /// Fractional-delay model sections (`ND`; 0 for a whole-sample delay)."
    );
    let _ = writeln!(s, "    pub const ND: usize = {nd};");
    let line = set
        .smith
        .as_ref()
        .and_then(|m| m.delay_line_len())
        .unwrap_or(0);
    let _ = writeln!(
        s,
        "    /// Delay-line entries the Smith model needs (the runtime's `D`)."
    );
    let _ = writeln!(s, "    pub const DELAY_LINE: usize = {line};");
    let cert_text: Vec<String> = certs
        .iter()
        .map(|c| {
            format!(
                "{:?} margin {:.4} ({})",
                c.form,
                c.margin,
                if c.holds { "holds" } else { "fails" }
            )
        })
        .collect();
    let _ = writeln!(
        s,
        "    /// Design `{}` (scenario {}): λ = {:.6} (bounds {:.6} … {:.6}); certificates: {}; ts = {} s; {} discretisation; runtime format {}, Q{}.{} tables; u ∈ [{}, {}].",
        d.name,
        d.scenario_name(),
        syn.lambda,
        syn.lambda_lo,
        syn.lambda_hi,
        if cert_text.is_empty() {
            "none computed".to_string()
        } else {
            cert_text.join(", ")
        },
        set.ts,
        format!("{:?}", d.discrete.method).to_lowercase(),
        set.format,
        31 - r.frac_bits,
        r.frac_bits,
        set.u_min,
        set.u_max
    );
    s.push_str("    pub const SET: CoefficientSet = CoefficientSet {\n");
    let _ = writeln!(s, "        version: {},", set.version);
    let _ = writeln!(s, "        design_hash: 0x{:016x},", set.design_hash);
    let _ = writeln!(s, "        ts: {},", lit(set.ts));
    let _ = writeln!(s, "        format: NumberFormat::{:?},", set.format);
    let _ = writeln!(s, "        controller: {},", cascade_lit(&set.controller));
    match &set.smith {
        None => s.push_str("        smith: None,\n"),
        Some(m) => {
            let _ = writeln!(
                s,
                "        smith: Some(SmithModel {{ model: {}, delay_samples: {}, delayed_model: {} }}),",
                cascade_lit(&m.model),
                m.delay_samples,
                match &m.delayed_model {
                    Some(c) => format!("Some({})", cascade_lit(c)),
                    None => "None".into(),
                }
            );
        }
    }
    let _ = writeln!(s, "        u_min: {},", lit(set.u_min));
    let _ = writeln!(s, "        u_max: {},", lit(set.u_max));
    match &set.q31 {
        None => s.push_str("        q31: None,\n"),
        Some(q) => {
            s.push_str("        q31: Some(Q31Tables {\n");
            let _ = writeln!(s, "            coeff_frac_bits: {},", q.coeff_frac_bits);
            let _ = writeln!(
                s,
                "            input_full_scale: {},",
                lit(q.input_full_scale)
            );
            let _ = writeln!(
                s,
                "            output_full_scale: {},",
                lit(q.output_full_scale)
            );
            let _ = writeln!(s, "            controller: {},", q31_vec_lit(&q.controller));
            let _ = writeln!(s, "            model: {},", q31_vec_lit(&q.model));
            let _ = writeln!(
                s,
                "            delayed_model: {},",
                match &q.delayed_model {
                    Some(v) => format!("Some({})", q31_vec_lit(v)),
                    None => "None".into(),
                }
            );
            s.push_str("        }),\n");
        }
    }
    s.push_str("    };\n");
    if let Some(q) = &set.q31 {
        tables(
            &mut s,
            "CONTROLLER",
            "C0(z)",
            &set.controller,
            &q.controller,
            r.frac_bits,
        );
        if let Some(m) = &set.smith {
            tables(&mut s, "MODEL", "G0(z)", &m.model, &q.model, r.frac_bits);
            if let (Some(dm), Some(dq)) = (&m.delayed_model, &q.delayed_model) {
                tables(&mut s, "DELAYED_MODEL", "D(z)", dm, dq, r.frac_bits);
            }
        }
    }
    let _ = writeln!(
        s,
        "    /// The postcard blob of [`SET`] (magic, version, CRC32)."
    );
    let _ = writeln!(s, "    pub const BLOB: [u8; {}] = [", blob.len());
    for chunk in blob.chunks(16) {
        let b: Vec<String> = chunk.iter().map(|x| format!("0x{x:02x}")).collect();
        let _ = writeln!(s, "        {},", b.join(", "));
    }
    s.push_str("    ];\n");
    s
}
