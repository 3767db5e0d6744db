//! A per-sample timeline of the realtime loop, opt-in (`--timeline FILE`).
//!
//! Why: the loop's latency figures (the plant's round trip, p50/p99/max)
//! say *that* a sample was late, not *where* its time went. With a timeline
//! each process stamps the stages of every sample it handles on
//! `CLOCK_MONOTONIC` — one clock for all processes of a host, so the stamps
//! of the plant and the controller can be joined by sequence number:
//!
//! | stage | process | when |
//! |---|---|---|
//! | `publish` | plant | just before the state sample is sent |
//! | `wake` | controller | the sample was taken out of its subscriber |
//! | `decide` | controller | the policy has decided |
//! | `send` | controller | just before the command is sent |
//! | `receive` | plant | the first command answering the sample was taken in |
//! | `recorder_receive` | recorder | the recorder took the state sample in |
//!
//! and marks the periodic or occasional work that could delay them, as
//! spans (`…_begin`/`…_end`, numbered): the liveness listing of nodes (on
//! whatever thread it runs), an event published (it formats text), the
//! recorder's file flush. [`report`] joins the files and says which stage
//! the slowest samples lost their time in and whether marked work
//! overlapped them.
//!
//! On the loop a stamp is a clock read, one atomic add and two atomic
//! stores into arrays allocated when the timeline is enabled; when it is
//! not enabled a stamp is one load of an unset [`OnceLock`]. Stamps beyond
//! the capacity are counted, not stored. The file is written once, at the
//! end ([`finish`]): CSV `stage,sequence,monotonic_ns`.

pub mod report;

use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
use std::sync::OnceLock;
use thiserror::Error;

/// What a stamp stands for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
#[repr(u8)]
pub enum Stage {
    /// The plant is about to send state sample `k`.
    Publish = 1,
    /// The controller took sample `k` out of its subscriber.
    Wake = 2,
    /// The controller's policy has decided for sample `k`.
    Decide = 3,
    /// The controller is about to send the command answering `k`.
    Send = 4,
    /// The plant took in the first command answering `k`.
    Receive = 5,
    /// The recorder took in state sample `k`.
    RecorderReceive = 6,
    /// A liveness listing of the nodes begins (span number as sequence).
    ListingBegin = 10,
    /// The listing with that number ends.
    ListingEnd = 11,
    /// An event is being built and published (span number as sequence).
    EventBegin = 12,
    /// The event went out.
    EventEnd = 13,
    /// The recorder's writer flushes its file (span number as sequence).
    FlushBegin = 14,
    /// The flush with that number ends.
    FlushEnd = 15,
    /// Stamps that did not fit (sequence: how many; written last).
    Overflow = 63,
}

impl Stage {
    const ALL: [Stage; 13] = [
        Stage::Publish,
        Stage::Wake,
        Stage::Decide,
        Stage::Send,
        Stage::Receive,
        Stage::RecorderReceive,
        Stage::ListingBegin,
        Stage::ListingEnd,
        Stage::EventBegin,
        Stage::EventEnd,
        Stage::FlushBegin,
        Stage::FlushEnd,
        Stage::Overflow,
    ];

    /// The name written into the file.
    pub fn name(self) -> &'static str {
        match self {
            Stage::Publish => "publish",
            Stage::Wake => "wake",
            Stage::Decide => "decide",
            Stage::Send => "send",
            Stage::Receive => "receive",
            Stage::RecorderReceive => "recorder_receive",
            Stage::ListingBegin => "listing_begin",
            Stage::ListingEnd => "listing_end",
            Stage::EventBegin => "event_begin",
            Stage::EventEnd => "event_end",
            Stage::FlushBegin => "flush_begin",
            Stage::FlushEnd => "flush_end",
            Stage::Overflow => "overflow",
        }
    }

    /// The stage of a name written by [`Stage::name`].
    pub fn from_name(name: &str) -> Option<Stage> {
        Stage::ALL.into_iter().find(|stage| stage.name() == name)
    }

    fn from_code(code: u8) -> Option<Stage> {
        Stage::ALL.into_iter().find(|stage| *stage as u8 == code)
    }
}

/// The timeline could not be enabled or written.
#[derive(Debug, Error)]
pub enum TimelineError {
    /// [`enable`] was called twice in one process.
    #[error("--timeline {path}: a timeline is already enabled in this process")]
    AlreadyEnabled {
        /// The file asked for the second time.
        path: PathBuf,
    },
    /// The file cannot be created or written.
    #[error("--timeline {path}: {source}")]
    Write {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
}

/// Sequence numbers are stored in the low 56 bits next to the stage code.
const SEQUENCE_BITS: u32 = 56;
const SEQUENCE_MASK: u64 = (1 << SEQUENCE_BITS) - 1;

struct Log {
    path: PathBuf,
    /// `stage << 56 | sequence` of each stamp.
    tags: Box<[AtomicU64]>,
    /// Its `CLOCK_MONOTONIC` time, ns.
    times: Box<[AtomicU64]>,
    /// Stamps taken (may exceed the capacity: those beyond are dropped).
    next: AtomicUsize,
    /// Numbers of the spans (listings, flushes).
    spans: AtomicU64,
}

static LOG: OnceLock<Log> = OnceLock::new();

/// `CLOCK_MONOTONIC` now, ns (the same clock in every process of a host).
pub fn monotonic_ns() -> u64 {
    let mut now = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `now` is a valid timespec for the call's duration.
    unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut now) };
    now.tv_sec as u64 * 1_000_000_000 + now.tv_nsec as u64
}

