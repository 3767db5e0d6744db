//! Closed forms against RK4, and k_aux behaviour.

use super::*;
use crate::model::k_aux;
use proptest::prelude::*;

fn model() -> Unicycle {
    Unicycle::new(UnicycleParams::default()).unwrap()
}

fn bang_bang_control() -> impl Strategy<Value = UnicycleControl> {
    prop_oneof![
        Just(SVector::from([1.0, 1.0])),
        Just(SVector::from([-1.0, -1.0])),
        Just(SVector::from([1.0, -1.0])),
        Just(SVector::from([-1.0, 1.0])),
        Just(SVector::from([0.0, 0.0])),
        (-1.0f64..1.0).prop_map(|v| SVector::from([v, v])),
        (-1.0f64..1.0).prop_map(|v| SVector::from([v, -v])),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    /// The closed-form step and ∫L equal a fine RK4 integration for every
    /// state, bang–bang control and constant disturbance.
    #[test]
    fn closed_form_matches_rk4(
        x in -1.0f64..1.0, y in -1.0f64..1.0, theta in -PI..PI,
        u in bang_bang_control(), d in -0.2f64..0.2, dt in 0.001f64..0.1,
    ) {
        let m = model();
        let x0 = Unicycle::state(x, y, theta);
        let exact = m.closed_form_step(&x0, &u, d, dt).unwrap();
        let reference = rk4_step(&m, &x0, &u, &SVector::from([d]), dt, 64);
        for i in 0..2 {
            prop_assert!((exact.state[i] - reference.state[i]).abs() < 1e-9);
        }
        prop_assert!(crate::angle::signed_difference(exact.state[2], reference.state[2]).abs() < 1e-9);
        prop_assert!((-PI..PI).contains(&exact.state[2]));
        // RK4 loses accuracy on the one sub-step where wrap(θ)² has its kink
        // at ±π; elsewhere both agree to RK4's truncation error.
        let rate = (1.0 + d) * (u[0] - u[1]);
        let crosses_wrap = (theta + rate * dt).abs() >= PI;
        let tolerance = if crosses_wrap { 1e-5 } else { 1e-9 };
        prop_assert!((exact.running_cost - reference.running_cost).abs() < tolerance,
            "cost {} vs {}", exact.running_cost, reference.running_cost);
        prop_assert_eq!(exact.stayed_in_state_constraint, reference.stayed_in_state_constraint);
    }

    /// k_aux always returns one of the five values of Section VI-A.
    #[test]
    fn k_aux_returns_a_bang_bang_value(x in -1.0f64..1.0, y in -1.0f64..1.0, theta in -PI..PI) {
        let m = model();
        let u = k_aux(&m, &Unicycle::state(x, y, theta));
        let allowed = [[0.0, 0.0], [1.0, 1.0], [1.0, -1.0], [-1.0, 1.0]];
        prop_assert!(allowed.iter().any(|a| a[0] == u[0] && a[1] == u[1]), "{u:?}");
    }
}

#[test]
fn rotation_cost_splits_at_the_wrap() {
    let m = model();
    let x0 = Unicycle::state(0.0, 0.0, PI - 0.01);
    let u = SVector::from([1.0, -1.0]);
    let out = m.closed_form_step(&x0, &u, 0.0, 0.01).unwrap();
    // θ runs from π − 0.01 to π + 0.01 ≡ −π + 0.01: θ² stays ≈ π².
    assert!((out.state[2] - (-PI + 0.01)).abs() < 1e-12);
    let reference = rk4_step(&m, &x0, &u, &SVector::from([0.0]), 0.01, 256);
    assert!((out.running_cost - reference.running_cost).abs() < 1e-9);
    assert!((out.running_cost - PI * PI * 0.01).abs() < 1e-3);
}

#[test]
fn non_bang_bang_control_falls_back_to_rk4() {
    let m = model();
    let x0 = Unicycle::state(0.3, 0.2, 0.5);
    let u = SVector::from([1.0, 0.2]);
    assert!(m.closed_form_step(&x0, &u, 0.1, 0.01).is_none());
    let out = m.step(&x0, &u, &SVector::from([0.1]), 0.01);
    assert!(out.state[0] > 0.3);
}

#[test]
fn straight_motion_out_of_the_disk_is_flagged() {
    let m = model();
    let x0 = Unicycle::state(0.99, 0.0, 0.0);
    let out = m
        .closed_form_step(&x0, &SVector::from([1.0, 1.0]), 0.2, 0.016)
        .unwrap();
    assert!(!out.stayed_in_state_constraint);
}
