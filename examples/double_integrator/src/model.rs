//! The double integrator `ẋ1 = x2, ẋ2 = u + d` on the library's model
//! interface (Section II): `U`, `D`, `X`, `L` and the exact step. `Θ`,
//! `X` and `X0` are boxes ([`BoxSet`]).
//!
//! The step is exact: over an interval `u + d` is a constant acceleration,
//! so `x` is a polynomial in `t`, `∫ L` a polynomial in `δ`, and `|x1|`
//! along the interval peaks at an end or where `x2 = 0`.

use crate::params::DoubleIntegratorParams;
use minmax_mpc::system::{BoxSet, ParamInvalid};
use nalgebra::SVector;
use shared::model::{BangBangDesign, Control, Disturbance, Model, State, StepOutcome};

/// Constant acceleration `α` for `t` from `(p, v)`: the end state and
/// `∫₀ᵗ (x1² + x2²) ds`, in closed form.
pub fn constant_acceleration(p: f64, v: f64, alpha: f64, t: f64) -> (f64, f64, f64) {
    let (t2, t3) = (t * t, t * t * t);
    let (t4, t5) = (t3 * t, t3 * t2);
    let position = p * p * t
        + p * v * t2
        + (v * v + p * alpha) * t3 / 3.0
        + v * alpha * t4 / 4.0
        + alpha * alpha * t5 / 20.0;
    let velocity = v * v * t + v * alpha * t2 + alpha * alpha * t3 / 3.0;
    let cost = position + velocity;
    (p + v * t + 0.5 * alpha * t2, v + alpha * t, cost)
}

/// The double integrator with bounded disturbance and its bang–bang design.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DoubleIntegrator {
    /// The validated parameters.
    pub params: DoubleIntegratorParams,
    /// `a = u_max − d_max`, the acceleration the control is sure of.
    pub a: f64,
    /// `X = {|x1| ≤ position_limit, |x2| ≤ velocity_limit}`.
    pub x: BoxSet<2>,
    /// `Θ = {|x1| ≤ target_position, |x2| ≤ target_velocity}`.
    pub theta: BoxSet<2>,
    /// `X0`, the initial states the design is claimed for: ¾ of `X`'s
    /// position range, ½ of its speed range.
    pub x0: BoxSet<2>,
    /// `w_S`: `S = {x ∈ X : W(x) ≤ w_S}`, 0.99 × the least `W` on `∂X`.
    pub w_s: f64,
}

impl DoubleIntegrator {
    /// Validates `params` and builds the model (including `w_S`).
    pub fn new(params: DoubleIntegratorParams) -> Result<Self, ParamInvalid> {
        params.validate()?;
        let (p, v) = (params.position_limit, params.velocity_limit);
        let mut m = Self {
            params,
            a: params.u_max - params.d_max,
            x: BoxSet::symmetric([p, v]),
            theta: BoxSet::symmetric([params.target_position, params.target_velocity]),
            x0: BoxSet::symmetric([0.75 * p, 0.5 * v]),
            w_s: f64::INFINITY,
        };
        m.w_s = 0.99 * m.x.least_on_boundary(4001, |x| m.terminal_cost(x));
        Ok(m)
    }

    /// The exact step under a constant acceleration `u + d`: `|x2|` is
    /// linear in `t` (its ends decide), `x1` a parabola (its ends, and its
    /// vertex if `x2` changes sign inside the interval).
    pub fn closed_form_step(&self, x: &State<2>, acceleration: f64, dt: f64) -> StepOutcome<2> {
        let (p, v) = (x[0], x[1]);
        let (p1, v1, cost) = constant_acceleration(p, v, acceleration, dt);
        let state = SVector::from([p1, v1]);
        let turn = -v / acceleration; // NaN or ±∞ without acceleration
        let vertex_inside = turn > 0.0 && turn < dt;
        let vertex_ok = !vertex_inside
            || (p - v * v / (2.0 * acceleration)).abs() <= self.params.position_limit;
        let stayed = self.x.contains(x) && self.x.contains(&state) && vertex_ok;
        StepOutcome {
            state,
            running_cost: cost,
            stayed_in_state_constraint: stayed,
        }
    }
}

impl Model<2, 1, 1> for DoubleIntegrator {
    fn control_max(&self) -> Control<1> {
        SVector::from([self.params.u_max])
    }
    fn disturbance_max(&self) -> Disturbance<1> {
        SVector::from([self.params.d_max])
    }
    fn dynamics(&self, x: &State<2>, u: &Control<1>, d: &Disturbance<1>) -> State<2> {
        SVector::from([x[1], u[0] + d[0]])
    }
    fn running_cost(&self, x: &State<2>, _u: &Control<1>) -> f64 {
        x.norm_squared()
    }
    fn satisfies_state_constraint(&self, x: &State<2>) -> bool {
        self.x.contains(x)
    }
    fn step(&self, x: &State<2>, u: &Control<1>, d: &Disturbance<1>, dt: f64) -> StepOutcome<2> {
        self.closed_form_step(x, u[0] + d[0], dt)
    }
}

#[cfg(test)]
#[path = "model_tests.rs"]
mod tests;
