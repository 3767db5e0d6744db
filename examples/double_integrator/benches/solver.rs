//! Solve times of the double integrator (`cargo bench -p double_integrator
//! --bench solver`), beside the unicycle's in the same run as a baseline
//! (the machine is shared: compare rows of one run, not runs).
//!
//! Cold solves (warm start reset) from 200 fixed pseudo-random states of
//! `X`, `N_c = 1, 2, 3` × default/strong adversary; each solve's time is its
//! minimum over `BENCH_REPEATS` (default 3) repeats.

use controller::solver::{Solver, SolverModel, SolverSettings};
use double_integrator::{DoubleIntegrator, DoubleIntegratorParams};
use nalgebra::SVector;
use shared::disturbance::unit_interval;
use shared::model::State;
use shared::unicycle::{Unicycle, UnicycleParams};
use std::f64::consts::PI;
use std::time::Instant;

/// `(x1, x2)` as a state.
fn state(x1: f64, x2: f64) -> State<2> {
    SVector::from([x1, x2])
}

fn table<D, const N: usize, const M: usize, const P: usize>(
    name: &str,
    design: D,
    states: &[State<N>],
    repeats: usize,
) where
    D: SolverModel<N, M, P> + Clone + Send + Sync + 'static,
{
    for (adversary, make) in [
        (
            "default",
            SolverSettings::default_adversary as fn(usize) -> SolverSettings,
        ),
        ("strong", SolverSettings::strong_adversary),
    ] {
        for nc in 1..=3 {
            let Ok(mut solver) = Solver::new(design.clone(), make(nc)) else {
                continue;
            };
            let mut times = vec![f64::INFINITY; states.len()];
            let mut steps = 0u64;
            for _ in 0..repeats {
                steps = 0;
                for (i, x) in states.iter().enumerate() {
                    solver.reset_warm_start();
                    let start = Instant::now();
                    let result = solver.solve(x, None).map(|r| r.counts.steps).unwrap_or(0);
                    times[i] = times[i].min(start.elapsed().as_secs_f64() * 1e6);
                    steps += result;
                }
            }
            times.sort_by(f64::total_cmp);
            let at = |q: f64| times[((times.len() - 1) as f64 * q).round() as usize];
            let mean = times.iter().sum::<f64>() / times.len() as f64;
            println!(
                "| {name} | {nc} | {adversary} | {} | {:.0} | {:.0} | {:.0} | {:.0} |",
                states.len(),
                at(0.5),
                at(0.99),
                mean,
                steps as f64 / states.len() as f64
            );
        }
    }
}

fn main() {
    let repeats = std::env::var("BENCH_REPEATS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(3);
    let di = DoubleIntegrator::new(DoubleIntegratorParams::default())
        .expect("default parameters are valid");
    let p = di.params;
    let di_states: Vec<_> = (0..200u64)
        .map(|i| {
            let u = |k: u64| 2.0 * unit_interval(31, 2 * i + k) - 1.0;
            state(
                0.75 * p.position_limit * u(0),
                0.5 * p.velocity_limit * u(1),
            )
        })
        .collect();
    let unicycle = Unicycle::new(UnicycleParams::default()).expect("default parameters are valid");
    let uni_states: Vec<_> = (0..200u64)
        .map(|i| {
            let r = unit_interval(7, 3 * i).sqrt();
            let a = 2.0 * PI * unit_interval(7, 3 * i + 1);
            Unicycle::state(
                r * a.cos(),
                r * a.sin(),
                PI * (2.0 * unit_interval(7, 3 * i + 2) - 1.0),
            )
        })
        .collect();
    println!("| system | N_c | adversary | solves | p50 µs | p99 µs | mean µs | steps/solve |");
    println!("|---|---|---|---|---|---|---|---|");
    table::<_, 2, 1, 1>("double integrator (N_p = 60)", di, &di_states, repeats);
    table::<_, 3, 2, 1>("unicycle (N_p = 126)", unicycle, &uni_states, repeats);
}
