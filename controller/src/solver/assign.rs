//! The minimiser at one stage: choose a control for every branch node of
//! stage `j` such that a single `Λ_j` realises all of them, minimising the
//! worst node value.
//!
//! `Q(n, c)` is the worst-case value of applying bang–bang value `c` at node
//! `n` and the fixed strategy afterwards ([`fill_q`]). An assignment `a` has
//! value `max(fixed, max_n Q(n, a_n))`, where `fixed` covers paths that
//! stopped in `Θ` earlier. It is realisable iff, for every control
//! component, the sign pattern it asks for at the nodes is realisable by one
//! row of `Λ_j` (the LP of [`super::lp`]); nodes in `Θ` impose nothing
//! because `k^Λ = 0` there whatever `Λ` is.
//!
//! [`exhaustive`] sorts all assignments with finite `Q` by value and returns
//! the first realisable one — exact over the scenario set. [`local`] is the
//! fallback when there are too many (more than [`MAX_COMBOS`]): start from
//! the current `Λ_j`'s assignment and repeatedly move the worst node to a
//! better control while the assignment stays realisable.

use super::context::{Context, ControlIndex};
use super::model::SolverModel;
use super::pool;
use super::tree::control_value;
use super::workspace::{Workspace, MAX_CACHED_NODES, MAX_COMBOS};
use shared::model::{k_lambda, Lambda, State};

/// Fills `ws.q` for the nodes in `ws.nodes` at stage `stage`, in two
/// passes: first the control the current `ws.lambdas[stage]` gives at each
/// node (a realisable assignment, so its value bounds the rest), then every
/// other control with the budget tightened to that value. Returns the
/// value of the first assignment, with the budget it was computed under
/// (`+∞` if it reached the budget), or `None` if the deadline passed or
/// some node has no control below the budget (nothing to find). `known`:
/// the slot of `ws.root_cache` holding the first pass's values (stage 1
/// nodes are the branch levels of `x_t`, in order).
pub(crate) fn fill_q<D, const N: usize, const M: usize, const P: usize>(
    ctx: &Context<D, N, M, P>,
    ws: &mut Workspace<N, M, P>,
    stage: usize,
    fixed: f64,
    budget: f64,
    known: Option<usize>,
) -> Option<f64>
where
    D: SolverModel<N, M, P>,
{
    let count = ctx.controls.len();
    let lambda = ws.lambdas[stage];
    let complete = super::search::stage_two_exact(ctx);
    if known.is_none() && ws.pool.is_some() {
        // Prefetch the first pass's leaves (see `pool`).
        for n in 0..ws.nodes.len() {
            let node = ws.nodes[n];
            if !node.in_target {
                let u = k_lambda(&ctx.design, &lambda, &node.state);
                pool::gather_control(ctx, ws, stage, &node.state, &u, node.acc, budget, 0, false);
            }
        }
        pool::run(ctx, ws);
    }
    let mut first = fixed;
    for n in 0..ws.nodes.len() {
        let node = ws.nodes[n];
        ws.q[n * count..(n + 1) * count].fill(f64::NAN);
        if node.in_target {
            first = first.max(node.acc);
            continue;
        }
        let c = ctx
            .index_of(&k_lambda(&ctx.design, &lambda, &node.state))
            .unwrap_or(0);
        ws.trial[n] = c;
        ws.node_lead[n] = 0;
        let q = if let Some(slot) = known {
            // Already evaluated this solve (same first control, Λ2 = 0).
            let q = ws.root_cache[slot].1[n];
            if q < budget {
                q
            } else {
                f64::INFINITY
            }
        } else if first < budget {
            let q = control_value(
                ctx,
                ws,
                stage,
                &node.state,
                &ctx.controls[c as usize],
                node.acc,
                budget,
            );
            ws.node_lead[n] = ws.worst_level;
            q
        } else if complete {
            // The first assignment already reached the budget; this node's
            // value is left to the second pass (NaN), under the same budget
            // as its other controls: it may still be part of an assignment
            // below the budget. (`+∞` here would lose such assignments
            // whenever an earlier node reached the budget.)
            continue;
        } else {
            // Too many assignments for `exhaustive`: the local search is
            // not exact anyway, and these values would cost leaves.
            f64::INFINITY
        };
        ws.q[n * count + c as usize] = q;
        first = first.max(q);
    }
    let tight = budget.min(first);
    if ws.pool.is_some() {
        // Prefetch the second pass's leaves.
        for n in 0..ws.nodes.len() {
            let node = ws.nodes[n];
            for c in 0..count {
                if !node.in_target && ws.q[n * count + c].is_nan() {
                    let u = ctx.controls[c];
                    let lead = ws.node_lead[n];
                    pool::gather_control(
                        ctx,
                        ws,
                        stage,
                        &node.state,
                        &u,
                        node.acc,
                        tight,
                        lead,
                        true,
                    );
                }
            }
        }
        pool::run(ctx, ws);
    }
    for n in 0..ws.nodes.len() {
        if ws.out_of_time() {
            return None;
        }
        let node = ws.nodes[n];
        if node.in_target {
            continue;
        }
        let mut any = false;
        for c in 0..count {
            let slot = n * count + c;
            if ws.q[slot].is_nan() {
                ws.lead = ws.node_lead[n];
                ws.q[slot] = control_value(
                    ctx,
                    ws,
                    stage,
                    &node.state,
                    &ctx.controls[c],
                    node.acc,
                    tight,
                );
            }
            any |= ws.q[slot] < budget;
        }
        if !any {
            return None;
        }
    }
    Some(first)
}

