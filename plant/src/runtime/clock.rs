//! The runtime's clock: the one place the realtime loop asks what time it is.
//!
//! Deadlines (`start + k δ`), lateness and overruns, the watchdog's
//! freshness and the state→command round trip are all computed from
//! [`Clock::now`], never from `Instant::now()` directly, so a test can run
//! the real realtime loop against a [`ManualClock`] and check which control
//! is held at which instant without sleeping and without a timing assert.
//! Waiting is not the clock's job: the [`ContractIo`](super::ContractIo)
//! waits (it needs the event service to wake on a command and the node to
//! notice a signal); a test's fake I/O advances its manual clock instead.

use std::cell::Cell;
use std::rc::Rc;
use std::time::{Duration, Instant};

/// A monotonic clock.
pub trait Clock {
    /// Time since the clock's (arbitrary, fixed) epoch.
    fn now(&self) -> Duration;
}

/// The process's monotonic wall clock (`std::time::Instant`).
#[derive(Debug, Clone, Copy)]
pub struct WallClock {
    epoch: Instant,
}

impl WallClock {
    /// A wall clock whose epoch is now.
    pub fn new() -> Self {
        Self {
            epoch: Instant::now(),
        }
    }
}

impl Default for WallClock {
    fn default() -> Self {
        Self::new()
    }
}

impl Clock for WallClock {
    fn now(&self) -> Duration {
        self.epoch.elapsed()
    }
}

/// A clock that moves only when told to (tests). Clones share one time, so
/// a test's fake I/O can advance the clock the runtime reads.
///
/// ```
/// use plant::runtime::{Clock, ManualClock};
/// use std::time::Duration;
/// let clock = ManualClock::default();
/// let seen_by_runtime = clock.clone();
/// clock.advance(Duration::from_millis(5));
/// assert_eq!(seen_by_runtime.now(), Duration::from_millis(5));
/// ```
#[derive(Debug, Clone, Default)]
pub struct ManualClock {
    now: Rc<Cell<Duration>>,
}

impl ManualClock {
    /// Moves the clock forward by `by`.
    pub fn advance(&self, by: Duration) {
        self.now.set(self.now.get() + by);
    }

    /// Moves the clock to `to` if that is later than now.
    pub fn advance_to(&self, to: Duration) {
        if to > self.now.get() {
            self.now.set(to);
        }
    }
}

impl Clock for ManualClock {
    fn now(&self) -> Duration {
        self.now.get()
    }
}
