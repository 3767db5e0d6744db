//! Every buffer a solve uses, sized once from the horizon and the scenario
//! counts, so that `solve` allocates nothing in steady state (checked by a
//! test that compares [`Workspace::capacity`] across repeated solves).

use super::context::{Context, ControlIndex};
use super::lp::LpWorkspace;
use super::result::SolveCounts;
use super::settings::MAX_TAIL_BLOCKS;
use shared::model::{Lambda, State};
use std::time::Instant;

/// Most assignments the exhaustive stage search sorts; above this it
/// falls back to a local search.
pub(crate) const MAX_COMBOS: usize = 4096;
/// Most branch nodes for which realisability answers are cached per pattern.
pub(crate) const MAX_CACHED_NODES: usize = 12;

/// A branch state of the stage being optimised.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Node<const N: usize> {
    /// The state.
    pub state: State<N>,
    /// Cost accumulated from `x_t` to it.
    pub acc: f64,
    /// It is in `Θ` (control fixed to 0, the prediction stops).
    pub in_target: bool,
}

/// The solver's mutable buffers.
#[derive(Debug, Clone)]
pub(crate) struct Workspace<const N: usize, const M: usize, const P: usize> {
    pub counts: SolveCounts,
    pub deadline: Option<Instant>,
    pub deadline_hit: bool,
    /// The strategy `strategy_value` evaluates.
    pub lambdas: Vec<Lambda<M, N>>,
    /// The incumbent.
    pub best_lambdas: Vec<Lambda<M, N>>,
    /// The previous solve's strategy (warm start).
    pub prev_lambdas: Vec<Lambda<M, N>>,
    pub has_prev: bool,
    /// The plan kept when the optimum breaks the decrease (see `search`).
    pub fallback_lambdas: Vec<Lambda<M, N>>,
    /// The decrease reference `B` (`+∞` before the first solve).
    pub reference: f64,
    /// The previous solve's state and applied control (for `∫L` of the
    /// interval since).
    pub prev_state: State<N>,
    pub prev_control: shared::model::Control<M>,
    /// Branch nodes of the stage being optimised.
    pub nodes: Vec<Node<N>>,
    /// `Q[node · 2^M + control]`: worst-case value of a control at a node.
    pub q: Vec<f64>,
    /// The assignment being tried (one control per node).
    pub trial: Vec<ControlIndex>,
    /// `(value, code)` of enumerated assignments.
    pub combos: Vec<(f64, u64)>,
    /// Realisability cache per component and sign pattern: 0 unknown,
    /// 1 realisable, 2 not.
    pub cache: Vec<u8>,
    pub lp: LpWorkspace,
    pub lp_points: Vec<State<N>>,
    pub lp_aux: Vec<f64>,
    pub lp_signs: Vec<f64>,
    pub tail_cur_blocks: [u8; MAX_TAIL_BLOCKS],
    pub tail_best_blocks: [u8; MAX_TAIL_BLOCKS],
    /// The nominal guess of each first control, in search order.
    pub first_guess: Vec<f64>,
    /// The worst tail signal of the last leaf, one level per interval.
    pub leaf_signal: Vec<u8>,
    pub ls_trial: Vec<u8>,
    pub ls_states: Vec<State<N>>,
    pub ls_acc: Vec<f64>,
    pub ls_end: usize,
    /// Capture the per-level values of stage 0 into `root_vals`.
    pub capture_root: bool,
    pub root_vals: Vec<f64>,
    /// Stage-0 per-level values of `(c, Λ2 = 0, 0, …)` strategies already
    /// evaluated this solve (`Λ = 0` and the warm start), by first control.
    pub root_cache: [(Option<ControlIndex>, Vec<f64>); 2],
    /// The model's scratch for consecutive `k_aux` intervals.
    pub aux_memo: super::model::AuxMemo,
    /// Leaf values of this solve.
    pub leaf_cache: super::leaf_cache::LeafCache<N>,
    /// Recording pass: track the worst leaf.
    pub recording: bool,
    pub path: Vec<u8>,
    pub rec_value: f64,
    /// The recording pass may stop once `rec_value` reaches this.
    pub rec_target: f64,
    pub rec_path: Vec<u8>,
    pub rec_tail: Vec<u8>,
    pub rec_stop_stage: usize,
    /// The worker pool (`threads > 1`), which prefetches leaves into
    /// `leaf_cache`.
    pub pool: Option<super::pool::Pool<N, M>>,
    /// The branch level the next `control_value` tries first (taken, so
    /// nested calls start at 0), and the level that set its value.
    pub lead: u8,
    pub worst_level: u8,
    /// Per node of the stage being optimised: the worst level of its
    /// first-pass control, tried first for its other controls.
    pub node_lead: Vec<u8>,
    /// Steps of this solve that pool batches ran beside the longest
    /// participant's (so `counts.steps − parallel_steps` is the critical
    /// path, in steps).
    pub parallel_steps: u64,
    /// A pool worker logs every leaf answer here for the solver's cache.
    pub leaf_log: Option<super::leaf_cache::LeafLog<N>>,
}

