//! Generates the coefficient tables of every `designs/*.toml` into OUT_DIR
//! (`hinf::codegen::generate_dir`); `src/designs.rs` includes them.
//! Editing a design file and rebuilding is the whole workflow.

use std::path::PathBuf;

fn main() {
    let out = PathBuf::from(std::env::var_os("OUT_DIR").unwrap_or_default()).join("designs");
    if let Err(e) = hinf::codegen::generate_dir("../designs", &out) {
        hinf::codegen::fail_build(&e);
    }
}
