//! One solve, step by step (see the module docs of [`super`]): `Λ = 0`,
//! warm start, stage 1 × exact stage 2, stage-wise improvement of later
//! stages, the full-information bound, and a recording pass that fills the
//! result with the worst-case scenario and trajectory.

use super::assign::{exhaustive, fill_q, local, reset_cache};
use super::context::{Context, ControlIndex};
use super::model::SolverModel;
use super::pool;
use super::result::{BranchNode, SolveCounts, SolveResult, SolveStatus};
use super::rollout::{interval, Interval};
use super::tree::{collect_nodes, control_value, full_information, strategy_value};
use super::workspace::Workspace;
use shared::model::{bang_bang, k_lambda, Control, Lambda, State};
use std::time::Instant;

/// A `Λ1` that gives control `c` at `x` (only `x` matters for `Λ1`): rows
/// where `k_aux` already agrees stay zero, the others get an offset that
/// makes `σ_j = ±1`.
fn lambda_at_point<D, const N: usize, const M: usize, const P: usize>(
    ctx: &Context<D, N, M, P>,
    x: &State<N>,
    c: ControlIndex,
) -> Lambda<M, N>
where
    D: SolverModel<N, M, P>,
{
    let aux = ctx.design.sigma_aux(x);
    let mut lambda = Lambda::zero();
    for j in 0..M {
        let want_max = c >> j & 1 == 1;
        if (aux[j] >= 0.0) != want_max {
            lambda.offset[j] = -aux[j] + if want_max { 1.0 } else { -1.0 };
        }
    }
    lambda
}

/// Runs one solve into `result`.
pub(crate) fn run<D, const N: usize, const M: usize, const P: usize>(
    ctx: &Context<D, N, M, P>,
    ws: &mut Workspace<N, M, P>,
    result: &mut SolveResult<N, M, P>,
    x: &State<N>,
    deadline: Option<Instant>,
    enforce_decrease: bool,
) where
    D: SolverModel<N, M, P>,
{
    let start = Instant::now();
    ws.counts = SolveCounts::default();
    ws.parallel_steps = 0;
    ws.leaf_cache.begin_solve();
    ws.deadline = None; // Λ = 0 is always evaluated in full
    ws.deadline_hit = false;
    ws.recording = false;

    // 1. Λ = 0.
    ws.lambdas.fill(Lambda::zero());
    ws.root_cache[0].0 = None;
    ws.root_cache[1].0 = None;
    ws.capture_root = true;
    pool::gather_strategy(ctx, ws, 0, x, 0.0, f64::INFINITY);
    pool::run(ctx, ws);
    let value_kaux = strategy_value(ctx, ws, 0, x, 0.0, f64::INFINITY);
    ws.capture_root = false;
    cache_root(ctx, ws, x, 0, value_kaux);
    let mut best = value_kaux;
    ws.best_lambdas.fill(Lambda::zero());
    ws.deadline = deadline;
    let mut exact = true;
    let mut lower_bound = None;
    let mut fallback = best;

    if !ctx.design.in_target(x) {
        // 2. Warm start: the previous strategy shifted by one interval.
        if ctx.nc >= 2 && ws.has_prev {
            for s in 0..ctx.nc {
                ws.lambdas[s] = if s + 1 < ctx.nc {
                    ws.prev_lambdas[s + 1]
                } else {
                    Lambda::zero()
                };
            }
            ws.capture_root = ctx.nc == 2;
            pool::gather_strategy(ctx, ws, 0, x, 0.0, best);
            pool::run(ctx, ws);
            let value = strategy_value(ctx, ws, 0, x, 0.0, best);
            ws.capture_root = false;
            if ctx.nc == 2 {
                cache_root(ctx, ws, x, 1, value);
            }
            if value < best {
                best = value;
                ws.best_lambdas.copy_from_slice(&ws.lambdas);
            }
        }
        ws.fallback_lambdas.copy_from_slice(&ws.best_lambdas);
        fallback = best;
        // 3. Stages 1 and 2.
        best = first_stages(ctx, ws, x, best, &mut exact);
        // Later stages, one at a time.
        for stage in 2..ctx.nc {
            if ws.out_of_time() || !best.is_finite() {
                break;
            }
            best = improve_stage(ctx, ws, x, stage, best);
        }
        // 4. Full-information lower bound.
        if (ctx.nc >= 3 || !exact) && best.is_finite() && !ws.out_of_time() {
            let steps_before = ws.counts.steps;
            let lb = full_information(ctx, ws, 0, x, 0.0, f64::NEG_INFINITY, best);
            ws.counts.lower_bound_steps = ws.counts.steps - steps_before;
            lower_bound = if lb.is_nan() {
                None
            } else {
                Some(lb.min(best))
            };
        } else if best.is_finite() && !ws.out_of_time() {
            lower_bound = Some(best);
        }
    } else {
        lower_bound = Some(best);
    }

    let status = if !best.is_finite() {
        SolveStatus::Infeasible
    } else if ws.deadline_hit {
        SolveStatus::DeadlineReached
    } else {
        match lower_bound {
            Some(lb) if best - lb > 1e-9 * best.abs().max(1.0) => {
                SolveStatus::Bounded { gap: best - lb }
            }
            _ => SolveStatus::Optimal,
        }
    };
    let optimum = best;
    let kept_plan = keep_plan(ctx, ws, x, optimum, fallback, enforce_decrease);
    if kept_plan {
        best = fallback;
        ws.best_lambdas.copy_from_slice(&ws.fallback_lambdas);
    }
    record(ctx, ws, result, x, best);
    result.optimum = optimum;
    result.kept_plan = kept_plan;
    result.reference = ws.reference;
    ws.prev_state = *x;
    ws.prev_control = result.control;
    result.status = status;
    result.value_kaux = value_kaux;
    result.lower_bound = lower_bound;
    result.counts = ws.counts;
    result.solve_time_us = start.elapsed().as_secs_f64() * 1e6;
    ws.prev_lambdas.copy_from_slice(&ws.best_lambdas);
    ws.has_prev = best.is_finite();
}

