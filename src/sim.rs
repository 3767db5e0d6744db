//! `sim`: the single-process closed loop, no IPC.
//!
//! At each sampling instant `t_k = k δ` the policy sees only the sampled
//! state `x(t_k)` and returns a control that is held over `[t_k, t_k + δ)`
//! (CLSS, Section II); the plant is integrated over the interval with the
//! model's own step (closed form for the unicycle) under the disturbance of
//! that interval. The run stops at the first sample inside `Θ`, or at
//! `t-max`. The cost is `∫ L` up to that sample.

use crate::exit::{self, bad_input};
use crate::launcher::args::{apply_model_flags, check_scenario};
use crate::system::System;
use clap::Args;
use controller::policy::{PolicyConfig, PolicyKind};
use serde::Serialize;
use shared::disturbance::DisturbanceSpec;
use shared::flags::ScenarioFlags;
use shared::model::{Model, State};
use shared::scenario::Scenario;
use shared::unicycle::{Formulas, Unicycle, UnicycleParams, UnicycleState};
use std::process::ExitCode;

/// Flags of `sim`: the same [`ScenarioFlags`] as `run` (one definition,
/// flattened), with `sim`'s own defaults: `k_aux`, no disturbance, and for
/// the unicycle the start [`UNICYCLE_SIM_X0`].
#[derive(Debug, Clone, Default, Args)]
pub struct SimArgs {
    /// The scenario's flags, shared with `run` (`--model`, `--formulas`,
    /// `--delta`, `--x0`, `--disturbance`, `--t-max`, `--policy`, `--nc`,
    /// `--adversary`, `--threads`).
    #[command(flatten)]
    pub scenario: ScenarioFlags,
    /// Print one JSON object instead of a human summary.
    #[arg(long)]
    pub json: bool,
}

/// Percentiles of the solve times, microseconds.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct SolveTimes {
    /// Mean.
    pub mean: f64,
    /// Median.
    pub p50: f64,
    /// 99th percentile.
    pub p99: f64,
    /// Maximum.
    pub max: f64,
}

/// The outcome of a `sim` run (the `--json` object).
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct SimReport {
    /// Θ was reached at a sampling instant.
    pub reached: bool,
    /// Time of the first sample in Θ, seconds (`null` if not reached).
    pub t_reach_s: Option<f64>,
    /// `∫ L` until Θ or t-max.
    pub cost: f64,
    /// Largest `‖(x, y)‖` at any sample (of the state's first two
    /// components, [`crate::closed_loop::planar_radius`]).
    pub max_radius: f64,
    /// Intervals simulated.
    pub steps: u64,
    /// Final sampled state (the unicycle: `[x, y, theta]`).
    pub x_final: Vec<f64>,
    /// The state left X during some interval.
    pub left_x: bool,
    /// Policy used.
    pub policy: PolicyKind,
    /// `N_c` (MPC only).
    pub nc: Option<usize>,
    /// Formulas used (the unicycle only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub formulas: Option<Formulas>,
    /// δ, seconds.
    pub delta_s: f64,
    /// Disturbance applied.
    pub disturbance: String,
    /// Solve times (MPC only).
    pub solve_us: Option<SolveTimes>,
    /// Samples where `V` rose above the previous `V` minus `∫ L` over the
    /// interval, beyond a tolerance (Lemma 4.4 says it should not; MPC only).
    pub value_increases: Option<u64>,
    /// Solves that returned `V > V(Λ = 0)` (must be 0; MPC only).
    pub worse_than_kaux: Option<u64>,
    /// `V` at the first solve (MPC only).
    pub v0: Option<f64>,
    /// `V(Λ = 0)` at the first solve (MPC only).
    pub v0_kaux: Option<f64>,
}

/// Builds the model from `--formulas` and `--delta`.
pub fn build_model(formulas: &str, delta: Option<f64>) -> anyhow::Result<Unicycle> {
    let formulas: Formulas = formulas
        .parse()
        .map_err(|message: String| bad_input(format!("--formulas: {message}")))?;
    let mut params = UnicycleParams::paper(formulas);
    if let Some(delta) = delta {
        params.delta = delta;
    }
    Unicycle::new(params).map_err(|error| match error {
        shared::unicycle::ParamsError::DeltaAboveBound { .. }
        | shared::unicycle::ParamsError::NotPositive { field: "delta", .. }
        | shared::unicycle::ParamsError::NotFinite { field: "delta", .. } => {
            bad_input(format!("--delta: {error}"))
        }
        other => bad_input(other.to_string()),
    })
}

/// Parses `--disturbance` and checks it against `d_max`.
pub fn parse_disturbance(text: &str, d_max: f64) -> anyhow::Result<DisturbanceSpec> {
    let spec: DisturbanceSpec = text
        .parse()
        .map_err(|error| bad_input(format!("--disturbance: {error}")))?;
    spec.validate(d_max)
        .map_err(|error| bad_input(format!("--disturbance: {error}")))?;
    Ok(spec)
}

/// The closed loop of `sim` ([`crate::closed_loop::run_traced`]'s summary).
pub fn simulate(
    model: Unicycle,
    x0: UnicycleState,
    config: PolicyConfig,
    disturbance: DisturbanceSpec,
    t_max_s: f64,
) -> anyhow::Result<SimReport> {
    crate::closed_loop::run_traced(model, x0, config, disturbance, t_max_s)
        .map(|trace| trace.report)
}

