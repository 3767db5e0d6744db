//! The unicycle of Section VI on the generic [`Model`] interface.
//!
//! ```text
//! ẋ = (1 + d)(u1 + u2) cos θ,  ẏ = (1 + d)(u1 + u2) sin θ,  θ̇ = (1 + d)(u1 − u2)
//! ```
//!
//! with `u ∈ [−1, 1]²`, `d ∈ [−d_max, d_max]`, `X = {‖(x, y)‖ ≤ R}`.
//!
//! Every bang–bang value is straight motion (`u1 = u2`) or rotation on the
//! spot (`u1 = −u2`), and the simulator and the solver hold `d` constant over
//! an interval, so [`Unicycle::step`] is exact in closed form:
//!
//! * straight: `p(t) = p₀ + v t h` with `v = (1 + d)(u1 + u2)`, `h` the
//!   heading; `∫ L = r₀² δ + (p₀·h) v δ² + v² δ³ / 3 + θ² δ`; the segment
//!   stays in the disk iff both ends do (the disk is convex);
//! * rotation: `θ(t) = θ₀ + ω t`, `ω = (1 + d)(u1 − u2)`; `∫ θ²` is split at
//!   the instant `θ` wraps past `±π`, so `L` uses the wrapped heading
//!   throughout (see [`geometry`]);
//! * `u = 0`: nothing moves, `∫ L = L δ`.
//!
//! Any other control (a relaxed peer controller's, say) falls back to RK4.

pub mod geometry;
pub mod params;

pub use params::{Formulas, ParamsError, UnicycleParams, PAPER_PREDICTION_HORIZON_S};

use crate::angle::wrap_to_pi;
use crate::integrate::rk4_step;
use crate::model::{BangBangDesign, Control, Disturbance, Model, State, StepOutcome};
use nalgebra::SVector;
use std::f64::consts::PI;

/// State dimension `n = 3`: `(x, y, θ)`.
pub const STATE_DIM: usize = 3;
/// Control dimension `m = 2`: `(u1, u2)`, right and left wheel.
pub const CONTROL_DIM: usize = 2;
/// Disturbance dimension `p = 1`: the multiplicative wheel-speed error `d`.
pub const DISTURBANCE_DIM: usize = 1;

/// A unicycle state `(x [m], y [m], θ [rad])` in the world frame.
pub type UnicycleState = State<STATE_DIM>;
/// A unicycle control `(u1, u2)`, wheel angular velocities (normalised).
pub type UnicycleControl = Control<CONTROL_DIM>;

/// Sub-steps of the RK4 fallback for controls that are neither straight nor
/// rotation.
const FALLBACK_RK4_SUBSTEPS: usize = 32;

/// The unicycle of Section VI with validated parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Unicycle {
    params: UnicycleParams,
    prediction_steps: usize,
}

impl Unicycle {
    /// Validates `params` and builds the model.
    pub fn new(params: UnicycleParams) -> Result<Self, ParamsError> {
        params.validate()?;
        Ok(Self {
            params,
            prediction_steps: params.prediction_steps(),
        })
    }

    /// The validated parameters.
    pub fn params(&self) -> &UnicycleParams {
        &self.params
    }

    /// The heading cone `[φ_m, φ_M]` at a state's position.
    pub fn cone(&self, x: &UnicycleState) -> geometry::HeadingCone {
        geometry::HeadingCone::at(&self.params, x[0], x[1])
    }

    /// `(x, y, θ)` as a state with `θ` wrapped.
    pub fn state(x: f64, y: f64, theta: f64) -> UnicycleState {
        SVector::from([x, y, wrap_to_pi(theta)])
    }

    /// The exact step for constant `u`, `d`, or `None` if `u` is neither
    /// straight motion, rotation on the spot, nor zero.
    pub fn closed_form_step(
        &self,
        x: &UnicycleState,
        u: &UnicycleControl,
        d: f64,
        dt: f64,
    ) -> Option<StepOutcome<STATE_DIM>> {
        let (px, py, theta) = (x[0], x[1], wrap_to_pi(x[2]));
        let gain = 1.0 + d;
        if u[0] == u[1] {
            let speed = gain * (u[0] + u[1]);
            let (ex, ey, cost) = straight_interval(px, py, theta, theta.sin_cos(), speed, dt);
            let stayed = geometry::in_state_constraint(&self.params, px, py)
                && geometry::in_state_constraint(&self.params, ex, ey);
            Some(StepOutcome {
                state: SVector::from([ex, ey, theta]),
                running_cost: cost,
                stayed_in_state_constraint: stayed,
            })
        } else if u[0] == -u[1] {
            let rate = gain * (u[0] - u[1]);
            let cost = (px * px + py * py) * dt + wrapped_square_integral(theta, rate, dt);
            Some(StepOutcome {
                state: SVector::from([px, py, wrap_to_pi(theta + rate * dt)]),
                running_cost: cost,
                stayed_in_state_constraint: geometry::in_state_constraint(&self.params, px, py),
            })
        } else {
            None
        }
    }
}

