//! The parallel solver returns what the single-thread solver returns, bit
//! for bit: value, every `Λ`, the applied control, the status, the lower
//! bound, `V(0)` and the worst-case scenario, for `threads = 1, 2, 4`, on
//! cold solves over many states and along closed loops (warm start and
//! decrease rule on), for both adversaries and `N_c = 1..3`.

mod common;

use common::{model, random_states};
use controller::solver::settings::SettingsError;
use controller::solver::{SolveResult, Solver, SolverSettings, SolverSetupError};
use nalgebra::SVector;
use shared::model::{BangBangDesign, Model};
use shared::unicycle::UnicycleState;

/// Everything a caller sees of a result, as bits.
fn bits(r: &SolveResult<3, 2, 1>) -> Vec<u64> {
    let mut out = vec![
        r.value.to_bits(),
        r.value_kaux.to_bits(),
        r.optimum.to_bits(),
        r.reference.to_bits(),
        r.lower_bound.map_or(u64::MAX, f64::to_bits),
        r.kept_plan as u64,
        r.status.name().len() as u64,
        r.status.name().as_bytes()[0] as u64,
    ];
    for lambda in &r.lambdas {
        out.extend(lambda.offset.iter().map(|v| v.to_bits()));
        out.extend(lambda.gain.iter().map(|v| v.to_bits()));
    }
    out.extend(r.control.iter().map(|v| v.to_bits()));
    for (x, d) in r.predicted_states.iter().zip(&r.worst_disturbance) {
        out.extend(x.iter().chain(d.iter()).map(|v| v.to_bits()));
    }
    out
}

/// Results of cold solves from `states`, then of a closed loop from each of
/// the first `loops` states under alternating `±d_max`.
fn run(
    settings: &SolverSettings,
    threads: usize,
    states: &[UnicycleState],
    loops: usize,
) -> Vec<Vec<u64>> {
    let m = model();
    let d_max = m.params().d_max;
    let settings = SolverSettings {
        threads,
        ..settings.clone()
    };
    let mut solver = Solver::new(m, settings).unwrap();
    let mut out = Vec::new();
    for x in states {
        solver.reset_warm_start();
        out.push(bits(solver.solve(x, None).unwrap()));
    }
    for (i, x0) in states.iter().take(loops).enumerate() {
        solver.reset_warm_start();
        let mut x = *x0;
        for k in 0..40 {
            if m.in_target(&x) {
                break;
            }
            let r = solver.solve(&x, None).unwrap();
            out.push(bits(r));
            let sign = if (i + k) % 3 == 0 { -1.0 } else { 1.0 };
            let d = SVector::from([sign * d_max]);
            x = m.step(&x, &r.control, &d, m.params().delta).state;
        }
    }
    out
}

fn assert_same(settings: SolverSettings, states: usize, loops: usize) {
    let states = random_states(states, 23, 1.0);
    let one = run(&settings, 1, &states, loops);
    for threads in [2, 4] {
        let many = run(&settings, threads, &states, loops);
        assert_eq!(one.len(), many.len());
        for (i, (a, b)) in one.iter().zip(&many).enumerate() {
            assert_eq!(a, b, "threads = {threads}, solve {i}, {settings:?}");
        }
    }
}

#[test]
fn the_strong_adversary_gives_the_same_results_on_any_thread_count() {
    assert_same(SolverSettings::strong_adversary(1), 200, 2);
    assert_same(SolverSettings::strong_adversary(2), 200, 2);
}

/// The strong adversary searches the first controls in the order of a
/// nominal guess of the winner (so the budgets prune more); the result is
/// the natural order's bit for bit. On 60 cold states with `N_c = 2`, on 1
/// and 2 threads, both orders return the same bits; the guess order does
/// change the work (the step counts differ on some states), so the switch
/// is not a no-op.
#[test]
fn the_strong_adversarys_guess_order_gives_the_natural_orders_results() {
    let states = random_states(60, 41, 1.0);
    let guessed = SolverSettings::strong_adversary(2);
    assert!(!guessed.natural_order);
    let natural = SolverSettings {
        natural_order: true,
        ..guessed.clone()
    };
    let mut work_differs = 0;
    for threads in [1, 2] {
        let solvers = [&guessed, &natural].map(|settings| {
            let settings = SolverSettings {
                threads,
                ..settings.clone()
            };
            Solver::new(model(), settings).unwrap()
        });
        let [mut by_guess, mut in_order] = solvers;
        for (i, x) in states.iter().enumerate() {
            by_guess.reset_warm_start();
            in_order.reset_warm_start();
            let a = by_guess.solve(x, None).unwrap().clone();
            let b = in_order.solve(x, None).unwrap();
            assert_eq!(bits(&a), bits(b), "threads = {threads}, state {i} {x:?}");
            work_differs += usize::from(a.counts.steps != b.counts.steps);
        }
    }
    assert!(work_differs > 0, "the natural order did the same work");
}

