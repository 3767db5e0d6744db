//! Rollouts: one interval under a given control, and the value of a leaf —
//! the `k_aux` tail `N_c+1..N_p` under the worst tail signal of the family.
//!
//! Invariants kept here, on which the search relies:
//!
//! * **Θ ends a prediction.** A sample inside `Θ` stops the trajectory: no
//!   more running cost and no terminal cost (docs/solver.md, "Θ in the
//!   prediction"). `Θ` is robustly invariant under `u = 0`, which is what
//!   `k^Λ` applies there, so the state would stay in `Θ` anyway.
//! * **+∞ on violation.** Leaving `X` on any interval, or ending the horizon
//!   outside `S ∪ Θ`, makes the leaf `+∞` — and, since the adversary picks
//!   the worst signal, the whole leaf.
//! * **Cut-offs are sound.** `L ≥ 0` and `W ≥ 0`, so accumulated cost only
//!   grows: as soon as it reaches the caller's budget the leaf is reported
//!   as `+∞` ("no better than the incumbent"); any finite value returned is
//!   exact and below the budget.
//!
//! The signals form a tree (block 1 level, then block 2 level, …), so the
//! signals sharing a first block share its simulation.

use super::context::Context;
use super::leaf_cache::Cached;
pub(crate) use super::model::Interval;
use super::model::{AuxRun, SolverModel};
use super::workspace::Workspace;
use shared::model::{Control, Disturbance, State};

/// One interval from `x` under control `u` and disturbance `d`, unless `x`
/// is in `Θ`.
#[inline]
pub(crate) fn interval<D, const N: usize, const M: usize, const P: usize>(
    ctx: &Context<D, N, M, P>,
    ws: &mut Workspace<N, M, P>,
    x: &State<N>,
    u: &Control<M>,
    d: &Disturbance<P>,
) -> Interval<N>
where
    D: SolverModel<N, M, P>,
{
    if ctx.design.in_target(x) {
        return Interval::InTarget;
    }
    ws.counts.steps += 1;
    let out = ctx.design.step(x, u, d, ctx.delta);
    if !out.stayed_in_state_constraint {
        return Interval::LeftX;
    }
    Interval::Next(out.state, out.running_cost)
}

/// One `k_aux` interval (the model's fast path, see [`SolverModel`]).
#[inline]
fn aux_interval<D, const N: usize, const M: usize, const P: usize>(
    ctx: &Context<D, N, M, P>,
    ws: &mut Workspace<N, M, P>,
    x: &State<N>,
    d: &Disturbance<P>,
) -> Interval<N>
where
    D: SolverModel<N, M, P>,
{
    let out = ctx.design.aux_interval(x, d, &mut ws.aux_memo);
    if !matches!(out, Interval::InTarget) {
        ws.counts.steps += 1;
    }
    out
}

/// How a stretch of tail intervals ended.
enum Stretch<const N: usize> {
    /// Reached the end of the stretch at this state with this cost.
    Continue(State<N>, f64),
    /// Stopped in `Θ` with this total cost (final).
    Done(f64),
    /// Left `X`, or the cost reached the budget.
    Cut,
}

/// Where a stretch takes its per-interval tail levels from.
#[derive(Clone, Copy)]
enum Levels {
    /// The same level on every interval.
    Constant(usize),
    /// `ws.leaf_signal[k]`.
    LeafSignal,
    /// `ws.ls_trial[k]`.
    Trial,
}

