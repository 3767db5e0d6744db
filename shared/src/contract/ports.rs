//! Opening the services of a run with the contract's QoS, as sender and
//! receiver pairs.
//!
//! Every topic is a publish–subscribe service plus an event service of the
//! same name (see the module docs of [`super`]). A [`Sender`] publishes and
//! then notifies; a [`Receiver`] sleeps on the event service and drains the
//! subscriber when woken. Putting this in one place means the plant, the
//! controller, the launcher and the recorder cannot open a topic with
//! different settings.

use super::Qos;
use crate::exit::Exit;
use iceoryx2::node::NodeCreationFailure;
use iceoryx2::port::listener::{Listener, ListenerCreateError, ListenerWaitError};
use iceoryx2::port::notifier::{Notifier, NotifierCreateError, NotifierNotifyError};
use iceoryx2::port::publisher::{Publisher, PublisherCreateError};
use iceoryx2::port::subscriber::{Subscriber, SubscriberCreateError};
use iceoryx2::port::update_connections::{ConnectionFailure, UpdateConnections};
use iceoryx2::port::{ReceiveError, SendError};
use iceoryx2::prelude::*;
use iceoryx2::service::builder::event::{EventOpenError, EventOpenOrCreateError};
use iceoryx2::service::builder::publish_subscribe::{
    PublishSubscribeCreateError, PublishSubscribeOpenError, PublishSubscribeOpenOrCreateError,
};
use iceoryx2::service::port_factory::publish_subscribe::PortFactory as PubSubFactory;
use iceoryx2::service::service_name::ServiceNameError;
use std::fmt::Debug;
use std::sync::atomic::{AtomicU8, Ordering};
use std::time::Duration;
use thiserror::Error;

/// Waits shorter than this are a non-blocking check (see [`Receiver::wait`]).
pub const MIN_WAIT: Duration = Duration::from_micros(1);

/// The iceoryx2 node type every process of this project uses.
pub type IpcNode = Node<ipc::Service>;

/// The trait every payload implements (re-exported so users of these
/// helpers need no direct iceoryx2 dependency).
pub use iceoryx2::prelude::ZeroCopySend;

/// A topic cannot be opened. Each variant keeps iceoryx2's error as its
/// source (`{:#}` of an `anyhow` chain prints it after the message).
#[derive(Debug, Error)]
pub enum PortOpenError {
    /// The node cannot be created.
    #[error("iceoryx2 node '{role}' cannot be created")]
    Node {
        /// The process role.
        role: String,
        /// iceoryx2's error.
        #[source]
        source: NodeCreationFailure,
    },
    /// The name is not a valid iceoryx2 node name.
    #[error("node name '{name}' is invalid")]
    NodeName {
        /// The name.
        name: String,
        /// iceoryx2's error.
        #[source]
        source: SemanticStringError,
    },
    /// The name is not a valid iceoryx2 service name.
    #[error("service name '{name}' is invalid")]
    Name {
        /// The name.
        name: String,
        /// iceoryx2's error.
        #[source]
        source: ServiceNameError,
    },
    /// The run id cannot name the run's services.
    #[error("run id '{run_id}' cannot name services")]
    RunId {
        /// The run id.
        run_id: String,
        /// Why not.
        #[source]
        source: super::RunIdError,
    },
    /// A thread that owns a port cannot be started.
    #[error("the {role} thread cannot be started")]
    Thread {
        /// What the thread does.
        role: &'static str,
        /// The OS error.
        #[source]
        source: std::io::Error,
    },
    /// A thread that opens a port ended before it said whether it could.
    #[error("the {role} thread ended before opening its port")]
    ThreadEnded {
        /// What the thread does.
        role: &'static str,
    },
    /// The publish–subscribe service cannot be opened or created (e.g.
    /// `IncompatibleTypes` when a peer uses another payload layout).
    #[error("publish-subscribe service '{name}' cannot be opened")]
    PublishSubscribe {
        /// The name.
        name: String,
        /// iceoryx2's error.
        #[source]
        source: PublishSubscribeOpenOrCreateError,
    },
    /// The event twin cannot be opened or created.
    #[error("event service '{name}' cannot be opened")]
    Event {
        /// The name.
        name: String,
        /// iceoryx2's error.
        #[source]
        source: EventOpenOrCreateError,
    },
    /// A port (publisher, subscriber, notifier, listener) cannot be created,
    /// e.g. because the service's maximum number of ports is reached.
    #[error("{port} on '{name}' cannot be created", port = .source.port())]
    Port {
        /// The name.
        name: String,
        /// iceoryx2's error, which also says the port's kind.
        #[source]
        source: PortCreateError,
    },
}

