//! `hinf codegen`.

use clap::Args;

use super::CmdResult;

/// Arguments of `hinf codegen`.
#[derive(Debug, Args)]
pub struct CodegenArgs {}

/// Run `hinf codegen`.
pub fn run(_args: CodegenArgs) -> CmdResult {
    super::not_yet("codegen")
}