/// Keeps the stage-0 values just captured if the evaluation was complete.
fn cache_root<D, const N: usize, const M: usize, const P: usize>(
    ctx: &Context<D, N, M, P>,
    ws: &mut Workspace<N, M, P>,
    x: &State<N>,
    slot: usize,
    value: f64,
) where
    D: SolverModel<N, M, P>,
{
    if value.is_finite() && !ctx.design.in_target(x) {
        let c = ctx.index_of(&k_lambda(&ctx.design, &ws.lambdas[0], x));
        let (vals, cache) = (&ws.root_vals, &mut ws.root_cache[slot]);
        cache.1.copy_from_slice(vals);
        cache.0 = c;
    }
}

/// The decrease rule: `B ← B − ∫L` over the last interval (the least
/// running cost of the applied control over the branch levels), then keep
/// the previous plan if the optimum is above `B`. Updates `B`.
fn keep_plan<D, const N: usize, const M: usize, const P: usize>(
    ctx: &Context<D, N, M, P>,
    ws: &mut Workspace<N, M, P>,
    x: &State<N>,
    optimum: f64,
    fallback: f64,
    enforce: bool,
) -> bool
where
    D: SolverModel<N, M, P>,
{
    if !enforce || !ws.reference.is_finite() || !optimum.is_finite() || ctx.design.in_target(x) {
        ws.reference = optimum;
        return false;
    }
    let (state, control) = (ws.prev_state, ws.prev_control);
    let mut spent = f64::INFINITY;
    for d in &ctx.branch_d {
        spent = spent.min(match interval(ctx, ws, &state, &control, d) {
            Interval::Next(_, cost) => cost,
            _ => 0.0,
        });
    }
    let reference = ws.reference - spent;
    if optimum <= reference + 1e-9 * reference.abs().max(1.0) || !fallback.is_finite() {
        ws.reference = optimum;
        false
    } else {
        ws.reference = reference.min(fallback);
        true
    }
}

