//! The design of Section III for the double integrator: `Θ`, `S`, `W`,
//! `σ_aux`, `δ`, `N_p`.
//!
//! * `k_aux` is the minimum-time bang–bang law for the worst-case authority
//!   `a = u_max − d_max`, decided one interval ahead
//!   (`sigma_aux`; Section V, eq. 8 with `Λ = 0`).
//! * `W = κ J`, `J(x)` the running cost of the *nominal* minimum-time
//!   trajectory for authority `a` (accelerate to the curve, then ride it to
//!   the origin), in closed form: the paper's construction of Section VI-D
//!   (`W = 2 ∫ L` of a nominal trajectory). `J` is Lipschitz where the
//!   minimum time itself is not (near the curve and the origin `L` is small).
//! * `S = {x ∈ X : W(x) ≤ w_S}`, `w_S` just below the least `W` on `∂X`
//!   ([`DoubleIntegrator::new`]): where `W` decreases (RSC5a) a sublevel set
//!   is invariant (RSC5b), and it never touches `∂X`.

use crate::model::{constant_acceleration, DoubleIntegrator};
use controller::solver::SolverModel;
use nalgebra::SVector;
use shared::model::{BangBangDesign, Control, State};

/// `J(x)`: `∫ L` along the minimum-time trajectory to the origin of
/// `ẍ = u`, `|u| ≤ a` (no disturbance): full acceleration towards the
/// switching curve `x1 = −x2|x2|/(2a)`, then full deceleration along it.
pub fn nominal_cost_to_go(x1: f64, x2: f64, a: f64) -> f64 {
    // J(x) = J(−x): reduce to the side where the first phase accelerates at +a.
    let keep = x1 + x2 * x2.abs() / (2.0 * a) <= 0.0;
    let (p, v) = if keep { (x1, x2) } else { (-x1, -x2) };
    // The +a parabola through (p, v) meets the curve at speed v* = √(v²/2 − a p).
    let peak = (0.5 * v * v - a * p).max(0.0).sqrt();
    let (.., first) = constant_acceleration(p, v, a, ((peak - v) / a).max(0.0));
    let (.., second) = constant_acceleration(-peak * peak / (2.0 * a), peak, -a, peak / a);
    first + second
}

impl BangBangDesign<2, 1, 1> for DoubleIntegrator {
    fn in_target(&self, x: &State<2>) -> bool {
        self.theta.contains(x)
    }
    fn in_terminal_set(&self, x: &State<2>) -> bool {
        self.x.contains(x) && self.terminal_cost(x) <= self.w_s
    }
    fn terminal_cost(&self, x: &State<2>) -> f64 {
        self.params.terminal_weight * nominal_cost_to_go(x[0], x[1], self.a)
    }
    /// `σ_aux(x) = −s(x⁺)`: `s(x) = x1 + x2|x2|/(2a)` is where the
    /// worst-case stop from `x` ends, `x⁺` the state one interval ahead
    /// under the largest acceleration `A = u_max + d_max` in the direction
    /// of motion. `k_aux` accelerates only if a whole held interval of `A`
    /// still leaves room to stop, so no held interval carries the state
    /// across the switching curve (as `δ → 0`, the continuous `σ = −s(x)`).
    fn sigma_aux(&self, x: &State<2>) -> Control<1> {
        let reach = self.params.u_max + self.params.d_max;
        let push = if x[1] >= 0.0 { reach } else { -reach };
        let (p, v, _) = constant_acceleration(x[0], x[1], push, self.params.delta);
        SVector::from([-(p + v * v.abs() / (2.0 * self.a))])
    }
    fn sampling_interval(&self) -> f64 {
        self.params.delta
    }
    fn prediction_steps(&self) -> usize {
        self.params.prediction_steps
    }
}

/// The generic `k_aux` interval is fast enough here (no trigonometry).
impl SolverModel<2, 1, 1> for DoubleIntegrator {}
