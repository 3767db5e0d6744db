//! `minmax-mpc`: one binary, several processes.
//!
//! With no subcommand it runs the main job, the three-process demo
//! ([`launcher`]). The launcher starts this same executable again as
//! `minmax-mpc plant …`, `minmax-mpc controller …` and
//! `minmax-mpc recorder …`, so the three are real, separate processes that
//! talk only over iceoryx2, while `cargo run --release` builds one binary.
//! `sim` is the single-process closed loop with no IPC.
//!
//! Exit codes: 0 success (for `sim`: Θ reached), 1 failure, 2 bad input
//! (malformed flags or configuration), 3 ran but did not reach Θ by t-max,
//! 4 the state left X, 5 (`replay`) a command differs from the recorded one,
//! 6 (`run`) the plant contradicts the scenario, 7 (`run`) not fully
//! recorded, 8 (`conformance`) the plant broke a rule of the contract (see
//! [`exit`]).

use minmax_mpc::{conformance, exit, experiments, launcher, replay, sim};

use clap::{Parser, Subcommand};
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
    command: Option<Command>,
    /// Flags of the default command, `run`.
    #[command(flatten)]
    run: launcher::RunArgs,
}

#[derive(Debug, Subcommand)]
enum Command {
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
    /// Regenerate the tables and plots under docs/results/ (issue 7).
    Experiments(experiments::ExperimentsArgs),
    /// Republish a recording's states to a controller and compare its commands (docs/replay.md).
    Replay(replay::ReplayArgs),
    /// Drive a plant through the contract's rules and print a pass/fail table (docs/plant-contract.md).
    Conformance(conformance::ConformanceArgs),
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse_from(replay::plant_replay_alias(std::env::args_os().collect())) {
        Ok(cli) => cli,
        Err(error) => {
            // clap prints help/version to stdout with exit 0, usage errors with 2.
            let _ = error.print();
            return ExitCode::from(if error.use_stderr() {
                exit::BAD_INPUT
            } else {
                0
            });
        }
    };
    let command = cli.command.unwrap_or(Command::Run(cli.run));
    exit::ignore_file_size_signal();
    if command.uses_iceoryx2() {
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
    let outcome = match command {
        Command::Run(args) => launcher::run(args),
        Command::Sim(args) => sim::run(args),
        Command::Plant(args) => plant::cli::run(args),
        Command::Controller(args) => controller::cli::run(args),
        Command::Recorder(args) => recorder::cli::run(args),
        Command::Experiments(args) => experiments::run(args),
        Command::Replay(args) => replay::run(args),
        Command::Conformance(args) => conformance::run(args),
    };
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

impl Command {
    /// The commands that open iceoryx2 services (and so must never die of
    /// a signal half-way through creating one). `sim` and `experiments`
    /// keep the default signal behaviour.
    fn uses_iceoryx2(&self) -> bool {
        match self {
            Command::Run(_)
            | Command::Plant(_)
            | Command::Controller(_)
            | Command::Replay(_)
            | Command::Conformance(_) => true,
            Command::Recorder(args) => {
                matches!(args.command, recorder::cli::RecorderCommand::Record(_))
            }
            Command::Sim(_) | Command::Experiments(_) => false,
        }
    }
}
