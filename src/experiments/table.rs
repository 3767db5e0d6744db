//! Markdown tables built from the runs' [`SimReport`]s.
//!
//! Every cell is formatted from the report of one closed-loop run, the same
//! object `sim --json` prints, so a reader can reproduce any row with
//! `minmax-mpc sim --json --x0 … --policy … --nc … --disturbance …`.

use super::runs::{PolicyLabel, Run};
use crate::sim::SimReport;
use std::fmt::Write as _;

/// Header of the per-policy table.
pub const POLICY_HEADER: [&str; 12] = [
    "state",
    "disturbance",
    "reached",
    "t to Θ [s]",
    "cost ∫L",
    "max ‖(x,y)‖",
    "solves",
    "solve p50 [µs]",
    "solve p99 [µs]",
    "V(first)",
    "V_kaux(first)",
    "V rises / worse than k_aux",
];

/// `—` for a missing value.
const NONE: &str = "—";

/// `value` with `digits` decimals, or `—`.
pub fn cell(value: Option<f64>, digits: usize) -> String {
    value.map_or_else(|| NONE.to_string(), |v| format!("{v:.digits$}"))
}

/// The mean of `values` (`None` for none).
pub fn mean(values: &[f64]) -> Option<f64> {
    (!values.is_empty()).then(|| values.iter().sum::<f64>() / values.len() as f64)
}

/// Time to Θ, or `not reached` / `left X`.
pub fn time_cell(report: &SimReport) -> String {
    match report.t_reach_s {
        Some(t) => format!("{t:.3}"),
        None if report.left_x => "left X".to_string(),
        None => "not reached".to_string(),
    }
}

/// Cost cell.
pub fn cost_cell(report: &SimReport) -> String {
    format!("{:.4}", report.cost)
}

/// One row of the per-policy table for a run's report.
pub fn policy_row(state: &str, report: &SimReport) -> Vec<String> {
    let is_mpc = report.nc.is_some();
    vec![
        state.to_string(),
        report.disturbance.clone(),
        if report.reached { "yes" } else { "no" }.to_string(),
        time_cell(report),
        cost_cell(report),
        format!("{:.3}", report.max_radius),
        if is_mpc {
            report.steps.to_string()
        } else {
            NONE.to_string()
        },
        cell(report.solve_us.as_ref().map(|t| t.p50), 0),
        cell(report.solve_us.as_ref().map(|t| t.p99), 0),
        cell(report.v0, 4),
        cell(report.v0_kaux, 4),
        match (report.value_increases, report.worse_than_kaux) {
            (Some(rises), Some(worse)) => format!("{rises} / {worse}"),
            _ => NONE.to_string(),
        },
    ]
}

/// Renders a markdown table.
pub fn markdown(header: &[&str], rows: &[Vec<String>]) -> String {
    let mut out = String::new();
    let _ = writeln!(out, "| {} |", header.join(" | "));
    let _ = writeln!(
        out,
        "|{}|",
        header.iter().map(|_| "---").collect::<Vec<_>>().join("|")
    );
    for row in rows {
        let _ = writeln!(out, "| {} |", row.join(" | "));
    }
    out
}

/// The per-policy table over all runs of `policy`.
pub fn policy_table(policy: PolicyLabel, runs: &[Run]) -> String {
    let rows: Vec<Vec<String>> = runs
        .iter()
        .filter(|run| run.policy == policy)
        .map(|run| policy_row(run.state.name, &run.trace.report))
        .collect();
    markdown(&POLICY_HEADER, &rows)
}

/// Side by side: time to Θ and cost of every policy, per state, under one
/// disturbance (the headline comparison).
pub fn comparison_table(policies: &[PolicyLabel], disturbance: &str, runs: &[Run]) -> String {
    let mut header = vec!["state".to_string()];
    for policy in policies {
        header.push(format!("{policy} t [s]"));
        header.push(format!("{policy} cost"));
    }
    let mut names: Vec<&str> = Vec::new();
    for run in runs {
        if !names.contains(&run.state.name) {
            names.push(run.state.name);
        }
    }
    let rows: Vec<Vec<String>> = names
        .iter()
        .map(|name| {
            let mut row = vec![name.to_string()];
            for policy in policies {
                let found = runs.iter().find(|run| {
                    run.state.name == *name
                        && run.policy == *policy
                        && run.trace.report.disturbance == disturbance
                });
                match found {
                    Some(run) => {
                        row.push(time_cell(&run.trace.report));
                        row.push(cost_cell(&run.trace.report));
                    }
                    None => row.extend([NONE.to_string(), NONE.to_string()]),
                }
            }
            row
        })
        .collect();
    let header: Vec<&str> = header.iter().map(String::as_str).collect();
    markdown(&header, &rows)
}

