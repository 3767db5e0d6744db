//! Why the double integrator's closed loops miss Lemma 4.4's decrease
//! (`sim`'s count: `V(t_{i+1}) > V(t_i) − ∫L`), measured.
//!
//! Lemma 4.4 holds for the exact value over every measurable `d`. The
//! solver's value is a max over a finite scenario set; the proof's
//! certificate, the shifted strategy `(Λ2…Λ_Nc, 0)`, only bounds
//! `V(t_{i+1})` if the scenarios seen from `t_{i+1}` continue scenarios
//! seen from `t_i`. A one-signal set `{d ≡ c}` under a plant that applies
//! `d ≡ c` is such a set, so there the design alone decides: any violation
//! would be a fault of `Θ`, `S`, `W`, `k_aux`, `δ` or `N_p` (or of the
//! prediction's `Θ` rule). The tests assert that it has none; the ignored
//! diagnostic prints how the count grows with richer sets.

use controller::solver::{Solver, SolverModel, SolverSettings};
use double_integrator::{DoubleIntegrator, DoubleIntegratorParams, DoubleIntegratorSystem};
use minmax_mpc::system::System;
use nalgebra::SVector;
use shared::disturbance::DisturbanceSpec;
use shared::model::{BangBangDesign, Control, Disturbance, Lambda, Model, State, StepOutcome};

fn model(delta: f64, prediction_steps: usize) -> DoubleIntegrator {
    DoubleIntegrator::new(DoubleIntegratorParams {
        delta,
        prediction_steps,
        ..DoubleIntegratorParams::default()
    })
    .unwrap()
}

/// What the closed loops of one configuration showed.
#[derive(Debug, Default)]
struct Tally {
    solves: u64,
    /// `V(t_{i+1}) > V(t_i) − ∫L` beyond `1e-9·max(V, 1)`: what `sim` counts.
    violations: u64,
    /// `V(t_{i+1}) > V(t_i)`: the value itself went up.
    rises: u64,
    /// Violations where the proof's candidate (the shifted strategy) is
    /// above `V(t_i) − ∫L` too: the scenario set, not the minimiser.
    candidate_too: u64,
    /// Violations at solves that kept the previous plan.
    kept: u64,
    /// Solves where the decrease rule's reference `B` rose.
    reference_rose: u64,
    /// Relative excesses `(V(t_{i+1}) − V(t_i) + ∫L) / V(t_i)`.
    excess: Vec<f64>,
    /// The largest absolute excess and where.
    worst: (f64, String),
    /// Violations at states of `S` (the rest are outside `S`).
    in_s: u64,
    runs: u64,
    reached: u64,
}

/// Closed loops from `starts` under `plant` with the solver `settings`
/// (`d` held per interval, as the simulator does), to `Θ` or 30 s.
fn tally<D: SolverModel<2, 1, 1> + Clone + Send + Sync + 'static>(
    m: &D,
    settings: SolverSettings,
    starts: &[State<2>],
    plant: DisturbanceSpec,
) -> Tally {
    let delta = m.sampling_interval();
    let mut solver = Solver::new(m.clone(), settings).unwrap();
    let d_max = m.disturbance_max()[0];
    let mut probe = solver.clone();
    let mut t = Tally::default();
    let max_steps = (30.0 / delta).ceil() as u64;
    for x0 in starts {
        solver.reset_warm_start();
        t.runs += 1;
        let mut x = *x0;
        let mut prev: Option<(f64, f64, f64, Vec<Lambda<1, 2>>)> = None;
        for k in 0..max_steps {
            if m.in_target(&x) {
                t.reached += 1;
                break;
            }
            let r = solver.solve(&x, None).unwrap().clone();
            t.solves += 1;
            if let Some((before, spent, reference, lambdas)) = &prev {
                let tolerance = 1e-9 * before.abs().max(1.0);
                t.reference_rose += u64::from(r.reference > reference + tolerance);
                t.rises += u64::from(r.value > before + tolerance);
                let bound = before - spent;
                if before.is_finite() && r.value > bound + tolerance {
                    t.violations += 1;
                    let mut shifted = lambdas[1..].to_vec();
                    shifted.push(Lambda::zero());
                    let candidate = probe.evaluate(&x, &shifted);
                    t.candidate_too += u64::from(candidate > bound + tolerance);
                    t.kept += u64::from(r.kept_plan);
                    t.in_s += u64::from(m.in_terminal_set(&x));
                    let excess = r.value - bound;
                    t.excess.push(excess / before);
                    if excess > t.worst.0 {
                        t.worst = (
                            excess,
                            format!(
                                "x = ({:.4}, {:.4}) V_prev {before:.5} ∫L {spent:.5} V {:.5} candidate {candidate:.5}",
                                x[0], x[1], r.value
                            ),
                        );
                    }
                }
            }
            let d = SVector::from([plant.value(k, d_max)]);
            let out = m.step(&x, &r.control, &d, delta);
            assert!(out.stayed_in_state_constraint, "left X from {x0:?}");
            prev = Some((r.value, out.running_cost, r.reference, r.lambdas.clone()));
            x = out.state;
        }
    }
    t
}

