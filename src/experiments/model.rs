//! `experiments` for any registered system: the closed loops from the
//! model's X0 grid ([`System::x0_grid`]) under no, constant `±d_max` and a
//! seeded random disturbance, for `k_aux` and the MPC (`N_c = 1, 2, 3`, and
//! `N_c = 2` against the strong adversary), through the same closed loop as
//! `sim` ([`run_traced_for`]), so every row is a `sim --json` result.
//!
//! What it reports is what the paper claims for any design meeting
//! RSC1–RSC5: every run reaches Θ without leaving X, and every MPC solve is
//! no worse than `k_aux` (`V(Λ*) ≤ V(0)`, Remark 4.1) — per policy and
//! disturbance (reached, mean time to Θ, mean and worst cost, solve time,
//! solves worse than `k_aux`, Lemma 4.4 value rises), the MPC's cost
//! against `k_aux`'s from the same start and disturbance (ratio p50 and
//! worst), and the default against the strong adversary. It writes
//! `README.md` (the tables) and `runs.json` (every report) into `--out`.
//! The unicycle keeps its own experiments (`docs/results/`: its fixed named
//! states, plots in the plane and worst-case predictions), which draw its
//! geometry.

use super::runs::PolicyLabel;
use super::table::{cell, groups, markdown, time_cell, GroupStats, AGGREGATE_LEADING};
use super::{plan_disturbances, ExperimentsArgs, QUICK_T_MAX_S};
use crate::closed_loop::run_traced_for;
use crate::exit::bad_input;
use crate::sim::SimReport;
use crate::system::resolve::smallest;
use crate::system::System;
use anyhow::Context;
use controller::policy::{AdversaryKind, Policy};
use serde::Serialize;
use shared::disturbance::DisturbanceSpec;
use shared::model::{Model, State};
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

/// `t-max` of the full run of a model's experiments, seconds.
pub const MODEL_T_MAX_S: f64 = 20.0;

/// The most initial states of `--quick`.
pub const QUICK_STATES: usize = 5;

/// What to run for one model.
#[derive(Debug, Clone)]
pub struct ModelPlan<D, const N: usize> {
    /// The design (the model's default parameters).
    pub design: D,
    /// Initial states (the model's X0 grid, or a part of it).
    pub states: Vec<State<N>>,
    /// Plant disturbances.
    pub disturbances: Vec<DisturbanceSpec>,
    /// Policies.
    pub policies: Vec<PolicyLabel>,
    /// `t-max` of every run, seconds.
    pub t_max_s: f64,
}

/// One finished run of a model's experiments.
#[derive(Debug, Clone, Serialize)]
pub struct ModelRun {
    /// The policy (`k_aux`, `MPC Nc=2`, `MPC Nc=2 strong`).
    pub policy: String,
    /// The initial state.
    pub x0: Vec<f64>,
    /// The report `sim --json` gives for this run.
    pub report: SimReport,
    /// The cost of `k_aux` from the same start under the same disturbance
    /// (`null` for `k_aux` itself).
    pub cost_kaux: Option<f64>,
}

/// The `--json` summary of a model's experiments.
#[derive(Debug, Clone, Serialize)]
pub struct ModelSummary {
    /// The model.
    pub model: String,
    /// Initial states run.
    pub states: usize,
    /// The disturbances.
    pub disturbances: Vec<String>,
    /// The policies.
    pub policies: Vec<String>,
    /// Runs that reached Θ.
    pub reached: usize,
    /// Runs that left X.
    pub left_x: usize,
    /// MPC solves with `V(Λ*) > V(0)` over all runs (must be 0).
    pub solves_worse_than_kaux: u64,
    /// Every run.
    pub runs: Vec<ModelRun>,
    /// Files written, relative to the output directory.
    pub files: Vec<PathBuf>,
}

