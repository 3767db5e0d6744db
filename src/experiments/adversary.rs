//! Adversary-strength study: does the default (fast) maximiser underestimate
//! the worst case, and does that change the control the MPC applies?
//!
//! Along the closed loop of the MPC with the default adversary, every
//! sampled state is also given to an MPC with the strong adversary. Because
//! the strong adversary searches a superset of disturbances, for any fixed
//! strategy its maximum is at least the default's, hence
//! `V_strong(x) ≥ V_default(x)`; the gap `V_strong − V_default` is a lower
//! bound on how much the default adversary underestimates the worst-case
//! cost of the strategy it lets the MPC choose. The study counts samples
//! with a gap, reports its size, and counts samples where the two MPCs apply
//! different controls.

use super::runs::{Plan, PolicyLabel};
use super::table::markdown;
use anyhow::Context;
use controller::policy::{AdversaryKind, Policy, PolicyError};
use plant::simulator::Simulator;
use shared::disturbance::DisturbanceSpec;
use shared::model::BangBangDesign;
use shared::unicycle::Unicycle;

/// `N_c` of the study.
pub const STUDY_NC: usize = 2;
/// Relative gap below which the two values count as equal.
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
    /// Samples with `V_strong > V_default` beyond the tolerance.
    pub underestimated: usize,
    /// Largest relative gap `(V_strong − V_default) / V_strong`.
    pub max_relative_gap: f64,
    /// Mean relative gap over the samples with a gap.
    pub mean_relative_gap: f64,
    /// Samples where only one of the two values is finite (feasibility differs).
    pub feasibility_differs: usize,
    /// Samples where the applied control differs.
    pub control_differs: usize,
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

/// Runs the study over the plan's states under no disturbance and `−d_max`
/// (`None` when this build has no MPC).
pub fn study(plan: &Plan) -> anyhow::Result<Option<Study>> {
    let default = PolicyLabel::Mpc {
        nc: STUDY_NC,
        adversary: AdversaryKind::Default,
    };
    let strong = PolicyLabel::Mpc {
        nc: STUDY_NC,
        adversary: AdversaryKind::Strong,
    };
    for label in [default, strong] {
        match Policy::new(plan.model, label.config()) {
            Ok(_) => {}
            Err(PolicyError::Unavailable(_)) => {
                eprintln!("note: {label} is not available; adversary study skipped");
                return Ok(None);
            }
            Err(error) => return Err(anyhow::anyhow!("building {label}: {error}")),
        }
    }
    let disturbances: Vec<DisturbanceSpec> = plan
        .disturbances
        .iter()
        .copied()
        .filter(|d| {
            matches!(d, DisturbanceSpec::None)
                || matches!(d, DisturbanceSpec::Const { value } if *value < 0.0)
        })
        .collect();
    let mut rows = Vec::new();
    let total = plan.states.len() * disturbances.len();
    for state in &plan.states {
        for disturbance in &disturbances {
            let row = compare_along_run(
                plan,
                state.name,
                state_of(state),
                *disturbance,
                default,
                strong,
            )
            .with_context(|| format!("adversary study from {}", state.name))?;
            eprintln!(
                "[adversary {:>2}/{total}] {:<24} {:<11} gap at {}/{} samples, control differs at {}",
                rows.len() + 1,
                state.name,
                disturbance.to_string(),
                row.underestimated,
                row.samples,
                row.control_differs
            );
            rows.push(row);
        }
    }
    Ok(Some(Study { nc: STUDY_NC, rows }))
}

fn state_of(state: &super::states::InitialState) -> shared::unicycle::UnicycleState {
    Unicycle::state(state.x, state.y, state.theta)
}

fn compare_along_run(
    plan: &Plan,
    name: &'static str,
    x0: shared::unicycle::UnicycleState,
    disturbance: DisturbanceSpec,
    default: PolicyLabel,
    strong: PolicyLabel,
) -> anyhow::Result<StudyRow> {
    let model = plan.model;
    let mut driver = Policy::new(model, default.config())?;
    let mut shadow = Policy::new(model, strong.config())?;
    let mut plant = Simulator::new(model, disturbance, x0);
    let max_steps = (plan.t_max_s / model.params().delta).ceil() as u64;
    let mut row = StudyRow {
        state: name,
        disturbance: disturbance.to_string(),
        samples: 0,
        underestimated: 0,
        max_relative_gap: 0.0,
        mean_relative_gap: 0.0,
        feasibility_differs: 0,
        control_differs: 0,
        default_us: 0.0,
        strong_us: 0.0,
    };
    let mut gap_sum = 0.0;
    while plant.interval() < max_steps {
        let x = *plant.state();
        if model.in_target(&x) {
            break;
        }
        let applied = driver.decide(&x)?;
        let other = shadow.decide(&x)?;
        row.samples += 1;
        if applied.control != other.control {
            row.control_differs += 1;
        }
        if let (Some(d), Some(s)) = (&applied.solve, &other.solve) {
            row.default_us += d.solve_time_us;
            row.strong_us += s.solve_time_us;
            if d.value.is_finite() != s.value.is_finite() {
                row.feasibility_differs += 1;
            } else if d.value.is_finite()
                && s.value > d.value * (1.0 + GAP_TOLERANCE) + GAP_TOLERANCE
            {
                let gap = (s.value - d.value) / s.value.abs().max(f64::MIN_POSITIVE);
                row.underestimated += 1;
                row.max_relative_gap = row.max_relative_gap.max(gap);
                gap_sum += gap;
            }
        }
        let record = plant.advance(&applied.control);
        if !record.stayed_in_state_constraint {
            break;
        }
    }
    if row.underestimated > 0 {
        row.mean_relative_gap = gap_sum / row.underestimated as f64;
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
        "feasibility differs",
        "control differs",
        "mean solve default [µs]",
        "mean solve strong [µs]",
    ];
    let rows: Vec<Vec<String>> = study
        .rows
        .iter()
        .map(|r| {
            vec![
                r.state.to_string(),
                r.disturbance.clone(),
                r.samples.to_string(),
                format!(
                    "{} ({:.1} %)",
                    r.underestimated,
                    100.0 * r.underestimated as f64 / r.samples.max(1) as f64
                ),
                format!("{:.2e}", r.max_relative_gap),
                format!("{:.2e}", r.mean_relative_gap),
                r.feasibility_differs.to_string(),
                format!(
                    "{} ({:.1} %)",
                    r.control_differs,
                    100.0 * r.control_differs as f64 / r.samples.max(1) as f64
                ),
                format!("{:.0}", r.default_us),
                format!("{:.0}", r.strong_us),
            ]
        })
        .collect();
    markdown(&header, &rows)
}
