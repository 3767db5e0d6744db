//! `minmax-mpc`: one binary, several processes.
//!
//! With no subcommand it runs the main job, the three-process demo
//! ([`minmax_mpc::launcher`]). The launcher starts this same executable
//! again as `minmax-mpc plant …`, `minmax-mpc controller …` and
//! `minmax-mpc recorder …`, so the three are real, separate processes that
//! talk only over iceoryx2, while `cargo run --release` builds one binary.
//! `sim` is the single-process closed loop with no IPC.
//!
//! The whole command line lives in the library ([`minmax_mpc::main_with`]),
//! so a crate with its own system gets the same CLI by passing its own
//! registry; this binary passes the built-in one (the unicycle).
//!
//! Exit codes: 0 success (for `sim`: Θ reached), 1 failure, 2 bad input
//! (malformed flags or configuration), 3 ran but did not reach Θ by t-max,
//! 4 the state left X, 5 (`replay`) a command differs from the recorded one,
//! 6 (`run`) the plant contradicts the scenario, 7 (`run`) not fully
//! recorded, 8 (`conformance`) the plant broke a rule of the contract (see
//! `minmax_mpc::exit`).

use std::process::ExitCode;

fn main() -> ExitCode {
    minmax_mpc::main_with(minmax_mpc::system::Registry::builtin())
}
