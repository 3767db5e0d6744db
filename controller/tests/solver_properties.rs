//! Properties of the min–max solver that would break if it were wrong:
//! never above `V(0)`, equal to brute force over the same scenario set,
//! `Λ` that really produce the value, `Infeasible` when every choice leaves
//! `X`, typed errors, and no allocation across solves.

mod common;

use common::{control, interval, model, random_states, strategy, Scenarios};
use controller::solver::lp::LpWorkspace;
use controller::solver::{
    SolveError, SolveStatus, Solver, SolverModel, SolverSettings, SolverSetupError,
};
use nalgebra::SVector;
use shared::model::{k_lambda, BangBangDesign, Control, Disturbance, Model, State};
use shared::unicycle::UnicycleState;

/// The solver settings matching [`Scenarios`]: constant tail signals.
fn constant_tail(nc: usize) -> (SolverSettings, Scenarios) {
    let settings = SolverSettings {
        control_steps: nc,
        branch_levels: vec![-1.0, 0.0, 1.0],
        tail_levels: vec![-1.0, 0.0, 1.0],
        tail_blocks: 1,
        local_search_segments: 0,
        ..SolverSettings::default()
    };
    let d = model().params().d_max;
    let scenarios = Scenarios {
        branch: vec![-d, 0.0, d],
        tail: vec![-d, 0.0, d],
        nc,
    };
    (settings, scenarios)
}

fn close(a: f64, b: f64) -> bool {
    a == b || (a - b).abs() <= 1e-9 * a.abs().max(1.0)
}

#[test]
fn value_never_exceeds_kaux_on_1000_states_for_nc_1_2_3() {
    let m = model();
    for nc in 1..=3 {
        let mut solver = Solver::new(m, SolverSettings::default_adversary(nc)).unwrap();
        let mut infeasible = 0;
        for x in random_states(1000, 100 + nc as u64, 1.0) {
            solver.reset_warm_start();
            let r = solver.solve(&x, None).unwrap();
            assert!(
                r.value <= r.value_kaux,
                "nc {nc} x {x:?}: {} > {}",
                r.value,
                r.value_kaux
            );
            assert_eq!(r.control, k_lambda(&m, &r.lambdas[0], &x));
            if let Some(lb) = r.lower_bound {
                assert!(
                    lb <= r.value * (1.0 + 1e-12) + 1e-12,
                    "lower bound {lb} above {}",
                    r.value
                );
            }
            infeasible += usize::from(r.status == SolveStatus::Infeasible);
        }
        assert_eq!(infeasible, 0, "nc {nc}: every state of X is playable");
    }
}

/// Realisable per the same rule as the solver: the zero row when `k_aux`
/// already gives the sign, else the LP.
fn realisable(
    m: &shared::unicycle::Unicycle,
    lp: &mut LpWorkspace,
    states: &[UnicycleState],
    controls: &[usize],
) -> bool {
    (0..2).all(|j| {
        let aux: Vec<f64> = states.iter().map(|x| m.sigma_aux(x)[j]).collect();
        let signs: Vec<f64> = controls
            .iter()
            .map(|c| if c >> j & 1 == 1 { 1.0 } else { -1.0 })
            .collect();
        aux.iter()
            .zip(&signs)
            .all(|(a, s)| (*a >= 0.0) == (*s > 0.0))
            || lp.separating_row(states, &aux, &signs, 1e-7, 1e4).is_some()
    })
}

