//! Screening of incoming state samples: the checks a sample must pass
//! before the policy sees it, each failure a named [`Rejection`] with its
//! [`EventCode`].
//!
//! Order matters: the dimension first (nothing else can be read without
//! it), then the sequence number (a repeated or out-of-order sample is
//! rejected whatever it holds, and does not move the tracker), then the
//! values. A sample with a new sequence number moves the tracker even if
//! its values are bad, so a later copy of it is still reported as
//! `sample_repeated` and the next good sample is accepted.
//!
//! Policy decisions (also in `docs/bad-input.md`), and why:
//!
//! * **Jumps forward are accepted.** A realtime controller may miss samples
//!   (it decides for the newest one queued), so only "not greater than the
//!   last" is an error. A sequence number that *wraps* (a plant restarting
//!   at 0, or a counter overflow) is therefore out of order until the
//!   tracker is [`SequenceTracker::reset`] — stopping is the safe reading of
//!   a sample stream that goes backwards.
//! * **`u64::MAX` is reserved.** Events use it for "no sample", and a
//!   tracker at `u64::MAX` could never accept another sample, so a single
//!   corrupted number would stop the controller for good. Such a sample is
//!   rejected as `sample_out_of_order` and does not move the tracker.
//! * **`time_s` must be finite.** It is echoed into diagnostics and events
//!   and is the plant clock the recorder orders by; NaN/±∞ is
//!   `sample_not_finite` like a state component.
//! * **Subnormal numbers are accepted.** They are finite, exact and below
//!   any physical resolution of the state; the model handles them like
//!   zero, so rejecting them would only stop a robot standing at the origin.
//! * **Unknown flag bits are ignored** (a later plant may add flags without
//!   a layout change); only `FINAL` changes how a sample is answered, and a
//!   `FINAL` without `IN_TARGET`/`LEFT_X` is read as the time limit.

use shared::contract::{state_flags, EventCode, StateSample};
use shared::model::{BangBangDesign, State};

/// Why a sample was not decided.
#[derive(Debug, Clone, PartialEq)]
pub enum Rejection {
    /// `state_dim` is not the model's.
    WrongDimension {
        /// The sample's `state_dim`.
        given: u32,
        /// The model's `n`.
        expected: usize,
    },
    /// The sequence number equals the last accepted one.
    Repeated(u64),
    /// The sequence number is lower than the last accepted one.
    OutOfOrder {
        /// The sample's.
        sequence: u64,
        /// The last accepted.
        last: u64,
    },
    /// The sequence number is `u64::MAX`, reserved for "no sample".
    ReservedSequence,
    /// `time_s` is NaN or infinite.
    TimeNotFinite(f64),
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
    /// The `LOCKSTEP` flag contradicts the announced mode.
    ModeMismatch {
        /// Whether the sample carried `LOCKSTEP`.
        lockstep_flag: bool,
    },
    /// `time_s` is not `sequence · δ`.
    DeltaMismatch {
        /// The sample's.
        time_s: f64,
        /// `sequence · δ`.
        expected: f64,
    },
    /// `IN_TARGET` is set but the state is not in Θ.
    TargetClaim,
    /// `LEFT_X` is set but the state is too far inside X to have left it
    /// in the previous interval.
    LeftXClaim,
    /// `TIME_LIMIT` is set before the time-limit sample.
    TimeLimitClaim {
        /// The time-limit sample, `⌈t_max / δ⌉`.
        final_sequence: u64,
    },
    /// The run was refused (a contract mismatch); every sample is stopped.
    Refused(EventCode),
    /// Another publisher's sample took the place of this pending one.
    Superseded {
        /// The sequence number that took its place.
        by: u64,
    },
}

