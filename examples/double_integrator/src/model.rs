//! The double integrator `ẋ1 = x2, ẋ2 = u + d` on the library's model
//! interface, with its design (`Θ`, `S`, `W`, `σ_aux`).
//!
//! * `k_aux` is the minimum-time bang–bang law for the worst-case authority
//!   `a = u_max − d_max`: `σ_aux(x) = −(x1 + x2|x2| / (2a))`, `u = +u_max` on
//!   `σ ≥ 0`, `−u_max` otherwise (Section V, eq. 8 with `Λ = 0`). Whatever
//!   `d` does, the control decelerates at least at `a`, so a state on the
//!   switching curve never overshoots it.
//! * `W = κ J`, `J(x)` the running cost of the *nominal* minimum-time
//!   trajectory for authority `a` (accelerate to the curve, then ride it to
//!   the origin), in closed form: the paper's construction of Section VI-D
//!   (`W = 2 ∫ L` of a nominal trajectory). `J` is Lipschitz where the
//!   minimum time itself is not (near the curve and the origin `L` is small).
//! * `S = {x ∈ X : W(x) ≤ w_S}`, `w_S` just below the least `W` on `∂X`:
//!   where `W` decreases (RSC5a) a sublevel set is invariant (RSC5b), and it
//!   never touches `∂X`.
//! * `Θ = {|x1| ≤ ε_p, |x2| ≤ ε_v}`. Under `u = 0`, `ẋ2 = d`: no bounded set
//!   is robustly invariant under no control, as Section II assumes. A run
//!   therefore ends at the first sample in `Θ`, as the unicycle's does (see
//!   the crate docs).
//!
//! The step is exact: over an interval `u + d` is a constant acceleration,
//! so `x` is a polynomial in `t`, `∫ L` a polynomial in `δ`, and `|x1|`
//! along the interval peaks at an end or where `x2 = 0`.

use crate::params::{DoubleIntegratorParams, ParamsError};
use controller::solver::SolverModel;
use nalgebra::SVector;
use shared::model::{BangBangDesign, Control, Disturbance, Model, State, StepOutcome};

/// State dimension `n = 2`: position `x1`, velocity `x2`.
pub const STATE_DIM: usize = 2;
/// Control dimension `m = 1`: the commanded acceleration.
pub const CONTROL_DIM: usize = 1;
/// Disturbance dimension `p = 1`: an additive acceleration.
pub const DISTURBANCE_DIM: usize = 1;

/// A state `(x1 [m], x2 [m/s])`.
pub type DiState = State<STATE_DIM>;

/// Points per edge of `X` on which the least `W` on `∂X` is searched.
const BOUNDARY_SAMPLES: usize = 4001;
/// `w_S` as a fraction of the least sampled `W` on `∂X` (the sampled least
/// value is above the true one by at most a Lipschitz constant times half a
/// sample spacing, far less than 1 %).
const TERMINAL_LEVEL_FRACTION: f64 = 0.99;

/// Constant acceleration `α` for `t` from `(p, v)`: the end state and
/// `∫₀ᵗ (x1² + x2²) ds`, in closed form.
#[inline]
pub fn constant_acceleration(p: f64, v: f64, alpha: f64, t: f64) -> (f64, f64, f64) {
    let (t2, t3) = (t * t, t * t * t);
    let (t4, t5) = (t3 * t, t3 * t2);
    let position = p * p * t
        + p * v * t2
        + (v * v + p * alpha) * t3 / 3.0
        + v * alpha * t4 / 4.0
        + alpha * alpha * t5 / 20.0;
    let velocity = v * v * t + v * alpha * t2 + alpha * alpha * t3 / 3.0;
    (
        p + v * t + 0.5 * alpha * t2,
        v + alpha * t,
        position + velocity,
    )
}

