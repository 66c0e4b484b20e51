//! The README's table of defaults ("Your own plant") says what the code does:
//! each row is compared with the design parser's defaults, the loop's
//! constants and the CLI's `--help`.

use std::process::Command;

use hinf::design::{DiscreteSpec, RuntimeSpec, SimSpec};

/// The third cell of the defaults-table row whose first two cells start
/// with `where` and `key`.
fn cell(readme: &str, place: &str, key: &str) -> String {
    readme
        .lines()
        .filter_map(|l| {
            let cells: Vec<&str> = l.split(" | ").collect();
            (cells.len() == 3
                && cells[0].trim_start_matches("| ") == place
                && cells[1].starts_with(key))
            .then(|| cells[2].trim_end_matches(" |").to_string())
        })
        .next()
        .unwrap_or_else(|| panic!("README defaults row {place} {key}"))
}

/// The numbers of a cell, `"60 s, 0.001 s, 1"` → [60, 0.001, 1] (`−` read as minus).
fn numbers(cell: &str) -> Vec<f64> {
    cell.replace('−', "-")
        .split([',', '/'])
        .filter_map(|part| {
            part.split_whitespace()
                .find_map(|w| w.trim_matches('`').replace(' ', "").parse::<f64>().ok())
        })
        .collect()
}

/// `[default: X]` of `--NAME` in `hinf CMD --help`.
fn help_default(cmd: &str, flag: &str) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_hinf"))
        .args([cmd, "--help"])
        .output()
        .unwrap();
    let help = String::from_utf8(out.stdout).unwrap();
    let at = help
        .find(&format!("--{flag} "))
        .unwrap_or_else(|| panic!("--{flag}"));
    let rest = &help[at..];
    let d = rest.find("[default: ").unwrap();
    rest[d + 10..rest[d..].find(']').unwrap() + d].to_string()
}

#[test]
fn the_readme_defaults_are_the_code_defaults() {
    let readme =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../README.md")).unwrap();
    let sim = SimSpec::default();
    assert_eq!(
        numbers(&cell(&readme, "`[sim]`", "`t_end`")),
        [sim.t_end, sim.dt, sim.reference]
    );
    assert_eq!(
        numbers(&cell(&readme, "`[sim]`", "`load_step`")),
        [sim.load_step, sim.load_time, sim.noise_std, sim.seed as f64]
    );
    let rt = RuntimeSpec::default();
    let c = cell(&readme, "`[runtime]`", "`format`");
    assert!(
        c.starts_with(&format!("`\"{}\"`", rt.format.to_string().to_lowercase())),
        "{c}"
    );
    assert_eq!(numbers(&c), [rt.u_min, rt.u_max]);
    let ds = DiscreteSpec::default();
    let c = cell(&readme, "`[discrete]`", "`ts`");
    assert_eq!(numbers(&c), [ds.ts]);
    assert!(
        c.contains("`\"tustin\"`")
            && ds.method == hinf::design::Method::Tustin
            && ds.prewarp.is_none()
    );
    use hinf_loop::args::*;
    assert_eq!(
        cell(&readme, "`run`, `plant-sim`", "`--controller-timeout`"),
        format!("`{DEFAULT_CONTROLLER_TIMEOUT_REALTIME}` / `{DEFAULT_LOCKSTEP_TIMEOUT}`")
    );
    assert_eq!(
        cell(&readme, "`run`, `controller-node`", "`--plant-timeout`"),
        format!("`{DEFAULT_PLANT_TIMEOUT_REALTIME}` / `{DEFAULT_LOCKSTEP_TIMEOUT}`")
    );
    assert_eq!(
        cell(
            &readme,
            "`run`, `plant-sim`, `controller-node`",
            "`--stall-limit`"
        ),
        format!("`{DEFAULT_STALL_LIMIT}` / `{DEFAULT_HELLO_TIMEOUT}`")
    );
    assert_eq!(
        numbers(&cell(&readme, "`synth`", "`--pade-order`")),
        [help_default("synth", "pade-order").parse::<f64>().unwrap()]
    );
    let c = cell(&readme, "`tune`", "`--certificate`");
    assert_eq!(
        c,
        format!(
            "`{}`, {}.0",
            help_default("tune", "certificate"),
            help_default("tune", "margin")
        )
    );
    let c = cell(&readme, "`run`", "`--mode`");
    assert_eq!(
        c,
        format!(
            "`{}`, `{}`, `{}`",
            help_default("run", "mode"),
            help_default("run", "wait"),
            help_default("run", "out")
        )
    );
}
