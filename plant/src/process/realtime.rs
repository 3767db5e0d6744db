//! Realtime mode: the plant owns the clock.
//!
//! Sample `k` is due at `t_k = start + k δ` (absolute deadlines, so waking
//! late never shifts later samples). Between `t_k` and `t_{k+1}` the plant
//! sleeps on the command event service; at `t_{k+1}` it integrates the
//! interval with whatever [`Watchdog`] says to hold, publishes the ground
//! truth and then sample `k + 1`. A sample published more than
//! [`OVERRUN_TOLERANCE`] of δ after its instant is an overrun: counted in
//! every later sample, reported as an event, never silently absorbed.

use super::{Answer, Plant};
use crate::watchdog::{Held, Hold, Transition, Watchdog};
use shared::contract::ports::PortIoError;
use shared::contract::{state_flags, Command, EventCode, EventLevel};
use std::time::{Duration, Instant};

/// Lateness, as a fraction of δ, beyond which a sample counts as an overrun.
pub const OVERRUN_TOLERANCE: f64 = 0.1;

/// The last stretch before a deadline is slept with `nanosleep` (precise)
/// rather than on the event service (whose timeout rounds up to the next
/// millisecond); a command that arrives in it is picked up at the deadline.
const FINE_WAIT: Duration = Duration::from_millis(1);

/// Overrun events are reported for the first this many, then every 100th.
const OVERRUN_EVENTS_IN_FULL: u64 = 10;

/// Runs the realtime loop until a final sample or a termination signal.
pub fn run(plant: &mut Plant<'_>) -> Result<(), PortIoError> {
    if !wait_for_controller(plant) {
        return Ok(());
    }
    let delta = plant.sim().model().params().delta;
    let mut watchdog = Watchdog::<2>::new(plant.settings().watchdog_timeout_s, delta);
    let start = Instant::now();
    plant.mark_start();
    let instant_of = |k: u64| start + Duration::from_secs_f64(k as f64 * delta);
    loop {
        let k = plant.sim().interval();
        note_lateness(plant, instant_of(k).elapsed(), delta);
        let sent = Instant::now();
        if plant.publish_sample()?.is_some() {
            await_answer(plant, k, Duration::from_secs_f64((2.0 * delta).max(0.2)))?;
            return Ok(());
        }
        // Between publishing and the deadline: at most one node listing
        // (every 200 ms), while the controller computes.
        plant.check_peers();
        let deadline = instant_of(k + 1);
        let mut answered = false;
        loop {
            while let Some(command) = plant.ports().command.receive()? {
                take_command(plant, &mut watchdog, &command, k, sent, &mut answered);
            }
            let now = Instant::now();
            if now >= deadline {
                break;
            }
            let remaining = deadline - now;
            if remaining > FINE_WAIT {
                // Sleep on the command events until shortly before the
                // deadline (the epoll timeout rounds up to whole ms). The
                // WaitSet consumes a termination signal: stop on it. Any
                // other error (a broken event service) leaves the decision
                // to the termination check below.
                let waited = plant.ports().command.wait_epoll(remaining - FINE_WAIT);
                if matches!(waited, Err(PortIoError::Terminated { .. })) {
                    return Ok(());
                }
            } else if !plant.sleep(remaining) {
                // The last stretch is a precise (signal-aware) nanosleep.
                return Ok(());
            }
            if plant.terminated() {
                return Ok(());
            }
        }
        let (hold, transition) = watchdog.hold_for(k);
        report_transition(plant, transition);
        let flags = match hold {
            Hold::Command(_) => 0,
            Hold::Stopped => state_flags::STOPPED,
            Hold::Watchdog => state_flags::WATCHDOG,
        };
        plant.stats_mut().watchdog_trips = watchdog.trips();
        plant.advance(&hold.control(), flags)?;
    }
}

/// Waits (sleeping, not spinning) until a controller has opened the command
/// service. Returns `false` on a termination signal.
fn wait_for_controller(plant: &Plant<'_>) -> bool {
    if plant.ports().command.publisher_count() > 0 {
        return true;
    }
    plant.event(
        EventLevel::Info,
        EventCode::WaitingForController,
        "waiting for a controller before starting the clock",
    );
    while plant.ports().command.publisher_count() == 0 {
        if !plant.sleep(Duration::from_millis(20)) {
            return false;
        }
    }
    true
}

fn note_lateness(plant: &mut Plant<'_>, lateness: Duration, delta: f64) {
    let lateness_s = lateness.as_secs_f64();
    let stats = plant.stats_mut();
    stats.max_lateness_us = stats.max_lateness_us.max(lateness_s * 1e6);
    if lateness_s > OVERRUN_TOLERANCE * delta {
        stats.overruns += 1;
        let overruns = stats.overruns;
        if overruns <= OVERRUN_EVENTS_IN_FULL || overruns.is_multiple_of(100) {
            plant.event(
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

/// Feeds one received command to the watchdog; measures the latency of the
/// first command answering the current sample `k`.
fn take_command(
    plant: &mut Plant<'_>,
    watchdog: &mut Watchdog<2>,
    command: &Command,
    k: u64,
    sent: Instant,
    answered: &mut bool,
) {
    let j = command.answers_sequence;
    if j > k {
        // Answers a sample this plant never published (another plant
        // instance): ignore.
        plant.stats_mut().stale_commands += 1;
        plant.event(
            EventLevel::Warn,
            EventCode::CommandStale,
            &format!("command answers sample {j}, newer than the current sample {k}: ignored"),
        );
        return;
    }
    if j == k && !*answered {
        *answered = true;
        plant.record_latency(sent.elapsed().as_secs_f64() * 1e6, command.compute_time_us);
    } else if j < k {
        plant.stats_mut().stale_commands += 1;
    }
    let held = match plant.check(command) {
        Answer::Accepted(held) => held,
        Answer::Rejected => Held::Stop,
    };
    watchdog.record(j, held);
}

fn report_transition(plant: &Plant<'_>, transition: Transition) {
    match transition {
        Transition::Tripped => plant.event(
            EventLevel::Warn,
            EventCode::WatchdogTripped,
            "no fresh command within the watchdog timeout: holding u = 0",
        ),
        Transition::Cleared => plant.event(
            EventLevel::Info,
            EventCode::WatchdogCleared,
            "fresh commands are back: resuming",
        ),
        Transition::None => {}
    }
}

/// After the final sample: waits up to `timeout` for the controller's
/// answer (a stop command), so the plant's last command is a stop.
pub(super) fn await_answer(
    plant: &mut Plant<'_>,
    k: u64,
    timeout: Duration,
) -> Result<bool, PortIoError> {
    let deadline = Instant::now() + timeout;
    loop {
        while let Some(command) = plant.ports().command.receive()? {
            if command.answers_sequence == k {
                let _ = plant.check(&command);
                return Ok(true);
            }
        }
        let now = Instant::now();
        if now >= deadline || plant.terminated() {
            return Ok(false);
        }
        let _ = plant.ports().command.wait(deadline - now);
    }
}
