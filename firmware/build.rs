//! Puts `memory.x` on the linker's search path (where `cortex-m-rt`'s `link.x` looks
//! for it) and the coefficient blob named by `HINF_FIRMWARE_BLOB` in `OUT_DIR`.
//!
//! The QEMU test (`tests/tests/qemu.rs`) generates the blob of the paper's Smith
//! design with hinf and sets the variable; by hand:
//! `cargo run -p hinf-cli -- codegen --out out designs/smith-k0.5.toml`
//! at the workspace root, then `HINF_FIRMWARE_BLOB=$PWD/out/smith-k0.5.bin`.
use std::{env, fs, path::PathBuf};

fn main() {
    println!("cargo:rerun-if-env-changed=HINF_FIRMWARE_BLOB");
    println!("cargo:rerun-if-changed=memory.x");
    println!("cargo:rerun-if-changed=build.rs");
    let out = PathBuf::from(env::var_os("OUT_DIR").expect("cargo sets OUT_DIR"));
    fs::copy("memory.x", out.join("memory.x")).expect("memory.x sits beside build.rs");
    println!("cargo:rustc-link-search={}", out.display());

    let Some(path) = env::var_os("HINF_FIRMWARE_BLOB") else {
        panic!(
            "HINF_FIRMWARE_BLOB is not set: it names the coefficient blob to embed, e.g. the \
             smith-k0.5.bin that `hinf codegen --out DIR designs/smith-k0.5.toml` writes"
        );
    };
    let path = PathBuf::from(path);
    println!("cargo:rerun-if-changed={}", path.display());
    let blob =
        fs::read(&path).unwrap_or_else(|e| panic!("HINF_FIRMWARE_BLOB={}: {e}", path.display()));
    fs::write(out.join("coefficients.blob"), blob).expect("OUT_DIR is writable");
    // Optional: the exact dead-time law's blob (empty when unset: the run is skipped).
    println!("cargo:rerun-if-env-changed=HINF_FIRMWARE_EXACT_BLOB");
    let exact = match env::var_os("HINF_FIRMWARE_EXACT_BLOB") {
        Some(p) => {
            let p = PathBuf::from(p);
            println!("cargo:rerun-if-changed={}", p.display());
            fs::read(&p).unwrap_or_else(|e| panic!("HINF_FIRMWARE_EXACT_BLOB={}: {e}", p.display()))
        }
        None => Vec::new(),
    };
    fs::write(out.join("exact.blob"), exact).expect("OUT_DIR is writable");
}