/// Straight motion for `dt` at signed speed `speed` from `(px, py)` with
/// wrapped heading `theta`, given `(sin θ, cos θ)`: the end point and `∫ L`.
///
/// Public so that a solver's specialised step (which caches `sin_cos`
/// while `θ` is constant) computes exactly the bits of
/// [`Unicycle::closed_form_step`].
#[inline]
pub fn straight_interval(
    px: f64,
    py: f64,
    theta: f64,
    (sin, cos): (f64, f64),
    speed: f64,
    dt: f64,
) -> (f64, f64, f64) {
    let (ex, ey) = (px + speed * dt * cos, py + speed * dt * sin);
    let along = px * cos + py * sin;
    let cost = (px * px + py * py) * dt
        + along * speed * dt * dt
        + speed * speed * dt * dt * dt / 3.0
        + theta * theta * dt;
    (ex, ey, cost)
}

/// `∫₀^dt wrap(θ₀ + ω t)² dt` for `θ₀ ∈ [−π, π)`, splitting at each wrap.
///
/// Public so that a solver's specialised rotation step can reuse it and stay
/// bit-identical to [`Unicycle::closed_form_step`].
pub fn wrapped_square_integral(theta0: f64, rate: f64, dt: f64) -> f64 {
    // ∫_{t0}^{t1} (a + b t)² dt
    let piece = |a: f64, t0: f64, t1: f64| -> f64 {
        let b = rate;
        a * a * (t1 - t0) + a * b * (t1 * t1 - t0 * t0) + b * b * (t1.powi(3) - t0.powi(3)) / 3.0
    };
    let mut total = 0.0;
    let mut start = 0.0;
    let mut offset = theta0; // θ(t) = offset + rate t on the current piece
                             // At most a few wraps per interval for any sane δ; bound the loop anyway.
    for _ in 0..64 {
        let boundary = if rate > 0.0 {
            (PI - offset) / rate
        } else if rate < 0.0 {
            (-PI - offset) / rate
        } else {
            f64::INFINITY
        };
        if boundary >= dt {
            return total + piece(offset, start, dt);
        }
        let boundary = boundary.max(start);
        total += piece(offset, start, boundary);
        offset -= rate.signum() * 2.0 * PI;
        start = boundary;
    }
    total + piece(offset, start, dt)
}

impl Model<STATE_DIM, CONTROL_DIM, DISTURBANCE_DIM> for Unicycle {
    fn control_min(&self) -> Control<CONTROL_DIM> {
        SVector::from([-1.0, -1.0])
    }
    fn control_max(&self) -> Control<CONTROL_DIM> {
        SVector::from([1.0, 1.0])
    }
    fn disturbance_min(&self) -> Disturbance<DISTURBANCE_DIM> {
        SVector::from([-self.params.d_max])
    }
    fn disturbance_max(&self) -> Disturbance<DISTURBANCE_DIM> {
        SVector::from([self.params.d_max])
    }
    fn dynamics(
        &self,
        x: &State<STATE_DIM>,
        u: &Control<CONTROL_DIM>,
        d: &Disturbance<DISTURBANCE_DIM>,
    ) -> State<STATE_DIM> {
        let gain = 1.0 + d[0];
        let (sin, cos) = x[2].sin_cos();
        SVector::from([
            gain * (u[0] + u[1]) * cos,
            gain * (u[0] + u[1]) * sin,
            gain * (u[0] - u[1]),
        ])
    }
    fn running_cost(&self, x: &State<STATE_DIM>, _u: &Control<CONTROL_DIM>) -> f64 {
        geometry::running_cost(x[0], x[1], x[2])
    }
    fn satisfies_state_constraint(&self, x: &State<STATE_DIM>) -> bool {
        geometry::in_state_constraint(&self.params, x[0], x[1])
    }
    fn normalize_state(&self, x: &State<STATE_DIM>) -> State<STATE_DIM> {
        SVector::from([x[0], x[1], wrap_to_pi(x[2])])
    }
    fn is_normalized(&self, x: &State<STATE_DIM>) -> bool {
        (-PI..PI).contains(&x[2])
    }
    fn step(
        &self,
        x: &State<STATE_DIM>,
        u: &Control<CONTROL_DIM>,
        d: &Disturbance<DISTURBANCE_DIM>,
        dt: f64,
    ) -> StepOutcome<STATE_DIM> {
        self.closed_form_step(x, u, d[0], dt)
            .unwrap_or_else(|| rk4_step(self, x, u, d, dt, FALLBACK_RK4_SUBSTEPS))
    }
}

impl BangBangDesign<STATE_DIM, CONTROL_DIM, DISTURBANCE_DIM> for Unicycle {
    fn in_target(&self, x: &State<STATE_DIM>) -> bool {
        geometry::in_target(&self.params, x[0], x[1], x[2])
    }
    fn in_terminal_set(&self, x: &State<STATE_DIM>) -> bool {
        geometry::in_terminal_set(&self.params, x[0], x[1], x[2])
    }
    fn terminal_cost(&self, x: &State<STATE_DIM>) -> f64 {
        geometry::terminal_cost(x[0], x[1], x[2])
    }
    fn sigma_aux(&self, x: &State<STATE_DIM>) -> Control<CONTROL_DIM> {
        SVector::from(geometry::sigma_aux(&self.params, x[0], x[1], x[2]))
    }
    fn sampling_interval(&self) -> f64 {
        self.params.delta
    }
    fn prediction_steps(&self) -> usize {
        self.prediction_steps
    }
}

#[cfg(test)]
mod tests;
