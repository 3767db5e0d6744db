//! Lockstep mode: the plant advances one interval only when the command
//! answering its current sample has arrived.
//!
//! Time is the plant's sample counter, not the wall clock, so a run is
//! deterministic and runs as fast as the controller answers. The plant and
//! the single-process `sim` call the same [`crate::simulator::Simulator`] with
//! the same controls, so their states and commands agree bit for bit.
//! While waiting, the plant re-checks its connections every
//! [`RECONNECT_INTERVAL`], so a controller that starts later still receives
//! the current sample (history 1) and the start order does not matter.

use super::realtime::await_answer;
use super::{Answer, Plant};
use crate::watchdog::Held;
use shared::contract::ports::PortIoError;
use shared::contract::{state_flags, EventCode, EventLevel};
use shared::unicycle::UnicycleControl;
use std::time::{Duration, Instant};

/// How long the plant sleeps waiting for an answer before it refreshes its
/// connections and re-notifies.
pub const RECONNECT_INTERVAL: Duration = Duration::from_millis(100);

/// Runs the lockstep loop until a final sample or a termination signal.
pub fn run(plant: &mut Plant<'_>) -> Result<(), PortIoError> {
    loop {
        let k = plant.sim().interval();
        let sent = Instant::now();
        if plant.publish_sample()?.is_some() {
            await_answer(plant, k, Duration::from_secs(1))?;
            return Ok(());
        }
        let Some(held) = wait_for_answer(plant, k, sent)? else {
            return Ok(());
        };
        let (control, flags) = match held {
            Held::Apply(u) => (u, 0),
            Held::Stop => (UnicycleControl::zeros(), state_flags::STOPPED),
        };
        plant.advance(&control, flags)?;
    }
}

/// Waits for the command answering sample `k`; `None` on termination.
fn wait_for_answer(
    plant: &mut Plant<'_>,
    k: u64,
    sent: Instant,
) -> Result<Option<Held<2>>, PortIoError> {
    loop {
        let mut received_any = false;
        while let Some(command) = plant.ports().command.receive()? {
            received_any = true;
            if command.answers_sequence != k {
                plant.stats_mut().stale_commands += 1;
                plant.event(
                    EventLevel::Warn,
                    EventCode::CommandStale,
                    &format!(
                        "command answers sample {} while sample {k} waits: ignored",
                        command.answers_sequence
                    ),
                );
                continue;
            }
            plant.record_latency(sent.elapsed().as_secs_f64() * 1e6, command.compute_time_us);
            return Ok(Some(match plant.check(&command) {
                Answer::Accepted(held) => held,
                Answer::Rejected => Held::Stop,
            }));
        }
        let _ = plant.ports().command.wait(RECONNECT_INTERVAL);
        if plant.terminated() {
            return Ok(None);
        }
        // A restarted controller gets the current sample at once; a
        // silent one every RECONNECT_INTERVAL.
        if plant.check_peers() || !received_any {
            // A controller may have connected since: deliver the history
            // (the current sample) and wake it.
            plant.ports().state.update_connections()?;
            plant.ports().state.notify()?;
        }
    }
}
