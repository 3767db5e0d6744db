//! The closed forms against RK4 and against simulation, for all inputs.

use super::*;
use crate::design::nominal_cost_to_go;
use proptest::prelude::*;
use shared::integrate::rk4_step;

/// `(x1, x2)` as a state.
fn state(x1: f64, x2: f64) -> State<2> {
    SVector::from([x1, x2])
}

fn model() -> DoubleIntegrator {
    DoubleIntegrator::new(DoubleIntegratorParams::default()).unwrap()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    /// The closed-form step and `∫ L` equal a fine RK4 integration (the
    /// state is exact up to rounding; `x1²` has degree 4 in `t`, one more
    /// than RK4's quadrature is exact for, hence the cost's tolerance).
    #[test]
    fn closed_form_step_matches_rk4(
        x1 in -2.0f64..2.0, x2 in -1.5f64..1.5, u in -1.0f64..1.0,
        d in -0.25f64..0.25, dt in 0.001f64..0.2,
    ) {
        let m = model();
        let x = state(x1, x2);
        let exact = m.step(&x, &SVector::from([u]), &SVector::from([d]), dt);
        let reference = rk4_step(&m, &x, &SVector::from([u]), &SVector::from([d]), dt, 64);
        for i in 0..2 {
            prop_assert!((exact.state[i] - reference.state[i]).abs() < 1e-12);
        }
        prop_assert!((exact.running_cost - reference.running_cost).abs() < 1e-10 * reference.running_cost.max(1.0),
            "cost {} vs {}", exact.running_cost, reference.running_cost);
    }

    /// The X check is exact: it equals a check on 2000 points of the
    /// interval except where the path grazes ∂X within rounding.
    #[test]
    fn state_constraint_check_is_exact_along_the_interval(
        x1 in -2.0f64..2.0, x2 in -1.5f64..1.5, alpha in -1.25f64..1.25, dt in 0.01f64..1.0,
    ) {
        let m = model();
        let out = m.closed_form_step(&state(x1, x2), alpha, dt);
        let (mut inside, mut margin) = (true, f64::INFINITY);
        for k in 0..=2000 {
            let (p, v, _) = constant_acceleration(x1, x2, alpha, dt * k as f64 / 2000.0);
            let slack = (2.0 - p.abs()).min(1.5 - v.abs());
            inside &= slack >= 0.0;
            margin = margin.min(slack.abs());
        }
        // A sampled check can miss an excursion shorter than a sample.
        prop_assume!(margin > 1e-6);
        prop_assert_eq!(out.stayed_in_state_constraint, inside);
    }

    /// `J` is symmetric, non-negative, zero only at the origin.
    #[test]
    fn cost_to_go_is_symmetric_and_positive(x1 in -2.0f64..2.0, x2 in -1.5f64..1.5) {
        let j = nominal_cost_to_go(x1, x2, 0.75);
        prop_assert!(j > 0.0 || (x1 == 0.0 && x2 == 0.0));
        let mirrored = nominal_cost_to_go(-x1, -x2, 0.75);
        prop_assert!((j - mirrored).abs() <= 1e-12 * j.max(1.0));
    }

    /// k_aux is bang–bang outside Θ and 0 inside.
    #[test]
    fn k_aux_is_bang_bang(x1 in -2.0f64..2.0, x2 in -1.5f64..1.5) {
        let m = model();
        let x = state(x1, x2);
        let u = shared::model::k_aux(&m, &x)[0];
        if m.in_target(&x) { prop_assert_eq!(u, 0.0) } else { prop_assert!(u.abs() == 1.0) }
    }
}

/// `J` equals `∫ L` of the minimum-time trajectory for authority `a`,
/// simulated with a fine step (`σ = −s`, no disturbance).
#[test]
fn cost_to_go_equals_the_simulated_minimum_time_cost() {
    let a = 0.75;
    for (x1, x2) in [
        (-1.5f64, 0.0f64),
        (1.0, 0.5),
        (-0.3, -1.2),
        (0.8, -1.0),
        (0.0, 1.0),
    ] {
        let (mut p, mut v, mut cost): (f64, f64, f64) = (x1, x2, 0.0);
        let dt = 1e-5;
        for _ in 0..2_000_000 {
            if p.abs() < 1e-6 && v.abs() < 1e-5 {
                break;
            }
            let alpha = if p + v * v.abs() / (2.0 * a) <= 0.0 {
                a
            } else {
                -a
            };
            let (p1, v1, c) = constant_acceleration(p, v, alpha, dt);
            (p, v, cost) = (p1, v1, cost + c);
        }
        let j = nominal_cost_to_go(x1, x2, a);
        assert!(
            (cost - j).abs() < 1e-3 * j,
            "({x1}, {x2}): simulated {cost}, J = {j}"
        );
    }
}

/// An interval that turns around beyond ∂X is caught although both ends
/// are inside.
#[test]
fn an_excursion_inside_the_interval_leaves_x() {
    let m = model();
    let out = m.closed_form_step(&state(1.9, 0.5), -1.0, 1.0);
    assert!(m.satisfies_state_constraint(&out.state));
    assert!(!out.stayed_in_state_constraint);
}