/// Stage 1 (and, for `N_c ≥ 2`, the exact stage-2 assignment) with later
/// stages at `k_aux`. Returns the new incumbent value.
fn first_stages<D, const N: usize, const M: usize, const P: usize>(
    ctx: &Context<D, N, M, P>,
    ws: &mut Workspace<N, M, P>,
    x: &State<N>,
    mut best: f64,
    exact: &mut bool,
) -> f64
where
    D: SolverModel<N, M, P>,
{
    let count = ctx.controls.len();
    let first = ctx
        .index_of(&k_lambda(&ctx.design, &ws.best_lambdas[0], x))
        .unwrap_or(0) as usize;
    ws.lambdas.fill(Lambda::zero());
    // The search order: the natural one (from the incumbent's control), or
    // for the strong adversary the nominal guess of the winner first.
    let mut order = [0 as ControlIndex; 1 << 7];
    for (i, slot) in order[..count].iter_mut().enumerate() {
        *slot = ((first + i) % count) as ControlIndex;
    }
    if reorders(ctx) {
        for (i, &c) in order[..count].iter().enumerate() {
            ws.first_guess[i] = nominal(ctx, ws, x, c);
        }
        // Insertion sort by the guess (stable: ties keep the natural order).
        for i in 1..count {
            let mut j = i;
            while j > 0 && ws.first_guess[j] < ws.first_guess[j - 1] {
                ws.first_guess.swap(j, j - 1);
                order.swap(j, j - 1);
                j -= 1;
            }
        }
    }
    let rank = |c: ControlIndex| (c as usize + count - first) % count;
    // Natural rank of the first control that set `best` (`None`: `Λ = 0` or
    // the warm start did).
    let mut winner: Option<usize> = None;
    for &c in &order[..count] {
        if ws.out_of_time() {
            break;
        }
        // A first control the natural order takes before the current
        // winner also wins a tie: it searches below the next float up.
        let tie = winner.is_some_and(|w| rank(c) < w);
        let mut best_c = if tie { next_up(best) } else { best };
        let entry = best_c;
        let lambda1 = lambda_at_point(ctx, x, c);
        if ctx.nc == 1 {
            let u = ctx.controls[c as usize];
            pool::gather_control(ctx, ws, 0, x, &u, 0.0, best_c, 0, true);
            pool::run(ctx, ws);
            let value = control_value(ctx, ws, 0, x, &u, 0.0, best_c);
            if value < best_c {
                best = value;
                winner = Some(rank(c));
                ws.best_lambdas[0] = lambda1;
            }
            continue;
        }
        ws.lambdas[0] = lambda1;
        ws.lambdas[1] = Lambda::zero();
        let Some(fixed) = collect_nodes(ctx, ws, 1, x) else {
            continue; // some branch leaves X under this first control
        };
        if fixed >= best_c {
            continue;
        }
        // (Λ1, 0, …): k_aux from stage 2 on — realisable, a first bound.
        let known = (0..2).find(|&slot| ws.root_cache[slot].0 == Some(c));
        let Some(first_value) = fill_q(ctx, ws, 1, fixed, best_c, known) else {
            continue;
        };
        if first_value < best_c {
            best_c = first_value;
            ws.best_lambdas.fill(Lambda::zero());
            ws.best_lambdas[0] = lambda1;
        }
        reset_cache(ws);
        let found = match exhaustive(ctx, ws, best_c, fixed) {
            Ok(found) => found,
            Err(()) => {
                *exact = false;
                let (value, lambda) = local(ctx, ws, &Lambda::zero(), fixed);
                (value < best_c).then_some((value, lambda))
            }
        };
        if let Some((value, lambda2)) = found {
            if value < best_c {
                best_c = value;
                ws.best_lambdas.fill(Lambda::zero());
                ws.best_lambdas[0] = lambda1;
                ws.best_lambdas[1] = lambda2;
            }
        }
        if best_c < entry {
            best = best_c;
            winner = Some(rank(c));
        }
    }
    best
}

