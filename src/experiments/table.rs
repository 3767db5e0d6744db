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
    let opt = |value: Option<f64>, digits: usize| {
        value.map_or(NONE.to_string(), |v| format!("{v:.digits$}"))
    };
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
        opt(report.solve_us.as_ref().map(|t| t.p50), 0),
        opt(report.solve_us.as_ref().map(|t| t.p99), 0),
        opt(report.v0, 4),
        opt(report.v0_kaux, 4),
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

/// Aggregates per policy and disturbance: runs reached, mean time to Θ over
/// the reached runs, mean cost, mean solve p50.
pub fn aggregate_table(policies: &[PolicyLabel], disturbances: &[String], runs: &[Run]) -> String {
    let header = [
        "policy",
        "disturbance",
        "reached",
        "mean t to Θ [s]",
        "mean cost",
        "worst cost",
        "mean solve p50 [µs]",
    ];
    let mut rows = Vec::new();
    for policy in policies {
        for disturbance in disturbances {
            let reports: Vec<&SimReport> = runs
                .iter()
                .filter(|r| r.policy == *policy && r.trace.report.disturbance == *disturbance)
                .map(|r| &r.trace.report)
                .collect();
            if reports.is_empty() {
                continue;
            }
            let times: Vec<f64> = reports.iter().filter_map(|r| r.t_reach_s).collect();
            let mean = |values: &[f64]| {
                if values.is_empty() {
                    NONE.to_string()
                } else {
                    format!("{:.3}", values.iter().sum::<f64>() / values.len() as f64)
                }
            };
            let costs: Vec<f64> = reports.iter().map(|r| r.cost).collect();
            let p50s: Vec<f64> = reports
                .iter()
                .filter_map(|r| r.solve_us.as_ref().map(|t| t.p50))
                .collect();
            rows.push(vec![
                policy.to_string(),
                disturbance.clone(),
                format!("{}/{}", times.len(), reports.len()),
                mean(&times),
                mean(&costs),
                format!("{:.3}", costs.iter().copied().fold(f64::NAN, f64::max)),
                if p50s.is_empty() {
                    NONE.to_string()
                } else {
                    format!("{:.0}", p50s.iter().sum::<f64>() / p50s.len() as f64)
                },
            ]);
        }
    }
    markdown(&header, &rows)
}
