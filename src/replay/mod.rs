//! `replay FILE.mcap`: a regression check for controller changes.
//!
//! A recording holds every state sample a plant published and every
//! command the controller answered with. Replaying it publishes the
//! recorded states again, in lockstep and over the same iceoryx2 contract
//! a plant uses, to a controller — one this command starts (the same
//! executable in the `controller` role, configured from the recording's
//! scenario, with `--policy`/`--nc`/`--adversary` overrides) or an external
//! one (`--controller external`) — and compares each new command with the
//! recorded answer to the same sample ([`plan`] says which, [`compare`]
//! how). The states are the recorded ones, not re-simulated: a changed
//! controller is judged on exactly the states the old one saw, so the
//! first difference is where the behaviour changed, not a consequence of
//! an earlier one. See `docs/replay.md`.
//!
//! Exit codes: 0 every compared command is equal, [`crate::exit::Exit::CommandsDiffer`] (5) some
//! differ, 2 bad input (missing or unreadable file, not MCAP, no state or
//! command channel, no controller configuration, bad flag), 1 anything
//! else (the controller did not attach or answer, interrupted).

pub mod compare;
pub mod drive;
pub mod peer;
pub mod plan;
pub mod report;

use crate::exit::bad_input;
use crate::launcher::children::ChildProcess;
use crate::system::System;
use anyhow::Context;
use clap::{Args, ValueEnum};
use compare::Comparison;
use drive::DriveSettings;
use plant::runtime::PlantPorts;
use report::{ReplaySummary, Setup};
use shared::contract::ports::create_run_node;
use shared::contract::ServiceNames;
use std::ffi::OsString;
use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

/// Who answers the replayed samples.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ControllerFlag {
    /// Start `minmax-mpc controller` configured from the recording.
    Start,
    /// Wait for a controller started by hand on the replay's run id.
    External,
}

/// Flags of `replay`.
#[derive(Debug, Clone, Args)]
pub struct ReplayArgs {
    /// The recording (`runs/<run-id>/<run-id>.mcap`).
    pub file: PathBuf,
    /// Start the controller, or wait for an external one.
    #[arg(long, value_enum, default_value_t = ControllerFlag::Start)]
    pub controller: ControllerFlag,
    /// `--policy`, `--nc`, `--adversary`: replace the recorded values.
    #[command(flatten)]
    pub policy: shared::flags::PolicyFlags,
    /// The model to replay with (default: the one the recording's metadata names).
    #[arg(long)]
    pub model: Option<String>,
    /// Run id of the replay's services (default: generated, `replay-…`).
    #[arg(long)]
    pub run_id: Option<String>,
    /// Largest |u_new − u_recorded| per component still counted as equal.
    #[arg(long, default_value_t = 0.0)]
    pub tolerance: f64,
    /// How many differences to list.
    #[arg(long, default_value_t = 10)]
    pub show: usize,
    /// Also publish samples that have no recorded answer (not compared).
    #[arg(long)]
    pub include_unanswered: bool,
    /// Seconds to wait for the controller to attach.
    #[arg(long, default_value_t = 60.0)]
    pub connect_timeout_s: f64,
    /// Seconds to wait for the answer to one sample.
    #[arg(long, default_value_t = 30.0)]
    pub answer_timeout_s: f64,
    /// Print one JSON summary object instead of the text report.
    #[arg(long)]
    pub json: bool,
    /// No progress lines on stderr.
    #[arg(long)]
    pub quiet: bool,
}

/// `minmax-mpc plant --replay FILE …` is `minmax-mpc replay FILE …`: the
/// first spelling of the command, kept as an alias so the plant's own flags stay as
/// they are. Any other command line is returned unchanged.
pub fn plant_replay_alias(args: Vec<OsString>) -> Vec<OsString> {
    if args.get(1).is_some_and(|a| a == "plant") && args.get(2).is_some_and(|a| a == "--replay") {
        let mut rewritten = vec![args[0].clone(), OsString::from("replay")];
        rewritten.extend(args.into_iter().skip(3));
        return rewritten;
    }
    args
}

fn seconds(flag: &str, value: f64) -> anyhow::Result<Duration> {
    if value.is_finite() && value > 0.0 {
        Ok(Duration::from_secs_f64(value))
    } else {
        Err(bad_input(format!(
            "{flag} {value}: must be a positive number of seconds"
        )))
    }
}

/// Runs `replay` for the built-in unicycle.
pub fn run(args: ReplayArgs) -> anyhow::Result<ExitCode> {
    run_for(&crate::system::unicycle::UnicycleSystem, args)
}

/// The model a replay of `args` runs: `--model`, else the one the
/// recording's metadata names (`None` if the file cannot be read: the
/// replay reports that in its own words).
pub fn model_of(args: &ReplayArgs) -> Option<String> {
    args.model.clone().or_else(|| {
        recorder::read::read_run(&args.file)
            .ok()
            .map(|run| run.model().to_string())
    })
}

