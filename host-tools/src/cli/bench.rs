//! `hinf bench`.

use clap::Args;

use super::CmdResult;

/// Arguments of `hinf bench`.
#[derive(Debug, Args)]
pub struct BenchArgs {}

/// Run `hinf bench`.
pub fn run(_args: BenchArgs) -> CmdResult {
    super::not_yet("bench")
}
