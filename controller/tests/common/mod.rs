//! Independent reference implementations for the solver tests: a naive
//! evaluator of the scenario set (generic `Model::step`, `k^Λ` straight
//! from `shared`, no pruning, no fast paths) and seeded states of `X`.
#![allow(dead_code)]

use shared::disturbance::unit_interval;
use shared::model::{k_aux, k_lambda, BangBangDesign, Lambda, Model};
use shared::unicycle::{Unicycle, UnicycleParams, UnicycleState};
use std::f64::consts::PI;

pub fn model() -> Unicycle {
    Unicycle::new(UnicycleParams::default()).unwrap()
}

/// `count` states uniform in `X` (disk of radius R, all headings).
pub fn random_states(count: usize, seed: u64, radius: f64) -> Vec<UnicycleState> {
    (0..count as u64)
        .map(|i| {
            let r = radius * unit_interval(seed, 3 * i).sqrt();
            let a = 2.0 * PI * unit_interval(seed, 3 * i + 1);
            let th = PI * (2.0 * unit_interval(seed, 3 * i + 2) - 1.0);
            Unicycle::state(r * a.cos(), r * a.sin(), th)
        })
        .collect()
}

/// A scenario set with constant tail signals only: each tail signal is
/// `d ≡ level` over intervals `N_c+1..N_p`.
pub struct Scenarios {
    pub branch: Vec<f64>,
    pub tail: Vec<f64>,
    pub nc: usize,
}

/// Naive tail value from `x` (k_aux, every constant tail level).
pub fn leaf(model: &Unicycle, s: &Scenarios, x: &UnicycleState) -> f64 {
    let np = model.prediction_steps();
    let delta = model.params().delta;
    let mut worst = f64::NEG_INFINITY;
    for &d in &s.tail {
        let mut x = *x;
        let mut acc = 0.0;
        let mut stopped = false;
        for _ in s.nc..np {
            if model.in_target(&x) {
                stopped = true;
                break;
            }
            let u = k_aux(model, &x);
            let out = model.step(&x, &u, &nalgebra::SVector::from([d]), delta);
            if !out.stayed_in_state_constraint {
                return f64::INFINITY;
            }
            acc += out.running_cost;
            x = out.state;
        }
        let value = if stopped || model.in_target(&x) {
            acc
        } else if model.in_terminal_set(&x) {
            acc + model.terminal_cost(&x)
        } else {
            f64::INFINITY
        };
        worst = worst.max(value);
    }
    worst
}

/// One interval: `None` if X is left; `Some((next, cost, stopped))`.
pub fn interval(
    model: &Unicycle,
    x: &UnicycleState,
    u: &nalgebra::SVector<f64, 2>,
    d: f64,
) -> Option<(UnicycleState, f64)> {
    let out = model.step(x, u, &nalgebra::SVector::from([d]), model.params().delta);
    out.stayed_in_state_constraint
        .then_some((out.state, out.running_cost))
}

/// Naive value of a fixed strategy from stage `stage`.
pub fn strategy(
    model: &Unicycle,
    s: &Scenarios,
    lambdas: &[Lambda<2, 3>],
    stage: usize,
    x: &UnicycleState,
    acc: f64,
) -> f64 {
    if model.in_target(x) {
        return acc;
    }
    if stage == s.nc {
        return acc + leaf(model, s, x);
    }
    let u = k_lambda(model, &lambdas[stage], x);
    let mut worst = f64::NEG_INFINITY;
    for &d in &s.branch {
        let v = match interval(model, x, &u, d) {
            None => f64::INFINITY,
            Some((next, cost)) => strategy(model, s, lambdas, stage + 1, &next, acc + cost),
        };
        worst = worst.max(v);
    }
    worst
}

/// The bang–bang value with sign bits `c` (bit j → u_j = +1).
pub fn control(c: usize) -> nalgebra::SVector<f64, 2> {
    nalgebra::SVector::from([
        if c & 1 == 1 { 1.0 } else { -1.0 },
        if c & 2 == 2 { 1.0 } else { -1.0 },
    ])
}
