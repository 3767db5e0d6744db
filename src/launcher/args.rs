//! The flags of `run` and how they combine with `--config FILE.toml` into
//! one validated [`Scenario`]: defaults < config file < flags.
//!
//! Flags are validated with the same functions as `sim` (same error texts,
//! exit code 2), so `run --x0 …` and `sim --x0 …` reject the same values
//! with the same words.

use crate::exit::bad_input;
use crate::sim::{parse_disturbance, parse_state};
use crate::system::resolve::{params_of, smallest, x0_of, ModelRun};
use crate::system::{ParamInvalid, System};
use clap::Args;
use shared::flags::ScenarioFlags;
use shared::model::{BangBangDesign, Model, State};
use shared::scenario::{ClockMode, PlantSource, Scenario};
use std::path::PathBuf;

/// Flags of `run` (the default command). Unset flags take the value of
/// `--config`, else the scenario defaults.
#[derive(Debug, Clone, Default, Args)]
pub struct RunArgs {
    /// The scenario's flags, shared with `sim` (`--model`, `--formulas`,
    /// `--delta`, `--x0`, `--disturbance`, `--t-max`, `--policy`, `--nc`,
    /// `--adversary`, `--threads`).
    #[command(flatten)]
    pub scenario: ScenarioFlags,
    /// Clock mode (default realtime).
    #[arg(long, value_enum)]
    pub mode: Option<ClockMode>,
    /// Plant watchdog timeout in seconds (realtime; default 2δ).
    #[arg(long, allow_negative_numbers = true)]
    pub watchdog_timeout: Option<f64>,
    /// Scenario file (TOML); flags override its values.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Start the simulator (`sim`) or wait for an external plant.
    #[arg(long, value_enum)]
    pub plant: Option<PlantSource>,
    /// Directory for the run directories (scenario, MCAP, statistics).
    #[arg(long, default_value = "runs")]
    pub output_dir: PathBuf,
    /// Run id (service prefix `mmpc/<run-id>/`); default: generated.
    #[arg(long)]
    pub run_id: Option<String>,
    /// Print one JSON summary object instead of the human summary.
    #[arg(long)]
    pub json: bool,
    /// Do not print progress lines.
    #[arg(long)]
    pub quiet: bool,
    /// Run the plant and the controller under SCHED_FIFO with this
    /// priority (1–99; never the recorder or the launcher).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(i32).range(1..=99))]
    pub realtime_priority: Option<i32>,
    /// Lock the plant's and the controller's memory (mlockall).
    #[arg(long)]
    pub lock_memory: bool,
    /// Pin a role to a CPU: `--cpu plant=1 --cpu controller=0` (roles:
    /// plant, controller, recorder).
    #[arg(long, value_name = "ROLE=K", value_parser = parse_role_cpu)]
    pub cpu: Vec<(String, usize)>,
    /// Realtime: the simulator plant spends the last N µs before each
    /// sampling instant polling instead of sleeping (`plant --spin-us`;
    /// an external plant does this on its own).
    #[arg(long, value_name = "N")]
    pub spin_us: Option<u64>,
    /// Write each process's per-sample timeline into this directory
    /// (`plant.csv`, `controller.csv`, `recorder.csv`; join them with
    /// `minmax-mpc timeline DIR`).
    #[arg(long, value_name = "DIR")]
    pub timeline: Option<PathBuf>,
}

/// Merges defaults, the config file and the flags for the unicycle, and
/// validates the result ([`resolve_for`] for any system).
pub fn resolve(args: &RunArgs) -> anyhow::Result<Scenario> {
    resolve_for(&crate::system::unicycle::UnicycleSystem, args).map(|(scenario, _)| scenario)
}

/// `--FLAG (or key KEY in --config): KEY = VALUE: REASON` for a value the
/// model refused (`model.params…`: the config file's table).
fn model_error(error: &ParamInvalid) -> anyhow::Error {
    if error.key.starts_with("model.params") {
        return bad_input(format!("--config: {error}"));
    }
    let flag = error.key.replace('_', "-");
    bad_input(format!(
        "--{flag} (or key {} in --config): {error}",
        error.key
    ))
}

