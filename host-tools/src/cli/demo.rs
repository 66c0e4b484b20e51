//! `hinf demo`, the main job: the whole pipeline on the paper's example.

use clap::Args;

use super::CmdResult;

/// Arguments of `hinf demo`.
#[derive(Debug, Default, Args)]
pub struct DemoArgs {}

/// Run `hinf demo`.
pub fn run(_args: DemoArgs) -> CmdResult {
    super::not_yet("demo")
}
