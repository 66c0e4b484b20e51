//! `hinf inspect BLOB [--json]`.

use std::path::PathBuf;

use clap::Args;
use controller_core::CoefficientSet;
use controller_core::coefficients::Cascade;
use serde_json::json;

use crate::{CmdResult, Failure};

/// Arguments of `hinf inspect`.
#[derive(Debug, Args)]
pub struct InspectArgs {
    /// The blob file.
    pub blob: PathBuf,
    /// Print exactly one JSON object on stdout.
    #[arg(long)]
    pub json: bool,
}

fn cascade_json(c: &Cascade) -> serde_json::Value {
    json!({"gain": c.gain, "sections": c.sections.iter().map(|s| s.to_array()).collect::<Vec<_>>()})
}

/// The set as JSON.
pub fn to_json(s: &CoefficientSet) -> serde_json::Value {
    json!({
        "valid": true,
        "version": s.version,
        "design_hash": format!("{:016x}", s.design_hash),
        "ts": s.ts,
        "format": s.format.to_string(),
        "u_min": s.u_min,
        "u_max": s.u_max,
        "controller": cascade_json(&s.controller),
        "smith": s.smith.as_ref().map(|m| json!({
            "model": cascade_json(&m.model),
            "delay_samples": m.delay_samples,
            "delayed_model": m.delayed_model.as_ref().map(cascade_json),
            "delay_line_len": m.delay_line_len(),
        })),
        "q31": s.q31.as_ref().map(|q| json!({
            "coeff_frac_bits": q.coeff_frac_bits,
            "input_full_scale": q.input_full_scale,
            "output_full_scale": q.output_full_scale,
            "controller": q.controller.iter().map(|s| s.to_array()).collect::<Vec<_>>(),
            "model": q.model.iter().map(|s| s.to_array()).collect::<Vec<_>>(),
            "delayed_model": q.delayed_model.as_ref().map(|v| v.iter().map(|s| s.to_array()).collect::<Vec<_>>()),
        })),
    })
}

/// Run `hinf inspect`: exit status 2 for a blob the decoder rejects or that
/// cannot be read (as for a design file).
pub fn run(args: InspectArgs) -> CmdResult {
    let bytes = std::fs::read(&args.blob).map_err(|e| {
        Failure::Invalid(format!(
            "{}: cannot read the blob: {e}",
            args.blob.display()
        ))
    })?;
    match CoefficientSet::from_blob(&bytes) {
        Ok(set) => {
            if args.json {
                println!("{}", to_json(&set));
            } else {
                println!(
                    "{}: valid coefficient set, {} bytes",
                    args.blob.display(),
                    bytes.len()
                );
                println!("{:#}", to_json(&set));
            }
            Ok(())
        }
        Err(e) => {
            if args.json {
                println!(
                    "{}",
                    json!({"valid": false, "error": e.to_string(), "kind": format!("{e:?}")})
                );
            }
            Err(Failure::Invalid(format!(
                "{}: blob rejected: {e}",
                args.blob.display()
            )))
        }
    }
}
