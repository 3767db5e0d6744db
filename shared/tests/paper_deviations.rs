//! Each defect of the printed Section VI formulas (docs/paper-deviations.md),
//! shown by a counterexample that fails under `Formulas::Literal` and holds
//! under `Formulas::Corrected`.

use nalgebra::SVector;
use shared::model::{k_aux, BangBangDesign, Model};
use shared::unicycle::{Formulas, Unicycle, UnicycleParams, UnicycleState};

fn model(formulas: Formulas) -> Unicycle {
    Unicycle::new(UnicycleParams::paper(formulas)).unwrap()
}

/// Closed loop under k_aux with constant `d`; the time Θ is reached, if it is
/// within `t_max` seconds.
fn kaux_time_to_target(model: &Unicycle, x0: UnicycleState, d: f64, t_max: f64) -> Option<f64> {
    let delta = model.params().delta;
    let mut x = x0;
    for k in 0..(t_max / delta).ceil() as usize {
        if model.in_target(&x) {
            return Some(k as f64 * delta);
        }
        let u = k_aux(model, &x);
        x = model.step(&x, &u, &SVector::from([d]), delta).state;
    }
    None
}

/// D1: in the first quadrant the printed φ1, φ2 lie in (π, 3π/2), above every
/// θ ∈ [−π, π): k_aux then turns anticlockwise for ever.
#[test]
fn d1_printed_aim_angles_make_kaux_spin_in_the_first_quadrant() {
    let x0 = Unicycle::state(0.5, 0.5, 0.0);
    assert_eq!(
        kaux_time_to_target(&model(Formulas::Literal), x0, 0.0, 20.0),
        None
    );
    let t = kaux_time_to_target(&model(Formulas::Corrected), x0, 0.0, 20.0);
    assert!(t.is_some_and(|t| t < 6.0), "{t:?}");
}

/// D1 (branch choice): for 0 ≤ x < ε0 the printed φ1 adds π to an angle that
/// already points at (ε0, 0), so its side of the cone points away.
#[test]
fn d1_printed_phi1_points_away_in_the_strip_next_to_the_y_axis() {
    let literal = UnicycleParams::paper(Formulas::Literal);
    let corrected = UnicycleParams::default();
    let (x, y) = (0.02, 0.6);
    let aim = (literal.eps0 - x, -y); // towards (ε0, 0)
    let towards = |heading: f64| heading.cos() * aim.0 + heading.sin() * aim.1;
    let literal_phi1 = shared::unicycle::geometry::phi1(&literal, x, y);
    let corrected_phi1 = shared::unicycle::geometry::phi1(&corrected, x, y);
    assert!(
        towards(literal_phi1) < 0.0,
        "literal φ1 = {literal_phi1} points away"
    );
    assert!(towards(corrected_phi1) > 0.0);
}

/// D1 (comparison across the wrap): near the positive x-axis the physical
/// cone straddles ±π. The printed φ1 exceeds π there, so a heading just past
/// −π that points into the cone fails `φ_m ≤ θ ≤ φ_M`; and merely wrapping
/// the printed angles before min/max turns the cone inside out.
#[test]
fn d1_cone_straddling_the_wrap_needs_comparisons_on_the_circle() {
    let (x, y) = (0.9, 0.01);
    let heading = -std::f64::consts::PI + 0.005; // points at the segment
    assert!(!model(Formulas::Literal)
        .cone(&Unicycle::state(x, y, 0.0))
        .contains(heading));
    let corrected = model(Formulas::Corrected).cone(&Unicycle::state(x, y, 0.0));
    assert!(corrected.contains(heading));
    assert!(
        corrected.width() < 0.1,
        "corrected width {}",
        corrected.width()
    );
    let literal = UnicycleParams::paper(Formulas::Literal);
    let a = shared::angle::wrap_to_pi(shared::unicycle::geometry::phi1(&literal, x, y));
    let b = shared::angle::wrap_to_pi(shared::unicycle::geometry::phi2(&literal, x, y));
    assert!(
        a.max(b) - a.min(b) > 6.0,
        "wrapped min/max spans nearly the whole circle"
    );
}

/// D2: the printed S is not invariant under k_aux inside the ε1-disk
/// (RSC5b). From (−0.11, 0) heading 0.3 rad — in the cone, aiming at a point
/// within ε0 of the origin — one forward interval ends inside the ε1-disk
/// with |θ| > ε2 and θ ≠ 0, which the printed S excludes.
#[test]
fn d2_printed_terminal_set_is_not_invariant_inside_the_eps1_disk() {
    for formulas in [Formulas::Literal, Formulas::Corrected] {
        let m = model(formulas);
        let x = Unicycle::state(-0.11, 0.0, 0.3);
        assert!(m.in_terminal_set(&x), "{formulas}: start must be in S");
        let u = k_aux(&m, &x);
        assert_eq!((u[0], u[1]), (1.0, 1.0), "k_aux moves forward in the cone");
        let next = m
            .step(&x, &u, &SVector::from([0.0]), m.params().delta)
            .state;
        assert!(next[0].hypot(next[1]) < m.params().eps1);
        let invariant = m.in_terminal_set(&next) || m.in_target(&next);
        assert_eq!(
            invariant,
            formulas == Formulas::Corrected,
            "{formulas}: next {next:?}"
        );
    }
}

/// D3: the printed δ bound uses asin(ε0/R), but the narrowest cone, at
/// ‖(x, y)‖ = R on an axis, is only atan(ε0/R) wide. With d = +d_max one
/// rotation step is wider than the cone, and a robot just outside it jumps
/// across, back and forth for ever.
#[test]
fn d3_printed_delta_lets_one_rotation_jump_over_the_cone_at_radius_r() {
    for formulas in [Formulas::Literal, Formulas::Corrected] {
        let m = model(formulas);
        // At (−R, 0) the cone is [0, atan(ε0/R)] in both versions.
        let x0 = Unicycle::state(-1.0, 0.0, -1e-5);
        let cone = m.cone(&x0);
        assert!((cone.width() - (0.04f64).atan()).abs() < 1e-12);
        let rotation = 2.0 * 1.2 * m.params().delta;
        assert_eq!(rotation > cone.width(), formulas == Formulas::Literal);
        let reached = kaux_time_to_target(&m, x0, 0.2, 20.0);
        assert_eq!(
            reached.is_some(),
            formulas == Formulas::Corrected,
            "{formulas}: {reached:?}"
        );
    }
}

/// D4: the printed S is not contained in X (RSC1): the cone condition also
/// holds outside the disk.
#[test]
fn d4_printed_terminal_set_extends_outside_the_state_constraint() {
    let outside = Unicycle::state(-1.5, 0.0, 0.0);
    assert!(model(Formulas::Literal).in_terminal_set(&outside));
    assert!(!model(Formulas::Corrected).in_terminal_set(&outside));
}
