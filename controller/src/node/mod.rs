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
mod intake;
mod plant_lives;
mod screen;

pub use intake::{Action, Intake, Origin};
pub use plant_lives::{EndedPlant, PlantLives};
pub use screen::{screen, Rejection, SequenceTracker};

use crate::policy::{Policy, PolicyError};
use crate::solver::SolverModel;
use shared::contract::handshake::STALL_INTERVALS;
use shared::contract::liveness::{Liveness, PeerChange};
use shared::contract::ports::{IpcNode, PortIoError, PortOpenError, Receiver, Sender};
use shared::contract::{
    Command, Diagnostics, Event, EventCode, EventLevel, EventSource, PlantReport,
    ScenarioAnnouncement, ServiceNames, StateSample, COMMAND_QOS, DIAGNOSTICS_QOS, EVENTS_QOS,
    HANDSHAKE_QOS, STATE_QOS,
};
use shared::unicycle::{Unicycle, CONTROL_DIM, DISTURBANCE_DIM, STATE_DIM};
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
    /// The plant's handshake report in.
    pub plant_report: Receiver<PlantReport>,
    /// The run's scenario out (the handshake).
    pub scenario: Sender<ScenarioAnnouncement>,
}

impl ControllerPorts {
    /// Opens the controller's services: the report and state subscribers
    /// first, the scenario publisher last, so a plant that has read the
    /// scenario knows its report and samples are read.
    pub fn open(node: &IpcNode, names: &ServiceNames) -> Result<Self, PortOpenError> {
        let plant_report = Receiver::open(node, &names.plant_report, &HANDSHAKE_QOS)?;
        let state = Receiver::open(node, &names.state, &STATE_QOS)?;
        let events = Sender::open(node, &names.events, &EVENTS_QOS)?;
        let diagnostics = Sender::open(node, &names.diagnostics, &DIAGNOSTICS_QOS)?;
        let command = Sender::open(node, &names.command, &COMMAND_QOS)?;
        let scenario = Sender::open(node, &names.scenario, &HANDSHAKE_QOS)?;
        Ok(Self {
            state,
            command,
            diagnostics,
            events,
            plant_report,
            scenario,
        })
    }
}

/// Counters of one controller run (in the contract: its `stopping` event
/// carries them, and `recorder verify` reads them back).
pub use shared::contract::ControllerCounters;

/// The controller: policy, ports and sample intake.
pub struct Controller<
    'a,
    D = Unicycle,
    const N: usize = STATE_DIM,
    const M: usize = CONTROL_DIM,
    const P: usize = DISTURBANCE_DIM,
> {
    node: &'a IpcNode,
    ports: ControllerPorts,
    policy: Policy<D, N, M, P>,
    intake: Intake<D, N, M, P>,
    announcement: ScenarioAnnouncement,
    counters: ControllerCounters,
    commands_sent: u64,
    diagnostics: Diagnostics,
    liveness: Liveness,
    peers: PeerState,
    actions: Vec<Action>,
    /// The last command sent: the sequence it answers, and whether a stop.
    last_answer: Option<(u64, bool)>,
    /// When the newest sample arrived (realtime stall detection).
    last_arrival: Option<Instant>,
    stalled: bool,
    final_seen: bool,
}

/// What the controller keeps from the liveness checks.
#[derive(Debug, Default)]
struct PeerState {
    /// A new plant node appeared and no restart has used that yet.
    new_plant: bool,
    /// The launcher that started this run died or left: stop like on SIGTERM.
    launcher_gone: bool,
    /// The plants served and whether their end was reported.
    plants: PlantLives,
}

/// Checks the run's peers: publishes each change as an event, notes a new
/// plant node, a gone launcher and which plants were seen and gone.
/// `list_now`: list the nodes on this thread now (a restart must be
/// confirmed at once); else take the background lister's latest listing.
fn check_peers(
    liveness: &mut Liveness,
    peers: &mut PeerState,
    list_now: bool,
    publish: &mut dyn FnMut(Event),
) {
    let checked = if list_now {
        liveness.check()
    } else {
        liveness.check_if_due(Instant::now())
    };
    match checked {
        Ok(changes) => {
            for change in changes {
                match change {
                    PeerChange::Appeared { role, pid } if role == "plant" => {
                        peers.new_plant = true;
                        peers.plants.seen(*pid);
                    }
                    PeerChange::Died { role, pid, .. } | PeerChange::Left { role, pid }
                        if role == "plant" =>
                    {
                        peers.plants.gone(*pid)
                    }
                    _ => {}
                }
                peers.launcher_gone |= change.is_gone() && change.role() == "launcher";
                publish(change.event(EventSource::Controller, f64::NAN, u64::MAX));
            }
        }
        Err(error) => publish(Event::new(
            EventSource::Controller,
            EventLevel::Warn,
            EventCode::PeerGone,
            f64::NAN,
            u64::MAX,
            &error.to_string(),
        )),
    }
}