/// Enables this process's timeline: room for `capacity` stamps (allocated
/// and touched now, not on the loop), written to `path` by [`finish`].
pub fn enable(path: &Path, capacity: usize) -> Result<(), TimelineError> {
    let zeros = |n: usize| -> Box<[AtomicU64]> { (0..n).map(|_| AtomicU64::new(0)).collect() };
    let log = Log {
        path: path.to_path_buf(),
        tags: zeros(capacity),
        times: zeros(capacity),
        next: AtomicUsize::new(0),
        spans: AtomicU64::new(0),
    };
    // Fail now, not after the run, if the file cannot be written.
    std::fs::File::create(path).map_err(|source| TimelineError::Write {
        path: path.to_path_buf(),
        source,
    })?;
    LOG.set(log).map_err(|_| TimelineError::AlreadyEnabled {
        path: path.to_path_buf(),
    })
}

/// The capacity for a run of `samples` samples: every stage of each, and
/// room for the marks (listings every 200 ms, events, flushes).
pub fn capacity_for(samples: u64) -> usize {
    (samples.saturating_add(16) as usize).saturating_mul(8) + (1 << 16)
}

/// Whether a timeline is enabled in this process.
pub fn enabled() -> bool {
    LOG.get().is_some()
}

/// Stamps `stage` of sample `sequence` now (nothing if not enabled).
#[inline]
pub fn stamp(stage: Stage, sequence: u64) {
    if let Some(log) = LOG.get() {
        log.push(stage, sequence, monotonic_ns());
    }
}

/// Runs `work` marked as a span between `begin` and `end` (a new span
/// number as their sequence); just `work` when not enabled.
#[inline]
pub fn span<T>(begin: Stage, end: Stage, work: impl FnOnce() -> T) -> T {
    let Some(log) = LOG.get() else {
        return work();
    };
    let number = log.spans.fetch_add(1, Ordering::Relaxed);
    log.push(begin, number, monotonic_ns());
    let result = work();
    log.push(end, number, monotonic_ns());
    result
}

impl Log {
    fn push(&self, stage: Stage, sequence: u64, t_ns: u64) {
        let i = self.next.fetch_add(1, Ordering::Relaxed);
        if let (Some(tag), Some(time)) = (self.tags.get(i), self.times.get(i)) {
            time.store(t_ns, Ordering::Relaxed);
            // The tag last: a slot with a tag has its time.
            tag.store(
                ((stage as u64) << SEQUENCE_BITS) | (sequence & SEQUENCE_MASK),
                Ordering::Release,
            );
        }
    }
}

/// Writes the timeline file (once, at the end of the run; nothing if not
/// enabled). Returns its path.
pub fn finish() -> Result<Option<PathBuf>, TimelineError> {
    let Some(log) = LOG.get() else {
        return Ok(None);
    };
    let error = |source| TimelineError::Write {
        path: log.path.clone(),
        source,
    };
    let file = std::fs::File::create(&log.path).map_err(error)?;
    let mut out = std::io::BufWriter::new(file);
    writeln!(out, "stage,sequence,monotonic_ns").map_err(error)?;
    let taken = log.next.load(Ordering::Acquire);
    for (tag, time) in log.tags.iter().zip(log.times.iter()).take(taken) {
        let tag = tag.load(Ordering::Acquire);
        let Some(stage) = Stage::from_code((tag >> SEQUENCE_BITS) as u8) else {
            continue; // a slot being written by another thread right now
        };
        let t_ns = time.load(Ordering::Relaxed);
        writeln!(out, "{},{},{t_ns}", stage.name(), tag & SEQUENCE_MASK).map_err(error)?;
    }
    if taken > log.tags.len() {
        let dropped = taken - log.tags.len();
        writeln!(
            out,
            "{},{dropped},{}",
            Stage::Overflow.name(),
            monotonic_ns()
        )
        .map_err(error)?;
    }
    out.flush().map_err(error)?;
    Ok(Some(log.path.clone()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stage_names_round_trip() {
        for stage in Stage::ALL {
            assert_eq!(Stage::from_name(stage.name()), Some(stage));
            assert_eq!(Stage::from_code(stage as u8), Some(stage));
        }
    }

    #[test]
    fn stamps_beyond_the_capacity_are_counted_not_stored() {
        let log = Log {
            path: PathBuf::new(),
            tags: (0..2).map(|_| AtomicU64::new(0)).collect(),
            times: (0..2).map(|_| AtomicU64::new(0)).collect(),
            next: AtomicUsize::new(0),
            spans: AtomicU64::new(0),
        };
        for k in 0..5 {
            log.push(Stage::Publish, k, 100 + k);
        }
        assert_eq!(log.next.load(Ordering::Relaxed), 5);
        let tag = log.tags[1].load(Ordering::Relaxed);
        assert_eq!((tag >> SEQUENCE_BITS, tag & SEQUENCE_MASK), (1, 1));
        assert_eq!(log.times[1].load(Ordering::Relaxed), 101);
    }

    #[test]
    fn the_monotonic_clock_does_not_go_back() {
        let a = monotonic_ns();
        let b = monotonic_ns();
        assert!(b >= a && a > 0);
    }
}
