//! The runtime's side of the contract: the run's services, waits, signals
//! and peer liveness, behind one trait.
//!
//! [`IpcIo`] is the real thing (iceoryx2 ports, the node's signal handling,
//! [`Liveness`]). The trait exists so that the realtime and lockstep loops
//! can be run in a unit test against scripted commands and a
//! [`ManualClock`](super::ManualClock): the test's I/O advances the clock
//! when the loop waits, so every deadline is hit exactly and nothing sleeps.

use shared::contract::handshake::ReportPublisher;
use shared::contract::liveness::Liveness;
use shared::contract::ports::{IpcNode, PortIoError, PortOpenError, Receiver, Sender};
use shared::contract::{
    Command, Event, EventCode, EventLevel, EventSource, GroundTruth, PlantReport, ServiceNames,
    StateSample, COMMAND_QOS, EVENTS_QOS, GROUND_TRUTH_QOS, RECORDER_PROGRESS_QOS, STATE_QOS,
};
use std::time::Duration;

/// What a liveness check found that the runtime acts on.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct PeerReport {
    /// A controller node appeared (a restarted controller): lockstep
    /// re-sends the current sample at once.
    pub controller_appeared: bool,
    /// The run's launcher died or left: stop as on SIGTERM (no orphan).
    pub launcher_gone: bool,
}

/// The contract I/O the runtime needs.
pub trait ContractIo {
    /// Publishes a state sample (and notifies).
    fn send_state(&mut self, sample: StateSample) -> Result<(), PortIoError>;
    /// Publishes the ground truth of an interval (simulators only).
    fn send_ground_truth(&mut self, truth: GroundTruth) -> Result<(), PortIoError>;
    /// Publishes an event; a failure is dropped (not worth stopping for).
    fn send_event(&mut self, event: Event);
    /// The next received command, if any.
    fn receive_command(&mut self) -> Result<Option<Command>, PortIoError>;
    /// Sleeps until a command may have arrived or `timeout` passed, with
    /// millisecond accuracy (realtime). `Err(Terminated)` on a signal.
    fn wait_for_command(&mut self, timeout: Duration) -> Result<(), PortIoError>;
    /// Like [`wait_for_command`](Self::wait_for_command) but coarse
    /// (lockstep's reconnect wait); errors are ignored by the caller.
    fn wait_for_command_coarse(&mut self, timeout: Duration) -> Result<(), PortIoError>;
    /// Sleeps exactly `duration`; `false` on a termination signal.
    fn sleep(&mut self, duration: Duration) -> bool;
    /// One turn of a busy wait (the spin before an instant): a CPU hint,
    /// no system call.
    fn spin(&mut self) {
        std::hint::spin_loop();
    }
    /// A termination signal arrived.
    fn terminated(&mut self) -> bool;
    /// A controller has opened the command service.
    fn controller_connected(&mut self) -> bool;
    /// Checks the run's peers if a check is due, publishes each change as
    /// an event (at `time_s`, `sequence`) and reports what matters.
    fn check_peers(&mut self, time_s: f64, sequence: u64) -> PeerReport;
    /// Connects late subscribers to the state history and wakes them.
    fn redeliver_state(&mut self) -> Result<(), PortIoError>;
    /// Publishes the plant's handshake report for run `run_id` and keeps
    /// it available to late subscribers until the I/O is dropped.
    fn publish_report(&mut self, run_id: &str, report: PlantReport) -> Result<(), PortOpenError>;
    /// Lockstep only: waits until the recorder (if one is attached) has
    /// taken in enough samples that publishing sample `k` cannot overflow
    /// its buffers (see [`shared::contract::backpressure`]). `false` on a
    /// termination signal. Without a recorder it returns at once.
    fn hold_for_recorder(&mut self, k: u64, time_s: f64) -> bool {
        let _ = (k, time_s);
        true
    }
}

/// The plant's ports.
pub struct PlantPorts {
    /// State samples out.
    pub state: Sender<StateSample>,
    /// Commands in.
    pub command: Receiver<Command>,
    /// Ground truth out.
    pub ground_truth: Sender<GroundTruth>,
    /// Events out.
    pub events: Sender<Event>,
    /// The recorder's progress service name (opened on first use, in
    /// lockstep only: a realtime plant never waits for the recorder).
    pub recorder_progress: String,
}

impl PlantPorts {
    /// Opens every service the plant uses. The command subscriber is
    /// opened first so a controller that appears sees a reader at once.
    pub fn open(node: &IpcNode, names: &ServiceNames) -> Result<Self, PortOpenError> {
        let command = Receiver::open(node, &names.command, &COMMAND_QOS)?;
        Ok(Self {
            events: Sender::open(node, &names.events, &EVENTS_QOS)?,
            ground_truth: Sender::open(node, &names.ground_truth, &GROUND_TRUTH_QOS)?,
            state: Sender::open(node, &names.state, &STATE_QOS)?,
            command,
            recorder_progress: names.recorder_progress.clone(),
        })
    }
}

/// The real contract I/O: iceoryx2 ports on the run's node.
pub struct IpcIo<'a> {
    node: &'a IpcNode,
    ports: PlantPorts,
    liveness: Liveness,
    launcher_gone: bool,
    /// Keeps the handshake report published (a thread refreshing it).
    report: Option<ReportPublisher>,
    recorder: RecorderProgress,
}

