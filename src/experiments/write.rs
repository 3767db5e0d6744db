//! Writes the tables, plots, JSON and index under the output directory.

use super::adversary::{self, Study};
use super::plots;
use super::runs::{Plan, PolicyLabel, Run};
use super::table;
use super::worst_case;
use anyhow::Context;
use serde::Serialize;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// States whose time series and value plots are drawn.
const DETAIL_STATES: [&str; 3] = ["q2-rim-facing-in", "x-rim-facing-out", "q2-heading-pi"];

/// (state, disturbance) of the worst-case prediction plots.
const WORST_CASE_RUNS: [(&str, &str); 3] = [
    ("q2-rim-facing-in", "const:-0.2"),
    ("x-rim-facing-out", "none"),
    ("q2-heading-pi", "const:-0.2"),
];

/// One run in `results.json`.
#[derive(Serialize)]
struct JsonRun<'a> {
    state: &'a str,
    x0: [f64; 3],
    policy: String,
    sim_command: String,
    wall_s: f64,
    report: &'a crate::sim::SimReport,
}

/// The `sim` command line that reproduces a run.
pub fn sim_command(run: &Run) -> String {
    format!(
        "minmax-mpc sim --json --x0={},{},{} {} --disturbance {} --t-max {}",
        run.state.x,
        run.state.y,
        run.state.theta,
        run.policy.sim_flags(),
        run.trace.report.disturbance,
        run.t_max_s,
    )
}

fn save(out: &Path, name: &str, text: &str, files: &mut Vec<PathBuf>) -> anyhow::Result<()> {
    let path = out.join(name);
    std::fs::write(&path, text).with_context(|| format!("writing {}", path.display()))?;
    files.push(PathBuf::from(name));
    Ok(())
}

/// Writes everything; returns the files written (relative to `out`).
pub fn all(
    out: &Path,
    plan: &Plan,
    policies: &[PolicyLabel],
    runs: &[Run],
    study: Option<&Study>,
) -> anyhow::Result<Vec<PathBuf>> {
    let plots_dir = out.join("plots");
    std::fs::create_dir_all(&plots_dir)
        .with_context(|| format!("creating {}", plots_dir.display()))?;
    let mut files = Vec::new();
    let disturbances: Vec<String> = plan.disturbances.iter().map(|d| d.to_string()).collect();

    for policy in policies {
        let text = format!(
            "# {policy}\n\nReproduce a row with `minmax-mpc sim --json --x0=X,Y,THETA {} --disturbance D --t-max {}`\n(initial states: [README.md](README.md)).\n\n{}",
            policy.sim_flags(),
            plan.t_max_s,
            table::policy_table(*policy, runs)
        );
        save(
            out,
            &format!("table-{}.md", policy.slug()),
            &text,
            &mut files,
        )?;
    }

    let mut summary = String::from("# Summary\n\n## k_aux vs MPC, per disturbance\n\n");
    summary.push_str(&table::aggregate_table(policies, &disturbances, runs));
    for disturbance in &disturbances {
        let _ = write!(
            summary,
            "\n## Time to Θ and cost per state, disturbance {disturbance}\n\n{}",
            table::comparison_table(policies, disturbance, runs)
        );
    }
    save(out, "summary.md", &summary, &mut files)?;

    if let Some(study) = study {
        let text = format!(
            "# Adversary strength: default vs strong (MPC Nc = {})\n\n{}\n{}",
            study.nc,
            STUDY_NOTE,
            adversary::markdown_table(study)
        );
        save(out, "adversary.md", &text, &mut files)?;
    }

    let json: Vec<JsonRun> = runs
        .iter()
        .map(|run| JsonRun {
            state: run.state.name,
            x0: [run.state.x, run.state.y, run.state.theta],
            policy: run.policy.to_string(),
            sim_command: sim_command(run),
            wall_s: run.wall_s,
            report: &run.trace.report,
        })
        .collect();
    save(
        out,
        "results.json",
        &serde_json::to_string_pretty(&json)?,
        &mut files,
    )?;

    let params = plan.model.params();
    for disturbance in &disturbances {
        let name = format!("plots/plane-{}.svg", file_safe(disturbance));
        plots::plane::draw(&out.join(&name), params, disturbance, policies, runs)?;
        files.push(PathBuf::from(name));
    }
    let first = &disturbances[0];
    for state in DETAIL_STATES
        .iter()
        .filter(|s| runs.iter().any(|r| r.state.name == **s))
    {
        for disturbance in [first, disturbances.last().unwrap_or(first)] {
            let name = format!("plots/series-{state}-{}.svg", file_safe(disturbance));
            if files.contains(&PathBuf::from(&name)) {
                continue;
            }
            plots::series::draw_state_and_control(
                &out.join(&name),
                state,
                disturbance,
                policies,
                runs,
            )?;
            files.push(PathBuf::from(name));
            let name = format!("plots/value-{state}-{}.svg", file_safe(disturbance));
            if plots::series::draw_value(&out.join(&name), state, disturbance, runs)? {
                files.push(PathBuf::from(name));
            }
        }
    }
    for (state, disturbance) in WORST_CASE_RUNS {
        let Some(initial) = plan.states.iter().find(|s| s.name == state) else {
            continue;
        };
        let Some(spec) = plan
            .disturbances
            .iter()
            .find(|d| d.to_string() == disturbance)
        else {
            continue;
        };
        eprintln!("worst-case predictions: {state} under {disturbance}");
        let x0 = shared::unicycle::Unicycle::state(initial.x, initial.y, initial.theta);
        let data = worst_case::collect(plan.model, x0, *spec, plan.t_max_s)?;
        let name = format!("plots/worst-case-{state}-{}.svg", file_safe(disturbance));
        let title = format!("MPC Nc={} from {state}, {disturbance}", worst_case::NC);
        worst_case::draw(&out.join(&name), params.delta, &title, &data)?;
        files.push(PathBuf::from(name));
    }
    let name = "plots/solve-times.svg";
    if plots::series::draw_solve_times(&out.join(name), policies, runs)? {
        files.push(PathBuf::from(name));
    }

    let peers = peer_summary(out);
    let section = readme_section(plan, policies, runs, study.is_some(), peers.as_deref());
    save(out, "README-section.md", &section, &mut files)?;

    let index = index(out, plan, policies, &files);
    save(out, "README.md", &index, &mut files)?;
    Ok(files)
}