impl<const N: usize, const M: usize, const P: usize> Workspace<N, M, P> {
    /// Sizes every buffer for `ctx`: `O(levels^{N_c−1} · 2^M)` for the
    /// stage tables, `O(N_p)` for signals and trajectories.
    pub fn new<D>(ctx: &Context<D, N, M, P>) -> Self {
        let nodes = ctx.max_stage_nodes().max(ctx.branch_d.len());
        let controls = ctx.controls.len();
        let cached = nodes.min(MAX_CACHED_NODES);
        let tail = ctx.tail_len;
        Self {
            counts: SolveCounts::default(),
            deadline: None,
            deadline_hit: false,
            lambdas: vec![Lambda::zero(); ctx.nc],
            best_lambdas: vec![Lambda::zero(); ctx.nc],
            prev_lambdas: vec![Lambda::zero(); ctx.nc],
            has_prev: false,
            fallback_lambdas: vec![Lambda::zero(); ctx.nc],
            reference: f64::INFINITY,
            prev_state: State::<N>::zeros(),
            prev_control: shared::model::Control::<M>::zeros(),
            nodes: Vec::with_capacity(nodes),
            q: vec![f64::INFINITY; nodes * controls],
            trial: vec![0; nodes],
            combos: Vec::with_capacity(MAX_COMBOS),
            cache: vec![0; M << cached],
            lp: LpWorkspace::new(nodes, N),
            lp_points: Vec::with_capacity(nodes),
            lp_aux: Vec::with_capacity(nodes),
            lp_signs: Vec::with_capacity(nodes),
            tail_cur_blocks: [0; MAX_TAIL_BLOCKS],
            tail_best_blocks: [0; MAX_TAIL_BLOCKS],
            first_guess: vec![0.0; controls],
            leaf_signal: vec![0; tail],
            ls_trial: vec![0; tail],
            ls_states: vec![State::<N>::zeros(); tail + 1],
            ls_acc: vec![0.0; tail + 1],
            ls_end: tail,
            capture_root: false,
            root_vals: vec![0.0; ctx.branch_d.len()],
            root_cache: [
                (None, vec![0.0; ctx.branch_d.len()]),
                (None, vec![0.0; ctx.branch_d.len()]),
            ],
            aux_memo: Default::default(),
            leaf_cache: super::leaf_cache::LeafCache::new(if ctx.segment_bounds.is_empty() {
                0
            } else {
                tail
            }),
            recording: false,
            path: vec![0; ctx.nc],
            rec_value: f64::NEG_INFINITY,
            rec_target: f64::INFINITY,
            rec_path: vec![0; ctx.nc],
            rec_tail: vec![0; tail],
            rec_stop_stage: ctx.nc,
            pool: None,
            lead: 0,
            worst_level: 0,
            node_lead: vec![0; nodes],
            parallel_steps: 0,
            leaf_log: None,
        }
    }

    /// Total capacity of the growable buffers (for the allocation test).
    pub fn capacity(&self) -> usize {
        self.lambdas.capacity()
            + self.nodes.capacity()
            + self.q.capacity()
            + self.combos.capacity()
            + self.cache.capacity()
            + self.lp.capacity()
            + self.lp_points.capacity()
            + self.lp_aux.capacity()
            + self.lp_signs.capacity()
            + self.leaf_signal.capacity()
            + self.ls_states.capacity()
            + self.rec_tail.capacity()
            + self.root_vals.capacity()
            + self.root_cache[0].1.capacity()
            + self.root_cache[1].1.capacity()
            + self.leaf_cache.capacity()
            + self.pool.as_ref().map_or(0, |p| p.capacity())
            + self.node_lead.capacity()
    }

    /// `true` once the deadline has passed (sticky within a solve).
    #[inline]
    pub fn out_of_time(&mut self) -> bool {
        if !self.deadline_hit {
            if let Some(deadline) = self.deadline {
                self.deadline_hit = Instant::now() >= deadline;
            }
        }
        self.deadline_hit
    }
}
