//! The `controller` process (iceoryx2). Not yet implemented.

use clap::Args;

/// Command-line arguments of the `controller` process.
#[derive(Debug, Clone, Args)]
pub struct ControllerArgs {}

/// Runs the `controller` process.
pub fn run(_args: ControllerArgs) -> anyhow::Result<std::process::ExitCode> {
    anyhow::bail!("the controller process is not implemented yet")
}
