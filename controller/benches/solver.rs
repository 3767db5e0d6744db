//! Solve-time benchmark: p50/p99 for `N_c = 1, 2, 3` × default/strong
//! adversary, on a fixed set of states (`harness = false`; run with
//! `cargo bench -p controller --bench solver`).
//!
//! Two workloads: `cold` — 200 fixed pseudo-random states of `X`, warm start
//! reset before each solve; `loop` — the closed loop (`k^{Λ1}` applied,
//! `d` from `random:7`) from 8 fixed initial states, warm start on, as the
//! controller runs it. `BENCH_QUICK=1` uses fewer states.

use controller::solver::{Solver, SolverModel, SolverSettings};
use shared::disturbance::{unit_interval, DisturbanceSpec};
use shared::model::{BangBangDesign, Model};
use shared::model::{Control, Disturbance, State, StepOutcome};
use shared::unicycle::{Unicycle, UnicycleParams, UnicycleState};
use std::f64::consts::PI;
use std::time::Instant;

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

/// The unicycle without its `SolverModel` fast path (the generic `k_aux`
/// interval): the "before" of the cone-reuse optimisation.
#[derive(Debug, Clone, Copy)]
struct Generic(Unicycle);

impl Model<3, 2, 1> for Generic {
    fn control_min(&self) -> Control<2> {
        self.0.control_min()
    }
    fn control_max(&self) -> Control<2> {
        self.0.control_max()
    }
    fn disturbance_min(&self) -> Disturbance<1> {
        self.0.disturbance_min()
    }
    fn disturbance_max(&self) -> Disturbance<1> {
        self.0.disturbance_max()
    }
    fn dynamics(&self, x: &State<3>, u: &Control<2>, d: &Disturbance<1>) -> State<3> {
        self.0.dynamics(x, u, d)
    }
    fn running_cost(&self, x: &State<3>, u: &Control<2>) -> f64 {
        self.0.running_cost(x, u)
    }
    fn satisfies_state_constraint(&self, x: &State<3>) -> bool {
        self.0.satisfies_state_constraint(x)
    }
    fn normalize_state(&self, x: &State<3>) -> State<3> {
        self.0.normalize_state(x)
    }
    fn step(&self, x: &State<3>, u: &Control<2>, d: &Disturbance<1>, dt: f64) -> StepOutcome<3> {
        self.0.step(x, u, d, dt)
    }
}

impl BangBangDesign<3, 2, 1> for Generic {
    fn in_target(&self, x: &State<3>) -> bool {
        self.0.in_target(x)
    }
    fn in_terminal_set(&self, x: &State<3>) -> bool {
        self.0.in_terminal_set(x)
    }
    fn terminal_cost(&self, x: &State<3>) -> f64 {
        self.0.terminal_cost(x)
    }
    fn sigma_aux(&self, x: &State<3>) -> Control<2> {
        self.0.sigma_aux(x)
    }
    fn sampling_interval(&self) -> f64 {
        self.0.sampling_interval()
    }
    fn prediction_steps(&self) -> usize {
        self.0.prediction_steps()
    }
}

impl SolverModel<3, 2, 1> for Generic {}

/// Before/after of the unicycle fast path, same states, same run.
fn compare_fast_path(model: Unicycle, cold: &[UnicycleState]) {
    println!();
    println!("| N_c | k_aux interval | solves | p50 µs | p99 µs | same values |");
    println!("|---|---|---|---|---|---|");
    for nc in 1..=2 {
        let (Ok(mut fast), Ok(mut generic)) = (
            Solver::new(model, SolverSettings::default_adversary(nc)),
            Solver::new(Generic(model), SolverSettings::default_adversary(nc)),
        ) else {
            continue;
        };
        let (mut tf, mut tg, mut same) = (Vec::new(), Vec::new(), true);
        for x in cold {
            fast.reset_warm_start();
            generic.reset_warm_start();
            let t = Instant::now();
            let vf = fast.solve(x, None).map(|r| r.value).unwrap_or(f64::NAN);
            tf.push(t.elapsed().as_secs_f64() * 1e6);
            let t = Instant::now();
            let vg = generic.solve(x, None).map(|r| r.value).unwrap_or(f64::NAN);
            tg.push(t.elapsed().as_secs_f64() * 1e6);
            same &= vf == vg;
        }
        for (name, times) in [
            ("generic (before)", &mut tg),
            ("unicycle fast path (after)", &mut tf),
        ] {
            times.sort_by(f64::total_cmp);
            println!(
                "| {nc} | {name} | {} | {:.0} | {:.0} | {same} |",
                times.len(),
                percentile(times, 0.5),
                percentile(times, 0.99)
            );
        }
    }
}

fn percentile(sorted: &[f64], q: f64) -> f64 {
    sorted[((sorted.len() - 1) as f64 * q).round() as usize]
}

fn main() {
    let quick = std::env::var("BENCH_QUICK").is_ok();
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
        "N_p = {}, δ = {:.5} s",
        model.prediction_steps(),
        model.params().delta
    );
    println!("| N_c | adversary | workload | solves | p50 µs | p99 µs | max µs | mean leaves | p50 steps | p99 steps |");
    println!("|---|---|---|---|---|---|---|---|---|---|");
    for nc in 1..=3 {
        for strong in [false, true] {
            let settings = if strong {
                SolverSettings::strong_adversary(nc)
            } else {
                SolverSettings::default_adversary(nc)
            };
            let name = if strong { "strong" } else { "default" };
            let Ok(mut solver) = Solver::new(model, settings) else {
                continue;
            };
            let strong_limit = if strong && nc == 3 { 10 } else { usize::MAX };
            // Cold.
            let mut times = Vec::new();
            let (mut leaves, mut steps) = (0u64, Vec::new());
            for x in cold.iter().take(strong_limit.min(cold.len())) {
                solver.reset_warm_start();
                let t = Instant::now();
                if let Ok(r) = solver.solve(x, None) {
                    leaves += r.counts.scenarios;
                    steps.push(r.counts.steps as f64);
                }
                times.push(t.elapsed().as_secs_f64() * 1e6);
            }
            report(nc, name, "cold", &mut times, leaves, &mut steps);
            // Closed loop.
            let mut times = Vec::new();
            let (mut leaves, mut steps) = (0u64, Vec::new());
            let spec = DisturbanceSpec::Random { seed: 7 };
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
                    times.push(t.elapsed().as_secs_f64() * 1e6);
                    leaves += r.counts.scenarios;
                    steps.push(r.counts.steps as f64);
                    let u = r.control;
                    let d = nalgebra::SVector::from([spec.value(k as u64, d_max)]);
                    x = model.step(&x, &u, &d, model.params().delta).state;
                }
            }
            report(nc, name, "loop", &mut times, leaves, &mut steps);
        }
    }
    compare_fast_path(model, &cold);
}

fn report(
    nc: usize,
    name: &str,
    workload: &str,
    times: &mut [f64],
    leaves: u64,
    steps: &mut [f64],
) {
    if times.is_empty() || steps.is_empty() {
        return;
    }
    times.sort_by(f64::total_cmp);
    steps.sort_by(f64::total_cmp);
    let n = times.len();
    println!(
        "| {nc} | {name} | {workload} | {n} | {:.0} | {:.0} | {:.0} | {:.0} | {:.0} | {:.0} |",
        percentile(times, 0.5),
        percentile(times, 0.99),
        times[n - 1],
        leaves as f64 / n as f64,
        percentile(steps, 0.5),
        percentile(steps, 0.99),
    );
}