fn settings(nc: usize, branch: &[f64], tail: &[f64], blocks: usize) -> SolverSettings {
    SolverSettings {
        control_steps: nc,
        branch_levels: branch.to_vec(),
        tail_levels: tail.to_vec(),
        tail_blocks: blocks,
        ..SolverSettings::default()
    }
}

fn starts(m: &DoubleIntegrator) -> Vec<State<2>> {
    DoubleIntegratorSystem.x0_grid(m)
}

/// With the one-signal set `{d ≡ c}` and a plant applying `c`, the set is
/// shift-closed and the proof of Lemma 4.4 applies as written: `V` must
/// decrease by at least `∫L` at every interval of every run of the X0 grid,
/// for `c ∈ {−d_max, 0, d_max}` and `N_c = 1, 2`. A violation here would be
/// a design fault (RSC5a failing along the tail, `W` or `S` wrong, the
/// prediction's `Θ` rule), not the finite scenario set.
#[test]
fn with_a_shift_closed_scenario_set_v_decreases_by_the_running_cost() {
    let m = model(0.05, 60);
    for nc in [1, 2] {
        for level in [-1.0, 0.0, 1.0] {
            let plant = DisturbanceSpec::Const {
                value: level * m.params.d_max,
            };
            let t = tally(&m, settings(nc, &[level], &[level], 1), &starts(&m), plant);
            println!(
                "N_c = {nc}, set and plant d ≡ {level:+} d_max: {} solves, {} violations, worst {:.3e}",
                t.solves, t.violations, t.worst.0
            );
            assert_eq!(t.reached, t.runs, "N_c = {nc}, d ≡ {level} d_max");
            assert_eq!(
                t.violations, 0,
                "N_c = {nc}, d ≡ {level} d_max: {}",
                t.worst.1
            );
        }
    }
}

/// The double integrator with `W` scaled by `scale` (`S` unchanged): with
/// `scale < 1/κ` the decrease of RSC5a, `W(x⁺) − W(x) ≤ −∫L`, fails along
/// `k_aux` (`W = κ J` decreases by `κ ∫L` of the nominal trajectory).
#[derive(Debug, Clone, Copy)]
struct ScaledW {
    inner: DoubleIntegrator,
    scale: f64,
}

impl Model<2, 1, 1> for ScaledW {
    fn control_max(&self) -> Control<1> {
        self.inner.control_max()
    }
    fn disturbance_max(&self) -> Disturbance<1> {
        self.inner.disturbance_max()
    }
    fn dynamics(&self, x: &State<2>, u: &Control<1>, d: &Disturbance<1>) -> State<2> {
        self.inner.dynamics(x, u, d)
    }
    fn running_cost(&self, x: &State<2>, u: &Control<1>) -> f64 {
        self.inner.running_cost(x, u)
    }
    fn satisfies_state_constraint(&self, x: &State<2>) -> bool {
        self.inner.satisfies_state_constraint(x)
    }
    fn step(&self, x: &State<2>, u: &Control<1>, d: &Disturbance<1>, dt: f64) -> StepOutcome<2> {
        self.inner.step(x, u, d, dt)
    }
}

impl BangBangDesign<2, 1, 1> for ScaledW {
    fn in_target(&self, x: &State<2>) -> bool {
        self.inner.in_target(x)
    }
    fn in_terminal_set(&self, x: &State<2>) -> bool {
        self.inner.in_terminal_set(x)
    }
    fn terminal_cost(&self, x: &State<2>) -> f64 {
        self.scale * self.inner.terminal_cost(x)
    }
    fn sigma_aux(&self, x: &State<2>) -> Control<1> {
        self.inner.sigma_aux(x)
    }
    fn sampling_interval(&self) -> f64 {
        self.inner.sampling_interval()
    }
    fn prediction_steps(&self) -> usize {
        self.inner.prediction_steps()
    }
}

impl SolverModel<2, 1, 1> for ScaledW {}