/// iceoryx2's error for a port of one kind that cannot be created.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Error)]
pub enum PortCreateError {
    /// A publisher.
    #[error(transparent)]
    Publisher(#[from] PublisherCreateError),
    /// A subscriber.
    #[error(transparent)]
    Subscriber(#[from] SubscriberCreateError),
    /// A notifier.
    #[error(transparent)]
    Notifier(#[from] NotifierCreateError),
    /// A listener.
    #[error(transparent)]
    Listener(#[from] ListenerCreateError),
}

impl PortCreateError {
    /// The port's kind: `publisher`, `subscriber`, `notifier`, `listener`.
    pub fn port(&self) -> &'static str {
        match self {
            Self::Publisher(_) => "publisher",
            Self::Subscriber(_) => "subscriber",
            Self::Notifier(_) => "notifier",
            Self::Listener(_) => "listener",
        }
    }
}

/// Sending or receiving on an open topic failed; iceoryx2's (or the OS's)
/// error is the source.
#[derive(Debug, Error)]
pub enum PortIoError {
    /// `send_copy` failed.
    #[error("sending on '{name}' failed")]
    Send {
        /// The name.
        name: String,
        /// iceoryx2's error.
        #[source]
        source: SendError,
    },
    /// Connecting the subscribers that appeared since the last send failed.
    #[error("connecting new subscribers of '{name}' failed")]
    Connect {
        /// The name.
        name: String,
        /// iceoryx2's error.
        #[source]
        source: ConnectionFailure,
    },
    /// `notify` failed.
    #[error("notifying '{name}' failed")]
    Notify {
        /// The name.
        name: String,
        /// iceoryx2's error.
        #[source]
        source: NotifierNotifyError,
    },
    /// `receive` failed.
    #[error("receiving on '{name}' failed")]
    Receive {
        /// The name.
        name: String,
        /// iceoryx2's error.
        #[source]
        source: ReceiveError,
    },
    /// A termination signal (SIGINT/SIGTERM) ended the wait; iceoryx2 has
    /// consumed it, so the caller must stop now rather than check again.
    #[error("waiting on '{name}' ended by a termination signal")]
    Terminated {
        /// The name.
        name: String,
    },
    /// Waiting on the event service failed (also on a termination signal).
    #[error("waiting on '{name}' failed")]
    Wait {
        /// The name.
        name: String,
        /// iceoryx2's error.
        #[source]
        source: ListenerWaitError,
    },
    /// Polling the event service's socket failed.
    #[error("polling '{name}' failed")]
    Poll {
        /// The name.
        name: String,
        /// The OS error of `ppoll(2)`.
        #[source]
        source: std::io::Error,
    },
}

/// Creates this process's iceoryx2 node, named after its role. iceoryx2's
/// own log level defaults to `Error` (unless `IOX2_LOG_LEVEL` says
/// otherwise), which silences the "no config file" warning at each start.
pub fn create_node(role: &str) -> Result<IpcNode, PortOpenError> {
    set_log_level_from_env_or(LogLevel::Error);
    // Creating a node cleans up dead nodes, which would block for good on a
    // segment a killed creator never initialised (see super::stale).
    super::stale::remove_uninitialised_shared_memory(super::stale::HALF_CREATED_MIN_AGE);
    let name = NodeName::new(role).map_err(|source| PortOpenError::NodeName {
        name: role.to_string(),
        source,
    })?;
    NodeBuilder::new()
        .name(&name)
        .create::<ipc::Service>()
        .map_err(|source| PortOpenError::Node {
            role: role.to_string(),
            source,
        })
}

/// Creates the node of `role` in run `run_id`, named
/// `mmpc/<run_id>/<role>` ([`super::liveness::node_name`]) so that the
/// run's peers can tell its death from silence (see [`super::liveness`]).
pub fn create_run_node(run_id: &str, role: &str) -> Result<IpcNode, PortOpenError> {
    create_node(&super::liveness::node_name(run_id, role))
}

/// Which termination signal a process received.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Termination {
    /// SIGINT (Ctrl-C).
    Interrupt,
    /// SIGTERM.
    Terminate,
}

impl Termination {
    /// The conventional shell exit code: 128 + the signal number
    /// ([`Exit::Interrupted`] 130 for SIGINT, [`Exit::Terminated`] 143 for
    /// SIGTERM).
    pub fn exit_code(self) -> Exit {
        match self {
            Self::Interrupt => Exit::Interrupted,
            Self::Terminate => Exit::Terminated,
        }
    }
}

/// Every termination signal seen by [`termination_signal`] is also latched
/// here (0: none, else the signal number), so that a process that fails on
/// its way out (say, a service creation interrupted by the signal) can still
/// exit with the signal's code ([`termination_received`]).
static TERMINATION_RECEIVED: AtomicU8 = AtomicU8::new(0);

fn fetch_termination() -> Option<Termination> {
    use iceoryx2_bb_posix::signal::{NonFatalFetchableSignal, SignalHandler};
    let received = match SignalHandler::last_signal() {
        Some(NonFatalFetchableSignal::Interrupt) => Some(Termination::Interrupt),
        Some(NonFatalFetchableSignal::Terminate) => Some(Termination::Terminate),
        _ => None,
    };
    if let Some(signal) = received {
        TERMINATION_RECEIVED.store(signal.exit_code().code() - 128, Ordering::Relaxed);
    }
    received
}

/// Installs the SIGINT/SIGTERM handler now. Call it first thing in a
/// process that will create iceoryx2 resources: from then on a signal is
/// recorded instead of killing the process, so it can never die half-way
/// through creating a service (which would leave that service unusable,
/// see [`super::stale`]); the process notices it at its next check.
pub fn catch_termination_signals() {
    // The handler is installed on first use of iceoryx2's signal handler;
    // nothing can be pending before it exists.
    let _ = fetch_termination();
}

/// The termination signal received since the last check, if any. Like
/// iceoryx2's own check (which `node.wait` and the WaitSet do), this
/// *consumes* the signal: call it in one place, the loop that decides to
/// stop. iceoryx2's node installs the SIGINT/SIGTERM handler.
pub fn termination_signal(node: &IpcNode) -> Option<Termination> {
    // Make sure the handler is installed (the node's first wait does it).
    let _ = node.signal_handling_mode();
    fetch_termination()
}

/// The termination signal this process has received at any time (pending
/// or already consumed by [`termination_signal`]), if any.
pub fn termination_received() -> Option<Termination> {
    if let Some(signal) = fetch_termination() {
        return Some(signal);
    }
    [Termination::Interrupt, Termination::Terminate]
        .into_iter()
        .find(|signal| {
            signal.exit_code().code() - 128 == TERMINATION_RECEIVED.load(Ordering::Relaxed)
        })
}

/// A termination signal (SIGINT/SIGTERM) reached this process. iceoryx2's
/// node catches them so that waits return and ports are dropped cleanly.
pub fn termination_requested(node: &IpcNode) -> bool {
    termination_signal(node).is_some()
}

/// Sleeps `duration`; `false` (at once) if a termination signal arrived.
///
/// Any other signal only interrupts the sleep, which then goes on to its
/// end. This matters for SIGCONT: iceoryx2 installs a handler for it, so a
/// process that is stopped and continued (a debugger, `kill -STOP`, a
/// job-control shell) wakes from `clock_nanosleep` with EINTR, which
/// iceoryx2's `Node::wait` reports as an interrupt. A plant that took that
/// for SIGINT ended its run (found by `tests/stop_continue.rs`).
pub fn sleep(node: &IpcNode, duration: Duration) -> bool {
    let until = std::time::Instant::now() + duration;
    loop {
        if termination_signal(node).is_some() {
            return false;
        }
        let left = until.saturating_duration_since(std::time::Instant::now());
        if left.is_zero() {
            return true;
        }
        // Ok, or EINTR: which signal it was is checked above.
        let _ = iceoryx2_bb_posix::clock::nanosleep(left);
    }
}

/// The plant's state service as opened by [`open_pubsub`], e.g. held open
/// by a launcher while it waits for the recorder to subscribe.
pub type StateService = PubSubFactory<ipc::Service, super::StateSample, ()>;

/// Subscribers currently attached to the pub-sub service behind `factory`.
pub fn subscribers_of<T>(factory: &PubSubFactory<ipc::Service, T, ()>) -> usize
where
    T: Debug + ZeroCopySend + Copy + 'static,
{
    factory.dynamic_config().number_of_subscribers()
}

/// Subscribers and publishers currently attached to the pub-sub service
/// `name` (opening it with `qos` if needed). A one-off check: while no
/// other port holds the service, each call creates and removes it, so a
/// loop that waits for a subscriber holds an [`open_pubsub`] factory
/// instead.
pub fn port_counts<T>(
    node: &IpcNode,
    name: &str,
    qos: &Qos,
) -> Result<(usize, usize), PortOpenError>
where
    T: Debug + ZeroCopySend + Copy + 'static,
{
    let factory = open_pubsub::<T>(node, name, qos)?;
    let config = factory.dynamic_config();
    Ok((
        config.number_of_subscribers(),
        config.number_of_publishers(),
    ))
}

/// Opens (or creates) the publish–subscribe service `name` with `qos`.
pub fn open_pubsub<T>(
    node: &IpcNode,
    name: &str,
    qos: &Qos,
) -> Result<PubSubFactory<ipc::Service, T, ()>, PortOpenError>
where
    T: Debug + ZeroCopySend + Copy + 'static,
{
    let service_name = service_name(name)?;
    let open = || {
        node.service_builder(&service_name)
            .publish_subscribe::<T>()
            .history_size(qos.history_size)
            .subscriber_max_buffer_size(qos.subscriber_max_buffer_size)
            .max_publishers(qos.max_publishers)
            .max_subscribers(qos.max_subscribers)
            .max_nodes(qos.max_nodes)
            .enable_safe_overflow(true)
            .open_or_create()
    };
    let hangs = |e: &PublishSubscribeOpenOrCreateError| match e {
        PublishSubscribeOpenOrCreateError::PublishSubscribeOpenError(
            PublishSubscribeOpenError::HangsInCreation,
        )
        | PublishSubscribeOpenOrCreateError::PublishSubscribeCreateError(
            PublishSubscribeCreateError::HangsInCreation,
        ) => Some(Stuck::HalfCreated),
        PublishSubscribeOpenOrCreateError::PublishSubscribeOpenError(
            PublishSubscribeOpenError::IsMarkedForDestruction,
        ) => Some(Stuck::Abandoned),
        _ => None,
    };
    retry_if_half_created(name, open, hangs).map_err(|source| PortOpenError::PublishSubscribe {
        name: name.to_string(),
        source,
    })
}

/// How a service is stuck after iceoryx2's own open has waited for it.
enum Stuck {
    /// "Hangs in creation": its creator, or its last user while removing
    /// it, was killed mid-way.
    HalfCreated,
    /// "Marked for destruction": its last user left, but died before it
    /// removed the service.
    Abandoned,
}

/// Runs `open`; if the service is stuck in a state a killed process left
/// behind (see [`super::stale`]), removes that stale file and tries once
/// more.
fn retry_if_half_created<F, E>(
    name: &str,
    open: impl Fn() -> Result<F, E>,
    stuck: impl Fn(&E) -> Option<Stuck>,
) -> Result<F, E> {
    match open() {
        Err(e) => {
            let removed = match stuck(&e) {
                Some(Stuck::HalfCreated) => super::stale::remove_stuck_services(
                    |service| service == name,
                    super::stale::HALF_CREATED_MIN_AGE,
                ),
                Some(Stuck::Abandoned) => super::stale::remove_abandoned_service(name),
                None => return Err(e),
            };
            match removed {
                Ok(removed) if !removed.is_empty() => open(),
                _ => Err(e),
            }
        }
        ok => ok,
    }
}

fn service_name(name: &str) -> Result<ServiceName, PortOpenError> {
    ServiceName::new(name).map_err(|source| PortOpenError::Name {
        name: name.to_string(),
        source,
    })
}

/// Opens (or creates) the event service `name` (the twin of a pub-sub
/// service) with `qos`.
pub fn open_event(
    node: &IpcNode,
    name: &str,
    qos: &Qos,
) -> Result<iceoryx2::service::port_factory::event::PortFactory<ipc::Service>, PortOpenError> {
    let service_name = service_name(name)?;
    let open = || {
        node.service_builder(&service_name)
            .event()
            .max_notifiers(qos.max_notifiers)
            .max_listeners(qos.max_listeners)
            .max_nodes(qos.max_nodes)
            .open_or_create()
    };
    let hangs = |e: &EventOpenOrCreateError| match e {
        EventOpenOrCreateError::EventOpenError(EventOpenError::HangsInCreation) => {
            Some(Stuck::HalfCreated)
        }
        EventOpenOrCreateError::EventOpenError(EventOpenError::IsMarkedForDestruction) => {
            Some(Stuck::Abandoned)
        }
        _ => None,
    };
    retry_if_half_created(name, open, hangs).map_err(|source| PortOpenError::Event {
        name: name.to_string(),
        source,
    })
}

/// Publisher plus notifier of one topic.
#[derive(Debug)]
pub struct Sender<T: Debug + ZeroCopySend + Copy + 'static> {
    name: String,
    factory: PubSubFactory<ipc::Service, T, ()>,
    publisher: Publisher<ipc::Service, T, ()>,
    notifier: Notifier<ipc::Service>,
}

impl<T: Debug + ZeroCopySend + Copy + 'static> Sender<T> {
    /// Opens the topic `name` for sending.
    pub fn open(node: &IpcNode, name: &str, qos: &Qos) -> Result<Self, PortOpenError> {
        let factory = open_pubsub::<T>(node, name, qos)?;
        let port = |source: PortCreateError| PortOpenError::Port {
            name: name.to_string(),
            source,
        };
        let publisher = factory
            .publisher_builder()
            .create()
            .map_err(|e| port(e.into()))?;
        let notifier = open_event(node, name, qos)?
            .notifier_builder()
            .create()
            .map_err(|e| port(e.into()))?;
        Ok(Self {
            name: name.to_string(),
            factory,
            publisher,
            notifier,
        })
    }

