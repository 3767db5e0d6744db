//! The conformance rules: each a small function that judges the
//! [`Record`] of one scripted run (see [`super::session`]) against one rule
//! of `docs/plant-contract.md`, and says why it failed.
//!
//! The unicycle makes the probes readable from the states alone, without
//! ground truth: with u = 0 the state does not move at all (whatever the
//! disturbance), with [`FORWARD`] it moves straight ahead along its heading
//! without turning, and the stale ([`BACKWARD`]) and future ([`TURN`])
//! commands move it backwards or turn it. Ground truth, when the plant
//! publishes it, is checked as well.

use super::session::{
    quiet, Record, BACKWARD, FORWARD, SILENCE, STALE_AT, STALE_WINDOW, STOP_AT, TURN,
};
use shared::contract::handshake::ScenarioAnnouncement;
use shared::contract::{state_flags, EventCode, StateSample};
use shared::unicycle::geometry::{in_state_constraint, in_target};
use shared::unicycle::UnicycleParams;

/// The outcome of one rule.
#[derive(Debug, Clone, PartialEq)]
pub enum Verdict {
    /// The plant follows the rule.
    Pass,
    /// It does not; the text says where and how.
    Fail(String),
    /// The rule does not apply to this run (the text says why).
    NotApplicable(String),
}

/// What the rules judge against.
pub struct Context<'a> {
    /// The scenario the session announced.
    pub announcement: &'a ScenarioAnnouncement,
    /// Θ and X of the model, from the announcement.
    pub params: UnicycleParams,
    /// Largest difference between states that must be equal.
    pub tolerance: f64,
}

/// One rule: its name, what it checks, and the check.
pub struct Rule {
    /// Short name printed in the table.
    pub name: &'static str,
    /// What it checks (docs and `--json`).
    pub checks: &'static str,
    /// The check.
    pub judge: fn(&Record, &Context) -> Verdict,
}

/// Every rule, in the order of the table.
pub const RULES: &[Rule] = &[
    Rule {
        name: "handshake",
        checks: "a PlantReport arrives and matches the announcement: contract version, mode, δ, state_dim, watchdog timeout, x0; the first sample is at the reported x0",
        judge: handshake,
    },
    Rule {
        name: "sequence and time",
        checks: "samples are numbered 0, 1, 2, … without gaps (unless a measurement_lost event names the missing one) or repeats, and time_s = k δ",
        judge: sequence_and_time,
    },
    Rule {
        name: "flags",
        checks: "IN_TARGET ⇔ x ∈ Θ, LEFT_X when x ∉ X (and only within reach of leaving X), TIME_LIMIT ⇔ k ≥ ⌈t_max/δ⌉, FINAL ⇔ one of them, LOCKSTEP ⇔ lockstep mode",
        judge: flags,
    },
    Rule {
        name: "stale and future commands",
        checks: "a command answering an earlier or a later sample is ignored (lockstep: no advance on it; realtime: the fresh answer is held)",
        judge: stale_and_future,
    },
    Rule {
        name: "stop",
        checks: "a STOP holds u = 0 over the next interval (state unchanged, STOPPED flag) and the plant resumes on the next APPLY",
        judge: stop,
    },
    Rule {
        name: "watchdog",
        checks: "realtime: without a fresh command u = 0 is held within 2δ (state unchanged, WATCHDOG flag) and cleared on the next fresh command",
        judge: watchdog,
    },
    Rule {
        name: "final",
        checks: "the time-limit sample k = ⌈t_max/δ⌉ is flagged FINAL, is the last one, and nothing is published after its answer",
        judge: final_sample,
    },
    Rule {
        name: "naming and shutdown",
        checks: "the plant's node is named mmpc/<run_id>/plant (pid of its report) and leaves cleanly after the final sample",
        judge: naming_and_shutdown,
    },
];

/// How many samples a plant has to resume after a STOP or a watchdog trip
/// once commands come again (generous: the script's answers may be late on
/// a loaded machine; the next probe is 10 samples later).
const RESUME_WITHIN: u64 = 8;

fn sample(record: &Record, k: u64) -> Option<&StateSample> {
    record.samples.iter().find(|s| s.sequence == k)
}

fn describe(s: &StateSample) -> String {
    format!(
        "sample {} (flags {:#x}, x = {:?})",
        s.sequence,
        s.flags,
        s.state()
    )
}

