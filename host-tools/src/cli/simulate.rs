//! `hinf simulate`.

use clap::Args;

use super::CmdResult;

/// Arguments of `hinf simulate`.
#[derive(Debug, Args)]
pub struct SimulateArgs {}

/// Run `hinf simulate`.
pub fn run(_args: SimulateArgs) -> CmdResult {
    super::not_yet("simulate")
}