/// The columns every aggregate table starts with (a row per policy and
/// disturbance, the cells of [`GroupStats::leading_cells`]).
pub const AGGREGATE_LEADING: [&str; 6] = [
    "policy",
    "disturbance",
    "reached",
    "mean t to Θ [s]",
    "mean cost",
    "worst cost",
];

/// The runs of each (policy, disturbance) pair, policies first, in the
/// order given; `key` gives a run's policy and disturbance. Pairs without
/// a run are left out.
pub fn groups<'a, P: PartialEq, R>(
    policies: &'a [P],
    disturbances: &'a [String],
    runs: &'a [R],
    key: impl Fn(&'a R) -> (&'a P, &'a str),
) -> Vec<(&'a P, &'a String, Vec<&'a R>)> {
    let mut groups = Vec::new();
    for policy in policies {
        for disturbance in disturbances {
            let group: Vec<&R> = runs
                .iter()
                .filter(|run| key(*run) == (policy, disturbance.as_str()))
                .collect();
            if !group.is_empty() {
                groups.push((policy, disturbance, group));
            }
        }
    }
    groups
}

/// What every aggregate table says about one group of runs.
#[derive(Debug, Clone, PartialEq)]
pub struct GroupStats {
    /// Runs that reached Θ.
    pub reached: usize,
    /// Runs in the group.
    pub runs: usize,
    /// Mean time to Θ over the runs that reached it, seconds.
    pub mean_t_reach_s: Option<f64>,
    /// Mean cost.
    pub mean_cost: Option<f64>,
    /// Largest cost.
    pub worst_cost: Option<f64>,
    /// Mean of the runs' solve-time medians, microseconds (MPC only).
    pub mean_solve_p50_us: Option<f64>,
}

impl GroupStats {
    /// The statistics of `reports`.
    pub fn of<'a>(reports: impl IntoIterator<Item = &'a SimReport>) -> Self {
        let reports: Vec<&SimReport> = reports.into_iter().collect();
        let times: Vec<f64> = reports.iter().filter_map(|r| r.t_reach_s).collect();
        let costs: Vec<f64> = reports.iter().map(|r| r.cost).collect();
        let p50s: Vec<f64> = reports
            .iter()
            .filter_map(|r| r.solve_us.as_ref().map(|t| t.p50))
            .collect();
        Self {
            reached: times.len(),
            runs: reports.len(),
            mean_t_reach_s: mean(&times),
            mean_cost: mean(&costs),
            worst_cost: costs.iter().copied().reduce(f64::max),
            mean_solve_p50_us: mean(&p50s),
        }
    }

    /// The cells under [`AGGREGATE_LEADING`], the costs with
    /// `cost_digits` decimals.
    pub fn leading_cells(
        &self,
        policy: String,
        disturbance: String,
        cost_digits: usize,
    ) -> Vec<String> {
        vec![
            policy,
            disturbance,
            format!("{}/{}", self.reached, self.runs),
            cell(self.mean_t_reach_s, 3),
            cell(self.mean_cost, cost_digits),
            cell(self.worst_cost, cost_digits),
        ]
    }
}

/// Aggregates per policy and disturbance: runs reached, mean time to Θ over
/// the reached runs, mean and worst cost, mean solve p50.
pub fn aggregate_table(policies: &[PolicyLabel], disturbances: &[String], runs: &[Run]) -> String {
    let mut header = AGGREGATE_LEADING.to_vec();
    header.push("mean solve p50 [µs]");
    let rows: Vec<Vec<String>> = groups(policies, disturbances, runs, |run| {
        (&run.policy, run.trace.report.disturbance.as_str())
    })
    .into_iter()
    .map(|(policy, disturbance, group)| {
        let stats = GroupStats::of(group.iter().map(|run| &run.trace.report));
        let mut row = stats.leading_cells(policy.to_string(), disturbance.clone(), 3);
        row.push(cell(stats.mean_solve_p50_us, 0));
        row
    })
    .collect();
    markdown(&header, &rows)
}
