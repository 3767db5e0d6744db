//! Filling the diagnostics payload from a decision and, for the MPC, the
//! full result of the last solve (Λ of every interval of the horizon and
//! the worst-case predicted states). Writes into a reused buffer: no
//! allocation per sample.

use crate::policy::{Decision, Policy, PolicyKind};
use crate::solver::SolverModel;
use shared::contract::{
    Diagnostics, SolveStatusWord, StateSample, LAMBDA_CAPACITY, PREDICTION_CAPACITY, STATE_CAPACITY,
};

/// Writes what the policy reported for `sample` into `out` (Λ rows of
/// `N + 1` entries: offset, then the `N` gains).
pub fn fill<D, const N: usize, const M: usize, const P: usize>(
    out: &mut Diagnostics,
    sample: &StateSample,
    decision: &Decision<M>,
    policy: &Policy<D, N, M, P>,
) where
    D: SolverModel<N, M, P> + Clone + Send + Sync + 'static,
{
    let row_len = N + 1;
    *out = Diagnostics::empty(sample.sequence, sample.time_s);
    out.control_dim = M as u32;
    out.state_dim = N as u32;
    out.policy = match policy.config().kind {
        PolicyKind::Kaux => 0,
        PolicyKind::Mpc => 1,
    };
    match &decision.solve {
        Some(solve) => {
            out.value = solve.value;
            out.value_kaux = solve.value_kaux;
            out.solve_time_us = solve.solve_time_us;
            out.set_solve_status(solve.status);
        }
        None => out.set_solve_status(SolveStatusWord::Kaux),
    }
    let Some(result) = policy.last_solve() else {
        return;
    };
    let intervals = result.lambdas.len().min(LAMBDA_CAPACITY / (M * row_len));
    for (i, lambda) in result.lambdas.iter().take(intervals).enumerate() {
        for j in 0..M {
            let base = (i * M + j) * row_len;
            out.lambda[base] = lambda.offset[j];
            for c in 0..N {
                out.lambda[base + 1 + c] = lambda.gain[(j, c)];
            }
        }
    }
    out.lambda_intervals = intervals as u32;
    out.lambda_row_len = row_len as u32;
    let predicted = result.predicted_states.len().min(PREDICTION_CAPACITY);
    for (i, x) in result.predicted_states.iter().take(predicted).enumerate() {
        out.prediction[i * STATE_CAPACITY..i * STATE_CAPACITY + N].copy_from_slice(x.as_slice());
    }
    out.prediction_len = predicted as u32;
}
