//! Properties of the min–max solver that would break if it were wrong:
//! never above `V(0)`, equal to brute force over the same scenario set,
//! `Λ` that really produce the value, `Infeasible` when every choice leaves
//! `X`, typed errors, and no allocation across solves.

mod common;

use common::{control, interval, model, random_states, strategy, Scenarios};
use controller::policy::{AdversaryKind, Policy, PolicyConfig, PolicyKind};
use controller::solver::lp::LpWorkspace;
use controller::solver::WithoutFastPath;
use controller::solver::{
    SolveError, SolveStatus, Solver, SolverModel, SolverSettings, SolverSetupError,
};
use nalgebra::SVector;
use shared::model::{k_lambda, BangBangDesign, Control, Disturbance, Model, State};
use shared::unicycle::UnicycleState;
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

/// Counts the heap allocations of the current thread (tests run in
/// parallel threads, so a global count would mix them up).
struct CountingAllocator;

thread_local! {
    static ALLOCATIONS: Cell<u64> = const { Cell::new(0) };
}

fn count_allocation() {
    let _ = ALLOCATIONS.try_with(|count| count.set(count.get() + 1));
}

fn allocations() -> u64 {
    ALLOCATIONS.with(Cell::get)
}

// SAFETY: forwards every call to the system allocator unchanged.
unsafe impl GlobalAlloc for CountingAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count_allocation();
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count_allocation();
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static ALLOCATOR: CountingAllocator = CountingAllocator;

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
        SolverSettings {
            threads: 2,
            ..SolverSettings::strong_adversary(2)
        },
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
fn policy_decisions_allocate_nothing_after_construction() {
    let m = model();
    let d_max = m.params().d_max;
    for (control_steps, adversary, threads) in [
        (1, AdversaryKind::Strong, 1),
        (2, AdversaryKind::Default, 1),
        (3, AdversaryKind::Default, 1),
        // The pool's batches allocate nothing either (on the deciding thread).
        (1, AdversaryKind::Strong, 2),
        (2, AdversaryKind::Default, 2),
    ] {
        let config = PolicyConfig {
            kind: PolicyKind::Mpc,
            control_steps,
            adversary,
            threads,
        };
        let before = allocations();
        let mut policy = Policy::new(m, config).unwrap();
        assert!(allocations() > before, "the counter sees the workspace");
        let mut decisions = 0;
        for (i, x0) in random_states(4, 17, 1.0).into_iter().enumerate() {
            let mut x = x0;
            let d = SVector::from([if i % 2 == 0 { d_max } else { -d_max }]);
            for _ in 0..if control_steps == 1 { 20 } else { 60 } {
                if m.in_target(&x) {
                    break;
                }
                let before = allocations();
                let decision = policy.decide(&x).unwrap();
                assert_eq!(allocations(), before, "N_c = {control_steps}, x = {x:?}");
                decisions += 1;
                x = m.step(&x, &decision.control, &d, m.params().delta).state;
            }
        }
        assert!(decisions > 20, "{decisions}");
    }
}

