//! The controller process: answers every state sample of a run with a
//! command, and publishes what it computed.
//!
//! Lifecycle: create (open the state subscriber *before* the command
//! publisher, so a plant that sees the publisher knows its samples are
//! read) → step (sleep on the state event service, drain, screen each
//! sample, decide for the newest good one) → stop (on SIGINT/SIGTERM a stop
//! command answering the last sample, then drop the ports).
//!
//! The controller works from the sample alone — its sequence number, its
//! time stamp and its state — never from its own clock, so a lockstep run
//! decides exactly as `sim` does. Bad samples from a peer are turned into a
//! named event and a stop command by [`screen`]; nothing a peer sends can
//! make this process panic or exit.

mod diagnostics;
mod screen;

pub use screen::{screen, Rejection, SequenceTracker};

use crate::policy::{Policy, PolicyError};
use shared::contract::liveness::Liveness;
use shared::contract::ports::{IpcNode, PortIoError, PortOpenError, Receiver, Sender};
use shared::contract::{
    Command, Diagnostics, Event, EventCode, EventLevel, EventSource, ServiceNames, StateSample,
    COMMAND_QOS, DIAGNOSTICS_QOS, EVENTS_QOS, STATE_QOS,
};
use shared::unicycle::Unicycle;
use std::time::{Duration, Instant};

/// How long the controller sleeps between termination checks when no
/// sample arrives.
pub const IDLE_WAIT: Duration = Duration::from_millis(100);

/// The controller's ports.
pub struct ControllerPorts {
    /// State samples in.
    pub state: Receiver<StateSample>,
    /// Commands out.
    pub command: Sender<Command>,
    /// Diagnostics out.
    pub diagnostics: Sender<Diagnostics>,
    /// Events out.
    pub events: Sender<Event>,
}

impl ControllerPorts {
    /// Opens the controller's services (state subscriber first).
    pub fn open(node: &IpcNode, names: &ServiceNames) -> Result<Self, PortOpenError> {
        let state = Receiver::open(node, &names.state, &STATE_QOS)?;
        let events = Sender::open(node, &names.events, &EVENTS_QOS)?;
        let diagnostics = Sender::open(node, &names.diagnostics, &DIAGNOSTICS_QOS)?;
        let command = Sender::open(node, &names.command, &COMMAND_QOS)?;
        Ok(Self {
            state,
            command,
            diagnostics,
            events,
        })
    }
}

/// Counters of one controller run.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ControllerCounters {
    /// Samples answered with a decided command.
    pub decided: u64,
    /// Samples answered with a stop command because they were rejected.
    pub rejected: u64,
    /// Good samples not decided because a newer one was already queued.
    pub skipped: u64,
}

/// The controller: policy, ports and sequence tracking.
pub struct Controller<'a> {
    node: &'a IpcNode,
    ports: ControllerPorts,
    policy: Policy<Unicycle>,
    model: Unicycle,
    tracker: SequenceTracker,
    counters: ControllerCounters,
    commands_sent: u64,
    diagnostics: Diagnostics,
    liveness: Liveness,
    /// The launcher that started this run died or left: stop like on SIGTERM.
    launcher_gone: bool,
}

impl<'a> Controller<'a> {
    /// A controller over open ports.
    pub fn new(
        node: &'a IpcNode,
        ports: ControllerPorts,
        policy: Policy<Unicycle>,
        model: Unicycle,
        liveness: Liveness,
    ) -> Self {
        Self {
            node,
            ports,
            policy,
            model,
            tracker: SequenceTracker::default(),
            counters: ControllerCounters::default(),
            commands_sent: 0,
            diagnostics: Diagnostics::empty(0, 0.0),
            liveness,
            launcher_gone: false,
        }
    }

    /// Checks the run's peers (if due, or at once with `force`), reports
    /// each change as an event and removes dead peers' stale resources.
    /// When a new plant appears (a restarted plant numbers its samples from
    /// 0 again) the sequence tracker starts afresh; returns whether it did.
    fn check_peers(&mut self, force: bool) -> bool {
        if !force && !self.liveness.due(Instant::now()) {
            return false;
        }
        let mut plant_appeared = false;
        let result = self.liveness.check().map(|changes| {
            for change in changes {
                plant_appeared |= !change.is_gone() && change.role() == "plant";
                self.launcher_gone |= change.is_gone() && change.role() == "launcher";
                let event = change.event(EventSource::Controller, f64::NAN, u64::MAX);
                let _ = self.ports.events.send(event);
            }
        });
        if let Err(error) = result {
            let text = error.to_string();
            self.event(
                EventLevel::Warn,
                EventCode::PeerGone,
                f64::NAN,
                u64::MAX,
                &text,
            );
        }
        if plant_appeared {
            self.tracker = SequenceTracker::default();
        }
        plant_appeared
    }