    /// Publishes `value` (a copy into shared memory) and wakes the listeners.
    pub fn send(&self, value: T) -> Result<(), PortIoError> {
        self.publisher
            .send_copy(value)
            .map_err(|source| PortIoError::Send {
                name: self.name.clone(),
                source,
            })?;
        self.notify()
    }

    /// Wakes the listeners without sending (e.g. after a late subscriber
    /// connected, so that it fetches the history).
    pub fn notify(&self) -> Result<(), PortIoError> {
        self.notifier
            .notify()
            .map(|_| ())
            .map_err(|source| PortIoError::Notify {
                name: self.name.clone(),
                source,
            })
    }

    /// Connects subscribers that appeared since the last send and delivers
    /// the history to them.
    pub fn update_connections(&self) -> Result<(), PortIoError> {
        self.publisher
            .update_connections()
            .map_err(|source| PortIoError::Connect {
                name: self.name.clone(),
                source,
            })
    }

    /// Subscribers currently attached to the service.
    pub fn subscriber_count(&self) -> usize {
        self.factory.dynamic_config().number_of_subscribers()
    }

    /// The service name.
    pub fn name(&self) -> &str {
        &self.name
    }
}

/// Subscriber plus listener of one topic.
#[derive(Debug)]
pub struct Receiver<T: Debug + ZeroCopySend + Copy + 'static> {
    name: String,
    factory: PubSubFactory<ipc::Service, T, ()>,
    subscriber: Subscriber<ipc::Service, T, ()>,
    listener: Listener<ipc::Service>,
}

