//! The plant: the simulated unicycle and the `plant` process around it.
//!
//! [`simulator`] integrates the model under CLSS sampling and is shared by the
//! single-process `sim` and the `plant` process. [`process`] puts it behind
//! the contract's services in realtime or lockstep mode; [`watchdog`] and
//! [`command_check`] are the pure safety rules it applies to every command;
//! [`stats`] is what it reports; [`cli`] is the process entry point.
#![warn(missing_docs)]

pub mod cli;
pub mod command_check;
pub mod handshake;
pub mod process;
pub mod simulator;
pub mod stats;
pub mod watchdog;
