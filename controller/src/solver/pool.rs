//! Deterministic parallel evaluation of the scenario tree
//! (`SolverSettings::threads > 1`).
//!
//! Nearly all of a solve is leaf evaluations (the tail under every tail
//! signal, plus the strong adversary's local search), and a leaf's value is
//! a pure function of its state and budget ([`super::leaf_cache`]). The
//! search itself stays sequential and unchanged. Before each section that
//! evaluates independent subtrees with budgets fixed in advance (`Λ = 0`,
//! the warm start, the two passes of `fill_q`, the recording pass), those
//! subtrees are **prefetched**: each one (`strategy_value` below a branch,
//! or `control_value` of one control at one node) becomes a job, with the
//! same budget the sequential code will pass; the jobs run across the pool,
//! each exactly as the sequential code runs it (same leaves, same early
//! exits), and every leaf they evaluate is stored into the solver's leaf
//! cache, job by job in job order. The sequential section then finds its
//! leaves there. Since every cache answer equals a fresh evaluation, the
//! solve's value, `Λ`, control and status are bit for bit those of one
//! thread, whatever the thread count, the split of jobs or the timing; a
//! leaf the prefetch missed (evicted, or beyond the batch capacity) is
//! simply evaluated by the sequential code. Only the work counts differ (a
//! job may evaluate a subtree the sequential code skips after an earlier
//! one reached the budget).
//!
//! The pool is created once with the solver: `threads − 1` workers, each
//! with its own copy of the context and its own workspace, plus the calling
//! thread. Jobs are claimed from an atomic counter (which thread runs which
//! job does not matter: a job's leaves do not depend on it); two barriers
//! start and end a batch. A batch allocates nothing.

use super::context::Context;
use super::leaf_cache::LeafLog;
use super::leaf_cache::{Cached, LeafCache};
use super::model::{Interval, SolverModel};
use super::result::SolveCounts;
use super::rollout::leaf_value;
use super::workspace::Workspace;
use shared::model::{k_lambda, Control, Lambda, State};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::mpsc::{channel, Receiver};
use std::sync::{Arc, Barrier, Mutex, RwLock};
use std::thread::JoinHandle;

/// Most jobs one batch holds; further subtrees of a section are left to
/// the sequential code.
const MAX_JOBS: usize = 512;
/// Most leaves one participant logs per batch (then it stops logging).
const MAX_LOGGED: usize = 4096;

/// One leaf to evaluate, in a group: the leaves of one sequential
/// evaluation (`strategy_value` or `control_value`), in the order it asks
/// for them. Any `+∞` leaf makes that evaluation `+∞` and ends it, so once
/// one is found the group's later leaves are skipped, as sequentially.
#[derive(Debug, Clone, Copy)]
struct Job<const N: usize> {
    state: State<N>,
    budget: f64,
    group: u32,
}

/// One batch: the jobs, and which groups have met a `+∞` leaf.
#[derive(Debug)]
struct Batch<const N: usize> {
    jobs: Vec<Job<N>>,
    dead: Vec<AtomicBool>,
}

/// What one worker evaluated in the last batch.
#[derive(Debug)]
struct Output<const N: usize> {
    /// `(job, first entry, end)` in `log` and the job's steps, in the
    /// order run.
    jobs: Vec<(u32, u32, u32, u64)>,
    log: LeafLog<N>,
    counts: SolveCounts,
}

/// State shared by the calling thread (participant 0) and the workers.
#[derive(Debug)]
struct Shared<const N: usize, const M: usize> {
    batch: RwLock<Batch<N>>,
    next: AtomicUsize,
    /// One per worker (index 0, the calling thread, writes the cache).
    outputs: Vec<Mutex<Output<N>>>,
    start: Barrier,
    end: Barrier,
    stop: AtomicBool,
}

/// Starts worker `index` of a pool, which waits for the pool's shared
/// state on the receiver (kept so that a cloned solver can build its own
/// pool).
type Spawn<const N: usize, const M: usize> =
    dyn Fn(Receiver<Arc<Shared<N, M>>>, usize) -> std::io::Result<JoinHandle<()>> + Send + Sync;

