//! The whole integration: every `designs/*.toml` becomes const tables in
//! `OUT_DIR/all.rs` (see `hinf::codegen`). A design that fails fails the
//! build, naming the file and the violated condition.

fn main() {
    let out = std::env::var_os("OUT_DIR").unwrap_or_default();
    if let Err(e) = hinf::codegen::generate_dir("designs", out) {
        hinf::codegen::fail_build(&e);
    }
}
