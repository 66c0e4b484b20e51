//! `hinf analyze`.

use clap::Args;

use super::CmdResult;

/// Arguments of `hinf analyze`.
#[derive(Debug, Args)]
pub struct AnalyzeArgs {}

/// Run `hinf analyze`.
pub fn run(_args: AnalyzeArgs) -> CmdResult {
    super::not_yet("analyze")
}
