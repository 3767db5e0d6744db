//! What a recording says about its run: the `run` metadata record and the
//! scenario attachment.
//!
//! The metadata is what `recorder inspect` prints and Foxglove shows under
//! "Metadata": run id, mode, policy, `N_c`, the model parameters actually in
//! force (δ included), the project version and the git revision the binary
//! was built from. The scenario file itself is attached verbatim, so the run
//! can be repeated from the recording alone.

use crate::model::RecordingModel;
use shared::scenario::Scenario;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The project version (`CARGO_PKG_VERSION` of the workspace).
pub const PROJECT_VERSION: &str = env!("CARGO_PKG_VERSION");

/// The git revision the binary was built from (`-dirty` if tracked files
/// had changes), or `unknown`.
pub const GIT_REVISION: &str = env!("MINMAX_GIT_REVISION");

/// Name of the run metadata record.
pub const RUN_METADATA: &str = "run";
/// Name of the summary metadata record written at the end.
pub const SUMMARY_METADATA: &str = "recorder_summary";
/// Name of the scenario attachment.
pub const SCENARIO_ATTACHMENT: &str = "scenario.toml";
/// Media type of the scenario attachment.
pub const SCENARIO_MEDIA_TYPE: &str = "application/toml";

fn lowercase_debug(value: impl std::fmt::Debug) -> String {
    format!("{value:?}").to_lowercase()
}

/// The metadata key that names the recording's model.
pub const MODEL_KEY: &str = "model";

/// The model a recording's `run` metadata names (`None`: the key is
/// absent, as in recordings made before models were chosen, which are all
/// of the unicycle).
pub fn model_of(run_metadata: &BTreeMap<String, String>) -> Option<&str> {
    run_metadata.get(MODEL_KEY).map(String::as_str)
}

/// The `run` metadata entries for `scenario` recorded under `run_id`.
/// `scenario_source` says where the scenario came from (a path, or that the
/// defaults were used). `model`: the described model of the run (its name,
/// δ and `model.params.*` in place of the unicycle's parameters), `None`
/// for the unicycle.
pub fn run_metadata(
    run_id: &str,
    scenario: &Scenario,
    scenario_source: &str,
    flush_interval_s: f64,
    model: Option<&RecordingModel>,
) -> BTreeMap<String, String> {
    let params = scenario.params();
    let mut entries = BTreeMap::new();
    let mut put = |key: &str, value: String| {
        entries.insert(key.to_string(), value);
    };
    put("run_id", run_id.to_string());
    put(
        MODEL_KEY,
        model.map_or_else(|| "unicycle".to_string(), |m| m.name.clone()),
    );
    put("mode", lowercase_debug(scenario.mode));
    put("policy", lowercase_debug(scenario.policy));
    put("nc", scenario.nc.to_string());
    put("adversary", lowercase_debug(scenario.adversary));
    put("disturbance", scenario.disturbance.clone());
    put("plant", lowercase_debug(scenario.plant));
    put("x0", format!("{:?}", scenario.x0));
    put("t_max_s", scenario.t_max.to_string());
    match model {
        None => {
            put("formulas", params.formulas.to_string());
            put("delta_s", params.delta.to_string());
            put(
                "prediction_horizon_s",
                params.prediction_horizon.to_string(),
            );
            put("d_max", params.d_max.to_string());
            put("radius", params.radius.to_string());
            put("eps0", params.eps0.to_string());
            put("eps1", params.eps1.to_string());
            put("eps2", params.eps2.to_string());
        }
        Some(model) => {
            put("delta_s", model.delta_s.to_string());
            let names = |c: &[shared::describe::Component]| {
                c.iter()
                    .map(|c| format!("{} [{}]", c.name, c.unit))
                    .collect::<Vec<_>>()
                    .join(", ")
            };
            put("state_components", names(&model.state));
            put("control_components", names(&model.control));
            put("disturbance_components", names(&model.disturbance));
            for (key, value) in &model.params {
                put(&format!("model.params.{key}"), value.clone());
            }
        }
    }
    put(
        "watchdog_timeout_s",
        scenario.watchdog_timeout_s().to_string(),
    );
    put("scenario_source", scenario_source.to_string());
    put("project_version", PROJECT_VERSION.to_string());
    put("git_revision", GIT_REVISION.to_string());
    put("recorder_flush_interval_s", flush_interval_s.to_string());
    put(
        "time_convention",
        match scenario.mode {
            shared::scenario::ClockMode::Lockstep => "lockstep: log_time = publish_time = run start + t_k (plant clock, Unix ns), so playback runs at the simulated speed",
            shared::scenario::ClockMode::Realtime => "realtime: log_time = when the recorder received the message (wall clock, Unix ns); publish_time = run start + t_k (plant clock, Unix ns)",
        }
        .to_string(),
    );
    entries
}

