//! Solve times of the double integrator (`cargo bench -p double_integrator
//! --bench solver`), in the format of the unicycle's solver bench
//! (`cargo bench -p controller --bench solver`): the same columns, the same
//! workloads and the same `digest`, so two builds can be compared row by
//! row. The bench lives here and not in the controller's because the
//! controller cannot depend on a crate built on top of it.
//!
//! Two workloads, `N_c = 1, 2, 3` × default/strong adversary: `cold` — 200
//! fixed pseudo-random states of `X`, warm start reset before each solve;
//! `loop` — the closed loop (`k^{Λ1}` applied, `d` from `random:7`) from 8
//! fixed initial states until `Θ`, warm start on, as the controller runs
//! it. Each solve's time is its minimum over `BENCH_REPEATS` (default 3)
//! identical repeats; the work counts and the digest are exact.
//!
//! A unicycle table (default adversary, `cold` and `loop`, the unicycle
//! bench's states) follows as a baseline of the same run: the machine may
//! be shared, so compare rows of one run, not runs.
//!
//! `digest` hashes every solve's value, `Λ`, control and status (FNV-1a,
//! as the unicycle bench). `BENCH_FILTER=di/2/strong` runs only the rows
//! whose `system/N_c/adversary` key contains the text (`di/…` for the
//! double integrator, `unicycle/…` for the baseline).

use controller::solver::{SolveResult, Solver, SolverModel, SolverSettings};
use double_integrator::{DoubleIntegrator, DoubleIntegratorParams};
use nalgebra::SVector;
use shared::disturbance::{unit_interval, DisturbanceSpec};
use shared::model::{BangBangDesign, State};
use shared::unicycle::{Unicycle, UnicycleParams};
use std::f64::consts::PI;
use std::time::Instant;

#[path = "../../../controller/benches/support/digest.rs"]
mod support;
use support::{percentile, Digest};

/// Per-solve minimum over the repeats of one deterministic workload, and
/// the work counts of the first repeat.
struct Samples {
    times: Vec<f64>,
    leaves: u64,
    steps: Vec<f64>,
    lower_bound_steps: u64,
    digest: Digest,
}

impl Samples {
    fn new() -> Self {
        Self {
            times: Vec::new(),
            leaves: 0,
            steps: Vec::new(),
            lower_bound_steps: 0,
            digest: Digest::new(),
        }
    }

    /// Records solve `index` of repeat `repeat`.
    fn push<const N: usize, const M: usize, const P: usize>(
        &mut self,
        repeat: usize,
        index: usize,
        us: f64,
        r: &SolveResult<N, M, P>,
    ) {
        if repeat == 0 {
            self.times.push(us);
            self.leaves += r.counts.scenarios;
            self.steps.push(r.counts.steps as f64);
            self.lower_bound_steps += r.counts.lower_bound_steps;
            self.digest.result(r);
        } else if let Some(t) = self.times.get_mut(index) {
            *t = t.min(us);
        }
    }

    /// One row of the unicycle bench's table.
    fn report(mut self, nc: usize, adversary: &str, workload: &str) {
        let n = self.times.len();
        if n == 0 {
            return;
        }
        let mean = self.times.iter().sum::<f64>() / n as f64;
        let bound_share = self.lower_bound_steps as f64 / self.steps.iter().sum::<f64>().max(1.0);
        self.times.sort_by(f64::total_cmp);
        self.steps.sort_by(f64::total_cmp);
        println!(
            "| {nc} | {adversary} | {workload} | {n} | {:.0} | {:.0} | {:.0} | {mean:.0} | {:.0} | {:.0} | {:.0} | {:.0} % | {:016x} |",
            percentile(&self.times, 0.5),
            percentile(&self.times, 0.99),
            self.times[n - 1],
            self.leaves as f64 / n as f64,
            percentile(&self.steps, 0.5),
            percentile(&self.steps, 0.99),
            100.0 * bound_share,
            self.digest.0,
        );
    }
}

/// One system's workloads: its design, its cold states and loop starts.
struct Workloads<D, const N: usize> {
    key: &'static str,
    design: D,
    cold: Vec<State<N>>,
    starts: Vec<State<N>>,
    /// The loop's disturbance bound (`random:7` is scaled by it).
    d_max: f64,
}

