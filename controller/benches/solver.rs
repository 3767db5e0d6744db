//! Solve-time benchmark: p50/p99 for `N_c = 1, 2, 3` × default/strong
//! adversary, on a fixed set of states (`harness = false`; run with
//! `cargo bench -p controller --bench solver`).
//!
//! Two workloads: `cold` — 200 fixed pseudo-random states of `X`, warm start
//! reset before each solve; `loop` — the closed loop (`k^{Λ1}` applied,
//! `d` from `random:7`) from 8 fixed initial states, warm start on, as the
//! controller runs it. `BENCH_QUICK=1` uses fewer states. Every workload is
//! deterministic and runs `BENCH_REPEATS` (default 3) times; each solve's
//! time is its minimum over the repeats, which removes most preemption by
//! other processes on a shared machine (the work counts are exact).
//!
//! `digest` hashes every solve's value, `Λ`, control and status bits: two
//! builds (or thread counts) with the same digest returned the same results
//! bit for bit. The scaling table runs the strong adversary (`N_c = 1, 2`)
//! with 1, 2 and all cores' threads (`-- --threads N` adds a count) and
//! checks that every thread count returns the 1-thread results.
//! `BENCH_VALUES=FILE` appends every solve's state, value and result digest
//! to FILE (one line per solve), to compare two builds state by state.
//! `BENCH_FILTER=2/strong` runs only the main-table rows whose `N_c/adversary`
//! contains the text (`BENCH_FILTER=scaling`: only the scaling table).

use controller::solver::{SolveResult, Solver, SolverSettings, WithoutFastPath};
use shared::disturbance::{unit_interval, DisturbanceSpec};
use shared::model::{BangBangDesign, Model, State};
use shared::unicycle::{Unicycle, UnicycleParams, UnicycleState};
use std::f64::consts::PI;
use std::time::Instant;

#[path = "support/digest.rs"]
mod support;
use support::{percentile, Digest};

fn states(count: usize, seed: u64) -> Vec<UnicycleState> {
    (0..count as u64)
        .map(|i| {
            let r = unit_interval(seed, 3 * i).sqrt();
            let a = 2.0 * PI * unit_interval(seed, 3 * i + 1);
            let th = PI * (2.0 * unit_interval(seed, 3 * i + 2) - 1.0);
            Unicycle::state(r * a.cos(), r * a.sin(), th)
        })
        .collect()
}

/// Fast path against the generic `k_aux` interval ([`WithoutFastPath`]),
/// same states, same run; `same values`: every solve returned the identical
/// `V`, bit for bit.
fn compare_fast_path(model: Unicycle, cold: &[UnicycleState], repeats: usize) {
    println!();
    println!("| N_c | k_aux interval | solves | p50 µs | p99 µs | mean µs | same values |");
    println!("|---|---|---|---|---|---|---|");
    for nc in 1..=3 {
        let (Ok(mut fast), Ok(mut generic)) = (
            Solver::new(model, SolverSettings::default_adversary(nc)),
            Solver::new(
                WithoutFastPath(model),
                SolverSettings::default_adversary(nc),
            ),
        ) else {
            continue;
        };
        let mut same = true;
        let mut tf = vec![f64::INFINITY; cold.len()];
        let mut tg = tf.clone();
        for _ in 0..repeats {
            for (i, x) in cold.iter().enumerate() {
                fast.reset_warm_start();
                generic.reset_warm_start();
                let t = Instant::now();
                let vf = fast.solve(x, None).map(|r| r.value).unwrap_or(f64::NAN);
                tf[i] = tf[i].min(t.elapsed().as_secs_f64() * 1e6);
                let t = Instant::now();
                let vg = generic.solve(x, None).map(|r| r.value).unwrap_or(f64::NAN);
                tg[i] = tg[i].min(t.elapsed().as_secs_f64() * 1e6);
                same &= vf.to_bits() == vg.to_bits();
            }
        }
        for (name, times) in [("generic interval", &mut tg), ("unicycle kernel", &mut tf)] {
            let mean = times.iter().sum::<f64>() / times.len() as f64;
            times.sort_by(f64::total_cmp);
            println!(
                "| {nc} | {name} | {} | {:.0} | {:.0} | {mean:.0} | {same} |",
                times.len(),
                percentile(times, 0.5),
                percentile(times, 0.99)
            );
        }
    }
}

/// Per-solve minimum over the repeats of one deterministic workload, and
/// the work counts of the first repeat.
struct Samples {
    times: Vec<f64>,
    leaves: u64,
    steps: Vec<f64>,
    lower_bound_steps: u64,
    digest: Digest,
    /// Each solve's state, value and result digest, in solve order (for
    /// `BENCH_VALUES`).
    values: Vec<(State<3>, f64, u64)>,
}

impl Samples {
    fn new() -> Self {
        Self {
            times: Vec::new(),
            leaves: 0,
            steps: Vec::new(),
            lower_bound_steps: 0,
            digest: Digest::new(),
            values: Vec::new(),
        }
    }