/// `J(x)`: `∫ L` along the minimum-time trajectory to the origin of
/// `ẍ = u`, `|u| ≤ a` (no disturbance): full acceleration towards the
/// switching curve, then full deceleration along it.
pub fn nominal_cost_to_go(x1: f64, x2: f64, a: f64) -> f64 {
    // J(x) = J(−x) (L and the dynamics are symmetric): reduce to the side
    // x1 + x2|x2|/(2a) ≤ 0, where the first phase accelerates at +a.
    let (p, v) = if x1 + x2 * x2.abs() / (2.0 * a) <= 0.0 {
        (x1, x2)
    } else {
        (-x1, -x2)
    };
    // The +a parabola through (p, v) meets the curve x1 = −x2²/(2a) at
    // speed v* = √(v²/2 − a p).
    let peak = (0.5 * v * v - a * p).max(0.0).sqrt();
    let (.., first) = constant_acceleration(p, v, a, ((peak - v) / a).max(0.0));
    let (.., second) = constant_acceleration(-peak * peak / (2.0 * a), peak, -a, peak / a);
    first + second
}

/// The double integrator with bounded disturbance and its bang–bang design.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DoubleIntegrator {
    params: DoubleIntegratorParams,
    authority: f64,
    terminal_level: f64,
}

impl DoubleIntegrator {
    /// Validates `params` and builds the model (including `w_S`).
    pub fn new(params: DoubleIntegratorParams) -> Result<Self, ParamsError> {
        params.validate()?;
        let mut model = Self {
            params,
            authority: params.worst_authority(),
            terminal_level: f64::INFINITY,
        };
        model.terminal_level = TERMINAL_LEVEL_FRACTION * model.least_terminal_cost_on_boundary();
        Ok(model)
    }

    /// The validated parameters.
    pub fn params(&self) -> &DoubleIntegratorParams {
        &self.params
    }

    /// `w_S`: `S = {x ∈ X : W(x) ≤ w_S}`.
    pub fn terminal_level(&self) -> f64 {
        self.terminal_level
    }

    /// `(x1, x2)` as a state.
    pub fn state(x1: f64, x2: f64) -> DiState {
        SVector::from([x1, x2])
    }

    /// The default initial state: at rest, 1.5 m left of the origin.
    pub fn default_initial_state(&self) -> DiState {
        Self::state(-0.75 * self.params.position_limit, 0.0)
    }

    /// The grid over `X0 = [−¾ p, ¾ p] × [−½ v, ½ v]` (`p`, `v` the limits
    /// of `X`), 9 × 7 states; each is in the playable set (RSC4, checked in
    /// `tests/robust_stability.rs`).
    pub fn initial_state_grid(&self) -> Vec<DiState> {
        let (p, v) = (
            0.75 * self.params.position_limit,
            0.5 * self.params.velocity_limit,
        );
        let mut grid = Vec::with_capacity(63);
        for i in 0..9 {
            for j in 0..7 {
                grid.push(Self::state(
                    p * (-1.0 + i as f64 / 4.0),
                    v * (-1.0 + j as f64 / 3.0),
                ));
            }
        }
        grid
    }

    /// `s(x) = x1 + x2|x2|/(2a)`: where the worst-case stop from `x` ends
    /// (`σ_aux = −s`).
    pub fn stopping_point(&self, x: &DiState) -> f64 {
        x[0] + x[1] * x[1].abs() / (2.0 * self.authority)
    }

    /// `σ_aux(x)`: `−s` of the state one interval ahead under the largest
    /// acceleration in the direction of motion, `A = u_max + d_max`.
    ///
    /// Moving right (`x2 ≥ 0`), `k_aux` accelerates (`σ ≥ 0`) only if even
    /// `δ` of acceleration `A` leaves the worst-case stopping point `s` at or
    /// left of the origin; moving left, symmetrically. So no held interval
    /// carries the state across the worst-case switching curve
    /// `x1 = −x2|x2|/(2a)` — the analogue of the unicycle's bound on `δ` that
    /// keeps a rotation step from jumping over the cone (paper-deviations
    /// D3). As `δ → 0` this is the continuous minimum-time law for the worst
    /// disturbance, `σ = −s(x)`.
    pub fn switching_value(&self, x: &DiState) -> f64 {
        let reach = self.params.u_max + self.params.d_max;
        let push = if x[1] >= 0.0 { reach } else { -reach };
        let (p, v, _) = constant_acceleration(x[0], x[1], push, self.params.delta);
        -self.stopping_point(&Self::state(p, v))
    }

