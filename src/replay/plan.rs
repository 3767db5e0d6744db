//! Which recorded samples a replay publishes, and which recorded command
//! each one is compared with.
//!
//! Commands are matched to samples by `answers_sequence`, never by position:
//! in a realtime run the controller skips a sample when a newer one is
//! already queued, so the n-th command need not answer the n-th sample.
//! The rules, also in `docs/replay.md`:
//!
//! * the first recorded command answering `k` is *the* answer to `k` (the
//!   one a lockstep plant applied); later ones — the controller's stop on
//!   shutdown answers its last sample again — are counted as duplicates;
//! * a sample without a recorded answer (skipped by a realtime controller,
//!   or lost) is not published by default, so the controller sees the same
//!   sequence of samples it decided on; with `--include-unanswered` it is
//!   published and its new command is not compared;
//! * a command answering a sample that is not in the file (the recorder
//!   joined late) is counted as an orphan;
//! * samples are published in increasing `sequence` (a repeated one once),
//!   as the controller rejects anything else.

use recorder::read::{RecordedCommand, RecordedRun};
use shared::contract::StateSample;
use std::collections::btree_map::Entry;
use std::collections::BTreeMap;

/// One sample to publish.
#[derive(Debug, Clone, PartialEq)]
pub struct Step {
    /// The sample, as recorded.
    pub sample: StateSample,
    /// The recorded answer, if any.
    pub recorded: Option<RecordedCommand>,
}

/// What a replay publishes, and what it left out.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Plan {
    /// Samples to publish, in increasing sequence.
    pub steps: Vec<Step>,
    /// State samples in the file.
    pub states_in_file: usize,
    /// Commands in the file.
    pub commands_in_file: usize,
    /// Samples without a recorded answer.
    pub unanswered: usize,
    /// Whether those are published anyway.
    pub unanswered_published: bool,
    /// Samples whose sequence number was already seen (published once).
    pub repeated_states: usize,
    /// Commands answering a sample already answered.
    pub duplicate_commands: usize,
    /// Commands answering a sample that is not in the file.
    pub orphan_commands: usize,
}

impl Plan {
    /// Steps that have a recorded answer to compare with.
    pub fn comparable(&self) -> usize {
        self.steps.iter().filter(|s| s.recorded.is_some()).count()
    }
}

/// The plan for `run`.
pub fn plan(run: &RecordedRun, include_unanswered: bool) -> Plan {
    let mut answers: BTreeMap<u64, RecordedCommand> = BTreeMap::new();
    let mut duplicate_commands = 0;
    for command in &run.commands {
        match answers.entry(command.answers_sequence) {
            Entry::Occupied(_) => duplicate_commands += 1,
            Entry::Vacant(slot) => {
                slot.insert(command.clone());
            }
        }
    }
    let mut states: Vec<&StateSample> = run.states.iter().collect();
    // Stable: of two samples with one sequence number the first recorded stays first.
    states.sort_by_key(|s| s.sequence);
    let mut plan = Plan {
        states_in_file: run.states.len(),
        commands_in_file: run.commands.len(),
        unanswered_published: include_unanswered,
        duplicate_commands,
        ..Plan::default()
    };
    let mut last: Option<u64> = None;
    for sample in states {
        if last == Some(sample.sequence) {
            plan.repeated_states += 1;
            continue;
        }
        last = Some(sample.sequence);
        let recorded = answers.remove(&sample.sequence);
        if recorded.is_none() {
            plan.unanswered += 1;
            if !include_unanswered {
                continue;
            }
        }
        plan.steps.push(Step {
            sample: *sample,
            recorded,
        });
    }
    plan.orphan_commands = answers.len();
    plan
}

#[cfg(test)]
mod tests {
    use super::*;

    fn state(k: u64) -> StateSample {
        StateSample::new(k, k as f64 * 0.1, &[0.1, 0.2, 0.3], 0).expect("fits")
    }

    fn command(answers: u64, u1: f64) -> RecordedCommand {
        RecordedCommand {
            command_sequence: 0,
            answers_sequence: answers,
            control: vec![u1, 1.0],
            status: "apply".to_string(),
            reason: String::new(),
        }
    }

    fn run(states: Vec<StateSample>, commands: Vec<RecordedCommand>) -> RecordedRun {
        RecordedRun {
            path: "x.mcap".into(),
            states,
            commands,
            run_metadata: BTreeMap::new(),
            scenario_toml: None,
            complete: true,
            incomplete_reason: None,
        }
    }

    #[test]
    fn commands_are_matched_by_the_sample_they_answer_not_by_position() {
        // A realtime run: sample 1 skipped, 3 answered twice (the shutdown
        // stop), and a command for 9 whose sample is not in the file.
        let recording = run(
            vec![state(0), state(1), state(2), state(3)],
            vec![
                command(0, 0.5),
                command(2, -1.0),
                command(3, 1.0),
                command(3, 0.0),
                command(9, 1.0),
            ],
        );
        let p = plan(&recording, false);
        let published: Vec<u64> = p.steps.iter().map(|s| s.sample.sequence).collect();
        assert_eq!(published, vec![0, 2, 3]);
        let u1: Vec<f64> = p
            .steps
            .iter()
            .map(|s| s.recorded.as_ref().expect("answered").control[0])
            .collect();
        assert_eq!(u1, vec![0.5, -1.0, 1.0], "the first answer to 3 counts");
        assert_eq!(
            (p.unanswered, p.duplicate_commands, p.orphan_commands),
            (1, 1, 1)
        );
        assert_eq!(p.comparable(), 3);

        let all = plan(&recording, true);
        let published: Vec<u64> = all.steps.iter().map(|s| s.sample.sequence).collect();
        assert_eq!(published, vec![0, 1, 2, 3]);
        assert_eq!(all.steps[1].recorded, None);
        assert_eq!(all.comparable(), 3);
    }

    #[test]
    fn samples_are_published_in_increasing_sequence_once() {
        let recording = run(
            vec![state(2), state(0), state(2), state(1)],
            vec![command(0, 1.0), command(1, 1.0), command(2, 1.0)],
        );
        let p = plan(&recording, false);
        let published: Vec<u64> = p.steps.iter().map(|s| s.sample.sequence).collect();
        assert_eq!(published, vec![0, 1, 2]);
        assert_eq!(p.repeated_states, 1);
    }
}