#[test]
fn the_default_adversary_gives_the_same_results_on_any_thread_count() {
    assert_same(SolverSettings::default_adversary(1), 200, 3);
    assert_same(SolverSettings::default_adversary(2), 200, 3);
    assert_same(SolverSettings::default_adversary(3), 40, 2);
}

/// The budgets (branch and bound) never change a returned value: on 200
/// cold states, `V` equals the returned strategy evaluated afresh without
/// any budget (a new solver, so no cache entry of the solve is reused), and
/// for `N_c = 1` it equals the unpruned minimum over the `2^M` first
/// controls, each evaluated in full.
#[test]
fn pruned_values_equal_unpruned_evaluations_of_the_returned_and_every_first_control() {
    let m = model();
    let states = random_states(200, 29, 1.0);
    for settings in [
        SolverSettings::default_adversary(1),
        SolverSettings::default_adversary(2),
        SolverSettings::strong_adversary(1),
        SolverSettings::strong_adversary(2),
    ] {
        let nc = settings.control_steps;
        let mut solver = Solver::new(m, settings.clone()).unwrap();
        for (i, x) in states.iter().enumerate() {
            let x = m.normalize_state(x);
            solver.reset_warm_start();
            let r = solver.solve(&x, None).unwrap().clone();
            let mut fresh = Solver::new(m, settings.clone()).unwrap();
            let full = fresh.evaluate(&x, &r.lambdas);
            assert_eq!(
                r.value.to_bits(),
                full.to_bits(),
                "state {i} {x:?}, N_c = {nc}, {settings:?}: V {} but the strategy is worth {full}",
                r.value
            );
            if nc == 1 && !m.in_target(&x) && !r.kept_plan {
                let mut least = f64::INFINITY;
                for c in [[-1.0, -1.0], [1.0, -1.0], [-1.0, 1.0], [1.0, 1.0]] {
                    let lambda = first_control(&m, &x, c);
                    let mut fresh = Solver::new(m, settings.clone()).unwrap();
                    least = least.min(fresh.evaluate(&x, &[lambda]));
                }
                assert_eq!(
                    r.value.to_bits(),
                    least.min(r.value_kaux).to_bits(),
                    "state {i}: N_c = 1 optimum {} but the unpruned minimum is {least}",
                    r.value
                );
            }
        }
    }
}

/// Stage 2 is exact for the default adversary: on 200 cold states with
/// `N_c = 2`, `V` equals the minimum, over the `2^M` first controls and every
/// assignment of controls to the stage-1 branch nodes that one `Λ2`
/// realises (the same LP, margin and bound as the solver), of the strategy
/// evaluated afresh without any budget. The `k_aux` strategy (`Λ = 0`) is
/// one of them. An early budget hit that gave up the remaining nodes' first
/// values (`+∞`) lost such assignments and returned more.
#[test]
fn the_default_two_stage_value_is_the_minimum_over_all_realisable_assignments() {
    let m = model();
    let settings = SolverSettings::default_adversary(2);
    let controls = [[-1.0, -1.0], [1.0, -1.0], [-1.0, 1.0], [1.0, 1.0]];
    let (d_min, d_max) = (m.disturbance_min()[0], m.disturbance_max()[0]);
    let levels: Vec<f64> = settings
        .branch_levels
        .iter()
        .map(|&l| if l >= 0.0 { l * d_max } else { -l * d_min })
        .collect();
    let mut lp = controller::solver::lp::LpWorkspace::new(levels.len(), 3);
    let mut solver = Solver::new(m, settings.clone()).unwrap();
    let mut compared = 0;
    for (i, x) in random_states(200, 31, 1.0).iter().enumerate() {
        let x = m.normalize_state(x);
        solver.reset_warm_start();
        let r = solver.solve(&x, None).unwrap().clone();
        if m.in_target(&x) || r.kept_plan {
            continue;
        }
        compared += 1;
        let mut least = f64::INFINITY;
        for u in controls {
            let lambda1 = first_control(&m, &x, u);
            let u = SVector::from(u);
            let nodes: Vec<UnicycleState> = levels
                .iter()
                .map(|&d| m.step(&x, &u, &SVector::from([d]), m.params().delta))
                .filter(|out| out.stayed_in_state_constraint && !m.in_target(&out.state))
                .map(|out| out.state)
                .collect();
            for code in 0..controls.len().pow(nodes.len() as u32) {
                let wanted: Vec<usize> = (0..nodes.len()).map(|n| code >> (2 * n) & 3).collect();
                let Some(lambda2) = realise(&m, &mut lp, &settings, &nodes, &wanted) else {
                    continue;
                };
                let mut fresh = Solver::new(m, settings.clone()).unwrap();
                least = least.min(fresh.evaluate(&x, &[lambda1, lambda2]));
            }
        }
        assert_eq!(
            r.value.to_bits(),
            least.to_bits(),
            "state {i} {x:?}: V {} but the best realisable assignment is worth {least}",
            r.value
        );
    }
    assert!(compared >= 150, "only {compared} states compared");
}