/// The unicycle's `sim` start state when `--x0` is not given (on the rim
/// in quadrant II, heading at the origin).
// The rounded numbers `sim` has always started from (its golden outputs
// depend on these bits), not 1/√2 and π/4.
#[allow(clippy::approx_constant)]
pub const UNICYCLE_SIM_X0: [f64; 3] = [-0.7071, 0.7071, -0.7854];

/// Parses `--x0` as `N` comma-separated finite numbers named by
/// `components` and checks it with `check` (X0); the state is normalised
/// by the design.
pub fn parse_state<const N: usize>(
    text: &str,
    names: &[&str],
    check: impl Fn(&State<N>) -> Result<(), String>,
) -> anyhow::Result<State<N>> {
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    if parts.len() != N {
        return Err(bad_input(format!(
            "--x0 '{text}': expected {N} comma-separated numbers {}, got {}",
            names.join(","),
            parts.len()
        )));
    }
    let mut values = State::<N>::zeros();
    for (slot, part) in values.iter_mut().zip(&parts) {
        let value: f64 = part
            .parse()
            .map_err(|_| bad_input(format!("--x0 '{text}': '{part}' is not a number")))?;
        if !value.is_finite() {
            return Err(bad_input(format!("--x0 '{text}': '{part}' is not finite")));
        }
        *slot = value;
    }
    check(&values).map_err(|reason| bad_input(format!("--x0 '{text}': {reason}")))?;
    Ok(values)
}

/// Runs `sim` for the unicycle (its defaults filled in; the report names
/// the formulas).
pub fn run(args: SimArgs) -> anyhow::Result<ExitCode> {
    run_system(
        &crate::system::unicycle::UnicycleSystem,
        args,
        Some(UNICYCLE_SIM_X0.to_vec()),
        true,
    )
}

/// Runs `sim` for any system (its default start; the formulas are the
/// unicycle's and not reported).
pub fn run_for<S, const N: usize, const M: usize, const P: usize>(
    system: &S,
    args: SimArgs,
) -> anyhow::Result<ExitCode>
where
    S: System<N, M, P>,
{
    run_system(system, args, None, false)
}

/// `sim` of `system`: the flags resolved over `sim`'s defaults by the same
/// functions as `run`'s ([`crate::launcher::args::apply_model_flags`]),
/// then the closed loop from the start state, normalised once.
fn run_system<S, const N: usize, const M: usize, const P: usize>(
    system: &S,
    args: SimArgs,
    default_x0: Option<Vec<f64>>,
    report_formulas: bool,
) -> anyhow::Result<ExitCode>
where
    S: System<N, M, P>,
{
    let mut scenario = Scenario {
        policy: PolicyKind::Kaux,
        disturbance: "none".to_string(),
        x0: default_x0.unwrap_or_default(),
        ..Scenario::default()
    };
    let (design, _) = apply_model_flags(system, &mut scenario, &args.scenario)?;
    let run = check_scenario(system, &mut scenario, design)?;
    let x0 = run.design.normalize_state(&run.x0);
    let formulas = report_formulas.then_some(scenario.formulas);
    let report = crate::closed_loop::run_traced_for(
        run.design,
        x0,
        controller::cli::policy_config(&scenario),
        run.disturbance,
        scenario.t_max,
        formulas,
    )?
    .report;
    if args.json {
        println!("{}", serde_json::to_string(&report)?);
    } else {
        print_summary(&report);
    }
    Ok(ExitCode::from(if report.left_x {
        exit::Exit::LeftX
    } else if report.reached {
        exit::Exit::Success
    } else {
        exit::Exit::NotReached
    }))
}

/// What `value_increases` counts, in words: the intervals where `V` did
/// not fall by the interval's `∫ L` (Lemma 4.4's decrease), out of the
/// intervals between two solves. Most of them are not rises of `V` itself,
/// and with the finite scenario set they are expected (docs/solver.md §5.1).
fn decrease_line(report: &SimReport) -> String {
    format!(
        "Lemma 4.4 decrease V(t+δ) ≤ V(t) − ∫L missed at {} of {} intervals \
         (expected with a finite scenario set: docs/solver.md §5.1)",
        report.value_increases.unwrap_or(0),
        report.steps.saturating_sub(1)
    )
}

fn print_summary(report: &SimReport) {
    match report.t_reach_s {
        Some(t) => println!("reached Θ at t = {t:.3} s after {} intervals", report.steps),
        None if report.left_x => println!("LEFT X after {} intervals", report.steps),
        None => println!("did not reach Θ within {} intervals", report.steps),
    }
    println!(
        "policy {:?}{}, formulas {}, δ = {:.6} s, disturbance {}",
        report.policy,
        report
            .nc
            .map(|n| format!(" (Nc = {n})"))
            .unwrap_or_default(),
        report
            .formulas
            .map_or_else(|| "-".to_string(), |f| f.to_string()),
        report.delta_s,
        report.disturbance
    );
    let state: Vec<String> = report.x_final.iter().map(|v| format!("{v:.4}")).collect();
    println!(
        "cost ∫L = {:.5}, max radius = {:.4}, final state = ({})",
        report.cost,
        report.max_radius,
        state.join(", ")
    );
    if let Some(times) = &report.solve_us {
        println!(
            "solve time µs: mean {:.1}, p50 {:.1}, p99 {:.1}, max {:.1}; worse than k_aux {}",
            times.mean,
            times.p50,
            times.p99,
            times.max,
            report.worse_than_kaux.unwrap_or(0)
        );
        println!("{}", decrease_line(report));
    }
}