/// Runs `replay` for `system`: the recording's states, which must have the
/// model's `N` components, republished to a controller of `system`.
pub fn run_for<S, const N: usize, const M: usize, const P: usize>(
    system: &S,
    args: ReplayArgs,
) -> anyhow::Result<ExitCode>
where
    S: System<N, M, P>,
{
    if !(args.tolerance.is_finite() && args.tolerance >= 0.0) {
        return Err(bad_input(format!(
            "--tolerance {}: must be a finite number >= 0",
            args.tolerance
        )));
    }
    let settings = DriveSettings {
        connect_timeout: seconds("--connect-timeout-s", args.connect_timeout_s)?,
        answer_timeout: seconds("--answer-timeout-s", args.answer_timeout_s)?,
        progress: !args.quiet,
    };
    let recorded = recorder::read::read_run(&args.file).map_err(|e| bad_input(e.to_string()))?;
    let plan = plan::plan(&recorded, args.include_unanswered);
    if let Some(step) = plan
        .steps
        .iter()
        .find(|step| step.sample.state_dim as usize != N)
    {
        return Err(bad_input(format!(
            "{}: sample {} has {} state components, model '{}' has {N} (the recording names model '{}'; --model chooses another)",
            args.file.display(),
            step.sample.sequence,
            step.sample.state_dim,
            system.name(),
            recorded.model()
        )));
    }
    if plan.comparable() == 0 {
        return Err(bad_input(format!(
            "{}: no state sample on '/plant/state' has a recorded answer on '/controller/command'; nothing to compare",
            args.file.display()
        )));
    }
    if !recorded.complete && !args.quiet {
        eprintln!(
            "replay: {} is incomplete ({}); replaying what is readable",
            args.file.display(),
            recorded.incomplete_reason.as_deref().unwrap_or("no footer")
        );
    }
    let run_id = args
        .run_id
        .clone()
        .unwrap_or_else(|| shared::contract::generated_run_id("replay"));
    let overrides = peer::Overrides {
        policy: args.policy.policy,
        nc: args.policy.nc,
        adversary: args.policy.adversary,
    };
    let scenario = peer::controller_scenario(&recorded, &overrides, &run_id, system.name())?;
    // The model's own checks (its parameters, x0, the disturbance bound,
    // N_c against its limit) before a controller is started on it.
    crate::system::resolve_model(system, &scenario).map_err(|e| {
        bad_input(format!(
            "controller configuration (from {} and flags), model '{}': {e}",
            args.file.display(),
            system.name()
        ))
    })?;
    let names = ServiceNames::new(&run_id).map_err(|e| bad_input(format!("--run-id: {e}")))?;
    let dir = std::env::temp_dir().join("minmax-mpc-replay").join(&run_id);
    std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
    let scenario_path = dir.join("scenario.toml");
    std::fs::write(&scenario_path, scenario.to_toml_string())
        .with_context(|| format!("writing {}", scenario_path.display()))?;

    // Named as the run's plant, so the controller's liveness watch sees
    // the replay as its plant (and notices if it dies).
    let node = create_run_node(&run_id, "plant")?;
    let ports = PlantPorts::open(&node, &names).context("opening the replay's services")?;
    let controller_args: Vec<String> = vec![
        "controller".into(),
        "--run-id".into(),
        run_id.clone(),
        "--scenario".into(),
        scenario_path.display().to_string(),
    ];
    let mut child = match args.controller {
        ControllerFlag::Start => Some(ChildProcess::spawn("controller", &controller_args)?),
        ControllerFlag::External => {
            eprintln!(
                "replay: waiting for a controller on {}; start one with\n  minmax-mpc {}",
                names.command,
                controller_args.join(" ")
            );
            None
        }
    };
    let mut comparison = Comparison::new(args.tolerance, args.show);
    let outcome = drive::await_controller(&node, &ports, child.as_mut(), settings.connect_timeout)
        .and_then(|()| {
            drive::drive(
                &node,
                &ports,
                &plan,
                &mut comparison,
                child.as_mut(),
                &settings,
            )
        });
    if let Some(child) = child.as_mut() {
        child.stop(Duration::from_secs(5));
    }
    let _ = std::fs::remove_dir_all(&dir);
    let counts = outcome?;

    let summary = ReplaySummary::new(
        Setup {
            file: args.file.display().to_string(),
            file_complete: recorded.complete,
            controller: match args.controller {
                ControllerFlag::Start => "started",
                ControllerFlag::External => "external",
            },
            run_id,
            model: system.name().to_string(),
            policy: format!("{:?}", scenario.policy).to_lowercase(),
            nc: scenario.nc,
            adversary: format!("{:?}", scenario.adversary).to_lowercase(),
        },
        &plan,
        counts,
        comparison,
    );
    let text = if args.json {
        serde_json::to_string_pretty(&summary)? + "\n"
    } else {
        summary.text()
    };
    // A closed pipe (`| head`) is the reader's choice, not a failure.
    let _ = std::io::stdout().lock().write_all(text.as_bytes());
    Ok(ExitCode::from(if summary.identical {
        crate::exit::Exit::Success
    } else {
        crate::exit::Exit::CommandsDiffer
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn os(args: &[&str]) -> Vec<OsString> {
        args.iter().map(OsString::from).collect()
    }

    #[test]
    fn plant_replay_is_the_replay_command_and_nothing_else_is_rewritten() {
        assert_eq!(
            plant_replay_alias(os(&["mm", "plant", "--replay", "f.mcap", "--nc", "1"])),
            os(&["mm", "replay", "f.mcap", "--nc", "1"])
        );
        for unchanged in [
            &["mm", "plant", "--run-id", "r"][..],
            &["mm", "replay", "f.mcap"][..],
            &["mm", "--replay"][..],
            &["mm"][..],
        ] {
            assert_eq!(plant_replay_alias(os(unchanged)), os(unchanged));
        }
    }
}
