//! The plant: the simulated unicycle and the `plant` process around it.
//!
//! [`simulator`] integrates the model under CLSS sampling and is shared by the
//! single-process `sim` and the `plant` process. [`cli`] is the process.
#![warn(missing_docs)]

pub mod cli;
pub mod simulator;