    /// The least `W` over a fine sampling of the four edges of `X`.
    fn least_terminal_cost_on_boundary(&self) -> f64 {
        let (pl, vl) = (self.params.position_limit, self.params.velocity_limit);
        let mut least = f64::INFINITY;
        for i in 0..BOUNDARY_SAMPLES {
            let f = -1.0 + 2.0 * i as f64 / (BOUNDARY_SAMPLES - 1) as f64;
            for (x1, x2) in [(pl, f * vl), (-pl, f * vl), (f * pl, vl), (f * pl, -vl)] {
                least = least.min(self.terminal_cost(&Self::state(x1, x2)));
            }
        }
        least
    }

    /// The exact step under a constant `u + d`.
    pub fn closed_form_step(
        &self,
        x: &DiState,
        acceleration: f64,
        dt: f64,
    ) -> StepOutcome<STATE_DIM> {
        let (p, v) = (x[0], x[1]);
        let (p1, v1, cost) = constant_acceleration(p, v, acceleration, dt);
        // |x2| is linear in t: its ends decide. x1 is a parabola: its ends,
        // and its vertex if x2 changes sign inside the interval.
        let mut stayed = self.satisfies_state_constraint(x)
            && self.satisfies_state_constraint(&Self::state(p1, v1));
        if stayed && acceleration != 0.0 {
            let turn = -v / acceleration;
            if turn > 0.0 && turn < dt {
                stayed = (p - v * v / (2.0 * acceleration)).abs() <= self.params.position_limit;
            }
        }
        StepOutcome {
            state: Self::state(p1, v1),
            running_cost: cost,
            stayed_in_state_constraint: stayed,
        }
    }
}

impl Model<STATE_DIM, CONTROL_DIM, DISTURBANCE_DIM> for DoubleIntegrator {
    fn control_min(&self) -> Control<CONTROL_DIM> {
        SVector::from([-self.params.u_max])
    }
    fn control_max(&self) -> Control<CONTROL_DIM> {
        SVector::from([self.params.u_max])
    }
    fn disturbance_min(&self) -> Disturbance<DISTURBANCE_DIM> {
        SVector::from([-self.params.d_max])
    }
    fn disturbance_max(&self) -> Disturbance<DISTURBANCE_DIM> {
        SVector::from([self.params.d_max])
    }
    fn dynamics(
        &self,
        x: &DiState,
        u: &Control<CONTROL_DIM>,
        d: &Disturbance<DISTURBANCE_DIM>,
    ) -> DiState {
        SVector::from([x[1], u[0] + d[0]])
    }
    fn running_cost(&self, x: &DiState, _u: &Control<CONTROL_DIM>) -> f64 {
        x[0] * x[0] + x[1] * x[1]
    }
    fn satisfies_state_constraint(&self, x: &DiState) -> bool {
        x[0].abs() <= self.params.position_limit && x[1].abs() <= self.params.velocity_limit
    }
    fn step(
        &self,
        x: &DiState,
        u: &Control<CONTROL_DIM>,
        d: &Disturbance<DISTURBANCE_DIM>,
        dt: f64,
    ) -> StepOutcome<STATE_DIM> {
        self.closed_form_step(x, u[0] + d[0], dt)
    }
}

impl BangBangDesign<STATE_DIM, CONTROL_DIM, DISTURBANCE_DIM> for DoubleIntegrator {
    fn in_target(&self, x: &DiState) -> bool {
        x[0].abs() <= self.params.target_position && x[1].abs() <= self.params.target_velocity
    }
    fn in_terminal_set(&self, x: &DiState) -> bool {
        self.satisfies_state_constraint(x) && self.terminal_cost(x) <= self.terminal_level
    }
    fn terminal_cost(&self, x: &DiState) -> f64 {
        self.params.terminal_weight * nominal_cost_to_go(x[0], x[1], self.authority)
    }
    fn sigma_aux(&self, x: &DiState) -> Control<CONTROL_DIM> {
        SVector::from([self.switching_value(x)])
    }
    fn sampling_interval(&self) -> f64 {
        self.params.delta
    }
    fn prediction_steps(&self) -> usize {
        self.params.prediction_steps()
    }
}

/// The generic `k_aux` interval is fast enough here (no trigonometry).
impl SolverModel<STATE_DIM, CONTROL_DIM, DISTURBANCE_DIM> for DoubleIntegrator {}

#[cfg(test)]
#[path = "model_tests.rs"]
mod tests;
