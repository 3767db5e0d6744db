//! The conformance run: this process takes the controller's side (and the
//! launcher's: it announces the scenario) of one run and drives the plant
//! through a fixed script of commands, recording everything it sees. The
//! rules ([`super::rules`]) then judge the record.
//!
//! The script (sample numbers of the plant, [`Probe`]):
//!
//! * every sample is answered with `APPLY` [`FORWARD`] (straight ahead), so
//!   the state's motion over an interval shows which command was held;
//! * **STOP** — sample [`STOP_AT`] is answered with a `STOP`;
//! * **stale and future commands** — lockstep: sample [`STALE_AT`] first
//!   gets a command answering `k − 1` ([`BACKWARD`]) and one answering
//!   `k + 3` ([`TURN`]); the plant must not advance for [`quiet`] before the
//!   real answer. Realtime: samples [`STALE_WINDOW`] get their answer, then
//!   a command answering `k − 3` and one answering `k + 5`; the plant must
//!   keep holding the answer;
//! * **watchdog** (realtime) — samples [`SILENCE`] get no answer at all;
//! * **FINAL** — the time-limit sample is answered with a `STOP` (reason
//!   `time_limit`); then the plant must publish nothing more and leave.

use super::ConformanceError;
use shared::contract::handshake::{PlantReport, ScenarioAnnouncement};
use shared::contract::liveness::Liveness;
use shared::contract::ports::{create_run_node, IpcNode, Receiver, Sender};
use shared::contract::{
    command_status, Command, Event, EventCode, GroundTruth, ServiceNames, StateSample, COMMAND_QOS,
    EVENTS_QOS, GROUND_TRUTH_QOS, HANDSHAKE_QOS, STATE_QOS,
};
use std::ops::Range;
use std::time::{Duration, Instant};

/// Straight ahead: both wheels at 0.3.
pub const FORWARD: [f64; 2] = [0.3, 0.3];
/// Backwards (sent as the stale command).
pub const BACKWARD: [f64; 2] = [-0.3, -0.3];
/// Turning on the spot (sent as the future command).
pub const TURN: [f64; 2] = [0.5, -0.5];
/// The sample answered with a `STOP` (before the stale probe: a lockstep
/// plant that advances on stale commands runs ahead of the answers after
/// it, which must not fail the STOP rule as well).
pub const STOP_AT: u64 = 10;
/// Lockstep: the sample that gets a stale and a future command first.
pub const STALE_AT: u64 = 20;
/// Realtime: the samples that get a stale and a future command after their
/// answer.
pub const STALE_WINDOW: Range<u64> = 20..24;
/// Realtime: the samples left unanswered (the watchdog must trip).
pub const SILENCE: Range<u64> = 30..34;
/// The script needs the time-limit sample after all probes.
pub const MIN_FINAL_SEQUENCE: u64 = 40;
/// How long the plant may take to leave after its final sample.
pub const LEAVE_TIMEOUT: Duration = Duration::from_secs(5);
/// How long samples after FINAL are watched for.
pub const AFTER_FINAL: Duration = Duration::from_secs(1);

/// Lockstep: how long the plant must not advance on a stale or future
/// command alone: `max(5 δ, 0.2 s)`.
pub fn quiet(delta_s: f64) -> Duration {
    Duration::from_secs_f64((5.0 * delta_s).max(0.2))
}

/// What the session saw.
#[derive(Debug, Clone, Default)]
pub struct Record {
    /// The newest plant report (none: never received).
    pub report: Option<PlantReport>,
    /// Reports received in all (a plant publishes one per start).
    pub reports: usize,
    /// Every state sample, in arrival order (exact redeliveries dropped).
    pub samples: Vec<StateSample>,
    /// Ground truth (a simulator only).
    pub truths: Vec<GroundTruth>,
    /// The plant's events.
    pub events: Vec<Event>,
    /// Lockstep: a sample that arrived while only a stale or future
    /// command answered [`STALE_AT`].
    pub advanced_on_stale: Option<u64>,
    /// The final sample's number, once answered.
    pub final_answered: Option<u64>,
    /// Samples that arrived after the answer to `FINAL`.
    pub after_final: Vec<u64>,
    /// Pids of nodes named `mmpc/<run_id>/plant` seen while samples flowed.
    pub plant_pids: Vec<u32>,
    /// The plant node left after the final sample: `Some(true)` cleanly,
    /// `Some(false)` dead (no cleanup), `None` still there.
    pub left_cleanly: Option<bool>,
}

