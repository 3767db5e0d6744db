//! The recorder role for a system: its description as the recorder needs
//! it ([`recorder::model::RecordingModel`], plain data), so the recorder's
//! field names, schemas, scene and layout follow the model while the
//! recorder crate knows nothing of the solver or of the system's crate.

use super::System;
use crate::exit;
use recorder::cli::{RecorderArgs, RecorderCommand};
use recorder::layout::SceneKind;
use recorder::model::RecordingModel;
use std::path::Path;
use std::process::ExitCode;

/// The description of `system` with `design`, `params` in force.
pub fn recording_model<S, const N: usize, const M: usize, const P: usize>(
    system: &S,
    design: &S::Design,
    params: &S::Params,
) -> RecordingModel
where
    S: System<N, M, P>,
{
    use shared::model::BangBangDesign;
    let params = toml::Table::try_from(params)
        .map(|table| {
            table
                .into_iter()
                .map(|(key, value)| (key, value.to_string()))
                .collect()
        })
        .unwrap_or_default();
    RecordingModel {
        name: system.name().to_string(),
        state: system.state_components().to_vec(),
        control: system.control_components().to_vec(),
        disturbance: system.disturbance_components().to_vec(),
        drawing: system.drawing(design),
        delta_s: design.sampling_interval(),
        params,
    }
}

/// The parameters and design a recording of `system` runs with: the
/// scenario's `[model.params]` and `delta` (defaults without a scenario).
/// A file that cannot be read or parsed gives the defaults here: the
/// recorder reads it again and reports the error in its own words.
fn design_for<S, const N: usize, const M: usize, const P: usize>(
    system: &S,
    scenario: Option<&Path>,
) -> anyhow::Result<(S::Design, S::Params)>
where
    S: System<N, M, P>,
{
    let parsed = scenario.and_then(|path| {
        let text = std::fs::read_to_string(path).ok()?;
        shared::scenario::Scenario::parse_unvalidated(&text, &path.display().to_string())
            .ok()
            .map(|scenario| (path, scenario))
    });
    let (params, delta) = match parsed {
        None => (S::Params::default(), None),
        Some((path, scenario)) => {
            let params: S::Params =
                scenario
                    .model
                    .params
                    .clone()
                    .try_into()
                    .map_err(|e: toml::de::Error| {
                        exit::bad_input(format!(
                            "--scenario {}: model.params: {}",
                            path.display(),
                            e.message()
                        ))
                    })?;
            (params, scenario.delta)
        }
    };
    let design = system
        .design(&params, delta)
        .map_err(|e| exit::bad_input(format!("model '{}': {e}", system.name())))?;
    Ok((design, params))
}

/// Runs the recorder (`record`, `inspect`, `verify`, `recover`, `layout`)
/// for `system`; `scene` is [`SceneKind::Unicycle`] only for the built-in
/// unicycle, whose recordings keep their shipped encoder.
pub fn run<S, const N: usize, const M: usize, const P: usize>(
    system: &S,
    args: RecorderArgs,
    scene: SceneKind,
) -> anyhow::Result<ExitCode>
where
    S: System<N, M, P>,
{
    // The unicycle's recording takes its parameters from the scenario as
    // it always has; its description only gives the layout.
    let scenario = match &args.command {
        RecorderCommand::Record(record) if scene == SceneKind::Described => record.scenario.clone(),
        _ => None,
    };
    let (design, params) = design_for(system, scenario.as_deref())?;
    let model = recording_model(system, &design, &params);
    recorder::cli::run_with(args, &model, scene)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::system::unicycle::UnicycleSystem;

    /// `docs/foxglove-layout.json` is the unicycle's generated layout (one
    /// source). `MMPC_UPDATE_GOLDEN=1` rewrites it from the generator.
    #[test]
    fn the_shipped_layout_is_the_unicycles_generated_one() {
        let params = Default::default();
        let design = UnicycleSystem.design(&params, None).expect("design");
        let model = recording_model(&UnicycleSystem, &design, &params);
        let generated = recorder::layout::layout_text(&model, SceneKind::Unicycle);
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/docs/foxglove-layout.json");
        if std::env::var_os("MMPC_UPDATE_GOLDEN").is_some() {
            std::fs::write(path, &generated).expect("write the layout");
        }
        let shipped = std::fs::read_to_string(path).expect("docs/foxglove-layout.json");
        assert!(
            shipped == generated,
            "docs/foxglove-layout.json is not `minmax-mpc recorder layout`'s output: regenerate it with MMPC_UPDATE_GOLDEN=1 cargo test --release --lib layout"
        );
    }

    #[test]
    fn the_unicycles_description_names_its_fields_and_delta() {
        let params = Default::default();
        let design = UnicycleSystem.design(&params, None).expect("design");
        let model = recording_model(&UnicycleSystem, &design, &params);
        assert_eq!(model.name, "unicycle");
        let names: Vec<&str> = model.state_names().collect();
        assert_eq!(names, ["x", "y", "theta"]);
        assert_eq!(
            model.delta_s,
            shared::unicycle::UnicycleParams::default().delta
        );
        assert_eq!(model.params["formulas"], "\"corrected\"");
    }
}