    /// Runs until a termination signal; then sends a stop command
    /// answering the last sample seen.
    pub fn run(&mut self) -> Result<ControllerCounters, PortIoError> {
        self.event(
            EventLevel::Info,
            EventCode::Started,
            f64::NAN,
            u64::MAX,
            "controller started",
        );
        loop {
            let mut newest: Option<(StateSample, Instant)> = None;
            while let Some(sample) = self.ports.state.receive()? {
                let received = Instant::now();
                let mut verdict = screen(&sample, &mut self.tracker, &self.model);
                if matches!(
                    verdict,
                    Err(Rejection::OutOfOrder { .. } | Rejection::Repeated(_))
                ) && self.check_peers(true)
                {
                    // A restarted plant: its samples count from 0 again.
                    newest = None;
                    verdict = screen(&sample, &mut self.tracker, &self.model);
                }
                match verdict {
                    Ok(()) => {
                        if newest.replace((sample, received)).is_some() {
                            self.counters.skipped += 1;
                        }
                    }
                    Err(rejection) => self.reject(&sample, rejection, received)?,
                }
            }
            if let Some((sample, received)) = newest {
                self.decide(&sample, received)?;
            }
            self.check_peers(false);
            let _ = self.ports.state.wait(IDLE_WAIT);
            if self.launcher_gone || self.node.wait(Duration::ZERO).is_err() {
                break;
            }
        }
        if let Some(last) = self.tracker.last() {
            let mut stop = Command::stop(last, 2, EventCode::Stopping as u32);
            stop.command_sequence = self.commands_sent;
            self.ports.command.send(stop)?;
        }
        self.event(
            EventLevel::Info,
            EventCode::Stopping,
            f64::NAN,
            u64::MAX,
            &format!(
                "controller stopping: {} decided, {} rejected, {} skipped",
                self.counters.decided, self.counters.rejected, self.counters.skipped
            ),
        );
        Ok(self.counters)
    }

    fn send_command(&mut self, mut command: Command, received: Instant) -> Result<(), PortIoError> {
        command.command_sequence = self.commands_sent;
        command.compute_time_us = received.elapsed().as_secs_f64() * 1e6;
        self.ports.command.send(command)?;
        self.commands_sent += 1;
        Ok(())
    }

    /// Answers a rejected sample with a stop command and a named event. A
    /// final sample (`FINAL` flag) is "rejected" as an info event: the run
    /// is over and the plant's last command must be a stop.
    fn reject(
        &mut self,
        sample: &StateSample,
        rejection: Rejection,
        received: Instant,
    ) -> Result<(), PortIoError> {
        let code = rejection.code();
        self.send_command(Command::stop(sample.sequence, 2, code as u32), received)?;
        let level = if rejection.is_final() {
            EventLevel::Info
        } else {
            self.counters.rejected += 1;
            EventLevel::Warn
        };
        self.event(
            level,
            code,
            sample.time_s,
            sample.sequence,
            &format!(
                "sample {}: {rejection}; answered with a stop command",
                sample.sequence
            ),
        );
        Ok(())
    }

    fn decide(&mut self, sample: &StateSample, received: Instant) -> Result<(), PortIoError> {
        let x = Unicycle::state(sample.state[0], sample.state[1], sample.state[2]);
        match self.policy.decide(&x) {
            Ok(decision) => {
                let command = Command::apply(sample.sequence, decision.control.as_slice())
                    .unwrap_or_else(|_| {
                        Command::stop(sample.sequence, 2, EventCode::PolicyFailed as u32)
                    });
                self.send_command(command, received)?;
                self.counters.decided += 1;
                diagnostics::fill(&mut self.diagnostics, sample, &decision, &self.policy);
                self.ports.diagnostics.send(self.diagnostics)?;
                Ok(())
            }
            Err(error) => self.reject(
                sample,
                Rejection::Policy(policy_error_text(&error)),
                received,
            ),
        }
    }

    fn event(&self, level: EventLevel, code: EventCode, time_s: f64, sequence: u64, text: &str) {
        // An event that cannot be published is dropped: it must not stop
        // the controller from answering samples.
        let _ = self.ports.events.send(Event::new(
            EventSource::Controller,
            level,
            code,
            time_s,
            sequence,
            text,
        ));
    }
}

fn policy_error_text(error: &PolicyError) -> String {
    error.to_string()
}
