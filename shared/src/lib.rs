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
//! * [`box_set`]: axis-aligned boxes of states (`X`, `Θ`, `X0` of most
//!   designs): membership, grids, the least value on the boundary;
//! * [`unicycle`]: the worked example of Section VI, as printed and as
//!   corrected (see `docs/paper-deviations.md`);
//! * [`describe`]: a system's component names and units and how it is
//!   drawn, as plain data (what the recorder needs of a model);
//! * [`disturbance`]: the disturbance signals a simulated plant applies;
//! * [`angle`]: wrapping helpers, because every heading is kept in `[−π, π)`;
//! * [`contract`]: what the processes exchange over iceoryx2 — payloads,
//!   service names, QoS, events, the handshake, liveness, and the ports
//!   that open them (also the Python module generated from them);
//! * [`scenario`]: one run's configuration as one validated value (TOML
//!   file, flags, defaults), which every process reads;
//! * [`flags`]: the command-line flags that set scenario values, one
//!   struct per concern, shared by every command that takes them;
//! * [`exit`]: the exit codes of every process;
//! * [`rng`]: the seeded generator (SplitMix64) of the simulated
//!   disturbance and of the tests;
//! * [`realtime`]: real-time scheduling options of a role process;
//! * [`timeline`]: the opt-in per-sample timeline of the loop's stages
//!   (`--timeline`), and the report that joins the processes' files.
//!
//! The model math ([`model`], [`integrate`], [`unicycle`], [`angle`],
//! [`disturbance`]) is pure and allocation-free: the solver calls it in its
//! hot loop, the plant calls it once per sample. The rest does I/O (iceoryx2,
//! files, the OS) and allocates where it sets things up, not per sample.
#![warn(missing_docs)]

pub mod angle;
pub mod box_set;
pub mod contract;
pub mod describe;
pub mod disturbance;
pub mod exit;
pub mod flags;
pub mod integrate;
pub mod model;
pub mod realtime;
pub mod rng;
pub mod scenario;
pub mod timeline;
pub mod unicycle;
