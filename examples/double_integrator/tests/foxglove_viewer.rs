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

use std::process::Command;
use support::{require_tools, run_three_processes, temp_dir, view_and_check};

const BIN: &str = env!("CARGO_BIN_EXE_double_integrator");

#[test]
fn a_double_integrator_recording_opens_in_foxglove_with_its_own_layout_and_no_problems() {
    require_tools();
    let dir = temp_dir("double-integrator");
    let file = run_three_processes(BIN, "lockstep", &dir);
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

    let (_, failures) = view_and_check(&dir, &layout, &[("double_integrator", &file)]);
    assert!(
        failures.is_empty(),
        "what Foxglove shows disagrees with the recording (screenshots in {}):\n{}",
        dir.join("viewer").display(),
        failures.join("\n")
    );
}
