//! A stand-in for real hardware: a robot process with its own physics
//! behind a small UDP protocol on 127.0.0.1, and a plant built on the plant
//! runtime ([`plant::runtime`]) that drives it.
//!
//! Why: a contract only our own simulator follows is unproven. Here the
//! plant reaches its robot only through an impaired link (latency,
//! measurement noise, seeded packet loss), exactly what a driver for a real
//! robot faces, and the run must stay safe and reach Θ through it. The
//! crate is also the template for a user's own driver: [`driver`] is all a
//! robot needs beyond the runtime.
//!
//! * [`protocol`] — the datagrams (documented byte layout).
//! * [`robot`] and [`server`] — the robot process (`udp-robot`).
//! * [`driver`] — the plant's driver (`udp-robot-plant`).
#![warn(missing_docs)]
#![forbid(unsafe_code)]

pub mod driver;
pub mod protocol;
pub mod robot;
pub mod server;
