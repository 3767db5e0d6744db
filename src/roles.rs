//! The command line of every binary built on this library, and
//! [`main_with`], its entry point: parse, choose the model, run the role.
//!
//! One executable serves every role: the launcher starts itself again as
//! `plant`, `controller` and `recorder`, so a crate whose `main` is
//! `minmax_mpc::main_with(registry)` gets all three processes for its own
//! system. The model is chosen once per process ([`model_name`]) and the
//! role then runs monomorphised for it ([`crate::system::RegisteredSystem`]).

use crate::system::resolve::is;
use crate::system::unicycle::UnicycleSystem;
use crate::system::{resolve_model, ModelChoiceError, ModelRun, Registry, System};
use crate::{conformance, exit, experiments, launcher, replay, sim};
use clap::{Parser, Subcommand};
use shared::scenario::Scenario;
use std::path::Path;
use std::process::ExitCode;

#[derive(Debug, Parser)]
#[command(
    name = "minmax-mpc",
    version,
    about = "Robust min-max MPC with bang-bang feedbacks (Fontes & Magni, IEEE TAC 2003)",
    args_conflicts_with_subcommands = true
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Role>,
    /// Flags of the default command, `run`.
    #[command(flatten)]
    run: launcher::RunArgs,
}

/// One role or tool, with its parsed flags.
#[derive(Debug, Subcommand)]
pub enum Role {
    /// The three-process demo: plant, controller and recorder over iceoryx2 (default).
    Run(launcher::RunArgs),
    /// Single-process closed loop with no IPC.
    Sim(sim::SimArgs),
    /// The plant process (simulator).
    Plant(plant::cli::PlantArgs),
    /// The controller process (MPC).
    Controller(controller::cli::ControllerArgs),
    /// The recorder process, and tools to inspect and verify recordings.
    Recorder(recorder::cli::RecorderArgs),
    /// Regenerate the tables and plots under docs/results/ (k_aux and the MPC from fixed initial states).
    Experiments(experiments::ExperimentsArgs),
    /// Republish a recording's states to a controller and compare its commands (docs/replay.md).
    Replay(replay::ReplayArgs),
    /// Drive a plant through the contract's rules and print a pass/fail table (docs/plant-contract.md).
    Conformance(conformance::ConformanceArgs),
    /// Join the per-sample timeline files of a run (`--timeline`) and print where the time went (docs/ipc.md).
    Timeline(TimelineArgs),
}

/// Flags of `timeline`.
#[derive(Debug, Clone, clap::Args)]
pub struct TimelineArgs {
    /// The directory of the run's timeline files (`run --timeline DIR`, or
    /// `plant --timeline DIR/plant.csv` and `controller --timeline
    /// DIR/controller.csv`).
    pub dir: std::path::PathBuf,
    /// How many of the slowest samples to list.
    #[arg(long, default_value_t = 10)]
    pub worst: usize,
}

/// `minmax-mpc timeline DIR`: the joined report.
fn timeline_report(args: &TimelineArgs) -> anyhow::Result<ExitCode> {
    let timeline = shared::timeline::report::Timeline::read_dir(&args.dir)?;
    print!("{}", timeline.text(args.worst));
    Ok(ExitCode::SUCCESS)
}

impl Role {
    /// The commands that open iceoryx2 services (and so must never die of
    /// a signal half-way through creating one). `sim` and `experiments`
    /// keep the default signal behaviour.
    fn uses_iceoryx2(&self) -> bool {
        match self {
            Role::Run(_)
            | Role::Plant(_)
            | Role::Controller(_)
            | Role::Replay(_)
            | Role::Conformance(_) => true,
            Role::Recorder(args) => {
                matches!(args.command, recorder::cli::RecorderCommand::Record(_))
            }
            Role::Sim(_) | Role::Experiments(_) | Role::Timeline(_) => false,
        }
    }
}

