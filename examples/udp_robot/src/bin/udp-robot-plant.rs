//! `udp-robot-plant`: the plant process of a run whose hardware is the
//! `udp-robot` process. The plant runtime speaks the contract to the
//! controller; [`udp_robot::driver::UdpDriver`] speaks UDP to the robot.
//! Exit code as the simulator plant: 0 Θ reached, 3 time limit or stopped
//! by a signal, 4 left X, 1 failure (e.g. the robot unreachable).

use anyhow::Context;
use clap::Parser;
use plant::runtime::{run_plant, RunOptions};
use shared::scenario::Scenario;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;
use udp_robot::driver::{UdpDriver, UdpDriverSettings};

/// The plant of one run.
#[derive(Debug, Parser)]
#[command(name = "udp-robot-plant")]
struct Args {
    /// Run id: the service prefix `mmpc/<run-id>/`.
    #[arg(long)]
    run_id: String,
    /// The run scenario (TOML; the launcher writes it to
    /// `<output-dir>/<run-id>/scenario.toml`). Must be realtime.
    #[arg(long)]
    scenario: Option<PathBuf>,
    /// The robot's UDP address.
    #[arg(long, default_value = "127.0.0.1:47800")]
    robot: std::net::SocketAddr,
    /// How long a state request waits for its reply, milliseconds.
    #[arg(long, default_value_t = 6.0)]
    reply_timeout_ms: f64,
    /// Write the run statistics (outcome, losses, latencies) as JSON here.
    #[arg(long)]
    stats: Option<PathBuf>,
}

fn main() -> anyhow::Result<ExitCode> {
    let args = Args::parse();
    let scenario = Scenario::for_process(args.scenario.as_deref(), &args.run_id)?;
    let mut settings = UdpDriverSettings::new(args.robot);
    settings.reply_timeout = Duration::try_from_secs_f64(args.reply_timeout_ms * 1e-3)
        .ok()
        .filter(|d| !d.is_zero())
        .with_context(|| {
            format!(
                "--reply-timeout-ms {}: must be a positive number",
                args.reply_timeout_ms
            )
        })?;
    let driver = UdpDriver::new(settings)?;
    let stats = run_plant(&scenario, driver, &RunOptions::default())
        .context("running the UDP robot's plant")?;
    if let Some(path) = &args.stats {
        std::fs::write(path, serde_json::to_string_pretty(&stats)?)
            .with_context(|| format!("writing the plant statistics to {}", path.display()))?;
    }
    eprintln!(
        "udp-robot-plant: {:?} after {} samples, {} measurements lost, {} watchdog trips",
        stats.outcome, stats.samples, stats.measurements_lost, stats.watchdog_trips
    );
    Ok(ExitCode::from(stats.outcome.exit_code()))
}