fn brute_force(m: &shared::unicycle::Unicycle, s: &Scenarios, x: &UnicycleState) -> f64 {
    let mut lp = LpWorkspace::new(16, 3);
    let mut best = f64::INFINITY;
    for u1 in 0..4 {
        let mut branches = Vec::new();
        let mut feasible = true;
        for &d in &s.branch {
            match interval(m, x, &control(u1), d) {
                None => feasible = false,
                Some(b) => branches.push(b),
            }
        }
        if !feasible {
            continue;
        }
        if s.nc == 1 {
            let v = branches
                .iter()
                .map(|(x1, c1)| strategy(m, s, &[], 1, x1, *c1))
                .fold(f64::NEG_INFINITY, f64::max);
            best = best.min(v);
            continue;
        }
        // Q(b, u2) for every branch and control.
        let q: Vec<Vec<f64>> = branches
            .iter()
            .map(|(x1, c1)| {
                (0..4)
                    .map(|u2| {
                        s.branch
                            .iter()
                            .map(|&d| match interval(m, x1, &control(u2), d) {
                                None => f64::INFINITY,
                                Some((x2, c2)) => strategy(m, s, &[], 2, &x2, c1 + c2),
                            })
                            .fold(f64::NEG_INFINITY, f64::max)
                    })
                    .collect()
            })
            .collect();
        let active: Vec<usize> = (0..branches.len())
            .filter(|&b| !m.in_target(&branches[b].0))
            .collect();
        let fixed = (0..branches.len())
            .filter(|b| !active.contains(b))
            .map(|b| branches[b].1)
            .fold(f64::NEG_INFINITY, f64::max);
        for code in 0..4usize.pow(active.len() as u32) {
            let controls: Vec<usize> = (0..active.len()).map(|i| code >> (2 * i) & 3).collect();
            let states: Vec<UnicycleState> = active.iter().map(|&b| branches[b].0).collect();
            let value = active
                .iter()
                .zip(&controls)
                .map(|(&b, &c)| q[b][c])
                .fold(fixed, f64::max);
            if value < best && realisable(m, &mut lp, &states, &controls) {
                best = value;
            }
        }
    }
    best
}

#[test]
fn nc1_and_nc2_equal_brute_force_and_returned_lambda_reproduces_the_value() {
    let m = model();
    for nc in 1..=2 {
        let (settings, scenarios) = constant_tail(nc);
        let mut solver = Solver::new(m, settings).unwrap();
        let mut improved = 0;
        for x in random_states(if nc == 1 { 60 } else { 40 }, 7 + nc as u64, 1.0) {
            solver.reset_warm_start();
            let r = solver.solve(&x, None).unwrap().clone();
            let brute = brute_force(&m, &scenarios, &x);
            assert!(
                close(r.value, brute),
                "nc {nc} x {x:?}: solver {} brute {brute}",
                r.value
            );
            assert_eq!(r.status, SolveStatus::Optimal);
            // The returned Λ, evaluated naively, give the returned value ...
            let naive = strategy(&m, &scenarios, &r.lambdas, 0, &x, 0.0);
            assert!(
                close(naive, r.value),
                "nc {nc}: Λ evaluate to {naive}, solver says {}",
                r.value
            );
            // ... and k_aux, evaluated naively, gives V(0).
            let zero = vec![shared::model::Lambda::zero(); nc];
            assert!(close(
                strategy(&m, &scenarios, &zero, 0, &x, 0.0),
                r.value_kaux
            ));
            // Every branch node's control is the one Λ gives there.
            assert_eq!(r.branch_nodes.len(), if nc == 1 { 1 } else { 4 });
            for node in &r.branch_nodes {
                assert_eq!(
                    node.control,
                    k_lambda(&m, &r.lambdas[node.stage], &node.state)
                );
            }
            improved += usize::from(r.value < r.value_kaux);
        }
        println!("nc {nc}: strictly better than k_aux on {improved} states");
        assert!(improved > 0);
    }
}