/// A `Λ2` giving control `wanted[n]` (bit `j` = component `j` at its
/// maximum) at `nodes[n]`, by the solver's LP per component, verified.
fn realise(
    m: &shared::unicycle::Unicycle,
    lp: &mut controller::solver::lp::LpWorkspace,
    settings: &SolverSettings,
    nodes: &[UnicycleState],
    wanted: &[usize],
) -> Option<shared::model::Lambda<2, 3>> {
    let mut lambda = shared::model::Lambda::<2, 3>::zero();
    for j in 0..2 {
        let aux: Vec<f64> = nodes.iter().map(|x| m.sigma_aux(x)[j]).collect();
        let signs: Vec<f64> = wanted
            .iter()
            .map(|w| if w >> j & 1 == 1 { 1.0 } else { -1.0 })
            .collect();
        if aux
            .iter()
            .zip(&signs)
            .all(|(a, s)| (*a >= 0.0) == (*s > 0.0))
        {
            continue; // the zero row gives these signs
        }
        let (offset, gain) = lp.separating_row(
            nodes,
            &aux,
            &signs,
            settings.sign_margin,
            settings.lambda_bound,
        )?;
        lambda.offset[j] = offset;
        for i in 0..3 {
            lambda.gain[(j, i)] = gain[i];
        }
    }
    let reproduces = nodes.iter().zip(wanted).all(|(x, &w)| {
        let u = shared::model::k_lambda(m, &lambda, x);
        let bits = (u[0] > 0.0) as usize | ((u[1] > 0.0) as usize) << 1;
        bits == w
    });
    reproduces.then_some(lambda)
}

/// A `Λ1` whose bang–bang value at `x` is `u` (only `x` matters for `Λ1`).
fn first_control(
    m: &shared::unicycle::Unicycle,
    x: &UnicycleState,
    u: [f64; 2],
) -> shared::model::Lambda<2, 3> {
    let aux = m.sigma_aux(x);
    let mut lambda = shared::model::Lambda::<2, 3>::zero();
    for j in 0..2 {
        let want_max = u[j] > 0.0;
        if (aux[j] >= 0.0) != want_max {
            lambda.offset[j] = -aux[j] + if want_max { 1.0 } else { -1.0 };
        }
    }
    assert_eq!(shared::model::k_lambda(m, &lambda, x).as_slice(), &u);
    lambda
}

#[test]
#[ignore = "slow: strong N_c = 3 (about a minute on 2 cores)"]
fn the_strong_adversary_with_three_stages_gives_the_same_results() {
    assert_same(SolverSettings::strong_adversary(3), 6, 1);
}

#[test]
fn a_thread_count_outside_the_range_is_rejected_naming_the_field() {
    for threads in [0, 65] {
        let settings = SolverSettings {
            threads,
            ..SolverSettings::default()
        };
        let error = Solver::new(model(), settings).unwrap_err();
        assert_eq!(
            error,
            SolverSetupError::Settings(SettingsError::Threads(threads))
        );
        assert!(
            error.to_string().contains(&format!("threads = {threads}")),
            "{error}"
        );
    }
}

#[test]
fn a_cloned_parallel_solver_has_its_own_pool_and_the_same_results() {
    let m = model();
    let settings = SolverSettings {
        threads: 2,
        ..SolverSettings::strong_adversary(2)
    };
    let mut a = Solver::new(m, settings).unwrap();
    let mut b = a.clone();
    for x in random_states(4, 3, 1.0) {
        a.reset_warm_start();
        b.reset_warm_start();
        let ra = bits(a.solve(&x, None).unwrap());
        let rb = bits(b.solve(&x, None).unwrap());
        assert_eq!(ra, rb);
    }
    drop(a);
    // b's pool still runs after a's is gone.
    b.solve(&random_states(1, 8, 1.0)[0], None).unwrap();
}
