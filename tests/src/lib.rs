//! Cross-crate and cross-process integration tests live in `tests/tests/`.
//! This library holds what they share: finding the workspace's built binaries.
#![deny(missing_docs)]

use std::path::PathBuf;

/// The directory holding the workspace's built binaries (`target/<profile>/`),
/// found from the running test executable (`target/<profile>/deps/<test>`).
pub fn bin_dir() -> PathBuf {
    let exe = std::env::current_exe().expect("the test executable has a path");
    let deps = exe.parent().expect("the test executable lives in deps/");
    deps.parent().expect("deps/ lives in the profile directory").to_path_buf()
}

/// The path of a workspace binary, with a clear message when it was not built.
pub fn bin(name: &str) -> PathBuf {
    let path = bin_dir().join(name);
    assert!(
        path.exists(),
        "{} not built: run `cargo build --release --workspace --bins` first (README)",
        path.display()
    );
    path
}
