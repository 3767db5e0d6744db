//! The recorder's clock: `log_time` in Unix nanoseconds that never goes
//! back, and the conversion of a sample's own time to `publish_time`.
//!
//! The wall clock is read once at start and advanced with `Instant`, so a
//! wall-clock step (NTP) during a run cannot make `log_time` decrease,
//! which `recorder verify` would report.

use std::time::{Instant, SystemTime, UNIX_EPOCH};

/// Wall-clock nanoseconds from a monotonic source.
#[derive(Debug, Clone, Copy)]
pub struct RecorderClock {
    start_instant: Instant,
    start_unix_ns: u64,
}

impl RecorderClock {
    /// A clock reading the current wall time.
    pub fn new() -> Self {
        let start_unix_ns = SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .map_or(0, |d| d.as_nanos() as u64);
        Self {
            start_instant: Instant::now(),
            start_unix_ns,
        }
    }

    /// Nanoseconds since the Unix epoch at `instant`.
    pub fn unix_ns(&self, instant: Instant) -> u64 {
        self.start_unix_ns
            + instant
                .saturating_duration_since(self.start_instant)
                .as_nanos() as u64
    }
}

impl Default for RecorderClock {
    fn default() -> Self {
        Self::new()
    }
}

/// Seconds → nanoseconds for `publish_time` (negative or NaN → 0).
pub fn seconds_to_ns(seconds: f64) -> u64 {
    if seconds.is_finite() && seconds > 0.0 {
        (seconds * 1e9).round() as u64
    } else {
        0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    #[test]
    fn log_time_advances_with_the_instant_and_never_goes_back() {
        let clock = RecorderClock::new();
        let now = Instant::now();
        let later = now + Duration::from_millis(5);
        assert_eq!(clock.unix_ns(later) - clock.unix_ns(now), 5_000_000);
        // An instant before the clock's start saturates instead of wrapping.
        let before = clock.unix_ns(clock.start_instant);
        assert!(clock.unix_ns(now) >= before);
    }

    #[test]
    fn publish_time_of_bad_seconds_is_zero() {
        assert_eq!(seconds_to_ns(1.5), 1_500_000_000);
        assert_eq!(seconds_to_ns(-1.0), 0);
        assert_eq!(seconds_to_ns(f64::NAN), 0);
    }
}
