//! The hook through which a model speeds up the solver's hot loop: one
//! `k_aux` interval of the tail.
//!
//! The default implementation is the generic one ([`generic_aux_interval`]:
//! `Θ` test, `σ_aux`, the bang–bang value, [`Model::step`]). The unicycle
//! overrides it (`super::unicycle`) with a kernel that returns bit for bit
//! what the generic path returns, several times faster: the tail intervals
//! are nearly all of the solver's work.

use shared::model::{bang_bang, BangBangDesign, Control, Disturbance, Model, State, StepOutcome};

/// What one interval did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Interval<const N: usize> {
    /// The sample was in `Θ`: the prediction stops here.
    InTarget,
    /// `X` was left during the interval.
    LeftX,
    /// The state at the end of the interval and `∫ L` over it.
    Next(State<N>, f64),
}

/// Scratch a model may keep between consecutive tail intervals (one per
/// solver; whatever it holds must be keyed by what it was computed from, so
/// a stale entry is never used).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct AuxMemo {
    /// `key` and `data` hold something valid.
    pub valid: bool,
    /// What `data` was computed from (bit patterns).
    pub key: [u64; 2],
    /// The cached data.
    pub data: [f64; 6],
    /// `trig_key` and `trig` hold something valid.
    pub trig_valid: bool,
    /// What `trig` was computed from (a bit pattern).
    pub trig_key: u64,
    /// A second cache (the unicycle: `sin θ`, `cos θ`).
    pub trig: [f64; 2],
    /// A third cache: a few entries of per-disturbance constants, each
    /// keyed by the bits it was computed from (the unicycle: the terms of
    /// one interval that depend only on `d` and `δ`).
    pub levels: [LevelMemo; LEVEL_MEMO_SLOTS],
    /// How many of `levels` are filled.
    pub levels_filled: usize,
    /// The slot that answered last (tried first).
    pub levels_last: usize,
    /// Earlier contents of `key`/`data`, refilled round robin (the
    /// unicycle: the cones at recent positions, which the local search's
    /// trials from one start revisit).
    pub recent: [RecentMemo; RECENT_MEMO_SLOTS],
    /// How many of `recent` are filled.
    pub recent_filled: usize,
    /// The slot of `recent` refilled next.
    pub recent_next: usize,
}

/// Slots of [`AuxMemo::recent`].
pub const RECENT_MEMO_SLOTS: usize = 8;

/// One entry of [`AuxMemo::recent`].
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct RecentMemo {
    /// What `data` was computed from (bit patterns).
    pub key: [u64; 2],
    /// The cached data.
    pub data: [f64; 6],
}

/// Slots of [`AuxMemo::levels`] (at least the tail's disturbance levels).
pub const LEVEL_MEMO_SLOTS: usize = 8;

/// One entry of [`AuxMemo::levels`].
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct LevelMemo {
    /// What `data` was computed from (bit patterns).
    pub key: [u64; 2],
    /// The cached data.
    pub data: [f64; 12],
}

/// A [`BangBangDesign`] the solver can run, with an optional fast `k_aux`
/// interval. Implement it with an empty `impl` block to get the generic
/// behaviour.
pub trait SolverModel<const N: usize, const M: usize, const P: usize>:
    BangBangDesign<N, M, P>
{
    /// One interval of `k_aux` from `x` under `d`, or `InTarget` if `x ∈ Θ`.
    /// Must equal the generic result exactly.
    fn aux_interval(&self, x: &State<N>, d: &Disturbance<P>, _memo: &mut AuxMemo) -> Interval<N>
    where
        Self: Sized,
    {
        generic_aux_interval(self, x, d)
    }

    /// Runs the `k_aux` intervals `range.0..range.1` from `x`, adding each
    /// interval's cost to `acc` and stopping as soon as the sum reaches
    /// `budget`; interval `k` runs under `d_at(k)`. Counts into `steps`
    /// every interval that did not stop in `Θ`. Must equal
    /// [`aux_run_by_intervals`] exactly (same end, same bits, same steps),
    /// which is the default; a model overrides it to run a repeated kind of
    /// interval (the unicycle: rotating on the spot) with the work that
    /// does not change between them done once.
    #[allow(clippy::too_many_arguments)]
    fn aux_run(
        &self,
        x: State<N>,
        acc: f64,
        range: (usize, usize),
        budget: f64,
        d_at: impl Fn(usize) -> Disturbance<P>,
        memo: &mut AuxMemo,
        steps: &mut u64,
    ) -> AuxRun<N>
    where
        Self: Sized,
    {
        aux_run_by_intervals(self, x, acc, range, budget, d_at, memo, steps)
    }
}

