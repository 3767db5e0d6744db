//! Samples the recorder never received, found from their sequence numbers.
//!
//! In realtime nothing waits for the recorder (the world's clock does not
//! stop): a recorder that falls behind by more than a subscriber buffer
//! (1024 samples, safe overflow) loses the oldest samples, and iceoryx2
//! 0.10 neither says so nor counts them. Every topic with one message per
//! sample carries a number that goes up by one from its publisher — the
//! state's `sequence` (`k`), the ground truth's `sequence` (`k` of the
//! interval), the command's `command_sequence` (the controller's own
//! counter) — so a jump is exactly the number of that topic's samples
//! missing from the file. A number that goes back (a restarted plant or
//! controller starts at 0 again) starts a new count, as does the first
//! sample a late recorder sees (already logged as "joined late").
//!
//! One exception: a plant whose driver had no measurement skips that `k`
//! on purpose and says so with a `measurement_lost` event naming it. The
//! event and the next sample travel on different services, so a state gap
//! waits as *pending* until the end of the drain that found it (by then
//! the event, sent before the next sample, has been taken in), and only
//! the sequences no such event named count as dropped.
//!
//! Not covered: diagnostics (the controller skips samples under load on
//! purpose, so their numbers jump legitimately) and events (they carry no
//! counter of their own).

use crate::recording::Service;
use std::collections::BTreeSet;

/// The services whose sequence numbers are checked.
pub const CHECKED: [Service; 3] = [Service::State, Service::Command, Service::GroundTruth];

/// At most this many announced lost measurements are remembered (the
/// oldest are forgotten; a plant announces one per lost sample, and a gap
/// is settled within one drain).
const ANNOUNCED_CAPACITY: usize = 4096;

/// A run of missing sequence numbers on one service.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Gap {
    /// Which service.
    pub service: Service,
    /// The first missing sequence number.
    pub first: u64,
    /// The last missing sequence number (inclusive).
    pub last: u64,
    /// How many of them the recorder dropped (the rest the plant said it
    /// never published).
    pub dropped: u64,
}

/// Counts of one service.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct DropCounts {
    /// Samples missing from the file because the recorder did not receive
    /// them.
    pub dropped: u64,
    /// Missing sequence numbers the plant announced as never published
    /// (`measurement_lost`; state only).
    pub not_published: u64,
}

/// Finds the gaps of every checked service.
#[derive(Debug, Default)]
pub struct DropTracker {
    /// The newest sequence seen per checked service.
    last: [Option<u64>; CHECKED.len()],
    counts: [DropCounts; CHECKED.len()],
    /// State gaps waiting for the end of the drain.
    pending: Vec<Gap>,
    /// State sequences the plant announced as not published.
    announced: BTreeSet<u64>,
}

fn slot(service: Service) -> Option<usize> {
    CHECKED.iter().position(|&s| s == service)
}

impl DropTracker {
    /// A tracker that has seen nothing.
    pub fn new() -> Self {
        Self::default()
    }

    /// Notes a received sample of `service` with `sequence`. A gap in a
    /// command or ground-truth sequence is returned at once; a state gap is
    /// returned by [`DropTracker::settle`].
    pub fn observe(&mut self, service: Service, sequence: u64) -> Option<Gap> {
        let index = slot(service)?;
        let previous = self.last[index].replace(sequence);
        let last_missing = sequence.checked_sub(1)?;
        let first_missing = previous?.checked_add(1)?;
        if first_missing > last_missing {
            return None; // the next one, a repeat, or a restart
        }
        let gap = Gap {
            service,
            first: first_missing,
            last: last_missing,
            dropped: last_missing - first_missing + 1,
        };
        if service == Service::State {
            self.pending.push(gap);
            return None;
        }
        self.counts[index].dropped += gap.dropped;
        Some(gap)
    }

    /// The plant announced that it did not publish state sample `sequence`
    /// (a `measurement_lost` event).
    pub fn announce_not_published(&mut self, sequence: u64) {
        self.announced.insert(sequence);
        while self.announced.len() > ANNOUNCED_CAPACITY {
            self.announced.pop_first();
        }
    }

