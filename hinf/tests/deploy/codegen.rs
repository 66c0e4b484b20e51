//! The build-script façade: every failing design is named with its condition,
//! two names that map to one Rust module are refused, a good directory gives
//! `all.rs` with every design, files are named from a checked name only and
//! every name and path that reaches generated code is escaped.

use std::path::{Path, PathBuf};

use hinf::codegen::{self, CodegenError};

fn scratch(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("hinf-codegen-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn paper_design(name: &str) -> String {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("../designs/{name}.toml"));
    std::fs::read_to_string(p).unwrap()
}

#[test]
fn every_failing_design_is_named_with_its_condition() {
    let dir = scratch("fail");
    std::fs::write(dir.join("good.toml"), paper_design("fig5-k50")).unwrap();
    // A plant with A = 0 and an unknown key: two different violated conditions.
    std::fs::write(
        dir.join("zero-den.toml"),
        "name = \"zero-den\"\n[plant]\nnum = [1.0]\nden = [0.0]\n",
    )
    .unwrap();
    std::fs::write(
        dir.join("unknown-key.toml"),
        paper_design("fig5-k50").replace("[plant]", "colour = 1\n[plant]"),
    )
    .unwrap();
    let e = codegen::write_dir(&dir, &dir.join("out")).unwrap_err();
    let CodegenError::Designs(failures) = &e else {
        panic!("expected the failing designs, got {e}");
    };
    let names: Vec<String> = failures
        .iter()
        .map(|f| f.path.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names, ["unknown-key.toml", "zero-den.toml"]);
    let text = e.to_string();
    assert!(text.starts_with("2 design files failed"), "{text}");
    assert!(text.contains("colour"), "the unknown key is named: {text}");
    // What a build script's `.unwrap()` prints is the same text.
    assert_eq!(format!("{e:?}"), text);
    // Nothing was written for a directory that failed.
    assert!(!dir.join("out").join("all.rs").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn two_names_with_one_rust_module_are_refused() {
    let dir = scratch("ident");
    let text = paper_design("fig5-k50");
    for name in ["loop-a", "loop_a"] {
        let t = text.replace("name = \"fig5-k50\"", &format!("name = \"{name}\""));
        assert_ne!(t, text, "the name line moved");
        std::fs::write(dir.join(format!("{name}.toml")), t).unwrap();
    }
    let e = codegen::write_dir(&dir, &dir.join("out")).unwrap_err();
    assert!(
        matches!(&e, CodegenError::DuplicateIdent { ident, .. } if ident == "loop_a"),
        "{e}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// A name no design file may carry (the parser refuses it), built in code:
/// a backtick to end a doc comment's code span, line breaks (LF, CR) that
/// would put an item into the generated source, a quote and a backslash to
/// end a string literal, and a bidirectional override.
const HOSTILE: &str = "x`\n#[no_mangle] pub fn evil() {}\r\n/// \u{202e}\"\\ end";

/// The text of a Rust string literal as `str::escape_default` writes it
/// (`\t \r \n \' \" \\ \u{…}`), read back; `None` for anything else.
fn unescape(lit: &str) -> Option<String> {
    let body = lit.strip_prefix('"')?.strip_suffix('"')?;
    let mut out = String::new();
    let mut it = body.chars();
    while let Some(c) = it.next() {
        if c == '"' {
            return None; // an unescaped quote would end the literal
        }
        if c != '\\' {
            out.push(c);
            continue;
        }
        match it.next()? {
            't' => out.push('\t'),
            'r' => out.push('\r'),
            'n' => out.push('\n'),
            q @ ('\'' | '"' | '\\') => out.push(q),
            'u' => {
                let rest: String = it.by_ref().take_while(|&c| c != '}').collect();
                let hex = rest.strip_prefix('{')?;
                out.push(char::from_u32(u32::from_str_radix(hex, 16).ok()?)?);
            }
            _ => return None,
        }
    }
    Some(out)
}

/// No line of `src` starts a Rust item from the payload, and the source has
/// no bare CR or bidirectional control.
fn payload_is_inert(src: &str) {
    for line in src.lines() {
        let t = line.trim_start();
        assert!(
            !t.starts_with("#[no_mangle]") && !t.starts_with("pub fn evil"),
            "the payload starts a line: {line}"
        );
    }
    assert!(!src.contains('\r') && !src.contains('\u{202e}'), "{src}");
}

#[test]
fn every_string_that_reaches_generated_code_is_escaped() {
    use hinf::deploy::emit_rust::{comment_text, rust_source, rust_string_literal};
    let design = hinf::design::Design::from_toml_str(&paper_design("fig5-k50")).unwrap();
    let syn = hinf::synthesis::synthesize(&design.problem).unwrap();
    let g = hinf::deploy::generate_synthesis(&design, &syn).unwrap();
    let mut hostile = design.clone();
    hostile.name = HOSTILE.to_string();
    let benign = rust_source(&design, &syn, &g.set, &g.realisation, &g.blob, &[]);
    let src = rust_source(&hostile, &syn, &g.set, &g.realisation, &g.blob, &[]);
    // The name adds no line, and its payload starts none.
    assert_eq!(src.lines().count(), benign.lines().count());
    payload_is_inert(&src);
    // Inside comments it sits in a code span it cannot end: no backtick.
    let shown = comment_text(HOSTILE);
    assert!(!shown.contains('`') && !shown.contains('\n'), "{shown}");
    for line in src.lines().filter(|l| l.contains("evil")) {
        let t = line.trim_start();
        if t.starts_with("//") {
            assert!(t.contains(&format!("`{shown}`")), "{line}");
        } else {
            // The one code line: the NAME literal, which reads back as the name.
            let lit = t
                .strip_prefix("pub const NAME: &str = ")
                .and_then(|r| r.strip_suffix(';'))
                .unwrap_or_else(|| panic!("the name reached code: {line}"));
            assert_eq!(lit, rust_string_literal(HOSTILE));
            assert_eq!(unescape(lit).as_deref(), Some(HOSTILE));
        }
    }
    // And the pipeline itself refuses the name before emitting anything.
    let e = hinf::deploy::generate_synthesis(&hostile, &syn).unwrap_err();
    assert!(
        matches!(
            &e,
            hinf::deploy::DeployError::Design(hinf::design::DesignError::Name { .. })
        ),
        "{e}"
    );
}

#[test]
fn write_names_files_from_a_checked_name_only() {
    let dir = scratch("write-name");
    let mut g = hinf::deploy::generate(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("../designs/fig5-k50.toml"),
    )
    .unwrap();
    let out = dir.join("out").join("sub");
    for name in ["../escaped", "/tmp/escaped", HOSTILE, ".hidden", ""] {
        g.name = name.to_string();
        let e = hinf::deploy::write(&g, &out).unwrap_err();
        assert!(e.is_invalid_design(), "{name:?}: {e}");
        assert!(!dir.join("out").exists(), "{name:?}: something was created");
    }
    g.name = "fig5-k50".into();
    let written = hinf::deploy::write(&g, &out).unwrap();
    for p in &written {
        assert_eq!(p.parent(), Some(out.as_path()), "{}", p.display());
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_hostile_design_file_name_is_escaped_in_all_rs() {
    let dir = scratch("path");
    // A file name may hold anything but `/` and NUL.
    let file = "x`\n#[no_mangle] pub fn evil() {}\r\n\u{202e}.toml";
    std::fs::write(dir.join(file), paper_design("fig5-k50")).unwrap();
    let out = dir.join("out");
    codegen::write_dir(&dir, &out).unwrap();
    let all = std::fs::read_to_string(out.join("all.rs")).unwrap();
    payload_is_inert(&all);
    let shown = hinf::deploy::emit_rust::comment_text(&dir.join(file).display().to_string());
    assert!(
        all.contains(&format!("/// Design `fig5-k50` (from `{shown}`).")),
        "{all}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn module_names_are_identifiers_and_all_is_reserved() {
    use hinf::deploy::ident;
    assert_eq!(ident("fig5-k50"), "fig5_k50");
    assert_eq!(ident("smith-k0.5"), "smith_k0_5");
    assert_eq!(ident("9lives"), "_9lives");
    assert_eq!(ident("fn"), "fn_");
    assert_eq!(ident("Self"), "self_");
    assert_eq!(ident("-"), "__");
    // `a-b`, `a.b` and `A_B` are one module: refused as a pair.
    let dir = scratch("ident-dot");
    let text = paper_design("fig5-k50");
    for (file, name) in [("1.toml", "a.b"), ("2.toml", "A_B")] {
        std::fs::write(
            dir.join(file),
            text.replace("name = \"fig5-k50\"", &format!("name = \"{name}\"")),
        )
        .unwrap();
    }
    let e = codegen::write_dir(&dir, &dir.join("out")).unwrap_err();
    assert!(
        matches!(&e, CodegenError::DuplicateIdent { ident, .. } if ident == "a_b"),
        "{e}"
    );
    assert!(!dir.join("out").exists(), "nothing written");
    let _ = std::fs::remove_dir_all(&dir);
    // A design named `all` would lose its file to the combined all.rs.
    let dir = scratch("all");
    std::fs::write(
        dir.join("all.toml"),
        text.replace("name = \"fig5-k50\"", "name = \"all\""),
    )
    .unwrap();
    let e = codegen::write_dir(&dir, &dir.join("out")).unwrap_err();
    assert!(matches!(&e, CodegenError::ReservedName { .. }), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}