impl Rejection {
    /// The event code of this rejection.
    pub fn code(&self) -> EventCode {
        match self {
            Self::WrongDimension { .. } => EventCode::SampleWrongDimension,
            Self::Repeated(_) => EventCode::SampleRepeated,
            Self::OutOfOrder { .. } | Self::ReservedSequence => EventCode::SampleOutOfOrder,
            Self::TimeNotFinite(_) | Self::NotFinite { .. } => EventCode::SampleNotFinite,
            Self::OutsideX => EventCode::SampleOutsideX,
            Self::Final(flags) if flags & state_flags::IN_TARGET != 0 => EventCode::TargetReached,
            Self::Final(flags) if flags & state_flags::LEFT_X != 0 => {
                EventCode::LeftStateConstraint
            }
            Self::Final(_) => EventCode::TimeLimit,
            Self::Policy(_) => EventCode::PolicyFailed,
            Self::ModeMismatch { .. } => EventCode::ModeMismatch,
            Self::DeltaMismatch { .. } => EventCode::DeltaMismatch,
            Self::TargetClaim => EventCode::TargetClaimMismatch,
            Self::LeftXClaim => EventCode::LeftXClaimMismatch,
            Self::TimeLimitClaim { .. } => EventCode::TimeLimitClaimMismatch,
            Self::Refused(code) => *code,
            Self::Superseded { .. } => EventCode::PeerAppeared,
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
            Self::WrongDimension { given, expected } => {
                write!(f, "{name}: state_dim = {given}, expected {expected}")
            }
            Self::Repeated(seq) => write!(f, "{name}: sequence {seq} already seen"),
            Self::OutOfOrder { sequence, last } => {
                write!(f, "{name}: sequence {sequence} after {last}")
            }
            Self::ReservedSequence => {
                write!(f, "{name}: sequence {} is reserved", u64::MAX)
            }
            Self::TimeNotFinite(value) => write!(f, "{name}: time_s = {value}"),
            Self::NotFinite { index, value } => write!(f, "{name}: state[{index}] = {value}"),
            Self::OutsideX => write!(f, "{name}: the state is outside X"),
            Self::Final(flags) => write!(f, "{name}: final sample (flags {flags:#x})"),
            Self::Policy(text) => write!(f, "{name}: {text}"),
            Self::ModeMismatch { lockstep_flag: true } => write!(
                f,
                "{name}: the sample is flagged LOCKSTEP but the run is realtime"
            ),
            Self::ModeMismatch { lockstep_flag: false } => write!(
                f,
                "{name}: the sample is not flagged LOCKSTEP but the run is lockstep"
            ),
            Self::DeltaMismatch { time_s, expected } => write!(
                f,
                "{name}: time_s = {time_s} s, but sequence · δ = {expected} s (the plant samples with another δ)"
            ),
            Self::TargetClaim => write!(
                f,
                "{name}: flagged IN_TARGET, but the state is not in Θ (‖(x, y)‖ ≤ ε1 and |θ| ≤ ε2)"
            ),
            Self::LeftXClaim => write!(
                f,
                "{name}: flagged LEFT_X, but the state is farther inside X (‖(x, y)‖ ≤ R) than the plant moves in one interval"
            ),
            Self::TimeLimitClaim { final_sequence } => write!(
                f,
                "{name}: flagged TIME_LIMIT, but t_max is reached only at sample {final_sequence} (⌈t_max / δ⌉)"
            ),
            Self::Refused(code) => write!(
                f,
                "the run was refused ({}): every sample is answered with a stop",
                code.name()
            ),
            Self::Superseded { by } => write!(
                f,
                "{name}: another publisher's sample {by} arrived while this one was pending"
            ),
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

    /// Forgets the last sequence number, so that the next sample is
    /// accepted whatever its number (for a new plant instance, which starts
    /// again at 0).
    pub fn reset(&mut self) {
        self.last = None;
    }
}

/// Checks a sample; `Ok` means the policy may decide on it.
pub fn screen<D, const N: usize, const M: usize, const P: usize>(
    sample: &StateSample,
    tracker: &mut SequenceTracker,
    model: &D,
) -> Result<(), Rejection>
where
    D: BangBangDesign<N, M, P>,
{
    if sample.state_dim as usize != N {
        return Err(Rejection::WrongDimension {
            given: sample.state_dim,
            expected: N,
        });
    }
    if sample.sequence == u64::MAX {
        return Err(Rejection::ReservedSequence);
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
    if !sample.time_s.is_finite() {
        return Err(Rejection::TimeNotFinite(sample.time_s));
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
    let x = state_of(model, sample);
    if !model.satisfies_state_constraint(&x) {
        return Err(Rejection::OutsideX);
    }
    Ok(())
}

/// The sample's state as the model's `x` (normalised, e.g. θ wrapped);
/// the caller has checked `state_dim == N`.
pub fn state_of<D, const N: usize, const M: usize, const P: usize>(
    model: &D,
    sample: &StateSample,
) -> State<N>
where
    D: BangBangDesign<N, M, P>,
{
    model.normalize_state(&State::<N>::from_fn(|i, _| sample.state[i]))
}

#[cfg(test)]
mod tests {
    use super::*;
    use shared::unicycle::{Unicycle, UnicycleParams};

    fn model() -> Unicycle {
        Unicycle::new(UnicycleParams::default()).unwrap()
    }

    fn sample(sequence: u64, state: [f64; 3]) -> StateSample {
        StateSample::new(sequence, 0.0, &state, 0).unwrap()
    }

    const GOOD: [f64; 3] = [0.5, 0.0, 0.0];

    /// Screens `s` after a tracker that has accepted sample 5.
    fn after_five(s: &StateSample) -> (Result<(), Rejection>, Option<u64>) {
        let mut t = SequenceTracker::default();
        screen(&sample(5, GOOD), &mut t, &model()).unwrap();
        (screen(s, &mut t, &model()), t.last())
    }

    #[test]
    fn accepts_increasing_good_samples_and_jumps_forward() {
        let mut t = SequenceTracker::default();
        for k in [0, 1, 2, 1000, 1 << 40] {
            assert_eq!(screen(&sample(k, GOOD), &mut t, &model()), Ok(()), "{k}");
        }
        assert_eq!(t.last(), Some(1 << 40));
    }

    /// One case per check: each breaks exactly that rule, so removing the
    /// check turns its case into `Ok` (or another code) and fails here.
    #[test]
    fn each_bad_sample_gets_its_named_code() {
        let mut wrong_dim = sample(6, GOOD);
        wrong_dim.state_dim = 9;
        let mut zero_dim = sample(6, GOOD);
        zero_dim.state_dim = 0;
        let mut nan_time = sample(6, GOOD);
        nan_time.time_s = f64::NAN;
        let mut inf_time = sample(6, GOOD);
        inf_time.time_s = f64::NEG_INFINITY;
        let cases = [
            (sample(5, GOOD), EventCode::SampleRepeated),
            (sample(4, GOOD), EventCode::SampleOutOfOrder),
            (sample(0, GOOD), EventCode::SampleOutOfOrder),
            (sample(u64::MAX, GOOD), EventCode::SampleOutOfOrder),
            (wrong_dim, EventCode::SampleWrongDimension),
            (zero_dim, EventCode::SampleWrongDimension),
            (nan_time, EventCode::SampleNotFinite),
            (inf_time, EventCode::SampleNotFinite),
            (sample(6, [f64::NAN, 0.0, 0.0]), EventCode::SampleNotFinite),
            (
                sample(6, [0.0, f64::INFINITY, 0.0]),
                EventCode::SampleNotFinite,
            ),
            (
                sample(6, [0.0, 0.0, -f64::INFINITY]),
                EventCode::SampleNotFinite,
            ),
            (sample(6, [1.0001, 0.0, 0.0]), EventCode::SampleOutsideX),
            (sample(6, [0.0, -3.0, 0.0]), EventCode::SampleOutsideX),
            (sample(6, [1e308, 1e308, 0.0]), EventCode::SampleOutsideX),
            (sample(6, [f64::MAX, 0.0, 0.0]), EventCode::SampleOutsideX),
        ];
        for (s, code) in cases {
            let (result, _) = after_five(&s);
            assert_eq!(result.unwrap_err().code(), code, "{s:?}");
        }
    }

    #[test]
    fn rejections_move_the_tracker_only_for_a_new_valid_number() {
        let nan = sample(6, [f64::NAN, 0.0, 0.0]);
        assert_eq!(after_five(&nan).1, Some(6), "a new number moves it");
        assert_eq!(after_five(&sample(4, GOOD)).1, Some(5));
        assert_eq!(after_five(&sample(u64::MAX, GOOD)).1, Some(5));
        let mut wrong_dim = sample(9, GOOD);
        wrong_dim.state_dim = 2;
        assert_eq!(after_five(&wrong_dim).1, Some(5));
        // So a copy of a rejected sample is reported as repeated...
        let mut t = SequenceTracker::default();
        let m = model();
        assert!(screen(&nan, &mut t, &m).is_err());
        assert_eq!(
            screen(&sample(6, GOOD), &mut t, &m).unwrap_err().code(),
            EventCode::SampleRepeated
        );
        // ...and the next good one is accepted.
        assert_eq!(screen(&sample(7, GOOD), &mut t, &m), Ok(()));
    }

    #[test]
    fn a_wrapped_sequence_is_out_of_order_until_reset() {
        let m = model();
        let mut t = SequenceTracker::default();
        screen(&sample(u64::MAX - 1, GOOD), &mut t, &m).unwrap();
        assert_eq!(
            screen(&sample(0, GOOD), &mut t, &m).unwrap_err().code(),
            EventCode::SampleOutOfOrder
        );
        t.reset();
        assert_eq!(screen(&sample(0, GOOD), &mut t, &m), Ok(()));
    }

    #[test]
    fn subnormals_huge_angles_and_unknown_flags_are_accepted() {
        let tiny = f64::MIN_POSITIVE / 4.0;
        assert!(tiny > 0.0 && !tiny.is_normal());
        let mut unknown_flags = sample(6, GOOD);
        unknown_flags.flags = !(state_flags::FINAL);
        let mut subnormal_time = sample(6, GOOD);
        subnormal_time.time_s = tiny;
        for s in [
            sample(6, [tiny, -tiny, tiny]),
            sample(6, [0.5, 0.0, 1e300]),
            sample(6, [-0.0, -0.0, -0.0]),
            unknown_flags,
            subnormal_time,
        ] {
            assert_eq!(after_five(&s).0, Ok(()), "{s:?}");
        }
    }

    #[test]
    fn final_samples_end_the_run_without_counting_as_errors() {
        for (flags, code) in [
            (state_flags::IN_TARGET, EventCode::TargetReached),
            (state_flags::LEFT_X, EventCode::LeftStateConstraint),
            (state_flags::TIME_LIMIT, EventCode::TimeLimit),
            (0, EventCode::TimeLimit),
        ] {
            let mut s = sample(6, [0.0, 0.0, 0.0]);
            s.flags = state_flags::FINAL | flags;
            let rejection = after_five(&s).0.unwrap_err();
            assert!(rejection.is_final());
            assert_eq!(rejection.code(), code);
        }
    }

    #[test]
    fn every_rejection_text_names_its_code() {
        for r in [
            Rejection::WrongDimension {
                given: 7,
                expected: 3,
            },
            Rejection::ReservedSequence,
            Rejection::TimeNotFinite(f64::NAN),
            Rejection::OutOfOrder {
                sequence: 1,
                last: 2,
            },
        ] {
            assert!(r.to_string().starts_with(r.code().name()), "{r}");
        }
    }
}
