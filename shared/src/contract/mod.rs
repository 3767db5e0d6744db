//! The inter-process contract: payload types, service names and QoS of one run.
//!
//! Plant, controller, recorder and launcher are separate processes that share
//! nothing but iceoryx2 services. Everything they must agree on lives here, so
//! that a mismatch is a compile error in Rust and an `IncompatibleTypes` error
//! at service open for a foreign plant — never a silently misread byte. The
//! same facts are written out for other languages in `docs/plant-contract.md`
//! (byte offsets included; [`layout`] tests keep the two in step).
//!
//! Design decisions, and why:
//!
//! * **Fixed capacity, explicit dimension.** Each vector is a fixed array
//!   (e.g. [`STATE_CAPACITY`] `f64`s) plus a `*_dim` field, so payloads are
//!   heap-free, `#[repr(C)]` and zero-copy, yet another model (up to the
//!   capacities) can use the same services.
//! * **Explicit type names** (`#[type_name("mmpc.StateSample.v1")]`), because
//!   the default name contains the Rust module path and a Python `ctypes`
//!   structure could never match it. The `.v1` suffix is bumped on any layout
//!   change, which makes an old peer fail loudly at open.
//! * **One pub-sub service plus one event service of the same name per
//!   topic.** iceoryx2 keys a service by name *and* pattern, so a receiver
//!   blocks on the event service and drains the pub-sub one when woken: no
//!   busy loop, no polling interval.
//! * **One prefix per run** (`mmpc/<run_id>/…`, see [`ServiceNames`]) so two
//!   runs on the same host never exchange a sample.
//! * **The command names the sample it answers**
//!   ([`Command::answers_sequence`]); the plant uses it for lockstep, for the
//!   watchdog ("fresh" = answers a recent sample) and to measure latency.
//!
//! ```
//! use shared::contract::{ServiceNames, StateSample};
//! let names = ServiceNames::new("demo-1").unwrap();
//! assert_eq!(names.state, "mmpc/demo-1/plant/state");
//! let sample = StateSample::new(7, 0.07, &[0.5, 0.0, 1.0], 0).unwrap();
//! assert_eq!(sample.state(), &[0.5, 0.0, 1.0]);
//! ```

pub mod backpressure;
mod event;
pub mod handshake;
pub mod liveness;
mod names;
mod payloads;
pub mod ports;
pub mod python;
mod qos;
mod solve_status;
pub mod stale;

#[cfg(test)]
mod layout;

pub use event::{
    ControllerCounters, Event, EventCode, EventLevel, EventSource, EVENT_TEXT_CAPACITY,
};
pub use handshake::{PlantReport, ScenarioAnnouncement, CONTRACT_VERSION};
pub use names::{
    generated_run_id, validate_run_id, RunIdError, ServiceNames, RUN_ID_MAX_LEN, SERVICE_ROOT,
};
pub use payloads::{
    command_status, state_flags, Command, Diagnostics, DimensionError, GroundTruth, StateSample,
    CONTROL_CAPACITY, DISTURBANCE_CAPACITY, LAMBDA_CAPACITY, PREDICTION_CAPACITY,
    SOLVE_STATUS_CAPACITY, STATE_CAPACITY,
};
pub use qos::{
    Qos, COMMAND_QOS, DIAGNOSTICS_QOS, EVENTS_QOS, GROUND_TRUTH_QOS, HANDSHAKE_QOS,
    RECORDER_PROGRESS_QOS, STATE_QOS,
};
pub use solve_status::SolveStatusWord;
