//! `minmax-mpc conformance`: does a plant follow the contract?
//!
//! A contract only our own plant follows is unproven. This
//! command takes the controller's and the launcher's side of one run —
//! it announces a scenario of its own, answers the plant's samples from a
//! fixed script ([`session`]) instead of an MPC, and watches the plant's
//! node — then judges what it saw against each rule of
//! `docs/plant-contract.md` ([`rules`]) and prints a pass/fail table with
//! the reason for each failure. Exit code 0 when every rule passes,
//! [`crate::exit::Exit::ConformanceFailed`] when one fails.
//!
//! `--plant external`: you start your plant with the printed run id (it
//! reads everything else from the announcement). `--plant sim`: this
//! command starts the built-in simulator plant (`minmax-mpc plant`), the
//! reference every foreign plant is compared with.

pub mod rules;
pub mod session;

use crate::exit;
use clap::{Args, ValueEnum};
use rules::{Context, Verdict, RULES};
use shared::contract::handshake::ScenarioAnnouncement;
use shared::contract::ports::{PortIoError, PortOpenError};
use shared::scenario::{ClockMode, Scenario};
use std::process::ExitCode;
use std::time::Duration;
use thiserror::Error;

/// Where the conformance run starts: far from Θ and from the boundary of X,
/// heading along +x, so the straight-ahead script (0.6 m/s at most × t_max)
/// stays inside X and outside Θ.
pub const START: [f64; 3] = [-0.5, 0.3, 0.0];

/// Which plant to check.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum PlantChoice {
    /// A plant you start yourself with `--run-id` (any language).
    External,
    /// The built-in simulator plant, started by this command.
    Sim,
}

/// `minmax-mpc conformance` flags.
#[derive(Debug, Clone, Args)]
pub struct ConformanceArgs {
    /// `external`: start your plant yourself with the run id; `sim`: the
    /// built-in simulator.
    #[arg(long, value_enum)]
    pub plant: PlantChoice,
    /// Run id (default: generated and printed).
    #[arg(long)]
    pub run_id: Option<String>,
    /// Clock mode announced to the plant: lockstep or realtime.
    #[arg(long, default_value = "lockstep", value_parser = parse_mode)]
    pub mode: ClockMode,
    /// Plant time of the run, s; the final sample is ⌈t_max/δ⌉ and must be
    /// at least 40 (the script's probes end at sample 35).
    #[arg(long, default_value_t = 1.2)]
    pub t_max: f64,
    /// δ, s (default: the model's).
    #[arg(long)]
    pub delta: Option<f64>,
    /// Seconds to wait for the plant's first sample.
    #[arg(long, default_value_t = 60.0)]
    pub wait: f64,
    /// Largest difference between two states that must be equal (raise it
    /// for a noisy real plant).
    #[arg(long, default_value_t = 1e-9)]
    pub state_tolerance: f64,
    /// Print the table as JSON.
    #[arg(long)]
    pub json: bool,
}

fn parse_mode(text: &str) -> Result<ClockMode, String> {
    match text {
        "realtime" => Ok(ClockMode::Realtime),
        "lockstep" => Ok(ClockMode::Lockstep),
        other => Err(format!("'{other}': expected realtime or lockstep")),
    }
}

