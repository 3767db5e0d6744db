//! The contract between the processes and the model math every process needs.
//!
//! This crate is the bottom of the dependency graph: `plant`, `controller` and
//! `recorder` all depend on it, it depends on none of them. It holds
//!
//! * [`model`]: the generic model interface of Section II of Fontes & Magni
//!   (2003) — dynamics `f(x, u, d)`, box sets `U` and `D`, the state constraint
//!   `X`, the running cost `L` — and the design objects of Sections III and V
//!   (`Θ`, `S`, `W`, `σ_aux`, the bang–bang law `k^Λ`, eq. 8–11);
//! * [`integrate`]: a generic RK4 one-interval step for any model;
//! * [`unicycle`]: the worked example of Section VI, as printed and as
//!   corrected (see `docs/paper-deviations.md`);
//! * [`describe`]: a system's component names and units and how it is
//!   drawn, as plain data (what the recorder needs of a model);
//! * [`disturbance`]: the disturbance signals a simulated plant applies;
//! * [`angle`]: wrapping helpers, because every heading is kept in `[−π, π)`.
//!
//! Everything here is pure and allocation-free: the solver calls it in its
//! hot loop, the plant calls it once per sample.
#![warn(missing_docs)]

pub mod angle;
pub mod contract;
pub mod describe;
pub mod disturbance;
pub mod integrate;
pub mod model;
pub mod realtime;
pub mod scenario;
pub mod unicycle;
