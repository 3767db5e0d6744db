//! The `plant` process (iceoryx2). Not yet implemented.

use clap::Args;

/// Command-line arguments of the `plant` process.
#[derive(Debug, Clone, Args)]
pub struct PlantArgs {}

/// Runs the `plant` process.
pub fn run(_args: PlantArgs) -> anyhow::Result<std::process::ExitCode> {
    anyhow::bail!("the plant process is not implemented yet")
}
