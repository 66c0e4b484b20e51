//! The paper's designs, built into the binary so that the main job runs on a
//! fresh clone with no configuration. The files in `designs/` are the source.

use crate::design::{Design, DesignError};

/// (file name, TOML text) of every design in `designs/`.
pub const DESIGN_FILES: &[(&str, &str)] = &[
    (
        "fig5-k50.toml",
        include_str!("../../../designs/fig5-k50.toml"),
    ),
    (
        "fig5-k70.toml",
        include_str!("../../../designs/fig5-k70.toml"),
    ),
    (
        "fig5-k80.toml",
        include_str!("../../../designs/fig5-k80.toml"),
    ),
    (
        "fig5-k100.toml",
        include_str!("../../../designs/fig5-k100.toml"),
    ),
    (
        "fig5-exact.toml",
        include_str!("../../../designs/fig5-exact.toml"),
    ),
    (
        "fig6-k5.toml",
        include_str!("../../../designs/fig6-k5.toml"),
    ),
    (
        "fig6-k10.toml",
        include_str!("../../../designs/fig6-k10.toml"),
    ),
    (
        "fig6-k20.toml",
        include_str!("../../../designs/fig6-k20.toml"),
    ),
    (
        "smith-k0.5.toml",
        include_str!("../../../designs/smith-k0.5.toml"),
    ),
    (
        "smith-robust.toml",
        include_str!("../../../designs/smith-robust.toml"),
    ),
];

/// The Smith model delays of the paper's Figs 7 and 8, s (the real delay is 3 s).
pub const SMITH_MODEL_DELAYS: [f64; 4] = [3.0, 3.5, 4.0, 4.5];

/// The robust Smith design (the paper's Fig 8), as TOML.
pub const SMITH_ROBUST_TOML: &str = include_str!("../../../designs/smith-robust.toml");

/// The built-in design whose `name` is `name`.
pub fn design(name: &str) -> Option<Result<Design, DesignError>> {
    DESIGN_FILES
        .iter()
        .map(|(_, text)| Design::from_toml_str(text))
        .find(|d| d.as_ref().is_ok_and(|d| d.name == name))
}

/// Design (i) of the paper with k = 50: the delay neglected.
pub fn design_i() -> Design {
    design("fig5-k50")
        .expect("fig5-k50 is built in")
        .expect("fig5-k50 is a valid design")
}

/// Design (ii) of the paper with k = 10: a first-order Padé model.
pub fn design_ii() -> Design {
    design("fig6-k10")
        .expect("fig6-k10 is built in")
        .expect("fig6-k10 is a valid design")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_built_in_design_parses_and_matches_its_file_name() {
        for (file, text) in DESIGN_FILES {
            let d = Design::from_toml_str(text).unwrap_or_else(|e| panic!("{file}: {e}"));
            assert_eq!(format!("{}.toml", d.name), *file);
        }
    }

    #[test]
    fn every_design_file_is_built_in() {
        let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../designs");
        let mut on_disk: Vec<String> = std::fs::read_dir(dir)
            .unwrap()
            .filter_map(|e| e.ok()?.file_name().into_string().ok())
            .filter(|n| n.ends_with(".toml"))
            .collect();
        on_disk.sort();
        let mut built_in: Vec<String> = DESIGN_FILES.iter().map(|(f, _)| f.to_string()).collect();
        built_in.sort();
        assert_eq!(on_disk, built_in, "designs/ and paper::DESIGN_FILES differ");
    }
}
