//! What a replay reports: the counts, the first differences and the
//! largest one, as text or as one JSON object (`--json`).

use super::compare::{Comparison, Difference};
use super::drive::DriveCounts;
use super::plan::Plan;
use serde::Serialize;
use std::fmt::Write;

/// How the replay was set up.
#[derive(Debug, Clone, Serialize)]
pub struct Setup {
    /// The recording.
    pub file: String,
    /// The recording was whole (a truncated one is replayed up to its cut).
    pub file_complete: bool,
    /// `started` (this replay started it) or `external`.
    pub controller: &'static str,
    /// Run id of the replay's services.
    pub run_id: String,
    /// The model the controller runs.
    pub model: String,
    /// The controller's policy.
    pub policy: String,
    /// `N_c`.
    pub nc: usize,
    /// The MPC's adversary.
    pub adversary: String,
}

/// The `--json` summary of a replay (the [`Setup`] fields first, flat).
#[derive(Debug, Clone, Serialize)]
pub struct ReplaySummary {
    /// How the replay was set up.
    #[serde(flatten)]
    pub setup: Setup,
    /// State samples in the file.
    pub samples_in_file: usize,
    /// Commands in the file.
    pub commands_in_file: usize,
    /// Samples published and answered.
    pub samples_replayed: u64,
    /// Samples without a recorded answer.
    pub unanswered_in_recording: usize,
    /// Whether those were published (`--include-unanswered`).
    pub unanswered_published: bool,
    /// Recorded commands answering a sample already answered (ignored).
    pub duplicate_commands: usize,
    /// Recorded commands answering a sample not in the file (ignored).
    pub orphan_commands: usize,
    /// New commands answering a sample other than the one waited for.
    pub stray_commands: u64,
    /// Commands compared.
    pub commands_compared: u64,
    /// Commands that differ.
    pub commands_differing: u64,
    /// Largest `|Δu_i|` counted as equal.
    pub tolerance: f64,
    /// Largest `max_i |Δu_i|` (`null`: infinite, a dimension mismatch or NaN).
    pub max_abs_du: f64,
    /// The first differences.
    pub first_differences: Vec<Difference>,
    /// No command differs.
    pub identical: bool,
}

impl ReplaySummary {
    /// The summary of a finished replay.
    pub fn new(setup: Setup, plan: &Plan, counts: DriveCounts, comparison: Comparison) -> Self {
        Self {
            setup,
            samples_in_file: plan.states_in_file,
            commands_in_file: plan.commands_in_file,
            samples_replayed: counts.replayed,
            unanswered_in_recording: plan.unanswered,
            unanswered_published: plan.unanswered_published,
            duplicate_commands: plan.duplicate_commands,
            orphan_commands: plan.orphan_commands,
            stray_commands: counts.stray_commands,
            commands_compared: comparison.compared,
            commands_differing: comparison.differing,
            tolerance: comparison.tolerance,
            max_abs_du: comparison.max_abs_du,
            identical: comparison.differing == 0,
            first_differences: comparison.first_differences,
        }
    }

    /// The human-readable report.
    pub fn text(&self) -> String {
        let mut out = String::new();
        let setup = &self.setup;
        let complete = if setup.file_complete {
            ""
        } else {
            " (INCOMPLETE file: replayed up to its cut)"
        };
        let _ = writeln!(out, "replay of {}{complete}", setup.file);
        let _ = writeln!(
            out,
            "controller: {} (model {}, policy {}, N_c {}, adversary {}), run id {}",
            setup.controller, setup.model, setup.policy, setup.nc, setup.adversary, setup.run_id
        );
        let unanswered = if self.unanswered_published {
            "published, not compared"
        } else {
            "not published"
        };
        let _ = writeln!(
            out,
            "samples: {} in file, {} replayed; {} without a recorded answer ({unanswered})",
            self.samples_in_file, self.samples_replayed, self.unanswered_in_recording
        );
        let _ = writeln!(
            out,
            "commands: {} in file ({} duplicate answers, {} orphans ignored), {} stray new",
            self.commands_in_file,
            self.duplicate_commands,
            self.orphan_commands,
            self.stray_commands
        );
        let _ = writeln!(
            out,
            "compared: {}, differing: {} (tolerance {}), max |du|: {}",
            self.commands_compared, self.commands_differing, self.tolerance, self.max_abs_du
        );
        if !self.first_differences.is_empty() {
            let _ = writeln!(out, "first differences:");
            for d in &self.first_differences {
                let _ = writeln!(
                    out,
                    "  k = {:>6}  t = {:>9.4} s  recorded {} {:?}  new {} {:?}  |du| {}",
                    d.sequence,
                    d.time_s,
                    d.recorded_status,
                    d.recorded_u,
                    d.new_status,
                    d.new_u,
                    d.max_abs_du
                );
            }
        }
        let verdict = if self.identical {
            "IDENTICAL"
        } else {
            "DIFFERENT"
        };
        let _ = writeln!(out, "result: {verdict}");
        out
    }
}