/// The value of the assignment in `ws.trial`.
fn trial_value<const N: usize, const M: usize, const P: usize>(
    ws: &Workspace<N, M, P>,
    count: usize,
    fixed: f64,
) -> f64 {
    let mut value = fixed;
    for (n, node) in ws.nodes.iter().enumerate() {
        value = if node.in_target {
            value.max(node.acc)
        } else {
            value.max(ws.q[n * count + ws.trial[n] as usize])
        };
    }
    value
}

/// A `Λ` realising `ws.trial` at `ws.nodes`, verified with `k^Λ`.
pub(crate) fn realise<D, const N: usize, const M: usize, const P: usize>(
    ctx: &Context<D, N, M, P>,
    ws: &mut Workspace<N, M, P>,
) -> Option<Lambda<M, N>>
where
    D: SolverModel<N, M, P>,
{
    let active = ws.nodes.iter().filter(|n| !n.in_target).count();
    let mut lambda = Lambda::<M, N>::zero();
    for j in 0..M {
        let mut pattern = 0usize;
        let mut kaux_agrees = true;
        ws.lp_points.clear();
        ws.lp_aux.clear();
        ws.lp_signs.clear();
        for (n, node) in ws.nodes.iter().enumerate().filter(|(_, n)| !n.in_target) {
            let want_max = ws.trial[n] >> j & 1 == 1;
            let aux = ctx.design.sigma_aux(&node.state)[j];
            kaux_agrees &= (aux >= 0.0) == want_max;
            pattern = pattern << 1 | want_max as usize;
            ws.lp_points.push(node.state);
            ws.lp_aux.push(aux);
            ws.lp_signs.push(if want_max { 1.0 } else { -1.0 });
        }
        if kaux_agrees {
            continue; // the zero row already gives these signs
        }
        let slot = (active <= MAX_CACHED_NODES).then(|| j << active | pattern);
        if let Some(slot) = slot {
            if ws.cache[slot] == 2 {
                return None;
            }
        }
        ws.counts.lp_solves += 1;
        let row = ws.lp.separating_row(
            &ws.lp_points,
            &ws.lp_aux,
            &ws.lp_signs,
            ctx.margin,
            ctx.lambda_bound,
        );
        let Some((offset, gain)) = row else {
            if let Some(slot) = slot {
                ws.cache[slot] = 2;
            }
            return None;
        };
        lambda.offset[j] = offset;
        for i in 0..N {
            lambda.gain[(j, i)] = gain[i];
        }
    }
    let reproduces = ws
        .nodes
        .iter()
        .enumerate()
        .filter(|(_, n)| !n.in_target)
        .all(|(n, node)| {
            ctx.index_of(&k_lambda(&ctx.design, &lambda, &node.state)) == Some(ws.trial[n])
        });
    reproduces.then_some(lambda)
}

/// Resets the realisability cache for a new node set.
pub(crate) fn reset_cache<const N: usize, const M: usize, const P: usize>(
    ws: &mut Workspace<N, M, P>,
) {
    ws.cache.fill(0);
}