/// The run's ports on the controller's side.
struct Ports {
    node: IpcNode,
    scenario: Sender<ScenarioAnnouncement>,
    report: Receiver<PlantReport>,
    state: Receiver<StateSample>,
    command: Sender<Command>,
    truth: Receiver<GroundTruth>,
    events: Receiver<Event>,
}

impl Ports {
    fn open(run_id: &str) -> Result<Self, ConformanceError> {
        let names =
            ServiceNames::new(run_id).map_err(|e| ConformanceError::RunId(e.to_string()))?;
        let node = create_run_node(run_id, "controller")?;
        Ok(Self {
            scenario: Sender::open(&node, &names.scenario, &HANDSHAKE_QOS)?,
            report: Receiver::open(&node, &names.plant_report, &HANDSHAKE_QOS)?,
            state: Receiver::open(&node, &names.state, &STATE_QOS)?,
            command: Sender::open(&node, &names.command, &COMMAND_QOS)?,
            truth: Receiver::open(&node, &names.ground_truth, &GROUND_TRUTH_QOS)?,
            events: Receiver::open(&node, &names.events, &EVENTS_QOS)?,
            node,
        })
    }

    fn send(&self, command: Command) -> Result<(), ConformanceError> {
        self.command.send(command)?;
        Ok(())
    }
}

fn apply(answers: u64, control: [f64; 2]) -> Command {
    let mut command = Command::stop(answers, 2, 0);
    command.status = command_status::APPLY;
    command.control[..2].copy_from_slice(&control);
    command
}

/// Runs the script against the plant of `announcement.run_id()`; `wait` is
/// how long the plant may take to send its first sample.
pub fn run(
    announcement: &ScenarioAnnouncement,
    wait: Duration,
    progress: &mut dyn FnMut(&str),
) -> Result<Record, ConformanceError> {
    let run_id = announcement.run_id().to_string();
    let ports = Ports::open(&run_id)?;
    let mut liveness = Liveness::new(&ports.node, &run_id);
    ports.scenario.send(*announcement)?;
    ports.scenario.notify()?;
    let mut session = Session {
        ports,
        announcement: *announcement,
        record: Record::default(),
        deferred: None,
        next_refresh: Instant::now(),
    };
    let first_deadline = Instant::now() + wait;
    let final_sequence = announcement.final_sequence();
    // Generous: the whole script at δ per sample, in realtime, plus the
    // quiet waits of lockstep and a loaded machine.
    let run_limit = Duration::from_secs_f64(final_sequence as f64 * announcement.delta_s * 20.0)
        + Duration::from_secs(30);
    let mut run_deadline = None;
    loop {
        let now = Instant::now();
        if session.record.samples.is_empty() && now > first_deadline {
            progress("no state sample from the plant: giving up");
            break;
        }
        if !session.record.samples.is_empty() && run_deadline.is_none() {
            progress("the plant publishes: running the script");
            run_deadline = Some(now + run_limit);
        }
        if run_deadline.is_some_and(|d| now > d) {
            progress("the script did not end in time (no final sample)");
            break;
        }
        if shared::contract::ports::termination_requested(&session.ports.node) {
            return Err(ConformanceError::Interrupted);
        }
        session.step(&mut liveness)?;
        if session.record.final_answered.is_some() {
            break;
        }
    }
    if let Some(k) = session.record.final_answered {
        progress(&format!(
            "final sample {k} answered; watching the plant leave"
        ));
        session.watch_leaving(&mut liveness)?;
    }
    Ok(session.record)
}

struct Session {
    ports: Ports,
    announcement: ScenarioAnnouncement,
    record: Record,
    /// Lockstep: the real answer to [`STALE_AT`], sent when due.
    deferred: Option<(Instant, Command)>,
    next_refresh: Instant,
}