/// How a run of `k_aux` intervals ([`SolverModel::aux_run`]) ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum AuxRun<const N: usize> {
    /// Every interval ran: the state at the end and the accumulated cost.
    Continue(State<N>, f64),
    /// A sample in `Θ` stopped the prediction: the accumulated cost.
    Done(f64),
    /// `X` was left, or the accumulated cost reached the budget.
    Cut,
}

/// [`SolverModel::aux_run`] one [`SolverModel::aux_interval`] at a time:
/// the default, and the reference an override must equal.
#[allow(clippy::too_many_arguments)]
pub fn aux_run_by_intervals<D, const N: usize, const M: usize, const P: usize>(
    design: &D,
    mut x: State<N>,
    mut acc: f64,
    range: (usize, usize),
    budget: f64,
    d_at: impl Fn(usize) -> Disturbance<P>,
    memo: &mut AuxMemo,
    steps: &mut u64,
) -> AuxRun<N>
where
    D: SolverModel<N, M, P>,
{
    for k in range.0..range.1 {
        match design.aux_interval(&x, &d_at(k), memo) {
            Interval::InTarget => return AuxRun::Done(acc),
            Interval::LeftX => {
                *steps += 1;
                return AuxRun::Cut;
            }
            Interval::Next(next, cost) => {
                *steps += 1;
                acc += cost;
                if acc >= budget {
                    return AuxRun::Cut;
                }
                x = next;
            }
        }
    }
    AuxRun::Continue(x, acc)
}

/// One `k_aux` interval through the design's generic interface: the
/// reference every [`SolverModel::aux_interval`] override must equal.
pub fn generic_aux_interval<D, const N: usize, const M: usize, const P: usize>(
    design: &D,
    x: &State<N>,
    d: &Disturbance<P>,
) -> Interval<N>
where
    D: BangBangDesign<N, M, P>,
{
    if design.in_target(x) {
        return Interval::InTarget;
    }
    let u = bang_bang(
        &design.sigma_aux(x),
        &design.control_min(),
        &design.control_max(),
    );
    let out = design.step(x, &u, d, design.sampling_interval());
    if out.stayed_in_state_constraint {
        Interval::Next(out.state, out.running_cost)
    } else {
        Interval::LeftX
    }
}

/// A design with its [`SolverModel`] fast path switched off: every `k_aux`
/// interval goes through [`generic_aux_interval`]. The oracle against which
/// a fast path is tested and benchmarked (same values, bit for bit).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WithoutFastPath<D>(pub D);

impl<D, const N: usize, const M: usize, const P: usize> Model<N, M, P> for WithoutFastPath<D>
where
    D: Model<N, M, P>,
{
    fn control_min(&self) -> Control<M> {
        self.0.control_min()
    }
    fn control_max(&self) -> Control<M> {
        self.0.control_max()
    }
    fn disturbance_min(&self) -> Disturbance<P> {
        self.0.disturbance_min()
    }
    fn disturbance_max(&self) -> Disturbance<P> {
        self.0.disturbance_max()
    }
    fn dynamics(&self, x: &State<N>, u: &Control<M>, d: &Disturbance<P>) -> State<N> {
        self.0.dynamics(x, u, d)
    }
    fn running_cost(&self, x: &State<N>, u: &Control<M>) -> f64 {
        self.0.running_cost(x, u)
    }
    fn satisfies_state_constraint(&self, x: &State<N>) -> bool {
        self.0.satisfies_state_constraint(x)
    }
    fn normalize_state(&self, x: &State<N>) -> State<N> {
        self.0.normalize_state(x)
    }
    fn step(&self, x: &State<N>, u: &Control<M>, d: &Disturbance<P>, dt: f64) -> StepOutcome<N> {
        self.0.step(x, u, d, dt)
    }
}

impl<D, const N: usize, const M: usize, const P: usize> BangBangDesign<N, M, P>
    for WithoutFastPath<D>
where
    D: BangBangDesign<N, M, P>,
{
    fn in_target(&self, x: &State<N>) -> bool {
        self.0.in_target(x)
    }
    fn in_terminal_set(&self, x: &State<N>) -> bool {
        self.0.in_terminal_set(x)
    }
    fn terminal_cost(&self, x: &State<N>) -> f64 {
        self.0.terminal_cost(x)
    }
    fn sigma_aux(&self, x: &State<N>) -> Control<M> {
        self.0.sigma_aux(x)
    }
    fn sampling_interval(&self) -> f64 {
        self.0.sampling_interval()
    }
    fn prediction_steps(&self) -> usize {
        self.0.prediction_steps()
    }
}

impl<D, const N: usize, const M: usize, const P: usize> SolverModel<N, M, P> for WithoutFastPath<D> where
    D: BangBangDesign<N, M, P>
{
}
