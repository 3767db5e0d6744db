//! The `controller` process: `minmax-mpc controller --run-id ID [--scenario FILE]`.
//!
//! Builds the policy the scenario names, opens the run's services and
//! answers samples until SIGINT/SIGTERM (see [`crate::node`]).

use crate::node::{Controller, ControllerPorts};
use crate::policy::{Policy, PolicyConfig};
use anyhow::Context;
use clap::Args;
use shared::contract::liveness::Liveness;
use shared::contract::ports::create_run_node;
use shared::contract::{ScenarioAnnouncement, ServiceNames};
use shared::scenario::{BadInput, Scenario};
use shared::unicycle::Unicycle;
use std::path::PathBuf;
use std::process::ExitCode;

/// Command-line arguments of the `controller` process.
#[derive(Debug, Clone, Args)]
pub struct ControllerArgs {
    /// Run id: the service prefix `mmpc/<run-id>/`.
    #[arg(long)]
    pub run_id: String,
    /// The run scenario (TOML); defaults when absent.
    #[arg(long)]
    pub scenario: Option<PathBuf>,
    /// `--threads`, over the scenario's `threads`.
    #[command(flatten)]
    pub solver: shared::flags::SolverFlags,
    /// Write a per-sample timeline (CLOCK_MONOTONIC stamps of wake, decide
    /// and send, marked listings and events) as CSV here at the end
    /// (`minmax-mpc timeline DIR` joins it with the plant's).
    #[arg(long, value_name = "FILE")]
    pub timeline: Option<PathBuf>,
    /// Real-time scheduling (SCHED_FIFO priority, memory lock, CPU).
    #[command(flatten)]
    pub realtime: shared::realtime::RealtimeArgs,
}

/// The policy configuration a scenario names.
pub fn policy_config(scenario: &Scenario) -> PolicyConfig {
    PolicyConfig {
        kind: scenario.policy,
        control_steps: scenario.nc,
        adversary: scenario.adversary,
        threads: scenario.threads,
    }
}

/// Runs the `controller` process for the unicycle.
pub fn run(args: ControllerArgs) -> anyhow::Result<ExitCode> {
    let scenario = Scenario::for_process(args.scenario.as_deref(), &args.run_id)?;
    let model = Unicycle::new(scenario.params()).map_err(|e| BadInput(e.to_string()))?;
    let announcement = ScenarioAnnouncement::from_scenario(&scenario);
    run_with(args, scenario, model, announcement)
}

/// Runs the `controller` process for any design, given the process's
/// scenario (read from `--scenario`), the design it names and the
/// announcement it publishes (the model's x0, δ, bounds and name:
/// [`ScenarioAnnouncement::for_model`]).
pub fn run_with<D, const N: usize, const M: usize, const P: usize>(
    args: ControllerArgs,
    mut scenario: Scenario,
    model: D,
    announcement: ScenarioAnnouncement,
) -> anyhow::Result<ExitCode>
where
    D: crate::solver::SolverModel<N, M, P> + Clone + Send + Sync + 'static,
{
    // Before the solver's threads exist, so that they inherit it.
    args.realtime.apply()?;
    args.solver.apply(&mut scenario)?;
    if let Some(path) = &args.timeline {
        let samples = (scenario.t_max / announcement.delta_s).ceil() as u64;
        shared::timeline::enable(path, shared::timeline::capacity_for(samples))?;
    }
    let policy = Policy::<D, N, M, P>::new(model.clone(), policy_config(&scenario))
        .map_err(|e| BadInput(format!("policy: {e}")))?;
    let names = ServiceNames::new(&scenario.run_id).map_err(|e| BadInput(e.to_string()))?;
    let node = create_run_node(&scenario.run_id, "controller")?;
    let ports =
        ControllerPorts::open(&node, &names).context("opening the controller's services")?;
    let mut controller = Controller::new(
        &node,
        ports,
        policy,
        model,
        // Listing the nodes stays off the loop thread (docs/ipc.md).
        Liveness::new(&node, &scenario.run_id).in_background(),
        announcement,
    );
    let ran = controller.run();
    // Written whatever the outcome: a failed run's timeline says most.
    shared::timeline::finish()?;
    ran?;
    Ok(ExitCode::SUCCESS)
}
