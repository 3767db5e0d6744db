//! The per-sample timeline (`run --timeline DIR`): a short realtime run
//! writes one file per process; joined by sequence number, every answered
//! sample has a row whose stages are in order (publish ≤ wake ≤ decide ≤
//! send ≤ receive, one clock across the processes), there are as many rows
//! as samples the plant counted answered, the recorder's file has every
//! sample of those, and the liveness listings of plant and controller are
//! marked. `minmax-mpc timeline DIR` prints the report.

mod ipc_support;

use ipc_support::*;
use shared::timeline::report::Timeline;
use std::process::{Command as Process, Stdio};

#[test]
fn a_realtime_run_writes_timelines_whose_joined_rows_are_in_order() {
    let _turn = realtime_turn();
    let id = run_id("timeline");
    let dir = temp_dir(&id);
    let timeline_dir = dir.join("timeline");
    let output = Process::new(BIN)
        .args(["run", "--mode", "realtime", "--policy", "kaux"])
        .args(["--delta", "0.005", "--t-max", "1.5", "--run-id", &id])
        .args(["--json", "--quiet", "--output-dir"])
        .arg(&dir)
        .arg("--timeline")
        .arg(&timeline_dir)
        .env("IOX2_LOG_LEVEL", "Error")
        .stdout(Stdio::piped())
        .output()
        .unwrap();
    let code = output.status.code();
    assert!(
        matches!(code, Some(0 | 3)),
        "exit {code:?}: {}",
        String::from_utf8_lossy(&output.stdout)
    );
    let stats: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.join(&id).join("plant-stats.json")).unwrap(),
    )
    .unwrap();
    let answered = stats["ipc_latency_us"]["count"].as_u64().unwrap();
    assert!(answered >= 50, "only {answered} answered samples: {stats}");

    let timeline = Timeline::read_dir(&timeline_dir).unwrap();
    assert_eq!(timeline.rows.len() as u64, answered, "{stats}");
    assert_eq!(timeline.dropped, 0);
    for row in &timeline.rows {
        assert!(
            row.is_monotone(),
            "sample {}: {:?}",
            row.sequence,
            row.stages
        );
    }
    let recorded = timeline
        .rows
        .iter()
        .filter(|r| r.recorder.is_some())
        .count();
    assert_eq!(recorded, timeline.rows.len(), "the recorder's stamps");
    for role in ["plant", "controller"] {
        assert!(
            timeline
                .spans
                .iter()
                .any(|s| s.role == role && s.kind == "listing" && s.end >= s.begin),
            "no listing marked in the {role}'s timeline"
        );
    }

    let report = Process::new(BIN)
        .arg("timeline")
        .arg(&timeline_dir)
        .output()
        .unwrap();
    assert!(report.status.success());
    let text = String::from_utf8_lossy(&report.stdout);
    assert!(
        text.starts_with(&format!("{answered} answered samples joined")),
        "{text}"
    );
    assert!(text.contains("slowest samples:"), "{text}");
}
