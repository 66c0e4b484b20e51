//! The Rust emitter: one design's coefficient set as const items (the body of
//! a `pub mod <ident> { … }`). Every path it writes is absolute
//! (`::controller_core::…`, including `::controller_core::heapless`), so a
//! `#![no_std]` crate that depends on `controller-core` alone can `include!` it.

use std::fmt::Write as _;

use controller_core::CoefficientSet;
use controller_core::coefficients::{Cascade, ExactModel, ExactQ31, Section, SectionQ31};

use crate::analysis::certificate::Certificate;
use crate::deploy::quantise::Realisation;
use crate::design::Design;
use crate::synthesis::Synthesis;

/// `text` as a Rust string literal, quotes included: every character outside
/// printable ASCII, and the quotes and the backslash, escaped (`\n`,
/// `\u{202e}`, …; [`str::escape_default`]), so the literal is one line
/// whatever `text` holds and reads back as `text`.
///
/// ```
/// use hinf::deploy::emit_rust::rust_string_literal;
/// assert_eq!(rust_string_literal("fig5-k50"), "\"fig5-k50\"");
/// assert_eq!(rust_string_literal("a\"\n}"), r#""a\"\n}""#);
/// ```
pub fn rust_string_literal(text: &str) -> String {
    format!("\"{}\"", text.escape_default())
}

/// `text` for a doc or line comment, inside a Markdown code span (the caller
/// writes the backticks): one line, with no backtick to end the span and
/// nothing rustdoc or a terminal would read as markup or control. Every
/// character outside printable ASCII is escaped as [`char::escape_default`]
/// does (`\n`, `\u{202e}`), the backtick as `\u{60}` and the backslash
/// doubled.
///
/// ```
/// use hinf::deploy::emit_rust::comment_text;
/// assert_eq!(comment_text("designs/fig5-k50.toml"), "designs/fig5-k50.toml");
/// assert_eq!(comment_text("a`\n//b"), "a\\u{60}\\n//b");
/// ```
pub fn comment_text(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '`' => out.push_str("\\u{60}"),
            '\\' => out.push_str("\\\\"),
            ' '..='~' => out.push(c),
            _ => out.extend(c.escape_default()),
        }
    }
    out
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
    format!(
        "::controller_core::heapless::Vec::from_array([{}])",
        secs.join(", ")
    )
}

fn f64_vec_lit(v: &[f64]) -> String {
    let xs: Vec<String> = v.iter().map(|&x| lit(x)).collect();
    format!(
        "::controller_core::heapless::Vec::from_array([{}])",
        xs.join(", ")
    )
}

fn i32_vec_lit(v: &[i32]) -> String {
    let xs: Vec<String> = v.iter().map(|x| x.to_string()).collect();
    format!(
        "::controller_core::heapless::Vec::from_array([{}])",
        xs.join(", ")
    )
}

/// The `exact` field of a set (the exact dead-time law's FIR taps, R(z) and N).
pub fn exact_field(x: Option<&ExactModel>) -> String {
    match x {
        None => "None".into(),
        Some(x) => format!(
            "Some(::controller_core::coefficients::ExactModel {{ taps: {}, delayed_feedback: {}, delay_samples: {} }})",
            f64_vec_lit(&x.taps),
            cascade_lit(&x.delayed_feedback),
            x.delay_samples
        ),
    }
}

/// The `exact` field of a set's Q31 tables.
pub fn exact_q31_field(x: Option<&ExactQ31>) -> String {
    match x {
        None => "None".into(),
        Some(x) => format!(
            "Some(::controller_core::coefficients::ExactQ31 {{ tap_frac_bits: {}, x_full_scale: {}, e_gain: {}, taps: {}, delayed_feedback: {} }})",
            x.tap_frac_bits,
            lit(x.x_full_scale),
            x.e_gain,
            i32_vec_lit(&x.taps),
            q31_vec_lit(&x.delayed_feedback)
        ),
    }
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
        "    /// {what}: f64 sections (full-scale units in a Q31 set, physical units in an f32 or \
         f64 set; controller-core sign convention)."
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

/// A module body holding only a set and its blob (the exact law's deployment): `SET` and
/// `BLOB` const items.
pub fn set_source(name: &str, set: &CoefficientSet, blob: &[u8]) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "    // Generated by hinf::deploy::exact_law from design `{}`; do not edit.",
        comment_text(name)
    );
    s.push_str(
        "    use ::controller_core::coefficients::{Cascade, NumberFormat, Q31Tables, Section, SectionQ31};\n",
    );
    s.push_str("    use ::controller_core::CoefficientSet;\n\n");
    let _ = writeln!(s, "    /// The design's name.");
    let _ = writeln!(
        s,
        "    pub const NAME: &str = {};",
        rust_string_literal(name)
    );
    let _ = writeln!(s, "    /// The exact law's coefficient set.");
    set_items(&mut s, set, blob);
    s
}

/// `SET` and `BLOB` of a set.
fn set_items(s: &mut String, set: &CoefficientSet, blob: &[u8]) {
    set_const(s, set);
    blob_const(s, blob);
}

/// The `SET` const item.
fn set_const(s: &mut String, set: &CoefficientSet) {
    s.push_str("    pub const SET: CoefficientSet = CoefficientSet {\n");
    let _ = writeln!(s, "        version: {},", set.version);
    let _ = writeln!(s, "        design_hash: 0x{:016x},", set.design_hash);
    let _ = writeln!(s, "        plant_identity: 0x{:016x},", set.plant_identity);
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
            let _ = writeln!(
                s,
                "            exact: {},",
                exact_q31_field(q.exact.as_ref())
            );
            s.push_str("        }),\n");
        }
    }
    let _ = writeln!(s, "        exact: {},", exact_field(set.exact.as_ref()));
    s.push_str("    };\n");
}

/// The `BLOB` const item.
fn blob_const(s: &mut String, blob: &[u8]) {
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
}

/// The module body for one design (const items; see the module docs).
pub fn rust_source(
    design: &Design,
    syn: &Synthesis,
    set: &CoefficientSet,
    r: &Realisation,
    blob: &[u8],
    certs: &[Certificate],
) -> String {
    let d = design;
    let mut s = String::new();
    // The name is checked by the parser (and by `generate_synthesis`);
    // every place it reaches is escaped all the same.
    let shown = comment_text(&d.name);
    let _ = writeln!(
        s,
        "    // Generated by hinf::deploy from design `{shown}`; do not edit."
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
    let _ = writeln!(
        s,
        "    pub const NAME: &str = {};",
        rust_string_literal(&d.name)
    );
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
        shown,
        d.problem.scenario_name(),
        syn.lambda,
        syn.lambda_lo,
        syn.lambda_hi,
        if cert_text.is_empty() {
            "none computed".to_string()
        } else {
            cert_text.join(", ")
        },
        set.ts,
        format!("{:?}", d.deploy.discrete.method).to_lowercase(),
        set.format,
        31 - r.frac_bits,
        r.frac_bits,
        set.u_min,
        set.u_max
    );
    set_const(&mut s, set);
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
    blob_const(&mut s, blob);
    s
}