/// The file of segment `index` of a recording whose first segment is
/// `base`: `base` itself for 0, else `<stem>.seg<index>.<ext>` next to it
/// (`run-x.mcap`, `run-x.seg1.mcap`, `run-x.seg2.mcap`, …).
pub fn segment_path(base: &Path, index: u32) -> PathBuf {
    if index == 0 {
        return base.to_path_buf();
    }
    let stem = base
        .file_stem()
        .map_or_else(String::new, |s| s.to_string_lossy().into_owned());
    let name = match base.extension() {
        Some(ext) => format!("{stem}.seg{index}.{}", ext.to_string_lossy()),
        None => format!("{stem}.seg{index}"),
    };
    base.with_file_name(name)
}

/// The first segment of `base` whose file does not exist yet: a restarted
/// recorder continues the run there. Returns its index and path.
pub fn next_segment(base: &Path) -> (u32, PathBuf) {
    let mut index = 0;
    while segment_path(base, index).exists() {
        index += 1;
    }
    (index, segment_path(base, index))
}

/// The metadata entries that link segment `index` of `base` to the run:
/// `segment_index`, `first_segment` and `previous_segment` (file names;
/// empty for the first segment).
pub fn segment_metadata(base: &Path, index: u32) -> BTreeMap<String, String> {
    let name = |p: PathBuf| {
        p.file_name()
            .map_or_else(String::new, |n| n.to_string_lossy().into_owned())
    };
    let mut entries = BTreeMap::new();
    entries.insert("segment_index".to_string(), index.to_string());
    entries.insert("first_segment".to_string(), name(segment_path(base, 0)));
    let previous = match index {
        0 => String::new(),
        i => name(segment_path(base, i - 1)),
    };
    entries.insert("previous_segment".to_string(), previous);
    entries
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn segments_are_numbered_next_to_the_first_and_linked_backwards() {
        let base = Path::new("/runs/r1/r1.mcap");
        assert_eq!(segment_path(base, 0), base);
        assert_eq!(segment_path(base, 2), Path::new("/runs/r1/r1.seg2.mcap"));
        let entries = segment_metadata(base, 2);
        assert_eq!(entries["segment_index"], "2");
        assert_eq!(entries["previous_segment"], "r1.seg1.mcap");
        assert_eq!(entries["first_segment"], "r1.mcap");
        assert_eq!(segment_metadata(base, 0)["previous_segment"], "");
    }

    #[test]
    fn the_next_segment_is_the_first_free_file() {
        let dir = std::env::temp_dir().join(format!("mmpc-seg-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let base = dir.join("r.mcap");
        let _ = std::fs::remove_file(&base);
        assert_eq!(next_segment(&base).0, 0);
        std::fs::write(&base, b"x").unwrap();
        assert_eq!(next_segment(&base), (1, dir.join("r.seg1.mcap")));
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn metadata_names_the_run_and_the_build() {
        let scenario = Scenario::default();
        let entries = run_metadata("r1", &scenario, "defaults", 1.0, None);
        assert_eq!(entries["run_id"], "r1");
        assert_eq!(model_of(&entries), Some("unicycle"));
        let policy = format!("{:?}", scenario.policy).to_lowercase();
        assert!(policy == "kaux" || policy == "mpc");
        assert_eq!(entries["policy"], policy);
        assert_eq!(entries["nc"], scenario.nc.to_string());
        assert_eq!(entries["delta_s"], scenario.params().delta.to_string());
        assert!(!entries["git_revision"].is_empty());
        assert_eq!(entries["project_version"], PROJECT_VERSION);
    }

    #[test]
    fn the_unicycles_table_formulas_are_the_recorded_formulas() {
        let scenario = Scenario::from_toml_str(
            "[model]\nname = \"unicycle\"\n[model.params]\nformulas = \"literal\"",
        )
        .expect("valid");
        let entries = run_metadata("r3", &scenario, "defaults", 1.0, None);
        assert_eq!(entries["formulas"], "literal");
        assert_eq!(
            entries["eps1"],
            shared::unicycle::UnicycleParams::paper(shared::unicycle::Formulas::Literal)
                .eps1
                .to_string()
        );
    }

    #[test]
    fn a_described_models_metadata_names_it_and_its_parameters() {
        let mut model = crate::model::tests::two_state();
        model.params.insert("mass".into(), "2.5".into());
        let entries = run_metadata("r2", &Scenario::default(), "defaults", 1.0, Some(&model));
        assert_eq!(model_of(&entries), Some("cart"));
        assert_eq!(entries["model.params.mass"], "2.5");
        assert_eq!(entries["delta_s"], "0.05");
        assert_eq!(entries["state_components"], "p [m], v [m/s]");
        assert!(!entries.contains_key("radius"), "no unicycle parameter");
    }
}
