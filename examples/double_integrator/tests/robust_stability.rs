//! The robust stability conditions of Section IV checked numerically for the
//! double integrator's design, as `shared/tests/robust_stability.rs` does for
//! the unicycle: RSC1–RSC3 on a grid of `X`, RSC4 through the solver (the
//! value of `Λ = 0` is finite from every state of `X0`), RSC5a/b on a dense
//! grid of `S \ Θ` under five constant disturbance levels.
//!
//! Worst margins are printed: `cargo test --release -p double_integrator
//! --test robust_stability -- --nocapture`.

use controller::solver::{Solver, SolverSettings};
use double_integrator::{DoubleIntegrator, DoubleIntegratorParams, DoubleIntegratorSystem};
use minmax_mpc::system::System;
use nalgebra::SVector;
use shared::model::{k_aux, BangBangDesign, Model, State};

/// `(x1, x2)` as a state.
fn state(x1: f64, x2: f64) -> State<2> {
    SVector::from([x1, x2])
}

fn model() -> DoubleIntegrator {
    DoubleIntegrator::new(DoubleIntegratorParams::default()).unwrap()
}

/// A `k × k` grid over `X` (edges included).
fn grid_over_x(m: &DoubleIntegrator, k: usize) -> Vec<State<2>> {
    let p = m.params;
    let mut states = Vec::with_capacity(k * k);
    for i in 0..k {
        for j in 0..k {
            let f = |n: usize| -1.0 + 2.0 * n as f64 / (k - 1) as f64;
            states.push(state(f(i) * p.position_limit, f(j) * p.velocity_limit));
        }
    }
    states
}

fn levels(m: &DoubleIntegrator) -> [f64; 5] {
    let d = m.params.d_max;
    [-d, -0.5 * d, 0.0, 0.5 * d, d]
}

