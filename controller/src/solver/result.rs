//! The outcome of one solve: status, `Λ1…Λ_Nc`, values, the worst-case
//! scenario and its predicted trajectory, and work counts. Serialisable so
//! that the controller can publish it and the recorder can store it.
//!
//! `+∞` values serialise as JSON `null`.

use serde::{Deserialize, Serialize};
use shared::model::{Control, Disturbance, Lambda, State};

/// How a solve ended ("ran, and here is the outcome"; broken inputs are
/// [`super::SolveError`]s instead).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum SolveStatus {
    /// The returned strategy is optimal over the scenario set (`N_c ≤ 2`, or
    /// `N_c ≥ 3` with a zero gap).
    Optimal,
    /// `N_c ≥ 3`: the returned (realisable) strategy's value is within `gap`
    /// of the full-information lower bound.
    Bounded {
        /// `V − lower bound`, never negative.
        gap: f64,
    },
    /// Every strategy, including `Λ = 0`, leaves `X` or misses `S` in some
    /// scenario: `V = +∞`. The control returned is `k_aux(x_t)`.
    Infeasible,
    /// The deadline passed first; the best strategy found so far is
    /// returned (never worse than `Λ = 0`, which is always evaluated).
    DeadlineReached,
}

impl SolveStatus {
    /// A short name for logs and summaries.
    pub fn name(&self) -> &'static str {
        match self {
            Self::Optimal => "optimal",
            Self::Bounded { .. } => "bounded",
            Self::Infeasible => "infeasible",
            Self::DeadlineReached => "deadline_reached",
        }
    }
}

/// Work done by a solve.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct SolveCounts {
    /// Leaves (control-horizon scenarios) whose tail was evaluated.
    pub scenarios: u64,
    /// Model steps (intervals) integrated.
    pub steps: u64,
    /// Leaves or subtrees cut off by the `+∞` / cost bound.
    pub pruned: u64,
    /// Realisability LPs solved.
    pub lp_solves: u64,
    /// Of `steps`, those spent on the full-information lower bound.
    pub lower_bound_steps: u64,
    /// Leaf evaluations answered by the per-solve leaf cache (not counted
    /// in `scenarios`).
    pub leaf_cache_hits: u64,
}

/// A branch state of the control horizon and the control `Λ` gives there.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BranchNode<const N: usize, const M: usize> {
    /// Stage `j − 1` (0 is `x_t`, governed by `Λ1`).
    pub stage: usize,
    /// The state `x(t_j)` reached under the branch levels.
    pub state: State<N>,
    /// `k^{Λ_j}(x(t_j))` (`0` in `Θ`).
    pub control: Control<M>,
}

/// Everything a solve found.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SolveResult<const N: usize, const M: usize, const P: usize> {
    /// How the solve ended.
    pub status: SolveStatus,
    /// `Λ1…Λ_Nc` of the returned strategy.
    pub lambdas: Vec<Lambda<M, N>>,
    /// The control to apply, `k^{Λ1}(x_t)`.
    pub control: Control<M>,
    /// `V(x_t)`: the worst-case cost of the returned strategy over the
    /// scenario set (`+∞` if infeasible).
    pub value: f64,
    /// `V` with `Λ = 0` (`k_aux` throughout).
    pub value_kaux: f64,
    /// The full-information lower bound (`N_c ≥ 3`; for `N_c ≤ 2` equal to
    /// `value` when optimal). `None` when the deadline cut it short.
    pub lower_bound: Option<f64>,
    /// The worst-case disturbance, one value per predicted interval.
    pub worst_disturbance: Vec<Disturbance<P>>,
    /// The predicted worst-case trajectory at the sampling instants, from
    /// `x_t` until `Θ` or `t + T_p`.
    pub predicted_states: Vec<State<N>>,
    /// The control-horizon branch states of the returned strategy and the
    /// control it gives at each.
    pub branch_nodes: Vec<BranchNode<N, M>>,
    /// The value of the best strategy the search found. Equal to `value`
    /// unless `kept_plan`.
    pub optimum: f64,
    /// The optimum would have broken the decrease `V ≤ V_prev − ∫L`, so the
    /// previous plan (shifted strategy or `k_aux`) was kept instead.
    pub kept_plan: bool,
    /// The decrease reference `B` after this solve (docs/solver.md §5): at
    /// most the previous `B` minus the least `∫L` of the interval since
    /// (unlike `value`, which the finite scenario set lets rise, §5.1),
    /// except that it restarts at `optimum` when the previous plan has
    /// become infeasible from the new state or the rule is off.
    pub reference: f64,
    /// Work counts.
    pub counts: SolveCounts,
    /// Wall time, microseconds.
    pub solve_time_us: f64,
}

impl<const N: usize, const M: usize, const P: usize> SolveResult<N, M, P> {
    /// An empty result with room for `N_c` matrices, `N_p` intervals and
    /// `nodes` branch nodes.
    pub(crate) fn with_capacity(nc: usize, np: usize, nodes: usize) -> Self {
        Self {
            status: SolveStatus::Infeasible,
            lambdas: Vec::with_capacity(nc),
            control: Control::<M>::zeros(),
            value: f64::INFINITY,
            value_kaux: f64::INFINITY,
            lower_bound: None,
            optimum: f64::INFINITY,
            kept_plan: false,
            reference: f64::INFINITY,
            worst_disturbance: Vec::with_capacity(np),
            predicted_states: Vec::with_capacity(np + 1),
            branch_nodes: Vec::with_capacity(nodes),
            counts: SolveCounts::default(),
            solve_time_us: 0.0,
        }
    }
}
