//! `experiments --quick` of the double integrator through this crate's own
//! binary: the closed loops from (part of) its X0 grid under no and the
//! worst constant disturbance, for `k_aux` and the MPC with `N_c = 1, 2`.
//! Every run reaches Θ without leaving X and no MPC solve is worse than
//! `k_aux` (`V(Λ*) ≤ V(0)`), as the design claims; the tables are written.
//! The runs are recomputed here with the library's loop, so the command
//! cannot report a property its runs do not have.

use double_integrator::DoubleIntegratorSystem;
use minmax_mpc::experiments::model::{execute_for, plan_for};
use std::process::{Command, Stdio};

const BIN: &str = env!("CARGO_BIN_EXE_double_integrator");

#[test]
fn every_closed_loop_of_the_quick_experiments_reaches_the_target_and_the_mpc_never_loses_to_k_aux()
{
    let dir = std::env::temp_dir()
        .join("mmpc-tests")
        .join(format!("di-experiments-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let output = Command::new(BIN)
        .args(["experiments", "--quick", "--json", "--out"])
        .arg(&dir)
        .stdin(Stdio::null())
        .output()
        .expect("run experiments");
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(0), "{stderr}");
    let summary: serde_json::Value = serde_json::from_slice(&output.stdout).expect("JSON");
    assert_eq!(summary["model"], "double_integrator");
    let runs = summary["runs"].as_array().expect("runs");
    // 5 states × 2 disturbances × 3 policies.
    assert_eq!(runs.len(), 30, "{summary:#}");
    for run in runs {
        let report = &run["report"];
        assert_eq!(report["reached"], true, "{run}");
        assert_eq!(report["left_x"], false, "{run}");
        assert_eq!(run["x0"].as_array().map(Vec::len), Some(2), "{run}");
        if report["nc"].is_u64() {
            assert_eq!(report["worse_than_kaux"], 0, "V(Λ*) > V(0): {run}");
            assert!(run["cost_kaux"].is_f64(), "{run}");
        }
    }
    assert_eq!(summary["reached"], 30);
    assert_eq!(summary["solves_worse_than_kaux"], 0);
    let readme = std::fs::read_to_string(dir.join("README.md")).expect("README.md written");
    assert!(
        readme.contains("| MPC Nc=2 | const:-0.25 | 5/5 |"),
        "{readme}"
    );

    // The same plan in-process: the reported costs are the loop's.
    let plan = plan_for(&DoubleIntegratorSystem, true, None).expect("plan");
    let again = execute_for(&plan, false).expect("runs");
    let costs: Vec<f64> = again.iter().map(|r| r.report.cost).collect();
    let reported: Vec<f64> = runs
        .iter()
        .map(|r| r["report"]["cost"].as_f64().expect("cost"))
        .collect();
    assert_eq!(costs, reported);
    let _ = std::fs::remove_dir_all(&dir);
}

/// `conformance` reads its probes from the unicycle's motion: for this
/// model it is refused, naming the model and where the rules are.
#[test]
fn conformance_is_refused_for_this_model_by_name() {
    let output = Command::new(BIN)
        .args(["conformance", "--plant", "sim"])
        .stdin(Stdio::null())
        .output()
        .expect("run conformance");
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("model 'double_integrator'")
            && stderr.contains("unicycle only")
            && stderr.contains("docs/plant-contract.md"),
        "{stderr}"
    );
}

/// `--formulas` is the unicycle's parameter: for this model it is refused
/// naming the flag and the model, by `run` and `sim` alike.
#[test]
fn formulas_is_refused_naming_the_flag_and_the_model() {
    for args in [
        &[
            "run",
            "--formulas",
            "literal",
            "--output-dir",
            "/nonexistent/never-written",
        ][..],
        &["sim", "--formulas", "literal"][..],
    ] {
        let output = Command::new(BIN)
            .args(args)
            .stdin(Stdio::null())
            .output()
            .expect("run");
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert_eq!(output.status.code(), Some(2), "{args:?}: {stderr}");
        assert!(
            stderr.contains("--formulas") && stderr.contains("model 'double_integrator'"),
            "{args:?}: {stderr}"
        );
        assert!(!stderr.contains("--config:"), "{args:?}: {stderr}");
    }
}