/// RSC5 from every state of `states` in `S \\ Θ`; returns how many were
/// checked.
fn check_rsc5(m: &DoubleIntegrator, states: Vec<State<2>>) -> usize {
    let states: Vec<State<2>> = states
        .into_iter()
        .filter(|x| m.in_terminal_set(x) && !m.in_target(x))
        .collect();
    let delta = m.sampling_interval();
    let mut worst = (f64::INFINITY, state(0.0, 0.0), 0.0);
    let mut failures = 0;
    for x in &states {
        let u = k_aux(m, x);
        for d in levels(m) {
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
    println!("RSC5a on {} states × 5 levels: worst margin {:.3e} at {:?} d = {}; RSC5b failures {failures}; w_S = {}", states.len(), worst.0, worst.1.as_slice(), worst.2, m.w_s);
    assert!(worst.0 >= -1e-12, "RSC5a violated");
    assert_eq!(failures, 0);
    states.len()
}

#[test]
fn rsc5a_and_rsc5b_hold_on_a_dense_grid_of_s_minus_theta() {
    let m = model();
    let checked = check_rsc5(&m, grid_over_x(&m, 301));
    assert!(checked > 20_000, "{checked} states of S \\ Θ");
}

/// Near `Θ` the sampling dominates (one interval moves the state by as much
/// as it is from `Θ`): a finer grid there, including the switching curve.
#[test]
fn rsc5_holds_on_a_fine_grid_around_the_target() {
    let m = model();
    let p = m.params;
    let mut states = Vec::new();
    for i in 0..=200 {
        for j in 0..=200 {
            let f = |n: usize| -1.0 + n as f64 / 100.0;
            states.push(state(
                4.0 * p.target_position * f(i),
                4.0 * p.target_velocity * f(j),
            ));
        }
    }
    // Exactly on the worst-case switching curve x1 = −x2|x2|/(2a).
    let a = p.u_max - p.d_max;
    for k in 0..=400 {
        let v = p.velocity_limit * (-1.0 + k as f64 / 200.0);
        states.push(state(-v * v.abs() / (2.0 * a), v));
    }
    let checked = check_rsc5(&m, states);
    assert!(checked > 30_000, "{checked}");
}

#[test]
fn rsc1_s_is_closed_contains_the_origin_lies_inside_x_and_kaux_is_admissible() {
    let m = model();
    let origin = state(0.0, 0.0);
    assert!(m.in_terminal_set(&origin) && m.in_target(&origin));
    let (umin, umax) = (m.control_min()[0], m.control_max()[0]);
    let mut in_s = 0;
    for x in grid_over_x(&m, 401) {
        if m.in_terminal_set(&x) {
            in_s += 1;
            // Strictly inside X: S = {W ≤ w_S} with w_S below W on ∂X.
            let p = m.params;
            assert!(
                x[0].abs() < p.position_limit && x[1].abs() < p.velocity_limit,
                "S touches ∂X at {x:?}"
            );
            let u = k_aux(&m, &x)[0];
            assert!(umin <= u && u <= umax);
        }
        // Θ ⊂ S: the design ends every prediction in S ∪ Θ either way, but
        // a target outside S would make RSC5b vacuous near it.
        if m.in_target(&x) {
            assert!(m.in_terminal_set(&x), "Θ ⊄ S at {x:?}");
        }
    }
    println!("RSC1: {in_s} of 160801 grid states of X are in S");
    assert!(in_s > 40_000);
}

#[test]
fn rsc2_running_cost_is_positive_outside_the_target_and_grows_without_bound() {
    let m = model();
    let zero = SVector::from([0.0]);
    assert_eq!(m.running_cost(&state(0.0, 0.0), &zero), 0.0);
    // M(x) = |x|² works: L(x, u) = |x|² for every u, > 0 off the origin,
    // which lies in Θ, and unbounded.
    for i in -50..=50 {
        for j in -50..=50 {
            let x = state(i as f64 * 0.5, j as f64 * 0.5);
            for u in [-1.0, 0.0, 1.0] {
                let l = m.running_cost(&x, &SVector::from([u]));
                assert_eq!(l, x.norm_squared());
                if !m.in_target(&x) {
                    assert!(l > 0.0);
                }
            }
        }
    }
}

/// `W ≥ 0`, and Lipschitz: the largest `|ΔW| / |Δx|` over random pairs at
/// distance `h` does not grow as `h` shrinks (a square-root singularity like
/// the minimum time's would grow 10× per 100× smaller `h`), also on the
/// switching curve and at the origin.
#[test]
fn rsc3_w_is_nonnegative_and_lipschitz_on_x() {
    let m = model();
    let p = m.params;
    let a = p.u_max - p.d_max;
    let unit = |k: u64| shared::disturbance::unit_interval(1414, k);
    let mut slopes = Vec::new();
    for h in [1e-2, 1e-4, 1e-6] {
        let mut worst: f64 = 0.0;
        for k in 0..20_000u64 {
            let base = match k % 3 {
                0 => state(
                    p.position_limit * (2.0 * unit(4 * k) - 1.0),
                    p.velocity_limit * (2.0 * unit(4 * k + 1) - 1.0),
                ),
                1 => {
                    let v = p.velocity_limit * (2.0 * unit(4 * k) - 1.0);
                    state(-v * v.abs() / (2.0 * a), v)
                }
                _ => state(
                    0.01 * (2.0 * unit(4 * k) - 1.0),
                    0.01 * (2.0 * unit(4 * k + 1) - 1.0),
                ),
            };
            let angle = std::f64::consts::TAU * unit(4 * k + 2);
            let other = base + SVector::from([h * angle.cos(), h * angle.sin()]);
            let w = m.terminal_cost(&base);
            assert!(w >= 0.0);
            worst = worst.max((w - m.terminal_cost(&other)).abs() / h);
        }
        slopes.push(worst);
    }
    println!("RSC3: largest |ΔW|/|Δx| at h = 1e-2, 1e-4, 1e-6: {slopes:?}");
    assert!(
        slopes[2] <= 1.05 * slopes[0] && slopes[1] <= 1.05 * slopes[0],
        "{slopes:?}"
    );
}

/// RSC4: every state of the X0 grid is in the playable set: the solver's
/// `Λ = 0` strategy (`k_aux` over the whole horizon) keeps `X` and ends in
/// `S ∪ Θ` under every scenario, so its value is finite.
#[test]
fn rsc4_every_initial_state_is_playable_with_kaux_alone() {
    let m = model();
    let mut solver = Solver::new(m, SolverSettings::default_adversary(1)).unwrap();
    let grid = DoubleIntegratorSystem.x0_grid(&m);
    let mut outside_s = 0;
    for x in &grid {
        let result = solver.solve(x, None).unwrap();
        assert!(
            result.value_kaux.is_finite(),
            "{x:?} is not playable with k_aux"
        );
        assert!(result.value <= result.value_kaux);
        outside_s += usize::from(!m.in_terminal_set(x));
    }
    assert!(grid.contains(&DoubleIntegratorSystem.default_x0(&m)));
    println!(
        "RSC4: {} states of X0, {outside_s} of them outside S",
        grid.len()
    );
}
