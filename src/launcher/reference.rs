//! The `k_aux` reference of the end-of-run summary: the same start state,
//! model and disturbance as the run, closed in-process with the auxiliary
//! law `k_aux` (the loop of `sim`, [`crate::sim::simulate`]).
//!
//! The paper's claim is that the min–max MPC does better than the feedback
//! it is built on; printing both costs from the same start makes every demo
//! run show by how much. It takes a few milliseconds (no solver). Only for
//! the simulated plant: the disturbance of an external plant is unknown.

use crate::sim::simulate;
use controller::policy::{PolicyConfig, PolicyKind};
use serde::Serialize;
use shared::scenario::{PlantSource, Scenario};
use shared::unicycle::Unicycle;

/// `k_aux`'s closed loop from the run's start.
#[derive(Debug, Clone, Serialize)]
pub struct KauxReference {
    /// `∫ L` until Θ or t-max.
    pub cost: f64,
    /// Θ was reached.
    pub reached: bool,
    /// Time of the first sample in Θ, seconds.
    pub t_reach_s: Option<f64>,
}

/// `k_aux` from the scenario's `x0` under its disturbance, up to its
/// `t_max`; `None` for an external plant.
pub fn kaux_reference(scenario: &Scenario) -> anyhow::Result<Option<KauxReference>> {
    if scenario.plant != PlantSource::Sim {
        return Ok(None);
    }
    let model = Unicycle::new(scenario.params())?;
    let [x, y, theta] = scenario.x0;
    let config = PolicyConfig {
        kind: PolicyKind::Kaux,
        ..PolicyConfig::default()
    };
    let report = simulate(
        model,
        Unicycle::state(x, y, theta),
        config,
        scenario.disturbance_spec()?,
        scenario.t_max,
    )?;
    Ok(Some(KauxReference {
        cost: report.cost,
        reached: report.reached,
        t_reach_s: report.t_reach_s,
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_demo_costs_k_aux_far_more_than_the_mpc_would() {
        // From (1, 0, 0) facing away from Θ under d = −d_max, k_aux drives
        // for seconds (the MPC's cost there is about 0.21; docs/results).
        let reference = kaux_reference(&Scenario::default())
            .expect("runs")
            .expect("simulated plant");
        assert!(reference.reached);
        assert!(reference.cost > 10.0, "{reference:?}");
        assert!(
            reference.t_reach_s.is_some_and(|t| t > 3.0),
            "{reference:?}"
        );
    }

    #[test]
    fn an_external_plant_has_no_reference() {
        let scenario = Scenario {
            plant: PlantSource::External,
            ..Scenario::default()
        };
        assert!(kaux_reference(&scenario).expect("no error").is_none());
    }
}
