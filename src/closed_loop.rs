//! The single-process closed loop, keeping a per-step trace.
//!
//! One implementation serves `sim` ([`crate::sim::simulate`] returns the
//! trace's [`SimReport`]) and the experiments (which plot every sample:
//! state, control, disturbance, value), so every table row is a
//! `sim --json` result. The loop is the CLSS loop of `docs/simulation.md`:
//! the [`Policy`] sees only the sampled state, the [`Simulator`] holds its
//! control over the interval.

use crate::sim::{SimReport, SolveTimes};
use anyhow::Context;
use controller::policy::{Policy, PolicyConfig, PolicyKind, SolveSummary};
use controller::solver::SolverModel;
use plant::simulator::Simulator;
use shared::disturbance::DisturbanceSpec;
use shared::model::State;
use shared::unicycle::{Formulas, CONTROL_DIM, DISTURBANCE_DIM, STATE_DIM};

/// `‖(x_0, x_1)‖` of a state's first two components (`|x_0|` if `N = 1`):
/// the unicycle's distance from the origin, reported as `max_radius`.
pub fn planar_radius<const N: usize>(x: &State<N>) -> f64 {
    match N {
        0 => 0.0,
        1 => x[0].abs(),
        _ => shared::unicycle::geometry::planar_radius(x[0], x[1]),
    }
}

/// Tolerance of the Lemma 4.4 check, relative to `V` (as in `sim`).
const VALUE_INCREASE_TOLERANCE: f64 = 1e-9;

/// One sampling interval `[t_k, t_k + δ)` of a closed-loop run.
#[derive(Debug, Clone, PartialEq)]
pub struct TraceStep<
    const N: usize = STATE_DIM,
    const M: usize = CONTROL_DIM,
    const P: usize = DISTURBANCE_DIM,
> {
    /// `t_k`, seconds.
    pub t_s: f64,
    /// The sampled state `x(t_k)` the policy saw.
    pub x: [f64; N],
    /// The control held over the interval.
    pub u: [f64; M],
    /// The disturbance the plant applied over the interval (its first
    /// component; all of them in `d_all`).
    pub d: f64,
    /// Every component of the disturbance.
    pub d_all: [f64; P],
    /// `∫ L` over the interval.
    pub running_cost: f64,
    /// The solve behind the control (MPC only).
    pub solve: Option<SolveSummary>,
}

/// A closed-loop run: every interval, the final sample and the summary.
#[derive(Debug, Clone)]
pub struct Trace<
    const N: usize = STATE_DIM,
    const M: usize = CONTROL_DIM,
    const P: usize = DISTURBANCE_DIM,
> {
    /// The intervals, in order.
    pub steps: Vec<TraceStep<N, M, P>>,
    /// The last sample `x(t_K)` (in `Θ` if reached).
    pub x_final: [f64; N],
    /// Time of the last sample, seconds.
    pub t_final_s: f64,
    /// The summary, equal to `sim::simulate`'s for the same inputs.
    pub report: SimReport,
}

impl<const N: usize, const M: usize, const P: usize> Trace<N, M, P> {
    /// The sampled states, including the final one.
    pub fn states(&self) -> impl Iterator<Item = (f64, [f64; N])> + '_ {
        self.steps
            .iter()
            .map(|step| (step.t_s, step.x))
            .chain(std::iter::once((self.t_final_s, self.x_final)))
    }

    /// The solves, in order.
    pub fn solves(&self) -> impl Iterator<Item = (f64, &SolveSummary)> + '_ {
        self.steps
            .iter()
            .filter_map(|step| step.solve.as_ref().map(|solve| (step.t_s, solve)))
    }
}

/// Runs the closed loop of `sim` for the unicycle and keeps the trace.
pub fn run_traced(
    model: shared::unicycle::Unicycle,
    x0: shared::unicycle::UnicycleState,
    config: PolicyConfig,
    disturbance: DisturbanceSpec,
    t_max_s: f64,
) -> anyhow::Result<Trace> {
    let formulas = model.params().formulas;
    run_traced_for(model, x0, config, disturbance, t_max_s, Some(formulas))
}