const STUDY_NOTE: &str = "Along the closed loop of the MPC with the default adversary, at every sample: \
`V_default` is the value the default solve reports for its strategy `Λ_d`; `V_strong(Λ_d)` is the same strategy evaluated \
against the strong adversary's scenario set (5 levels per control interval, 25 two-block tail signals, then a local \
search over 16 tail segments). `V underestimated`: samples with `V_strong(Λ_d) > V_default`; the relative gap is \
`(V_strong(Λ_d) − V_default) / V_strong(Λ_d)`. `unsafe Λ_d`: samples where a strong scenario drives the default's \
strategy out of X or misses S (`V_strong(Λ_d) = +∞`). `control differs`: samples where the strong solve would apply a \
different control. `mean V_strong(Λ_d) − V_strong`: what the default's choice costs, under the strong measure, against \
the strong solve's own choice.\n";

/// The "Results" section for the project README (pasted by hand; links are
/// relative to the repository root).
fn readme_section(
    plan: &Plan,
    policies: &[PolicyLabel],
    runs: &[Run],
    with_study: bool,
    peers: Option<&str>,
) -> String {
    let headline: Vec<String> = plan
        .disturbances
        .iter()
        .map(|d| d.to_string())
        .filter(|d| d == "none" || d.starts_with("const:-"))
        .collect();
    let mut text = format!(
        "## Results\n\n`minmax-mpc experiments` runs k_aux and the min–max MPC (N_c = 1, 2, 3) from {} fixed initial \
states covering X0 (rim and interior, all quadrants, 180° turns, the strip |x| < ε0, headings near ±π) under no, \
constant ±d_max and seeded random disturbance, with the paper's parameters (Section VI). Mean over the states:\n\n",
        plan.states.len()
    );
    text.push_str(&table::aggregate_table(policies, &headline, runs));
    text.push_str(
        "\n![Closed-loop paths without disturbance](docs/results/plots/plane-none.svg)\n\n\
Per-policy tables, all plots and the initial states: [docs/results/](docs/results/README.md); \
per-state comparison: [summary](docs/results/summary.md)",
    );
    if with_study {
        text.push_str(
            "; default vs strong adversary: [adversary study](docs/results/adversary.md)",
        );
    }
    text.push_str(
        "; against do-mpc's multi-stage NMPC: [peer comparison](docs/results/peers.md) \
(`benches/peers/`). Regenerate with `cargo run --release -- experiments`.\n",
    );
    if let Some(peers) = peers {
        text.push('\n');
        text.push_str(peers);
    }
    text
}

