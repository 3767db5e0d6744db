//! Adversary-strength study: does the default (fast) maximiser underestimate
//! the worst case, and does that change the control the MPC applies?
//!
//! The maximum over measurable disturbances in `P(x_t, T_c, T_p)` is replaced
//! by a finite scenario set; the default set is small (fast), the strong one
//! larger, with a local search on the tail. Along the closed loop of the MPC
//! with the default adversary, at every sample:
//!
//! * `V_default`: the value the default solve reports for its strategy `Λ_d`;
//! * `V_strong(Λ_d)`: the same strategy `Λ_d` evaluated against the strong
//!   scenario set ([`Solver::evaluate`]) — its "true" worst case as far as the
//!   strong adversary can tell. `V_strong(Λ_d) − V_default ≥ 0` is how much
//!   the default adversary underestimates; `+∞` means a strong scenario
//!   drives the default's strategy out of `X` or misses `S`;
//! * `V_strong`: the strong solve's own value, and whether its control
//!   `k^{Λ1}(x_t)` differs from the default's.

use super::runs::Plan;
use super::table::markdown;
use anyhow::Context as _;
use controller::solver::{Solver, SolverSettings};
use plant::simulator::Simulator;
use shared::disturbance::DisturbanceSpec;
use shared::model::BangBangDesign;
use shared::unicycle::Unicycle;

/// `N_c` of the study.
pub const STUDY_NC: usize = 2;
/// Relative gap below which two values count as equal.
const GAP_TOLERANCE: f64 = 1e-9;

/// The comparison along one closed-loop run.
#[derive(Debug, Clone, PartialEq)]
pub struct StudyRow {
    /// Initial state name.
    pub state: &'static str,
    /// Plant disturbance.
    pub disturbance: String,
    /// Samples compared.
    pub samples: usize,
    /// Samples with `V_strong(Λ_d) > V_default` (finite both).
    pub underestimated: usize,
    /// Largest relative underestimate `(V_strong(Λ_d) − V_default) / V_strong(Λ_d)`.
    pub max_relative_gap: f64,
    /// Mean relative underestimate over the samples with one.
    pub mean_relative_gap: f64,
    /// Samples where `V_default` is finite but a strong scenario makes the
    /// default's strategy infeasible (`V_strong(Λ_d) = +∞`).
    pub unsafe_strategy: usize,
    /// Samples where the strong solve applies a different control.
    pub control_differs: usize,
    /// Mean `V_strong(Λ_d) − V_strong` over finite samples: what the default's
    /// choice costs under the strong measure, against the strong choice.
    pub mean_excess: f64,
    /// Mean solve time, default adversary, µs.
    pub default_us: f64,
    /// Mean solve time, strong adversary, µs.
    pub strong_us: f64,
}

/// The whole study.
#[derive(Debug, Clone, PartialEq)]
pub struct Study {
    /// `N_c` used.
    pub nc: usize,
    /// One row per (state, disturbance).
    pub rows: Vec<StudyRow>,
}

/// Runs the study over the plan's states under no disturbance and `−d_max`.
/// Returns `None` (with a note) if the solver cannot be built.
pub fn study(plan: &Plan) -> anyhow::Result<Option<Study>> {
    let disturbances: Vec<DisturbanceSpec> = plan
        .disturbances
        .iter()
        .copied()
        .filter(|d| match d {
            DisturbanceSpec::None => true,
            DisturbanceSpec::Const { value } => *value < 0.0,
            DisturbanceSpec::Random { .. } => false,
        })
        .collect();
    let mut rows = Vec::new();
    let total = plan.states.len() * disturbances.len();
    for state in &plan.states {
        for disturbance in &disturbances {
            let x0 = Unicycle::state(state.x, state.y, state.theta);
            let row = compare_along_run(plan, state.name, x0, *disturbance)
                .with_context(|| format!("adversary study from {}", state.name))?;
            eprintln!(
                "[adversary {:>2}/{total}] {:<24} {:<11} underestimated at {}/{} samples, unsafe {}, control differs at {}",
                rows.len() + 1,
                state.name,
                disturbance.to_string(),
                row.underestimated,
                row.samples,
                row.unsafe_strategy,
                row.control_differs
            );
            rows.push(row);
        }
    }
    Ok(Some(Study { nc: STUDY_NC, rows }))
}

