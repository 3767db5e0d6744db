//! The controller a replay talks to, configured as the recorded one was.
//!
//! The configuration comes from the recording itself: the `scenario.toml`
//! attachment (the resolved scenario the launcher wrote, so formulas, δ,
//! policy, `N_c` and adversary are exactly those of the run), or, for a
//! file without it, the `run` metadata record (`policy`, `nc`,
//! `adversary`, `delta_s`, and the model's parameters: the unicycle's
//! `formulas`, another model's `model.params.*`). Flags then override single
//! values, which is how a replay checks a *changed* controller against a
//! recording. The run id is always replaced, so the replay never talks to a
//! live run, and the model is the one the replay runs (the recording's, or
//! `--model`), so the controller it starts runs that system.

use crate::exit::bad_input;
use recorder::read::RecordedRun;
use shared::scenario::{AdversaryKind, PolicyKind, Scenario};

/// Values the replay changes in the recorded configuration.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Overrides {
    /// Another policy.
    pub policy: Option<PolicyKind>,
    /// Another `N_c`.
    pub nc: Option<usize>,
    /// Another adversary.
    pub adversary: Option<AdversaryKind>,
}

/// The recorded run's scenario, with `overrides` applied, `run_id` as its
/// run id and `model` as its model's name, validated (what holds for every
/// model; the model's own checks are the caller's). Every error is bad
/// input naming the file and the key.
pub fn controller_scenario(
    run: &RecordedRun,
    overrides: &Overrides,
    run_id: &str,
    model: &str,
) -> anyhow::Result<Scenario> {
    let file = run.path.display();
    let mut scenario = match &run.scenario_toml {
        Some(text) => Scenario::parse_unvalidated(text, &format!("{file} (scenario.toml)"))
            .map_err(|e| bad_input(e.to_string()))?,
        None if !run.run_metadata.is_empty() => from_metadata(run)?,
        None => {
            return Err(bad_input(format!(
                "{file}: no 'scenario.toml' attachment and no 'run' metadata record, \
                 so the recorded controller's configuration is unknown"
            )))
        }
    };
    if let Some(policy) = overrides.policy {
        scenario.policy = policy;
    }
    if let Some(nc) = overrides.nc {
        scenario.nc = nc;
    }
    if let Some(adversary) = overrides.adversary {
        scenario.adversary = adversary;
    }
    scenario.run_id = run_id.to_string();
    scenario.model.name = model.to_string();
    scenario.validate().map_err(|e| {
        bad_input(format!(
            "controller configuration (from {file} and flags): {e}"
        ))
    })?;
    Ok(scenario)
}

