//! Realtime mode: the plant owns the clock.
//!
//! Sample `k` is due at `t_k = start + k δ` (absolute deadlines, so waking
//! late never shifts later samples). Between `t_k` and `t_{k+1}` the plant
//! sleeps on the command event service, then with `nanosleep`, and, with a
//! spin set (`--spin-us`), polls the clock and the commands on the CPU for
//! the last stretch: the OS's wake-up latency then falls before the
//! instant instead of after it. A simulated driver integrates the
//! interval at `t_{k+1}` with whatever [`Watchdog`] says was held (the
//! ground truth is published), then sample `k + 1` follows. A wall-clock
//! driver (a robot) is told what to hold at `t_k` and again the moment a
//! newer command is accepted; at `t_{k+1}` it is read. A sample published more than
//! [`OVERRUN_TOLERANCE`] of δ after its instant is an overrun: counted in
//! every later sample, reported as an event, never silently absorbed.

use super::{Answer, Clock, ContractIo, DriverTiming, PlantDriver, Published, RunError, Runtime};
use crate::watchdog::{Held, Hold, Transition, Watchdog};
use shared::contract::ports::PortIoError;
use shared::contract::{state_flags, Command, EventCode, EventLevel};
use shared::model::{BangBangDesign, Control};
use std::time::Duration;

/// Lateness, as a fraction of δ, beyond which a sample counts as an overrun.
pub const OVERRUN_TOLERANCE: f64 = 0.1;

/// The last stretch before a deadline is slept with `nanosleep` (precise)
/// rather than on the event service (whose timeout rounds up to the next
/// millisecond); a command that arrives in it is picked up at the deadline.
pub const FINE_WAIT: Duration = Duration::from_millis(1);

/// Overrun events are reported for the first this many, then every 100th.
const OVERRUN_EVENTS_IN_FULL: u64 = 10;

