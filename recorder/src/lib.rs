//! The recorder: writes every run to MCAP with Foxglove-ready channels.
//!
//! One file per run, chunked and zstd-compressed with the summary and
//! indexes at the end ([`writer`], whose file writes run on a thread of
//! their own, [`file_thread`]); the project's messages on JSON channels
//! with JSON Schemas whose field names read well in Foxglove's Plot panel
//! ([`records`], [`topics`]); Foxglove's well-known `FrameTransform`,
//! `SceneUpdate` and `Log` so the 3D and Log panels draw the run without
//! set-up ([`foxglove`], [`scene`]); run metadata and the scenario as an
//! attachment ([`metadata`]). [`recording`] ties these together per sample
//! (and counts the samples it never received, [`drops`]),
//! [`subscribe`] feeds it from iceoryx2, and [`scan`], [`structure`],
//! [`inspect`] and [`verify`] read a file back, [`recover`] rebuilds a truncated one; [`read`] gives its samples and commands
//! back as payloads (for `replay`). A run of any model other than the
//! unicycle is recorded from its description ([`model`]: field names and
//! schemas, [`model_records`], [`model_scene`]), and [`layout`] generates
//! its Foxglove layout. See `docs/recording.md`.
#![warn(missing_docs)]
#![forbid(unsafe_code)]

pub mod cli;
pub mod clock;
pub mod drops;
pub mod file_thread;
pub mod foxglove;
pub mod inspect;
pub mod layout;
pub mod message_schema;
pub mod metadata;
pub mod model;
pub mod model_records;
pub mod model_scene;
pub mod read;
pub mod recording;
pub mod records;
pub mod recover;
pub mod scan;
pub mod scene;
pub mod structure;
pub mod subscribe;
pub mod topics;
pub mod verify;
pub mod writer;
