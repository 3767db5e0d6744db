//! Feedback policies: what the controller applies at a sampling instant.
//!
//! A [`Policy`] maps the sampled state `x(t_i)` to the control held over
//! `[t_i, t_i + δ)` (step 3 of the MPC algorithm of Section III). `Kaux`
//! applies the auxiliary law; `Mpc` solves `P(x_{t_i}, T_c, T_p)` and applies
//! `k^{Λ1}(x_{t_i})`. Both the single-process `sim` and the `controller`
//! process go through this type, so they decide identically.

use crate::solver::{
    SolveError, SolveResult, Solver, SolverModel, SolverSettings, SolverSetupError,
};
use serde::{Deserialize, Serialize};
use shared::model::{k_aux, Control, State};
use shared::unicycle::{CONTROL_DIM, DISTURBANCE_DIM, STATE_DIM};
use std::borrow::Cow;
use std::time::{Duration, Instant};
use thiserror::Error;

/// Which feedback the controller applies.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum PolicyKind {
    /// The auxiliary law `k_aux` (`Λ = 0` everywhere).
    Kaux,
    /// The robust min–max MPC.
    #[default]
    Mpc,
}

/// Which disturbance family the MPC's maximiser searches.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum AdversaryKind {
    /// The default scenario tree (fast).
    #[default]
    Default,
    /// The stronger, slower adversary.
    Strong,
}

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
    /// The solver status, as a short name ([`crate::solver::SolveStatus::name`];
    /// borrowed, so that a decision allocates nothing).
    pub status: Cow<'static, str>,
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
    /// A state component is NaN or infinite.
    #[error("state component {index} = {value} is not finite")]
    NonFiniteState {
        /// Which component.
        index: usize,
        /// Its value.
        value: f64,
    },
    /// The state is outside `X`.
    #[error("state {state:?} is outside the state constraint X")]
    OutsideStateConstraint {
        /// The state.
        state: Vec<f64>,
    },
    /// The requested policy is not available.
    #[error("policy {0:?} is not available in this build")]
    Unavailable(PolicyKind),
    /// The MPC solver could not be built from this configuration.
    #[error("building the MPC solver: {0}")]
    SolverSetup(#[from] SolverSetupError),
}

impl From<SolveError> for PolicyError {
    fn from(error: SolveError) -> Self {
        match error {
            SolveError::NonFiniteState { index, value } => Self::NonFiniteState { index, value },
            SolveError::OutsideStateConstraint { state } => Self::OutsideStateConstraint { state },
        }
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
            return Err(PolicyError::NonFiniteState {
                index,
                value: *value,
            });
        }
        if !self.design.satisfies_state_constraint(x) {
            return Err(PolicyError::OutsideStateConstraint {
                state: x.iter().copied().collect(),
            });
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
                status: Cow::Borrowed(result.status.name()),
            }),
        })
    }
}
