//! The recorder's iceoryx2 side: subscribe to every service of a run and
//! feed each sample to the [`Recording`], sleeping between samples.
//!
//! Each pub-sub service of the contract has an event service of the same
//! name whose notifier fires after each send; the recorder attaches a
//! listener for each to one `WaitSet` and blocks in it with a timeout equal
//! to the time left until the next flush is due, so it never busy-polls and
//! still flushes on time when nothing arrives. On every wake-up it drains
//! the listeners (so the WaitSet sleeps again) and then every subscriber, in
//! the fixed order state → command → diagnostics → ground truth → events.
//! Each subscription is the contract's [`Receiver`] (subscriber plus
//! listener, as the plant and the controller open them); the recorder reads
//! the samples in place ([`Receiver::drain_in_place`], no copy out of
//! shared memory) and attaches every receiver's listener to its one WaitSet.
//!
//! The WaitSet returns on SIGINT/SIGTERM, after which the caller finishes the
//! file. A recorder that starts after the plant records from the sample it
//! first receives (the state service keeps a history of one, so that is the
//! current sample) and says so on `/log`.

use crate::foxglove::LogLevel;
use crate::recording::Recording;
use crate::writer::RecordingWriteError;
use iceoryx2::port::listener::ListenerWaitError;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::prelude::*;
use iceoryx2::waitset::{
    WaitSetAttachmentError, WaitSetCreateError, WaitSetRunError, WaitSetRunResult,
};
use shared::contract::liveness::{Liveness, PeerChange};
use shared::contract::ports::{self, PortCreateError, PortIoError, PortOpenError, Receiver};
use shared::contract::{
    state_flags, Command, Diagnostics, Event, EventCode, EventLevel, EventSource, GroundTruth, Qos,
    ServiceNames, StateSample, COMMAND_QOS, DIAGNOSTICS_QOS, EVENTS_QOS, GROUND_TRUTH_QOS,
    RECORDER_PROGRESS_QOS, STATE_QOS,
};
use std::cell::Cell;
use std::fmt::Debug;
use std::time::{Duration, Instant};
use thiserror::Error;