/// How the state moved over one interval.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Motion {
    /// Not at all: u = 0 was held.
    Still,
    /// Straight ahead along the heading: [`FORWARD`] was held.
    Forward,
    /// Anything else (backwards, turning): another command was held.
    Other,
}

fn motion(a: &StateSample, b: &StateSample, tolerance: f64) -> Motion {
    let (dx, dy) = (b.state[0] - a.state[0], b.state[1] - a.state[1]);
    let dtheta = shared::angle::wrap_to_pi(b.state[2] - a.state[2]);
    if dx.abs() <= tolerance && dy.abs() <= tolerance && dtheta.abs() <= tolerance {
        return Motion::Still;
    }
    let (c, s) = (a.state[2].cos(), a.state[2].sin());
    let ahead = dx * c + dy * s;
    let lateral = -dx * s + dy * c;
    let straight = dtheta.abs() <= tolerance + 1e-9 && lateral.abs() <= tolerance + 1e-9;
    if straight && ahead > 0.0 {
        Motion::Forward
    } else {
        Motion::Other
    }
}

/// The motion over interval `k` (from sample `k` to `k + 1`), if both
/// samples are there.
fn motion_over(record: &Record, k: u64, tolerance: f64) -> Option<Motion> {
    Some(motion(
        sample(record, k)?,
        sample(record, k + 1)?,
        tolerance,
    ))
}

/// The ground truth's control over interval `k`, if published.
fn applied(record: &Record, k: u64) -> Option<[f64; 2]> {
    record
        .truths
        .iter()
        .rev()
        .find(|t| t.sequence == k)
        .map(|t| [t.control_applied[0], t.control_applied[1]])
}

fn missing(k: u64) -> Verdict {
    Verdict::Fail(format!("sample {k} never arrived"))
}

/// The report matches the announcement, and the plant starts where it says.
pub fn handshake(record: &Record, context: &Context) -> Verdict {
    let Some(report) = &record.report else {
        return Verdict::Fail("no PlantReport on mmpc/<run_id>/plant/report".into());
    };
    match context.announcement.compare(report) {
        Err(mismatch) => Verdict::Fail(format!("{}: {mismatch}", report.name())),
        Ok(Some(x0)) => Verdict::Fail(x0),
        Ok(None) => match record.samples.first() {
            Some(first) if first.sequence == 0 => {
                let off = first
                    .state()
                    .iter()
                    .zip(&report.x0)
                    .any(|(a, b)| (a - b).abs() > context.tolerance);
                if off {
                    Verdict::Fail(format!(
                        "sample 0 is at {:?}, the report's x0 is {:?}",
                        first.state(),
                        &report.x0[..3]
                    ))
                } else {
                    Verdict::Pass
                }
            }
            Some(first) => Verdict::Fail(format!("the first sample is {}, not 0", first.sequence)),
            None => Verdict::Fail("a report but no sample".into()),
        },
    }
}

/// Samples count up by one, at `time_s = k δ`.
pub fn sequence_and_time(record: &Record, context: &Context) -> Verdict {
    let lost = |k: u64| {
        record
            .events
            .iter()
            .any(|e| e.code == EventCode::MeasurementLost as u32 && e.sequence == k)
    };
    let mut expected = 0u64;
    for s in &record.samples {
        if s.sequence < expected {
            return Verdict::Fail(format!(
                "sample {} after sample {} (repeated or going back)",
                s.sequence,
                expected - 1
            ));
        }
        if let Some(k) = (expected..s.sequence).find(|&k| !lost(k)) {
            return Verdict::Fail(format!(
                "sample {k} missing (jump to {}) with no measurement_lost event",
                s.sequence
            ));
        }
        if !context.announcement.time_matches(s.sequence, s.time_s) {
            return Verdict::Fail(format!(
                "sample {}: time_s = {} s, expected k δ = {} s",
                s.sequence,
                s.time_s,
                s.sequence as f64 * context.announcement.delta_s
            ));
        }
        expected = s.sequence + 1;
    }
    if record.samples.is_empty() {
        return Verdict::Fail("no samples".into());
    }
    Verdict::Pass
}