/// Runs tail intervals `from..to` with the per-interval levels of `levels`.
/// With `record`, keeps the states and costs along the way (the local
/// search's current signal) one interval at a time; otherwise the model's
/// [`SolverModel::aux_run`] runs them.
#[inline]
#[allow(clippy::too_many_arguments)]
fn stretch<D, const N: usize, const M: usize, const P: usize>(
    ctx: &Context<D, N, M, P>,
    ws: &mut Workspace<N, M, P>,
    mut x: State<N>,
    mut acc: f64,
    range: (usize, usize),
    budget: f64,
    levels: Levels,
    record: bool,
) -> Stretch<N>
where
    D: SolverModel<N, M, P>,
{
    if !record {
        let signal: &[u8] = match levels {
            Levels::Constant(_) => &[],
            Levels::LeafSignal => &ws.leaf_signal,
            Levels::Trial => &ws.ls_trial,
        };
        let (memo, steps) = (&mut ws.aux_memo, &mut ws.counts.steps);
        let run = match levels {
            Levels::Constant(level) => {
                let d = ctx.tail_d[level];
                ctx.design
                    .aux_run(x, acc, range, budget, |_| d, memo, steps)
            }
            Levels::LeafSignal | Levels::Trial => ctx.design.aux_run(
                x,
                acc,
                range,
                budget,
                |k| ctx.tail_d[signal[k] as usize],
                memo,
                steps,
            ),
        };
        return match run {
            AuxRun::Continue(end, end_acc) => Stretch::Continue(end, end_acc),
            AuxRun::Done(value) => Stretch::Done(value),
            AuxRun::Cut => Stretch::Cut,
        };
    }
    for k in range.0..range.1 {
        let level = match levels {
            Levels::Constant(level) => level,
            Levels::LeafSignal => ws.leaf_signal[k] as usize,
            Levels::Trial => ws.ls_trial[k] as usize,
        };
        let d = ctx.tail_d[level];
        match aux_interval(ctx, ws, &x, &d) {
            Interval::InTarget => {
                ws.ls_end = k;
                return Stretch::Done(acc);
            }
            Interval::LeftX => return Stretch::Cut,
            Interval::Next(next, cost) => {
                acc += cost;
                if acc >= budget {
                    return Stretch::Cut;
                }
                x = next;
                ws.ls_states[k + 1] = x;
                ws.ls_acc[k + 1] = acc;
            }
        }
    }
    ws.ls_end = range.1;
    Stretch::Continue(x, acc)
}

/// Value at the end of the horizon: `0` in `Θ`, `W` in `S`, else `+∞`.
#[inline]
fn terminal<D, const N: usize, const M: usize, const P: usize>(
    ctx: &Context<D, N, M, P>,
    x: &State<N>,
) -> f64
where
    D: SolverModel<N, M, P>,
{
    if ctx.design.in_target(x) {
        0.0
    } else if ctx.design.in_terminal_set(x) {
        ctx.design.terminal_cost(x)
    } else {
        f64::INFINITY
    }
}

/// The leaf value: max over tail signals of tail `∫ L` plus the terminal
/// value, from the leaf state `x` at the start of interval `N_c + 1`.
/// Returns `+∞` if some signal violates a constraint or reaches `budget`.
/// Leaves the worst signal, one level index per tail interval, in
/// `ws.leaf_signal` (meaningful only when the result is finite).
pub(crate) fn leaf_value<D, const N: usize, const M: usize, const P: usize>(
    ctx: &Context<D, N, M, P>,
    ws: &mut Workspace<N, M, P>,
    x: &State<N>,
    budget: f64,
) -> f64
where
    D: SolverModel<N, M, P>,
{
    // With the local search the whole worst signal is cached with the
    // value (its result is a function of the leaf state, see leaf_cache).
    let local = !ctx.segment_bounds.is_empty();
    if let Cached::Value(value, levels, index) = ws.leaf_cache.lookup(x, budget) {
        ws.counts.leaf_cache_hits += 1;
        if !value.is_finite() {
            ws.counts.pruned += 1;
            return value;
        }
        if local {
            let n = ctx.tail_len;
            let (cache, signal) = (&ws.leaf_cache, &mut ws.leaf_signal);
            signal[..n].copy_from_slice(cache.signal(index));
        } else {
            ws.tail_best_blocks = levels;
            expand_blocks(ctx, ws);
        }
        if let Some(log) = ws.leaf_log.as_mut() {
            log.push(x, budget, value, &levels, &ws.leaf_signal);
        }
        return value;
    }
    let value = evaluate_leaf(ctx, ws, x, budget);
    let levels = ws.tail_best_blocks;
    let (cache, signal) = (&mut ws.leaf_cache, &ws.leaf_signal);
    cache.store(x, budget, value, &levels, signal);
    if let Some(log) = ws.leaf_log.as_mut() {
        log.push(x, budget, value, &levels, &ws.leaf_signal);
    }
    value
}

/// [`leaf_value`] without the cache: the block family, then the local
/// search if configured. Leaves the worst signal in `ws.leaf_signal`.
fn evaluate_leaf<D, const N: usize, const M: usize, const P: usize>(
    ctx: &Context<D, N, M, P>,
    ws: &mut Workspace<N, M, P>,
    x: &State<N>,
    budget: f64,
) -> f64
where
    D: SolverModel<N, M, P>,
{
    ws.counts.scenarios += 1;
    let mut best = f64::NEG_INFINITY;
    if !blocks(ctx, ws, 0, *x, 0.0, budget, &mut best) {
        ws.counts.pruned += 1;
        return f64::INFINITY;
    }
    expand_blocks(ctx, ws);
    if !ctx.segment_bounds.is_empty() && !local_search(ctx, ws, x, budget, &mut best) {
        ws.counts.pruned += 1;
        return f64::INFINITY;
    }
    best
}