/// Runs the closed loop of `sim` for any design and keeps the trace
/// (`formulas`: the unicycle's, reported as is).
pub fn run_traced_for<D, const N: usize, const M: usize, const P: usize>(
    model: D,
    x0: State<N>,
    config: PolicyConfig,
    disturbance: DisturbanceSpec,
    t_max_s: f64,
    formulas: Option<Formulas>,
) -> anyhow::Result<Trace<N, M, P>>
where
    D: SolverModel<N, M, P> + Clone + Send + Sync + 'static,
{
    let mut policy =
        Policy::<D, N, M, P>::new(model.clone(), config).context("building the policy")?;
    let delta = model.sampling_interval();
    let mut plant = Simulator::<D, N, M, P>::new(model.clone(), disturbance, x0);
    let max_steps = (t_max_s / delta).ceil() as u64;
    let mut steps = Vec::with_capacity(max_steps.min(4096) as usize);
    let mut max_radius = planar_radius(&x0);
    let mut left_x = false;
    let mut reached = false;
    while plant.interval() < max_steps {
        let x = *plant.state();
        if model.in_target(&x) {
            reached = true;
            break;
        }
        let t_s = plant.time_s();
        let decision = policy
            .decide(&x)
            .with_context(|| format!("deciding at t = {t_s:.4} s"))?;
        let record = plant.advance(&decision.control);
        steps.push(TraceStep {
            t_s,
            x: std::array::from_fn(|i| x[i]),
            u: std::array::from_fn(|j| decision.control[j]),
            d: record.disturbance[0],
            d_all: std::array::from_fn(|j| record.disturbance[j]),
            running_cost: record.running_cost,
            solve: decision.solve,
        });
        let x = plant.state();
        max_radius = max_radius.max(planar_radius(x));
        if !record.stayed_in_state_constraint {
            left_x = true;
            break;
        }
    }
    if !reached && model.in_target(plant.state()) && !left_x {
        reached = true;
    }
    let x = *plant.state();
    // Summed in interval order, exactly as `simulate` accumulates it.
    let cost = steps.iter().fold(0.0, |sum, step| sum + step.running_cost);
    let solves: Vec<&SolveSummary> = steps.iter().filter_map(|s| s.solve.as_ref()).collect();
    let is_mpc = config.kind == PolicyKind::Mpc;
    let report = SimReport {
        reached,
        t_reach_s: reached.then(|| plant.time_s()),
        cost,
        max_radius,
        steps: plant.interval(),
        x_final: x.iter().copied().collect(),
        left_x,
        policy: config.kind,
        nc: is_mpc.then_some(config.control_steps),
        formulas,
        delta_s: delta,
        disturbance: disturbance.to_string(),
        solve_us: if is_mpc { solve_times(&solves) } else { None },
        value_increases: is_mpc.then(|| count_value_increases(&solves, &steps)),
        worse_than_kaux: is_mpc.then(|| {
            solves
                .iter()
                .filter(|s| s.value > s.value_kaux * (1.0 + 1e-12) + 1e-12)
                .count() as u64
        }),
        v0: solves.first().map(|s| s.value),
        v0_kaux: solves.first().map(|s| s.value_kaux),
    };
    Ok(Trace {
        steps,
        x_final: std::array::from_fn(|i| x[i]),
        t_final_s: plant.time_s(),
        report,
    })
}

/// Mean and percentiles of the solve times (the rule of `sim`).
fn solve_times(solves: &[&SolveSummary]) -> Option<SolveTimes> {
    if solves.is_empty() {
        return None;
    }
    let mut times: Vec<f64> = solves.iter().map(|s| s.solve_time_us).collect();
    times.sort_by(f64::total_cmp);
    let at = |q: f64| times[((times.len() - 1) as f64 * q).round() as usize];
    Some(SolveTimes {
        mean: times.iter().sum::<f64>() / times.len() as f64,
        p50: at(0.5),
        p99: at(0.99),
        max: at(1.0),
    })
}

/// Lemma 4.4 violations: `V(t_{i+1}) > V(t_i) − ∫_{t_i}^{t_{i+1}} L` (the rule
/// of `sim`; every MPC interval has a solve, so solves and intervals pair up).
fn count_value_increases<const N: usize, const M: usize, const P: usize>(
    solves: &[&SolveSummary],
    steps: &[TraceStep<N, M, P>],
) -> u64 {
    solves
        .windows(2)
        .zip(steps)
        .filter(|(pair, step)| {
            let (before, after) = (pair[0].value, pair[1].value);
            before.is_finite()
                && after
                    > before - step.running_cost + VALUE_INCREASE_TOLERANCE * before.abs().max(1.0)
        })
        .count() as u64
}