/// Every sample's flags, evaluated with the model.
pub fn flags(record: &Record, context: &Context) -> Verdict {
    let a = context.announcement;
    let p = &context.params;
    for s in &record.samples {
        let [x, y, theta] = [s.state[0], s.state[1], s.state[2]];
        let has = |bit| s.flags & bit != 0;
        let inside_target = in_target(p, x, y, theta);
        let outside_x = !in_state_constraint(p, x, y);
        let timed_out = s.sequence >= a.final_sequence();
        let problem = if has(state_flags::LOCKSTEP) != a.lockstep() {
            Some("LOCKSTEP flag contradicts the mode")
        } else if has(state_flags::IN_TARGET) && !inside_target {
            Some("IN_TARGET, but x ∉ Θ")
        } else if inside_target && !has(state_flags::IN_TARGET) && !has(state_flags::LEFT_X) {
            Some("x ∈ Θ, but no IN_TARGET")
        } else if outside_x && !has(state_flags::LEFT_X) {
            Some("x ∉ X, but no LEFT_X")
        } else if has(state_flags::LEFT_X) && !a.left_x_claim_possible(s.state()) {
            Some("LEFT_X, but x is too far inside X to have left it")
        } else if has(state_flags::TIME_LIMIT) && !a.time_limit_claim_holds(s.sequence) {
            Some("TIME_LIMIT before ⌈t_max/δ⌉")
        } else if timed_out
            && !inside_target
            && !has(state_flags::LEFT_X)
            && !has(state_flags::TIME_LIMIT)
        {
            Some("k ≥ ⌈t_max/δ⌉, but no TIME_LIMIT")
        } else if has(state_flags::FINAL)
            != (has(state_flags::IN_TARGET)
                || has(state_flags::LEFT_X)
                || has(state_flags::TIME_LIMIT))
        {
            Some("FINAL must be set exactly with IN_TARGET, LEFT_X or TIME_LIMIT")
        } else {
            None
        };
        if let Some(problem) = problem {
            return Verdict::Fail(format!("{}: {problem}", describe(s)));
        }
    }
    Verdict::Pass
}

/// Stale and future commands are ignored.
pub fn stale_and_future(record: &Record, context: &Context) -> Verdict {
    let tolerance = context.tolerance;
    let controls = |k: u64| match applied(record, k) {
        Some(u) if u == BACKWARD || u == TURN => Some(format!(
            "ground truth: interval {k} held {u:?}, a stale or future command"
        )),
        _ => None,
    };
    if context.announcement.lockstep() {
        if let Some(k) = record.advanced_on_stale {
            return Verdict::Fail(format!(
                "sample {k} was published within {:?} although only a command answering {} and one answering {} had arrived",
                quiet(context.announcement.delta_s),
                STALE_AT - 1,
                STALE_AT + 3
            ));
        }
        if let Some(text) = controls(STALE_AT) {
            return Verdict::Fail(text);
        }
        return match motion_over(record, STALE_AT, tolerance) {
            None => missing(STALE_AT + 1),
            Some(Motion::Forward) => Verdict::Pass,
            Some(m) => Verdict::Fail(format!(
                "interval {STALE_AT}: the state moved {m:?}, not straight ahead ({FORWARD:?} answered it)"
            )),
        };
    }
    for k in STALE_WINDOW {
        if let Some(text) = controls(k) {
            return Verdict::Fail(text);
        }
        match motion_over(record, k, tolerance) {
            None => return missing(k + 1),
            // Still: a watchdog trip on a loaded machine, not a stale command.
            Some(Motion::Forward | Motion::Still) => {}
            Some(Motion::Other) => {
                return Verdict::Fail(format!(
                    "interval {k}: the state moved backwards or turned — the plant held the command answering {} or {} instead of the one answering {k}",
                    k - 3,
                    k + 5
                ))
            }
        }
    }
    Verdict::Pass
}

/// A STOP holds u = 0, and the plant resumes afterwards.
pub fn stop(record: &Record, context: &Context) -> Verdict {
    // Lockstep: interval STOP_AT. Realtime: the STOP may arrive after
    // t_{STOP_AT+1} on a loaded machine, so interval STOP_AT or the next.
    let candidates: &[u64] = if context.announcement.lockstep() {
        &[STOP_AT]
    } else {
        &[STOP_AT, STOP_AT + 1]
    };
    let obeyed = candidates.iter().find(|&&k| {
        let Some(next) = sample(record, k + 1) else {
            return false;
        };
        let truth_ok = applied(record, k).is_none_or(|u| u == [0.0, 0.0]);
        motion_over(record, k, context.tolerance) == Some(Motion::Still)
            && next.has(state_flags::STOPPED)
            && truth_ok
    });
    let Some(&k) = obeyed else {
        return match (sample(record, STOP_AT), sample(record, STOP_AT + 1)) {
            (Some(_), Some(next)) => Verdict::Fail(format!(
                "after the STOP answering {STOP_AT}: {} moved {:?} or lacks STOPPED",
                describe(next),
                motion_over(record, STOP_AT, context.tolerance)
            )),
            (None, _) => missing(STOP_AT),
            (_, None) => missing(STOP_AT + 1),
        };
    };
    // Resumed: a later interval moves forward again.
    let resumed = (k + 1..k + 1 + RESUME_WITHIN)
        .any(|j| motion_over(record, j, context.tolerance) == Some(Motion::Forward));
    if resumed {
        Verdict::Pass
    } else {
        Verdict::Fail(format!(
            "the plant did not resume within {RESUME_WITHIN} intervals after the APPLY answering {}",
            k + 1
        ))
    }
}

