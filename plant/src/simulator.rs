//! The simulated plant: integrates the model one sampling interval at a time
//! under a disturbance signal, with the control held over the interval (the
//! CLSS solution concept of Section II).
//!
//! This one type is used by the single-process `sim` *and* by the `plant`
//! process, so a lockstep three-process run and `sim` step through exactly
//! the same floating-point operations and agree bit for bit. In the process
//! it is the runtime's [`DriverTiming::Simulated`] driver: `apply` is
//! [`Simulator::advance`], so the runtime changes nothing of the arithmetic.

use crate::runtime::{DriverContext, DriverTiming, IntervalTruth, Measurement, PlantDriver};
use shared::disturbance::DisturbanceSpec;
use shared::model::{BangBangDesign, Control, Disturbance, State};
use shared::unicycle::{Unicycle, CONTROL_DIM, DISTURBANCE_DIM, STATE_DIM};

/// What one interval did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IntervalRecord<const M: usize = CONTROL_DIM, const P: usize = DISTURBANCE_DIM> {
    /// Index `k` of the interval `[t_k, t_k + δ)`.
    pub interval: u64,
    /// The control held over the interval.
    pub control: Control<M>,
    /// The disturbance applied over the interval.
    pub disturbance: Disturbance<P>,
    /// `∫ L` over the interval.
    pub running_cost: f64,
    /// `x(s) ∈ X` for the whole interval.
    pub stayed_in_state_constraint: bool,
}

/// A simulated plant of any design `D` (default: the unicycle), generic
/// over the dimensions so its step is monomorphised per model.
///
/// The disturbance signal is scalar ([`DisturbanceSpec`]); component `j`
/// of `d` is that signal with the bound `d_max_j` of component `j`
/// (`const:D` gives every component `D`; `random:SEED` draws one value per
/// interval and scales it by each component's bound).
#[derive(Debug, Clone)]
pub struct Simulator<
    D = Unicycle,
    const N: usize = STATE_DIM,
    const M: usize = CONTROL_DIM,
    const P: usize = DISTURBANCE_DIM,
> {
    model: D,
    disturbance: DisturbanceSpec,
    state: State<N>,
    interval: u64,
}

impl<D, const N: usize, const M: usize, const P: usize> Simulator<D, N, M, P>
where
    D: BangBangDesign<N, M, P>,
{
    /// A plant at `initial_state` at `t = 0`.
    pub fn new(model: D, disturbance: DisturbanceSpec, initial_state: State<N>) -> Self {
        let state = model.normalize_state(&initial_state);
        Self {
            model,
            disturbance,
            state,
            interval: 0,
        }
    }

    /// The current (sampled) state `x(t_k)`.
    pub fn state(&self) -> &State<N> {
        &self.state
    }

    /// The index `k` of the current sampling instant `t_k = k δ`.
    pub fn interval(&self) -> u64 {
        self.interval
    }

    /// The current time `t_k = k δ`, seconds.
    pub fn time_s(&self) -> f64 {
        self.interval as f64 * self.model.sampling_interval()
    }

    /// The model.
    pub fn model(&self) -> &D {
        &self.model
    }

    /// The disturbance the next interval will apply.
    pub fn next_disturbance(&self) -> Disturbance<P> {
        let bound = self.model.disturbance_max();
        Disturbance::<P>::from_fn(|j, _| self.disturbance.value(self.interval, bound[j]))
    }

    /// Holds `control` over `[t_k, t_k + δ)` and advances to `t_{k+1}`.
    pub fn advance(&mut self, control: &Control<M>) -> IntervalRecord<M, P> {
        let disturbance = self.next_disturbance();
        let outcome = self.model.step(
            &self.state,
            control,
            &disturbance,
            self.model.sampling_interval(),
        );
        let record = IntervalRecord {
            interval: self.interval,
            control: *control,
            disturbance,
            running_cost: outcome.running_cost,
            stayed_in_state_constraint: outcome.stayed_in_state_constraint,
        };
        self.state = outcome.state;
        self.interval += 1;
        record
    }
}

impl<D, const N: usize, const M: usize, const P: usize> PlantDriver<N, M, P>
    for Simulator<D, N, M, P>
where
    D: BangBangDesign<N, M, P>,
{
    type Error = std::convert::Infallible;
    const TIMING: DriverTiming = DriverTiming::Simulated;

    fn read_state(&mut self, _: &mut DriverContext<'_>) -> Result<Measurement<N>, Self::Error> {
        Ok(Measurement::Fresh(self.state))
    }

    fn apply(
        &mut self,
        control: &Control<M>,
        context: &mut DriverContext<'_>,
    ) -> Result<Option<IntervalTruth<P>>, Self::Error> {
        debug_assert_eq!(
            context.sequence, self.interval,
            "runtime and simulator agree on k"
        );
        let record = self.advance(control);
        Ok(Some(IntervalTruth {
            disturbance: record.disturbance,
            running_cost: record.running_cost,
            stayed_in_state_constraint: record.stayed_in_state_constraint,
        }))
    }

    /// A simulator at rest needs nothing to stop it.
    fn stop(&mut self, _: &mut DriverContext<'_>) -> Result<(), Self::Error> {
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use shared::unicycle::UnicycleParams;

    #[test]
    fn advances_time_and_state_with_the_held_control() {
        let model = Unicycle::new(UnicycleParams::default()).unwrap();
        let mut sim = Simulator::new(
            model,
            DisturbanceSpec::Const { value: 0.1 },
            Unicycle::state(0.5, 0.0, 0.0),
        );
        let record = sim.advance(&nalgebra::SVector::from([1.0, 1.0]));
        let delta = model.params().delta;
        assert_eq!(record.interval, 0);
        assert_eq!(record.disturbance[0], 0.1);
        assert!((sim.state()[0] - (0.5 + 2.2 * delta)).abs() < 1e-12);
        assert_eq!(sim.interval(), 1);
        assert!((sim.time_s() - delta).abs() < 1e-15);
    }
}
