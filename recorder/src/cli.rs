//! The `recorder` process and its `inspect`/`verify` tools. Not yet implemented.

use clap::Args;

/// Command-line arguments of the `recorder`.
#[derive(Debug, Clone, Args)]
pub struct RecorderArgs {}

/// Runs the `recorder`.
pub fn run(_args: RecorderArgs) -> anyhow::Result<std::process::ExitCode> {
    anyhow::bail!("the recorder is not implemented yet")
}