/// Merges defaults, the config file and the flags, validates the result
/// and checks it with `system` (its `[model.params]`, δ, x0 and the
/// disturbance bound). The scenario returned names the model and holds the
/// resolved x0 and disturbance, so every process started with it runs the
/// same system from the same start.
pub fn resolve_for<S, const N: usize, const M: usize, const P: usize>(
    system: &S,
    args: &RunArgs,
) -> anyhow::Result<(Scenario, ModelRun<S::Design, N>)>
where
    S: System<N, M, P>,
{
    let mut disturbance_given = args.scenario.start.disturbance.is_some();
    let mut s = match &args.config {
        Some(path) => {
            let text = std::fs::read_to_string(path)
                .map_err(|e| bad_input(format!("--config {}: {e}", path.display())))?;
            let scenario = Scenario::parse_unvalidated(&text, &path.display().to_string())
                .map_err(|e| bad_input(format!("--config: {e}")))?;
            disturbance_given |= text
                .parse::<toml::Table>()
                .is_ok_and(|table| table.contains_key("disturbance"));
            scenario
        }
        None => Scenario::default(),
    };
    if !disturbance_given {
        s.disturbance = system.default_disturbance().to_string();
    }
    let (design, flag_x0) = apply_model_flags(system, &mut s, &args.scenario)?;
    if let Some(x) = flag_x0 {
        // A flag's x0 is written normalised (the unicycle: θ wrapped), as
        // the launcher always wrote it; a config file's as given.
        s.x0 = design.normalize_state(&x).as_slice().to_vec();
    }
    if let Some(mode) = args.mode {
        s.mode = mode;
    }
    if let Some(plant) = args.plant {
        s.plant = plant;
    }
    if args.watchdog_timeout.is_some() {
        s.watchdog_timeout = args.watchdog_timeout;
    }
    if let Some(run_id) = &args.run_id {
        s.run_id = run_id.clone();
        if run_id.is_empty() {
            return Err(bad_input("--run-id '': must not be empty"));
        }
    }
    if let (Some(n), PlantSource::External) = (args.spin_us, s.plant) {
        return Err(bad_input(format!(
            "--spin-us {n}: applies to the simulator plant (--plant sim); an external plant spins on its own"
        )));
    }
    let run = check_scenario(system, &mut s, design)?;
    let delta_us = run.design.sampling_interval() * 1e6;
    if let Some(n) = args.spin_us.filter(|&n| n as f64 >= delta_us) {
        return Err(bad_input(format!(
            "--spin-us {n}: the spin before each instant must be shorter than δ = {delta_us} µs"
        )));
    }
    if s.run_id.is_empty() {
        s.run_id = shared::contract::generated_run_id("run");
    }
    Ok((s, run))
}

/// Sets the shared flags' values in `s` (over its defaults or config
/// file), each checked with the error naming the flag and its value, and
/// builds the design they name. Returns the design and `--x0` as parsed
/// (not normalised: `run` writes it normalised, `sim` normalises its start
/// state once, whichever way it was given).
pub fn apply_model_flags<S, const N: usize, const M: usize, const P: usize>(
    system: &S,
    s: &mut Scenario,
    flags: &ScenarioFlags,
) -> anyhow::Result<(S::Design, Option<State<N>>)>
where
    S: System<N, M, P>,
{
    if let Some(formulas) = &flags.model.formulas {
        s.formulas = formulas
            .parse()
            .map_err(|message: String| bad_input(format!("--formulas: {message}")))?;
    }
    if flags.model.delta.is_some() {
        s.delta = flags.model.delta;
    }
    let params = params_of(system, s).map_err(|e| model_error(&e))?;
    let design = system.design(&params, s.delta).map_err(|e| {
        if e.key == "delta" {
            bad_input(format!("--delta: {}", e.reason))
        } else {
            model_error(&e)
        }
    })?;
    let d_max = smallest(&design.disturbance_max());
    let x0 = match &flags.start.x0 {
        Some(text) => {
            let names: Vec<&str> = system.state_components().iter().map(|c| c.name).collect();
            let x = parse_state::<N>(text, &names, |x| system.check_x0(&design, x))?;
            s.x0 = x.as_slice().to_vec();
            Some(x)
        }
        None => None,
    };
    if let Some(disturbance) = &flags.start.disturbance {
        parse_disturbance(disturbance, d_max)?;
        s.disturbance = disturbance.clone();
    }
    flags.start.apply_t_max(s)?;
    flags.policy.apply(s)?;
    flags.solver.apply(s)?;
    Ok((design, x0))
}