/// One sentence from `peers.json` (written by `benches/peers/compare.py`),
/// if it is in the output directory: do-mpc against our MPC `N_c = 2`.
fn peer_summary(out: &Path) -> Option<String> {
    let text = std::fs::read_to_string(out.join("peers.json")).ok()?;
    let json: serde_json::Value = serde_json::from_str(&text).ok()?;
    let (mut time_ratios, mut cost_ratios) = (Vec::new(), Vec::new());
    let (mut runs, mut both_reached) = (0, 0);
    for run in json["runs"].as_array()? {
        let ours = &run["ours"]["MPC Nc=2"];
        let peer = &run["do_mpc"];
        let (Some(ours_p50), Some(peer_p50)) = (
            ours["solve_us"]["p50"].as_f64(),
            peer["solve_us"]["p50"].as_f64(),
        ) else {
            continue;
        };
        runs += 1;
        if ours["reached"].as_bool() == Some(true) && peer["reached"].as_bool() == Some(true) {
            both_reached += 1;
        }
        time_ratios.push(peer_p50 / ours_p50);
        if let (Some(a), Some(b)) = (ours["cost"].as_f64(), peer["cost"].as_f64()) {
            cost_ratios.push(b / a);
        }
    }
    if runs == 0 {
        return None;
    }
    let range = |v: &[f64]| {
        let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        (lo, hi)
    };
    let (t_lo, t_hi) = range(&time_ratios);
    let (c_lo, c_hi) = range(&cost_ratios);
    Some(format!(
        "Against do-mpc (continuous u in [−1, 1]², multi-stage scenarios, IPOPT) on {runs} runs: both reached Θ \
in {both_reached}/{runs}; do-mpc's median solve time is {t_lo:.0}–{t_hi:.0}× ours (MPC N_c = 2) and its \
closed-loop cost {c_lo:.3}–{c_hi:.3}× ours (its relaxed controls can turn while driving; ours are bang–bang).\n"
    ))
}

/// `const:-0.2` → `const_-0.2`.
pub fn file_safe(text: &str) -> String {
    text.replace(':', "_")
}

fn index(out: &Path, plan: &Plan, policies: &[PolicyLabel], files: &[PathBuf]) -> String {
    let p = plan.model.params();
    let mut text = String::from("# Results\n\nGenerated by `minmax-mpc experiments` (see `src/experiments/`); do not edit by hand.\n\n");
    let _ = writeln!(
        text,
        "Parameters (paper, Section VI, corrected formulas): d_max = {}, R = {}, ε0 = {}, ε1 = {}, ε2 = {}, δ = {:.6} s, T_p = {:.6} s, t-max = {} s.\n",
        p.d_max, p.radius, p.eps0, p.eps1, p.eps2, p.delta, p.prediction_horizon, plan.t_max_s
    );
    let names: Vec<String> = policies.iter().map(|p| p.to_string()).collect();
    let _ = writeln!(text, "Policies: {}.", names.join(", "));
    let ds: Vec<String> = plan.disturbances.iter().map(|d| format!("`{d}`")).collect();
    let _ = writeln!(text, "Disturbances: {}.\n\n## Initial states\n\n| name | x | y | θ | why |\n|---|---|---|---|---|", ds.join(", "));
    for s in &plan.states {
        let _ = writeln!(
            text,
            "| {} | {} | {} | {} | {} |",
            s.name,
            s.x,
            s.y,
            s.theta,
            s.why.replace('|', "\\|")
        );
    }
    text.push_str("\n## Files\n\n");
    let peer_files = [Path::new("peers.md"), Path::new("peers.json")];
    let peer_files = peer_files.into_iter().filter(|f| out.join(f).exists());
    for file in files.iter().map(PathBuf::as_path).chain(peer_files) {
        let f = file.display();
        let _ = writeln!(text, "- [{f}]({f})");
    }
    text.push_str(
        "\nRegenerate: `cargo run --release -- experiments` (`--quick --out DIR` for a reduced run; \
`peers.*` come from `benches/peers/compare.py`).\n",
    );
    text
}
