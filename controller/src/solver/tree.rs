//! The scenario tree of the control horizon: the value of a fixed strategy
//! `Λ1…Λ_Nc`, the branch nodes of one stage, the value `Q` of a control at
//! a node, and the full-information lower bound.
//!
//! On interval `j ≤ N_c` the disturbance branches over the levels and the
//! control is `k^{Λ_j}` evaluated at the branch's own state `x(t_j)` — the
//! minimiser reacts to the disturbance, which is what makes the strategy a
//! feedback. Every function here returns either an exact value below the
//! caller's budget or `+∞` ("infeasible, or no better than the budget").

use super::context::Context;
use super::model::SolverModel;
use super::rollout::{interval, leaf_value, Interval};
use super::workspace::{Node, Workspace};
use shared::model::{k_lambda, Control, State};

/// Worst-case value of the strategy in `ws.lambdas` from stage `stage`
/// (0-based: stage `s` uses `Λ_{s+1}`) at state `x` with cost `acc` so far.
pub(crate) fn strategy_value<D, const N: usize, const M: usize, const P: usize>(
    ctx: &Context<D, N, M, P>,
    ws: &mut Workspace<N, M, P>,
    stage: usize,
    x: &State<N>,
    acc: f64,
    budget: f64,
) -> f64
where
    D: SolverModel<N, M, P>,
{
    if ctx.design.in_target(x) {
        record_leaf(ws, stage, acc, false);
        return acc;
    }
    if stage == ctx.nc {
        let tail = leaf_value(ctx, ws, x, budget - acc);
        let value = acc + tail;
        if value.is_finite() {
            record_leaf(ws, stage, value, true);
        }
        return value;
    }
    let u = k_lambda(&ctx.design, &ws.lambdas[stage], x);
    control_value(ctx, ws, stage, x, &u, acc, budget)
}

/// Worst case over the branch levels of applying `u` at stage `stage`,
/// then the strategy in `ws.lambdas` from `stage + 1`. The levels are tried
/// from `ws.lead` on (cyclically; the value is a max, or `+∞` as soon as one
/// level is, so the order changes the work, never the value); leaves the
/// level that set the value in `ws.worst_level`.
pub(crate) fn control_value<D, const N: usize, const M: usize, const P: usize>(
    ctx: &Context<D, N, M, P>,
    ws: &mut Workspace<N, M, P>,
    stage: usize,
    x: &State<N>,
    u: &Control<M>,
    acc: f64,
    budget: f64,
) -> f64
where
    D: SolverModel<N, M, P>,
{
    let mut worst = f64::NEG_INFINITY;
    let levels = ctx.branch_d.len();
    // The caller's guess of the worst level goes first (see `Workspace::lead`);
    // the recording pass keeps the natural order (ties pick the first leaf).
    let lead = std::mem::take(&mut ws.lead) as usize;
    let lead = if ws.recording || lead >= levels {
        0
    } else {
        lead
    };
    let mut worst_level = lead;
    let mut level = lead;
    for _ in 0..levels {
        let d = &ctx.branch_d[level];
        if ws.recording && ws.rec_value >= ws.rec_target {
            break; // the recording pass found the worst leaf
        }
        ws.path[stage] = level as u8;
        let value = match interval(ctx, ws, x, u, d) {
            Interval::InTarget => acc,
            Interval::LeftX => f64::INFINITY,
            Interval::Next(next, cost) if acc + cost < budget => {
                strategy_value(ctx, ws, stage + 1, &next, acc + cost, budget)
            }
            Interval::Next(..) => {
                ws.counts.pruned += 1;
                f64::INFINITY
            }
        };
        if stage == 0 && ws.capture_root {
            ws.root_vals[level] = value;
        }
        if value == f64::INFINITY {
            ws.worst_level = level as u8;
            return value;
        }
        if value > worst {
            worst_level = level;
        }
        worst = worst.max(value);
        level = if level + 1 == levels { 0 } else { level + 1 };
    }
    ws.worst_level = worst_level as u8;
    worst
}