/// The model a role runs: `--model` where the role has it, else the
/// scenario file's `model`, else `None` (the registry's default).
pub fn model_name(role: &Role) -> anyhow::Result<Option<String>> {
    // A file that cannot be read or parsed names no model here: the role
    // reads it again and reports the error in its own words (`--config`,
    // `--scenario`), as it did before models were chosen.
    let from_file = |path: Option<&Path>| -> anyhow::Result<Option<String>> {
        Ok(path.and_then(|path| {
            shared::scenario::Scenario::model_name_in(path)
                .ok()
                .flatten()
        }))
    };
    match role {
        Role::Run(args) => match &args.scenario.model.model {
            Some(name) => Ok(Some(name.clone())),
            None => from_file(args.config.as_deref()),
        },
        Role::Sim(args) => Ok(args.scenario.model.model.clone()),
        Role::Plant(args) => from_file(args.scenario.as_deref()),
        Role::Controller(args) => from_file(args.scenario.as_deref()),
        Role::Recorder(args) => match &args.command {
            recorder::cli::RecorderCommand::Record(record) => from_file(record.scenario.as_deref()),
            recorder::cli::RecorderCommand::Layout { model } => Ok(model.clone()),
            _ => Ok(None),
        },
        Role::Replay(args) => Ok(replay::model_of(args)),
        Role::Experiments(args) => Ok(args.model.clone()),
        Role::Conformance(_) | Role::Timeline(_) => Ok(None),
    }
}

/// The whole CLI for the systems of `registry`: what `main` of a binary
/// built on this library calls (`minmax-mpc` itself passes
/// [`Registry::builtin`]).
///
/// Exit codes: 0 success (for `sim`: Θ reached), 1 failure, 2 bad input
/// (malformed flags or configuration, an unknown model), 3 ran but did not
/// reach Θ by t-max, 4 the state left X, 5 (`replay`) a command differs
/// from the recorded one, 6 (`run`) the plant contradicts the scenario,
/// 7 (`run`) not fully recorded, 8 (`conformance`) the plant broke a rule
/// of the contract (see [`exit`]).
pub fn main_with(registry: Registry) -> ExitCode {
    let cli = match Cli::try_parse_from(replay::plant_replay_alias(std::env::args_os().collect())) {
        Ok(cli) => cli,
        Err(error) => {
            // clap prints help/version to stdout with exit 0, usage errors with 2.
            let _ = error.print();
            return ExitCode::from(if error.use_stderr() {
                exit::Exit::BadInput
            } else {
                exit::Exit::Success
            });
        }
    };
    let role = cli.command.unwrap_or(Role::Run(cli.run));
    exit::ignore_file_size_signal();
    if role.uses_iceoryx2() {
        // Before anything else: a signal from now on is recorded, never a
        // death half-way through creating a service.
        shared::contract::ports::catch_termination_signals();
    } else {
        // A tool whose reader went away (`sim … | head -1`) ends quietly,
        // as Unix tools do, instead of panicking on a write to a closed
        // pipe (Rust ignores SIGPIPE by default).
        // SAFETY: restores the default disposition of one signal before any
        // thread exists; no handler is involved.
        unsafe {
            libc::signal(libc::SIGPIPE, libc::SIG_DFL);
        }
    }
    let outcome = model_name(&role).and_then(|name| {
        let system = registry
            .choose(name.as_deref())
            .map_err(|e: ModelChoiceError| exit::bad_input(e.to_string()))?;
        system.run(role)
    });
    match outcome {
        Ok(code) => code,
        Err(error) => match shared::contract::ports::termination_received() {
            // Stopped by a signal before it could finish (e.g. during
            // start-up): a signal is a signal, whatever failed on the way.
            Some(signal) => {
                eprintln!("interrupted ({signal:?}): {error:#}");
                ExitCode::from(signal.exit_code())
            }
            None => {
                eprintln!("error: {error:#}");
                ExitCode::from(exit::code_for(&error))
            }
        },
    }
}

