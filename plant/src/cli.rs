//! The `plant` process: `minmax-mpc plant --run-id ID [--scenario FILE]`.
//!
//! Reads the run scenario (the launcher writes the resolved one into the run
//! directory), opens the run's services and runs the simulator in the
//! scenario's clock mode. Exit code: 0 Θ reached, 3 time limit or stopped
//! by a signal, 4 left X, 2 bad input, 1 failure.

pub use crate::runtime::FINAL_LINGER;
use crate::runtime::{run_plant_with, RunOptions};
use crate::simulator::Simulator;
use anyhow::Context;
use clap::Args;
use shared::contract::ServiceNames;
use shared::disturbance::DisturbanceSpec;
use shared::model::{BangBangDesign, State};
use shared::scenario::{BadInput, ClockMode, Scenario};
use shared::unicycle::Unicycle;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

/// Command-line arguments of the `plant` process.
#[derive(Debug, Clone, Args)]
pub struct PlantArgs {
    /// Run id: the service prefix `mmpc/<run-id>/`.
    #[arg(long)]
    pub run_id: String,
    /// The run scenario (TOML); defaults when absent.
    #[arg(long)]
    pub scenario: Option<PathBuf>,
    /// Override the scenario's clock mode.
    #[arg(long, value_enum)]
    pub mode: Option<ClockMode>,
    /// Write the run statistics (outcome, overruns, latencies) as JSON here.
    #[arg(long)]
    pub stats: Option<PathBuf>,
    /// Include the IPC latency histogram (`[µs, count]` per value
    /// recorded, bounded) in the statistics file.
    #[arg(long)]
    pub stats_raw: bool,
    /// Keep running inside Θ until t-max (benchmarks: a fixed number of
    /// samples).
    #[arg(long)]
    pub ignore_target: bool,
    /// Write a per-sample timeline (CLOCK_MONOTONIC stamps of publish and
    /// receive, marked listings and events) as CSV here at the end
    /// (`minmax-mpc timeline DIR` joins it with the controller's).
    #[arg(long, value_name = "FILE")]
    pub timeline: Option<PathBuf>,
    /// Realtime mode: spend the last N µs before each sampling instant
    /// polling the clock and the commands instead of sleeping. Takes the
    /// OS's wake-up latency out of the instant (p99 197 µs → 0.1 µs on a
    /// quiet VM, docs/ipc.md) for a CPU busy N µs every δ; it cannot
    /// remove the host's preemption. 0 (default): sleep to the instant.
    #[arg(long, value_name = "N", default_value_t = 0)]
    pub spin_us: u64,
    /// Real-time scheduling (SCHED_FIFO priority, memory lock, CPU).
    #[command(flatten)]
    pub realtime: shared::realtime::RealtimeArgs,
}

/// Runs the `plant` process for the unicycle (the scenario's `formulas`
/// and `delta`; the binary's roles go through [`run_with`]).
pub fn run(args: PlantArgs) -> anyhow::Result<ExitCode> {
    let scenario = Scenario::for_process(args.scenario.as_deref(), &args.run_id)?;
    let model = Unicycle::new(scenario.params()).map_err(|e| BadInput(e.to_string()))?;
    let disturbance = scenario
        .disturbance_spec()
        .map_err(|e| BadInput(e.to_string()))?;
    let x0 = State::<3>::from(scenario.unicycle_x0());
    run_with(args, scenario, model, x0, disturbance)
}

/// Runs the `plant` process (the simulator) for any design, given the
/// process's scenario (read from `--scenario`, checked by the model), the
/// design it names, the start state and the disturbance: the simulator of
/// `model` from `x0` (as given, normalised by the model before the
/// simulator normalises it too, as `sim` does, so both start from the same
/// bits) under `disturbance`, on the runtime in the scenario's (or
/// `--mode`'s) clock mode. The handshake reports `x0` as given.
pub fn run_with<Mo, const N: usize, const M: usize, const P: usize>(
    args: PlantArgs,
    mut scenario: Scenario,
    model: Mo,
    x0: State<N>,
    disturbance: DisturbanceSpec,
) -> anyhow::Result<ExitCode>
where
    Mo: BangBangDesign<N, M, P> + Clone,
{
    args.realtime.apply()?;
    if let Some(mode) = args.mode {
        scenario.mode = mode;
    }
    ServiceNames::new(&scenario.run_id).map_err(|e| BadInput(e.to_string()))?;
    scenario.x0 = x0.as_slice().to_vec();
    let delta_us = model.sampling_interval() * 1e6;
    if args.spin_us as f64 >= delta_us {
        return Err(BadInput(format!(
            "--spin-us {}: the spin before each instant must be shorter than δ = {delta_us} µs",
            args.spin_us
        ))
        .into());
    }
    let options = RunOptions {
        raw_latencies: args.stats_raw,
        ignore_target: args.ignore_target,
        linger: FINAL_LINGER,
        spin_before_instant: Duration::from_micros(args.spin_us),
    };
    let start = model.normalize_state(&x0);
    let simulator = Simulator::<Mo, N, M, P>::new(model.clone(), disturbance, start);
    if let Some(path) = &args.timeline {
        let samples = (scenario.t_max / model.sampling_interval()).ceil() as u64;
        shared::timeline::enable(path, shared::timeline::capacity_for(samples))?;
    }
    let stats = run_plant_with(&scenario, simulator, model, &options);
    // Written whatever the outcome: a failed run's timeline says most.
    shared::timeline::finish()?;
    let stats = stats.context("running the plant")?;
    if let Some(path) = &args.stats {
        let text = serde_json::to_string_pretty(&stats)?;
        std::fs::write(path, text)
            .with_context(|| format!("writing the plant statistics to {}", path.display()))?;
    }
    Ok(ExitCode::from(stats.outcome.exit_code()))
}