#[test]
fn lp_agrees_with_random_lambdas_on_realisable_patterns() {
    // Every sign pattern a random Λ row produces at a few branch states must
    // be declared realisable; unrealisable answers must have no random
    // witness.
    let m = model();
    let mut lp = LpWorkspace::new(16, 3);
    let states = random_states(5, 3, 1.0);
    let mut seen = std::collections::HashSet::new();
    for i in 0..20_000u64 {
        let r = |k: u64| 4.0 * (2.0 * shared::disturbance::unit_interval(99, 4 * i + k) - 1.0);
        let row = [r(0), r(1), r(2), r(3)];
        let pattern: Vec<bool> = states
            .iter()
            .map(|x| {
                m.sigma_aux(x)[0] + row[0] + row[1] * x[0] + row[2] * x[1] + row[3] * x[2] >= 1e-6
            })
            .collect();
        seen.insert(pattern);
    }
    let mut realisable_count = 0;
    for code in 0..32usize {
        let pattern: Vec<bool> = (0..5).map(|i| code >> i & 1 == 1).collect();
        let aux: Vec<f64> = states.iter().map(|x| m.sigma_aux(x)[0]).collect();
        let signs: Vec<f64> = pattern
            .iter()
            .map(|&p| if p { 1.0 } else { -1.0 })
            .collect();
        let found = lp.separating_row(&states, &aux, &signs, 1e-7, 1e4);
        if let Some((o, g)) = found {
            realisable_count += 1;
            for (x, s) in states.iter().zip(&signs) {
                assert!(s * (m.sigma_aux(x)[0] + o + g.dot(x)) > 0.0);
            }
        }
        assert!(
            found.is_some() || !seen.contains(&pattern),
            "{pattern:?} has a random witness"
        );
    }
    // Five points cannot be shattered by affine half-spaces of ℝ³ (VC
    // dimension 4): some patterns are unrealisable, and the LP finds at
    // least every pattern the random rows produced.
    println!(
        "realisable patterns: LP {realisable_count}, random rows {}",
        seen.len()
    );
    assert!(realisable_count >= seen.len() && realisable_count < 32);
}

#[test]
fn collinear_branch_states_make_some_nc2_assignments_unrealisable() {
    // Straight motion under d ∈ {−d, 0, +d}: the three branch states lie on
    // one line, so "+ − +" for a component is not realisable.
    let m = model();
    let x = shared::unicycle::Unicycle::state(-0.6, 0.2, 0.3);
    let branches: Vec<UnicycleState> = [-0.2, 0.0, 0.2]
        .iter()
        .map(|&d| interval(&m, &x, &control(3), d).unwrap().0)
        .collect();
    let mut lp = LpWorkspace::new(8, 3);
    assert!(
        !realisable(&m, &mut lp, &branches, &[3, 0, 3])
            || !realisable(&m, &mut lp, &branches, &[0, 3, 0])
    );
}

/// `ẋ = 2 + u + d` on `X = [−1, 1]`: from `x = 0.99` every control leaves X.
#[derive(Debug, Clone, Copy)]
struct Drift;

impl Model<1, 1, 1> for Drift {
    fn control_min(&self) -> Control<1> {
        SVector::from([-1.0])
    }
    fn control_max(&self) -> Control<1> {
        SVector::from([1.0])
    }
    fn disturbance_min(&self) -> Disturbance<1> {
        SVector::from([-0.2])
    }
    fn disturbance_max(&self) -> Disturbance<1> {
        SVector::from([0.2])
    }
    fn dynamics(&self, _x: &State<1>, u: &Control<1>, d: &Disturbance<1>) -> State<1> {
        SVector::from([2.0 + u[0] + d[0]])
    }
    fn running_cost(&self, x: &State<1>, _u: &Control<1>) -> f64 {
        x[0] * x[0]
    }
    fn satisfies_state_constraint(&self, x: &State<1>) -> bool {
        x[0].abs() <= 1.0
    }
}

impl BangBangDesign<1, 1, 1> for Drift {
    fn in_target(&self, x: &State<1>) -> bool {
        x[0].abs() <= 0.01
    }
    fn in_terminal_set(&self, _x: &State<1>) -> bool {
        true
    }
    fn terminal_cost(&self, _x: &State<1>) -> f64 {
        0.0
    }
    fn sigma_aux(&self, x: &State<1>) -> Control<1> {
        SVector::from([-x[0]])
    }
    fn sampling_interval(&self) -> f64 {
        0.05
    }
    fn prediction_steps(&self) -> usize {
        10
    }
}

impl SolverModel<1, 1, 1> for Drift {}

#[test]
fn a_state_from_which_every_choice_leaves_x_is_infeasible() {
    for nc in 1..=3 {
        let mut solver = Solver::new(Drift, SolverSettings::default_adversary(nc)).unwrap();
        let r = solver.solve(&SVector::from([0.99]), None).unwrap();
        assert_eq!(r.status, SolveStatus::Infeasible);
        assert_eq!(r.value, f64::INFINITY);
        assert_eq!(r.value_kaux, f64::INFINITY);
    }
}