impl<T: Debug + ZeroCopySend + Copy + 'static> Receiver<T> {
    /// Opens the topic `name` for receiving.
    pub fn open(node: &IpcNode, name: &str, qos: &Qos) -> Result<Self, PortOpenError> {
        let factory = open_pubsub::<T>(node, name, qos)?;
        let port = |source: PortCreateError| PortOpenError::Port {
            name: name.to_string(),
            source,
        };
        let subscriber = factory
            .subscriber_builder()
            .create()
            .map_err(|e| port(e.into()))?;
        let listener = open_event(node, name, qos)?
            .listener_builder()
            .create()
            .map_err(|e| port(e.into()))?;
        Ok(Self {
            name: name.to_string(),
            factory,
            subscriber,
            listener,
        })
    }

    /// The next received value, copied out of shared memory.
    pub fn receive(&self) -> Result<Option<T>, PortIoError> {
        match self.subscriber.receive() {
            Ok(sample) => Ok(sample.map(|s| *s.payload())),
            Err(source) => Err(PortIoError::Receive {
                name: self.name.clone(),
                source,
            }),
        }
    }

    /// Like [`Receiver::receive`], plus the id of the publisher that sent
    /// the value (unique per publisher port, so a restarted plant's samples
    /// are told from a stale copy of the old plant's).
    pub fn receive_with_origin(&self) -> Result<Option<(T, u128)>, PortIoError> {
        match self.subscriber.receive() {
            Ok(sample) => Ok(sample.map(|s| (*s.payload(), s.header().publisher_id().value()))),
            Err(source) => Err(PortIoError::Receive {
                name: self.name.clone(),
                source,
            }),
        }
    }

    /// Sleeps until a publisher notifies or `timeout` passes. Returns
    /// early (with or without an error) on a termination signal, so the
    /// caller must check for termination after each call.
    pub fn wait(&self, timeout: Duration) -> Result<(), PortIoError> {
        // A zero timeout would block forever in the socket-based event
        // (SO_RCVTIMEO 0 means "no timeout"): poll once instead.
        let result = if timeout < MIN_WAIT {
            self.listener.try_wait(|_| {})
        } else {
            self.listener.timed_wait(|_| {}, timeout)
        };
        result.map(|_| ()).map_err(|source| PortIoError::Wait {
            name: self.name.clone(),
            source,
        })
    }

    /// Like [`Receiver::wait`], but with a precise timeout: the socket
    /// timeout of `wait` is rounded to kernel ticks (it can wake several
    /// milliseconds late), while this sleeps in `ppoll(2)` on the
    /// listener's socket with a nanosecond timeout (kernel timer slack
    /// aside). Returns [`PortIoError::Terminated`] when a termination signal
    /// ended the wait (the signal is consumed, see [`termination_signal`]).
    ///
    /// This used to build an iceoryx2 WaitSet (an epoll instance,
    /// attach, wait, detach, close) on every call, i.e. on every sample;
    /// one `ppoll` on the socket is the same wait with one system call.
    pub fn wait_precise(&self, timeout: Duration) -> Result<(), PortIoError> {
        use iceoryx2_bb_posix::file_descriptor::FileDescriptorBased;
        if timeout < MIN_WAIT {
            return self.wait(timeout);
        }
        // SAFETY: the handle is only polled, never closed or stored; the
        // listener owning it outlives the call.
        let fd = unsafe { self.listener.file_descriptor().native_handle() };
        let mut poll = libc::pollfd {
            fd,
            events: libc::POLLIN,
            revents: 0,
        };
        let timeout = libc::timespec {
            tv_sec: timeout.as_secs().min(i32::MAX as u64) as libc::time_t,
            tv_nsec: timeout.subsec_nanos() as libc::c_long,
        };
        // SAFETY: `poll` is one valid pollfd and `timeout` a valid timespec,
        // both outliving the call; a null signal mask leaves the mask as is.
        let polled = unsafe { libc::ppoll(&mut poll, 1, &timeout, std::ptr::null()) };
        if polled < 0 {
            let error = std::io::Error::last_os_error();
            if error.kind() != std::io::ErrorKind::Interrupted {
                return Err(PortIoError::Poll {
                    name: self.name.clone(),
                    source: error,
                });
            }
            if fetch_termination().is_some() {
                return Err(PortIoError::Terminated {
                    name: self.name.clone(),
                });
            }
        }
        // Consume the notification so the socket is not readable next time.
        self.listener
            .try_wait(|_| {})
            .map_err(|source| PortIoError::Wait {
                name: self.name.clone(),
                source,
            })?;
        Ok(())
    }

    /// Takes every pending value in place (not copied out of shared
    /// memory) and hands each, with the id of the publisher that sent it
    /// (as [`Receiver::receive_with_origin`]), to `take`; returns how many
    /// there were. For a reader that only looks at large samples (the
    /// recorder). Stops at `take`'s first error.
    pub fn drain_in_place<E: From<PortIoError>>(
        &self,
        mut take: impl FnMut(&T, u128) -> Result<(), E>,
    ) -> Result<usize, E> {
        let mut count = 0;
        loop {
            match self.subscriber.receive() {
                Ok(Some(sample)) => {
                    take(sample.payload(), sample.header().publisher_id().value())?;
                    count += 1;
                }
                Ok(None) => return Ok(count),
                Err(source) => {
                    return Err(PortIoError::Receive {
                        name: self.name.clone(),
                        source,
                    }
                    .into())
                }
            }
        }
    }

    /// The listener, for a caller that sleeps on several receivers in one
    /// WaitSet (the recorder); [`Receiver::wait`] is the wait on one.
    pub fn listener(&self) -> &Listener<ipc::Service> {
        &self.listener
    }

    /// Publishers currently attached to the service.
    pub fn publisher_count(&self) -> usize {
        self.factory.dynamic_config().number_of_publishers()
    }

    /// The service name.
    pub fn name(&self) -> &str {
        &self.name
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Instant;

    /// Sends SIGCONT to the calling thread's sibling `tid` after `after`.
    fn continue_thread_after(tid: libc::pid_t, after: Duration) -> std::thread::JoinHandle<()> {
        std::thread::spawn(move || {
            std::thread::sleep(after);
            // SAFETY: tgkill with this process's id, a live thread's id and
            // a valid signal number has no memory effects.
            let sent =
                unsafe { libc::syscall(libc::SYS_tgkill, libc::getpid(), tid, libc::SIGCONT) };
            assert_eq!(sent, 0, "tgkill: {}", std::io::Error::last_os_error());
        })
    }

    #[test]
    fn a_sigcont_neither_shortens_a_sleep_nor_reads_as_a_termination() {
        let node = create_node("sleep-sigcont-test").unwrap();
        // SAFETY: gettid has no preconditions.
        let tid = unsafe { libc::gettid() };
        // iceoryx2's handler for SIGCONT is installed with the node's first
        // signal check: without it the signal would interrupt nothing.
        assert!(termination_signal(&node).is_none());
        let sender = continue_thread_after(tid, Duration::from_millis(50));
        let started = Instant::now();
        assert!(
            sleep(&node, Duration::from_millis(300)),
            "not a termination"
        );
        let slept = started.elapsed();
        sender.join().unwrap();
        assert!(slept >= Duration::from_millis(300), "slept only {slept:?}");

        // What the fix is about: iceoryx2's own wait ends on the same signal.
        let sender = continue_thread_after(tid, Duration::from_millis(50));
        let started = Instant::now();
        let waited = node.wait(Duration::from_millis(300));
        sender.join().unwrap();
        assert!(
            waited.is_err() && started.elapsed() < Duration::from_millis(300),
            "iceoryx2's Node::wait no longer ends on SIGCONT ({waited:?} after {:?}): \
             `sleep` may not need its loop any more",
            started.elapsed()
        );
    }
}
