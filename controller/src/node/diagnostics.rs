//! Filling the diagnostics payload from a decision (reused buffer, no
//! allocation per sample).

use crate::policy::{Decision, Policy, PolicyKind};
use shared::contract::{Diagnostics, StateSample};
use shared::unicycle::Unicycle;

/// Writes what the policy reported for `sample` into `out`.
pub fn fill(
    out: &mut Diagnostics,
    sample: &StateSample,
    decision: &Decision<2>,
    policy: &Policy<Unicycle>,
) {
    *out = Diagnostics::empty(sample.sequence, sample.time_s);
    out.control_dim = 2;
    out.state_dim = 3;
    out.policy = match policy.config().kind {
        PolicyKind::Kaux => 0,
        PolicyKind::Mpc => 1,
    };
    match &decision.solve {
        Some(solve) => {
            out.value = solve.value;
            out.value_kaux = solve.value_kaux;
            out.solve_time_us = solve.solve_time_us;
            out.set_solve_status(&solve.status);
        }
        None => out.set_solve_status("kaux"),
    }
}