/// The worker pool of one solver.
pub(crate) struct Pool<const N: usize, const M: usize> {
    shared: Arc<Shared<N, M>>,
    handles: Vec<JoinHandle<()>>,
    spawn: Arc<Spawn<N, M>>,
    threads: usize,
    /// Jobs gathered for the next batch.
    staging: Vec<Job<N>>,
    /// Groups opened for the next batch, and where the current one starts.
    groups: u32,
    group_start: usize,
    /// Where each job's leaves are: `(worker, first, end)`.
    locate: Vec<Option<(u16, u32, u32)>>,
    /// The jobs the calling thread ran, and every job's steps.
    main_jobs: Vec<(u32, u32, u32, u64)>,
    job_steps: Vec<u64>,
    signal_len: usize,
}

fn lock<T>(mutex: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    mutex
        .lock()
        .unwrap_or_else(|poisoned| poisoned.into_inner())
}

/// Claims and runs jobs until none is left, listing each in `jobs`; a
/// worker also logs the leaves of each job (`log`).
fn work<D, const N: usize, const M: usize, const P: usize>(
    ctx: &Context<D, N, M, P>,
    ws: &mut Workspace<N, M, P>,
    shared: &Shared<N, M>,
    jobs: &mut Vec<(u32, u32, u32, u64)>,
) where
    D: SolverModel<N, M, P>,
{
    let batch = shared
        .batch
        .read()
        .unwrap_or_else(|poisoned| poisoned.into_inner());
    jobs.clear();
    if let Some(log) = ws.leaf_log.as_mut() {
        // A worker: a fresh cache.
        log.clear();
        ws.leaf_cache.begin_solve();
    }
    loop {
        let k = shared.next.fetch_add(1, Ordering::Relaxed);
        let Some(job) = batch.jobs.get(k) else { break };
        let first = ws.leaf_log.as_ref().map_or(0, LeafLog::len);
        let steps = ws.counts.steps;
        let dead = &batch.dead[job.group as usize];
        if !dead.load(Ordering::Relaxed)
            && leaf_value(ctx, ws, &job.state, job.budget) == f64::INFINITY
        {
            dead.store(true, Ordering::Relaxed);
        }
        let end = ws.leaf_log.as_ref().map_or(0, LeafLog::len);
        jobs.push((k as u32, first as u32, end as u32, ws.counts.steps - steps));
    }
}

fn worker<D, const N: usize, const M: usize, const P: usize>(
    ctx: Context<D, N, M, P>,
    shared: Receiver<Arc<Shared<N, M>>>,
    index: usize,
) where
    D: SolverModel<N, M, P>,
{
    // No shared state: the pool could not start every worker.
    let Ok(shared) = shared.recv() else { return };
    let fresh = |ctx: &Context<D, N, M, P>| {
        let mut ws = Workspace::new(ctx);
        ws.leaf_log = Some(LeafLog::new(MAX_LOGGED, signal_len(ctx)));
        ws
    };
    let mut ws = fresh(&ctx);
    loop {
        shared.start.wait();
        if shared.stop.load(Ordering::Acquire) {
            return;
        }
        {
            let mut out = lock(&shared.outputs[index]);
            ws.counts = SolveCounts::default();
            let run = catch_unwind(AssertUnwindSafe(|| {
                work(&ctx, &mut ws, &shared, &mut out.jobs)
            }));
            out.counts = ws.counts;
            if let Some(log) = ws.leaf_log.as_mut() {
                std::mem::swap(log, &mut out.log);
            }
            if run.is_err() {
                // Whatever it did not finish is left to the sequential code.
                out.jobs.clear();
                ws = fresh(&ctx);
            }
        }
        shared.end.wait();
    }
}

fn signal_len<D, const N: usize, const M: usize, const P: usize>(
    ctx: &Context<D, N, M, P>,
) -> usize {
    if ctx.segment_bounds.is_empty() {
        0
    } else {
        ctx.tail_len
    }
}

impl<const N: usize, const M: usize> Pool<N, M> {
    /// A pool of `threads` participants (the caller and `threads − 1`
    /// workers, each with a copy of `ctx`). Fails if the OS refuses a
    /// thread.
    pub fn new<D, const P: usize>(
        ctx: &Context<D, N, M, P>,
        threads: usize,
    ) -> std::io::Result<Self>
    where
        D: SolverModel<N, M, P> + Clone + Send + Sync + 'static,
    {
        let template = ctx.clone();
        let spawn: Arc<Spawn<N, M>> = Arc::new(move |shared, index| {
            let ctx = template.clone();
            std::thread::Builder::new()
                .name(format!("solver-{index}"))
                .spawn(move || worker(ctx, shared, index))
        });
        Self::start(spawn, threads, signal_len(ctx))
    }

