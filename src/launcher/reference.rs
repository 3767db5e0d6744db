//! The `k_aux` reference of the end-of-run summary: the same start state,
//! model and disturbance as the run, closed in-process with the auxiliary
//! law `k_aux` (the loop of `sim`, [`crate::sim::simulate`]).
//!
//! The paper's claim is that the min–max MPC does better than the feedback
//! it is built on; printing both costs from the same start makes every demo
//! run show by how much. It takes a few milliseconds (no solver). Only for
//! the simulated plant: the disturbance of an external plant is unknown.

use crate::system::ModelRun;
use controller::policy::{PolicyConfig, PolicyKind};
use controller::solver::SolverModel;
use serde::Serialize;
use shared::scenario::{PlantSource, Scenario};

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

/// `k_aux` from the run's `x0` under its disturbance, up to the
/// scenario's `t_max` (the start normalised as the plant's simulator does);
/// `None` for an external plant.
pub fn kaux_reference<D, const N: usize, const M: usize, const P: usize>(
    scenario: &Scenario,
    run: &ModelRun<D, N>,
) -> anyhow::Result<Option<KauxReference>>
where
    D: SolverModel<N, M, P> + Clone + Send + Sync + 'static,
{
    if scenario.plant != PlantSource::Sim {
        return Ok(None);
    }
    let config = PolicyConfig {
        kind: PolicyKind::Kaux,
        ..PolicyConfig::default()
    };
    let report = crate::closed_loop::run_traced_for(
        run.design.clone(),
        run.design.normalize_state(&run.x0),
        config,
        run.disturbance,
        scenario.t_max,
        None,
    )?
    .report;
    Ok(Some(KauxReference {
        cost: report.cost,
        reached: report.reached,
        t_reach_s: report.t_reach_s,
    }))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::system::resolve_model;
    use crate::system::unicycle::UnicycleSystem;

    fn reference(scenario: &Scenario) -> Option<KauxReference> {
        let run = resolve_model(&UnicycleSystem, scenario).expect("valid");
        kaux_reference(scenario, &run).expect("runs")
    }

    #[test]
    fn the_default_demo_costs_k_aux_far_more_than_the_mpc_would() {
        // From (1, 0, 0) facing away from Θ under d = −d_max, k_aux drives
        // for seconds (the MPC's cost there is about 0.21; docs/results).
        let reference = reference(&Scenario::default()).expect("simulated plant");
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
        assert!(reference(&scenario).is_none());
    }
}