    /// Settles the pending state gaps (call at the end of every drain, and
    /// before the file is finished): the sequences no `measurement_lost`
    /// named count as dropped. Returns the gaps with a drop.
    pub fn settle(&mut self) -> Vec<Gap> {
        let mut reported = Vec::new();
        let index = 0; // CHECKED[0] is the state
        for mut gap in std::mem::take(&mut self.pending) {
            let announced = self.announced.range(gap.first..=gap.last).count() as u64;
            gap.dropped -= announced;
            self.counts[index].not_published += announced;
            self.counts[index].dropped += gap.dropped;
            if gap.dropped > 0 {
                reported.push(gap);
            }
        }
        // Announcements older than the newest state sample cannot explain
        // a later gap.
        if let Some(newest) = self.last[index] {
            self.announced = self.announced.split_off(&newest);
        }
        reported
    }

    /// The counts of `service` (zero for an unchecked one).
    pub fn counts(&self, service: Service) -> DropCounts {
        slot(service).map_or_else(DropCounts::default, |i| self.counts[i])
    }

    /// Samples dropped over every checked service.
    pub fn total_dropped(&self) -> u64 {
        self.counts.iter().map(|c| c.dropped).sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_jump_counts_the_missing_samples_and_a_restart_does_not() {
        let mut tracker = DropTracker::new();
        for k in [5, 6, 7] {
            assert_eq!(tracker.observe(Service::Command, k), None);
        }
        let gap = tracker.observe(Service::Command, 11).unwrap();
        assert_eq!((gap.first, gap.last, gap.dropped), (8, 10, 3));
        // A restarted controller starts at 0: no drop.
        assert_eq!(tracker.observe(Service::Command, 0), None);
        assert_eq!(tracker.observe(Service::Command, 1), None);
        assert_eq!(tracker.observe(Service::Command, 1), None); // a repeat
        assert_eq!(tracker.counts(Service::Command).dropped, 3);
        // Diagnostics and events are not checked.
        assert_eq!(tracker.observe(Service::Diagnostics, 0), None);
        assert_eq!(tracker.observe(Service::Diagnostics, 50), None);
        assert_eq!(tracker.total_dropped(), 3);
    }

    #[test]
    fn a_state_gap_waits_for_the_drain_and_spares_announced_losses() {
        let mut tracker = DropTracker::new();
        tracker.observe(Service::State, 0);
        tracker.observe(Service::State, 1);
        // Samples 2..=9 missing; the plant announces 3 and 4 as lost
        // measurements after the state sample that shows the gap arrived.
        assert_eq!(tracker.observe(Service::State, 10), None);
        tracker.announce_not_published(3);
        tracker.announce_not_published(4);
        let gaps = tracker.settle();
        assert_eq!(gaps.len(), 1);
        assert_eq!((gaps[0].first, gaps[0].last, gaps[0].dropped), (2, 9, 6));
        assert_eq!(
            tracker.counts(Service::State),
            DropCounts {
                dropped: 6,
                not_published: 2
            }
        );
        // A gap made only of announced losses is no drop.
        tracker.announce_not_published(11);
        tracker.observe(Service::State, 12);
        assert!(tracker.settle().is_empty());
        assert_eq!(tracker.counts(Service::State).dropped, 6);
        assert_eq!(tracker.counts(Service::State).not_published, 3);
        assert!(tracker.settle().is_empty());
    }

    #[test]
    fn the_first_sample_and_sequence_zero_are_no_gap() {
        let mut tracker = DropTracker::new();
        assert_eq!(tracker.observe(Service::GroundTruth, 40), None);
        assert_eq!(tracker.observe(Service::GroundTruth, 0), None);
        tracker.observe(Service::State, 900);
        assert!(tracker.settle().is_empty());
        assert_eq!(tracker.total_dropped(), 0);
    }

    #[test]
    fn announcements_are_bounded() {
        let mut tracker = DropTracker::new();
        for k in 0..(ANNOUNCED_CAPACITY as u64 * 3) {
            tracker.announce_not_published(k);
        }
        assert_eq!(tracker.announced.len(), ANNOUNCED_CAPACITY);
    }
}
