//! The hook through which a model speeds up the solver's hot loop: one
//! `k_aux` interval of the tail.
//!
//! The default implementation is the generic one (`Θ` test, `σ_aux`, the
//! bang–bang value, [`Model::step`]). The unicycle overrides it to reuse the
//! heading cone while the robot rotates on the spot: the cone depends on the
//! position only, and a rotation step leaves the position bit-for-bit
//! unchanged, so the override returns exactly what the generic path would,
//! with two `atan2` and three `hypot` fewer per rotation step.

use shared::model::{bang_bang, BangBangDesign, Disturbance, Model, State};
use shared::unicycle::geometry::{planar_radius, HeadingCone};
use shared::unicycle::{Unicycle, CONTROL_DIM, DISTURBANCE_DIM, STATE_DIM};

/// What one interval did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Interval<const N: usize> {
    /// The sample was in `Θ`: the prediction stops here.
    InTarget,
    /// `X` was left during the interval.
    LeftX,
    /// The state at the end of the interval and `∫ L` over it.
    Next(State<N>, f64),
}

/// Scratch a model may keep between consecutive tail intervals of one
/// rollout (reset with [`AuxMemo::default`] at the start of each).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct AuxMemo {
    /// `key` and `data` hold something valid.
    pub valid: bool,
    /// What the cached data was computed from.
    pub key: [f64; 2],
    /// The cached data.
    pub data: [f64; 4],
}

/// A [`BangBangDesign`] the solver can run, with an optional fast `k_aux`
/// interval. Implement it with an empty `impl` block to get the generic
/// behaviour.
pub trait SolverModel<const N: usize, const M: usize, const P: usize>:
    BangBangDesign<N, M, P>
{
    /// One interval of `k_aux` from `x` under `d`, or `InTarget` if `x ∈ Θ`.
    /// Must equal the generic result exactly.
    fn aux_interval(&self, x: &State<N>, d: &Disturbance<P>, _memo: &mut AuxMemo) -> Interval<N>
    where
        Self: Sized,
    {
        if self.in_target(x) {
            return Interval::InTarget;
        }
        let u = bang_bang(&self.sigma_aux(x), &self.control_min(), &self.control_max());
        let out = self.step(x, &u, d, self.sampling_interval());
        if out.stayed_in_state_constraint {
            Interval::Next(out.state, out.running_cost)
        } else {
            Interval::LeftX
        }
    }
}

impl SolverModel<STATE_DIM, CONTROL_DIM, DISTURBANCE_DIM> for Unicycle {
    fn aux_interval(
        &self,
        x: &State<STATE_DIM>,
        d: &Disturbance<DISTURBANCE_DIM>,
        memo: &mut AuxMemo,
    ) -> Interval<STATE_DIM> {
        let params = self.params();
        let (px, py, theta) = (x[0], x[1], x[2]);
        if !(memo.valid && memo.key == [px, py]) {
            let cone = HeadingCone::at(params, px, py);
            let in_disk = planar_radius(px, py) <= params.eps1;
            *memo = AuxMemo {
                valid: true,
                key: [px, py],
                data: [
                    cone.phi_min,
                    cone.phi_max,
                    f64::from(u8::from(in_disk)),
                    0.0,
                ],
            };
        }
        // geometry::in_target, with the radius test cached.
        if memo.data[2] == 1.0 && shared::angle::wrap_to_pi(theta).abs() <= params.eps2 {
            return Interval::InTarget;
        }
        let cone = HeadingCone {
            phi_min: memo.data[0],
            phi_max: memo.data[1],
            formulas: params.formulas,
        };
        let sigma = nalgebra::SVector::from(cone.sigma_aux(theta));
        let u = bang_bang(&sigma, &self.control_min(), &self.control_max());
        let out = self.step(x, &u, d, params.delta);
        if out.stayed_in_state_constraint {
            Interval::Next(out.state, out.running_cost)
        } else {
            Interval::LeftX
        }
    }
}
