//! Lockstep runs of the real three-process system equal the single-process
//! `sim` bit for bit: every state sample and every command. The check is
//! the model-generic one of `ipc_support/lockstep.rs`, run here for the
//! unicycle (`examples/double_integrator/tests/ipc.rs` runs it for the
//! double integrator).

mod ipc_support;

use ipc_support::lockstep::{lockstep_equals_sim, Case};
use ipc_support::BIN;
use minmax_mpc::system::unicycle::UnicycleSystem;

#[test]
fn lockstep_runs_equal_sim_bit_for_bit_from_several_states() {
    let cases = [
        ("-0.7071,0.7071,-0.7854", "none", "kaux"),
        ("0.5,-0.3,2.0", "random:7", "kaux"),
        ("-0.2,-0.6,0.3", "const:0.05", "kaux"),
        ("0.5,-0.3,2.0", "random:7", "mpc"),
    ];
    for (x0, disturbance, policy) in cases {
        let case = Case {
            x0,
            disturbance,
            policy,
        };
        lockstep_equals_sim(BIN, &UnicycleSystem, case, &[]);
    }
}
