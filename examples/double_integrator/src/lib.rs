//! The double integrator with a bounded disturbance, as a user's own system
//! built only on the public APIs of `shared` and `controller`.
#![warn(missing_docs)]

pub mod model;
pub mod params;

pub use model::{DiState, DoubleIntegrator, CONTROL_DIM, DISTURBANCE_DIM, STATE_DIM};
pub use params::{DoubleIntegratorParams, ParamsError};
