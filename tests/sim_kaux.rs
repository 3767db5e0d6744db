//! k_aux in the single-process closed loop (its acceptance test): from a grid
//! of at least 200 states covering X0 the corrected formulas reach Θ within
//! 6 s under every disturbance and never leave X; the literal formulas fail.

mod x0_grid;

use controller::policy::{AdversaryKind, PolicyConfig, PolicyKind};
use minmax_mpc::sim::{simulate, SimReport};
use shared::disturbance::DisturbanceSpec;
use shared::unicycle::{Formulas, Unicycle, UnicycleParams, UnicycleState};
use x0_grid::{disturbances, grid};

fn kaux() -> PolicyConfig {
    PolicyConfig {
        kind: PolicyKind::Kaux,
        control_steps: 1,
        adversary: AdversaryKind::Default,
        threads: 1,
    }
}

fn run(model: Unicycle, x0: UnicycleState, d: DisturbanceSpec, t_max: f64) -> SimReport {
    simulate(model, x0, kaux(), d, t_max).expect("simulate")
}

#[test]
fn corrected_kaux_reaches_target_from_every_grid_state_within_six_seconds() {
    let model = Unicycle::new(UnicycleParams::default()).unwrap();
    let states = grid(model.params());
    assert!(states.len() >= 200);
    let mut worst = (0.0, None);
    for x0 in &states {
        for d in disturbances() {
            let report = run(model, *x0, d, 6.0);
            assert!(!report.left_x, "left X from {x0:?} under {d}");
            assert!(
                report.reached,
                "not reached from {x0:?} under {d}: {report:?}"
            );
            let t = report.t_reach_s.unwrap();
            if t > worst.0 {
                worst = (t, Some((*x0, d)));
            }
        }
    }
    println!("worst time to Θ: {:.3} s from {:?}", worst.0, worst.1);
}

#[test]
fn literal_kaux_fails_from_some_grid_states() {
    let model = Unicycle::new(UnicycleParams::paper(Formulas::Literal)).unwrap();
    let states = grid(model.params());
    let failures = states
        .iter()
        .filter(|x0| !run(model, **x0, DisturbanceSpec::None, 6.0).reached)
        .count();
    println!("literal k_aux: {failures} of {} states fail", states.len());
    assert!(failures > 0);
}

#[test]
// The state is given to four decimals in the issue; keep it as given.
#[allow(clippy::approx_constant)]
fn kaux_from_the_documented_state_drives_straight_then_rotates() {
    // From (−0.7071, 0.7071, −0.7854) the heading points at the origin:
    // k_aux moves forward until within ε1, then only rotates.
    let model = Unicycle::new(UnicycleParams::default()).unwrap();
    let x0 = Unicycle::state(-0.7071, 0.7071, -0.7854);
    let report = run(model, x0, DisturbanceSpec::None, 6.0);
    let t = report.t_reach_s.unwrap();
    assert!((t - 0.73).abs() < 0.03, "t_reach = {t}");
    // Straight at speed 2 to r ≤ ε1, then rotation in place: the final
    // position lies on the original ray towards the origin.
    let (x, y, theta) = (report.x_final[0], report.x_final[1], report.x_final[2]);
    assert!((x + y).abs() < 1e-3, "({x}, {y}) off the ray");
    assert!(x.hypot(y) <= 0.1 && theta.abs() <= 0.25);
}
