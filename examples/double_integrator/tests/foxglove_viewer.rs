//! The double integrator's recording opened in a real Foxglove with its
//! own generated layout (`double_integrator recorder layout --model
//! double_integrator`): no problem in the Data source sidebar, every topic
//! with its schema and count, the run's times, every Plot panel of the
//! layout with data (the `/plant/state` series with one point per state
//! sample), no error in the 3D panel. The harness and its checks are the
//! root crate's (`tests/foxglove/support.rs`, `tests/foxglove_viewer.rs`).
//!
//! The recording is a real closed loop of the double integrator published
//! to this crate's recorder process (`tests/support/recording.rs`).
//!
//! Needs Chromium, Node.js, the harness's npm packages
//! (`.ci/setup.d/20-foxglove-viewer.sh`) and the Python venv
//! (`.ci/setup.d/10-python-venv.sh`); one viewer pass takes about a minute.

#[path = "../../../tests/foxglove/support.rs"]
mod support;

#[path = "support/recording.rs"]
#[allow(dead_code)]
mod recording;

use std::process::Command;
use support::{check_recording, file_facts, require_tools, temp_dir, view};

#[test]
fn a_double_integrator_recording_opens_in_foxglove_with_its_own_layout_and_no_problems() {
    require_tools();
    let dir = temp_dir("double-integrator");
    let file = recording::record_closed_loop(&dir, "viewer");
    let output = Command::new(recording::BIN)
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