    /// Starts the workers; if one cannot start, those already started see
    /// their channel close and exit.
    fn start(spawn: Arc<Spawn<N, M>>, threads: usize, signal_len: usize) -> std::io::Result<Self> {
        let mut senders = Vec::with_capacity(threads);
        let mut handles = Vec::with_capacity(threads);
        for index in 1..threads {
            let (sender, receiver) = channel();
            handles.push(spawn(receiver, index)?);
            senders.push(sender);
        }
        let output = || {
            Mutex::new(Output {
                jobs: Vec::with_capacity(MAX_JOBS),
                log: LeafLog::new(MAX_LOGGED, signal_len),
                counts: SolveCounts::default(),
            })
        };
        let shared = Arc::new(Shared {
            batch: RwLock::new(Batch {
                jobs: Vec::with_capacity(MAX_JOBS),
                dead: (0..MAX_JOBS).map(|_| AtomicBool::new(false)).collect(),
            }),
            next: AtomicUsize::new(0),
            outputs: (0..threads).map(|_| output()).collect(),
            start: Barrier::new(threads),
            end: Barrier::new(threads),
            stop: AtomicBool::new(false),
        });
        for sender in senders {
            if sender.send(shared.clone()).is_err() {
                return Err(std::io::Error::other("a solver worker exited at start"));
            }
        }
        Ok(Self {
            shared,
            handles,
            spawn,
            threads,
            staging: Vec::with_capacity(MAX_JOBS),
            groups: 0,
            group_start: 0,
            locate: vec![None; MAX_JOBS],
            main_jobs: Vec::with_capacity(MAX_JOBS),
            job_steps: vec![0; MAX_JOBS],
            signal_len,
        })
    }

    /// Capacity of the buffers (for the allocation test).
    pub fn capacity(&self) -> usize {
        self.staging.capacity()
            + self.locate.capacity()
            + self.main_jobs.capacity()
            + self.job_steps.capacity()
    }

    /// Opens a new group for the following [`Pool::push`]es.
    fn open_group(&mut self) {
        self.groups += 1;
        self.group_start = self.staging.len();
    }

    /// Stages leaf `x` under `budget` in the open group, unless the group
    /// already has it; `false` if the batch is full.
    fn push(&mut self, state: State<N>, budget: f64) -> bool {
        if self.staging.len() >= MAX_JOBS || self.groups as usize > MAX_JOBS {
            return false;
        }
        let same = |j: &Job<N>| j.state == state && j.budget == budget;
        if !self.staging[self.group_start..].iter().any(same) {
            self.staging.push(Job {
                state,
                budget,
                group: self.groups - 1,
            });
        }
        true
    }
}

impl<const N: usize, const M: usize> Clone for Pool<N, M> {
    /// A new pool with the same thread count; if the OS refuses a thread,
    /// a pool of the calling thread only (the results are the same, see the
    /// module docs, only slower).
    fn clone(&self) -> Self {
        let spawn = self.spawn.clone();
        match Self::start(spawn.clone(), self.threads, self.signal_len) {
            Ok(pool) => pool,
            Err(_) => match Self::start(spawn, 1, self.signal_len) {
                Ok(pool) => pool,
                // Starts no thread, so it cannot fail.
                Err(_) => unreachable!("a one-participant pool starts no thread"),
            },
        }
    }
}

impl<const N: usize, const M: usize> std::fmt::Debug for Pool<N, M> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Pool")
            .field("threads", &self.threads)
            .finish_non_exhaustive()
    }
}

impl<const N: usize, const M: usize> Drop for Pool<N, M> {
    fn drop(&mut self) {
        self.shared.stop.store(true, Ordering::Release);
        self.shared.start.wait();
        for handle in self.handles.drain(..) {
            let _ = handle.join();
        }
    }
}

/// The interval [`super::rollout::interval`] computes, without counting it.
fn peek<D, const N: usize, const M: usize, const P: usize>(
    ctx: &Context<D, N, M, P>,
    x: &State<N>,
    u: &Control<M>,
    d: &shared::model::Disturbance<P>,
) -> Interval<N>
where
    D: SolverModel<N, M, P>,
{
    if ctx.design.in_target(x) {
        return Interval::InTarget;
    }
    let out = ctx.design.step(x, u, d, ctx.delta);
    if !out.stayed_in_state_constraint {
        return Interval::LeftX;
    }
    Interval::Next(out.state, out.running_cost)
}