fn compare_along_run(
    plan: &Plan,
    name: &'static str,
    x0: shared::unicycle::UnicycleState,
    disturbance: DisturbanceSpec,
) -> anyhow::Result<StudyRow> {
    let model = plan.model;
    let mut driver = Solver::new(model, SolverSettings::default_adversary(STUDY_NC))?;
    let mut strong = Solver::new(model, SolverSettings::strong_adversary(STUDY_NC))?;
    let mut judge = Solver::new(model, SolverSettings::strong_adversary(STUDY_NC))?;
    let mut plant = Simulator::new(model, disturbance, x0);
    let max_steps = (plan.t_max_s / model.params().delta).ceil() as u64;
    let mut row = StudyRow {
        state: name,
        disturbance: disturbance.to_string(),
        samples: 0,
        underestimated: 0,
        max_relative_gap: 0.0,
        mean_relative_gap: 0.0,
        unsafe_strategy: 0,
        control_differs: 0,
        mean_excess: 0.0,
        default_us: 0.0,
        strong_us: 0.0,
    };
    let (mut gap_sum, mut excess_sum, mut excess_count) = (0.0, 0.0, 0usize);
    while plant.interval() < max_steps {
        let x = *plant.state();
        if model.in_target(&x) {
            break;
        }
        let chosen = driver.solve(&x, None)?.clone();
        let best = strong.solve(&x, None)?;
        let (strong_value, strong_control, strong_us) =
            (best.value, best.control, best.solve_time_us);
        let judged = judge.evaluate(&x, &chosen.lambdas);
        row.samples += 1;
        row.default_us += chosen.solve_time_us;
        row.strong_us += strong_us;
        if chosen.control != strong_control {
            row.control_differs += 1;
        }
        if chosen.value.is_finite() && !judged.is_finite() {
            row.unsafe_strategy += 1;
        } else if chosen.value.is_finite()
            && judged > chosen.value * (1.0 + GAP_TOLERANCE) + GAP_TOLERANCE
        {
            let gap = (judged - chosen.value) / judged;
            row.underestimated += 1;
            row.max_relative_gap = row.max_relative_gap.max(gap);
            gap_sum += gap;
        }
        if judged.is_finite() && strong_value.is_finite() {
            excess_sum += judged - strong_value;
            excess_count += 1;
        }
        let record = plant.advance(&chosen.control);
        if !record.stayed_in_state_constraint {
            break;
        }
    }
    if row.underestimated > 0 {
        row.mean_relative_gap = gap_sum / row.underestimated as f64;
    }
    if excess_count > 0 {
        row.mean_excess = excess_sum / excess_count as f64;
    }
    if row.samples > 0 {
        row.default_us /= row.samples as f64;
        row.strong_us /= row.samples as f64;
    }
    Ok(row)
}

/// The study as a markdown table.
pub fn markdown_table(study: &Study) -> String {
    let header = [
        "state",
        "disturbance",
        "samples",
        "V underestimated",
        "max rel. gap",
        "mean rel. gap",
        "unsafe Λ_d",
        "control differs",
        "mean V_strong(Λ_d) − V_strong",
        "mean solve default [µs]",
        "mean solve strong [µs]",
    ];
    let percent = |count: usize, of: usize| {
        format!("{count} ({:.1} %)", 100.0 * count as f64 / of.max(1) as f64)
    };
    let rows: Vec<Vec<String>> = study
        .rows
        .iter()
        .map(|r| {
            vec![
                r.state.to_string(),
                r.disturbance.clone(),
                r.samples.to_string(),
                percent(r.underestimated, r.samples),
                format!("{:.2e}", r.max_relative_gap),
                format!("{:.2e}", r.mean_relative_gap),
                r.unsafe_strategy.to_string(),
                percent(r.control_differs, r.samples),
                format!("{:.2e}", r.mean_excess),
                format!("{:.0}", r.default_us),
                format!("{:.0}", r.strong_us),
            ]
        })
        .collect();
    markdown(&header, &rows)
}
