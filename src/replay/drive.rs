//! The replay loop: the recorded samples published in lockstep, as a plant
//! publishes them, each new answer compared with the recorded one.
//!
//! The replay opens the run's services with the plant's own ports
//! ([`plant::runtime::PlantPorts`]: command subscriber first, state
//! publisher with history 1, each send followed by a notify) and waits,
//! sleeping on the node, until a controller has attached. Then for each
//! step it publishes the recorded sample and sleeps on the command event
//! service until the command answering that sample's `sequence` arrives,
//! exactly as the lockstep plant does (including its reconnect-and-notify
//! every [`RECONNECT_INTERVAL`] while waiting). Commands answering other
//! samples are counted as stray and dropped. Nothing here reads the wall
//! clock except the timeouts and the progress line, so a replay decides the
//! same on a loaded machine as on an idle one.

use super::compare::Comparison;
use super::plan::Plan;
use crate::launcher::children::ChildProcess;
use anyhow::{bail, Context};
use plant::runtime::lockstep::RECONNECT_INTERVAL;
use plant::runtime::PlantPorts;
use recorder::read::command_view;
use shared::contract::ports::{sleep, termination_requested, IpcNode};
use shared::contract::Command;
use std::time::{Duration, Instant};

/// How often a progress line is printed.
pub const PROGRESS_INTERVAL: Duration = Duration::from_secs(2);

/// Timeouts and output of one replay.
#[derive(Debug, Clone, Copy)]
pub struct DriveSettings {
    /// How long to wait for a controller to attach.
    pub connect_timeout: Duration,
    /// How long to wait for the answer to one sample.
    pub answer_timeout: Duration,
    /// Print a progress line to stderr every [`PROGRESS_INTERVAL`].
    pub progress: bool,
}

/// What the loop did besides comparing.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct DriveCounts {
    /// Samples published and answered.
    pub replayed: u64,
    /// Commands that answered a sample other than the one waited for.
    pub stray_commands: u64,
}

/// Waits until a controller has attached to both services.
pub fn await_controller(
    node: &IpcNode,
    ports: &PlantPorts,
    mut child: Option<&mut ChildProcess>,
    timeout: Duration,
) -> anyhow::Result<()> {
    let deadline = Instant::now() + timeout;
    // The controller opens its state subscriber before its command
    // publisher, so a publisher means both are there.
    while ports.command.publisher_count() == 0 || ports.state.subscriber_count() == 0 {
        check_child(child.as_deref_mut(), "attaching")?;
        if Instant::now() >= deadline {
            bail!(
                "no controller attached to {} within {timeout:?}",
                ports.command.name()
            );
        }
        // Start-up only: there is no event for "a port appeared".
        if !sleep(node, Duration::from_millis(20)) {
            bail!("interrupted while waiting for the controller");
        }
    }
    ports.state.update_connections()?;
    Ok(())
}

/// Publishes every step of `plan` and compares the answers.
pub fn drive(
    node: &IpcNode,
    ports: &PlantPorts,
    plan: &Plan,
    comparison: &mut Comparison,
    mut child: Option<&mut ChildProcess>,
    settings: &DriveSettings,
) -> anyhow::Result<DriveCounts> {
    let mut counts = DriveCounts::default();
    let mut buffer = Vec::with_capacity(512);
    let mut last_progress = Instant::now();
    for (index, step) in plan.steps.iter().enumerate() {
        let k = step.sample.sequence;
        ports.state.send(step.sample)?;
        let answer = await_answer(
            node,
            ports,
            k,
            child.as_deref_mut(),
            settings.answer_timeout,
            &mut counts,
        )?;
        counts.replayed += 1;
        if let Some(recorded) = &step.recorded {
            let new = command_view(&answer, &mut buffer)
                .map_err(|e| anyhow::anyhow!("the answer to sample {k} does not decode: {e}"))?;
            comparison.add(&step.sample, recorded, &new);
        }
        if settings.progress && last_progress.elapsed() >= PROGRESS_INTERVAL {
            last_progress = Instant::now();
            eprintln!(
                "replay: {}/{} samples (k = {k}, t = {:.3} s), {} compared, {} differ",
                index + 1,
                plan.steps.len(),
                step.sample.time_s,
                comparison.compared,
                comparison.differing
            );
        }
    }
    Ok(counts)
}

/// Sleeps until the command answering sample `k` arrives.
fn await_answer(
    node: &IpcNode,
    ports: &PlantPorts,
    k: u64,
    mut child: Option<&mut ChildProcess>,
    timeout: Duration,
    counts: &mut DriveCounts,
) -> anyhow::Result<Command> {
    let deadline = Instant::now() + timeout;
    loop {
        let mut received_any = false;
        while let Some(command) = ports.command.receive()? {
            received_any = true;
            if command.answers_sequence == k {
                return Ok(command);
            }
            counts.stray_commands += 1;
        }
        let now = Instant::now();
        if now >= deadline {
            bail!("no command answered sample {k} within {timeout:?}");
        }
        let _ = ports.command.wait(RECONNECT_INTERVAL.min(deadline - now));
        if termination_requested(node) {
            bail!("interrupted while waiting for the answer to sample {k}");
        }
        check_child(child.as_deref_mut(), "answering")?;
        if !received_any {
            // As the lockstep plant: a controller that (re)connected late
            // gets the current sample from the history.
            ports
                .state
                .update_connections()
                .context("refreshing the state service")?;
            ports.state.notify()?;
        }
    }
}

/// Fails if the controller this replay started has exited.
fn check_child(child: Option<&mut ChildProcess>, doing: &str) -> anyhow::Result<()> {
    if let Some(status) = child.and_then(ChildProcess::poll) {
        bail!("the controller process exited ({status}) before {doing}");
    }
    Ok(())
}
