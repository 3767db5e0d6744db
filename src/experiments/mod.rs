//! `experiments`: regenerates every table and plot under `docs/results/`.
//!
//! A reader chooses a controller from pictures and tables, so one
//! command must rebuild all of them from the code. The command runs `k_aux`
//! and the MPC (`N_c = 1, 2, 3`) from the fixed initial states of
//! [`states::ALL`] under no disturbance, constant `±d_max` and a seeded
//! random one, through the same closed loop as `sim` ([`trace`]), and writes
//! markdown tables ([`table`]), SVG plots ([`plots`], [`worst_case`]) and
//! the adversary study ([`adversary`]). MPC rows appear as soon as the controller can
//! build the MPC policy; until then they are listed as unavailable.
//!
//! That is the unicycle's: its named states and plots draw its geometry.
//! Any other registered system runs [`model`]: the same closed loops from
//! its own X0 grid, with the tables (not the plots).

pub mod adversary;
pub mod model;
pub mod plots;
pub mod runs;
pub mod states;
pub mod table;
pub mod worst_case;
mod write;

use crate::exit::bad_input;
use crate::sim::build_model;
use clap::Args;
use runs::{PolicyLabel, Run};
use shared::disturbance::DisturbanceSpec;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Flags of `experiments`.
#[derive(Debug, Clone, Args)]
pub struct ExperimentsArgs {
    /// Output directory (created if missing; files in it are overwritten).
    /// Default: docs/results for the unicycle, results/<model> for another model.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// The model (default: the binary's default model).
    #[arg(long)]
    pub model: Option<String>,
    /// Print one JSON summary instead of the text (another model than the unicycle only).
    #[arg(long)]
    pub json: bool,
    /// Reduced run: three states, two disturbances, shorter t-max.
    #[arg(long)]
    pub quick: bool,
    /// Stop each run after this many seconds if Θ is not reached.
    #[arg(long)]
    pub t_max: Option<f64>,
    /// Skip the adversary-strength study.
    #[arg(long)]
    pub no_adversary_study: bool,
}

/// The seed of the random disturbance.
pub const RANDOM_SEED: u64 = 7;

/// `t-max` of the full run, seconds.
pub const FULL_T_MAX_S: f64 = 20.0;
/// `t-max` of `--quick`, seconds.
pub const QUICK_T_MAX_S: f64 = 10.0;

/// The plant disturbances of every experiments plan, for a bound `d_max`:
/// none, `+d_max`, `−d_max` and the seeded random one; `quick`: none and
/// `−d_max` only.
pub fn plan_disturbances(d_max: f64, quick: bool) -> Vec<DisturbanceSpec> {
    if quick {
        vec![
            DisturbanceSpec::None,
            DisturbanceSpec::Const { value: -d_max },
        ]
    } else {
        vec![
            DisturbanceSpec::None,
            DisturbanceSpec::Const { value: d_max },
            DisturbanceSpec::Const { value: -d_max },
            DisturbanceSpec::Random { seed: RANDOM_SEED },
        ]
    }
}

/// The plan of the full run (`quick = false`) or of `--quick`.
pub fn default_plan(quick: bool, t_max_s: Option<f64>) -> anyhow::Result<runs::Plan> {
    let model = build_model("corrected", None)?;
    let d_max = model.params().d_max;
    let states = if quick {
        states::QUICK
            .iter()
            .filter_map(|name| states::by_name(name))
            .collect()
    } else {
        states::ALL.to_vec()
    };
    let disturbances = plan_disturbances(d_max, quick);
    Ok(runs::Plan {
        model,
        states,
        disturbances,
        policies: PolicyLabel::STANDARD.to_vec(),
        t_max_s: t_max_s.unwrap_or(if quick { QUICK_T_MAX_S } else { FULL_T_MAX_S }),
    })
}

/// What a finished experiment wrote.
#[derive(Debug, Clone)]
pub struct Outcome {
    /// Every run, in plan order.
    pub runs: Vec<Run>,
    /// Files written, relative to the output directory.
    pub files: Vec<PathBuf>,
}

/// Runs `plan` and writes everything into `out`.
pub fn run_plan(plan: &runs::Plan, out: &Path, adversary_study: bool) -> anyhow::Result<Outcome> {
    runs::check_policies(plan.model, &plan.policies)?;
    let runs = runs::execute(plan, &plan.policies)?;
    let study = if adversary_study {
        adversary::study(plan)?
    } else {
        None
    };
    let files = write::all(out, plan, &plan.policies, &runs, study.as_ref())?;
    Ok(Outcome { runs, files })
}

/// Runs `experiments`.
pub fn run(args: ExperimentsArgs) -> anyhow::Result<ExitCode> {
    if let Some(t_max) = args.t_max {
        if !(t_max.is_finite() && t_max > 0.0) {
            return Err(bad_input(format!(
                "--t-max {t_max}: must be a positive number of seconds"
            )));
        }
    }
    if args.json {
        return Err(bad_input(
            "--json: the unicycle's experiments write docs/results/ and print text only",
        ));
    }
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("docs/results"));
    let plan = default_plan(args.quick, args.t_max)?;
    let outcome = run_plan(&plan, &out, !args.no_adversary_study)?;
    print_summary(&plan, &outcome, &out);
    Ok(ExitCode::SUCCESS)
}

fn print_summary(plan: &runs::Plan, outcome: &Outcome, out: &Path) {
    let reached = outcome
        .runs
        .iter()
        .filter(|r| r.trace.report.reached)
        .count();
    println!(
        "{} runs ({} states × {} disturbances × {} policies), {reached} reached Θ",
        outcome.runs.len(),
        plan.states.len(),
        plan.disturbances.len(),
        outcome.runs.len() / (plan.states.len() * plan.disturbances.len()).max(1)
    );
    let disturbance = DisturbanceSpec::None.to_string();
    print!(
        "{}",
        table::aggregate_table(&plan.policies, &[disturbance], &outcome.runs)
    );
    println!(
        "wrote {} files under {}",
        outcome.files.len(),
        out.display()
    );
}
