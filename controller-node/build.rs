//! Generates the coefficient tables of every `designs/*.toml` into OUT_DIR
//! (`host_tools::codegen::generate_dir`); `src/designs.rs` includes them.
//! Editing a design file and rebuilding is the whole workflow.

use std::path::PathBuf;

fn main() {
    let manifest = PathBuf::from(std::env::var_os("CARGO_MANIFEST_DIR").unwrap_or_default());
    let designs = manifest.join("..").join("designs");
    let out = PathBuf::from(std::env::var_os("OUT_DIR").unwrap_or_default()).join("designs");
    println!("cargo:rerun-if-changed={}", designs.display());
    match host_tools::codegen::design_files(&designs) {
        Ok(files) => {
            for f in files {
                println!("cargo:rerun-if-changed={}", f.display());
            }
        }
        Err(e) => fail(&e.to_string()),
    }
    if let Err(e) = host_tools::codegen::generate_dir(&designs, &out) {
        fail(&e.to_string());
    }
}

fn fail(msg: &str) -> ! {
    eprintln!("error: coefficient generation failed: {msg}");
    println!("cargo::error=coefficient generation failed: {msg}");
    std::process::exit(1);
}
