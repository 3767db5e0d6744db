//! Numerical verification of the robust stability conditions of Section IV
//! for the corrected unicycle design: RSC1, RSC3, RSC5a and RSC5b on a dense
//! grid of `S \ Θ` with `d ∈ {−d_max, 0, +d_max}`, `W` against `2 ∫ L` of the
//! nominal trajectory, and `T_p ≥ π / (2 (1 − d_max))`.
//!
//! The worst margins are printed (`cargo test -p shared --test
//! robust_stability -- --nocapture`).

use nalgebra::SVector;
use shared::angle::wrap_to_pi;
use shared::model::{k_aux, BangBangDesign, Model};
use shared::unicycle::{Unicycle, UnicycleParams, UnicycleState};
use std::f64::consts::PI;

fn model() -> Unicycle {
    Unicycle::new(UnicycleParams::default()).unwrap()
}

/// States of `S \ Θ`: on a polar grid of positions, headings in the cone
/// (both edges and interior) outside the ε1-disk, and headings with
/// |θ| > ε2 inside it.
fn terminal_set_grid(m: &Unicycle) -> Vec<UnicycleState> {
    let p = *m.params();
    let mut states = Vec::new();
    for ir in 1..=40 {
        let r = p.radius * ir as f64 / 40.0;
        for ia in 0..72 {
            let a = ia as f64 * 2.0 * PI / 72.0 + 1e-3;
            let (x, y) = (r * a.cos(), r * a.sin());
            if r > p.eps1 {
                let cone = m.cone(&Unicycle::state(x, y, 0.0));
                for k in 0..=8 {
                    let theta = cone.phi_min + cone.width() * k as f64 / 8.0;
                    states.push(Unicycle::state(x, y, theta));
                }
            } else {
                for k in 0..48 {
                    let theta = -PI + 2.0 * PI * k as f64 / 48.0;
                    states.push(Unicycle::state(x, y, theta));
                }
            }
        }
    }
    states
        .into_iter()
        .filter(|x| m.in_terminal_set(x) && !m.in_target(x))
        .collect()
}

#[test]
fn rsc5a_and_rsc5b_hold_on_a_dense_grid_of_s_minus_theta() {
    let m = model();
    let delta = m.params().delta;
    let states = terminal_set_grid(&m);
    assert!(states.len() > 10_000, "{} states", states.len());
    let mut worst_decrease_margin = f64::INFINITY;
    let mut worst_state = None;
    for x in &states {
        let u = k_aux(&m, x);
        for d in [-0.2, 0.0, 0.2] {
            let out = m.step(x, &u, &SVector::from([d]), delta);
            // RSC5a: W(x(t+δ)) − W(x_t) ≤ −∫ L.
            let margin = -out.running_cost - (m.terminal_cost(&out.state) - m.terminal_cost(x));
            if margin < worst_decrease_margin {
                worst_decrease_margin = margin;
                worst_state = Some((*x, d));
            }
            // RSC5b: x(t+δ) ∈ S ∪ Θ.
            assert!(
                m.in_terminal_set(&out.state) || m.in_target(&out.state),
                "RSC5b fails from {x:?} with d = {d}: {:?}",
                out.state
            );
            assert!(out.stayed_in_state_constraint);
        }
    }
    println!(
        "RSC5a on {} states × 3 disturbances: worst margin {worst_decrease_margin:.3e} at {worst_state:?}",
        states.len()
    );
    assert!(
        worst_decrease_margin >= -1e-12,
        "RSC5a violated: {worst_decrease_margin}"
    );
}

#[test]
fn rsc1_s_contains_the_origin_lies_in_x_and_kaux_is_admissible() {
    let m = model();
    for theta in [-PI, -1.0, 0.0, 2.0] {
        assert!(m.in_terminal_set(&Unicycle::state(0.0, 0.0, theta)));
    }
    let umin = m.control_min();
    let umax = m.control_max();
    for ix in -30..=30 {
        for iy in -30..=30 {
            for it in 0..16 {
                let x = Unicycle::state(
                    ix as f64 / 20.0,
                    iy as f64 / 20.0,
                    -PI + it as f64 * PI / 8.0,
                );
                if m.in_terminal_set(&x) {
                    assert!(m.satisfies_state_constraint(&x), "S ⊄ X at {x:?}");
                    let u = k_aux(&m, &x);
                    assert!((0..2).all(|j| umin[j] <= u[j] && u[j] <= umax[j]));
                }
            }
        }
    }
}

