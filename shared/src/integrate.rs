//! A generic RK4 one-interval step for any [`Model`].
//!
//! Used by models without a closed form, and by tests as the reference the
//! closed forms are checked against. The running cost is integrated as an
//! extra state (`ċ = L(x, u)`) by the same RK4 scheme, so `∫ L` has the same
//! fourth-order accuracy as the state.
//!
//! The state constraint is checked at the sub-step nodes only: between nodes
//! a trajectory could leave `X` and come back unseen. Models whose `X` can be
//! crossed within one sub-step should use more sub-steps or a closed form.

use crate::model::{Control, Disturbance, Model, State, StepOutcome};

/// Sub-steps per interval used by [`Model::step`]'s default.
pub const DEFAULT_RK4_SUBSTEPS: usize = 8;

/// Integrates `ẋ = f(x, u, d)` and `ċ = L(x, u)` over `[0, dt]` with `substeps`
/// classical RK4 steps (`u`, `d` constant), then normalises the state.
pub fn rk4_step<Mdl, const N: usize, const M: usize, const P: usize>(
    model: &Mdl,
    x0: &State<N>,
    u: &Control<M>,
    d: &Disturbance<P>,
    dt: f64,
    substeps: usize,
) -> StepOutcome<N>
where
    Mdl: Model<N, M, P>,
{
    let substeps = substeps.max(1);
    let h = dt / substeps as f64;
    let mut x = *x0;
    let mut cost = 0.0;
    let mut stayed = model.satisfies_state_constraint(x0);
    for _ in 0..substeps {
        let k1 = model.dynamics(&x, u, d);
        let c1 = model.running_cost(&x, u);
        let x2 = x + k1 * (h / 2.0);
        let k2 = model.dynamics(&x2, u, d);
        let c2 = model.running_cost(&x2, u);
        let x3 = x + k2 * (h / 2.0);
        let k3 = model.dynamics(&x3, u, d);
        let c3 = model.running_cost(&x3, u);
        let x4 = x + k3 * h;
        let k4 = model.dynamics(&x4, u, d);
        let c4 = model.running_cost(&x4, u);
        x += (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0);
        cost += (c1 + 2.0 * c2 + 2.0 * c3 + c4) * (h / 6.0);
        stayed &= model.satisfies_state_constraint(&x);
    }
    StepOutcome {
        state: model.normalize_state(&x),
        running_cost: cost,
        stayed_in_state_constraint: stayed,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::SVector;

    /// ẋ = −x + u + d, L = x²: closed form known.
    struct Scalar;
    impl Model<1, 1, 1> for Scalar {
        fn control_min(&self) -> Control<1> {
            SVector::from([-1.0])
        }
        fn control_max(&self) -> Control<1> {
            SVector::from([1.0])
        }
        fn disturbance_min(&self) -> Disturbance<1> {
            SVector::from([-0.1])
        }
        fn disturbance_max(&self) -> Disturbance<1> {
            SVector::from([0.1])
        }
        fn dynamics(&self, x: &State<1>, u: &Control<1>, d: &Disturbance<1>) -> State<1> {
            SVector::from([-x[0] + u[0] + d[0]])
        }
        fn running_cost(&self, x: &State<1>, _u: &Control<1>) -> f64 {
            x[0] * x[0]
        }
        fn satisfies_state_constraint(&self, x: &State<1>) -> bool {
            x[0].abs() <= 2.0
        }
    }

    #[test]
    fn rk4_matches_linear_closed_form() {
        let (x0, a, t) = (1.5, 0.3, 0.7);
        // x(t) = a + (x0 - a) e^{-t}
        let out = rk4_step(
            &Scalar,
            &SVector::from([x0]),
            &SVector::from([0.2]),
            &SVector::from([0.1]),
            t,
            128,
        );
        let exact_x = a + (x0 - a) * (-t).exp();
        let b = x0 - a;
        let exact_cost =
            a * a * t + 2.0 * a * b * (1.0 - (-t).exp()) + b * b * (1.0 - (-2.0 * t).exp()) / 2.0;
        assert!(
            (out.state[0] - exact_x).abs() < 1e-9,
            "{} vs {exact_x}",
            out.state[0]
        );
        assert!((out.running_cost - exact_cost).abs() < 1e-9);
        assert!(out.stayed_in_state_constraint);
    }

    #[test]
    fn rk4_reports_leaving_the_state_constraint() {
        let out = rk4_step(
            &Scalar,
            &SVector::from([1.9]),
            &SVector::from([1.0]),
            &SVector::from([0.1]),
            0.0,
            1,
        );
        assert!(out.stayed_in_state_constraint);
        let out = rk4_step(
            &Scalar,
            &SVector::from([2.5]),
            &SVector::from([1.0]),
            &SVector::from([0.1]),
            0.1,
            4,
        );
        assert!(!out.stayed_in_state_constraint);
    }
}
