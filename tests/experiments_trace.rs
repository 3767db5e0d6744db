//! The experiments' traced closed loop is the `sim` closed loop: for the same
//! inputs it reports exactly the numbers of `minmax_mpc::sim::simulate`, so
//! every table row is a `sim --json` result.

use controller::policy::{AdversaryKind, Policy, PolicyConfig, PolicyKind};
use minmax_mpc::closed_loop::run_traced;
use minmax_mpc::experiments::states;
use minmax_mpc::sim::{build_model, simulate, SimReport};
use shared::disturbance::DisturbanceSpec;
use shared::unicycle::Unicycle;

/// Solve times are wall-clock measurements and differ between two runs.
fn without_timing(mut report: SimReport) -> SimReport {
    report.solve_us = None;
    report
}

fn configs(model: Unicycle) -> Vec<PolicyConfig> {
    let mut configs = vec![PolicyConfig {
        kind: PolicyKind::Kaux,
        control_steps: 1,
        adversary: AdversaryKind::Default,
        threads: 1,
    }];
    let mpc = PolicyConfig {
        kind: PolicyKind::Mpc,
        control_steps: 1,
        adversary: AdversaryKind::Default,
        threads: 1,
    };
    if Policy::new(model, mpc).is_ok() {
        configs.push(mpc);
    }
    configs
}

#[test]
fn traced_loop_reports_exactly_what_simulate_reports() {
    let model = build_model("corrected", None).unwrap();
    let disturbances = [
        DisturbanceSpec::None,
        DisturbanceSpec::Const { value: 0.2 },
        DisturbanceSpec::Random { seed: 7 },
    ];
    for config in configs(model) {
        for state in states::QUICK.iter().filter_map(|n| states::by_name(n)) {
            for disturbance in disturbances {
                let x0 = Unicycle::state(state.x, state.y, state.theta);
                let expected = simulate(model, x0, config, disturbance, 8.0).unwrap();
                let trace = run_traced(model, x0, config, disturbance, 8.0).unwrap();
                assert_eq!(
                    without_timing(trace.report.clone()),
                    without_timing(expected),
                    "{:?} from {} under {disturbance}",
                    config.kind,
                    state.name
                );
                // The trace is consistent with its own summary.
                assert_eq!(trace.steps.len() as u64, trace.report.steps);
                assert_eq!(trace.x_final.to_vec(), trace.report.x_final);
                let cost: f64 = trace.steps.iter().map(|s| s.running_cost).sum();
                assert!((cost - trace.report.cost).abs() <= 1e-12 * cost.max(1.0));
                assert_eq!(trace.steps[0].x, [x0[0], x0[1], x0[2]]);
            }
        }
    }
}

#[test]
fn a_run_that_is_stopped_by_t_max_is_reported_as_not_reached() {
    let model = build_model("corrected", None).unwrap();
    let state = states::by_name("x-rim-facing-out").unwrap();
    let x0 = Unicycle::state(state.x, state.y, state.theta);
    let config = configs(model)[0];
    let trace = run_traced(model, x0, config, DisturbanceSpec::None, 0.5).unwrap();
    let expected = simulate(model, x0, config, DisturbanceSpec::None, 0.5).unwrap();
    assert!(!trace.report.reached);
    assert_eq!(trace.report, expected);
}
