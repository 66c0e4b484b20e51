//! `hinf run`.

use clap::Args;

use super::CmdResult;

/// Arguments of `hinf run`.
#[derive(Debug, Args)]
pub struct RunArgs {}

/// Run `hinf run`.
pub fn run(_args: RunArgs) -> CmdResult {
    super::not_yet("run")
}