/// The plan for `system` (its default parameters): the whole X0 grid, four
/// disturbances, five policies; `quick`: at most [`QUICK_STATES`] states
/// spread over the grid, no and `−d_max`, `k_aux` and `N_c = 1, 2`.
pub fn plan_for<S, const N: usize, const M: usize, const P: usize>(
    system: &S,
    quick: bool,
    t_max_s: Option<f64>,
) -> anyhow::Result<ModelPlan<S::Design, N>>
where
    S: System<N, M, P>,
{
    let design = system
        .design(&S::Params::default(), None)
        .map_err(|e| bad_input(format!("model '{}': {e}", system.name())))?;
    let grid = system.x0_grid(&design);
    if grid.is_empty() {
        return Err(bad_input(format!(
            "model '{}': its X0 grid is empty, so there is nothing to run",
            system.name()
        )));
    }
    let states = if quick && grid.len() > QUICK_STATES {
        (0..QUICK_STATES)
            .map(|i| grid[i * (grid.len() - 1) / (QUICK_STATES - 1)])
            .collect()
    } else {
        grid
    };
    let d_max = smallest(&design.disturbance_max());
    let disturbances = plan_disturbances(d_max, quick);
    let policies = if quick {
        vec![PolicyLabel::Kaux, PolicyLabel::mpc(1), PolicyLabel::mpc(2)]
    } else {
        vec![
            PolicyLabel::Kaux,
            PolicyLabel::mpc(1),
            PolicyLabel::mpc(2),
            PolicyLabel::mpc(3),
            PolicyLabel::Mpc {
                nc: 2,
                adversary: AdversaryKind::Strong,
            },
        ]
    };
    Ok(ModelPlan {
        design,
        states,
        disturbances,
        policies,
        t_max_s: t_max_s.unwrap_or(if quick { QUICK_T_MAX_S } else { MODEL_T_MAX_S }),
    })
}

/// Runs every (policy, state, disturbance) of `plan`, `k_aux` first, with
/// one progress line per run on stderr (`progress`).
pub fn execute_for<D, const N: usize, const M: usize, const P: usize>(
    plan: &ModelPlan<D, N>,
    progress: bool,
) -> anyhow::Result<Vec<ModelRun>>
where
    D: controller::solver::SolverModel<N, M, P> + Clone + Send + Sync + 'static,
{
    // A configuration the solver refuses fails before the first run.
    for policy in &plan.policies {
        Policy::<D, N, M, P>::new(plan.design.clone(), policy.config())
            .map_err(|error| anyhow::Error::new(error).context(format!("building {policy}")))?;
    }
    let total = plan.policies.len() * plan.states.len() * plan.disturbances.len();
    let mut runs: Vec<ModelRun> = Vec::with_capacity(total);
    let mut kaux_costs = Vec::with_capacity(plan.states.len() * plan.disturbances.len());
    let started = Instant::now();
    for policy in &plan.policies {
        for (s, x0) in plan.states.iter().enumerate() {
            for (d, disturbance) in plan.disturbances.iter().enumerate() {
                let trace = run_traced_for::<D, N, M, P>(
                    plan.design.clone(),
                    *x0,
                    policy.config(),
                    *disturbance,
                    plan.t_max_s,
                    None,
                )
                .with_context(|| {
                    format!("{policy} from {:?} under {disturbance}", x0.as_slice())
                })?;
                let report = trace.report;
                let cost_kaux = if *policy == PolicyLabel::Kaux {
                    kaux_costs.push(report.cost);
                    None
                } else {
                    kaux_costs.get(s * plan.disturbances.len() + d).copied()
                };
                if progress {
                    eprintln!(
                        "[{:>4}/{total}] {:<18} x0 {:<28} {:<12} {:>12}  cost {:>9.4}  (total {:.0} s)",
                        runs.len() + 1,
                        policy.to_string(),
                        format!("{:?}", x0.as_slice()),
                        disturbance.to_string(),
                        time_cell(&report),
                        report.cost,
                        started.elapsed().as_secs_f64()
                    );
                }
                runs.push(ModelRun {
                    policy: policy.to_string(),
                    x0: x0.iter().copied().collect(),
                    report,
                    cost_kaux,
                });
            }
        }
    }
    Ok(runs)
}