impl Session {
    /// One pass: refresh, drain every port, answer new samples.
    fn step(&mut self, liveness: &mut Liveness) -> Result<(), ConformanceError> {
        let now = Instant::now();
        if now >= self.next_refresh {
            self.next_refresh = now + Duration::from_millis(200);
            self.ports.scenario.update_connections()?;
            self.note_plant_nodes(liveness);
        }
        self.drain_side_channels()?;
        while let Some(sample) = self.ports.state.receive()? {
            if self.record.samples.last() == Some(&sample) {
                continue; // a redelivery of the current sample (history 1)
            }
            self.record.samples.push(sample);
            if self.record.final_answered.is_some() {
                self.record.after_final.push(sample.sequence);
                continue;
            }
            if self.deferred.is_some() {
                self.record.advanced_on_stale.get_or_insert(sample.sequence);
            }
            self.answer(&sample)?;
        }
        if let Some((due, command)) = self.deferred {
            if Instant::now() >= due {
                self.deferred = None;
                self.ports.send(command)?;
            }
        }
        let timeout = match self.deferred {
            Some((due, _)) => due.saturating_duration_since(Instant::now()),
            None => Duration::from_millis(5),
        };
        let _ = self.ports.state.wait(timeout.min(Duration::from_millis(5)));
        Ok(())
    }

    fn drain_side_channels(&mut self) -> Result<(), ConformanceError> {
        while let Some(report) = self.ports.report.receive()? {
            self.record.report = Some(report);
            self.record.reports += 1;
        }
        while let Some(truth) = self.ports.truth.receive()? {
            self.record.truths.push(truth);
        }
        while let Some(event) = self.ports.events.receive()? {
            if event.source == shared::contract::EventSource::Plant as u32 {
                self.record.events.push(event);
            }
        }
        Ok(())
    }

    fn note_plant_nodes(&mut self, liveness: &mut Liveness) {
        if liveness.check().is_err() {
            return;
        }
        for (role, pid) in liveness.alive() {
            if role == "plant" && !self.record.plant_pids.contains(&pid) {
                self.record.plant_pids.push(pid);
            }
        }
    }

    /// The script's answer to `sample`.
    fn answer(&mut self, sample: &StateSample) -> Result<(), ConformanceError> {
        let k = sample.sequence;
        if sample.has(shared::contract::state_flags::FINAL) {
            let reason = EventCode::TimeLimit as u32;
            self.ports.send(Command::stop(k, 2, reason))?;
            self.record.final_answered = Some(k);
            return Ok(());
        }
        if k == STOP_AT {
            return self.ports.send(Command::stop(k, 2, 0));
        }
        if self.announcement.lockstep() {
            if k == STALE_AT {
                self.ports.send(apply(k - 1, BACKWARD))?;
                self.ports.send(apply(k + 3, TURN))?;
                let due = Instant::now() + quiet(self.announcement.delta_s);
                self.deferred = Some((due, apply(k, FORWARD)));
                return Ok(());
            }
            return self.ports.send(apply(k, FORWARD));
        }
        if SILENCE.contains(&k) {
            return Ok(());
        }
        self.ports.send(apply(k, FORWARD))?;
        if STALE_WINDOW.contains(&k) {
            self.ports.send(apply(k - 3, BACKWARD))?;
            self.ports.send(apply(k + 5, TURN))?;
        }
        Ok(())
    }

    /// After the final answer: samples that still come, and the plant node
    /// leaving.
    fn watch_leaving(&mut self, liveness: &mut Liveness) -> Result<(), ConformanceError> {
        let started = Instant::now();
        while started.elapsed() < LEAVE_TIMEOUT {
            self.drain_side_channels()?;
            while let Some(sample) = self.ports.state.receive()? {
                if self.record.samples.last() != Some(&sample) {
                    self.record.samples.push(sample);
                    self.record.after_final.push(sample.sequence);
                }
            }
            if let Ok(changes) = liveness.check() {
                for change in changes {
                    if change.role() == "plant" && change.is_gone() {
                        let clean =
                            matches!(change, shared::contract::liveness::PeerChange::Left { .. });
                        self.record.left_cleanly.get_or_insert(clean);
                    }
                }
            }
            let plant_alive = liveness.alive().any(|(role, _)| role == "plant");
            if !plant_alive && started.elapsed() >= AFTER_FINAL {
                if self.record.left_cleanly.is_none() && !self.record.plant_pids.is_empty() {
                    self.record.left_cleanly = Some(true);
                }
                break;
            }
            let _ = self.ports.state.wait(Duration::from_millis(50));
        }
        Ok(())
    }
}
