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

/// Run `hinf codegen`.
pub fn run(args: CodegenArgs) -> CmdResult {
    let d = deploy::deploy(&args.file).map_err(failure)?;
    let paths = deploy::write_deployment(&d, &args.out).map_err(failure)?;
    let g = match d {
        deploy::Deployment::Polynomial(g) => g,
        deploy::Deployment::Exact(x) => return print_exact(&args, &x, &paths),
    };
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

/// `hinf codegen` of an exact design: the set and the exact law's discrete
/// Nyquist verdict and discrete cost beside γ_exact.
fn print_exact(args: &CodegenArgs, x: &deploy::ExactDeployment, paths: &[PathBuf]) -> CmdResult {
    let g = &x.generated;
    if args.json {
        let v = json!({
            "name": x.name,
            "scenario": "exact",
            "files": paths.iter().map(|p| p.display().to_string()).collect::<Vec<_>>(),
            "blob_len": g.blob.len(),
            "version": g.set.version,
            "design_hash": format!("{:016x}", g.set.design_hash),
            "plant_identity": format!("{:016x}", g.set.plant_identity),
            "format": g.set.format.to_string(),
            "fir_taps": g.law.taps.len(),
            "delay_samples": g.law.delay_samples,
            "gamma_exact": x.gamma_exact,
            "discrete_cost": g.cost.value,
            "discrete_cost_omega": g.cost.omega,
            "nyquist_stable": g.check.stable(),
            "nyquist_modulus_margin": g.check.modulus_margin,
            "quantised_loop_stable": g.check_q31.stable(),
        });
        println!("{v}");
    } else {
        println!(
            "{}: exact law, {} FIR taps, M {} and R {} sections, N = {} samples, {}, blob {} bytes",
            x.name,
            g.law.taps.len(),
            g.law.forward_sections.len(),
            g.law.feedback_sections.len(),
            g.law.delay_samples,
            g.set.format,
            g.blob.len()
        );
        println!(
            "  sampled loop with the true delay: {} (modulus margin {:.4}); Q31 tables: {}",
            if g.check.stable() {
                "stable"
            } else {
                "unstable"
            },
            g.check.modulus_margin,
            if g.check_q31.stable() {
                "stable"
            } else {
                "unstable"
            },
        );
        println!(
            "  discrete cost {:.6} (at {:.4} rad/s) against γ_exact {:.6}",
            g.cost.value, g.cost.omega, x.gamma_exact
        );
        for p in paths {
            println!("  wrote {}", p.display());
        }
    }
    Ok(())
}