/// Per policy and disturbance: reached, mean time to Θ, mean and worst
/// cost, mean solve p50, solves worse than `k_aux`, intervals that missed
/// Lemma 4.4's decrease (`V(t+δ) > V(t) − ∫L`, docs/solver.md §5.1), and
/// the cost relative to `k_aux` from the same start (p50, worst).
pub fn aggregate_markdown(
    policies: &[String],
    disturbances: &[String],
    runs: &[ModelRun],
) -> String {
    let mut header = AGGREGATE_LEADING.to_vec();
    header.extend([
        "cost / k_aux p50",
        "cost / k_aux worst",
        "mean solve p50 [µs]",
        "V(Λ*) > V(0)",
        "Lemma 4.4 decrease missed",
    ]);
    let rows: Vec<Vec<String>> = groups(policies, disturbances, runs, |run| {
        (&run.policy, run.report.disturbance.as_str())
    })
    .into_iter()
    .map(|(policy, disturbance, group)| {
        let stats = GroupStats::of(group.iter().map(|run| &run.report));
        let mut ratios: Vec<f64> = group
            .iter()
            .filter_map(|r| r.cost_kaux.filter(|c| *c > 0.0).map(|c| r.report.cost / c))
            .collect();
        ratios.sort_by(f64::total_cmp);
        let sum = |f: fn(&SimReport) -> Option<u64>| -> Option<u64> {
            group.iter().map(|r| f(&r.report)).sum()
        };
        let mut row = stats.leading_cells(policy.clone(), disturbance.clone(), 4);
        row.extend([
            cell(ratios.get(ratios.len() / 2).copied(), 3),
            cell(ratios.last().copied(), 3),
            cell(stats.mean_solve_p50_us, 0),
            sum(|r| r.worse_than_kaux).map_or("—".into(), |n| n.to_string()),
            sum(|r| r.value_increases).map_or("—".into(), |n| n.to_string()),
        ]);
        row
    })
    .collect();
    markdown(&header, &rows)
}

/// Runs `experiments` for `system`.
pub fn run_for<S, const N: usize, const M: usize, const P: usize>(
    system: &S,
    args: ExperimentsArgs,
) -> anyhow::Result<ExitCode>
where
    S: System<N, M, P>,
{
    let plan = plan_for(system, args.quick, args.t_max)?;
    let mut policies = plan.policies.clone();
    if args.no_adversary_study {
        policies.retain(|p| {
            !matches!(
                p,
                PolicyLabel::Mpc {
                    adversary: AdversaryKind::Strong,
                    ..
                }
            )
        });
    }
    let plan = ModelPlan { policies, ..plan };
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| Path::new("results").join(system.name()));
    let runs = execute_for::<S::Design, N, M, P>(&plan, !args.json)?;
    let policies: Vec<String> = plan.policies.iter().map(ToString::to_string).collect();
    let disturbances: Vec<String> = plan.disturbances.iter().map(ToString::to_string).collect();
    let table = aggregate_markdown(&policies, &disturbances, &runs);
    let mut summary = ModelSummary {
        model: system.name().to_string(),
        states: plan.states.len(),
        reached: runs.iter().filter(|r| r.report.reached).count(),
        left_x: runs.iter().filter(|r| r.report.left_x).count(),
        solves_worse_than_kaux: runs.iter().filter_map(|r| r.report.worse_than_kaux).sum(),
        disturbances,
        policies,
        runs,
        files: Vec::new(),
    };
    write_files(system.name(), &plan, &table, &mut summary, &out)?;
    let text = if args.json {
        serde_json::to_string_pretty(&summary)? + "\n"
    } else {
        format!(
            "{} runs ({} states × {} disturbances × {} policies) of model '{}', {} reached Θ, {} left X, {} MPC solves worse than k_aux\n{table}wrote {} files under {}\n",
            summary.runs.len(),
            summary.states,
            summary.disturbances.len(),
            summary.policies.len(),
            summary.model,
            summary.reached,
            summary.left_x,
            summary.solves_worse_than_kaux,
            summary.files.len(),
            out.display()
        )
    };
    let _ = std::io::stdout().lock().write_all(text.as_bytes());
    Ok(ExitCode::SUCCESS)
}