/// Realtime: u = 0 within 2δ of the last fresh command.
pub fn watchdog(record: &Record, context: &Context) -> Verdict {
    if context.announcement.lockstep() {
        return Verdict::NotApplicable(
            "lockstep: the plant waits for its answer (checked by 'stale and future commands')"
                .into(),
        );
    }
    // The last answer is to SILENCE.start − 1: fresh for intervals
    // SILENCE.start − 1 and SILENCE.start, not after.
    let first_stopped = SILENCE.start + 1;
    for k in first_stopped..SILENCE.end {
        let Some(next) = sample(record, k + 1) else {
            return missing(k + 1);
        };
        if let Some(u) = applied(record, k) {
            if u != [0.0, 0.0] {
                return Verdict::Fail(format!(
                    "ground truth: interval {k} held {u:?} with no command for {} intervals",
                    k + 1 - SILENCE.start
                ));
            }
        }
        if motion_over(record, k, context.tolerance) != Some(Motion::Still) {
            return Verdict::Fail(format!(
                "interval {k}: the state moved although the last command answers sample {} (more than 2δ before)",
                SILENCE.start - 1
            ));
        }
        if !next.has(state_flags::WATCHDOG) {
            return Verdict::Fail(format!("{}: no WATCHDOG flag", describe(next)));
        }
    }
    // Within RESUME_WITHIN samples: a loaded machine may delay the answer.
    let after: Vec<&StateSample> = (SILENCE.end + 1..SILENCE.end + 1 + RESUME_WITHIN)
        .filter_map(|k| sample(record, k))
        .collect();
    if after.iter().any(|s| !s.has(state_flags::WATCHDOG)) {
        Verdict::Pass
    } else {
        let flags: Vec<String> = after
            .iter()
            .map(|s| format!("{}: {:#x}", s.sequence, s.flags))
            .collect();
        Verdict::Fail(format!(
            "WATCHDOG not cleared within {RESUME_WITHIN} samples after the command answering {} (flags {})",
            SILENCE.end,
            flags.join(", ")
        ))
    }
}

/// The time-limit sample is FINAL and the last.
pub fn final_sample(record: &Record, context: &Context) -> Verdict {
    let k = context.announcement.final_sequence();
    let Some(answered) = record.final_answered else {
        return match sample(record, k) {
            Some(s) => Verdict::Fail(format!("{} is not flagged FINAL", describe(s))),
            None => Verdict::Fail(format!("no FINAL sample (the time limit is sample {k})")),
        };
    };
    if answered != k {
        return Verdict::Fail(format!(
            "FINAL at sample {answered}, the time limit is sample {k}"
        ));
    }
    if let Some(after) = record.after_final.first() {
        return Verdict::Fail(format!(
            "sample {after} published after the answer to the final sample {k}"
        ));
    }
    Verdict::Pass
}

/// The node is `mmpc/<run_id>/plant` and leaves cleanly at the end.
pub fn naming_and_shutdown(record: &Record, _context: &Context) -> Verdict {
    let named = naming(record);
    if named != Verdict::Pass {
        return named;
    }
    if record.final_answered.is_none() {
        return Verdict::Fail(
            "the run never reached its final sample, so the plant's shutdown was not seen".into(),
        );
    }
    match record.left_cleanly {
        Some(true) => Verdict::Pass,
        Some(false) => Verdict::Fail("the plant's node died without cleaning up".into()),
        None => Verdict::Fail(format!(
            "the plant's node was still there {:?} after the final sample",
            super::session::LEAVE_TIMEOUT
        )),
    }
}

