//! The `minmax-mpc` application: the launcher of the three-process demo, the
//! single-process simulator and the exit-code conventions. The binary
//! (`src/main.rs`) only parses the command line and dispatches here; tests
//! and examples call these modules directly.
#![warn(missing_docs)]

pub mod closed_loop;
pub mod conformance;
pub mod exit;
pub mod experiments;
pub mod launcher;
pub mod replay;
pub mod roles;
pub mod sim;
pub mod system;

pub use roles::main_with;

/// What [`model_params!`] expands to needs (serde's derives, through this
/// crate, so a system's crate does not have to depend on serde).
#[doc(hidden)]
pub mod __private {
    pub use serde;
}
