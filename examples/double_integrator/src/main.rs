//! The whole `minmax-mpc` CLI for the double integrator:
//! `cargo run --release -p double_integrator -- run` (plant, controller and
//! recorder: the launcher restarts this executable in each role) and `sim`;
//! `replay` and `experiments` are the unicycle's only so far and refuse
//! this model by name.

use double_integrator::DoubleIntegratorSystem;
use minmax_mpc::system::Registry;

fn main() -> std::process::ExitCode {
    minmax_mpc::main_with(Registry::new().register(DoubleIntegratorSystem))
}