impl<D, const N: usize> Workloads<D, N> {
    /// The table for `N_c` in `ncs` × `adversaries`, rows whose
    /// `key/N_c/adversary` contains `filter`.
    fn table<const M: usize>(
        &self,
        ncs: std::ops::RangeInclusive<usize>,
        adversaries: &[&str],
        filter: &str,
        repeats: usize,
    ) where
        D: SolverModel<N, M, 1> + Clone + Send + Sync + 'static,
    {
        println!("| N_c | adversary | workload | solves | p50 µs | p99 µs | max µs | mean µs | mean leaves | p50 steps | p99 steps | LB steps | digest |");
        println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|");
        let spec = DisturbanceSpec::Random { seed: 7 };
        let delta = self.design.sampling_interval();
        for nc in ncs {
            for &adversary in adversaries {
                if !format!("{}/{nc}/{adversary}", self.key).contains(filter) {
                    continue;
                }
                let settings = if adversary == "strong" {
                    SolverSettings::strong_adversary(nc)
                } else {
                    SolverSettings::default_adversary(nc)
                };
                let Ok(mut solver) = Solver::new(self.design.clone(), settings) else {
                    continue;
                };
                let mut cold = Samples::new();
                for repeat in 0..repeats {
                    for (i, x) in self.cold.iter().enumerate() {
                        solver.reset_warm_start();
                        let t = Instant::now();
                        if let Ok(r) = solver.solve(x, None) {
                            cold.push(repeat, i, t.elapsed().as_secs_f64() * 1e6, r);
                        }
                    }
                }
                cold.report(nc, adversary, "cold");
                let mut closed = Samples::new();
                for repeat in 0..repeats {
                    let mut index = 0;
                    for x0 in &self.starts {
                        solver.reset_warm_start();
                        let mut x = *x0;
                        for k in 0..LOOP_STEPS {
                            if self.design.in_target(&x) {
                                break;
                            }
                            let t = Instant::now();
                            let Ok(r) = solver.solve(&x, None) else { break };
                            closed.push(repeat, index, t.elapsed().as_secs_f64() * 1e6, r);
                            index += 1;
                            let u = r.control;
                            let d = SVector::from([spec.value(k as u64, self.d_max)]);
                            x = self.design.step(&x, &u, &d, delta).state;
                        }
                    }
                }
                closed.report(nc, adversary, "loop");
            }
        }
    }
}

/// At most this many solves per closed loop (the loops reach `Θ` sooner).
const LOOP_STEPS: usize = 150;

/// `count` fixed pseudo-random states of the double integrator's `X`
/// (three quarters of the position range, half the speed range).
fn di_states(di: &DoubleIntegrator, count: u64, seed: u64) -> Vec<State<2>> {
    let p = di.params;
    (0..count)
        .map(|i| {
            let u = |k: u64| 2.0 * unit_interval(seed, 2 * i + k) - 1.0;
            SVector::from([
                0.75 * p.position_limit * u(0),
                0.5 * p.velocity_limit * u(1),
            ])
        })
        .collect()
}

/// The unicycle bench's states: uniform over the unit disc, any heading.
fn unicycle_states(count: u64, seed: u64) -> Vec<State<3>> {
    (0..count)
        .map(|i| {
            let r = unit_interval(seed, 3 * i).sqrt();
            let a = 2.0 * PI * unit_interval(seed, 3 * i + 1);
            let th = PI * (2.0 * unit_interval(seed, 3 * i + 2) - 1.0);
            Unicycle::state(r * a.cos(), r * a.sin(), th)
        })
        .collect()
}

fn main() {
    let repeats: usize = std::env::var("BENCH_REPEATS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(3)
        .max(1);
    let filter = std::env::var("BENCH_FILTER").unwrap_or_default();
    let di = match DoubleIntegrator::new(DoubleIntegratorParams::default()) {
        Ok(di) => di,
        Err(error) => {
            eprintln!("double integrator: {error}");
            return;
        }
    };
    let unicycle = match Unicycle::new(UnicycleParams::default()) {
        Ok(unicycle) => unicycle,
        Err(error) => {
            eprintln!("unicycle: {error}");
            return;
        }
    };
    println!("times: per-solve minimum over {repeats} identical repeats");
    println!();
    println!(
        "double integrator (key di): N_p = {}, δ = {} s, d_max = {}",
        di.prediction_steps(),
        di.params.delta,
        di.params.d_max
    );
    println!();
    Workloads {
        key: "di",
        design: di,
        cold: di_states(&di, 200, 31),
        starts: di_states(&di, 8, 5),
        d_max: di.params.d_max,
    }
    .table::<1>(1..=3, &["default", "strong"], &filter, repeats);
    println!();
    println!(
        "unicycle baseline (key unicycle; the unicycle bench's states): N_p = {}, δ = {:.5} s",
        unicycle.prediction_steps(),
        unicycle.params().delta
    );
    println!();
    Workloads {
        key: "unicycle",
        design: unicycle,
        cold: unicycle_states(200, 11),
        starts: unicycle_states(8, 5),
        d_max: unicycle.params().d_max,
    }
    .table::<2>(1..=2, &["default"], &filter, repeats);
}
