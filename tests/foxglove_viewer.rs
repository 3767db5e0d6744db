//! The demo's recordings opened in a real Foxglove: the bar is what a user
//! sees, not that the file validates.
//!
//! Runs the real `minmax-mpc run` demo (default scenario) in realtime and in
//! lockstep mode, then opens both MCAP files in Foxglove Studio 1.48's web
//! build in headless Chromium (`tests/foxglove/view-recording.mjs`), imports
//! `docs/foxglove-layout.json` through the app's own Import layout button, and
//! checks what the app shows against the file's own records, counted
//! independently by the Python `mcap` package (`tests/foxglove/mcap_facts.py`):
//!
//! * no problem in the Data source sidebar;
//! * every topic listed, with its schema and its message count;
//! * START TIME / END TIME / DURATION equal to the first and last message of
//!   the run (the sidebar shows milliseconds, so to within 1 ms);
//! * every Plot panel of the layout has data, read through the panel's own
//!   "Download plot data as CSV" button (the data the panel draws), and each
//!   series plotting a `/plant/state` field has one point per state sample;
//! * the 3D panel lists no error in its settings (at the start and mid-run).
//!
//! Screenshots are written under the test's temp dir (the path is printed).
//! `MINMAX_MPC_DOCS_SCREENSHOT=1 cargo test --release --test foxglove_viewer`
//! also copies the realtime run's mid-run screenshot to
//! `docs/images/foxglove-demo.png`, when every check passed.
//!
//! Needs Chromium, Node.js and the harness's npm packages
//! (`.ci/setup.d/20-foxglove-viewer.sh`) and the Python venv
//! (`.ci/setup.d/10-python-venv.sh`); without them the test fails and names
//! the script. One viewer pass takes about a minute.

#[path = "foxglove/support.rs"]
mod support;

use serde_json::Value;
use std::path::Path;
use support::{require_tools, root, run_three_processes, temp_dir, view_and_check};

const BIN: &str = env!("CARGO_BIN_EXE_minmax-mpc");

#[test]
fn the_demo_recordings_show_every_topic_time_and_plot_in_foxglove() {
    require_tools();
    let dir = temp_dir("demo");
    let layout = root().join("docs/foxglove-layout.json");
    let realtime = run_three_processes(BIN, "realtime", &dir);
    let lockstep = run_three_processes(BIN, "lockstep", &dir);
    let recordings: [(&str, &Path); 2] = [("realtime", &realtime), ("lockstep", &lockstep)];
    let (report, failures) = view_and_check(&dir, &layout, &recordings);
    assert!(
        failures.is_empty(),
        "what Foxglove shows disagrees with the recordings (screenshots in {}):\n{}",
        dir.join("viewer").display(),
        failures.join("\n")
    );

    if std::env::var_os("MINMAX_MPC_DOCS_SCREENSHOT").is_some() {
        let shot = report["recordings"]["realtime"]["screenshots"]
            .as_array()
            .and_then(|shots| {
                shots
                    .iter()
                    .filter_map(Value::as_str)
                    .find(|s| s.ends_with("mid-run.png"))
            })
            .expect("a mid-run screenshot");
        let target = root().join("docs/images/foxglove-demo.png");
        std::fs::create_dir_all(target.parent().expect("docs/images")).expect("docs/images");
        std::fs::copy(shot, &target).expect("copy the screenshot into docs/images");
        println!("wrote {}", target.display());
    }
}
