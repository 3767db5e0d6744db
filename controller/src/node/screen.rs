//! Screening of incoming state samples: the checks a sample must pass
//! before the policy sees it, each failure a named [`Rejection`] with its
//! [`EventCode`].
//!
//! Order matters: the dimension first (nothing else can be read without
//! it), then the sequence number (a repeated or out-of-order sample is
//! rejected whatever it holds, and does not move the tracker), then the
//! values. A sample with a new sequence number moves the tracker even if
//! its values are bad, so the next good sample is accepted.

use shared::contract::{state_flags, EventCode, StateSample};
use shared::model::Model;
use shared::unicycle::Unicycle;

/// Why a sample was not decided.
#[derive(Debug, Clone, PartialEq)]
pub enum Rejection {
    /// `state_dim` is not the model's.
    WrongDimension(u32),
    /// The sequence number equals the last accepted one.
    Repeated(u64),
    /// The sequence number is lower than the last accepted one.
    OutOfOrder {
        /// The sample's.
        sequence: u64,
        /// The last accepted.
        last: u64,
    },
    /// A component is NaN or infinite.
    NotFinite {
        /// Which component.
        index: usize,
        /// Its value.
        value: f64,
    },
    /// The state is outside `X`.
    OutsideX,
    /// The plant flagged the sample `FINAL` (Θ reached, X left, t_max).
    Final(u32),
    /// The policy failed on the sample.
    Policy(String),
}

impl Rejection {
    /// The event code of this rejection.
    pub fn code(&self) -> EventCode {
        match self {
            Self::WrongDimension(_) => EventCode::SampleWrongDimension,
            Self::Repeated(_) => EventCode::SampleRepeated,
            Self::OutOfOrder { .. } => EventCode::SampleOutOfOrder,
            Self::NotFinite { .. } => EventCode::SampleNotFinite,
            Self::OutsideX => EventCode::SampleOutsideX,
            Self::Final(flags) if flags & state_flags::IN_TARGET != 0 => EventCode::TargetReached,
            Self::Final(flags) if flags & state_flags::LEFT_X != 0 => {
                EventCode::LeftStateConstraint
            }
            Self::Final(_) => EventCode::TimeLimit,
            Self::Policy(_) => EventCode::PolicyFailed,
        }
    }

    /// The sample ended the run (not an error).
    pub fn is_final(&self) -> bool {
        matches!(self, Self::Final(_))
    }
}

impl std::fmt::Display for Rejection {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let name = self.code().name();
        match self {
            Self::WrongDimension(dim) => write!(f, "{name}: state_dim = {dim}, expected 3"),
            Self::Repeated(seq) => write!(f, "{name}: sequence {seq} already seen"),
            Self::OutOfOrder { sequence, last } => {
                write!(f, "{name}: sequence {sequence} after {last}")
            }
            Self::NotFinite { index, value } => write!(f, "{name}: state[{index}] = {value}"),
            Self::OutsideX => write!(f, "{name}: the state is outside X"),
            Self::Final(flags) => write!(f, "{name}: final sample (flags {flags:#x})"),
            Self::Policy(text) => write!(f, "{name}: {text}"),
        }
    }
}

/// The last accepted sequence number.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct SequenceTracker {
    last: Option<u64>,
}

impl SequenceTracker {
    /// The last sequence number that passed the order check.
    pub fn last(&self) -> Option<u64> {
        self.last
    }
}

/// Checks a sample; `Ok` means the policy may decide on it.
pub fn screen(
    sample: &StateSample,
    tracker: &mut SequenceTracker,
    model: &Unicycle,
) -> Result<(), Rejection> {
    if sample.state_dim != 3 {
        return Err(Rejection::WrongDimension(sample.state_dim));
    }
    match tracker.last {
        Some(last) if sample.sequence == last => return Err(Rejection::Repeated(last)),
        Some(last) if sample.sequence < last => {
            return Err(Rejection::OutOfOrder {
                sequence: sample.sequence,
                last,
            })
        }
        _ => tracker.last = Some(sample.sequence),
    }
    if let Some((index, &value)) = sample
        .state()
        .iter()
        .enumerate()
        .find(|(_, v)| !v.is_finite())
    {
        return Err(Rejection::NotFinite { index, value });
    }
    if sample.has(state_flags::FINAL) {
        return Err(Rejection::Final(sample.flags));
    }
    let x = Unicycle::state(sample.state[0], sample.state[1], sample.state[2]);
    if !model.satisfies_state_constraint(&x) {
        return Err(Rejection::OutsideX);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use shared::unicycle::UnicycleParams;

    fn model() -> Unicycle {
        Unicycle::new(UnicycleParams::default()).unwrap()
    }

    fn sample(sequence: u64, state: [f64; 3]) -> StateSample {
        StateSample::new(sequence, 0.0, &state, 0).unwrap()
    }

    #[test]
    fn accepts_increasing_good_samples() {
        let mut t = SequenceTracker::default();
        assert_eq!(
            screen(&sample(0, [0.5, 0.0, 0.0]), &mut t, &model()),
            Ok(())
        );
        assert_eq!(
            screen(&sample(2, [0.5, 0.0, 0.0]), &mut t, &model()),
            Ok(())
        );
        assert_eq!(t.last(), Some(2));
    }

    #[test]
    fn each_bad_sample_gets_its_named_code() {
        let m = model();
        let mut t = SequenceTracker::default();
        screen(&sample(5, [0.5, 0.0, 0.0]), &mut t, &m).unwrap();
        let cases = [
            (sample(5, [0.5, 0.0, 0.0]), EventCode::SampleRepeated),
            (sample(4, [0.5, 0.0, 0.0]), EventCode::SampleOutOfOrder),
            (sample(6, [f64::NAN, 0.0, 0.0]), EventCode::SampleNotFinite),
            (
                sample(7, [0.0, f64::INFINITY, 0.0]),
                EventCode::SampleNotFinite,
            ),
            (sample(8, [3.0, 0.0, 0.0]), EventCode::SampleOutsideX),
            (sample(9, [1e308, 1e308, 0.0]), EventCode::SampleOutsideX),
        ];
        for (s, code) in cases {
            assert_eq!(screen(&s, &mut t, &m).unwrap_err().code(), code, "{s:?}");
        }
        let mut wrong_dim = sample(10, [0.0; 3]);
        wrong_dim.state_dim = 9;
        assert_eq!(
            screen(&wrong_dim, &mut t, &m).unwrap_err().code(),
            EventCode::SampleWrongDimension
        );
        // A bad value with a new number still moves the tracker on.
        assert_eq!(t.last(), Some(9));
        assert_eq!(
            screen(&sample(11, [f64::MIN_POSITIVE / 2.0, 0.0, 0.0]), &mut t, &m),
            Ok(())
        );
    }

    #[test]
    fn final_samples_end_the_run_without_counting_as_errors() {
        let mut t = SequenceTracker::default();
        let mut s = sample(0, [0.0, 0.0, 0.0]);
        s.flags = state_flags::FINAL | state_flags::IN_TARGET;
        let rejection = screen(&s, &mut t, &model()).unwrap_err();
        assert!(rejection.is_final());
        assert_eq!(rejection.code(), EventCode::TargetReached);
    }
}
