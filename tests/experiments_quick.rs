//! A reduced `experiments` run writes the tables, JSON and plots, and the
//! numbers in the tables are those of `sim` for the same state.

use minmax_mpc::experiments::{self, runs::PolicyLabel, states, table};
use minmax_mpc::sim::simulate;
use shared::disturbance::DisturbanceSpec;
use shared::unicycle::Unicycle;
use std::path::Path;

fn temp_dir(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("minmax-mpc-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

#[test]
fn quick_run_writes_files_whose_rows_equal_sim() {
    let mut plan = experiments::default_plan(true, Some(6.0)).unwrap();
    // Keep the test short: two states, k_aux and MPC Nc = 1.
    plan.states.truncate(2);
    plan.policies = vec![PolicyLabel::Kaux, PolicyLabel::mpc(1)];
    let out = temp_dir("experiments-quick");
    let outcome = experiments::run_plan(&plan, &out, false).unwrap();
    assert_eq!(
        outcome.runs.len(),
        2 * plan.states.len() * plan.disturbances.len()
    );
    for file in [
        "README.md",
        "summary.md",
        "results.json",
        "table-kaux.md",
        "plots/plane-none.svg",
        "plots/plane-const_-0.2.svg",
        "plots/series-q2-rim-facing-in-none.svg",
        "plots/worst-case-q2-rim-facing-in-const_-0.2.svg",
        "plots/worst-case-x-rim-facing-out-none.svg",
    ] {
        let path = out.join(file);
        let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{file}: {e}"));
        assert!(!text.is_empty(), "{file} is empty");
        assert!(
            outcome.files.contains(&Path::new(file).to_path_buf()),
            "{file} not listed"
        );
        if file.ends_with(".svg") {
            assert!(
                text.starts_with("<svg") && text.trim_end().ends_with("</svg>"),
                "{file}"
            );
        }
    }

    // The k_aux table row for the second state under -d_max is sim's output.
    let state = states::by_name(states::QUICK[1]).unwrap();
    let disturbance = DisturbanceSpec::Const { value: -0.2 };
    let x0 = Unicycle::state(state.x, state.y, state.theta);
    let report = simulate(
        plan.model,
        x0,
        PolicyLabel::Kaux.config(),
        disturbance,
        plan.t_max_s,
    )
    .unwrap();
    assert!(report.reached, "the chosen state reaches Θ under k_aux");
    let row = format!("| {} |", table::policy_row(state.name, &report).join(" | "));
    let kaux = std::fs::read_to_string(out.join("table-kaux.md")).unwrap();
    assert!(
        kaux.lines().any(|line| line == row),
        "row {row} not in\n{kaux}"
    );
    assert!(row.contains(&format!("{:.4}", report.cost)));

    // results.json carries the same report, and the command that reproduces it.
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("results.json")).unwrap()).unwrap();
    let entry = json
        .as_array()
        .unwrap()
        .iter()
        .find(|r| {
            r["state"] == state.name
                && r["policy"] == "k_aux"
                && r["report"]["disturbance"] == "const:-0.2"
        })
        .expect("the run is in results.json");
    assert_eq!(entry["report"]["cost"].as_f64().unwrap(), report.cost);
    assert_eq!(entry["report"]["steps"].as_u64().unwrap(), report.steps);
    assert!(entry["sim_command"]
        .as_str()
        .unwrap()
        .contains("--policy kaux"));

    // The MPC's row equals sim's too, except the two solve-time cells
    // (wall-clock measurements differ between runs).
    {
        let config = PolicyLabel::mpc(1).config();
        let report = simulate(plan.model, x0, config, disturbance, plan.t_max_s).unwrap();
        let expected = table::policy_row(state.name, &report);
        let text = std::fs::read_to_string(out.join("table-mpc-nc1.md")).unwrap();
        let found = text
            .lines()
            .map(|line| {
                line.trim_matches('|')
                    .split(" | ")
                    .map(str::trim)
                    .collect::<Vec<_>>()
            })
            .find(|cells| cells.first() == Some(&state.name) && cells.get(1) == Some(&"const:-0.2"))
            .expect("the MPC row is in the table");
        for (index, (cell, want)) in found.iter().zip(&expected).enumerate() {
            if index != 7 && index != 8 {
                assert_eq!(
                    *cell,
                    want.as_str(),
                    "column {}",
                    table::POLICY_HEADER[index]
                );
            }
        }
    }
    let _ = std::fs::remove_dir_all(&out);
}
