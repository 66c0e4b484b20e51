//! Running the `hinf` binary as a user would, shared by the test modules: from the workspace root
//! (where `designs/` is) or from cargo's test directory, its stdout when it must succeed, and the
//! scratch directories the tests write to.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The workspace root, where `designs/` is.
pub fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// The path of `rel` under the workspace root.
pub fn workspace_file(rel: &str) -> PathBuf {
    workspace_root().join(rel)
}

/// The workspace's `designs/` directory.
pub fn designs() -> PathBuf {
    workspace_file("designs")
}

/// `hinf args` run from the workspace root, so that `designs/…` paths resolve.
pub fn hinf(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_hinf"))
        .args(args)
        .current_dir(workspace_root())
        .output()
        .expect("run hinf")
}

/// `hinf args` run from cargo's test directory (the package), for tests that pass whole paths.
pub fn hinf_in_package(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_hinf"))
        .args(args)
        .output()
        .expect("run hinf")
}

/// The stdout of `out`, the run of `args`; fails the test with its stderr unless it succeeded.
pub fn succeeded(args: &[&str], out: Output) -> Vec<u8> {
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out.stdout
}

/// The JSON that a successful `hinf args` (from the workspace root) prints.
pub fn json(args: &[&str]) -> serde_json::Value {
    serde_json::from_slice(&succeeded(args, hinf(args))).unwrap()
}

/// The text that a successful `hinf args` (from the workspace root) prints.
pub fn stdout(args: &[&str]) -> String {
    String::from_utf8(succeeded(args, hinf(args))).unwrap()
}

/// A fresh, empty directory `<temp>/hinf-<module>-<pid>-<tag>` (the pid keeps parallel test
/// processes apart, the module and tag the tests of one process).
pub fn scratch_dir(module: &str, tag: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("hinf-{module}-{}-{tag}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}
