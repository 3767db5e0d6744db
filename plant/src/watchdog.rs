//! The plant's watchdog: which control to hold over the next interval when
//! commands are late, missing or rejected.
//!
//! Rule (also in `docs/plant-contract.md`): the plant holds the newest
//! accepted command. That command is *fresh* while the sample it answers,
//! `t_j`, is less than `timeout` older than the sample that opens the
//! interval, `t_k` (so with the default `timeout = 2δ` a command answering
//! `t_k` or `t_{k−1}` is held, one answering `t_{k−2}` is not). Without a
//! fresh command the plant holds `u = 0` and reports `WatchdogTripped`
//! once; it reports `WatchdogCleared` and resumes when a fresh command
//! returns. A stop command, or a command the plant rejected, holds `u = 0`
//! until a newer valid command arrives. The logic is pure (no clock, no
//! IPC) so that it is tested exhaustively here.

use shared::model::Control;

/// What an accepted or rejected command asks the plant to hold.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Held<const M: usize> {
    /// Hold this control.
    Apply(Control<M>),
    /// Hold `u = 0` (stop command, or a command the plant rejected).
    Stop,
}

/// The control for one interval and why.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Hold<const M: usize> {
    /// The newest fresh command.
    Command(Control<M>),
    /// `u = 0`: the newest command is a stop or was rejected.
    Stopped,
    /// `u = 0`: no fresh command.
    Watchdog,
}

impl<const M: usize> Hold<M> {
    /// The control vector to hold.
    pub fn control(&self) -> Control<M> {
        match self {
            Hold::Command(u) => *u,
            Hold::Stopped | Hold::Watchdog => Control::<M>::zeros(),
        }
    }
}

/// A change of the watchdog state, to be reported as an event.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Transition {
    /// No change.
    None,
    /// The watchdog just tripped.
    Tripped,
    /// Fresh commands are back.
    Cleared,
}

/// Watchdog state of one plant.
#[derive(Debug, Clone)]
pub struct Watchdog<const M: usize> {
    timeout_s: f64,
    delta_s: f64,
    newest: Option<(u64, Held<M>)>,
    tripped: bool,
    trips: u64,
}

impl<const M: usize> Watchdog<M> {
    /// A watchdog with `timeout_s` for sampling interval `delta_s`. It starts
    /// tripped-free with no command: the first interval before any command
    /// holds `u = 0` (that is reported as a trip only once the plant has
    /// seen a command).
    pub fn new(timeout_s: f64, delta_s: f64) -> Self {
        Self {
            timeout_s,
            delta_s,
            newest: None,
            tripped: false,
            trips: 0,
        }
    }

    /// Records a command answering sample `answers` (valid or rejected).
    /// Commands older than the newest one are ignored and `false` returned.
    pub fn record(&mut self, answers: u64, held: Held<M>) -> bool {
        match self.newest {
            Some((newest, _)) if answers < newest => false,
            _ => {
                self.newest = Some((answers, held));
                true
            }
        }
    }

    /// The control to hold over the interval opened by sample `k`.
    pub fn hold_for(&mut self, k: u64) -> (Hold<M>, Transition) {
        let fresh = self.newest.filter(|&(j, _)| {
            j <= k && ((k - j) as f64) * self.delta_s < self.timeout_s - 1e-9 * self.delta_s
        });
        let hold = match fresh {
            Some((_, Held::Apply(u))) => Hold::Command(u),
            Some((_, Held::Stop)) => Hold::Stopped,
            None => Hold::Watchdog,
        };
        let transition = match (hold, self.tripped) {
            (Hold::Watchdog, false) if self.newest.is_some() => {
                self.tripped = true;
                self.trips += 1;
                Transition::Tripped
            }
            (Hold::Command(_) | Hold::Stopped, true) => {
                self.tripped = false;
                Transition::Cleared
            }
            _ => Transition::None,
        };
        (hold, transition)
    }

    /// Trips so far.
    pub fn trips(&self) -> u64 {
        self.trips
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const DELTA: f64 = 0.0167;

    fn u(v: f64) -> Held<2> {
        Held::Apply(Control::<2>::from([v, -v]))
    }

    #[test]
    fn holds_commands_up_to_one_interval_old_with_the_default_timeout() {
        let mut w = Watchdog::<2>::new(2.0 * DELTA, DELTA);
        assert!(w.record(10, u(0.5)));
        assert_eq!(
            w.hold_for(10).0,
            Hold::Command(Control::<2>::from([0.5, -0.5]))
        );
        assert_eq!(
            w.hold_for(11).0,
            Hold::Command(Control::<2>::from([0.5, -0.5]))
        );
        assert_eq!(w.hold_for(12), (Hold::Watchdog, Transition::Tripped));
        assert_eq!(w.hold_for(13), (Hold::Watchdog, Transition::None));
        assert!(w.record(13, u(1.0)));
        assert_eq!(w.hold_for(13).1, Transition::Cleared);
        assert_eq!(w.trips(), 1);
    }

    #[test]
    fn no_command_yet_holds_zero_without_reporting_a_trip() {
        let mut w = Watchdog::<2>::new(2.0 * DELTA, DELTA);
        assert_eq!(w.hold_for(0), (Hold::Watchdog, Transition::None));
        assert_eq!(w.trips(), 0);
    }

    #[test]
    fn stop_and_rejected_commands_hold_zero_until_a_newer_valid_one() {
        let mut w = Watchdog::<2>::new(2.0 * DELTA, DELTA);
        w.record(3, u(1.0));
        w.record(4, Held::Stop);
        assert_eq!(w.hold_for(4).0, Hold::Stopped);
        assert_eq!(w.hold_for(4).0.control(), Control::<2>::zeros());
        w.record(5, u(1.0));
        assert!(matches!(w.hold_for(5).0, Hold::Command(_)));
    }

    #[test]
    fn older_commands_and_commands_from_the_future_are_not_held() {
        let mut w = Watchdog::<2>::new(2.0 * DELTA, DELTA);
        w.record(8, u(1.0));
        assert!(!w.record(7, u(0.2)));
        assert_eq!(w.hold_for(7).0, Hold::Watchdog);
    }

    #[test]
    fn a_longer_timeout_holds_older_commands() {
        let mut w = Watchdog::<2>::new(10.0 * DELTA, DELTA);
        w.record(0, u(1.0));
        assert!(matches!(w.hold_for(9).0, Hold::Command(_)));
        assert_eq!(w.hold_for(10).0, Hold::Watchdog);
    }
}
