//! `hinf codegen` and `hinf inspect`, and `generate_dir`'s failure naming the file.

use std::path::PathBuf;

use crate::run_hinf::{designs, hinf_in_package as hinf, scratch_dir};
use controller_core::CoefficientSet;
use hinf::deploy;

/// A fresh directory under the system temp dir, unique to this test process.
fn scratch(tag: &str) -> PathBuf {
    scratch_dir("codegen", tag)
}

#[test]
fn codegen_writes_the_three_files_and_inspect_reads_the_blob() {
    let out = scratch("ok");
    let design = designs().join("smith-k0.5.toml");
    let o = hinf(&[
        "codegen",
        design.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--json",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["quantised_loop_stable"], true);

    let blob = std::fs::read(out.join("smith-k0.5.bin")).unwrap();
    let decoded = CoefficientSet::from_blob(&blob).unwrap();
    let lib = deploy::generate(&design).unwrap();
    assert_eq!(decoded, lib.set, "the CLI's blob is the library's set");
    let capacity = lib.law.smith.as_ref().unwrap().capacity as u32;
    assert_eq!(
        decoded.smith.as_ref().unwrap().delay_line_len(),
        Some(capacity)
    );
    let src = std::fs::read_to_string(out.join("smith-k0.5.rs")).unwrap();
    assert_eq!(src, lib.rust_source);
    assert!(src.contains("pub const SET: CoefficientSet"));
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("smith-k0.5.report.json")).unwrap())
            .unwrap();
    assert_eq!(
        report["quantisation"]["loop_check"]["closed_loop_unstable"],
        0
    );
    assert_eq!(report["discrete"]["smith"]["delay_samples"], 70);

    let o = hinf(&[
        "inspect",
        out.join("smith-k0.5.bin").to_str().unwrap(),
        "--json",
    ]);
    assert!(o.status.success());
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["design_hash"], format!("{:016x}", lib.set.design_hash));
    assert_eq!(v["smith"]["delay_samples"], 70);
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn inspect_rejects_a_corrupted_blob_with_status_2() {
    let out = scratch("bad");
    let g = deploy::generate(&designs().join("fig5-k50.toml")).unwrap();
    let mut blob = g.blob.clone();
    let mid = blob.len() / 2;
    blob[mid] ^= 0x10;
    let p = out.join("flipped.bin");
    std::fs::write(&p, &blob).unwrap();
    let o = hinf(&["inspect", p.to_str().unwrap(), "--json"]);
    assert_eq!(o.status.code(), Some(2));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["valid"], false);
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn an_invalid_design_is_invalid_input() {
    let out = scratch("invalid");
    let p = out.join("broken.toml");
    std::fs::write(&p, "name = \"broken\"\n[plant]\nnum = [1.0]\nden = [0.0]\n").unwrap();
    let o = hinf(&[
        "codegen",
        p.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(
        o.status.code(),
        Some(2),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    // generate_dir (what build.rs runs) fails naming the file.
    let e = hinf::codegen::write_dir(&out, &out.join("gen")).unwrap_err();
    assert!(e.to_string().contains("broken.toml"), "{e}");
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn generate_dir_writes_every_design_and_the_index() {
    let out = scratch("dir");
    let files = hinf::codegen::write_dir(&designs(), &out).unwrap();
    // Every design, the exact ones with the exact law's set.
    let all_files = hinf::codegen::design_files(&designs()).unwrap();
    assert_eq!(files.len(), all_files.len());
    let all = std::fs::read_to_string(out.join("all.rs")).unwrap();
    for f in &files {
        assert!(all.contains(&format!("pub mod {} {{", f.generated.ident())));
        let blob = std::fs::read(out.join(format!("{}.bin", f.generated.name()))).unwrap();
        assert_eq!(
            &CoefficientSet::from_blob(&blob).unwrap(),
            f.generated.set()
        );
    }
    let exact = files
        .iter()
        .find(|f| f.generated.name() == "fig5-exact")
        .expect("designs/fig5-exact.toml is generated");
    assert!(exact.generated.set().exact.is_some(), "with the exact law");
    let _ = std::fs::remove_dir_all(&out);
}
