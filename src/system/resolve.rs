//! The model's part of a scenario: what the scenario alone cannot check.
//!
//! A [`Scenario`] knows no model (it lives in `shared`, the contract), so
//! it checks only what holds for every model. The rest depends on the
//! system the run names and is checked here, once per process, with errors
//! that name the key and the value like the scenario's own: the
//! `[model.params]` table (unknown keys and bad values, by the system's
//! parameter type and [`System::design`]), `N_c` against the model's limit
//! ([`System::max_control_steps`]), δ against the model's bound,
//! x0's length and X0 ([`System::check_x0`]), and the disturbance against
//! the model's `d_max`. Every role of a run resolves the same scenario file
//! the same way, so plant, controller and launcher agree on the design.

use super::{ParamInvalid, System};
use shared::contract::handshake::ModelFacts;
use shared::contract::ScenarioAnnouncement;
use shared::disturbance::DisturbanceSpec;
use shared::model::{BangBangDesign, Model, State};
use shared::scenario::{Scenario, ScenarioInvalid};
use shared::unicycle::Formulas;

/// A scenario's model, checked: the design, the start state and the
/// disturbance the simulated plant applies.
#[derive(Debug, Clone)]
pub struct ModelRun<D, const N: usize> {
    /// The design built from `[model.params]` and `delta`.
    pub design: D,
    /// The start state: the scenario's `x0` as given, or the model's
    /// default (not normalised: the simulator normalises it).
    pub x0: State<N>,
    /// The disturbance, within the model's bound.
    pub disturbance: DisturbanceSpec,
}

impl From<ScenarioInvalid> for ParamInvalid {
    fn from(error: ScenarioInvalid) -> Self {
        Self {
            key: error.key.to_string(),
            value: error.value,
            reason: error.reason,
        }
    }
}

/// The smallest component of a bound vector (the scalar `d_max` a
/// disturbance signal is checked against and scaled by).
pub fn smallest<const P: usize>(bound: &shared::model::Disturbance<P>) -> f64 {
    bound.iter().copied().fold(f64::INFINITY, f64::min)
}

/// The system's parameters from the scenario's `[model.params]` (the
/// top-level `formulas` key, kept for the unicycle, joins the table as
/// `formulas` when set to anything but its default and the table has none).
pub fn params_of<S, const N: usize, const M: usize, const P: usize>(
    system: &S,
    scenario: &Scenario,
) -> Result<S::Params, ParamInvalid>
where
    S: System<N, M, P>,
{
    let mut table = scenario.model.params.clone();
    if scenario.formulas != Formulas::default() && !table.contains_key("formulas") {
        table.insert(
            "formulas".into(),
            toml::Value::String(scenario.formulas.to_string()),
        );
    }
    let injected =
        !scenario.model.params.contains_key("formulas") && table.contains_key("formulas");
    params_from_table::<S, N, M, P>(system, table).map_err(|error| {
        // The top-level `formulas` (`--formulas`) is the unicycle's: a
        // model without that parameter refuses it under its own name.
        let formulas_refused = injected
            && toml::Value::Table(scenario.model.params.clone())
                .try_into::<S::Params>()
                .is_ok();
        if formulas_refused {
            return ParamInvalid {
                key: "formulas".into(),
                value: scenario.formulas.to_string(),
                reason: format!(
                    "model '{}' has no `formulas` parameter (the unicycle's): {}",
                    system.name(),
                    error.reason
                ),
            };
        }
        error
    })
}

/// The system's parameters from a `[model.params]` table; an unknown key or
/// a value of the wrong type is refused, naming it and the model.
fn params_from_table<S, const N: usize, const M: usize, const P: usize>(
    system: &S,
    table: toml::Table,
) -> Result<S::Params, ParamInvalid>
where
    S: System<N, M, P>,
{
    let text = toml::Value::Table(table.clone()).to_string();
    toml::Value::Table(table)
        .try_into::<S::Params>()
        .map_err(|error| ParamInvalid {
            key: "model.params".into(),
            value: text.trim().replace('\n', ", "),
            reason: error.message().to_string(),
        })
        .map_err(|mut invalid| {
            invalid.reason = format!("model '{}': {}", system.name(), invalid.reason);
            invalid
        })
}

/// The design a scenario whose `[model.params]` table is `table` (TOML
/// text; absent keys take their defaults) gives `system`, with the same
/// checks and errors: for a system's own tests of its parameters.
pub fn design_from_toml<S, const N: usize, const M: usize, const P: usize>(
    system: &S,
    table: &str,
) -> Result<S::Design, ParamInvalid>
where
    S: System<N, M, P>,
{
    let table: toml::Table = toml::from_str(table).map_err(|error| ParamInvalid {
        key: "model.params".into(),
        value: table.trim().to_string(),
        reason: error.message().to_string(),
    })?;
    system.design(&params_from_table::<S, N, M, P>(system, table)?, None)
}