#[test]
fn bad_inputs_are_typed_errors() {
    let m = model();
    let mut solver = Solver::new(m, SolverSettings::default_adversary(2)).unwrap();
    assert!(matches!(
        solver.solve(&SVector::from([f64::NAN, 0.0, 0.0]), None),
        Err(SolveError::NonFiniteState { index: 0, .. })
    ));
    assert!(matches!(
        solver.solve(&SVector::from([0.9, 0.9, 0.0]), None),
        Err(SolveError::OutsideStateConstraint { .. })
    ));
    let np = m.prediction_steps();
    for nc in [0, np + 1] {
        let error = Solver::new(m, SolverSettings::default_adversary(nc)).unwrap_err();
        assert!(matches!(error, SolverSetupError::Settings(_)), "{error}");
        assert!(
            error.to_string().contains(&format!("control_steps = {nc}")),
            "{error}"
        );
    }
    let bad = SolverSettings {
        branch_levels: vec![2.0],
        ..SolverSettings::default()
    };
    assert!(Solver::new(m, bad)
        .unwrap_err()
        .to_string()
        .contains("branch_levels"));
}

#[test]
fn repeated_solves_leave_every_capacity_unchanged() {
    let m = model();
    for settings in [
        SolverSettings::default_adversary(3),
        SolverSettings::strong_adversary(2),
    ] {
        let mut solver = Solver::new(m, settings).unwrap();
        let before = solver.capacity();
        for x in random_states(15, 5, 1.0) {
            solver.solve(&x, None).unwrap();
        }
        assert_eq!(solver.capacity(), before);
    }
}

#[test]
fn an_expired_deadline_still_returns_at_most_v0() {
    let m = model();
    let mut solver = Solver::new(m, SolverSettings::default_adversary(3)).unwrap();
    for x in random_states(20, 8, 1.0) {
        let r = solver.solve(&x, Some(std::time::Instant::now())).unwrap();
        assert!(r.value <= r.value_kaux);
        assert!(
            matches!(
                r.status,
                SolveStatus::DeadlineReached | SolveStatus::Optimal
            ),
            "{:?}",
            r.status
        );
        assert_eq!(r.control, k_lambda(&m, &r.lambdas[0], &x));
    }
}

#[test]
fn the_strong_adversary_finds_at_least_the_default_worst_case() {
    // The default scenario set is a subset of the strong one, so the same
    // strategy can only cost more under the strong adversary.
    let m = model();
    let mut default = Solver::new(m, SolverSettings::default_adversary(2)).unwrap();
    let mut strong = Solver::new(m, SolverSettings::strong_adversary(2)).unwrap();
    let mut ratios = Vec::new();
    for x in random_states(10, 21, 1.0) {
        default.reset_warm_start();
        let r = default.solve(&x, None).unwrap().clone();
        let under_strong = strong.evaluate(&x, &r.lambdas);
        assert!(
            under_strong >= r.value * (1.0 - 1e-12),
            "{under_strong} < {}",
            r.value
        );
        ratios.push(under_strong / r.value);
    }
    println!("strong / default worst case of the default strategy: {ratios:?}");
}

#[test]
fn the_worst_case_trajectory_starts_at_x_and_stays_in_x() {
    let m = model();
    let mut solver = Solver::new(m, SolverSettings::default_adversary(2)).unwrap();
    for x in random_states(20, 4, 1.0) {
        let r = solver.solve(&x, None).unwrap();
        assert_eq!(r.predicted_states[0], x);
        assert_eq!(r.predicted_states.len(), r.worst_disturbance.len() + 1);
        assert!(r
            .predicted_states
            .iter()
            .all(|s| m.satisfies_state_constraint(s)));
        let last = r.predicted_states.last().unwrap();
        assert!(m.in_target(last) || m.in_terminal_set(last));
        let json = serde_json::to_string(r).unwrap();
        assert!(json.contains("\"status\""));
    }
}
