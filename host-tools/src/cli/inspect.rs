//! `hinf inspect`.

use clap::Args;

use super::CmdResult;

/// Arguments of `hinf inspect`.
#[derive(Debug, Args)]
pub struct InspectArgs {}

/// Run `hinf inspect`.
pub fn run(_args: InspectArgs) -> CmdResult {
    super::not_yet("inspect")
}