/// The largest `N_c` a model of dimensions `N`, `M` accepts: the solver's
/// limit ([`shared::model::MAX_CONTROL_STEPS`]), and at most what fits its
/// `Λ` (`M (N + 1)` numbers per interval) into the controller's diagnostics
/// ([`shared::contract::LAMBDA_CAPACITY`]). The unicycle and the double
/// integrator have the solver's limit, 6; a model with `M (N + 1) > 10`
/// has less (`N = 5`, `M = 2`: 5).
pub const fn nc_limit<const N: usize, const M: usize>() -> usize {
    let fits = match shared::contract::LAMBDA_CAPACITY.checked_div(M * (N + 1)) {
        Some(fits) => fits,
        None => shared::model::MAX_CONTROL_STEPS,
    };
    if fits < shared::model::MAX_CONTROL_STEPS {
        fits
    } else {
        shared::model::MAX_CONTROL_STEPS
    }
}

/// `x0` of the scenario as the model's state: `N` numbers inside X0, or the
/// model's default if the scenario gives none.
pub fn x0_of<S, const N: usize, const M: usize, const P: usize>(
    system: &S,
    design: &S::Design,
    x0: &[f64],
) -> Result<State<N>, ParamInvalid>
where
    S: System<N, M, P>,
{
    if x0.is_empty() {
        return Ok(system.default_x0(design));
    }
    let invalid = |reason: String| ParamInvalid {
        key: "x0".into(),
        value: format!("{x0:?}"),
        reason,
    };
    if x0.len() != N {
        let names: Vec<&str> = system.state_components().iter().map(|c| c.name).collect();
        return Err(invalid(format!(
            "expected {N} numbers [{}] (model '{}'), got {}",
            names.join(", "),
            system.name(),
            x0.len()
        )));
    }
    let state = State::<N>::from_column_slice(x0);
    system.check_x0(design, &state).map_err(invalid)?;
    Ok(state)
}

/// Checks the model's part of `scenario` (which passed
/// [`Scenario::validate`]) and builds the design, x0 and disturbance.
pub fn resolve_model<S, const N: usize, const M: usize, const P: usize>(
    system: &S,
    scenario: &Scenario,
) -> Result<ModelRun<S::Design, N>, ParamInvalid>
where
    S: System<N, M, P>,
{
    let limit = system.max_control_steps().min(nc_limit::<N, M>());
    if scenario.nc > limit {
        return Err(ParamInvalid {
            key: "nc".into(),
            value: scenario.nc.to_string(),
            reason: format!(
                "model '{}' accepts N_c in 1..={limit} (its Λ has {} numbers per interval)",
                system.name(),
                M * (N + 1)
            ),
        });
    }
    let params = params_of(system, scenario)?;
    let design = system.design(&params, scenario.delta)?;
    let x0 = x0_of(system, &design, &scenario.x0)?;
    let disturbance = scenario
        .disturbance_spec_within(smallest(&design.disturbance_max()))
        .map_err(ParamInvalid::from)?;
    Ok(ModelRun {
        design,
        x0,
        disturbance,
    })
}

/// The single bound of every component of `lower`/`upper`, or NaN if the
/// components differ.
fn common<const M: usize>(values: &shared::model::Control<M>) -> f64 {
    values
        .iter()
        .copied()
        .reduce(|a, b| if a == b { a } else { f64::NAN })
        .unwrap_or(f64::NAN)
}

/// The run's announcement (the handshake) for `system`: x0, δ, U, d_max
/// and T_p from the design, the model's name, and the model's own fields
/// ([`System::announce`]).
pub fn announcement<S, const N: usize, const M: usize, const P: usize>(
    system: &S,
    scenario: &Scenario,
    run: &ModelRun<S::Design, N>,
) -> ScenarioAnnouncement
where
    S: System<N, M, P>,
{
    let design = &run.design;
    let delta_s = design.sampling_interval();
    let mut announcement = ScenarioAnnouncement::for_model(
        scenario,
        &ModelFacts {
            name: system.name(),
            x0: run.x0.as_slice(),
            delta_s,
            control_dim: M as u32,
            control_min: common(&design.control_min()),
            control_max: common(&design.control_max()),
            d_max: smallest(&design.disturbance_max()),
            prediction_horizon_s: design.prediction_steps() as f64 * delta_s,
        },
    );
    system.announce(design, &mut announcement);
    announcement
}

/// Whether `S` is `T` (the roles that are not generic yet run the
/// unicycle's own code for the unicycle).
pub(crate) fn is<S: 'static, T: 'static>() -> bool {
    std::any::TypeId::of::<S>() == std::any::TypeId::of::<T>()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_nc_limit_is_the_solvers_unless_lambda_does_not_fit_the_diagnostics() {
        assert_eq!(
            nc_limit::<3, 2>(),
            shared::model::MAX_CONTROL_STEPS,
            "unicycle"
        );
        assert_eq!(
            nc_limit::<2, 1>(),
            shared::model::MAX_CONTROL_STEPS,
            "double integrator"
        );
        // 2 × 6 = 12 numbers per interval: 64 / 12 = 5 intervals fit.
        assert_eq!(nc_limit::<5, 2>(), 5);
        assert_eq!(nc_limit::<15, 4>(), 1);
        for nc in 1..=nc_limit::<5, 2>() {
            assert!(nc * 2 * 6 <= shared::contract::LAMBDA_CAPACITY);
        }
    }
}
