//! The three-process demo. Not yet implemented.

use clap::Args;

/// Flags of `run`.
#[derive(Debug, Clone, Args)]
pub struct RunArgs {}

/// Runs the demo.
pub fn run(_args: RunArgs) -> anyhow::Result<std::process::ExitCode> {
    anyhow::bail!("the three-process demo is not implemented yet; use `minmax-mpc sim`")
}
