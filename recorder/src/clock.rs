//! The recorder's clocks: the wall clock in Unix nanoseconds that never
//! goes back ([`RecorderClock`]), and the time base that turns a sample's
//! plant time `t_k` into MCAP `log_time` and `publish_time` ([`TimeBase`]).
//!
//! The wall clock is read once at start and advanced with `Instant`, so a
//! wall-clock step (NTP) during a run cannot make `log_time` decrease,
//! which `recorder verify` would report.
//!
//! Which time a message carries (`docs/recording.md`, "Times"):
//!
//! * `publish_time` is always the plant's clock on the Unix axis: the run's
//!   start instant (the wall time at which the recorder received the first
//!   sample, minus that sample's `t_k`) plus `t_k`.
//! * `log_time`, which Foxglove's timeline and plots use, is that same
//!   plant time in a **lockstep** run, so the file plays back at the speed
//!   of the simulated run (a lockstep run computes far faster than real
//!   time: stamped with the wall clock, a whole run would land within a few
//!   milliseconds); in a **realtime** run it is the wall clock at which the
//!   recorder received the message, the truth about when things happened.
//!
//! Events and recorder notices have no sample time of their own in plant
//! terms that is ordered across processes: in lockstep they carry the
//! latest plant time recorded, in realtime their receive time. Before the
//! first sample there is no time base; the recording holds such messages
//! back and writes them with the first sample's stamp, so the file starts
//! with the run's first sample.

use shared::scenario::ClockMode;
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

/// The stamps of one recording (see the module docs).
#[derive(Debug, Clone, Copy)]
pub struct TimeBase {
    lockstep: bool,
    delta_ns: u64,
    /// Unix ns of the plant's `t = 0`, once a sample has been seen.
    anchor_ns: Option<i128>,
    /// Plant time of the latest state sample, Unix ns.
    last_state_ns: Option<u64>,
    /// The largest `log_time` handed out.
    latest_ns: u64,
}

/// `log_time` and `publish_time` of one message, Unix ns.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Stamp {
    /// MCAP `log_time`.
    pub log_ns: u64,
    /// MCAP `publish_time`.
    pub publish_ns: u64,
}

impl TimeBase {
    /// A time base for a run in `mode` sampled every `delta_s` seconds.
    pub fn new(mode: ClockMode, delta_s: f64) -> Self {
        Self {
            lockstep: mode == ClockMode::Lockstep,
            delta_ns: seconds_to_ns(delta_s).max(1),
            anchor_ns: None,
            last_state_ns: None,
            latest_ns: 0,
        }
    }

    /// Whether `log_time` is the plant's clock (lockstep) rather than the
    /// wall clock.
    pub fn is_lockstep(&self) -> bool {
        self.lockstep
    }

    /// Whether a sample has set the time base.
    pub fn is_set(&self) -> bool {
        self.anchor_ns.is_some()
    }

    fn plant_ns(&mut self, t_s: f64, received_ns: u64) -> i128 {
        let t_ns = i128::from(seconds_to_ns(t_s));
        let anchor = *self
            .anchor_ns
            .get_or_insert((i128::from(received_ns) - t_ns).max(0));
        anchor + t_ns
    }

    fn stamp(&mut self, plant_ns: u64, received_ns: u64) -> Stamp {
        let log_ns = if self.lockstep { plant_ns } else { received_ns };
        self.latest_ns = self.latest_ns.max(log_ns);
        Stamp {
            log_ns,
            publish_ns: plant_ns,
        }
    }

    /// Stamps a state sample taken at plant time `t_s` and received at
    /// `received_ns` (wall clock). Plant time never goes back: a plant that
    /// restarts its clock (or a `t_k` that repeats) continues one δ after
    /// the previous sample.
    pub fn state(&mut self, t_s: f64, received_ns: u64) -> Stamp {
        let mut plant = self.plant_ns(t_s, received_ns);
        if let Some(last) = self.last_state_ns {
            let next = i128::from(last) + i128::from(self.delta_ns);
            if plant <= i128::from(last) {
                if let Some(anchor) = self.anchor_ns.as_mut() {
                    *anchor += next - plant;
                }
                plant = next;
            }
        }
        let plant = u64::try_from(plant).unwrap_or(0);
        self.last_state_ns = Some(plant);
        self.stamp(plant, received_ns)
    }

