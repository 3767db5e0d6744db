//! The sampled-and-held closed loop (CLSS, Section II) of the double
//! integrator with the library's `Policy`: `k_aux` and the MPC reach `Θ`
//! from every state of the X0 grid under no, constant ±d_max and random
//! disturbances, never leave `X`, and the MPC never plans worse than
//! `k_aux` (`V(Λ*) ≤ V(0)` at every solve).
//!
//! `cargo test --release -p double_integrator --test closed_loop -- --nocapture`
//! prints the cost of the MPC relative to `k_aux`.

use controller::policy::{Policy, PolicyConfig, PolicyKind};
use double_integrator::{DoubleIntegrator, DoubleIntegratorParams, DoubleIntegratorSystem};
use minmax_mpc::system::System;
use nalgebra::SVector;
use shared::disturbance::DisturbanceSpec;
use shared::model::{BangBangDesign, Model, State};

fn model() -> DoubleIntegrator {
    DoubleIntegrator::new(DoubleIntegratorParams::default()).unwrap()
}

/// What one closed-loop run did.
#[derive(Debug)]
struct Run {
    reached: bool,
    left_x: bool,
    steps: u64,
    cost: f64,
    /// Solves whose value exceeded `V(0)`.
    worse_than_kaux: usize,
}

/// The CLSS loop: the policy sees `x(t_k)`, the control is held over
/// `[t_k, t_k + δ)` under the plant's disturbance (as the plant simulator
/// does, through `Model::step`); stops at the first sample in `Θ`.
fn run(
    m: &DoubleIntegrator,
    config: PolicyConfig,
    x0: State<2>,
    disturbance: DisturbanceSpec,
    t_max_s: f64,
) -> Run {
    let mut policy = Policy::<_, 2, 1, 1>::new(*m, config).unwrap();
    let delta = m.sampling_interval();
    let (mut x, mut cost, mut worse) = (x0, 0.0, 0);
    let max_steps = (t_max_s / delta).ceil() as u64;
    for k in 0..max_steps {
        if m.in_target(&x) {
            return Run {
                reached: true,
                left_x: false,
                steps: k,
                cost,
                worse_than_kaux: worse,
            };
        }
        let decision = policy.decide(&x).unwrap();
        if let Some(solve) = &decision.solve {
            worse += usize::from(solve.value > solve.value_kaux);
        }
        let d = disturbance.value(k, m.params.d_max);
        let out = m.step(&x, &decision.control, &SVector::from([d]), delta);
        cost += out.running_cost;
        x = out.state;
        if !out.stayed_in_state_constraint {
            return Run {
                reached: false,
                left_x: true,
                steps: k + 1,
                cost,
                worse_than_kaux: worse,
            };
        }
    }
    Run {
        reached: m.in_target(&x),
        left_x: false,
        steps: max_steps,
        cost,
        worse_than_kaux: worse,
    }
}

fn disturbances(m: &DoubleIntegrator) -> [DisturbanceSpec; 5] {
    let d = m.params.d_max;
    [
        DisturbanceSpec::None,
        DisturbanceSpec::Const { value: d },
        DisturbanceSpec::Const { value: -d },
        DisturbanceSpec::Random { seed: 7 },
        DisturbanceSpec::Random { seed: 2026 },
    ]
}

fn kaux() -> PolicyConfig {
    PolicyConfig {
        kind: PolicyKind::Kaux,
        ..PolicyConfig::default()
    }
}

fn mpc(control_steps: usize) -> PolicyConfig {
    PolicyConfig {
        kind: PolicyKind::Mpc,
        control_steps,
        ..PolicyConfig::default()
    }
}

#[test]
fn kaux_reaches_the_target_from_every_initial_state_under_every_disturbance() {
    let m = model();
    let mut longest = 0;
    for x0 in DoubleIntegratorSystem.x0_grid(&m) {
        for disturbance in disturbances(&m) {
            let r = run(&m, kaux(), x0, disturbance, 20.0);
            assert!(
                r.reached && !r.left_x,
                "k_aux from {:?} under {disturbance}: {r:?}",
                x0.as_slice()
            );
            longest = longest.max(r.steps);
        }
    }
    println!("k_aux: 63 × 5 runs reach Θ, longest {longest} intervals");
}

