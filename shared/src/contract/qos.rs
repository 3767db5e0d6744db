//! Quality-of-service settings of each service.
//!
//! Every process opens services with `open_or_create` and these same values,
//! so whichever starts first creates the service and the others open it
//! (start-order independence). iceoryx2 refuses to open a service whose
//! settings are smaller than requested, so a peer with different numbers
//! fails at open rather than losing samples at run time.

/// The settings of one publish–subscribe service (and its event twin).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Qos {
    /// Samples a late subscriber receives on connect.
    pub history_size: usize,
    /// Samples a subscriber can hold before the oldest is overwritten
    /// (safe overflow: a slow reader never blocks a writer).
    pub subscriber_max_buffer_size: usize,
    /// Maximum publishers.
    pub max_publishers: usize,
    /// Maximum subscribers.
    pub max_subscribers: usize,
    /// Maximum nodes attached to the service.
    pub max_nodes: usize,
    /// Maximum notifiers of the event twin.
    pub max_notifiers: usize,
    /// Maximum listeners of the event twin.
    pub max_listeners: usize,
}

/// What the data services share: a 1024-sample buffer per subscriber (the
/// recorder loses nothing during an MCAP flush: ≈ 10 s of states at the
/// default δ), one publisher plus a restarted one, and room for the run's
/// readers (controller, recorder, launcher, tools).
const DATA_QOS: Qos = Qos {
    history_size: 0,
    subscriber_max_buffer_size: 1024,
    max_publishers: 2,
    max_subscribers: 8,
    max_nodes: 12,
    max_notifiers: 4,
    max_listeners: 8,
};

/// Plant state samples: one publisher (the plant), readers are the
/// controller, the recorder, the launcher and tools. History 1 so a
/// controller that starts after the plant still sees the current sample.
pub const STATE_QOS: Qos = Qos {
    history_size: 1,
    ..DATA_QOS
};

/// Controller commands: one publisher (the controller), readers are the
/// plant, the recorder and tools. No history: a command answers one
/// sample and must never reach a plant that did not ask for it.
pub const COMMAND_QOS: Qos = DATA_QOS;

/// Controller diagnostics (one per answered sample).
pub const DIAGNOSTICS_QOS: Qos = DATA_QOS;

/// Plant ground truth (the disturbance actually applied; a real plant does
/// not publish it).
pub const GROUND_TRUTH_QOS: Qos = DATA_QOS;

/// Events and log lines; every process may publish.
pub const EVENTS_QOS: Qos = Qos {
    max_publishers: 8,
    max_notifiers: 8,
    ..DATA_QOS
};

/// The scenario announcement and the plant report (the handshake): history
/// 1, so a process that joins late still reads the one value.
pub const HANDSHAKE_QOS: Qos = Qos {
    history_size: 1,
    subscriber_max_buffer_size: 16,
    ..DATA_QOS
};

/// The recorder's progress (one `u64`, the newest state sequence it has
/// taken in): history 1, so a plant that opens it late reads the current
/// value; a small buffer, since only the newest value matters.
pub const RECORDER_PROGRESS_QOS: Qos = Qos {
    history_size: 1,
    subscriber_max_buffer_size: 4,
    ..DATA_QOS
};
