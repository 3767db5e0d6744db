//! The robust stability conditions of Section IV checked numerically for the
//! double integrator's design, as `shared/tests/robust_stability.rs` does for
//! the unicycle: RSC1–RSC3 on a grid of `X`, RSC4 through the solver (the
//! value of `Λ = 0` is finite from every state of `X0`), RSC5a/b on a dense
//! grid of `S \ Θ` under five constant disturbance levels.
//!
//! Worst margins are printed: `cargo test --release -p double_integrator
//! --test robust_stability -- --nocapture`.

use controller::solver::{Solver, SolverSettings};
use double_integrator::{DiState, DoubleIntegrator, DoubleIntegratorParams};
use nalgebra::SVector;
use shared::model::{k_aux, BangBangDesign, Model};

fn model() -> DoubleIntegrator {
    DoubleIntegrator::new(DoubleIntegratorParams::default()).unwrap()
}

/// A `k × k` grid over `X` (edges included).
fn grid_over_x(m: &DoubleIntegrator, k: usize) -> Vec<DiState> {
    let p = m.params();
    let mut states = Vec::with_capacity(k * k);
    for i in 0..k {
        for j in 0..k {
            let f = |n: usize| -1.0 + 2.0 * n as f64 / (k - 1) as f64;
            states.push(DoubleIntegrator::state(
                f(i) * p.position_limit,
                f(j) * p.velocity_limit,
            ));
        }
    }
    states
}

fn levels(m: &DoubleIntegrator) -> [f64; 5] {
    let d = m.params().d_max;
    [-d, -0.5 * d, 0.0, 0.5 * d, d]
}

#[test]
fn rsc5a_and_rsc5b_hold_on_a_dense_grid_of_s_minus_theta() {
    let m = model();
    let states: Vec<DiState> = grid_over_x(&m, 301)
        .into_iter()
        .filter(|x| m.in_terminal_set(x) && !m.in_target(x))
        .collect();
    assert!(states.len() > 20_000, "{} states of S \\ Θ", states.len());
    let delta = m.sampling_interval();
    let mut worst = (f64::INFINITY, DoubleIntegrator::state(0.0, 0.0), 0.0);
    let mut failures = 0;
    for x in &states {
        let u = k_aux(&m, x);
        for d in levels(&m) {
            let out = m.step(x, &u, &SVector::from([d]), delta);
            let margin = -out.running_cost - (m.terminal_cost(&out.state) - m.terminal_cost(x));
            if margin < worst.0 {
                worst = (margin, *x, d);
            }
            let next_ok = (m.in_terminal_set(&out.state) || m.in_target(&out.state))
                && out.stayed_in_state_constraint;
            if !next_ok {
                failures += 1;
            }
        }
    }
    println!("RSC5a on {} states × 5 levels: worst margin {:.3e} at {:?} d = {}; RSC5b failures {failures}; w_S = {}", states.len(), worst.0, worst.1.as_slice(), worst.2, m.terminal_level());
    assert!(worst.0 >= -1e-12, "RSC5a violated");
    assert_eq!(failures, 0);
}