/// The services of a run could not be opened; the contract's (and so
/// iceoryx2's) error is the source.
#[derive(Debug, Error)]
pub enum SubscribeError {
    /// The iceoryx2 node could not be created.
    #[error("cannot create the iceoryx2 node")]
    Node(#[source] PortOpenError),
    /// A service could not be opened or created (e.g. a peer created it
    /// with an incompatible payload type or smaller QoS).
    #[error("cannot open service '{service}'")]
    Service {
        /// The service name.
        service: String,
        /// The contract's error.
        #[source]
        source: PortOpenError,
    },
    /// A port (subscriber, listener, publisher, notifier) could not be
    /// created.
    #[error("cannot create a {port} on '{service}'", port = .source.port())]
    Port {
        /// The service name.
        service: String,
        /// iceoryx2's error, which also says the port's kind.
        #[source]
        source: PortCreateError,
    },
    /// A subscription (the contract's [`Receiver`]) could not be opened.
    #[error(transparent)]
    Receiver(#[from] PortOpenError),
}

/// Recording stopped because of an error.
#[derive(Debug, Error)]
pub enum RunError {
    /// Writing the file failed (what was flushed stays readable).
    #[error(transparent)]
    Write(#[from] RecordingWriteError),
    /// Receiving from a service failed.
    #[error("iceoryx2 failed while recording: {0}")]
    Receive(#[from] PortIoError),
    /// The wait set could not be created.
    #[error("iceoryx2 failed while recording: creating the wait set")]
    WaitSetCreate(#[source] WaitSetCreateError),
    /// A listener could not be attached to the wait set.
    #[error("iceoryx2 failed while recording: attaching a listener to the wait set")]
    Attach(#[source] WaitSetAttachmentError),
    /// Waiting on the wait set failed.
    #[error("iceoryx2 failed while recording: waiting")]
    Wait(#[source] WaitSetRunError),
    /// Consuming a listener's notifications failed.
    #[error("iceoryx2 failed while recording: the listener of '{service}'")]
    Listener {
        /// The service name.
        service: String,
        /// iceoryx2's error.
        #[source]
        source: ListenerWaitError,
    },
}

/// Why the loop ended normally.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StopReason {
    /// SIGINT or SIGTERM.
    Signal,
    /// The plant's final sample was recorded and the linger time passed.
    RunEnded,
    /// The launcher that started the run died or left (node liveness).
    LauncherGone,
}

/// The contract's open helpers, with their error in this module's terms.
fn open_pubsub<P: Debug + ZeroCopySend + Copy + 'static>(
    node: &Node<ipc::Service>,
    name: &str,
    qos: &Qos,
) -> Result<
    iceoryx2::service::port_factory::publish_subscribe::PortFactory<ipc::Service, P, ()>,
    SubscribeError,
> {
    ports::open_pubsub::<P>(node, name, qos).map_err(|source| SubscribeError::Service {
        service: name.to_string(),
        source,
    })
}

fn open_event(
    node: &Node<ipc::Service>,
    name: &str,
    qos: &Qos,
) -> Result<iceoryx2::service::port_factory::event::PortFactory<ipc::Service>, SubscribeError> {
    ports::open_event(node, name, qos).map_err(|source| SubscribeError::Service {
        service: name.to_string(),
        source,
    })
}

/// Says on `/log` that receiving waited for the file writer thread, once
/// per new wait (they are rare: the queue holds
/// [`crate::file_thread::QUEUE_DEPTH`] flushes); returns the count reported.
fn report_writer_stalls(recording: &mut Recording, reported: u64) -> Result<u64, RunError> {
    let (stalls, waited) = recording.writer_mut().stalls();
    if stalls <= reported {
        return Ok(reported);
    }
    let consequence = if recording.is_lockstep() {
        "the plant was held back meanwhile, nothing is lost"
    } else {
        "samples may have been lost from full subscriber buffers meanwhile"
    };
    let text = format!(
        "the disk is slower than the run: receiving waited for the file writer {stalls} times, {:.3} s in total; {consequence}",
        waited.as_secs_f64()
    );
    recording.log(LogLevel::Warning, &text)?;
    Ok(stalls)
}

/// The recorder's ports on one run's services.
pub struct Subscriptions {
    // Ports must drop before the node that owns them: fields drop in
    // declaration order, so `node` is last.
    state: Receiver<StateSample>,
    command: Receiver<Command>,
    diagnostics: Receiver<Diagnostics>,
    ground_truth: Receiver<GroundTruth>,
    events: Receiver<Event>,
    event_publisher: Publisher<ipc::Service, Event, ()>,
    event_notifier: Notifier<ipc::Service>,
    /// The newest state sequence taken in, for a lockstep plant's
    /// backpressure (shared::contract::backpressure).
    progress: ports::Sender<u64>,
    /// The last value published on `progress`.
    progress_sent: Cell<Option<u64>>,
    signalled_at_open: bool,
    run_id: String,
    node: Node<ipc::Service>,
}

impl Subscriptions {
    /// Opens (or creates) every service of the run `names` describes.
    pub fn open(names: &ServiceNames) -> Result<Self, SubscribeError> {
        // The contract's node constructor: named after the role (visible in
        // iceoryx2's node list) and with iceoryx2's log level at Error.
        let node =
            ports::create_run_node(&names.run_id, "recorder").map_err(SubscribeError::Node)?;
        // iceoryx2 installs its SIGINT/SIGTERM handler on the first check;
        // do it before subscribing, so a launcher that sees the subscriber
        // and stops the run at once cannot kill the recorder with the
        // default signal action (the file would be left unfinished).
        let signalled_at_open = node.wait(Duration::ZERO).is_err();
        let port_error = |source: PortCreateError| SubscribeError::Port {
            service: names.events.clone(),
            source,
        };
        let event_publisher = open_pubsub::<Event>(&node, &names.events, &EVENTS_QOS)?
            .publisher_builder()
            .create()
            .map_err(|e| port_error(e.into()))?;
        let event_notifier = open_event(&node, &names.events, &EVENTS_QOS)?
            .notifier_builder()
            .create()
            .map_err(|e| port_error(e.into()))?;
        // Before the state subscriber, which the launcher waits for: a
        // lockstep plant then always sees this recorder's progress service.
        let progress = ports::Sender::open(&node, &names.recorder_progress, &RECORDER_PROGRESS_QOS)
            .map_err(|source| SubscribeError::Service {
                service: names.recorder_progress.clone(),
                source,
            })?;
        Ok(Self {
            progress,
            progress_sent: Cell::new(None),
            state: Receiver::open(&node, &names.state, &STATE_QOS)?,
            command: Receiver::open(&node, &names.command, &COMMAND_QOS)?,
            diagnostics: Receiver::open(&node, &names.diagnostics, &DIAGNOSTICS_QOS)?,
            ground_truth: Receiver::open(&node, &names.ground_truth, &GROUND_TRUTH_QOS)?,
            events: Receiver::open(&node, &names.events, &EVENTS_QOS)?,
            event_publisher,
            event_notifier,
            signalled_at_open,
            run_id: names.run_id.clone(),
            node,
        })
    }

    /// Publishes a recorder event to the other processes (best effort: a
    /// failure to tell them is not a reason to stop recording).
    pub fn publish_event(&self, level: EventLevel, code: EventCode, text: &str) {
        let event = Event::new(EventSource::Recorder, level, code, f64::NAN, u64::MAX, text);
        if self.event_publisher.send_copy(event).is_ok() {
            let _ = self.event_notifier.notify();
        }
    }

    /// Drains every subscriber once into `recording`; returns whether the
    /// plant's final sample was among them.
    fn drain_all(&self, recording: &mut Recording) -> Result<bool, RunError> {
        let mut saw_final = false;
        let mut newest = self.progress_sent.get();
        self.state.drain_in_place(|sample, _| {
            saw_final |= sample.has(state_flags::FINAL);
            newest = Some(newest.map_or(sample.sequence, |n| n.max(sample.sequence)));
            shared::timeline::stamp(shared::timeline::Stage::RecorderReceive, sample.sequence);
            Ok::<_, RunError>(recording.on_state(sample, Instant::now())?)
        })?;
        self.command.drain_in_place(|sample, _| {
            Ok::<_, RunError>(recording.on_command(sample, Instant::now())?)
        })?;
        self.diagnostics.drain_in_place(|sample, _| {
            Ok::<_, RunError>(recording.on_diagnostics(sample, Instant::now())?)
        })?;
        self.ground_truth.drain_in_place(|sample, _| {
            Ok::<_, RunError>(recording.on_ground_truth(sample, Instant::now())?)
        })?;
        let own = self.event_publisher.id().value();
        self.events.drain_in_place(|sample, publisher| {
            // The recorder's own events are already on /log.
            if publisher == own {
                return Ok(());
            }
            Ok::<_, RunError>(recording.on_event(sample, Instant::now())?)
        })?;
        // Samples missing from the file (sequence gaps): an event in the
        // file, and one to the other processes (the launcher counts them).
        for gap in recording.settle_drops()? {
            let total = recording.samples_dropped();
            self.publish_event(
                EventLevel::Warn,
                EventCode::SamplesDropped,
                &format!(
                    "{} samples {}..={} not received ({} dropped; {total} over all topics so far)",
                    gap.service.label(),
                    gap.first,
                    gap.last,
                    gap.dropped
                ),
            );
        }
        // Published after every topic is drained: the samples up to `newest`
        // and what answers them are out of the subscriber buffers. Best
        // effort: a plant that misses it only waits longer.
        if newest != self.progress_sent.get() {
            if let Some(newest) = newest {
                let _ = self.progress.send(newest);
            }
            self.progress_sent.set(newest);
        }
        Ok(saw_final)
    }

    /// Records until SIGINT/SIGTERM, or (if `linger` is given) until
    /// `linger` after the plant's final sample. Flushes whenever the writer
    /// says a flush is due.
    pub fn run(
        &self,
        recording: &mut Recording,
        linger: Option<Duration>,
    ) -> Result<StopReason, RunError> {
        let waitset = WaitSetBuilder::new()
            .create::<ipc::Service>()
            .map_err(RunError::WaitSetCreate)?;
        let listeners = [
            (self.state.listener(), self.state.name()),
            (self.command.listener(), self.command.name()),
            (self.diagnostics.listener(), self.diagnostics.name()),
            (self.ground_truth.listener(), self.ground_truth.name()),
            (self.events.listener(), self.events.name()),
        ];
        let mut guards = Vec::with_capacity(listeners.len());
        for (listener, _) in listeners {
            guards.push(
                waitset
                    .attach_notification(listener)
                    .map_err(RunError::Attach)?,
            );
        }
        let mut stop_at: Option<Instant> = None;
        let mut liveness = Liveness::new(&self.node, &self.run_id);
        let mut stalls_reported = 0;
        if self.signalled_at_open {
            self.drain_all(recording)?;
            return Ok(StopReason::Signal);
        }
        loop {
            // Samples already waiting (the state history on connect, or
            // everything that arrived while the previous batch was written).
            if self.drain_all(recording)? && stop_at.is_none() {
                stop_at = linger.map(|linger| Instant::now() + linger);
            }
            let now = Instant::now();
            recording.writer_mut().flush_if_due(now)?;
            stalls_reported = report_writer_stalls(recording, stalls_reported)?;
            if stop_at.is_some_and(|at| now >= at) {
                return Ok(StopReason::RunEnded);
            }
            if liveness.due(now) && self.check_peers(&mut liveness, recording)? {
                self.drain_all(recording)?;
                return Ok(StopReason::LauncherGone);
            }
            let mut timeout = recording
                .writer_mut()
                .time_until_flush(now)
                .min(liveness.next_check().saturating_duration_since(now));
            if let Some(at) = stop_at {
                timeout = timeout.min(at.saturating_duration_since(now));
            }
            let result = waitset
                .wait_and_process_once_with_timeout(|_| CallbackProgression::Continue, timeout)
                .map_err(RunError::Wait)?;
            for (listener, name) in listeners {
                listener
                    .try_wait(|_| {})
                    .map_err(|source| RunError::Listener {
                        service: name.to_string(),
                        source,
                    })?;
            }
            // iceoryx2 reports any EINTR of its wait as `Interrupt` (e.g.
            // the SIGCONT that resumes a SIGSTOPped recorder): only a real
            // SIGINT/SIGTERM ends the recording.
            let terminated = match result {
                WaitSetRunResult::TerminationRequest => true,
                WaitSetRunResult::Interrupt => ports::termination_received().is_some(),
                _ => false,
            };
            if terminated {
                // Take what arrived before the signal, then stop.
                self.drain_all(recording)?;
                return Ok(StopReason::Signal);
            }
        }
    }

    /// Lists the run's nodes (see [`shared::contract::liveness`]): each
    /// peer that appeared, died or left goes on `/log` and to the other
    /// processes as an event; a dead peer's stale resources are removed.
    /// Returns whether the run's launcher is gone.
    fn check_peers(
        &self,
        liveness: &mut Liveness,
        recording: &mut Recording,
    ) -> Result<bool, RunError> {
        let mut launcher_gone = false;
        match liveness.check() {
            Ok(changes) => {
                for change in changes {
                    launcher_gone |= change.is_gone() && change.role() == "launcher";
                    let level = match change {
                        PeerChange::Died { .. } => LogLevel::Warning,
                        _ => LogLevel::Info,
                    };
                    recording.log(level, &change.to_string())?;
                    let event = change.event(EventSource::Recorder, f64::NAN, u64::MAX);
                    if self.event_publisher.send_copy(event).is_ok() {
                        let _ = self.event_notifier.notify();
                    }
                }
            }
            Err(error) => recording.log(LogLevel::Warning, &error.to_string())?,
        }
        Ok(launcher_gone)
    }

    /// The node's name (for diagnostics).
    pub fn node_name(&self) -> String {
        self.node.name().to_string()
    }
}
