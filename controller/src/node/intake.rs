//! The controller's intake: which answer each received sample gets.
//!
//! The controller drains the state subscriber in batches; each sample is
//! [`Intake::offer`]ed, and at the end of the batch the newest accepted one
//! ([`Intake::take_pending`]) is decided. The rules, and why:
//!
//! * **No sample the plant may be waiting on is left unanswered.** A
//!   lockstep plant waits for the answer to the last sample it published,
//!   forever. So a sample is either answered now (a `STOP` with its
//!   [`Rejection`]), or becomes the pending one, or repeats a sequence
//!   number that already has (or is about to get) an answer. A pending
//!   sample is replaced only by a newer sample of the *same* publisher (the
//!   realtime "decide for the newest" skip); one from another publisher
//!   gets a `STOP` first (`Superseded`). The property test at the bottom
//!   checks this over random sample streams.
//! * **A restart is a lower or equal sequence number from a new publisher
//!   of a new plant node.** The old rule (any backwards number
//!   while a new plant node had just appeared) took a stale copy of sample
//!   9 from the *same* plant, in its first ~200 ms, for a restart, decided
//!   it and dropped the pending sample 10, which the lockstep plant then
//!   waited for forever. iceoryx2 names the publisher of every sample, so
//!   the old plant's stale copy can no longer pass for the new plant.
//! * **Only one command per sequence number.** A repeated sample gets an
//!   event, not a second (`STOP`) command: the first answer is the one the
//!   plant acts on (see `docs/plant-contract.md`, "Which command counts").
//! * **The scenario is checked on every sample** once it is known
//!   ([`Intake::expect`]): `time_s = k δ`, the `LOCKSTEP` flag against the
//!   mode, `IN_TARGET` only inside Θ. The first contradiction refuses the
//!   run: that sample and every later one is answered with a `STOP`.

use super::screen::{screen, state_of, Rejection, SequenceTracker};
use shared::contract::{state_flags, EventCode, ScenarioAnnouncement, StateSample};
use shared::model::BangBangDesign;
use shared::unicycle::{Unicycle, CONTROL_DIM, DISTURBANCE_DIM, STATE_DIM};

/// The publisher a sample came from (iceoryx2's unique publisher id).
pub type Origin = u128;

/// What the controller must do for a sample, besides keeping it pending.
#[derive(Debug, Clone, PartialEq)]
pub enum Action {
    /// Answer `sample` with a `STOP` (reason: the rejection's code) and an
    /// event of that code.
    Stop(StateSample, Rejection),
    /// An event only: the sample repeats an answered sequence number.
    Note(StateSample, Rejection),
    /// The sequence number jumped from `from` to `to`: the plant did not
    /// publish the samples between (a warn event `sample_gap`).
    Gap {
        /// The last accepted sequence number.
        from: u64,
        /// The new one.
        to: u64,
        /// Its time, s.
        time_s: f64,
    },
}

/// The intake state of one controller.
#[derive(Debug, Clone)]
pub struct Intake<
    D = Unicycle,
    const N: usize = STATE_DIM,
    const M: usize = CONTROL_DIM,
    const P: usize = DISTURBANCE_DIM,
> {
    model: D,
    tracker: SequenceTracker,
    origin: Option<Origin>,
    /// The newest accepted sample, its publisher, and whether another
    /// publisher repeated it (and so waits for its answer too).
    pending: Option<(StateSample, Origin, bool)>,
    expect: Option<ScenarioAnnouncement>,
    refused: Option<EventCode>,
}