fn write_files<D, const N: usize>(
    model: &str,
    plan: &ModelPlan<D, N>,
    table: &str,
    summary: &mut ModelSummary,
    out: &Path,
) -> anyhow::Result<()> {
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let readme = format!(
        "# Experiments: model `{model}`\n\n\
         Regenerate with `experiments --model {model}` (this binary). {} initial states of X0 \
         (the model's grid) × disturbances {} × policies {}; t-max {} s; the closed loop of `sim`.\n\n\
         {} of {} runs reached Θ, {} left X; MPC solves with V(Λ*) > V(0): {}.\n\n{table}",
        plan.states.len(),
        summary.disturbances.join(", "),
        summary.policies.join(", "),
        plan.t_max_s,
        summary.reached,
        summary.runs.len(),
        summary.left_x,
        summary.solves_worse_than_kaux,
    );
    for (name, text) in [
        ("README.md", readme),
        (
            "runs.json",
            serde_json::to_string_pretty(&summary.runs)? + "\n",
        ),
    ] {
        let path = out.join(name);
        std::fs::write(&path, text).with_context(|| format!("writing {}", path.display()))?;
        summary.files.push(PathBuf::from(name));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::SolveTimes;
    use controller::policy::PolicyKind;

    fn run(policy: &str, t_reach_s: Option<f64>, cost: f64, p50: Option<f64>) -> ModelRun {
        let mpc = p50.is_some();
        ModelRun {
            policy: policy.to_string(),
            x0: vec![0.0, 0.0],
            report: SimReport {
                reached: t_reach_s.is_some(),
                t_reach_s,
                cost,
                max_radius: 1.0,
                steps: 10,
                x_final: vec![0.0, 0.0],
                left_x: false,
                policy: if mpc {
                    PolicyKind::Mpc
                } else {
                    PolicyKind::Kaux
                },
                nc: mpc.then_some(1),
                formulas: None,
                delta_s: 0.1,
                disturbance: "none".to_string(),
                solve_us: p50.map(|p50| SolveTimes {
                    mean: p50,
                    p50,
                    p99: p50,
                    max: p50,
                }),
                value_increases: mpc.then_some(if t_reach_s.is_some() { 1 } else { 2 }),
                worse_than_kaux: mpc.then_some(0),
                v0: None,
                v0_kaux: None,
            },
            cost_kaux: mpc.then_some(if t_reach_s.is_some() { 4.0 } else { 3.0 }),
        }
    }

    #[test]
    fn the_aggregate_table_has_a_row_per_policy_and_disturbance_with_runs() {
        let runs = [
            run("MPC Nc=1", Some(1.0), 2.0, Some(10.0)),
            run("MPC Nc=1", None, 3.0, Some(20.0)),
            run("k_aux", Some(2.0), 5.0, None),
        ];
        let policies = ["k_aux".to_string(), "MPC Nc=1".to_string()];
        let disturbances = ["none".to_string(), "const:0.2".to_string()];
        let table = aggregate_markdown(&policies, &disturbances, &runs);
        let lines: Vec<&str> = table.lines().collect();
        assert_eq!(
            lines,
            [
                "| policy | disturbance | reached | mean t to Θ [s] | mean cost | worst cost \
                 | cost / k_aux p50 | cost / k_aux worst | mean solve p50 [µs] | V(Λ*) > V(0) \
                 | Lemma 4.4 decrease missed |",
                "|---|---|---|---|---|---|---|---|---|---|---|",
                "| k_aux | none | 1/1 | 2.000 | 5.0000 | 5.0000 | — | — | — | — | — |",
                "| MPC Nc=1 | none | 1/2 | 1.000 | 2.5000 | 3.0000 | 1.000 | 1.000 | 15 | 0 | 3 |",
            ]
        );
    }
}