/// Whether [`first_stages`] takes the first controls in the order of their
/// nominal guess: for leaves as costly as the strong adversary's (local
/// search), where the guess (`2^M · N_p` intervals) costs less than one
/// leaf, and only where each first control's result is independent of the
/// incumbent it runs under: the stage-2 search is exhaustive, its sorted
/// assignments below a lower bound are a prefix of those below a higher
/// one (so the same `Λ2` comes first), and `fill_q` completes the first
/// pass's values in the second pass (so no assignment below the bound is
/// lost). Then the result is the natural order's, ties between first
/// controls included (docs/solver.md §3).
pub(crate) fn reorders<D, const N: usize, const M: usize, const P: usize>(
    ctx: &Context<D, N, M, P>,
) -> bool {
    !ctx.natural_order && !ctx.segment_bounds.is_empty() && stage_two_exact(ctx)
}

/// Whether the stage-2 search is exact over the scenario set, for either
/// adversary: its assignments fit [`exhaustive`] (and their sign patterns
/// one code word), so `fill_q` completes the first pass's values past an
/// early budget hit in its second pass instead of giving up on them, and
/// every assignment below the budget is a candidate.
pub(crate) fn stage_two_exact<D, const N: usize, const M: usize, const P: usize>(
    ctx: &Context<D, N, M, P>,
) -> bool {
    let controls = ctx.controls.len();
    let nodes = ctx.branch_d.len();
    nodes * M <= 64
        && (ctx.nc == 1
            || (controls as f64).powi(nodes as i32) <= super::workspace::MAX_COMBOS as f64)
}

/// The next float above a non-negative `value` (`+∞` stays).
fn next_up(value: f64) -> f64 {
    if value.is_finite() {
        f64::from_bits(value.to_bits() + 1)
    } else {
        value
    }
}

/// A guess of how good first control `c` is: its cost, and then `k_aux`'s,
/// with `d = 0` on every interval (plus the terminal value). It orders the
/// search; it never enters a result.
fn nominal<D, const N: usize, const M: usize, const P: usize>(
    ctx: &Context<D, N, M, P>,
    ws: &mut Workspace<N, M, P>,
    x: &State<N>,
    c: ControlIndex,
) -> f64
where
    D: SolverModel<N, M, P>,
{
    let zero = shared::model::Disturbance::<P>::zeros();
    let (mut state, mut acc) = match interval(ctx, ws, x, &ctx.controls[c as usize], &zero) {
        Interval::InTarget => return 0.0,
        Interval::LeftX => return f64::INFINITY,
        Interval::Next(next, cost) => (next, cost),
    };
    for _ in 1..ctx.np {
        ws.counts.steps += 1;
        match ctx.design.aux_interval(&state, &zero, &mut ws.aux_memo) {
            Interval::InTarget => return acc,
            Interval::LeftX => return f64::INFINITY,
            Interval::Next(next, cost) => (state, acc) = (next, acc + cost),
        }
    }
    if ctx.design.in_terminal_set(&state) {
        acc + ctx.design.terminal_cost(&state)
    } else {
        f64::INFINITY
    }
}

/// Improves `Λ_{stage+1}` of the incumbent by the realisable local search.
fn improve_stage<D, const N: usize, const M: usize, const P: usize>(
    ctx: &Context<D, N, M, P>,
    ws: &mut Workspace<N, M, P>,
    x: &State<N>,
    stage: usize,
    best: f64,
) -> f64
where
    D: SolverModel<N, M, P>,
{
    ws.lambdas.copy_from_slice(&ws.best_lambdas);
    let Some(fixed) = collect_nodes(ctx, ws, stage, x) else {
        return best;
    };
    // A hair above the incumbent so that its own Q values stay finite.
    let budget = best + 1e-9 * best.abs().max(1.0);
    if fill_q(ctx, ws, stage, fixed, budget, None).is_none() {
        return best;
    }
    reset_cache(ws);
    let start = ws.lambdas[stage];
    let (value, lambda) = local(ctx, ws, &start, fixed);
    if value < best {
        ws.best_lambdas[stage] = lambda;
        return value;
    }
    best
}

