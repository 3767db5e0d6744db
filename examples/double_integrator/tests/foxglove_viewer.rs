//! The double integrator's recording opened in a real Foxglove with its
//! own generated layout (`double_integrator recorder layout --model
//! double_integrator`): no problem in the Data source sidebar, every topic
//! with its schema and count, the run's times, every Plot panel of the
//! layout with data (the `/plant/state` series with one point per state
//! sample), no error in the 3D panel. The harness and its checks are the
//! root crate's (`tests/foxglove/support.rs`, `tests/foxglove_viewer.rs`).
//!
//! The recording is that of a real three-process run of this crate's
//! binary (`double_integrator run --mode lockstep`: plant, controller and
//! recorder over iceoryx2, to Θ).
//!
//! Needs Chromium, Node.js, the harness's npm packages
//! (`.ci/setup.d/20-foxglove-viewer.sh`) and the Python venv
//! (`.ci/setup.d/10-python-venv.sh`); one viewer pass takes about a minute.

#[path = "../../../tests/foxglove/support.rs"]
mod support;

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

const BIN: &str = env!("CARGO_BIN_EXE_double_integrator");

/// Runs `double_integrator run` in lockstep; returns the recording's path.
fn run_three_processes(dir: &Path) -> PathBuf {
    let run_id = format!("fv-di-{}", std::process::id());
    let output = Command::new(BIN)
        .args([
            "run",
            "--mode",
            "lockstep",
            "--run-id",
            &run_id,
            "--json",
            "--output-dir",
        ])
        .arg(dir)
        .env("IOX2_LOG_LEVEL", "Error")
        .stderr(Stdio::inherit())
        .output()
        .expect("run the double integrator");
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert!(
        output.status.success(),
        "the run failed ({}): {stdout}",
        output.status
    );
    let summary: serde_json::Value =
        serde_json::from_str(stdout.trim()).expect("the run's JSON summary");
    PathBuf::from(summary["files"]["mcap"].as_str().expect("files.mcap"))
}
use support::{check_recording, file_facts, require_tools, temp_dir, view};

#[test]
#[ignore = "flaky: in one of three fresh-clone runs Foxglove's state plots showed 52 of 53 samples (0 problems); run it with `cargo test --release -p double_integrator --test foxglove_viewer -- --ignored` until the harness waits for the plots to settle"]
fn a_double_integrator_recording_opens_in_foxglove_with_its_own_layout_and_no_problems() {
    require_tools();
    let dir = temp_dir("double-integrator");
    let file = run_three_processes(&dir);
    let verify = Command::new(BIN)
        .args(["recorder", "verify"])
        .arg(&file)
        .output()
        .expect("recorder verify");
    assert!(
        verify.status.success(),
        "{}",
        String::from_utf8_lossy(&verify.stdout)
    );
    let output = Command::new(BIN)
        .args(["recorder", "layout", "--model", "double_integrator"])
        .output()
        .expect("recorder layout");
    assert!(output.status.success(), "recorder layout failed");
    let layout = dir.join("double_integrator-layout.json");
    std::fs::write(&layout, &output.stdout).expect("write the layout");

    let report = view(&dir, &layout, &[("double_integrator", file.as_path())]);
    let shown = &report["recordings"]["double_integrator"];
    println!(
        "double_integrator: {} .. {} ({}), {} topics, {} problems, viewed in {} s; screenshots in {}",
        shown["startTime"],
        shown["endTime"],
        shown["duration"],
        shown["topics"].as_array().map_or(0, Vec::len),
        shown["problems"]["badge"],
        shown["viewSeconds"],
        dir.join("viewer").display()
    );
    let failures = check_recording("double_integrator", shown, &file_facts(&file), &layout);
    assert!(
        failures.is_empty(),
        "what Foxglove shows disagrees with the recording (screenshots in {}):\n{}",
        dir.join("viewer").display(),
        failures.join("\n")
    );
}