/// Exact stage search. `Ok(None)`: nothing realisable below `budget`;
/// `Err(())`: too many assignments to enumerate.
pub(crate) fn exhaustive<D, const N: usize, const M: usize, const P: usize>(
    ctx: &Context<D, N, M, P>,
    ws: &mut Workspace<N, M, P>,
    budget: f64,
    fixed: f64,
) -> Result<Option<(f64, Lambda<M, N>)>, ()>
where
    D: SolverModel<N, M, P>,
{
    let count = ctx.controls.len();
    let nodes = ws.nodes.len();
    let mut total: usize = 1;
    for (n, node) in ws.nodes.iter().enumerate() {
        if node.in_target {
            continue;
        }
        let finite = (0..count).filter(|&c| ws.q[n * count + c] < budget).count();
        if finite == 0 {
            return Ok(None);
        }
        total = total.saturating_mul(finite);
    }
    if total > MAX_COMBOS || nodes * M > 64 {
        return Err(());
    }
    ws.combos.clear();
    // Mixed-radix walk over the finite controls of every active node.
    let mut digits = [0u8; 64];
    #[allow(clippy::needless_range_loop)]
    'walk: loop {
        let mut value = fixed;
        let mut code = 0u64;
        let mut ok = true;
        for n in 0..nodes {
            let node = ws.nodes[n];
            if node.in_target {
                value = value.max(node.acc);
                continue;
            }
            let c = digits[n] as usize;
            let q = ws.q[n * count + c];
            ok &= q < budget;
            value = value.max(q);
            code |= (c as u64) << (n * M);
        }
        if ok && value < budget {
            ws.combos.push((value, code));
        }
        for n in 0..nodes {
            if ws.nodes[n].in_target {
                continue;
            }
            digits[n] += 1;
            if (digits[n] as usize) < count {
                continue 'walk;
            }
            digits[n] = 0;
        }
        break;
    }
    // A total order (ties by code, which is the enumeration order: node 0
    // is the fastest digit and the lowest bits), so the assignments below a
    // lower budget come out as a prefix of those below a higher one, in the
    // same order: the first realisable one does not depend on the budget
    // (the search may then take first controls in any order, see `search`).
    ws.combos
        .sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    for i in 0..ws.combos.len() {
        let (value, code) = ws.combos[i];
        for n in 0..nodes {
            ws.trial[n] = ((code >> (n * M)) & ((1 << M) - 1)) as ControlIndex;
        }
        if let Some(lambda) = realise(ctx, ws) {
            debug_assert_eq!(value, trial_value(ws, count, fixed));
            return Ok(Some((value, lambda)));
        }
    }
    Ok(None)
}

/// Local stage search from the assignment of `start` (realisable by
/// construction). Returns the best value found and its `Λ`.
pub(crate) fn local<D, const N: usize, const M: usize, const P: usize>(
    ctx: &Context<D, N, M, P>,
    ws: &mut Workspace<N, M, P>,
    start: &Lambda<M, N>,
    fixed: f64,
) -> (f64, Lambda<M, N>)
where
    D: SolverModel<N, M, P>,
{
    let count = ctx.controls.len();
    let nodes = ws.nodes.len();
    for n in 0..nodes {
        let state: State<N> = ws.nodes[n].state;
        ws.trial[n] = ctx
            .index_of(&k_lambda(&ctx.design, start, &state))
            .unwrap_or(0);
    }
    let mut lambda = *start;
    let mut value = trial_value(ws, count, fixed);
    for _ in 0..4 * nodes.max(1) {
        // The node that sets the value.
        let Some(worst) = (0..nodes)
            .filter(|&n| !ws.nodes[n].in_target)
            .max_by(|&a, &b| {
                let qa = ws.q[a * count + ws.trial[a] as usize];
                let qb = ws.q[b * count + ws.trial[b] as usize];
                qa.total_cmp(&qb)
            })
        else {
            break;
        };
        let current = ws.trial[worst];
        let current_q = ws.q[worst * count + current as usize];
        let mut improved = false;
        // Alternatives in order of their Q (at most 2^M − 1 of them).
        let mut tried = 0u32;
        loop {
            let mut pick: Option<usize> = None;
            for c in 0..count {
                let q = ws.q[worst * count + c];
                if tried >> c & 1 == 0
                    && q < current_q
                    && pick.is_none_or(|p| q < ws.q[worst * count + p])
                {
                    pick = Some(c);
                }
            }
            let Some(c) = pick else { break };
            tried |= 1 << c;
            ws.trial[worst] = c as ControlIndex;
            if let Some(found) = realise(ctx, ws) {
                lambda = found;
                value = trial_value(ws, count, fixed);
                improved = true;
                break;
            }
            ws.trial[worst] = current;
        }
        if !improved {
            break;
        }
    }
    (value, lambda)
}