/// Recording pass over the incumbent: value, control, worst scenario,
/// predicted trajectory and branch nodes.
fn record<D, const N: usize, const M: usize, const P: usize>(
    ctx: &Context<D, N, M, P>,
    ws: &mut Workspace<N, M, P>,
    result: &mut SolveResult<N, M, P>,
    x: &State<N>,
    best: f64,
) where
    D: SolverModel<N, M, P>,
{
    ws.lambdas.copy_from_slice(&ws.best_lambdas);
    ws.recording = true;
    ws.rec_target = best;
    ws.rec_value = f64::NEG_INFINITY;
    ws.rec_stop_stage = ctx.nc;
    let saved = ws.deadline.take();
    pool::gather_strategy(ctx, ws, 0, x, 0.0, f64::INFINITY);
    pool::run(ctx, ws);
    let value = strategy_value(ctx, ws, 0, x, 0.0, f64::INFINITY);
    ws.deadline = saved;
    ws.recording = false;
    // The pass stops at the first leaf worth `best`; otherwise it ran in full.
    result.value = if ws.rec_value >= best { best } else { value };
    result.lambdas.clear();
    result.lambdas.extend_from_slice(&ws.best_lambdas);
    result.control = k_lambda(&ctx.design, &ws.best_lambdas[0], x);
    // Worst-case trajectory.
    result.predicted_states.clear();
    result.worst_disturbance.clear();
    result.predicted_states.push(*x);
    let mut state = *x;
    let mut alive = value.is_finite();
    for stage in 0..ws.rec_stop_stage.min(ctx.nc) {
        if !alive {
            break;
        }
        let u = k_lambda(&ctx.design, &ws.best_lambdas[stage], &state);
        let d = ctx.branch_d[ws.rec_path[stage] as usize];
        alive = push_interval(ctx, ws, result, &mut state, &u, &d);
    }
    if alive && ws.rec_stop_stage == ctx.nc {
        for k in 0..ctx.tail_len {
            let u: Control<M> = bang_bang(&ctx.design.sigma_aux(&state), &ctx.u_min, &ctx.u_max);
            let d = ctx.tail_d[ws.rec_tail[k] as usize];
            if !push_interval(ctx, ws, result, &mut state, &u, &d) {
                break;
            }
        }
    }
    // Branch nodes of every stage.
    result.branch_nodes.clear();
    for stage in 0..ctx.nc {
        if collect_nodes(ctx, ws, stage, x).is_none() {
            break;
        }
        for node in &ws.nodes {
            result.branch_nodes.push(BranchNode {
                stage,
                state: node.state,
                control: k_lambda(&ctx.design, &ws.best_lambdas[stage], &node.state),
            });
        }
    }
}

/// Appends one predicted interval; `false` once the prediction stops.
fn push_interval<D, const N: usize, const M: usize, const P: usize>(
    ctx: &Context<D, N, M, P>,
    ws: &mut Workspace<N, M, P>,
    result: &mut SolveResult<N, M, P>,
    state: &mut State<N>,
    u: &Control<M>,
    d: &shared::model::Disturbance<P>,
) -> bool
where
    D: SolverModel<N, M, P>,
{
    match interval(ctx, ws, state, u, d) {
        Interval::Next(next, _) => {
            *state = next;
            result.worst_disturbance.push(*d);
            result.predicted_states.push(next);
            true
        }
        Interval::InTarget | Interval::LeftX => false,
    }
}
