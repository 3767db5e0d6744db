//! The robust min–max solver of problem `P(x_t, T_c, T_p)` (Section III)
//! over bang–bang feedback strategies `k^{Λ_j}` (Section V).
//!
//! ```text
//! V(x_t) = min_{Λ1…Λ_Nc} max_{d ∈ scenarios}  ∫ L + W(x(t + T_p))
//! ```
//!
//! with `+∞` when a scenario leaves `X` or ends outside `S`. The maximum over
//! measurable `d` is replaced by a finite scenario set ([`settings`]); the
//! minimum over `Λ` is exact for `N_c ≤ 2` and bounded for `N_c ≥ 3`:
//!
//! 1. `Λ = 0` (`k_aux` everywhere) is evaluated first and in full, so the
//!    returned value is never above `V(0)`, whatever the deadline.
//! 2. Warm start: the previous solution shifted by one interval
//!    (`Λ2…Λ_Nc, 0`) — the candidate of the proof of Lemma 4.4.
//! 3. Stage 1 (`N_c = 1`): the `2^M` bang–bang values at `x_t`.
//!    Stage 2: for each first control, every assignment of controls to the
//!    stage-2 branch states, in order of value, until one is realisable by
//!    a single `Λ2` ([`assign`], [`lp`]) — exact over the scenario set.
//!    Stages `3…N_c` (with later stages at `k_aux`) are then improved one
//!    at a time by a realisable local search: an upper bound.
//! 4. `N_c ≥ 3`: the full-information value (minimiser sees every node, no
//!    realisability) is a lower bound; the status reports the gap.
//!
//! Every search step prunes against the incumbent: a partial cost that
//! reaches it ends the branch (`L, W ≥ 0`). All buffers live in a
//! workspace sized by [`Solver::new`].
//!
//! ```
//! use controller::solver::{Solver, SolverSettings, SolveStatus};
//! use shared::unicycle::{Unicycle, UnicycleParams};
//! let model = Unicycle::new(UnicycleParams::default()).unwrap();
//! let mut solver = Solver::new(model, SolverSettings::default_adversary(1)).unwrap();
//! let result = solver.solve(&Unicycle::state(-0.5, 0.5, 0.0), None).unwrap();
//! assert!(result.value <= result.value_kaux);
//! assert_eq!(result.status, SolveStatus::Optimal);
//! ```

mod assign;
mod context;
mod leaf_cache;
pub mod lp;
mod model;
mod pool;
mod result;
mod rollout;
mod search;
pub mod settings;
mod tree;
mod unicycle;
mod workspace;

pub use result::{BranchNode, SolveCounts, SolveResult, SolveStatus};
pub use settings::{SettingsError, SolverSettings};

use context::Context;
pub use model::{
    aux_run_by_intervals, generic_aux_interval, AuxMemo, AuxRun, Interval, LevelMemo, RecentMemo,
    SolverModel, WithoutFastPath, LEVEL_MEMO_SLOTS, RECENT_MEMO_SLOTS,
};
use shared::model::{Lambda, State};
use std::time::Instant;
use thiserror::Error;
use workspace::Workspace;

