//! The plant: the plant runtime, the simulated unicycle as its driver, and
//! the `plant` process.
//!
//! [`runtime`] is the safety-critical part every plant shares — watchdog,
//! command checks, the realtime or lockstep clock, liveness, statistics and
//! events — behind a small driver interface ([`runtime::PlantDriver`]: read
//! the state, apply a control for an interval, stop), so a robot's driver
//! can live in its own crate (`examples/udp_robot`). [`simulator`]
//! integrates the model under CLSS sampling; it is shared by the
//! single-process `sim` and is the `plant` process's driver. [`watchdog`]
//! and [`command_check`] are the pure safety rules the runtime applies to
//! every command; [`stats`] is what it reports; [`cli`] is the process entry
//! point.
#![warn(missing_docs)]
#![forbid(unsafe_code)]

pub mod cli;
pub mod command_check;
pub mod runtime;
pub mod simulator;
pub mod stats;
pub mod watchdog;