#[test]
fn rsc3_w_is_nonnegative_and_lipschitz_on_x() {
    let m = model();
    // |∇W| ≤ √((R² + π²)² + (π² + 2Rπ)²) on X.
    let r = m.params().radius;
    let lipschitz = ((r * r + PI * PI).powi(2) + (PI * PI + 2.0 * r * PI).powi(2)).sqrt();
    let mut worst_ratio: f64 = 0.0;
    let sample = |k: u64| {
        let u = |i: u64| shared::disturbance::unit_interval(99, 3 * k + i);
        let (rad, ang) = (r * u(0).sqrt(), 2.0 * PI * u(1));
        Unicycle::state(rad * ang.cos(), rad * ang.sin(), -PI + 2.0 * PI * u(2))
    };
    for k in 0..20_000 {
        let a = sample(k);
        let b = sample(k + 1_000_000);
        let wa = m.terminal_cost(&a);
        assert!(wa >= 0.0);
        // Distance with θ measured on the circle.
        let dist =
            ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + wrap_to_pi(a[2] - b[2]).powi(2))
                .sqrt();
        worst_ratio = worst_ratio.max((wa - m.terminal_cost(&b)).abs() / dist);
    }
    println!("RSC3: worst |ΔW|/|Δx| = {worst_ratio:.3} (bound {lipschitz:.3})");
    assert!(worst_ratio <= lipschitz);
}

/// `W(x) = 2 ∫₀^t̄ L` along the nominal trajectory (`d = 0`, `k_aux` with
/// `ε0 → 0`) from states heading at the origin. The nominal trajectory is
/// simulated with the sampled k_aux for tiny ε0, ε1, ε2 and δ.
#[test]
fn w_equals_twice_the_nominal_running_cost_from_states_heading_to_the_origin() {
    let params = UnicycleParams {
        eps0: 0.0005,
        eps1: 0.0015,
        eps2: 0.002,
        delta: 5e-5,
        ..UnicycleParams::default()
    };
    let m = Unicycle::new(params).unwrap();
    for (r, a, theta_offset) in [
        (1.0, 0.3, 0.0),
        (0.6, 2.0, 0.0),
        (0.3, -2.5, 0.0),
        (0.8, -0.7, 0.0),
    ] {
        let (x, y) = (r * f64::cos(a), r * f64::sin(a));
        let heading = (-y).atan2(-x) + theta_offset;
        let mut state = Unicycle::state(x, y, heading);
        let w = m.terminal_cost(&state);
        let mut cost = 0.0;
        for _ in 0..2_000_000 {
            if m.in_target(&state) {
                break;
            }
            let u = k_aux(&m, &state);
            let out = m.step(&state, &u, &SVector::from([0.0]), params.delta);
            cost += out.running_cost;
            state = out.state;
        }
        assert!(m.in_target(&state));
        let relative = (2.0 * cost - w).abs() / w;
        println!(
            "W = {w:.6}, 2∫L = {:.6}, relative error {relative:.2e}",
            2.0 * cost
        );
        assert!(relative < 5e-3, "W = {w}, 2∫L = {}", 2.0 * cost);
    }
}

#[test]
fn prediction_horizon_covers_the_worst_half_turn() {
    let m = model();
    let p = m.params();
    assert!(p.prediction_horizon >= PI / (2.0 * (1.0 - p.d_max)));
    // A half turn in the ε1-disk under d = −d_max ends in Θ within T_p.
    let mut x = Unicycle::state(0.0, 0.0, PI - 1e-9);
    let mut t = 0.0;
    while !m.in_target(&x) {
        let u = k_aux(&m, &x);
        x = m.step(&x, &u, &SVector::from([-p.d_max]), p.delta).state;
        t += p.delta;
        assert!(t <= p.prediction_horizon, "half turn takes longer than T_p");
    }
}
