//! The Rust controller drives the Python plant (`examples/python_plant`,
//! written from the contract alone) into Θ.

mod ipc_support;

use ipc_support::*;
use std::process::Stdio;
use std::time::Duration;

#[test]
fn rust_controller_drives_the_python_plant_into_the_target() {
    let python = python();
    let id = run_id("python");
    let dir = temp_dir(&id);
    let script =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/python_plant/plant.py");
    let mut plant = std::process::Command::new(python)
        .arg(&script)
        // δ, x0, t_max, Θ and X come from the handshake.
        .args(["--run-id", &id])
        .env("IOX2_LOG_LEVEL", "Error")
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    let launcher = spawn(&[
        "run",
        "--plant",
        "external",
        "--mode",
        "lockstep",
        "--policy",
        "kaux",
        "--x0",
        "0.6,0.2,1.0",
        "--run-id",
        &id,
        "--output-dir",
        dir.to_str().unwrap(),
        "--json",
    ]);
    let plant_code = wait_exit(&mut plant, Duration::from_secs(60));
    let output = launcher.wait_with_output().unwrap();
    let summary: serde_json::Value = serde_json::from_slice(&output.stdout).unwrap();
    assert_eq!(plant_code, 0, "the Python plant did not reach Θ: {summary}");
    assert_eq!(output.status.code(), Some(0), "{summary}");
    assert_eq!(summary["reached"], true);
    assert!(summary["final_sequence"].as_u64().unwrap() > 10);
    let warnings = summary["warnings"].to_string();
    assert!(!warnings.contains("mismatch"), "{warnings}");
    assert!(
        !warnings.contains("x0_differs"),
        "x0 from the handshake: {warnings}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