/// The property above can fail: with `W = 0.25 κ J = 0.5 J` (RSC5a broken)
/// and a short horizon (`N_p = 10`, so the terminal cost matters), the same
/// shift-closed sets show violations — the check sees a design fault when
/// there is one.
#[test]
fn a_terminal_cost_that_breaks_rsc5a_breaks_the_decrease() {
    let inner = model(0.05, 10);
    for (scale, expect) in [(1.0, false), (0.25, true)] {
        let m = ScaledW { inner, scale };
        let mut found = 0;
        for level in [-1.0, 0.0, 1.0] {
            let plant = DisturbanceSpec::Const {
                value: level * inner.params.d_max,
            };
            let t = tally(
                &m,
                settings(1, &[level], &[level], 1),
                &starts(&inner),
                plant,
            );
            println!(
                "W × {scale}, N_p = 10, set and plant d ≡ {level:+} d_max: {} solves, {} violations, worst {:.3e} {}",
                t.solves, t.violations, t.worst.0, t.worst.1
            );
            found += t.violations;
        }
        assert_eq!(found > 0, expect, "W × {scale}: {found} violations");
    }
}

fn percentile(values: &mut [f64], q: f64) -> f64 {
    if values.is_empty() {
        return 0.0;
    }
    values.sort_by(f64::total_cmp);
    values[((values.len() - 1) as f64 * q).round() as usize]
}

/// The table of docs/your-own-system.md: violations of the decrease over
/// the X0 grid for scenario sets of growing richness, plant disturbances
/// none / ±d_max / random:7, and a smaller δ. Run with
/// `cargo test --release -p double_integrator --test value_decrease -- --ignored --nocapture`.
#[test]
#[ignore]
fn value_decrease_diagnostic() {
    let full = [-1.0, 0.0, 1.0];
    let pm = [-1.0, 1.0];
    type Case = (&'static str, f64, usize, SolverSettings);
    let mut cases: Vec<Case> = Vec::new();
    for nc in [1, 2] {
        cases.push(("nominal {0}", 0.05, 60, settings(nc, &[0.0], &[0.0], 1)));
        cases.push((
            "branch {-1,0,1}, tail 0",
            0.05,
            60,
            settings(nc, &full, &[0.0], 1),
        ));
        cases.push((
            "branch 0, tail ±1 const",
            0.05,
            60,
            settings(nc, &[0.0], &pm, 1),
        ));
        cases.push(("default", 0.05, 60, settings(nc, &full, &pm, 2)));
        cases.push((
            "default, rule off",
            0.05,
            60,
            SolverSettings {
                enforce_decrease: false,
                ..settings(nc, &full, &pm, 2)
            },
        ));
        cases.push(("strong", 0.05, 60, SolverSettings::strong_adversary(nc)));
        cases.push((
            "default, δ = 0.025",
            0.025,
            120,
            settings(nc, &full, &pm, 2),
        ));
    }
    let plants = [
        DisturbanceSpec::None,
        DisturbanceSpec::Const { value: 0.25 },
        DisturbanceSpec::Const { value: -0.25 },
        DisturbanceSpec::Random { seed: 7 },
    ];
    for (name, delta, np, s) in &cases {
        let m = model(*delta, *np);
        for plant in plants {
            let nc = s.control_steps;
            let mut t = tally(&m, s.clone(), &starts(&m), plant);
            let (p50, max) = (
                percentile(&mut t.excess, 0.5),
                percentile(&mut t.excess, 1.0),
            );
            println!(
                "| {nc} | {name} | {plant} | {} | {} | {} | {} | {} | {} | {:.1e} / {:.1e} | {:.2e} | {} | {}/{} | {}",
                t.solves, t.violations, t.rises, t.candidate_too, t.kept, t.in_s,
                p50, max, t.worst.0, t.reference_rose, t.reached, t.runs, t.worst.1
            );
        }
    }
}

/// `sim`'s summary says what its count is — intervals where `V` missed the
/// decrease by `∫L`, out of how many — with the number `--json` reports as
/// `value_increases` (before, it said "V rises", although the value itself
/// rose at few of them: 9 of 585 in the table's default `N_c = 2` row).
#[test]
fn the_sim_summary_names_the_decrease_it_counts_and_out_of_how_many() {
    const BIN: &str = env!("CARGO_BIN_EXE_double_integrator");
    let args = ["sim", "--policy", "mpc", "--nc", "2", "--x0=-1.5,0"];
    let run = |json: bool| {
        let mut command = std::process::Command::new(BIN);
        command.args(args);
        if json {
            command.arg("--json");
        }
        let output = command.output().expect("run sim");
        assert_eq!(output.status.code(), Some(0), "{output:?}");
        String::from_utf8(output.stdout).expect("UTF-8")
    };
    let report: serde_json::Value = serde_json::from_str(&run(true)).expect("JSON");
    let (missed, steps) = (
        report["value_increases"].as_u64().expect("value_increases"),
        report["steps"].as_u64().expect("steps"),
    );
    assert!(missed > 0, "{report}");
    let text = run(false);
    let expected = format!(
        "Lemma 4.4 decrease V(t+δ) ≤ V(t) − ∫L missed at {missed} of {} intervals",
        steps - 1
    );
    assert!(text.contains(&expected), "{text}");
    assert!(!text.contains("V rises"), "{text}");
}
