//! `replay` of the double integrator through this crate's own binary: a
//! lockstep run of the three processes is recorded, then replayed to a
//! controller the replay starts (the model is the one the recording's
//! metadata names). With the recorded configuration no command differs
//! (exit 0); with `k_aux` instead of the MPC exactly the samples where
//! `k_aux` disagrees with the recorded MPC command differ (exit 5), the set
//! computed here independently of the replay; a model this binary does not
//! have is refused by name (exit 2).

#[path = "../../../tests/ipc_support/replay.rs"]
mod replay_checks;

use double_integrator::DoubleIntegratorSystem;
use minmax_mpc::system::resolve_model;
use recorder::read::read_run;
use replay_checks::{
    assert_replayed_identically, listed_differences, samples_where_policy_differs,
};
use shared::model::k_aux;
use shared::scenario::Scenario;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::OnceLock;

const BIN: &str = env!("CARGO_BIN_EXE_double_integrator");

/// One recorded lockstep MPC run (N_c = 2, from x0 = (0.8, −0.5), random
/// disturbance), shared by the tests of this file.
fn recording() -> &'static Path {
    static FILE: OnceLock<PathBuf> = OnceLock::new();
    FILE.get_or_init(|| {
        let id = format!("di-replay-{}", std::process::id());
        let dir = std::env::temp_dir().join("mmpc-tests").join(&id);
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).expect("temp dir");
        let output = Command::new(BIN)
            .args(["run", "--mode", "lockstep", "--policy", "mpc", "--nc", "2"])
            .args(["--x0=0.8,-0.5", "--disturbance", "random:7", "--quiet"])
            .args(["--run-id", &id, "--output-dir"])
            .arg(&dir)
            .env("IOX2_LOG_LEVEL", "Error")
            .stdin(Stdio::null())
            .output()
            .expect("run the launcher");
        let file = dir.join(&id).join(format!("{id}.mcap"));
        assert!(
            output.status.code() == Some(0) && file.exists(),
            "run failed: {:?}\n{}",
            output.status,
            String::from_utf8_lossy(&output.stderr)
        );
        file
    })
}

/// `(exit code, --json summary, stderr)` of `replay <recording> <extra>`.
fn replay(extra: &[&str]) -> (Option<i32>, serde_json::Value, String) {
    let output = Command::new(BIN)
        .arg("replay")
        .arg(recording())
        .args(["--json", "--quiet"])
        .args(extra)
        .env("IOX2_LOG_LEVEL", "Error")
        .stdin(Stdio::null())
        .output()
        .expect("run replay");
    let stdout = String::from_utf8_lossy(&output.stdout).into_owned();
    let stderr = String::from_utf8_lossy(&output.stderr).into_owned();
    let summary = serde_json::from_str(&stdout).unwrap_or(serde_json::Value::Null);
    (output.status.code(), summary, stderr)
}

#[test]
fn the_recorded_controller_replays_with_no_difference() {
    let recorded = read_run(recording()).expect("readable");
    assert_eq!(recorded.model(), "double_integrator");
    let states = recorded.states.len() as u64;
    assert!(states > 10, "{states} samples recorded");
    let (code, summary, stderr) = replay(&[]);
    assert_eq!(code, Some(0), "{summary:#}\n{stderr}");
    assert_eq!(summary["model"], "double_integrator");
    assert_replayed_identically(&summary, states);
}

#[test]
fn k_aux_differs_exactly_where_it_disagrees_with_the_recorded_mpc() {
    let recorded = read_run(recording()).expect("readable");
    let scenario = Scenario::from_toml_str(recorded.scenario_toml.as_deref().expect("attached"))
        .expect("valid scenario");
    let design = resolve_model(&DoubleIntegratorSystem, &scenario)
        .expect("the recorded scenario")
        .design;
    let expected = samples_where_policy_differs(&recorded, |sample| {
        let x = nalgebra::SVector::<f64, 2>::from_column_slice(sample.state());
        vec![k_aux(&design, &x)[0]]
    });
    assert!(
        !expected.is_empty(),
        "the recorded MPC should give commands k_aux would not"
    );
    let (code, summary, stderr) = replay(&["--policy", "kaux", "--show", "1000"]);
    assert_eq!(code, Some(5), "{summary:#}\n{stderr}");
    assert_eq!(listed_differences(&summary), expected);
    assert_eq!(summary["commands_differing"], expected.len() as u64);
    assert_eq!(summary["max_abs_du"], 2.0, "bang-bang: u_max − (−u_max)");
}

#[test]
fn a_model_this_binary_does_not_have_is_refused_by_name() {
    let (code, _, stderr) = replay(&["--model", "unicycle"]);
    assert_eq!(code, Some(2), "{stderr}");
    assert!(
        stderr.contains("model 'unicycle'") && stderr.contains("double_integrator"),
        "{stderr}"
    );
}