impl<D, I, C, Mo, const N: usize, const M: usize, const P: usize> Runtime<D, I, C, Mo, N, M, P>
where
    D: PlantDriver<N, M, P>,
    I: ContractIo,
    C: Clock,
    Mo: BangBangDesign<N, M, P>,
{
    /// Runs the realtime loop until a final sample or a termination signal.
    pub(super) fn run_realtime(&mut self) -> Result<(), RunError> {
        if !self.wait_for_controller() {
            return Ok(());
        }
        let delta = self.delta();
        let spin = self.settings().spin_before_instant;
        let wall_clock = D::TIMING == DriverTiming::WallClock;
        let mut watchdog = Watchdog::<M>::new(self.settings().watchdog_timeout_s, delta);
        let start = self.clock().now();
        self.mark_start();
        let instant_of = |k: u64| start + Duration::from_secs_f64(k as f64 * delta);
        loop {
            let k = self.sequence();
            let lateness = self.clock().now().saturating_sub(instant_of(k));
            self.note_lateness(lateness, delta);
            if let Published::Final(_) = self.publish_sample()? {
                // A robot holds u = 0 from the final sample on, not only after
                // the stop answer.
                self.stop_driver()?;
                self.await_answer(k, Duration::from_secs_f64((2.0 * delta).max(0.2)))?;
                return Ok(());
            }
            // Between publishing and the deadline: at most one node listing
            // (every 200 ms), while the controller computes.
            self.check_peers();
            // A wall-clock driver is told what to hold at the interval start
            // (also a keep-alive) and again whenever that changes.
            let mut interval = IntervalHolds::default();
            if wall_clock {
                self.hold_current(&mut interval, &mut watchdog, k)?;
            }
            let deadline = instant_of(k + 1);
            let mut answered = false;
            loop {
                let mut newer = false;
                while let Some(command) = self.io().receive_command()? {
                    newer |= self.take_command(&mut watchdog, &command, k, &mut answered);
                }
                if wall_clock && newer {
                    self.hold_current(&mut interval, &mut watchdog, k)?;
                }
                let now = self.clock().now();
                if now >= deadline {
                    break;
                }
                let remaining = deadline - now;
                if remaining <= spin {
                    // The last stretch is spent on the CPU (`--spin-us`):
                    // commands and the clock are polled each turn.
                    self.io().spin();
                } else if remaining - spin > FINE_WAIT {
                    // Sleep on the command events until shortly before the
                    // deadline (the epoll timeout rounds up to whole ms). The
                    // WaitSet consumes a termination signal: stop on it. Any
                    // other error (a broken event service) leaves the decision
                    // to the termination check below.
                    let waited = self.io().wait_for_command(remaining - spin - FINE_WAIT);
                    if matches!(waited, Err(PortIoError::Terminated { .. })) {
                        return Ok(());
                    }
                } else if !self.io().sleep(remaining - spin) {
                    // Then a precise (signal-aware) nanosleep to the instant,
                    // or to the start of the spin.
                    return Ok(());
                }
                if self.terminated() {
                    return Ok(());
                }
            }
            if wall_clock {
                self.stats_mut().watchdog_trips = watchdog.trips();
                self.end_interval(&interval.last, interval.flags)?;
            } else {
                // A simulator integrates the interval now, with what the
                // watchdog says was held over it.
                let (hold, transition) = watchdog.hold_for(k);
                self.report_transition(transition);
                self.stats_mut().watchdog_trips = watchdog.trips();
                self.end_interval(&hold.control(), flags_of(&hold))?;
            }
        }
    }

    /// Asks the watchdog what to hold over interval `k` now and hands it to
    /// the driver (always at the interval start, later only if it changed).
    fn hold_current(
        &mut self,
        interval: &mut IntervalHolds<M>,
        watchdog: &mut Watchdog<M>,
        k: u64,
    ) -> Result<(), RunError> {
        let (hold, transition) = watchdog.hold_for(k);
        self.report_transition(transition);
        interval.flags |= flags_of(&hold);
        let control = hold.control();
        if !interval.any || control != interval.last {
            self.hold_now(&control)?;
            interval.last = control;
            interval.any = true;
        }
        Ok(())
    }

    /// Waits (sleeping, not spinning) until a controller has opened the
    /// command service. Returns `false` on a termination signal.
    fn wait_for_controller(&mut self) -> bool {
        if self.io().controller_connected() {
            return true;
        }
        self.event(
            EventLevel::Info,
            EventCode::WaitingForController,
            "waiting for a controller before starting the clock",
        );
        while !self.io().controller_connected() {
            if !self.io().sleep(Duration::from_millis(20)) {
                return false;
            }
        }
        true
    }

    /// Keeps the largest lateness; counts and reports an overrun.
    fn note_lateness(&mut self, lateness: Duration, delta: f64) {
        let lateness_s = lateness.as_secs_f64();
        let stats = self.stats_mut();
        stats.max_lateness_us = stats.max_lateness_us.max(lateness_s * 1e6);
        if lateness_s > OVERRUN_TOLERANCE * delta {
            stats.overruns += 1;
            let overruns = stats.overruns;
            if overruns <= OVERRUN_EVENTS_IN_FULL || overruns.is_multiple_of(100) {
                self.event(
                    EventLevel::Warn,
                    EventCode::DeadlineOverrun,
                    &format!(
                        "sample published {:.0} µs after its instant (overrun {overruns})",
                        lateness_s * 1e6
                    ),
                );
            }
        }
    }

    /// Feeds one received command to the watchdog; measures the latency of
    /// the first command answering the current sample `k`. Returns `true`
    /// if the command is now the newest one the watchdog holds.
    fn take_command(
        &mut self,
        watchdog: &mut Watchdog<M>,
        command: &Command,
        k: u64,
        answered: &mut bool,
    ) -> bool {
        let j = command.answers_sequence;
        if j > k {
            // Answers a sample this plant never published (another plant
            // instance): ignore.
            self.note_stale(&format!(
                "command answers sample {j}, newer than the current sample {k}: ignored"
            ));
            return false;
        }
        if j == k && !*answered {
            *answered = true;
            self.record_latency(command.compute_time_us);
        } else if j < k {
            self.stats_mut().stale_commands += 1;
        }
        let held = match self.check(command) {
            Answer::Accepted(held) => held,
            Answer::Rejected => Held::Stop,
        };
        watchdog.record(j, held)
    }

    /// Reports the watchdog tripping or clearing.
    fn report_transition(&mut self, transition: Transition) {
        match transition {
            Transition::Tripped => self.event(
                EventLevel::Warn,
                EventCode::WatchdogTripped,
                "no fresh command within the watchdog timeout: holding u = 0",
            ),
            Transition::Cleared => self.event(
                EventLevel::Info,
                EventCode::WatchdogCleared,
                "fresh commands are back: resuming",
            ),
            Transition::None => {}
        }
    }

    /// After the final sample: waits up to `timeout` for the controller's
    /// answer (a stop command), so the plant's last command is a stop.
    pub(super) fn await_answer(&mut self, k: u64, timeout: Duration) -> Result<bool, RunError> {
        let deadline = self.clock().now() + timeout;
        loop {
            while let Some(command) = self.io().receive_command()? {
                if command.answers_sequence == k {
                    let _ = self.check(&command);
                    return Ok(true);
                }
            }
            let now = self.clock().now();
            if now >= deadline || self.terminated() {
                return Ok(false);
            }
            let _ = self.io().wait_for_command_coarse(deadline - now);
        }
    }
}

/// The sample flag describing a hold.
fn flags_of<const M: usize>(hold: &Hold<M>) -> u32 {
    match hold {
        Hold::Command(_) => 0,
        Hold::Stopped => state_flags::STOPPED,
        Hold::Watchdog => state_flags::WATCHDOG,
    }
}

/// What a wall-clock driver was told to hold within one interval.
#[derive(Debug)]
struct IntervalHolds<const M: usize> {
    /// The flags of every hold of the interval, or-ed (`WATCHDOG` if `u = 0`
    /// was held for any part of it for want of a fresh command).
    flags: u32,
    /// The control handed to the driver last.
    last: Control<M>,
    /// Something was handed to the driver in this interval.
    any: bool,
}

impl<const M: usize> Default for IntervalHolds<M> {
    fn default() -> Self {
        Self {
            flags: 0,
            last: Control::<M>::zeros(),
            any: false,
        }
    }
}