/// Expands the worst block levels into one level per interval.
fn expand_blocks<D, const N: usize, const M: usize, const P: usize>(
    ctx: &Context<D, N, M, P>,
    ws: &mut Workspace<N, M, P>,
) {
    for b in 0..ctx.blocks() {
        let level = ws.tail_best_blocks[b];
        let (from, to) = (ctx.block_bounds[b], ctx.block_bounds[b + 1]);
        ws.leaf_signal[from..to].fill(level);
    }
}

/// Depth-first over block levels. Returns `false` on a cut.
#[allow(clippy::too_many_arguments)]
fn blocks<D, const N: usize, const M: usize, const P: usize>(
    ctx: &Context<D, N, M, P>,
    ws: &mut Workspace<N, M, P>,
    block: usize,
    x: State<N>,
    acc: f64,
    budget: f64,
    best: &mut f64,
) -> bool
where
    D: SolverModel<N, M, P>,
{
    if block == ctx.blocks() {
        let value = acc + terminal(ctx, &x);
        if value >= budget {
            return false;
        }
        if value > *best {
            *best = value;
            let k = ctx.blocks();
            let (cur, dst) = (ws.tail_cur_blocks, &mut ws.tail_best_blocks);
            dst[..k].copy_from_slice(&cur[..k]);
        }
        return true;
    }
    let range = (ctx.block_bounds[block], ctx.block_bounds[block + 1]);
    for level in 0..ctx.tail_d.len() {
        ws.tail_cur_blocks[block] = level as u8;
        match stretch(
            ctx,
            ws,
            x,
            acc,
            range,
            budget,
            Levels::Constant(level),
            false,
        ) {
            Stretch::Cut => return false,
            Stretch::Done(value) => {
                if value > *best {
                    *best = value;
                    // Later blocks are irrelevant; keep them at this level.
                    for b in block..ctx.blocks() {
                        ws.tail_cur_blocks[b] = level as u8;
                    }
                    let k = ctx.blocks();
                    let (cur, dst) = (ws.tail_cur_blocks, &mut ws.tail_best_blocks);
                    dst[..k].copy_from_slice(&cur[..k]);
                }
            }
            Stretch::Continue(next, next_acc) => {
                if !blocks(ctx, ws, block + 1, next, next_acc, budget, best) {
                    return false;
                }
            }
        }
    }
    true
}

/// Coordinate ascent on `ws.leaf_signal`: for each segment, tries every
/// other level and keeps it if the leaf's cost rises. Returns `false` on a
/// cut.
fn local_search<D, const N: usize, const M: usize, const P: usize>(
    ctx: &Context<D, N, M, P>,
    ws: &mut Workspace<N, M, P>,
    x: &State<N>,
    budget: f64,
    best: &mut f64,
) -> bool
where
    D: SolverModel<N, M, P>,
{
    let n = ctx.tail_len;
    // Record the states along the current worst signal.
    ws.ls_states[0] = *x;
    ws.ls_acc[0] = 0.0;
    if let Stretch::Cut = stretch(ctx, ws, *x, 0.0, (0, n), budget, Levels::LeafSignal, true) {
        return false;
    }
    for s in 0..ctx.segment_bounds.len() - 1 {
        let (from, to) = (ctx.segment_bounds[s], ctx.segment_bounds[s + 1]);
        if from >= ws.ls_end && ws.ls_end < n {
            // The worst signal stops in Θ before this segment.
            break;
        }
        let original = ws.leaf_signal[from];
        for level in 0..ctx.tail_d.len() as u8 {
            if level == original {
                continue;
            }
            ws.ls_trial[..n].copy_from_slice(&ws.leaf_signal[..n]);
            ws.ls_trial[from..to].fill(level);
            let (start, start_acc) = (ws.ls_states[from], ws.ls_acc[from]);
            let value = match stretch(
                ctx,
                ws,
                start,
                start_acc,
                (from, n),
                budget,
                Levels::Trial,
                false,
            ) {
                Stretch::Cut => return false,
                Stretch::Done(value) => value,
                Stretch::Continue(end, acc) => acc + terminal(ctx, &end),
            };
            if value >= budget {
                return false;
            }
            if value > *best {
                *best = value;
                ws.leaf_signal[..n].copy_from_slice(&ws.ls_trial[..n]);
                // Re-record states from this segment on.
                let _ = stretch(
                    ctx,
                    ws,
                    start,
                    start_acc,
                    (from, n),
                    f64::INFINITY,
                    Levels::LeafSignal,
                    true,
                );
            }
        }
    }
    true
}