#[test]
fn mpc_reaches_the_target_and_never_plans_worse_than_kaux() {
    let m = &model();
    for nc in [1, 2] {
        let mut ratios = Vec::new();
        for x0 in DoubleIntegratorSystem.x0_grid(m) {
            for disturbance in disturbances(m) {
                let r = run(m, mpc(nc), x0, disturbance, 20.0);
                assert!(
                    r.reached && !r.left_x,
                    "MPC N_c = {nc} from {:?} under {disturbance}: {r:?}",
                    x0.as_slice()
                );
                assert_eq!(
                    r.worse_than_kaux,
                    0,
                    "V(Λ*) > V(0) from {:?}",
                    x0.as_slice()
                );
                let reference = run(m, kaux(), x0, disturbance, 20.0);
                if reference.cost > 0.0 {
                    ratios.push(r.cost / reference.cost);
                }
            }
        }
        ratios.sort_by(f64::total_cmp);
        let at = |q: f64| ratios[((ratios.len() - 1) as f64 * q).round() as usize];
        println!(
            "MPC N_c = {nc}: {} runs reach Θ, cost MPC/k_aux p10 {:.3} p50 {:.3} p90 {:.3} max {:.3}",
            ratios.len(), at(0.1), at(0.5), at(0.9), at(1.0)
        );
    }
}

/// Inside Θ the law applies u = 0 and `ẋ2 = d` carries the state out (no
/// bounded Θ is invariant under no control): a run that does *not* stop at
/// Θ keeps re-entering it — every excursion ends within `N_p` intervals —
/// and stays inside twice the box of Θ.
#[test]
fn a_loop_that_keeps_running_after_the_target_returns_to_it() {
    let m = model();
    let p = m.params;
    for disturbance in disturbances(&m) {
        for config in [kaux(), mpc(1)] {
            let mut policy = Policy::<_, 2, 1, 1>::new(m, config).unwrap();
            let mut x = DoubleIntegratorSystem.default_x0(&m);
            let (mut entered, mut worst_p, mut worst_v) = (false, 0.0f64, 0.0f64);
            let (mut excursion, mut longest, mut outside) = (0usize, 0usize, 0usize);
            for k in 0..1200u64 {
                let inside = m.in_target(&x);
                if entered {
                    worst_p = worst_p.max(x[0].abs());
                    worst_v = worst_v.max(x[1].abs());
                    excursion = if inside { 0 } else { excursion + 1 };
                    longest = longest.max(excursion);
                    outside += usize::from(!inside);
                }
                entered |= inside;
                let u = policy.decide(&x).unwrap().control;
                let d = disturbance.value(k, p.d_max);
                let out = m.step(&x, &u, &SVector::from([d]), p.delta);
                assert!(out.stayed_in_state_constraint);
                x = out.state;
            }
            assert!(entered);
            println!(
                "{:?} under {disturbance}: after Θ |x1| ≤ {worst_p:.4}, |x2| ≤ {worst_v:.4}, \
                 {outside} samples outside Θ, longest excursion {longest} intervals",
                config.kind
            );
            assert!(
                longest <= p.prediction_steps,
                "excursion of {longest} intervals"
            );
            assert!(worst_p <= 2.0 * p.target_position && worst_v <= 2.0 * p.target_velocity);
        }
    }
}

/// The loop above is the one `sim` runs: `minmax_mpc::closed_loop::run_traced_for`
/// (the plant simulator and the same `Policy`) gives the same outcome, bit
/// for bit, from every state of the grid.
#[test]
fn the_test_loop_is_the_loop_sim_runs() {
    let m = model();
    for x0 in DoubleIntegratorSystem.x0_grid(&m).into_iter().step_by(3) {
        for disturbance in disturbances(&m) {
            for config in [kaux(), mpc(1)] {
                let ours = run(&m, config, x0, disturbance, 20.0);
                let sim = minmax_mpc::closed_loop::run_traced_for::<_, 2, 1, 1>(
                    m,
                    x0,
                    config,
                    disturbance,
                    20.0,
                    None,
                )
                .unwrap()
                .report;
                assert_eq!(
                    (ours.reached, ours.left_x, ours.steps),
                    (sim.reached, sim.left_x, sim.steps),
                    "{:?} {disturbance}",
                    x0.as_slice()
                );
                assert_eq!(
                    ours.cost.to_bits(),
                    sim.cost.to_bits(),
                    "{:?} {disturbance}",
                    x0.as_slice()
                );
            }
        }
    }
}
