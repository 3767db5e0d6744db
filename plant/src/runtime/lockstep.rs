//! Lockstep mode: the plant advances one interval only when the command
//! answering its current sample has arrived.
//!
//! Time is the plant's sample counter, not the wall clock, so a run is
//! deterministic and runs as fast as the controller answers. With the
//! simulator as driver, the plant and the single-process `sim` call the same
//! [`crate::simulator::Simulator`] with the same controls, so their states
//! and commands agree bit for bit. While waiting, the plant re-checks its
//! connections every [`RECONNECT_INTERVAL`], so a controller that starts
//! later still receives the current sample (history 1) and the start order
//! does not matter.

use super::{Answer, Clock, ContractIo, PlantDriver, Published, RunError, Runtime};
use crate::watchdog::Held;
use shared::contract::state_flags;
use shared::model::{BangBangDesign, Control};
use std::time::Duration;

/// How long the plant sleeps waiting for an answer before it refreshes its
/// connections and re-notifies.
pub const RECONNECT_INTERVAL: Duration = Duration::from_millis(100);

impl<D, I, C, Mo, const N: usize, const M: usize, const P: usize> Runtime<D, I, C, Mo, N, M, P>
where
    D: PlantDriver<N, M, P>,
    I: ContractIo,
    C: Clock,
    Mo: BangBangDesign<N, M, P>,
{
    /// Runs the lockstep loop until a final sample or a termination signal.
    pub(super) fn run_lockstep(&mut self) -> Result<(), RunError> {
        loop {
            let k = self.sequence();
            // Lossless by construction: never run further ahead of the
            // recorder than its buffers hold (shared::contract::backpressure).
            let time_s = k as f64 * self.delta();
            if !self.io().hold_for_recorder(k, time_s) {
                return Ok(());
            }
            match self.publish_sample()? {
                Published::Final(_) => {
                    self.stop_driver()?;
                    self.await_answer(k, Duration::from_secs(1))?;
                    return Ok(());
                }
                // A simulated driver always measures; should one not, the
                // interval is held at zero rather than waited on forever.
                Published::Lost => {
                    self.end_interval(&Control::<M>::zeros(), state_flags::WATCHDOG)?;
                    continue;
                }
                Published::Sample => {}
            }
            let Some(held) = self.wait_for_answer(k)? else {
                return Ok(());
            };
            let (control, flags) = match held {
                Held::Apply(u) => (u, 0),
                Held::Stop => (Control::<M>::zeros(), state_flags::STOPPED),
            };
            self.end_interval(&control, flags)?;
        }
    }

    /// Waits for the command answering sample `k`; `None` on termination.
    fn wait_for_answer(&mut self, k: u64) -> Result<Option<Held<M>>, RunError> {
        loop {
            let mut received_any = false;
            while let Some(command) = self.io().receive_command()? {
                received_any = true;
                if command.answers_sequence != k {
                    self.note_stale(&format!(
                        "command answers sample {} while sample {k} waits: ignored",
                        command.answers_sequence
                    ));
                    continue;
                }
                self.record_latency(command.compute_time_us);
                return Ok(Some(match self.check(&command) {
                    Answer::Accepted(held) => held,
                    Answer::Rejected => Held::Stop,
                }));
            }
            let _ = self.io().wait_for_command_coarse(RECONNECT_INTERVAL);
            if self.terminated() {
                return Ok(None);
            }
            // A restarted controller gets the current sample at once; a
            // silent one every RECONNECT_INTERVAL.
            if self.check_peers() || !received_any {
                // A controller may have connected since: deliver the history
                // (the current sample) and wake it.
                self.io().redeliver_state()?;
            }
        }
    }
}