/// What can stop a conformance run before it judges anything.
#[derive(Debug, Error)]
pub enum ConformanceError {
    /// The run id is not valid.
    #[error("--run-id: {0}")]
    RunId(String),
    /// A port could not be opened.
    #[error(transparent)]
    Open(#[from] PortOpenError),
    /// A port failed.
    #[error(transparent)]
    Io(#[from] PortIoError),
    /// SIGINT/SIGTERM.
    #[error("interrupted")]
    Interrupted,
}

/// The conformance scenario for `args`.
fn scenario(args: &ConformanceArgs, run_id: &str) -> anyhow::Result<Scenario> {
    let scenario = Scenario {
        run_id: run_id.to_string(),
        x0: START.to_vec(),
        mode: args.mode,
        t_max: args.t_max,
        delta: args.delta,
        disturbance: "none".into(),
        ..Scenario::default()
    };
    scenario
        .validate()
        .map_err(|e| exit::bad_input(e.to_string()))?;
    let final_sequence = ScenarioAnnouncement::from_scenario(&scenario).final_sequence();
    if final_sequence < session::MIN_FINAL_SEQUENCE {
        return Err(exit::bad_input(format!(
            "--t-max {}: the final sample would be {final_sequence}, the script needs at least {}",
            args.t_max,
            session::MIN_FINAL_SEQUENCE
        )));
    }
    Ok(scenario)
}

/// Runs `minmax-mpc conformance`.
pub fn run(args: ConformanceArgs) -> anyhow::Result<ExitCode> {
    let run_id = args
        .run_id
        .clone()
        .unwrap_or_else(|| shared::contract::generated_run_id("conformance"));
    shared::contract::validate_run_id(&run_id)
        .map_err(|e| exit::bad_input(format!("--run-id '{run_id}': {e}")))?;
    let scenario = scenario(&args, &run_id)?;
    let announcement = ScenarioAnnouncement::from_scenario(&scenario);
    eprintln!(
        "conformance run {run_id}: {} mode, δ = {} s, t_max = {} s, x0 = {:?}",
        shared::contract::handshake::mode_name(announcement.mode),
        announcement.delta_s,
        scenario.t_max,
        scenario.x0
    );
    let mut child = match args.plant {
        PlantChoice::External => {
            eprintln!(
                "start your plant now with --run-id {run_id} (waiting {} s)",
                args.wait
            );
            None
        }
        PlantChoice::Sim => Some(start_sim(&scenario)?),
    };
    let wait = Duration::from_secs_f64(args.wait.max(0.0));
    let record = session::run(&announcement, wait, &mut |text| {
        eprintln!("conformance: {text}")
    });
    if let Some((child, dir)) = child.as_mut() {
        stop_child(child);
        let _ = std::fs::remove_dir_all(dir);
    }
    let record = record?;
    let context = Context {
        announcement: &announcement,
        params: scenario.params(),
        tolerance: args.state_tolerance,
    };
    let verdicts: Vec<(&rules::Rule, Verdict)> = RULES
        .iter()
        .map(|r| (r, (r.judge)(&record, &context)))
        .collect();
    let plant_name = record.report.as_ref().map(|r| r.name().to_string());
    if args.json {
        println!(
            "{}",
            json_table(&run_id, &args, plant_name.as_deref(), &verdicts)
        );
    } else {
        print!(
            "{}",
            text_table(&run_id, &args, plant_name.as_deref(), &verdicts)
        );
    }
    let failed = verdicts.iter().any(|(_, v)| matches!(v, Verdict::Fail(_)));
    Ok(ExitCode::from(if failed {
        exit::Exit::ConformanceFailed
    } else {
        exit::Exit::Success
    }))
}

/// Starts `minmax-mpc plant` with the conformance scenario.
fn start_sim(scenario: &Scenario) -> anyhow::Result<(std::process::Child, std::path::PathBuf)> {
    use anyhow::Context as _;
    let dir = std::env::temp_dir().join(format!("mmpc-conformance-{}", scenario.run_id));
    std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
    let path = dir.join("scenario.toml");
    std::fs::write(&path, scenario.to_toml_string())
        .with_context(|| format!("writing {}", path.display()))?;
    let exe = std::env::current_exe().context("finding this executable")?;
    let child = std::process::Command::new(exe)
        .args(["plant", "--run-id", &scenario.run_id, "--scenario"])
        .arg(&path)
        .stdin(std::process::Stdio::null())
        .stdout(std::process::Stdio::null())
        .spawn()
        .context("starting the simulator plant")?;
    Ok((child, dir))
}

/// Waits up to 5 s for the simulator to exit, then stops it.
fn stop_child(child: &mut std::process::Child) {
    let deadline = std::time::Instant::now() + Duration::from_secs(5);
    while std::time::Instant::now() < deadline {
        if matches!(child.try_wait(), Ok(Some(_))) {
            return;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let _ = child.kill();
    let _ = child.wait();
}

fn verdict_parts(verdict: &Verdict) -> (&'static str, &str) {
    match verdict {
        Verdict::Pass => ("PASS", ""),
        Verdict::Fail(why) => ("FAIL", why),
        Verdict::NotApplicable(why) => ("n/a", why),
    }
}

fn text_table(
    run_id: &str,
    args: &ConformanceArgs,
    plant: Option<&str>,
    verdicts: &[(&rules::Rule, Verdict)],
) -> String {
    use std::fmt::Write;
    let mut out = String::new();
    let _ = writeln!(
        out,
        "conformance of plant '{}' (run {run_id}, {:?}):",
        plant.unwrap_or("no report"),
        args.mode
    );
    for (rule, verdict) in verdicts {
        let (status, why) = verdict_parts(verdict);
        let _ = writeln!(out, "  {:<27} {status:<4}  {why}", rule.name);
    }
    let failed = verdicts
        .iter()
        .filter(|(_, v)| matches!(v, Verdict::Fail(_)))
        .count();
    let _ = match failed {
        0 => writeln!(out, "all rules pass"),
        n => writeln!(out, "{n} of {} rules FAIL", verdicts.len()),
    };
    out
}

fn json_table(
    run_id: &str,
    args: &ConformanceArgs,
    plant: Option<&str>,
    verdicts: &[(&rules::Rule, Verdict)],
) -> String {
    let rules: Vec<serde_json::Value> = verdicts
        .iter()
        .map(|(rule, verdict)| {
            let (status, why) = verdict_parts(verdict);
            serde_json::json!({
                "rule": rule.name,
                "checks": rule.checks,
                "result": status,
                "reason": why,
            })
        })
        .collect();
    let passed = !verdicts.iter().any(|(_, v)| matches!(v, Verdict::Fail(_)));
    serde_json::json!({
        "run_id": run_id,
        "mode": format!("{:?}", args.mode).to_lowercase(),
        "plant": plant,
        "passed": passed,
        "rules": rules,
    })
    .to_string()
}
