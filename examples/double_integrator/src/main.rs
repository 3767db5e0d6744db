//! The whole `minmax-mpc` CLI for the double integrator:
//! `cargo run --release -p double_integrator -- run` (also `sim`, `replay`,
//! `experiments`, the recorder's tools). The launcher restarts this
//! executable as plant, controller and recorder.

use double_integrator::DoubleIntegratorSystem;
use minmax_mpc::system::Registry;

fn main() -> std::process::ExitCode {
    minmax_mpc::main_with(Registry::new().register(DoubleIntegratorSystem))
}
