//! `hinf codegen FILE --out DIR [--json]`.

use std::path::PathBuf;

use clap::Args;
use serde_json::json;

use crate::{CmdResult, Failure};
use hinf::deploy::{self, DeployError};

/// Arguments of `hinf codegen`.
#[derive(Debug, Args)]
pub struct CodegenArgs {
    /// The design file (TOML).
    pub file: PathBuf,
    /// Where `<name>.rs`, `<name>.bin` and `<name>.report.json` go.
    #[arg(long)]
    pub out: PathBuf,
    /// Print exactly one JSON object on stdout.
    #[arg(long)]
    pub json: bool,
}

/// Invalid designs and laws that fail a check of the design's settings are
/// invalid input (exit 2); numerical failures, blob encoding and I/O (writing
/// `--out`) are other failures (exit 1). See [`DeployError::is_invalid_design`].
pub(crate) fn failure(e: DeployError) -> Failure {
    if e.is_invalid_design() {
        Failure::Invalid(crate::one_line(e))
    } else {
        Failure::Other(anyhow::anyhow!(crate::one_line(e)))
    }
}

/// A verb that deploys refuses an exact design, naming why (exit 2).
pub(crate) fn refuse_exact(design: &hinf::design::Design) -> Result<(), Failure> {
    hinf::synthesis::designed::check_deployable(&design.problem)
        .map_err(|e| Failure::Invalid(format!("design `{}`: {e}", design.name)))
}

/// Run `hinf codegen`.
pub fn run(args: CodegenArgs) -> CmdResult {
    refuse_exact(&hinf::design::Design::load(&args.file)?)?;
    let g = deploy::generate(&args.file).map_err(failure)?;
    let paths = deploy::write(&g, &args.out).map_err(failure)?;
    let r = &g.realisation.report;
    if args.json {
        let v = json!({
            "name": g.name,
            "files": paths.iter().map(|p| p.display().to_string()).collect::<Vec<_>>(),
            "blob_len": g.blob.len(),
            "design_hash": format!("{:016x}", g.set.design_hash),
            "plant_identity": format!("{:016x}", g.set.plant_identity),
            "format": g.set.format.to_string(),
            "q_format": r.q_format,
            "quantised_loop_stable": r.loop_check.stable(),
            "error_bound": r.error_bound,
            "deviation": r.cascades.iter().map(|c| json!({"cascade": c.name, "max_db": c.deviation.max_db, "max_deg": c.deviation.max_deg})).collect::<Vec<_>>(),
        });
        println!("{v}");
    } else {
        println!(
            "{}: {} sections, {} ({}), blob {} bytes",
            g.name,
            g.set.controller.sections.len(),
            g.set.format,
            r.q_format,
            g.blob.len()
        );
        for c in &r.cascades {
            println!(
                "  {}: max deviation {:.3e} dB, {:.3e}°; largest pole radius {:.9}",
                c.name, c.deviation.max_db, c.deviation.max_deg, c.max_pole_radius
            );
        }
        println!(
            "  quantised loop with the true delay: stable (modulus margin {:.4}); error bound over {} samples: {:.3e}·|e|max + {:.3e}",
            r.loop_check.modulus_margin,
            r.error_bound.horizon,
            r.error_bound.coefficient_gain,
            r.error_bound.rounding
        );
        for p in &paths {
            println!("  wrote {}", p.display());
        }
    }
    Ok(())
}