/// Asked when a sample goes backwards from a new publisher: lists the nodes
/// now; a new plant node confirms the restart. Then every plant it replaced
/// whose end no listing reported gets its `peer_gone` (see
/// [`plant_lives`]). Returns whether the restart is confirmed.
fn confirm_restart(
    liveness: &mut Liveness,
    peers: &mut PeerState,
    publish: &mut dyn FnMut(Event),
) -> bool {
    check_peers(liveness, peers, true, publish);
    if !std::mem::take(&mut peers.new_plant) {
        return false;
    }
    let alive: Vec<u32> = liveness
        .alive()
        .filter(|(role, _)| *role == "plant")
        .map(|(_, pid)| pid)
        .collect();
    for ended in peers.plants.restarted(alive) {
        publish(Event::new(
            EventSource::Controller,
            EventLevel::Warn,
            EventCode::PeerGone,
            f64::NAN,
            u64::MAX,
            &ended.describe(),
        ));
    }
    true
}

impl<'a, D, const N: usize, const M: usize, const P: usize> Controller<'a, D, N, M, P>
where
    D: SolverModel<N, M, P> + Clone + Send + Sync + 'static,
{
    /// A controller over open ports, planning with the scenario
    /// `announcement` describes (it is published at [`Controller::run`]
    /// and every sample is checked against it).
    pub fn new(
        node: &'a IpcNode,
        ports: ControllerPorts,
        policy: Policy<D, N, M, P>,
        model: D,
        liveness: Liveness,
        announcement: ScenarioAnnouncement,
    ) -> Self {
        let mut intake = Intake::new(model);
        intake.expect(announcement);
        Self {
            node,
            ports,
            policy,
            intake,
            announcement,
            counters: ControllerCounters::default(),
            commands_sent: 0,
            diagnostics: Diagnostics::empty(0, 0.0),
            liveness,
            peers: PeerState::default(),
            actions: Vec::with_capacity(16),
            last_answer: None,
            last_arrival: None,
            stalled: false,
            final_seen: false,
        }
    }

    /// Runs until a termination signal; then answers what is still queued
    /// (a final sample with its stop, anything else with a stop of reason
    /// `stopping`) and stops the plant.
    pub fn run(&mut self) -> Result<ControllerCounters, PortIoError> {
        self.ports.scenario.send(self.announcement)?;
        self.event(
            EventLevel::Info,
            EventCode::Started,
            f64::NAN,
            u64::MAX,
            "controller started; scenario announced",
        );
        let stall_after =
            Duration::from_secs_f64((STALL_INTERVALS * self.announcement.delta_s).max(1e-3));
        loop {
            self.drain(false)?;
            if self.liveness.due(Instant::now()) {
                let events = &self.ports.events;
                check_peers(&mut self.liveness, &mut self.peers, false, &mut |event| {
                    let _ = events.send(event);
                });
                // A plant or recorder that opened the scenario later gets
                // the history.
                let _ = self.ports.scenario.update_connections();
            }
            let mut wait = IDLE_WAIT;
            if let (false, Some(at)) = (self.announcement.lockstep(), self.last_arrival) {
                let silent = at.elapsed();
                if silent >= stall_after && !self.stalled && !self.final_seen {
                    self.stalled = true;
                    let last = self.intake.last().unwrap_or(u64::MAX);
                    self.event(
                        EventLevel::Warn,
                        EventCode::PlantStalled,
                        last as f64 * self.announcement.delta_s,
                        last,
                        &format!(
                            "no sample for {:.3} s (> {STALL_INTERVALS} δ) after sample {last}",
                            silent.as_secs_f64()
                        ),
                    );
                }
                if !self.stalled {
                    wait = wait.min(stall_after.saturating_sub(silent) + Duration::from_millis(1));
                }
            }
            let _ = self.ports.state.wait(wait);
            if self.peers.launcher_gone || self.node.wait(Duration::ZERO).is_err() {
                break;
            }
        }
        // A final sample that arrived with the signal must still
        // get its answer, not a stop for the sample before it.
        self.drain(true)?;
        if let Some(last) = self.intake.last() {
            if self.last_answer != Some((last, true)) {
                let mut stop = Command::stop(last, M, EventCode::Stopping as u32);
                stop.command_sequence = self.commands_sent;
                self.ports.command.send(stop)?;
            }
        }
        self.event(
            EventLevel::Info,
            EventCode::Stopping,
            f64::NAN,
            u64::MAX,
            &self.counters.stopping_text(),
        );
        Ok(self.counters)
    }

    /// Checks the plant's reports against the announcement.
    fn drain_reports(&mut self) -> Result<(), PortIoError> {
        while let Some(report) = self.ports.plant_report.receive()? {
            self.peers.plants.seen(report.pid);
            match self.announcement.compare(&report) {
                Ok(warning) => {
                    self.event(
                        EventLevel::Info,
                        EventCode::HandshakeConfirmed,
                        f64::NAN,
                        u64::MAX,
                        &report.describe(),
                    );
                    if let Some(text) = warning {
                        self.event(EventLevel::Warn, EventCode::X0Differs, 0.0, 0, &text);
                    }
                }
                Err(mismatch) => {
                    self.intake.refuse(EventCode::HandshakeMismatch);
                    self.event(
                        EventLevel::Error,
                        EventCode::HandshakeMismatch,
                        f64::NAN,
                        u64::MAX,
                        &format!("run refused: {mismatch} (plant '{}')", report.name()),
                    );
                }
            }
        }
        Ok(())
    }

    /// Drains the state subscriber: answers every rejected sample at once,
    /// then decides the newest accepted one (or, when `stopping`, answers it
    /// with a stop of reason `stopping`).
    fn drain(&mut self, stopping: bool) -> Result<(), PortIoError> {
        self.drain_reports()?;
        let mut pending_at = None;
        while let Some((sample, origin)) = self.ports.state.receive_with_origin()? {
            let received = Instant::now();
            shared::timeline::stamp(shared::timeline::Stage::Wake, sample.sequence);
            self.last_arrival = Some(received);
            self.stalled = false;
            self.final_seen |= sample.has(shared::contract::state_flags::FINAL);
            let mut actions = std::mem::take(&mut self.actions);
            let had_pending = pending_at.is_some();
            {
                let (liveness, peers) = (&mut self.liveness, &mut self.peers);
                let events = &self.ports.events;
                let mut appeared = || {
                    confirm_restart(liveness, peers, &mut |event| {
                        let _ = events.send(event);
                    })
                };
                self.intake
                    .offer(sample, origin, &mut appeared, &mut |a| actions.push(a));
            }
            for action in actions.drain(..) {
                self.act(action, received)?;
            }
            self.actions = actions;
            if self.intake_has_pending(&sample) {
                if had_pending {
                    self.counters.skipped += 1;
                }
                pending_at = Some(received);
            }
        }
        if let Some(sample) = self.intake.take_pending() {
            let received = pending_at.unwrap_or_else(Instant::now);
            if stopping {
                let stop = Command::stop(sample.sequence, M, EventCode::Stopping as u32);
                self.send_command(stop, received)?;
            } else {
                self.decide(&sample, received)?;
            }
        }
        Ok(())
    }

    fn intake_has_pending(&mut self, sample: &StateSample) -> bool {
        // `take_pending` + put back is avoided: peek by sequence.
        self.intake
            .pending_sequence()
            .is_some_and(|k| k == sample.sequence)
    }

    fn act(&mut self, action: Action, received: Instant) -> Result<(), PortIoError> {
        match action {
            Action::Stop(sample, rejection) => self.reject(&sample, rejection, received),
            Action::Note(sample, rejection) => {
                self.counters.rejected += 1;
                self.event(
                    EventLevel::Warn,
                    rejection.code(),
                    sample.time_s,
                    sample.sequence,
                    &format!(
                        "sample {}: {rejection}; already answered, not answered again",
                        sample.sequence
                    ),
                );
                Ok(())
            }
            Action::Gap { from, to, time_s } => {
                self.event(
                    EventLevel::Warn,
                    EventCode::SampleGap,
                    time_s,
                    to,
                    &format!(
                        "sequence {from} -> {to}: {} samples never arrived ({:.3} s of plant time)",
                        to - from - 1,
                        (to - from - 1) as f64 * self.announcement.delta_s
                    ),
                );
                Ok(())
            }
        }
    }

    fn send_command(&mut self, mut command: Command, received: Instant) -> Result<(), PortIoError> {
        command.command_sequence = self.commands_sent;
        command.compute_time_us = received.elapsed().as_secs_f64() * 1e6;
        shared::timeline::stamp(shared::timeline::Stage::Send, command.answers_sequence);
        self.ports.command.send(command)?;
        self.commands_sent += 1;
        self.last_answer = Some((
            command.answers_sequence,
            command.status == shared::contract::command_status::STOP,
        ));
        Ok(())
    }

    /// Answers a rejected sample with a stop command and a named event. A
    /// final sample (`FINAL` flag) is "rejected" as an info event: the run
    /// is over and the plant's last command must be a stop. A contract
    /// mismatch is an error event (the launcher ends the run on it); the
    /// event goes out before the stop, so whoever sees the stop can already
    /// read why.
    fn reject(
        &mut self,
        sample: &StateSample,
        rejection: Rejection,
        received: Instant,
    ) -> Result<(), PortIoError> {
        let code = rejection.code();
        let level = if rejection.is_final() {
            EventLevel::Info
        } else if code.is_contract_mismatch() && !matches!(rejection, Rejection::Refused(_)) {
            self.counters.rejected += 1;
            EventLevel::Error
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
        self.send_command(Command::stop(sample.sequence, M, code as u32), received)
    }

    fn decide(&mut self, sample: &StateSample, received: Instant) -> Result<(), PortIoError> {
        let x = screen::state_of(self.intake.model(), sample);
        let decided = self.policy.decide(&x);
        shared::timeline::stamp(shared::timeline::Stage::Decide, sample.sequence);
        match decided {
            Ok(decision) => {
                let command = Command::apply(sample.sequence, decision.control.as_slice())
                    .unwrap_or_else(|_| {
                        Command::stop(sample.sequence, M, EventCode::PolicyFailed as u32)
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
        use shared::timeline::{span, Stage};
        span(Stage::EventBegin, Stage::EventEnd, || {
            let event = Event::new(EventSource::Controller, level, code, time_s, sequence, text);
            let _ = self.ports.events.send(event);
        });
    }
}

fn policy_error_text(error: &PolicyError) -> String {
    error.to_string()
}

#[cfg(test)]
mod tests {
    use super::*;
    use shared::contract::ports::create_run_node;

    fn codes(events: &[Event], code: EventCode) -> Vec<&Event> {
        events
            .iter()
            .filter(|event| event.event_code() == Some(code))
            .collect()
    }

    /// A controller of run `run` watching its peers: its own node, its
    /// liveness checks, what it keeps from them, and the events it
    /// published (after a first listing, before any plant exists).
    struct Watch {
        _me: IpcNode,
        liveness: Liveness,
        peers: PeerState,
        events: Vec<Event>,
    }

    impl Watch {
        fn new(run: &str) -> Self {
            let me = create_run_node(run, "controller").unwrap();
            let mut watch = Self {
                liveness: Liveness::new(&me, run),
                _me: me,
                peers: PeerState::default(),
                events: Vec::new(),
            };
            watch.check();
            watch
        }

        /// A listing now, as the loop's peer check.
        fn check(&mut self) {
            let events = &mut self.events;
            check_peers(&mut self.liveness, &mut self.peers, true, &mut |e| {
                events.push(e)
            });
        }

        /// A backwards sample: is the plant's restart confirmed?
        fn confirm_restart(&mut self) -> bool {
            let events = &mut self.events;
            confirm_restart(&mut self.liveness, &mut self.peers, &mut |e| events.push(e))
        }

        fn codes(&self, code: EventCode) -> Vec<&Event> {
            codes(&self.events, code)
        }
    }

    /// The killed plant's node can vanish between two listings (another
    /// process removes the dead node first): the restart must still report
    /// it gone, with the pid of its handshake report.
    #[test]
    fn a_plant_no_listing_showed_gets_its_peer_gone_at_the_restart() {
        let run = format!("controller-restart-{}", std::process::id());
        let mut watch = Watch::new(&run);
        // The first plant reports (an invented pid: both plants of this
        // test live in this process), runs and is gone before any listing.
        let first = create_run_node(&run, "plant").unwrap();
        watch.peers.plants.seen(4_000_001);
        drop(first);
        let restarted = create_run_node(&run, "plant").unwrap();
        watch.peers.plants.seen(std::process::id());
        assert!(watch.confirm_restart());
        assert_eq!(watch.codes(EventCode::PeerAppeared).len(), 1);
        let gone = watch.codes(EventCode::PeerGone);
        assert_eq!(gone.len(), 1, "{:?}", watch.events);
        assert!(gone[0].text().contains("pid 4000001"), "{}", gone[0].text());
        // The restarted plant is not reported gone while it lives, and a
        // backwards sample without a new plant node confirms nothing.
        watch.events.clear();
        assert!(!watch.confirm_restart());
        assert!(watch.events.is_empty(), "{:?}", watch.events);
        drop(restarted);
    }

    /// A plant a listing saw leave is reported once, by that listing.
    #[test]
    fn a_plant_seen_leaving_is_not_reported_twice() {
        let run = format!("controller-restart-seen-{}", std::process::id());
        let mut watch = Watch::new(&run);
        let first = create_run_node(&run, "plant").unwrap();
        watch.check();
        drop(first);
        watch.check();
        let _restarted = create_run_node(&run, "plant").unwrap();
        assert!(watch.confirm_restart());
        assert_eq!(
            watch.codes(EventCode::PeerGone).len(),
            1,
            "{:?}",
            watch.events
        );
        assert_eq!(watch.codes(EventCode::PeerAppeared).len(), 2);
    }
}