/// Validates the whole scenario (the config file's values the flags did
/// not replace) and the model's part of it, with errors naming the flag
/// and the key; fills in the resolved x0 and the model's name.
pub fn check_scenario<S, const N: usize, const M: usize, const P: usize>(
    system: &S,
    s: &mut Scenario,
    design: S::Design,
) -> anyhow::Result<ModelRun<S::Design, N>>
where
    S: System<N, M, P>,
{
    s.validate().map_err(|e| {
        let flag = e.key.replace('_', "-");
        bad_input(format!("--{flag} (or key {} in --config): {e}", e.key))
    })?;
    let x0 = x0_of(system, &design, &s.x0).map_err(|e| model_error(&e))?;
    let disturbance = s
        .disturbance_spec_within(smallest(&design.disturbance_max()))
        .map_err(|e| model_error(&ParamInvalid::from(e)))?;
    s.x0 = x0.as_slice().to_vec();
    s.model.name = system.name().to_string();
    Ok(ModelRun {
        design,
        x0,
        disturbance,
    })
}

/// Parses `ROLE=K` of `--cpu`.
fn parse_role_cpu(text: &str) -> Result<(String, usize), String> {
    let (role, cpu) = text
        .split_once('=')
        .ok_or_else(|| format!("'{text}': expected ROLE=K, e.g. plant=1"))?;
    if !["plant", "controller", "recorder"].contains(&role) {
        return Err(format!("'{role}': expected plant, controller or recorder"));
    }
    let cpu = cpu
        .parse()
        .map_err(|_| format!("'{cpu}': expected a CPU number"))?;
    Ok((role.to_string(), cpu))
}

impl RunArgs {
    /// `--timeline DIR/<role>.csv` for `role` if `--timeline DIR` was given.
    pub fn timeline_args_of(&self, role: &str) -> Vec<String> {
        self.timeline
            .iter()
            .flat_map(|dir| {
                let file = dir.join(format!("{role}.csv"));
                [
                    "--timeline".to_string(),
                    file.to_string_lossy().into_owned(),
                ]
            })
            .collect()
    }

    /// `--spin-us N` for the plant if `--spin-us N` was given.
    pub fn spin_args_of(&self, role: &str) -> Vec<String> {
        match self.spin_us {
            Some(n) if role == "plant" => vec!["--spin-us".into(), n.to_string()],
            _ => Vec::new(),
        }
    }

    /// The real-time flags to pass on to `role`.
    pub fn realtime_args_of(&self, role: &str) -> Vec<String> {
        let scheduled = role == "plant" || role == "controller";
        let options = shared::realtime::RealtimeArgs {
            realtime_priority: self.realtime_priority.filter(|_| scheduled),
            lock_memory: self.lock_memory && scheduled,
            cpu: self
                .cpu
                .iter()
                .rev()
                .find(|(r, _)| r == role)
                .map(|(_, k)| *k),
        };
        options.to_args()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use shared::flags::StartFlags;

    #[test]
    fn flags_override_the_config_file_and_bad_values_name_the_flag() {
        let dir = std::env::temp_dir().join(format!("mmpc-args-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let config = dir.join("s.toml");
        std::fs::write(&config, "t_max = 5.0\nmode = \"lockstep\"\nnc = 3\n").unwrap();
        let args = RunArgs {
            config: Some(config.clone()),
            scenario: ScenarioFlags {
                start: StartFlags {
                    t_max: Some(7.0),
                    ..StartFlags::default()
                },
                ..ScenarioFlags::default()
            },
            run_id: Some("a".into()),
            ..RunArgs::default()
        };
        let s = resolve(&args).unwrap();
        assert_eq!((s.t_max, s.mode, s.nc), (7.0, ClockMode::Lockstep, 3));
        std::fs::write(&config, "nc = 99\n").unwrap();
        let error = resolve(&args).unwrap_err().to_string();
        assert!(error.contains("nc") && error.contains("99"), "{error}");
        std::fs::write(&config, "speed = 1\n").unwrap();
        let error = resolve(&args).unwrap_err().to_string();
        assert!(error.contains("speed"), "{error}");
        let bad = RunArgs {
            scenario: ScenarioFlags {
                start: StartFlags {
                    x0: Some("1,2".into()),
                    ..StartFlags::default()
                },
                ..ScenarioFlags::default()
            },
            ..RunArgs::default()
        };
        assert!(resolve(&bad)
            .unwrap_err()
            .to_string()
            .starts_with("--x0 '1,2'"));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
