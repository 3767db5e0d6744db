//! The checks of a `replay` that every system's recording passes: the
//! samples where another policy differs from the recorded commands,
//! computed from the recording alone (independently of the replay), and
//! the summary of a replay with the recorded configuration.
//!
//! Self-contained (no `BIN`), so a crate with its own system includes it
//! with `#[path = ".../tests/ipc_support/replay.rs"] mod replay_checks;`.
#![allow(dead_code)]

use recorder::read::RecordedRun;
use shared::contract::StateSample;

/// The sequence numbers of the samples whose recorded applied command is
/// not what `other` gives for that sample. Commands are matched to samples
/// by `answers_sequence`; a sample answered by a stop, or not answered, is
/// skipped.
pub fn samples_where_policy_differs(
    recorded: &RecordedRun,
    other: impl Fn(&StateSample) -> Vec<f64>,
) -> Vec<u64> {
    let mut differing = Vec::new();
    for sample in &recorded.states {
        let Some(command) = recorded
            .commands
            .iter()
            .find(|c| c.answers_sequence == sample.sequence)
        else {
            continue;
        };
        if command.status != "apply" {
            continue;
        }
        if command.control != other(sample) {
            differing.push(sample.sequence);
        }
    }
    differing
}

/// The `sequence` of each entry of a `--json` summary's `first_differences`.
pub fn listed_differences(summary: &serde_json::Value) -> Vec<u64> {
    summary["first_differences"]
        .as_array()
        .expect("differences")
        .iter()
        .map(|d| d["sequence"].as_u64().expect("sequence"))
        .collect()
}

/// The `--json` summary of a replay, with the recorded configuration, of a
/// lockstep MPC run (N_c = 2) of `states` samples: every sample answered,
/// so every one replayed and compared, and none differing.
pub fn assert_replayed_identically(summary: &serde_json::Value, states: u64) {
    assert_eq!(summary["samples_replayed"], states);
    assert_eq!(summary["commands_compared"], states);
    assert_eq!(summary["commands_differing"], 0);
    assert_eq!(summary["identical"], true);
    assert_eq!(
        (summary["policy"].as_str(), summary["nc"].as_u64()),
        (Some("mpc"), Some(2))
    );
}
