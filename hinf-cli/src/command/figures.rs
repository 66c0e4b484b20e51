//! `hinf figures --out DIR`.

use std::path::PathBuf;

use clap::Args;

use crate::present::figures::write_all;
use crate::{CmdResult, Failure};

/// Arguments of `hinf figures`.
#[derive(Debug, Args)]
pub struct FiguresArgs {
    /// The directory to write the SVG and CSV files into (created if missing).
    #[arg(long, default_value = "figures")]
    pub out: PathBuf,
}

/// Run `hinf figures`.
pub fn run(args: FiguresArgs) -> CmdResult {
    let paths = write_all(&args.out).map_err(|e| Failure::Other(anyhow::anyhow!("{e}")))?;
    for p in paths {
        println!("{}", p.display());
    }
    Ok(())
}
