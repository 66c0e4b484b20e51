//! Puts `memory.x` on the linker's search path (where `cortex-m-rt`'s `link.x` looks
//! for it) and the coefficient blob in `OUT_DIR`: the file named by
//! `HINF_FIRMWARE_BLOB` if set (the QEMU test sets it), else the set of `src/design.rs`.
use std::{env, fs, path::PathBuf};

#[path = "src/design.rs"]
mod design;

/// Large enough for any blob (controller-core's bound).
const BLOB_BUF_LEN: usize = controller_core::blob::MAX_BLOB_LEN;

fn main() {
    let out = PathBuf::from(env::var_os("OUT_DIR").expect("cargo sets OUT_DIR"));
    fs::copy("memory.x", out.join("memory.x")).expect("memory.x sits beside build.rs");
    println!("cargo:rustc-link-search={}", out.display());

    let blob = match env::var_os("HINF_FIRMWARE_BLOB") {
        Some(path) => {
            println!("cargo:rerun-if-changed={}", PathBuf::from(&path).display());
            fs::read(&path).expect("HINF_FIRMWARE_BLOB names a readable file")
        }
        None => {
            let mut buf = vec![0u8; BLOB_BUF_LEN];
            let blob = design::coefficient_set()
                .to_blob(&mut buf)
                .expect("the built-in coefficient set is valid");
            blob.to_vec()
        }
    };
    fs::write(out.join("coefficients.blob"), blob).expect("OUT_DIR is writable");

    println!("cargo:rerun-if-env-changed=HINF_FIRMWARE_BLOB");
    println!("cargo:rerun-if-changed=memory.x");
    println!("cargo:rerun-if-changed=src/design.rs");
    println!("cargo:rerun-if-changed=build.rs");
}
