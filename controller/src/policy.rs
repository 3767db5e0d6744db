//! Feedback policies: what the controller applies at a sampling instant.
//!
//! A [`Policy`] maps the sampled state `x(t_i)` to the control held over
//! `[t_i, t_i + δ)` (step 3 of the MPC algorithm of Section III). `Kaux`
//! applies the auxiliary law; `Mpc` solves `P(x_{t_i}, T_c, T_p)` and applies
//! `k^{Λ1}(x_{t_i})`. Both the single-process `sim` and the `controller`
//! process go through this type, so they decide identically.

use crate::solver::{
    SolveError, SolveResult, SolveStatus, Solver, SolverModel, SolverSettings, SolverSetupError,
};
use serde::{Deserialize, Serialize};
use shared::contract::SolveStatusWord;
use shared::model::{k_aux, Control, State};
use shared::unicycle::{CONTROL_DIM, DISTURBANCE_DIM, STATE_DIM};
use std::time::{Duration, Instant};
use thiserror::Error;

/// Which feedback, and which adversary the MPC plans against: the
/// scenario's own types (one definition for the scenario file, the flags
/// and the policy).
pub use shared::scenario::{AdversaryKind, PolicyKind};

/// How to build a [`Policy`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct PolicyConfig {
    /// Which feedback.
    pub kind: PolicyKind,
    /// `N_c`, control horizon in intervals (MPC only).
    pub control_steps: usize,
    /// The maximiser's scenario family (MPC only).
    pub adversary: AdversaryKind,
    /// Solver threads (MPC only, `1..=64`; same results for every value).
    pub threads: usize,
}

impl Default for PolicyConfig {
    fn default() -> Self {
        Self {
            kind: PolicyKind::Mpc,
            control_steps: 2,
            adversary: AdversaryKind::Default,
            threads: 1,
        }
    }
}

/// What a solve reported, for logs, diagnostics and the `sim` summary.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SolveSummary {
    /// `V(x_t)`, the value of the returned strategy (`+∞` if infeasible).
    pub value: f64,
    /// `V` with `Λ = 0` (`k_aux` throughout).
    pub value_kaux: f64,
    /// Wall time of the solve, microseconds.
    pub solve_time_us: f64,
    /// The solver status, as the contract's word for it ([`status_word`]).
    pub status: SolveStatusWord,
}

/// The control to hold over the next interval, and how it was found.
#[derive(Debug, Clone, PartialEq)]
pub struct Decision<const M: usize> {
    /// The control.
    pub control: Control<M>,
    /// The solve behind it (`None` for `k_aux`).
    pub solve: Option<SolveSummary>,
}

/// A policy cannot decide for this state or could not be built.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum PolicyError {
    /// The state cannot be decided on (not finite, or outside `X`): the
    /// same check for `k_aux` as for the solver.
    #[error(transparent)]
    State(#[from] SolveError),
    /// The MPC solver could not be built from this configuration.
    #[error("building the MPC solver")]
    SolverSetup(#[from] SolverSetupError),
}

/// The contract's word ([`SolveStatusWord`]) for how a solve ended.
pub fn status_word(status: &SolveStatus) -> SolveStatusWord {
    match status {
        SolveStatus::Optimal => SolveStatusWord::Optimal,
        SolveStatus::Bounded { .. } => SolveStatusWord::Bounded,
        SolveStatus::Infeasible => SolveStatusWord::Infeasible,
        SolveStatus::DeadlineReached => SolveStatusWord::DeadlineReached,
    }
}

impl PolicyConfig {
    /// The solver settings this configuration asks for.
    pub fn solver_settings(&self) -> SolverSettings {
        let settings = match self.adversary {
            AdversaryKind::Default => SolverSettings::default_adversary(self.control_steps),
            AdversaryKind::Strong => SolverSettings::strong_adversary(self.control_steps),
        };
        SolverSettings {
            threads: self.threads,
            ..settings
        }
    }
}

/// A feedback policy over a bang–bang design with state, control and
/// disturbance dimensions `N`, `M`, `P` (defaults: the unicycle's).
#[derive(Debug, Clone)]
pub struct Policy<
    D,
    const N: usize = STATE_DIM,
    const M: usize = CONTROL_DIM,
    const P: usize = DISTURBANCE_DIM,
> {
    design: D,
    config: PolicyConfig,
    solver: Option<Solver<D, N, M, P>>,
    deadline: Option<Duration>,
}

impl<D, const N: usize, const M: usize, const P: usize> Policy<D, N, M, P>
where
    D: SolverModel<N, M, P> + Clone + Send + Sync + 'static,
{
    /// Builds the policy (for `Mpc`, the solver and its workspace).
    pub fn new(design: D, config: PolicyConfig) -> Result<Self, PolicyError> {
        let solver = match config.kind {
            PolicyKind::Kaux => None,
            PolicyKind::Mpc => Some(Solver::new(design.clone(), config.solver_settings())?),
        };
        Ok(Self {
            design,
            config,
            solver,
            deadline: None,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &PolicyConfig {
        &self.config
    }

    /// Sets a per-solve time budget (`None`: no deadline, the default). A
    /// solve that runs out returns its best strategy so far, never worse
    /// than `k_aux`.
    pub fn set_deadline(&mut self, budget: Option<Duration>) {
        self.deadline = budget;
    }

    /// The full result of the most recent MPC solve (`None` for `k_aux` or
    /// before the first solve).
    pub fn last_solve(&self) -> Option<&SolveResult<N, M, P>> {
        self.solver
            .as_ref()
            .map(Solver::last_result)
            .filter(|r| !r.lambdas.is_empty())
    }

    /// The control to hold over `[t_i, t_i + δ)` given the sampled `x(t_i)`.
    pub fn decide(&mut self, x: &State<N>) -> Result<Decision<M>, PolicyError> {
        if let Some((index, value)) = x.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(SolveError::NonFiniteState {
                index,
                value: *value,
            }
            .into());
        }
        if !self.design.satisfies_state_constraint(x) {
            return Err(SolveError::OutsideStateConstraint {
                state: x.iter().copied().collect(),
            }
            .into());
        }
        let Some(solver) = self.solver.as_mut() else {
            return Ok(Decision {
                control: k_aux(&self.design, x),
                solve: None,
            });
        };
        let deadline = self.deadline.map(|budget| Instant::now() + budget);
        let result = solver.solve(x, deadline)?;
        Ok(Decision {
            control: result.control,
            solve: Some(SolveSummary {
                value: result.value,
                value_kaux: result.value_kaux,
                solve_time_us: result.solve_time_us,
                status: status_word(&result.status),
            }),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_status_word_is_the_solver_status_name() {
        for status in [
            SolveStatus::Optimal,
            SolveStatus::Bounded { gap: 0.5 },
            SolveStatus::Infeasible,
            SolveStatus::DeadlineReached,
        ] {
            assert_eq!(status_word(&status).name(), status.name());
        }
    }
}