/// What the plant knows of the recorder's progress (lockstep).
#[derive(Default)]
struct RecorderProgress {
    receiver: Option<Receiver<u64>>,
    /// The newest state sequence the recorder has taken in.
    recorded: Option<u64>,
    /// The recorder stalled and was reported: not waited for until it
    /// takes samples in again.
    given_up: bool,
}

impl RecorderProgress {
    /// Takes in the recorder's newest progress; `true` if it advanced.
    fn update(&mut self) -> bool {
        let Some(receiver) = &self.receiver else {
            return false;
        };
        let before = self.recorded;
        while let Ok(Some(recorded)) = receiver.receive() {
            self.recorded = Some(self.recorded.map_or(recorded, |r| r.max(recorded)));
        }
        self.recorded != before
    }
}

impl<'a> IpcIo<'a> {
    /// The I/O of a plant on `node` (named `mmpc/<run_id>/plant`).
    pub fn new(node: &'a IpcNode, ports: PlantPorts, liveness: Liveness) -> Self {
        Self {
            node,
            ports,
            liveness,
            launcher_gone: false,
            report: None,
            recorder: RecorderProgress::default(),
        }
    }
}

impl ContractIo for IpcIo<'_> {
    fn send_state(&mut self, sample: StateSample) -> Result<(), PortIoError> {
        self.ports.state.send(sample)
    }

    fn send_ground_truth(&mut self, truth: GroundTruth) -> Result<(), PortIoError> {
        self.ports.ground_truth.send(truth)
    }

    fn send_event(&mut self, event: Event) {
        let _ = self.ports.events.send(event);
    }

    fn receive_command(&mut self) -> Result<Option<Command>, PortIoError> {
        self.ports.command.receive()
    }

    fn wait_for_command(&mut self, timeout: Duration) -> Result<(), PortIoError> {
        self.ports.command.wait_precise(timeout)
    }

    fn wait_for_command_coarse(&mut self, timeout: Duration) -> Result<(), PortIoError> {
        self.ports.command.wait(timeout)
    }

    fn sleep(&mut self, duration: Duration) -> bool {
        // Not `node.wait`: it ends on any EINTR, SIGCONT's included.
        shared::contract::ports::sleep(self.node, duration)
    }

    fn terminated(&mut self) -> bool {
        self.launcher_gone || self.node.wait(Duration::ZERO).is_err()
    }

    fn controller_connected(&mut self) -> bool {
        self.ports.command.publisher_count() > 0
    }

    fn check_peers(&mut self, time_s: f64, sequence: u64) -> PeerReport {
        let mut report = PeerReport::default();
        let now = std::time::Instant::now();
        if !self.liveness.due(now) {
            return report;
        }
        match self.liveness.check_if_due(now) {
            Ok(changes) => {
                for change in changes {
                    report.controller_appeared |=
                        !change.is_gone() && change.role() == "controller";
                    report.launcher_gone |= change.is_gone() && change.role() == "launcher";
                    let event = change.event(EventSource::Plant, time_s, sequence);
                    let _ = self.ports.events.send(event);
                }
            }
            Err(error) => {
                let event = Event::new(
                    EventSource::Plant,
                    EventLevel::Warn,
                    EventCode::PeerGone,
                    time_s,
                    sequence,
                    &error.to_string(),
                );
                let _ = self.ports.events.send(event);
            }
        }
        self.launcher_gone |= report.launcher_gone;
        report
    }

    fn redeliver_state(&mut self) -> Result<(), PortIoError> {
        self.ports.state.update_connections()?;
        self.ports.state.notify()
    }

    fn publish_report(&mut self, run_id: &str, report: PlantReport) -> Result<(), PortOpenError> {
        self.report = Some(ReportPublisher::start(run_id, report)?);
        Ok(())
    }

    fn hold_for_recorder(&mut self, k: u64, time_s: f64) -> bool {
        use shared::contract::backpressure::{must_wait, RECORDER_STALL};
        if self.recorder.receiver.is_none() {
            // Opened on first use; a plant that cannot open it runs as
            // before (no recorder can be attached through it either).
            self.recorder.receiver = Receiver::open(
                self.node,
                &self.ports.recorder_progress,
                &RECORDER_PROGRESS_QOS,
            )
            .ok();
        }
        if self.recorder.update() {
            self.recorder.given_up = false;
        }
        if self.recorder.given_up || !must_wait(k, self.recorder.recorded) {
            return true;
        }
        let since = std::time::Instant::now();
        loop {
            let Some(receiver) = &self.recorder.receiver else {
                return true;
            };
            if receiver.publisher_count() == 0 {
                return true; // no recorder (or it left): nothing to wait for
            }
            let waited = receiver.wait_precise(Duration::from_millis(5));
            if matches!(waited, Err(PortIoError::Terminated { .. })) {
                return false;
            }
            self.recorder.update();
            if !must_wait(k, self.recorder.recorded) {
                return true;
            }
            if self.terminated() {
                return false;
            }
            if since.elapsed() >= RECORDER_STALL {
                self.recorder.given_up = true;
                let text = format!(
                    "the recorder took in nothing for {:.1} s (newest sample {:?}, plant at {k}): lockstep no longer waits for it, the recording may miss samples",
                    RECORDER_STALL.as_secs_f64(),
                    self.recorder.recorded
                );
                let event = Event::new(
                    EventSource::Plant,
                    EventLevel::Warn,
                    EventCode::RecorderBehind,
                    time_s,
                    k,
                    &text,
                );
                let _ = self.ports.events.send(event);
                return true;
            }
        }
    }
}