/// The error of a scenario value the model refused, as the roles report
/// scenario errors: `scenario FILE: KEY = VALUE: REASON`.
fn refused(path: Option<&Path>, error: &crate::system::ParamInvalid) -> anyhow::Error {
    let origin = path.map_or_else(|| "<defaults>".to_string(), |p| p.display().to_string());
    exit::bad_input(format!("scenario {origin}: {error}"))
}

/// The scenario a process of `system` runs (`path`, or the defaults) and
/// the model it resolves to; a value the model refuses is a scenario error.
fn scenario_and_model<S, const N: usize, const M: usize, const P: usize>(
    system: &S,
    path: Option<&Path>,
    run_id: &str,
) -> anyhow::Result<(Scenario, ModelRun<S::Design, N>)>
where
    S: System<N, M, P>,
{
    let scenario = Scenario::for_process(path, run_id)?;
    let run = resolve_model(system, &scenario).map_err(|e| refused(path, &e))?;
    Ok((scenario, run))
}

/// The `plant` process (the simulator) of `system`.
fn plant_role<S, const N: usize, const M: usize, const P: usize>(
    system: &S,
    args: plant::cli::PlantArgs,
) -> anyhow::Result<ExitCode>
where
    S: System<N, M, P>,
{
    let (scenario, run) = scenario_and_model(system, args.scenario.as_deref(), &args.run_id)?;
    plant::cli::run_with(args, scenario, run.design, run.x0, run.disturbance)
}

/// The `controller` process of `system`: it announces the model's x0, δ,
/// bounds and name (and the model's own fields, `System::announce`).
fn controller_role<S, const N: usize, const M: usize, const P: usize>(
    system: &S,
    args: controller::cli::ControllerArgs,
) -> anyhow::Result<ExitCode>
where
    S: System<N, M, P>,
{
    let (scenario, run) = scenario_and_model(system, args.scenario.as_deref(), &args.run_id)?;
    let announcement = crate::system::resolve::announcement(system, &scenario, &run);
    controller::cli::run_with(args, scenario, run.design, announcement)
}

/// A role for any registered [`System`], monomorphised for its dimensions.
///
/// `run`, `plant` and `controller` are generic; the recorder role is the
/// recorder's own. `sim` keeps the unicycle's defaults (its start state and
/// the formulas in the report) for the unicycle; `replay` runs the model
/// the recording names (or `--model`); `experiments` runs the unicycle's
/// own (its named states and plots) for the unicycle and the generic tables
/// from the X0 grid for another model; `conformance` is the unicycle's
/// only (its probes read the unicycle's motion), and another model gets a
/// bad-input error naming it and saying why.
pub(crate) fn run_generic<S, const N: usize, const M: usize, const P: usize>(
    system: &S,
    role: Role,
) -> anyhow::Result<ExitCode>
where
    S: System<N, M, P>,
{
    let unicycle = is::<S, UnicycleSystem>();
    match role {
        Role::Run(args) => launcher::run_for(system, args),
        Role::Plant(args) => plant_role(system, args),
        Role::Controller(args) => controller_role(system, args),
        Role::Recorder(args) => {
            let scene = if unicycle {
                recorder::layout::SceneKind::Unicycle
            } else {
                recorder::layout::SceneKind::Described
            };
            crate::system::recording::run(system, args, scene)
        }
        Role::Sim(args) if unicycle => sim::run(args),
        Role::Sim(args) => sim::run_for(system, args),
        Role::Experiments(args) if unicycle => experiments::run(args),
        Role::Experiments(args) => experiments::model::run_for(system, args),
        Role::Replay(args) => replay::run_for(system, args),
        Role::Conformance(args) if unicycle => conformance::run(args),
        Role::Timeline(args) => timeline_report(&args),
        Role::Conformance(_) => Err(exit::bad_input(format!(
            "model '{}': conformance checks a plant of the unicycle only: its scripted probes are read from the unicycle's motion (u = 0 holds it still, u = (0.3, 0.3) drives straight along its heading), which another model does not have (docs/plant-contract.md, Conformance); check this model's plant with `run --plant external --mode lockstep` against `sim`",
            system.name()
        ))),
    }
}
