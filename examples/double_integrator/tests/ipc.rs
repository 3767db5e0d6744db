//! The double integrator in three processes (plant, controller, recorder)
//! through this crate's own binary: lockstep equals the in-process loop bit
//! for bit (the model-generic check the unicycle runs too, included from
//! the workspace's `tests/ipc_support/lockstep.rs`), realtime reaches Θ,
//! and bad input — a `[model.params]` key or value, an x0 — is refused
//! with exit 2 and an error naming it, before any process starts.

#[path = "../../../tests/ipc_support/lockstep.rs"]
mod lockstep;

use double_integrator::DoubleIntegratorSystem;
use lockstep::{lockstep_equals_sim, Case};
use std::process::{Command, Output, Stdio};

const BIN: &str = env!("CARGO_BIN_EXE_double_integrator");

fn temp_dir(test: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir()
        .join("mmpc-tests")
        .join(format!("di-{test}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn run(args: &[&str]) -> Output {
    Command::new(BIN)
        .args(args)
        .env("IOX2_LOG_LEVEL", "Error")
        .stdin(Stdio::null())
        .output()
        .unwrap()
}

#[test]
fn lockstep_runs_equal_the_in_process_loop_bit_for_bit() {
    let cases = [
        ("-1.5,0", "none", "kaux"),
        ("0.8,-0.5", "random:7", "kaux"),
        ("1.2,0.4", "const:-0.25", "kaux"),
        ("-1.5,0", "random:3", "mpc"),
    ];
    for (x0, disturbance, policy) in cases {
        let case = Case {
            x0,
            disturbance,
            policy,
        };
        lockstep_equals_sim(BIN, &DoubleIntegratorSystem, case, &[]);
    }
}

#[test]
fn a_realtime_run_reaches_the_target_in_three_processes() {
    let dir = temp_dir("realtime");
    let id = format!("di-rt-{}", std::process::id());
    let out = run(&[
        "run",
        "--mode",
        "realtime",
        "--policy",
        "mpc",
        "--run-id",
        &id,
        "--output-dir",
        dir.to_str().unwrap(),
        "--json",
    ]);
    let summary: serde_json::Value = serde_json::from_slice(&out.stdout)
        .unwrap_or_else(|e| panic!("{e}: {}", String::from_utf8_lossy(&out.stderr)));
    assert_eq!(out.status.code(), Some(0), "{summary}");
    assert_eq!(summary["reached"], true, "{summary}");
    let x_final = summary["x_final"].as_array().unwrap();
    assert_eq!(x_final.len(), 2, "{summary}");
    let stats = &summary["plant_stats"];
    assert_eq!(stats["x_final"].as_array().unwrap().len(), 2, "{summary}");
    assert!(stats["rejected_commands"] == 0, "{summary}");
    // The scenario the launcher wrote names the model, for every child.
    let scenario = std::fs::read_to_string(dir.join(&id).join("scenario.toml")).unwrap();
    assert!(scenario.contains("double_integrator"), "{scenario}");
    assert!(scenario.contains("x0 = [-1.5, 0.0]"), "{scenario}");
    let _ = std::fs::remove_dir_all(&dir);
}

fn assert_refused(what: &str, out: &Output, needles: &[&str]) {
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{what}: {stderr}");
    for needle in needles {
        assert!(
            stderr.contains(needle),
            "{what}: '{needle}' missing in {stderr}"
        );
    }
}

#[test]
fn bad_model_input_is_refused_with_named_errors() {
    let dir = temp_dir("bad-input");
    let config = dir.join("scenario.toml");
    let cases: [(&str, &[&str]); 5] = [
        (
            "[model.params]\nu_maxx = 1.0\n",
            &["model.params", "u_maxx"],
        ),
        ("[model.params]\nd_max = 2.0\n", &["d_max", "2"]),
        ("[model.params]\ndelta = -1.0\n", &["delta", "-1"]),
        ("x0 = [0.0, 1.4]\n", &["x0", "1.4", "outside X0"]),
        ("x0 = [0.1, 0.2, 0.3]\n", &["x0", "expected 2"]),
    ];
    for (toml, needles) in cases {
        std::fs::write(&config, toml).unwrap();
        let out = run(&[
            "run",
            "--config",
            config.to_str().unwrap(),
            "--output-dir",
            dir.join("runs").to_str().unwrap(),
        ]);
        assert_refused(toml, &out, needles);
        // The roles refuse the same file in their own words.
        for role in ["plant", "controller"] {
            let out = run(&[
                role,
                "--run-id",
                "di-bad",
                "--scenario",
                config.to_str().unwrap(),
            ]);
            assert_refused(&format!("{role}: {toml}"), &out, needles);
        }
    }
    let out = run(&[
        "run",
        "--x0",
        "0,1.4",
        "--output-dir",
        dir.join("runs").to_str().unwrap(),
    ]);
    assert_refused("--x0 0,1.4", &out, &["--x0", "outside X0"]);
    let out = run(&[
        "run",
        "--disturbance",
        "const:0.5",
        "--output-dir",
        dir.join("runs").to_str().unwrap(),
    ]);
    assert_refused(
        "--disturbance const:0.5",
        &out,
        &["--disturbance", "const:0.5"],
    );
    assert!(!dir.join("runs").exists(), "a refused run must not start");
    let _ = std::fs::remove_dir_all(&dir);
}