/// In a recording pass, remembers the path to the worst leaf so far.
fn record_leaf<const N: usize, const M: usize, const P: usize>(
    ws: &mut Workspace<N, M, P>,
    stage: usize,
    value: f64,
    has_tail: bool,
) {
    if ws.recording && value > ws.rec_value {
        ws.rec_value = value;
        let nc = ws.path.len();
        let (path, rec) = (&ws.path, &mut ws.rec_path);
        rec[..nc].copy_from_slice(&path[..nc]);
        ws.rec_stop_stage = stage;
        if has_tail {
            let n = ws.leaf_signal.len();
            let (sig, rec) = (&ws.leaf_signal, &mut ws.rec_tail);
            rec[..n].copy_from_slice(&sig[..n]);
        }
    }
}

/// Collects into `ws.nodes` the branch states at stage `stage` reached from
/// `x` under `ws.lambdas[..stage]`; returns the largest value of paths that
/// stopped in `Θ` earlier (`−∞` if none), or `None` if a path leaves `X`.
pub(crate) fn collect_nodes<D, const N: usize, const M: usize, const P: usize>(
    ctx: &Context<D, N, M, P>,
    ws: &mut Workspace<N, M, P>,
    stage: usize,
    x: &State<N>,
) -> Option<f64>
where
    D: SolverModel<N, M, P>,
{
    ws.nodes.clear();
    let mut stopped = f64::NEG_INFINITY;
    collect(ctx, ws, 0, stage, x, 0.0, &mut stopped).then_some(stopped)
}

#[allow(clippy::too_many_arguments)]
fn collect<D, const N: usize, const M: usize, const P: usize>(
    ctx: &Context<D, N, M, P>,
    ws: &mut Workspace<N, M, P>,
    at: usize,
    stage: usize,
    x: &State<N>,
    acc: f64,
    stopped: &mut f64,
) -> bool
where
    D: SolverModel<N, M, P>,
{
    let in_target = ctx.design.in_target(x);
    if at == stage {
        ws.nodes.push(Node {
            state: *x,
            acc,
            in_target,
        });
        return true;
    }
    if in_target {
        *stopped = stopped.max(acc);
        return true;
    }
    let u = k_lambda(&ctx.design, &ws.lambdas[at], x);
    for d in &ctx.branch_d {
        match interval(ctx, ws, x, &u, d) {
            Interval::InTarget => *stopped = stopped.max(acc),
            Interval::LeftX => return false,
            Interval::Next(next, cost) => {
                if !collect(ctx, ws, at + 1, stage, &next, acc + cost, stopped) {
                    return false;
                }
            }
        }
    }
    true
}

/// Full-information value from stage `stage`: the minimiser picks a control
/// per node knowing the node (no realisability), the maximiser a level per
/// interval. A lower bound on every realisable strategy's value.
///
/// Alpha–beta: a result `≥ beta` is reported as `+∞`; a min node stops as
/// soon as it finds a value `≤ alpha` (its max parent already has that
/// much), returning that value. `NaN` means the deadline passed.
pub(crate) fn full_information<D, const N: usize, const M: usize, const P: usize>(
    ctx: &Context<D, N, M, P>,
    ws: &mut Workspace<N, M, P>,
    stage: usize,
    x: &State<N>,
    acc: f64,
    alpha: f64,
    beta: f64,
) -> f64
where
    D: SolverModel<N, M, P>,
{
    if ctx.design.in_target(x) {
        return acc;
    }
    if stage == ctx.nc {
        return acc + leaf_value(ctx, ws, x, beta - acc);
    }
    if stage <= 1 && ws.out_of_time() {
        return f64::NAN;
    }
    let first = ctx
        .index_of(&k_lambda(&ctx.design, &ws.best_lambdas[stage], x))
        .unwrap_or(0) as usize;
    let mut best = f64::INFINITY;
    let mut bound = beta;
    let count = ctx.controls.len();
    for i in 0..count {
        let c = (first + i) % count;
        let mut worst = f64::NEG_INFINITY;
        for d in &ctx.branch_d {
            let value = match interval(ctx, ws, x, &ctx.controls[c], d) {
                Interval::InTarget => acc,
                Interval::LeftX => f64::INFINITY,
                Interval::Next(next, cost) if acc + cost < bound => {
                    full_information(ctx, ws, stage + 1, &next, acc + cost, worst, bound)
                }
                Interval::Next(..) => f64::INFINITY,
            };
            if value.is_nan() {
                return value;
            }
            worst = worst.max(value);
            if worst == f64::INFINITY {
                break;
            }
        }
        if worst < best {
            best = worst;
            bound = worst;
            if best <= alpha {
                break;
            }
        }
    }
    best
}