/// The unicycle kernel against the generic `k_aux` interval on whole
/// solves: identical values, controls and `Λ`, bit for bit.
#[test]
fn the_unicycle_kernel_gives_the_generic_solver_result_bit_for_bit() {
    let m = model();
    for nc in 1..=3 {
        let settings = SolverSettings::default_adversary(nc);
        let mut fast = Solver::new(m, settings.clone()).unwrap();
        let mut generic = Solver::new(WithoutFastPath(m), settings).unwrap();
        for x in random_states(if nc == 3 { 15 } else { 60 }, 23, 1.0) {
            let a = fast.solve(&x, None).unwrap().clone();
            let b = generic.solve(&x, None).unwrap().clone();
            assert_eq!(
                a.value.to_bits(),
                b.value.to_bits(),
                "N_c = {nc}, x = {x:?}"
            );
            assert_eq!(a.value_kaux.to_bits(), b.value_kaux.to_bits());
            assert_eq!((a.control, &a.lambdas), (b.control, &b.lambdas));
            assert_eq!(a.counts.steps, b.counts.steps);
        }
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

/// Diagnostic for `value_increases` (docs/solver.md §7): closed loops under
/// `d ≡ 0` with scenario sets of growing richness, counting the intervals
/// where `V(t_{i+1}) > V(t_i) − ∫L` and splitting each increase into the
/// part the shifted strategy `(Λ2…Λ_Nc, 0)` already shows (the scenario
/// set / tail) and the part the decrease rule adds. Run with
/// `cargo test -p controller --release --test solver_properties -- --ignored --nocapture value_increase`.
#[test]
#[ignore]
fn value_increase_diagnostic() {
    let m = model();
    let delta = m.params().delta;
    let starts = random_states(60, 21, 1.0);
    let zero = SVector::from([0.0]);
    type Case = (&'static str, Vec<f64>, Vec<f64>, usize, bool);
    let cases: Vec<Case> = vec![
        ("nominal only", vec![0.0], vec![0.0], 1, false),
        ("nominal only, rule on", vec![0.0], vec![0.0], 1, true),
        (
            "branch ±1,0; tail 0",
            vec![-1.0, 0.0, 1.0],
            vec![0.0],
            1,
            false,
        ),
        (
            "branch 0; tail ±1 x1 block",
            vec![0.0],
            vec![-1.0, 1.0],
            1,
            false,
        ),
        (
            "default, rule off",
            vec![-1.0, 0.0, 1.0],
            vec![-1.0, 1.0],
            2,
            false,
        ),
        ("default", vec![-1.0, 0.0, 1.0], vec![-1.0, 1.0], 2, true),
    ];
    for nc in [1, 2] {
        for (name, branch, tail, blocks, rule) in &cases {
            let settings = SolverSettings {
                control_steps: nc,
                branch_levels: branch.clone(),
                tail_levels: tail.clone(),
                tail_blocks: *blocks,
                enforce_decrease: *rule,
                ..SolverSettings::default()
            };
            let mut solver = Solver::new(m, settings).unwrap();
            let mut probe = solver.clone();
            let (mut solves, mut increases, mut shifted_too, mut kept) = (0, 0, 0, 0);
            let mut reference_increases = 0;
            let (mut worst, mut worst_at) = (0.0f64, String::new());
            for x0 in &starts {
                solver.reset_warm_start();
                let mut x = *x0;
                let mut prev: Option<(f64, f64, Vec<shared::model::Lambda<2, 3>>)> = None;
                let mut prev_reference = f64::INFINITY;
                for _ in 0..400 {
                    if m.in_target(&x) {
                        break;
                    }
                    let r = solver.solve(&x, None).unwrap().clone();
                    solves += 1;
                    if let Some((before, spent, lambdas)) = &prev {
                        let tolerance = 1e-9 * prev_reference.abs().max(1.0);
                        if *rule && r.reference > prev_reference + tolerance {
                            reference_increases += 1;
                        }
                        let bound = before - spent;
                        if before.is_finite() && r.value > bound + 1e-9 * before.abs().max(1.0) {
                            increases += 1;
                            let mut shifted: Vec<_> = lambdas[1..].to_vec();
                            shifted.push(shared::model::Lambda::zero());
                            let s = probe.evaluate(&x, &shifted);
                            if s > bound + 1e-9 * before.abs().max(1.0) {
                                shifted_too += 1;
                            }
                            kept += r.kept_plan as u64;
                            let excess = (r.value - bound) / before.abs().max(1e-12);
                            if excess > worst {
                                worst = excess;
                                worst_at = format!(
                                    "x={:.4?} V_prev={before:.6} ∫L={spent:.6} V={:.6} shifted={s:.6} kept={}",
                                    x.as_slice(),
                                    r.value,
                                    r.kept_plan
                                );
                            }
                        }
                    }
                    let out = m.step(&x, &r.control, &zero, delta);
                    prev = Some((r.value, out.running_cost, r.lambdas.clone()));
                    prev_reference = r.reference;
                    x = out.state;
                }
            }
            println!(
                "N_c={nc} {name:32} solves {solves:5} increases {increases:4} (shifted strategy also above: {shifted_too}, kept plan: {kept}; B rose: {reference_increases}) worst relative excess {worst:.2e} {worst_at}"
            );
        }
    }
}
