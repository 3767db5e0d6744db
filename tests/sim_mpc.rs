//! `sim --policy mpc` in the single-process closed loop (its
//! acceptance test): from the grid of `tests/sim_kaux.rs` (r = R included, all
//! headings) N_c = 1 and 2 reach Θ under none, const:±0.2 and random:7,
//! never leave X, never return V > V(0), and cost no more than k_aux on the
//! same run in the large majority of states.
//!
//! The default test runs every 4th grid state (73 of 292) to keep CI
//! (release, 2 cores) modest; `cargo test --release --test sim_mpc -- \
//! --ignored` runs the full grid.

mod x0_grid;

use controller::policy::{AdversaryKind, PolicyConfig, PolicyKind};
use minmax_mpc::sim::{simulate, SimReport};
use shared::disturbance::DisturbanceSpec;
use shared::unicycle::{Unicycle, UnicycleParams, UnicycleState};
use x0_grid::{disturbances, grid};

fn config(kind: PolicyKind, nc: usize) -> PolicyConfig {
    PolicyConfig {
        kind,
        control_steps: nc,
        adversary: AdversaryKind::Default,
        threads: 1,
    }
}

/// Runs MPC and k_aux from every state of `states`; asserts reach / stay
/// in X / V ≤ V(0); returns the cost ratios MPC / k_aux with their runs.
fn compare(
    nc: usize,
    states: &[UnicycleState],
) -> Vec<(f64, UnicycleState, DisturbanceSpec, SimReport)> {
    let model = Unicycle::new(UnicycleParams::default()).unwrap();
    let mut out = Vec::new();
    for x0 in states {
        for d in disturbances() {
            let mpc =
                simulate(model, *x0, config(PolicyKind::Mpc, nc), d, 10.0).expect("simulate mpc");
            let kaux =
                simulate(model, *x0, config(PolicyKind::Kaux, 1), d, 10.0).expect("simulate kaux");
            assert!(!mpc.left_x, "nc {nc}: left X from {x0:?} under {d}");
            assert!(
                mpc.reached,
                "nc {nc}: Θ not reached from {x0:?} under {d}: {mpc:?}"
            );
            assert_eq!(
                mpc.worse_than_kaux,
                Some(0),
                "nc {nc}: V > V(0) from {x0:?} under {d}"
            );
            assert!(mpc.max_radius <= model.params().radius);
            let ratio = if kaux.cost > 0.0 {
                mpc.cost / kaux.cost
            } else {
                1.0
            };
            out.push((ratio, *x0, d, mpc));
        }
    }
    out
}

fn summarise(nc: usize, runs: &mut [(f64, UnicycleState, DisturbanceSpec, SimReport)]) -> f64 {
    runs.sort_by(|a, b| a.0.total_cmp(&b.0));
    let n = runs.len();
    let not_worse = runs.iter().filter(|r| r.0 <= 1.0 + 1e-9).count();
    let q = |p: f64| runs[((n - 1) as f64 * p).round() as usize].0;
    let increases: u64 = runs.iter().map(|r| r.3.value_increases.unwrap_or(0)).sum();
    println!(
        "nc {nc}: {n} runs, cost MPC/k_aux min {:.3} p10 {:.3} p50 {:.3} p90 {:.3} max {:.3}; not worse in {not_worse}/{n} ({:.1}%); Lemma 4.4 violations {increases}",
        q(0.0),
        q(0.1),
        q(0.5),
        q(0.9),
        q(1.0),
        100.0 * not_worse as f64 / n as f64
    );
    for (ratio, x0, d, report) in runs.iter().rev().take_while(|r| r.0 > 1.0 + 1e-9).take(10) {
        println!(
            "  worse: ratio {ratio:.4} from ({:.3}, {:.3}, {:.3}) under {d}: cost {:.4}, V0 {:?}, V0(k_aux) {:?}",
            x0[0], x0[1], x0[2], report.cost, report.v0, report.v0_kaux
        );
    }
    not_worse as f64 / n as f64
}

fn subset() -> Vec<UnicycleState> {
    grid(&UnicycleParams::default())
        .into_iter()
        .step_by(4)
        .collect()
}

#[test]
fn mpc_nc1_reaches_target_from_the_grid_subset_and_mostly_beats_kaux() {
    let mut runs = compare(1, &subset());
    assert!(summarise(1, &mut runs) >= 0.75);
}

#[test]
fn mpc_nc2_reaches_target_from_the_grid_subset_and_mostly_beats_kaux() {
    let mut runs = compare(2, &subset());
    assert!(summarise(2, &mut runs) >= 0.75);
}

#[test]
fn mpc_enters_the_target_from_just_outside_it() {
    // Inside the ε1-disk with |θ| just above ε2: L > 0 here, and a predictor
    // that kept charging L inside Θ would prefer loitering outside.
    let model = Unicycle::new(UnicycleParams::default()).unwrap();
    for nc in [1, 2] {
        for x0 in [
            Unicycle::state(0.05, 0.0, 0.3),
            Unicycle::state(0.0, 0.11, -1.6),
        ] {
            let report = simulate(
                model,
                x0,
                config(PolicyKind::Mpc, nc),
                DisturbanceSpec::None,
                3.0,
            )
            .unwrap();
            assert!(report.reached, "nc {nc} from {x0:?}: {report:?}");
            assert!(report.t_reach_s.unwrap() < 1.5);
        }
    }
}

#[test]
#[ignore = "full 292-state grid × 4 disturbances × N_c = 1, 2 (several minutes in release)"]
fn mpc_reaches_target_from_the_full_grid() {
    let states = grid(&UnicycleParams::default());
    for nc in [1, 2] {
        let mut runs = compare(nc, &states);
        assert!(summarise(nc, &mut runs) >= 0.75);
    }
}
