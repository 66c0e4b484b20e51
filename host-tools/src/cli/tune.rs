//! `hinf tune`.

use clap::Args;

use super::CmdResult;

/// Arguments of `hinf tune`.
#[derive(Debug, Args)]
pub struct TuneArgs {}

/// Run `hinf tune`.
pub fn run(_args: TuneArgs) -> CmdResult {
    super::not_yet("tune")
}
