//! The recorder: writes every run to MCAP with Foxglove-ready channels.
#![warn(missing_docs)]

pub mod cli;
