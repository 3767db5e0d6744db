//! The double integrator's run recorded by the real recorder process of
//! this crate's binary: the recording names its model, its fields are the
//! double integrator's (`x1`, `x2`, `u`, `d`, `u_applied`), `recorder
//! verify` passes it, and the states read back bit for bit.
//!
//! The samples are a real closed loop of the library (`run_traced_for`
//! with the MPC) published over iceoryx2 from this test, as a plant and a
//! controller would publish them, to `double_integrator recorder record`.

#[path = "support/recording.rs"]
mod recording;

use recording::{closed_loop, record_closed_loop, temp_dir, BIN};
use std::path::Path;
use std::process::Command as Process;

fn tool(args: &[&str], file: &Path) -> (bool, String) {
    let output = Process::new(BIN)
        .args(args)
        .arg(file)
        .output()
        .expect("run the recorder tool");
    (
        output.status.success(),
        String::from_utf8_lossy(&output.stdout).into_owned(),
    )
}

#[test]
fn a_double_integrator_run_is_recorded_with_its_own_fields_and_verifies() {
    let dir = temp_dir("fields");
    let file = record_closed_loop(&dir, "fields");
    let (ok, report) = tool(&["recorder", "verify"], &file);
    assert!(ok, "verify failed:\n{report}");
    let (ok, report) = tool(&["recorder", "inspect"], &file);
    assert!(ok, "inspect failed:\n{report}");
    assert!(
        report.contains("model: double_integrator; state x1 [m], x2 [m/s]"),
        "{report}"
    );
    assert!(!report.contains("/scene/cone"), "{report}");

    let run = recorder::read::read_run(&file).expect("read back");
    assert_eq!(run.model(), "double_integrator");
    let (states, ..) = closed_loop();
    assert_eq!(run.states, states, "states read back bit for bit");

    let bytes = std::fs::read(&file).expect("read");
    let mut first = std::collections::BTreeMap::new();
    for message in mcap::MessageStream::new(&bytes).expect("mcap") {
        let message = message.expect("message");
        first
            .entry(message.channel.topic.clone())
            .or_insert_with(|| {
                serde_json::from_slice::<serde_json::Value>(&message.data).expect("json")
            });
    }
    let state = &first["/plant/state"];
    assert_eq!(state["x1"], state["state"][0]);
    assert_eq!(state["x2"], state["state"][1]);
    assert!(state.get("theta").is_none() && state.get("radius").is_none());
    assert!(first["/controller/command"]["u_status"] == "finite");
    assert!(first["/plant/ground_truth"].get("d_status").is_some());
    assert!(first["/plant/ground_truth"]
        .get("u_applied_status")
        .is_some());
    assert_eq!(first["/tf"]["child_frame_id"], "state");
    assert_eq!(
        first["/tf"]["translation"]["x"], state["x1"],
        "the frame is drawn at (x1, x2)"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_layout_for_the_model_plots_its_fields() {
    let output = Process::new(BIN)
        .args(["recorder", "layout", "--model", "double_integrator"])
        .output()
        .expect("run recorder layout");
    assert!(output.status.success());
    let layout: serde_json::Value = serde_json::from_slice(&output.stdout).expect("JSON");
    let plots = serde_json::to_string(&layout["configById"]).expect("text");
    for path in [
        "/plant/state.x1",
        "/plant/state.x2",
        "/controller/command.u",
        "/plant/ground_truth.d",
        "/controller/diagnostics.lambda[0]",
    ] {
        assert!(plots.contains(path), "{path} not in the layout");
    }
    assert!(!plots.contains("/plant/state.theta"));
    let unknown = Process::new(BIN)
        .args(["recorder", "layout", "--model", "unicycle"])
        .output()
        .expect("run");
    assert_eq!(unknown.status.code(), Some(2), "not a model of this binary");
}