/// The controller's part of a scenario from the `run` metadata record.
fn from_metadata(run: &RecordedRun) -> anyhow::Result<Scenario> {
    let file = run.path.display();
    let get = |key: &str| {
        run.run_metadata
            .get(key)
            .map(String::as_str)
            .ok_or_else(|| bad_input(format!("{file}: metadata 'run' has no key '{key}'")))
    };
    let invalid =
        |key: &str, value: &str| bad_input(format!("{file}: metadata 'run' {key} = '{value}'"));
    let policy = match get("policy")? {
        "kaux" => PolicyKind::Kaux,
        "mpc" => PolicyKind::Mpc,
        other => return Err(invalid("policy", other)),
    };
    let nc = get("nc")?;
    let adversary = match get("adversary")? {
        "default" => AdversaryKind::Default,
        "strong" => AdversaryKind::Strong,
        other => return Err(invalid("adversary", other)),
    };
    let delta = get("delta_s")?;
    // Only the unicycle's metadata has `formulas`; another model's
    // parameters are its `model.params.KEY = VALUE` entries, each value a
    // TOML literal as the recorder wrote it.
    let formulas = match run.run_metadata.get("formulas") {
        Some(formulas) => formulas
            .parse()
            .map_err(|_| invalid("formulas", formulas))?,
        None => shared::unicycle::Formulas::default(),
    };
    let mut params = toml::Table::new();
    for (key, value) in &run.run_metadata {
        if let Some(name) = key.strip_prefix("model.params.") {
            let parsed: toml::Table =
                toml::from_str(&format!("v = {value}")).map_err(|_| invalid(key, value))?;
            if let Some(value) = parsed.get("v") {
                params.insert(name.to_string(), value.clone());
            }
        }
    }
    let mut scenario = Scenario {
        policy,
        nc: nc.parse().map_err(|_| invalid("nc", nc))?,
        adversary,
        formulas,
        delta: Some(delta.parse().map_err(|_| invalid("delta_s", delta))?),
        ..Scenario::default()
    };
    scenario.model.params = params;
    Ok(scenario)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::BTreeMap;

    fn run(scenario_toml: Option<&str>, metadata: &[(&str, &str)]) -> RecordedRun {
        RecordedRun {
            path: "rec.mcap".into(),
            states: Vec::new(),
            commands: Vec::new(),
            run_metadata: metadata
                .iter()
                .map(|(k, v)| (k.to_string(), v.to_string()))
                .collect::<BTreeMap<_, _>>(),
            scenario_toml: scenario_toml.map(str::to_string),
            complete: true,
            incomplete_reason: None,
        }
    }

    #[test]
    fn the_attachment_configures_the_controller_and_flags_override_it() {
        let recorded = run(
            Some("run_id = \"old\"\npolicy = \"mpc\"\nnc = 3\ndelta = 0.01\n"),
            &[],
        );
        let s = controller_scenario(&recorded, &Overrides::default(), "new", "unicycle")
            .expect("valid");
        assert_eq!((s.policy, s.nc, s.delta), (PolicyKind::Mpc, 3, Some(0.01)));
        assert_eq!(s.run_id, "new");
        let changed = Overrides {
            policy: Some(PolicyKind::Kaux),
            nc: Some(1),
            adversary: Some(AdversaryKind::Strong),
        };
        let s = controller_scenario(&recorded, &changed, "new", "unicycle").expect("valid");
        assert_eq!(
            (s.policy, s.nc, s.adversary),
            (PolicyKind::Kaux, 1, AdversaryKind::Strong)
        );
    }

    #[test]
    fn without_an_attachment_the_metadata_is_used() {
        let recorded = run(
            None,
            &[
                ("policy", "kaux"),
                ("nc", "1"),
                ("adversary", "strong"),
                ("formulas", "literal"),
                ("delta_s", "0.012"),
            ],
        );
        let s =
            controller_scenario(&recorded, &Overrides::default(), "r", "unicycle").expect("valid");
        assert_eq!(s.policy, PolicyKind::Kaux);
        assert_eq!(s.delta, Some(0.012));
        assert_eq!(s.formulas.to_string(), "literal");
        assert_eq!(s.model.name, "unicycle");
    }

    #[test]
    fn another_models_metadata_gives_its_parameters_and_name() {
        let recorded = run(
            None,
            &[
                ("model", "double_integrator"),
                ("policy", "mpc"),
                ("nc", "1"),
                ("adversary", "default"),
                ("delta_s", "0.05"),
                ("model.params.d_max", "0.25"),
                ("model.params.label", "\"a\""),
            ],
        );
        let s = controller_scenario(&recorded, &Overrides::default(), "r", "double_integrator")
            .expect("valid without formulas");
        assert_eq!(s.model.name, "double_integrator");
        assert_eq!(s.model.params["d_max"], toml::Value::Float(0.25));
        assert_eq!(s.model.params["label"], toml::Value::String("a".into()));
        let bad = run(
            None,
            &[
                ("policy", "mpc"),
                ("nc", "1"),
                ("adversary", "default"),
                ("delta_s", "0.05"),
                ("model.params.d_max", "[unclosed"),
            ],
        );
        let text = controller_scenario(&bad, &Overrides::default(), "r", "m")
            .expect_err("not a TOML value")
            .to_string();
        assert!(text.contains("model.params.d_max = '[unclosed'"), "{text}");
    }

    #[test]
    fn bad_configurations_name_the_file_and_the_key() {
        let none = controller_scenario(&run(None, &[]), &Overrides::default(), "r", "unicycle");
        let text = none.expect_err("unknown configuration").to_string();
        assert!(
            text.contains("rec.mcap") && text.contains("scenario.toml"),
            "{text}"
        );
        let bad_nc = Overrides {
            nc: Some(0),
            ..Overrides::default()
        };
        let text = controller_scenario(&run(Some(""), &[]), &bad_nc, "r", "unicycle")
            .expect_err("nc 0")
            .to_string();
        assert!(text.contains("nc"), "{text}");
        let text = controller_scenario(
            &run(None, &[("policy", "pid")]),
            &Overrides::default(),
            "r",
            "unicycle",
        )
        .expect_err("bad policy")
        .to_string();
        assert!(text.contains("policy = 'pid'"), "{text}");
    }
}