/// What the walk of one group found.
enum Walk {
    /// Every leaf is staged or cached.
    Complete,
    /// The evaluation is `+∞` at this point (left `X`, reached the budget,
    /// or a cached `+∞` leaf): it stops, so the group does too.
    Infinite,
    /// The batch is full.
    Full,
}

/// Stages, in the order `strategy_value(stage, x, acc, budget)` under
/// `lambdas` asks for them, the leaves the cache cannot answer.
#[allow(clippy::too_many_arguments)]
fn walk_strategy<D, const N: usize, const M: usize, const P: usize>(
    ctx: &Context<D, N, M, P>,
    lambdas: &[Lambda<M, N>],
    cache: &LeafCache<N>,
    pool: &mut Pool<N, M>,
    stage: usize,
    x: &State<N>,
    acc: f64,
    budget: f64,
) -> Walk
where
    D: SolverModel<N, M, P>,
{
    if ctx.design.in_target(x) {
        return Walk::Complete;
    }
    if stage == ctx.nc {
        return match cache.lookup(x, budget - acc) {
            Cached::Value(value, ..) if value == f64::INFINITY => Walk::Infinite,
            Cached::Value(..) => Walk::Complete,
            Cached::Miss if pool.push(*x, budget - acc) => Walk::Complete,
            Cached::Miss => Walk::Full,
        };
    }
    let u = k_lambda(&ctx.design, &lambdas[stage], x);
    walk_control(ctx, lambdas, cache, pool, stage, x, &u, acc, budget, 0)
}

/// The same for `control_value(stage, x, u, acc, budget)` from level `lead`.
#[allow(clippy::too_many_arguments)]
fn walk_control<D, const N: usize, const M: usize, const P: usize>(
    ctx: &Context<D, N, M, P>,
    lambdas: &[Lambda<M, N>],
    cache: &LeafCache<N>,
    pool: &mut Pool<N, M>,
    stage: usize,
    x: &State<N>,
    u: &Control<M>,
    acc: f64,
    budget: f64,
    lead: u8,
) -> Walk
where
    D: SolverModel<N, M, P>,
{
    let levels = ctx.branch_d.len();
    let lead = if (lead as usize) < levels {
        lead as usize
    } else {
        0
    };
    for i in 0..levels {
        let d = &ctx.branch_d[(lead + i) % levels];
        let walk = match peek(ctx, x, u, d) {
            Interval::InTarget => Walk::Complete,
            Interval::LeftX => Walk::Infinite,
            Interval::Next(next, cost) if acc + cost < budget => walk_strategy(
                ctx,
                lambdas,
                cache,
                pool,
                stage + 1,
                &next,
                acc + cost,
                budget,
            ),
            Interval::Next(..) => Walk::Infinite,
        };
        if !matches!(walk, Walk::Complete) {
            return walk;
        }
    }
    Walk::Complete
}

/// Stages, as one group, the leaves `strategy_value(stage, x, acc, budget)`
/// under `ws.lambdas` will ask for and the cache cannot answer; nothing
/// without a pool.
pub(crate) fn gather_strategy<D, const N: usize, const M: usize, const P: usize>(
    ctx: &Context<D, N, M, P>,
    ws: &mut Workspace<N, M, P>,
    stage: usize,
    x: &State<N>,
    acc: f64,
    budget: f64,
) where
    D: SolverModel<N, M, P>,
{
    let Workspace {
        pool: Some(pool),
        lambdas,
        leaf_cache,
        ..
    } = ws
    else {
        return;
    };
    pool.open_group();
    walk_strategy(ctx, lambdas, leaf_cache, pool, stage, x, acc, budget);
}