impl<D, const N: usize, const M: usize, const P: usize> Intake<D, N, M, P>
where
    D: BangBangDesign<N, M, P>,
{
    /// The model samples are checked against.
    pub fn model(&self) -> &D {
        &self.model
    }

    /// A fresh intake for `model`.
    pub fn new(model: D) -> Self {
        Self {
            model,
            tracker: SequenceTracker::default(),
            origin: None,
            pending: None,
            expect: None,
            refused: None,
        }
    }

    /// From now on every sample is checked against `announcement`.
    pub fn expect(&mut self, announcement: ScenarioAnnouncement) {
        self.expect = Some(announcement);
    }

    /// Refuses the run (a handshake mismatch): every later sample is
    /// answered with a `STOP` of reason `code`.
    pub fn refuse(&mut self, code: EventCode) {
        self.refused.get_or_insert(code);
    }

    /// The code the run was refused with, if it was.
    pub fn refused(&self) -> Option<EventCode> {
        self.refused
    }

    /// The last sequence number that passed the order check.
    pub fn last(&self) -> Option<u64> {
        self.tracker.last()
    }

    /// The sequence number of the pending sample, if any.
    pub fn pending_sequence(&self) -> Option<u64> {
        self.pending.map(|(sample, _, _)| sample.sequence)
    }

    /// The sample to decide at the end of the batch (the newest accepted).
    pub fn take_pending(&mut self) -> Option<StateSample> {
        self.pending.take().map(|(sample, _, _)| sample)
    }

    /// Offers one received sample. `plant_appeared` is asked only when the
    /// sample goes backwards from a new publisher: whether a new plant node
    /// has appeared (liveness). `act` receives what to do now.
    pub fn offer(
        &mut self,
        sample: StateSample,
        origin: Origin,
        plant_appeared: &mut dyn FnMut() -> bool,
        act: &mut dyn FnMut(Action),
    ) {
        let previous = self.tracker.last();
        let mut restart = false;
        let mut verdict = screen(&sample, &mut self.tracker, &self.model);
        if matches!(
            verdict,
            Err(Rejection::OutOfOrder { .. } | Rejection::Repeated(_))
        ) && self.origin != Some(origin)
            && plant_appeared()
        {
            // A restarted plant: its samples count from 0 again.
            self.tracker.reset();
            restart = true;
            verdict = screen(&sample, &mut self.tracker, &self.model);
        }
        let moved = restart || self.tracker.last() != previous;
        if let (true, false, Some(from), Some(to)) = (moved, restart, previous, self.tracker.last())
        {
            if to > from.saturating_add(1) && self.origin == Some(origin) {
                act(Action::Gap {
                    from,
                    to,
                    time_s: sample.time_s,
                });
            }
        }
        if moved {
            self.origin = Some(origin);
        }
        let verdict = match verdict {
            Ok(()) | Err(Rejection::Final(_)) => self.check_claims(&sample).and(verdict),
            other => other,
        };
        let verdict = match (verdict, self.refused) {
            (Err(rejection), _) if !moved => Err(rejection),
            (_, Some(code)) => Err(Rejection::Refused(code)),
            (verdict, None) => verdict,
        };
        match verdict {
            Ok(()) => {
                if let Some((old, old_origin, others_wait)) =
                    self.pending.replace((sample, origin, false))
                {
                    if old_origin != origin || others_wait {
                        act(Action::Stop(
                            old,
                            Rejection::Superseded {
                                by: sample.sequence,
                            },
                        ));
                    }
                }
            }
            Err(rejection @ Rejection::Repeated(_)) => {
                if let Some((pending, pending_origin, others_wait)) = &mut self.pending {
                    *others_wait |=
                        pending.sequence == sample.sequence && *pending_origin != origin;
                }
                act(Action::Note(sample, rejection))
            }
            Err(rejection) => {
                if rejection.code().is_contract_mismatch() {
                    self.refuse(rejection.code());
                }
                act(Action::Stop(sample, rejection));
            }
        }
    }

    /// The checks against the announced scenario (none before it is known).
    fn check_claims(&self, sample: &StateSample) -> Result<(), Rejection> {
        let Some(expect) = &self.expect else {
            return Ok(());
        };
        let lockstep_flag = sample.has(state_flags::LOCKSTEP);
        if lockstep_flag != expect.lockstep() {
            return Err(Rejection::ModeMismatch { lockstep_flag });
        }
        if !expect.time_matches(sample.sequence, sample.time_s) {
            return Err(Rejection::DeltaMismatch {
                time_s: sample.time_s,
                expected: sample.sequence as f64 * expect.delta_s,
            });
        }
        if sample.has(state_flags::IN_TARGET) {
            let x = state_of(&self.model, sample);
            if !self.model.in_target(&x) {
                return Err(Rejection::TargetClaim);
            }
        }
        if sample.has(state_flags::LEFT_X) && !expect.left_x_claim_possible(sample.state()) {
            return Err(Rejection::LeftXClaim);
        }
        if sample.has(state_flags::TIME_LIMIT) && !expect.time_limit_claim_holds(sample.sequence) {
            return Err(Rejection::TimeLimitClaim {
                final_sequence: expect.final_sequence(),
            });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use shared::scenario::{ClockMode, Scenario};
    use shared::unicycle::UnicycleParams;
    use std::collections::{HashMap, HashSet};

    fn model() -> Unicycle {
        Unicycle::new(UnicycleParams::default()).unwrap()
    }

    fn announcement(mode: ClockMode) -> ScenarioAnnouncement {
        ScenarioAnnouncement::from_scenario(&Scenario {
            mode,
            ..Scenario::default()
        })
    }

    fn sample(k: u64, flags: u32) -> StateSample {
        let delta = announcement(ClockMode::Lockstep).delta_s;
        StateSample::new(k, k as f64 * delta, &[0.5, 0.0, 0.0], flags).unwrap()
    }

    /// Runs one batch; returns the sequence numbers answered (stops, then
    /// the decided one) and the actions.
    fn batch(
        intake: &mut Intake,
        samples: &[(u64, Origin)],
        appeared: bool,
    ) -> (Vec<u64>, Vec<Action>) {
        let mut answered = Vec::new();
        let mut actions = Vec::new();
        for &(k, origin) in samples {
            intake.offer(
                sample(k, state_flags::LOCKSTEP),
                origin,
                &mut || appeared,
                &mut |a| {
                    if let Action::Stop(s, _) = &a {
                        answered.push(s.sequence);
                    }
                    actions.push(a);
                },
            );
        }
        answered.extend(intake.take_pending().map(|s| s.sequence));
        (answered, actions)
    }

    /// The restart deadlock: in a plant's first ~200 ms (a new plant node
    /// has just appeared) a stale copy of sample 9 from the same plant
    /// followed sample 10; 9 was decided and 10 never answered.
    #[test]
    fn a_stale_copy_from_the_same_plant_is_not_a_restart() {
        let mut intake = Intake::new(model());
        batch(&mut intake, &[(9, 1)], true);
        let (answered, _) = batch(&mut intake, &[(10, 1), (9, 1)], true);
        assert!(answered.contains(&10), "sample 10 unanswered: {answered:?}");
        assert_eq!(intake.last(), Some(10));
    }

    #[test]
    fn a_new_publisher_of_a_new_plant_restarts_the_count() {
        let mut intake = Intake::new(model());
        batch(&mut intake, &[(0, 1), (1, 1), (2, 1)], false);
        let (answered, _) = batch(&mut intake, &[(0, 2)], true);
        assert_eq!(answered, vec![0]);
        // Without a new plant node it is out of order (and still answered).
        let mut intake = Intake::new(model());
        batch(&mut intake, &[(5, 1)], false);
        let (answered, actions) = batch(&mut intake, &[(0, 2)], false);
        assert_eq!(answered, vec![0]);
        assert!(matches!(
            &actions[0],
            Action::Stop(_, Rejection::OutOfOrder { .. })
        ));
    }

    #[test]
    fn a_repeated_sample_gets_no_second_command() {
        let mut intake = Intake::new(model());
        let (answered, actions) = batch(&mut intake, &[(4, 1), (4, 1)], false);
        assert_eq!(answered, vec![4], "one command, the decision");
        assert!(matches!(
            &actions[0],
            Action::Note(_, Rejection::Repeated(4))
        ));
    }

    #[test]
    fn a_jump_is_reported_as_a_gap() {
        let mut intake = Intake::new(model());
        batch(&mut intake, &[(9, 1)], false);
        let (_, actions) = batch(&mut intake, &[(71, 1)], false);
        assert!(matches!(
            actions[0],
            Action::Gap {
                from: 9,
                to: 71,
                ..
            }
        ));
        let (_, actions) = batch(&mut intake, &[(72, 1)], false);
        assert!(actions.is_empty());
    }

    #[test]
    fn claims_are_checked_against_the_scenario_and_refuse_the_run() {
        let cases = [
            // Realtime run, a lockstep plant.
            (
                ClockMode::Realtime,
                sample(3, state_flags::LOCKSTEP),
                EventCode::ModeMismatch,
            ),
            // δ = 0.03 instead of the announced one.
            (
                ClockMode::Lockstep,
                StateSample::new(3, 0.09, &[0.5, 0.0, 0.0], state_flags::LOCKSTEP).unwrap(),
                EventCode::DeltaMismatch,
            ),
            // IN_TARGET | FINAL at θ = −0.6 (outside Θ's |θ| ≤ 0.25).
            (
                ClockMode::Lockstep,
                {
                    let mut s = sample(3, 0);
                    s.state[..3].copy_from_slice(&[0.0, 0.0, -0.6]);
                    s.flags = state_flags::LOCKSTEP | state_flags::IN_TARGET | state_flags::FINAL;
                    s
                },
                EventCode::TargetClaimMismatch,
            ),
            // LEFT_X | FINAL at ‖p‖ = 0.5, far inside X (R = 1).
            (
                ClockMode::Lockstep,
                sample(
                    3,
                    state_flags::LOCKSTEP | state_flags::LEFT_X | state_flags::FINAL,
                ),
                EventCode::LeftXClaimMismatch,
            ),
            // TIME_LIMIT | FINAL at sample 3, long before t_max.
            (
                ClockMode::Lockstep,
                sample(
                    3,
                    state_flags::LOCKSTEP | state_flags::TIME_LIMIT | state_flags::FINAL,
                ),
                EventCode::TimeLimitClaimMismatch,
            ),
        ];
        for (mode, bad, code) in cases {
            let mut intake = Intake::new(model());
            intake.expect(announcement(mode));
            let mut actions = Vec::new();
            intake.offer(bad, 1, &mut || false, &mut |a| actions.push(a));
            assert!(
                matches!(&actions[..], [Action::Stop(_, r)] if r.code() == code),
                "{code:?}: {actions:?}"
            );
            assert_eq!(intake.refused(), Some(code));
            // Every later sample, good or not, is stopped.
            let mut good = bad;
            good.sequence = 4;
            actions.clear();
            intake.offer(good, 1, &mut || false, &mut |a| actions.push(a));
            assert!(matches!(&actions[..], [Action::Stop(_, Rejection::Refused(c))] if *c == code));
            assert_eq!(intake.take_pending(), None);
        }
        // The true claim passes.
        let mut intake = Intake::new(model());
        intake.expect(announcement(ClockMode::Lockstep));
        let mut s = sample(3, 0);
        s.state[..3].copy_from_slice(&[0.05, 0.0, 0.2]);
        s.flags = state_flags::LOCKSTEP | state_flags::IN_TARGET | state_flags::FINAL;
        let mut actions = Vec::new();
        intake.offer(s, 1, &mut || false, &mut |a| actions.push(a));
        assert!(
            matches!(&actions[..], [Action::Stop(_, r)] if r.code() == EventCode::TargetReached)
        );
        assert_eq!(intake.refused(), None);
        // True LEFT_X and TIME_LIMIT claims pass: a state just inside X
        // after an interval in which it left, and the time-limit sample.
        let a = announcement(ClockMode::Lockstep);
        let near_edge = a.state_radius - 0.5 * 2.4 * a.delta_s;
        let mut left = sample(
            3,
            state_flags::LOCKSTEP | state_flags::LEFT_X | state_flags::FINAL,
        );
        left.state[..3].copy_from_slice(&[near_edge, 0.0, 0.0]);
        let k = a.final_sequence();
        let mut timed_out = sample(
            k,
            state_flags::LOCKSTEP | state_flags::TIME_LIMIT | state_flags::FINAL,
        );
        timed_out.time_s = k as f64 * a.delta_s;
        for (s, code) in [
            (left, EventCode::LeftStateConstraint),
            (timed_out, EventCode::TimeLimit),
        ] {
            let mut intake = Intake::new(model());
            intake.expect(a);
            let mut actions = Vec::new();
            intake.offer(s, 1, &mut || false, &mut |a| actions.push(a));
            assert!(
                matches!(&actions[..], [Action::Stop(_, r)] if r.code() == code),
                "{code:?}: {actions:?}"
            );
            assert_eq!(intake.refused(), None, "{code:?}");
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(2000))]
        /// Whatever stream of sample numbers arrives — repeats, lower
        /// numbers, jumps, two publishers, a new plant node at any moment —
        /// the last sample of every publisher has an answer after each
        /// batch, so no lockstep plant can wait forever.
        #[test]
        fn no_sample_stream_leaves_a_plant_waiting(
            batches in proptest::collection::vec(
                (proptest::collection::vec((0u64..12, 1u128..3), 1..5), any::<bool>()),
                1..30,
            )
        ) {
            let mut intake = Intake::new(model());
            let mut answered = HashSet::new();
            let mut last_of: HashMap<Origin, u64> = HashMap::new();
            for (samples, appeared) in batches {
                let (now, _) = batch(&mut intake, &samples, appeared);
                answered.extend(now);
                for &(k, origin) in &samples {
                    last_of.insert(origin, k);
                }
                for (origin, k) in &last_of {
                    prop_assert!(
                        answered.contains(k),
                        "publisher {origin}'s last sample {k} unanswered"
                    );
                }
            }
        }
    }
}
