//! The build-script façade: every failing design is named with its condition,
//! two names that map to one Rust module are refused, and a good directory
//! gives `all.rs` with every design.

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
