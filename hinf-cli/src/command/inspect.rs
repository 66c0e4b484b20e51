//! `hinf inspect BLOB [--json]`.

use std::path::PathBuf;

use clap::Args;
use controller_core::CoefficientSet;
use controller_core::blob::MAX_BLOB_LEN;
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
        "plant_identity": format!("{:016x}", s.plant_identity),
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
            "exact": q.exact.as_ref().map(|x| json!({
                "tap_frac_bits": x.tap_frac_bits,
                "x_full_scale": x.x_full_scale,
                "e_gain": x.e_gain,
                "taps": x.taps.iter().collect::<Vec<_>>(),
                "delayed_feedback": x.delayed_feedback.iter().map(|s| s.to_array()).collect::<Vec<_>>(),
            })),
        })),
        "exact": s.exact.as_ref().map(|x| json!({
            "taps": x.taps.iter().collect::<Vec<_>>(),
            "delayed_feedback": cascade_json(&x.delayed_feedback),
            "delay_samples": x.delay_samples,
        })),
    })
}

/// Why a blob file's bytes were not read.
enum Unread {
    /// The file could not be opened or read.
    Io(String),
    /// The file is longer than any blob.
    TooLong(String),
}

/// The blob file's bytes, read only if they can be a blob: a file longer
/// than [`MAX_BLOB_LEN`] is refused by its length before it is read, and a
/// file whose length the metadata does not give (a pipe, a device) is read
/// up to one byte past the limit.
fn read_blob(path: &std::path::Path) -> Result<Vec<u8>, Unread> {
    use std::io::Read as _;
    let cannot =
        |e: std::io::Error| Unread::Io(format!("{}: cannot read the blob: {e}", path.display()));
    let too_long = |what: String| {
        Unread::TooLong(format!(
            "{}: {what}, longer than any blob (controller_core::blob::MAX_BLOB_LEN = {MAX_BLOB_LEN} bytes)",
            path.display()
        ))
    };
    let file = std::fs::File::open(path).map_err(cannot)?;
    let len = file.metadata().map_err(cannot)?.len();
    if len > MAX_BLOB_LEN as u64 {
        return Err(too_long(format!("the file is {len} bytes (not read)")));
    }
    let mut bytes = Vec::with_capacity(MAX_BLOB_LEN + 1);
    file.take(MAX_BLOB_LEN as u64 + 1)
        .read_to_end(&mut bytes)
        .map_err(cannot)?;
    if bytes.len() > MAX_BLOB_LEN {
        return Err(too_long(format!(
            "the input holds more than {MAX_BLOB_LEN} bytes (read stopped at {})",
            bytes.len()
        )));
    }
    Ok(bytes)
}

/// Run `hinf inspect`: exit status 2 for a blob the decoder rejects, that is
/// longer than any blob, or that cannot be read (as for a design file).
pub fn run(args: InspectArgs) -> CmdResult {
    let bytes = match read_blob(&args.blob) {
        Ok(bytes) => bytes,
        Err(Unread::Io(msg)) => return Err(Failure::Invalid(msg)),
        Err(Unread::TooLong(msg)) => {
            if args.json {
                println!(
                    "{}",
                    json!({"valid": false, "error": msg, "kind": "TooLong"})
                );
            }
            return Err(Failure::Invalid(msg));
        }
    };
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
