//! Comparing a new command with the recorded one for the same sample.
//!
//! Two commands agree when their status (`apply`/`stop`), their stop reason
//! and their control dimension are equal and every control component
//! differs by at most the tolerance (default 0: bit-for-bit equal values,
//! as a lockstep run of the same controller on the same states gives). The
//! controls of this project are bang–bang, so a real change shows as a
//! difference of 1 or 2, never as rounding noise. A NaN component or a
//! dimension mismatch is an infinite difference.

use recorder::read::RecordedCommand;
use serde::Serialize;
use shared::contract::StateSample;

/// One sample where the new command differs from the recorded one.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Difference {
    /// Sample sequence number `k`.
    pub sequence: u64,
    /// Sample time `t_k`, seconds.
    pub time_s: f64,
    /// The recorded control.
    pub recorded_u: Vec<f64>,
    /// The new control.
    pub new_u: Vec<f64>,
    /// The recorded status (`apply`, or `stop` with its reason).
    pub recorded_status: String,
    /// The new status.
    pub new_status: String,
    /// Largest component difference `max_i |Δu_i|` (`null` in JSON when
    /// infinite: a dimension mismatch or NaN).
    pub max_abs_du: f64,
}

/// The running comparison of a replay.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Comparison {
    /// Largest `|Δu_i|` that still counts as equal.
    pub tolerance: f64,
    /// Commands compared.
    pub compared: u64,
    /// Commands that differ.
    pub differing: u64,
    /// Largest `max_i |Δu_i|` over all compared commands.
    pub max_abs_du: f64,
    /// The first differences, in replay order.
    pub first_differences: Vec<Difference>,
    #[serde(skip)]
    keep: usize,
}

/// `"apply"`, or `"stop (reason)"`.
fn status_text(command: &RecordedCommand) -> String {
    if command.reason.is_empty() {
        command.status.clone()
    } else {
        format!("{} ({})", command.status, command.reason)
    }
}

/// `max_i |a_i − b_i|`; infinite when the lengths differ or a value is NaN.
pub fn max_abs_difference(a: &[f64], b: &[f64]) -> f64 {
    if a.len() != b.len() {
        return f64::INFINITY;
    }
    a.iter().zip(b).fold(0.0, |worst: f64, (x, y)| {
        let d = (x - y).abs();
        if d.is_nan() {
            f64::INFINITY
        } else {
            worst.max(d)
        }
    })
}

impl Comparison {
    /// An empty comparison that keeps the first `keep` differences.
    pub fn new(tolerance: f64, keep: usize) -> Self {
        Self {
            tolerance,
            compared: 0,
            differing: 0,
            max_abs_du: 0.0,
            first_differences: Vec::with_capacity(keep),
            keep,
        }
    }

    /// Compares the answers to `sample`; `true` if they agree.
    pub fn add(
        &mut self,
        sample: &StateSample,
        recorded: &RecordedCommand,
        new: &RecordedCommand,
    ) -> bool {
        self.compared += 1;
        let du = max_abs_difference(&recorded.control, &new.control);
        self.max_abs_du = self.max_abs_du.max(du);
        let agree =
            recorded.status == new.status && recorded.reason == new.reason && du <= self.tolerance;
        if !agree {
            self.differing += 1;
            if self.first_differences.len() < self.keep {
                self.first_differences.push(Difference {
                    sequence: sample.sequence,
                    time_s: sample.time_s,
                    recorded_u: recorded.control.clone(),
                    new_u: new.control.clone(),
                    recorded_status: status_text(recorded),
                    new_status: status_text(new),
                    max_abs_du: du,
                });
            }
        }
        agree
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn command(control: &[f64], status: &str, reason: &str) -> RecordedCommand {
        RecordedCommand {
            command_sequence: 0,
            answers_sequence: 0,
            control: control.to_vec(),
            status: status.to_string(),
            reason: reason.to_string(),
        }
    }

    fn sample(k: u64) -> StateSample {
        StateSample::new(k, k as f64, &[0.0, 0.0, 0.0], 0).expect("fits")
    }

    #[test]
    fn equal_commands_agree_and_any_change_is_a_difference() {
        let mut c = Comparison::new(0.0, 2);
        let apply = command(&[1.0, -1.0], "apply", "");
        assert!(c.add(&sample(0), &apply, &apply.clone()));
        // A control change, a status change, a reason change, a dimension change.
        assert!(!c.add(&sample(1), &apply, &command(&[1.0, 1.0], "apply", "")));
        let stop = command(&[0.0, 0.0], "stop", "target_reached");
        assert!(!c.add(&sample(2), &stop, &command(&[0.0, 0.0], "apply", "")));
        assert!(!c.add(
            &sample(3),
            &stop,
            &command(&[0.0, 0.0], "stop", "time_limit")
        ));
        assert!(!c.add(&sample(4), &apply, &command(&[1.0], "apply", "")));
        assert_eq!((c.compared, c.differing), (5, 4));
        assert_eq!(c.first_differences.len(), 2, "keeps only the first two");
        assert_eq!(c.first_differences[0].sequence, 1);
        assert_eq!(c.first_differences[0].max_abs_du, 2.0);
        assert_eq!(c.first_differences[1].new_status, "apply");
        assert_eq!(
            c.first_differences[1].recorded_status,
            "stop (target_reached)"
        );
        assert_eq!(c.max_abs_du, f64::INFINITY);
    }

    #[test]
    fn the_tolerance_bounds_the_component_difference() {
        let mut c = Comparison::new(0.25, 10);
        let a = command(&[0.5, 0.5], "apply", "");
        assert!(c.add(&sample(0), &a, &command(&[0.75, 0.5], "apply", "")));
        assert!(!c.add(&sample(1), &a, &command(&[0.5, 0.8], "apply", "")));
        assert!(!c.add(&sample(2), &a, &command(&[f64::NAN, 0.5], "apply", "")));
        assert_eq!(c.differing, 2);
    }
}