/// The node name and pid part of [`naming_and_shutdown`].
fn naming(record: &Record) -> Verdict {
    if record.plant_pids.is_empty() {
        return Verdict::Fail(
            "no iceoryx2 node named mmpc/<run_id>/plant while samples flowed (liveness and restarts cannot see this plant)"
                .into(),
        );
    }
    if let Some(report) = &record.report {
        if !record.plant_pids.contains(&report.pid) {
            return Verdict::Fail(format!(
                "the plant node's pid {:?} is not the report's pid {}",
                record.plant_pids, report.pid
            ));
        }
    }
    Verdict::Pass
}

#[cfg(test)]
mod tests {
    use super::*;
    use shared::scenario::{ClockMode, Scenario};

    fn context(announcement: &ScenarioAnnouncement) -> Context<'_> {
        Context {
            announcement,
            params: UnicycleParams::default(),
            tolerance: 1e-9,
        }
    }

    fn at(k: u64, delta: f64, state: [f64; 3], flags: u32) -> StateSample {
        StateSample::new(k, k as f64 * delta, &state, flags).unwrap()
    }

    #[test]
    fn motion_tells_held_commands_apart() {
        let a = at(0, 0.1, [0.0, 0.0, 0.5], 0);
        let fwd = at(1, 0.1, [0.5f64.cos() * 0.06, 0.5f64.sin() * 0.06, 0.5], 0);
        let back = at(1, 0.1, [-0.5f64.cos() * 0.06, -0.5f64.sin() * 0.06, 0.5], 0);
        let turn = at(1, 0.1, [0.0, 0.0, 0.6], 0);
        assert_eq!(motion(&a, &a, 1e-9), Motion::Still);
        assert_eq!(motion(&a, &fwd, 1e-9), Motion::Forward);
        assert_eq!(motion(&a, &back, 1e-9), Motion::Other);
        assert_eq!(motion(&a, &turn, 1e-9), Motion::Other);
    }

    #[test]
    fn flags_are_evaluated_with_the_model() {
        let announcement = ScenarioAnnouncement::from_scenario(&Scenario {
            run_id: "r".into(),
            mode: ClockMode::Realtime,
            ..Scenario::default()
        });
        let d = announcement.delta_s;
        let mut record = Record::default();
        record.samples.push(at(0, d, [0.5, 0.3, 0.0], 0));
        assert_eq!(flags(&record, &context(&announcement)), Verdict::Pass);
        record.samples.push(at(
            1,
            d,
            [0.5, 0.3, 0.0],
            state_flags::IN_TARGET | state_flags::FINAL,
        ));
        assert!(
            matches!(flags(&record, &context(&announcement)), Verdict::Fail(t) if t.contains("IN_TARGET, but x ∉ Θ"))
        );
        record.samples[1] = at(1, d, [0.05, 0.0, 0.1], 0);
        assert!(
            matches!(flags(&record, &context(&announcement)), Verdict::Fail(t) if t.contains("no IN_TARGET"))
        );
        record.samples[1] = at(
            1,
            d,
            [0.05, 0.0, 0.1],
            state_flags::IN_TARGET | state_flags::FINAL,
        );
        assert_eq!(flags(&record, &context(&announcement)), Verdict::Pass);
        record.samples[1] = at(1, d, [0.5, 0.3, 0.0], state_flags::LOCKSTEP);
        assert!(
            matches!(flags(&record, &context(&announcement)), Verdict::Fail(t) if t.contains("LOCKSTEP"))
        );
    }

    #[test]
    fn sequence_gaps_need_a_measurement_lost_event() {
        let announcement = ScenarioAnnouncement::from_scenario(&Scenario::default());
        let d = announcement.delta_s;
        let mut record = Record {
            samples: vec![at(0, d, [0.5; 3], 0), at(2, d, [0.5; 3], 0)],
            ..Record::default()
        };
        assert!(
            matches!(sequence_and_time(&record, &context(&announcement)), Verdict::Fail(t) if t.contains("sample 1 missing"))
        );
        record.events.push(shared::contract::Event::new(
            shared::contract::EventSource::Plant,
            shared::contract::EventLevel::Warn,
            EventCode::MeasurementLost,
            d,
            1,
            "lost",
        ));
        assert_eq!(
            sequence_and_time(&record, &context(&announcement)),
            Verdict::Pass
        );
        record.samples[1].time_s = 2.0 * 0.03;
        assert!(
            matches!(sequence_and_time(&record, &context(&announcement)), Verdict::Fail(t) if t.contains("time_s"))
        );
    }
}