/// Stages, as one group, the leaves of `control_value(stage, x, u, acc,
/// budget)` (levels from `lead` on); nothing without a pool. `new_group`:
/// `false` adds them to the open group (several evaluations of which the
/// first `+∞` ends the rest, as `fill_q`'s first pass).
#[allow(clippy::too_many_arguments)]
pub(crate) fn gather_control<D, const N: usize, const M: usize, const P: usize>(
    ctx: &Context<D, N, M, P>,
    ws: &mut Workspace<N, M, P>,
    stage: usize,
    x: &State<N>,
    u: &Control<M>,
    acc: f64,
    budget: f64,
    lead: u8,
    new_group: bool,
) where
    D: SolverModel<N, M, P>,
{
    let Workspace {
        pool: Some(pool),
        lambdas,
        leaf_cache,
        ..
    } = ws
    else {
        return;
    };
    if new_group || pool.groups == 0 {
        pool.open_group();
    }
    walk_control(
        ctx, lambdas, leaf_cache, pool, stage, x, u, acc, budget, lead,
    );
}

/// Runs the staged jobs across the pool and stores their leaves in
/// `ws.leaf_cache`, job by job in job order. The calling thread takes part
/// (its jobs write the cache directly).
pub(crate) fn run<D, const N: usize, const M: usize, const P: usize>(
    ctx: &Context<D, N, M, P>,
    ws: &mut Workspace<N, M, P>,
) where
    D: SolverModel<N, M, P>,
{
    let Some(mut pool) = ws.pool.take() else {
        return;
    };
    if pool.threads > 1 && pool.staging.len() >= 2 {
        batch(ctx, ws, &mut pool);
    }
    pool.staging.clear();
    pool.groups = 0;
    pool.group_start = 0;
    ws.pool = Some(pool);
}

fn batch<D, const N: usize, const M: usize, const P: usize>(
    ctx: &Context<D, N, M, P>,
    ws: &mut Workspace<N, M, P>,
    pool: &mut Pool<N, M>,
) where
    D: SolverModel<N, M, P>,
{
    let shared = pool.shared.clone();
    let count = pool.staging.len();
    {
        let mut batch = shared
            .batch
            .write()
            .unwrap_or_else(|poisoned| poisoned.into_inner());
        std::mem::swap(&mut batch.jobs, &mut pool.staging);
        let groups = (pool.groups as usize).min(MAX_JOBS);
        batch.dead[..groups]
            .iter()
            .for_each(|d| d.store(false, Ordering::Relaxed));
    }
    shared.next.store(0, Ordering::Relaxed);
    shared.start.wait();
    work(ctx, ws, &shared, &mut pool.main_jobs);
    shared.end.wait();
    {
        let mut batch = shared
            .batch
            .write()
            .unwrap_or_else(|poisoned| poisoned.into_inner());
        std::mem::swap(&mut batch.jobs, &mut pool.staging);
    }
    pool.locate[..count].fill(None);
    pool.job_steps[..count].fill(0);
    for &(job, _, _, steps) in &pool.main_jobs {
        pool.job_steps[job as usize] = steps;
    }
    for (w, output) in shared.outputs.iter().enumerate().skip(1) {
        let out = lock(output);
        for &(job, first, end, steps) in &out.jobs {
            pool.locate[job as usize] = Some((w as u16, first, end));
            pool.job_steps[job as usize] = steps;
        }
        let c = &out.counts;
        ws.counts.scenarios += c.scenarios;
        ws.counts.steps += c.steps;
        ws.counts.pruned += c.pruned;
        ws.counts.leaf_cache_hits += c.leaf_cache_hits;
    }
    ws.parallel_steps += off_critical_path(&pool.job_steps[..count], pool.threads);
    // The workers' leaves into the cache, job by job in job order.
    for k in 0..count {
        let Some((w, first, end)) = pool.locate[k] else {
            continue;
        };
        let out = lock(&shared.outputs[w as usize]);
        for i in first as usize..end as usize {
            out.log.store_into(i, &mut ws.leaf_cache);
        }
    }
}

/// Steps of one batch off its critical path: the total minus the makespan
/// of the jobs list-scheduled in job order on `threads` equal cores (each
/// job to the least-loaded participant, which is what claiming from a
/// counter does when no thread is preempted). Machine-independent, unlike
/// the split a loaded machine produces.
fn off_critical_path(job_steps: &[u64], threads: usize) -> u64 {
    let mut loads = [0u64; super::settings::MAX_THREADS];
    let loads = &mut loads[..threads.clamp(1, super::settings::MAX_THREADS)];
    for &steps in job_steps {
        if let Some(least) = loads.iter_mut().min() {
            *least += steps;
        }
    }
    let total: u64 = job_steps.iter().sum();
    total - loads.iter().copied().max().unwrap_or(0)
}
