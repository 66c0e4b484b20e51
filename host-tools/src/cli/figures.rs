//! `hinf figures`.

use clap::Args;

use super::CmdResult;

/// Arguments of `hinf figures`.
#[derive(Debug, Args)]
pub struct FiguresArgs {}

/// Run `hinf figures`.
pub fn run(_args: FiguresArgs) -> CmdResult {
    super::not_yet("figures")
}
