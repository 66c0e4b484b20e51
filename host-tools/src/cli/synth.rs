//! `hinf synth`.

use clap::Args;

use super::CmdResult;

/// Arguments of `hinf synth`.
#[derive(Debug, Args)]
pub struct SynthArgs {}

/// Run `hinf synth`.
pub fn run(_args: SynthArgs) -> CmdResult {
    super::not_yet("synth")
}