/// [`Solver::new`] cannot build a solver.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SolverSetupError {
    /// A setting is out of range.
    #[error("solver settings: {0}")]
    Settings(#[from] SettingsError),
    /// The design's dimensions or boxes are inconsistent.
    #[error("inconsistent design: {0}")]
    Design(&'static str),
    /// `threads > 1` and the OS refused a worker thread.
    #[error("threads = {threads}: cannot start the solver's worker threads: {reason}")]
    Threads {
        /// The requested thread count.
        threads: usize,
        /// What the OS said.
        reason: String,
    },
}

/// A solve cannot run for this state (the caller should stop safely).
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SolveError {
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
}

/// The min–max MPC solver for one design, with its workspace and the
/// previous solution (warm start).
#[derive(Debug, Clone)]
pub struct Solver<D, const N: usize, const M: usize, const P: usize> {
    ctx: Context<D, N, M, P>,
    ws: Workspace<N, M, P>,
    result: SolveResult<N, M, P>,
    settings: SolverSettings,
}

impl<D, const N: usize, const M: usize, const P: usize> Solver<D, N, M, P>
where
    D: SolverModel<N, M, P> + Clone + Send + Sync + 'static,
{
    /// Validates the settings against the design and sizes the workspace:
    /// `levels^{N_c−1} · 2^M` stage values, an LP tableau for
    /// `levels^{N_c−1}` points, and `O(N_p)` signal and trajectory buffers;
    /// with `threads > 1`, starts the worker pool (`threads − 1` threads,
    /// kept for the solver's lifetime).
    pub fn new(design: D, settings: SolverSettings) -> Result<Self, SolverSetupError> {
        settings.validate(design.prediction_steps())?;
        if M == 0 || M > 7 {
            return Err(SolverSetupError::Design("control dimension must be 1..=7"));
        }
        if N == 0 {
            return Err(SolverSetupError::Design("state dimension must be >= 1"));
        }
        let (u_min, u_max) = (design.control_min(), design.control_max());
        if (0..M).any(|j| {
            u_min[j].partial_cmp(&u_max[j]) != Some(std::cmp::Ordering::Less)
                || !u_min[j].is_finite()
                || !u_max[j].is_finite()
        }) {
            return Err(SolverSetupError::Design(
                "control box needs finite u_min < u_max",
            ));
        }
        let (d_min, d_max) = (design.disturbance_min(), design.disturbance_max());
        if (0..P)
            .any(|i| !(d_min[i] <= 0.0 && 0.0 <= d_max[i] && (d_max[i] - d_min[i]).is_finite()))
        {
            return Err(SolverSetupError::Design(
                "disturbance box must be finite and contain 0",
            ));
        }
        let delta = design.sampling_interval();
        if !(delta.is_finite() && delta > 0.0) {
            return Err(SolverSetupError::Design(
                "sampling interval must be positive",
            ));
        }
        let ctx = Context::new(design, &settings);
        let mut ws = Workspace::new(&ctx);
        if settings.threads > 1 {
            let pool =
                pool::Pool::new(&ctx, settings.threads).map_err(|e| SolverSetupError::Threads {
                    threads: settings.threads,
                    reason: e.to_string(),
                })?;
            ws.pool = Some(pool);
        }
        let nodes: usize = (0..ctx.nc).map(|s| ctx.branch_d.len().pow(s as u32)).sum();
        let result = SolveResult::with_capacity(ctx.nc, ctx.np, nodes);
        Ok(Self {
            ctx,
            ws,
            result,
            settings,
        })
    }

    /// The settings.
    pub fn settings(&self) -> &SolverSettings {
        &self.settings
    }

    /// The result of the most recent successful solve.
    pub fn last_result(&self) -> &SolveResult<N, M, P> {
        &self.result
    }

    /// The last solve's critical path in model steps: its steps minus those
    /// that worker threads ran beside the longest one in each parallel
    /// batch (equals `counts.steps` with one thread). A machine-independent
    /// estimate of the parallel solve time, for benchmarks.
    pub fn last_critical_path_steps(&self) -> u64 {
        self.result.counts.steps - self.ws.parallel_steps
    }

    /// Forgets the previous solution (no warm start and no decrease
    /// reference on the next solve).
    pub fn reset_warm_start(&mut self) {
        self.ws.has_prev = false;
        self.ws.reference = f64::INFINITY;
    }

    /// Capacity of every buffer (workspace and result), to check that
    /// repeated solves allocate nothing.
    pub fn capacity(&self) -> usize {
        self.ws.capacity()
            + self.result.lambdas.capacity()
            + self.result.worst_disturbance.capacity()
            + self.result.predicted_states.capacity()
            + self.result.branch_nodes.capacity()
    }

    /// Solves `P(x_t, T_c, T_p)`. `deadline`: return the best strategy found
    /// by then (`Λ = 0` is always evaluated in full first).
    pub fn solve(
        &mut self,
        x: &State<N>,
        deadline: Option<Instant>,
    ) -> Result<&SolveResult<N, M, P>, SolveError> {
        if let Some((index, value)) = x.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(SolveError::NonFiniteState {
                index,
                value: *value,
            });
        }
        if !self.ctx.design.satisfies_state_constraint(x) {
            return Err(SolveError::OutsideStateConstraint {
                state: x.iter().copied().collect(),
            });
        }
        let x = self.ctx.design.normalize_state(x);
        let enforce = self.settings.enforce_decrease;
        search::run(
            &self.ctx,
            &mut self.ws,
            &mut self.result,
            &x,
            deadline,
            enforce,
        );
        Ok(&self.result)
    }

    /// Evaluates a given strategy on the scenario set (no search), e.g. to
    /// check a returned `Λ` independently of the search that found it.
    pub fn evaluate(&mut self, x: &State<N>, lambdas: &[Lambda<M, N>]) -> f64 {
        for (slot, lambda) in self.ws.lambdas.iter_mut().zip(lambdas) {
            *slot = *lambda;
        }
        tree::strategy_value(&self.ctx, &mut self.ws, 0, x, 0.0, f64::INFINITY)
    }
}