    /// Stamps a message about the sample at plant time `t_s` (a command,
    /// diagnostics, ground truth), received at `received_ns`. Its plant
    /// time is at most the latest state sample's (a message about a sample
    /// of a plant that has since restarted does not jump ahead).
    pub fn sample(&mut self, t_s: f64, received_ns: u64) -> Stamp {
        let mut plant = self.plant_ns(t_s, received_ns);
        if let Some(last) = self.last_state_ns {
            plant = plant.min(i128::from(last));
        }
        self.stamp(u64::try_from(plant).unwrap_or(0), received_ns)
    }

    /// Stamps an event or notice received at `received_ns`; `None` before
    /// any sample has set the time base.
    pub fn now(&mut self, received_ns: u64) -> Option<u64> {
        self.anchor_ns?;
        let log_ns = if self.lockstep {
            self.latest_ns
        } else {
            received_ns.max(self.latest_ns)
        };
        self.latest_ns = log_ns;
        Some(log_ns)
    }

    /// The stamp for messages held back until the end of a run in which no
    /// sample arrived: the wall clock.
    pub fn fallback(&mut self, received_ns: u64) -> u64 {
        self.latest_ns = self.latest_ns.max(received_ns);
        self.latest_ns
    }
}

/// Seconds → nanoseconds (negative or NaN → 0).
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
    fn lockstep_stamps_the_plant_clock_and_realtime_the_wall_clock() {
        let start = 1_700_000_000_000_000_000u64;
        let delta = 0.01;
        let mut lockstep = TimeBase::new(ClockMode::Lockstep, delta);
        let mut realtime = TimeBase::new(ClockMode::Realtime, delta);
        assert!(
            lockstep.now(start).is_none(),
            "no time base before a sample"
        );
        // A lockstep run computes 100 samples in 2 ms of wall time.
        for k in 0..100u64 {
            let t = k as f64 * delta;
            let received = start + k * 20_000;
            let stamp = lockstep.state(t, received);
            assert_eq!(stamp.log_ns, start + seconds_to_ns(t), "k = {k}");
            assert_eq!(stamp.publish_ns, stamp.log_ns);
            let stamp = realtime.state(t, received);
            assert_eq!(stamp.log_ns, received);
            assert_eq!(stamp.publish_ns, start + seconds_to_ns(t));
        }
        // Plays back at the simulated speed: 99 δ from first to last.
        assert_eq!(lockstep.now(start + 2_000_000), Some(start + 990_000_000));
        assert_eq!(realtime.now(start + 2_000_000), Some(start + 2_000_000));
    }

    #[test]
    fn plant_time_never_goes_back_across_a_plant_restart() {
        let start = 1_000_000_000_000u64;
        let mut base = TimeBase::new(ClockMode::Lockstep, 0.01);
        let mut last = 0;
        for (k, t) in [0.0, 0.01, 0.02, 0.0, 0.01].into_iter().enumerate() {
            let stamp = base.state(t, start + k as u64);
            assert!(stamp.log_ns > last || k == 0, "k = {k}");
            last = stamp.log_ns;
        }
        assert_eq!(last, start + 40_000_000, "restart continues one δ later");
        // A command about a sample from before the restart stays behind.
        assert!(base.sample(0.02, start).log_ns <= last);
    }

    #[test]
    fn publish_time_of_bad_seconds_is_zero() {
        assert_eq!(seconds_to_ns(1.5), 1_500_000_000);
        assert_eq!(seconds_to_ns(-1.0), 0);
        assert_eq!(seconds_to_ns(f64::NAN), 0);
    }
}