    /// Records solve `index` of repeat `repeat`.
    fn push(
        &mut self,
        repeat: usize,
        index: usize,
        us: f64,
        x: &State<3>,
        r: &SolveResult<3, 2, 1>,
    ) {
        if repeat == 0 {
            self.times.push(us);
            self.leaves += r.counts.scenarios;
            self.steps.push(r.counts.steps as f64);
            self.lower_bound_steps += r.counts.lower_bound_steps;
            self.digest.result(r);
            let mut one = Digest::new();
            one.result(r);
            self.values.push((*x, r.value, one.0));
        } else if let Some(t) = self.times.get_mut(index) {
            *t = t.min(us);
        }
    }
}

fn main() {
    let quick = std::env::var("BENCH_QUICK").is_ok();
    let repeats: usize = std::env::var("BENCH_REPEATS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(3)
        .max(1);
    let model = match Unicycle::new(UnicycleParams::default()) {
        Ok(model) => model,
        Err(error) => {
            eprintln!("model: {error}");
            return;
        }
    };
    let d_max = model.params().d_max;
    let cold = states(if quick { 40 } else { 200 }, 11);
    let starts = states(if quick { 3 } else { 8 }, 5);
    let loop_steps = if quick { 60 } else { 150 };
    println!(
        "N_p = {}, δ = {:.5} s, times: per-solve minimum over {repeats} identical repeats",
        model.prediction_steps(),
        model.params().delta
    );
    let filter = std::env::var("BENCH_FILTER").unwrap_or_default();
    println!("| N_c | adversary | workload | solves | p50 µs | p99 µs | max µs | mean µs | mean leaves | p50 steps | p99 steps | LB steps | digest |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    for nc in 1..=3 {
        for strong in [false, true] {
            let name = if strong { "strong" } else { "default" };
            if !format!("{nc}/{name}").contains(&filter) {
                continue;
            }
            let settings = if strong {
                SolverSettings::strong_adversary(nc)
            } else {
                SolverSettings::default_adversary(nc)
            };
            let Ok(mut solver) = Solver::new(model, settings) else {
                continue;
            };
            let strong_limit = if strong && nc == 3 { 10 } else { usize::MAX };
            // Cold.
            let mut cold_samples = Samples::new();
            for repeat in 0..repeats {
                for (i, x) in cold.iter().take(strong_limit.min(cold.len())).enumerate() {
                    solver.reset_warm_start();
                    let t = Instant::now();
                    if let Ok(r) = solver.solve(x, None) {
                        let us = t.elapsed().as_secs_f64() * 1e6;
                        cold_samples.push(repeat, i, us, x, r);
                    }
                }
            }
            report(nc, name, "cold", &mut cold_samples);
            // Closed loop (deterministic, so every repeat sees the same solves).
            let mut loop_samples = Samples::new();
            let spec = DisturbanceSpec::Random { seed: 7 };
            for repeat in 0..repeats {
                let mut index = 0;
                for x0 in starts
                    .iter()
                    .take(if strong && nc >= 2 { 1 } else { starts.len() })
                {
                    solver.reset_warm_start();
                    let mut x = *x0;
                    for k in 0..loop_steps.min(strong_limit.saturating_mul(3)) {
                        if model.in_target(&x) {
                            break;
                        }
                        let t = Instant::now();
                        let Ok(r) = solver.solve(&x, None) else { break };
                        let us = t.elapsed().as_secs_f64() * 1e6;
                        loop_samples.push(repeat, index, us, &x, r);
                        index += 1;
                        let u = r.control;
                        let d = nalgebra::SVector::from([spec.value(k as u64, d_max)]);
                        x = model.step(&x, &u, &d, model.params().delta).state;
                    }
                }
            }
            report(nc, name, "loop", &mut loop_samples);
        }
    }
    if filter.is_empty() {
        compare_fast_path(model, &cold, repeats);
    }
    // SCALING (this call and the function are left out of the baseline build)
    if filter.is_empty() || filter == "scaling" {
        scaling(model, &cold, &starts, loop_steps, repeats);
    }
}

fn report(nc: usize, name: &str, workload: &str, samples: &mut Samples) {
    let Samples {
        times,
        leaves,
        steps,
        lower_bound_steps,
        digest,
        values,
    } = samples;
    if times.is_empty() || steps.is_empty() {
        return;
    }
    if let Ok(path) = std::env::var("BENCH_VALUES") {
        // One line per solve: `N_c adversary workload index state-bits
        // value-bits value result-digest`.
        let mut text = String::new();
        for (i, (x, v, d)) in values.iter().enumerate() {
            let state: Vec<String> = x.iter().map(|c| format!("{:016x}", c.to_bits())).collect();
            text += &format!(
                "{nc} {name} {workload} {i} {} {:016x} {v:.9} {d:016x}\n",
                state.join(","),
                v.to_bits()
            );
        }
        let appended = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(&path)
            .and_then(|mut file| std::io::Write::write_all(&mut file, text.as_bytes()));
        if let Err(error) = appended {
            eprintln!("BENCH_VALUES {path}: {error}");
        }
    }
    let n = times.len();
    let mean = times.iter().sum::<f64>() / n as f64;
    let bound_share = *lower_bound_steps as f64 / steps.iter().sum::<f64>().max(1.0);
    times.sort_by(f64::total_cmp);
    steps.sort_by(f64::total_cmp);
    println!(
        "| {nc} | {name} | {workload} | {n} | {:.0} | {:.0} | {:.0} | {mean:.0} | {:.0} | {:.0} | {:.0} | {:.0} % | {:016x} |",
        percentile(times, 0.5),
        percentile(times, 0.99),
        times[n - 1],
        *leaves as f64 / n as f64,
        percentile(steps, 0.5),
        percentile(steps, 0.99),
        100.0 * bound_share,
        digest.0,
    );
}

/// Thread counts of the scaling table: 1, 2, all cores, and `--threads N`.
fn thread_counts() -> Vec<usize> {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let mut counts = vec![1, 2, cores];
    let args: Vec<String> = std::env::args().collect();
    for pair in args.windows(2) {
        if pair[0] == "--threads" {
            match pair[1].parse::<usize>() {
                Ok(n) if n >= 1 => counts.push(n),
                _ => eprintln!("--threads {}: need a positive integer", pair[1]),
            }
        }
    }
    counts.sort_unstable();
    counts.dedup();
    counts
}

/// Strong adversary, `N_c = 1, 2`, cold and loop, for each thread count;
/// `same results`: every solve's value, `Λ`, control and status equal the
/// 1-thread run's, bit for bit.
fn scaling(
    model: Unicycle,
    cold: &[UnicycleState],
    starts: &[UnicycleState],
    loop_steps: usize,
    repeats: usize,
) {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    println!();
    println!("Strong adversary scaling ({cores} cores available)");
    println!();
    println!("| N_c | workload | threads | solves | p50 µs | p99 µs | max µs | mean µs | p99 speed-up | mean steps | p99 critical steps | same results |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|");
    let d_max = model.params().d_max;
    for nc in 1..=2 {
        for workload in ["cold", "loop"] {
            let mut reference: Option<Vec<u64>> = None;
            let mut p99_one = f64::NAN;
            for threads in thread_counts() {
                let settings = SolverSettings {
                    threads,
                    ..SolverSettings::strong_adversary(nc)
                };
                let mut solver = match Solver::new(model, settings) {
                    Ok(solver) => solver,
                    Err(error) => {
                        eprintln!("threads = {threads}: {error}");
                        continue;
                    }
                };
                let mut times: Vec<f64> = Vec::new();
                let mut digests: Vec<u64> = Vec::new();
                let mut steps = 0u64;
                let mut critical: Vec<f64> = Vec::new();
                for repeat in 0..repeats {
                    let mut index = 0;
                    let mut one = |solver: &mut Solver<Unicycle, 3, 2, 1>, x: &UnicycleState| {
                        let t = Instant::now();
                        let r = solver.solve(x, None).ok()?;
                        let us = t.elapsed().as_secs_f64() * 1e6;
                        let (control, solve_steps) = (r.control, r.counts.steps);
                        let mut d = Digest::new();
                        d.result(r);
                        if repeat == 0 {
                            times.push(us);
                            digests.push(d.0);
                            steps += solve_steps;
                            critical.push(solver.last_critical_path_steps() as f64);
                        } else if let Some(t) = times.get_mut(index) {
                            *t = t.min(us);
                        }
                        index += 1;
                        Some(control)
                    };
                    if workload == "cold" {
                        for x in cold {
                            solver.reset_warm_start();
                            one(&mut solver, x);
                        }
                        continue;
                    }
                    let spec = DisturbanceSpec::Random { seed: 7 };
                    for x0 in starts.iter().take(2) {
                        solver.reset_warm_start();
                        let mut x = *x0;
                        for k in 0..loop_steps {
                            if model.in_target(&x) {
                                break;
                            }
                            let Some(u) = one(&mut solver, &x) else { break };
                            let d = nalgebra::SVector::from([spec.value(k as u64, d_max)]);
                            x = model.step(&x, &u, &d, model.params().delta).state;
                        }
                    }
                }
                let same = match &reference {
                    None => {
                        reference = Some(digests.clone());
                        true
                    }
                    Some(reference) => *reference == digests,
                };
                let n = times.len().max(1);
                let mean = times.iter().sum::<f64>() / n as f64;
                times.sort_by(f64::total_cmp);
                critical.sort_by(f64::total_cmp);
                let p99 = percentile(&times, 0.99);
                if threads == 1 {
                    p99_one = p99;
                }
                println!(
                    "| {nc} | {workload} | {threads} | {} | {:.0} | {p99:.0} | {:.0} | {mean:.0} | {:.2}× | {:.0} | {:.0} | {same} |",
                    times.len(),
                    percentile(&times, 0.5),
                    times[times.len() - 1],
                    p99_one / p99,
                    steps as f64 / n as f64,
                    percentile(&critical, 0.99),
                );
            }
        }
    }
}
