//! Lossless lockstep: the recorder's backpressure on the plant.
//!
//! In lockstep the plant runs as fast as the controller answers (13–21k
//! samples/s inside Θ), faster than the recorder writes when the CPU is
//! contended; every subscriber buffer holds [`super::STATE_QOS`]'s 1024
//! samples and then, with safe overflow, the oldest are overwritten: the
//! file missed samples under two CPU hogs. Nothing made the plant wait.
//!
//! Now the recorder publishes, after each drain of its subscribers, the
//! newest state sequence it has taken in (`u64` on
//! [`super::ServiceNames::recorder_progress`], history 1). A lockstep
//! plant does not publish sample `k` until the recorder has taken in
//! `k - WINDOW` ([`must_wait`]): no subscriber buffer of the recorder can
//! hold more than `WINDOW + 1` unread samples of any topic (commands,
//! diagnostics and ground truth come one per sample too), far below their
//! 1024, so the recorder loses nothing by construction, whatever the load.
//! Other readers (a viewer, a test's subscriber) hold nothing: they may
//! lose samples, the recording does not.
//!
//! Realtime never waits for the recorder: the world's clock does not stop.
//! A recorder that stops taking samples in for [`RECORDER_STALL`] is
//! reported (`recorder_behind`) and no longer waited for, so a hung
//! recorder cannot hang the run; a run without a recorder never waits.

use std::time::Duration;

/// How many samples the plant may run ahead of the recorder in lockstep.
pub const WINDOW: u64 = 256;

/// How long a lockstep plant waits for a recorder that takes nothing in
/// before it reports `recorder_behind` and stops waiting.
pub const RECORDER_STALL: Duration = Duration::from_secs(2);

/// A lockstep plant about to publish sample `k` must wait, given the
/// newest sequence the recorder has taken in (`None`: nothing yet).
///
/// ```
/// use shared::contract::backpressure::{must_wait, WINDOW};
/// assert!(!must_wait(WINDOW, None));
/// assert!(must_wait(WINDOW + 1, None));
/// assert!(!must_wait(1000, Some(1000 - WINDOW)));
/// assert!(must_wait(1000, Some(1000 - WINDOW - 1)));
/// ```
pub fn must_wait(k: u64, recorded: Option<u64>) -> bool {
    match recorded {
        None => k > WINDOW,
        Some(recorded) => k > recorded.saturating_add(WINDOW),
    }
}
