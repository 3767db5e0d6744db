//! What a recording says about its run: the `run` metadata record and the
//! scenario attachment.
//!
//! The metadata is what `recorder inspect` prints and Foxglove shows under
//! "Metadata": run id, mode, policy, `N_c`, the model parameters actually in
//! force (δ included), the project version and the git revision the binary
//! was built from. The scenario file itself is attached verbatim, so the run
//! can be repeated from the recording alone.

use shared::scenario::Scenario;
use std::collections::BTreeMap;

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

/// The `run` metadata entries for `scenario` recorded under `run_id`.
/// `scenario_source` says where the scenario came from (a path, or that the
/// defaults were used).
pub fn run_metadata(
    run_id: &str,
    scenario: &Scenario,
    scenario_source: &str,
    flush_interval_s: f64,
) -> BTreeMap<String, String> {
    let params = scenario.params();
    let mut entries = BTreeMap::new();
    let mut put = |key: &str, value: String| {
        entries.insert(key.to_string(), value);
    };
    put("run_id", run_id.to_string());
    put("mode", lowercase_debug(scenario.mode));
    put("policy", lowercase_debug(scenario.policy));
    put("nc", scenario.nc.to_string());
    put("adversary", lowercase_debug(scenario.adversary));
    put("disturbance", scenario.disturbance.clone());
    put("plant", lowercase_debug(scenario.plant));
    put("x0", format!("{:?}", scenario.x0));
    put("t_max_s", scenario.t_max.to_string());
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
        "log_time = when the recorder received the sample (Unix ns); publish_time = the sample's own time t_k (plant clock, ns)"
            .to_string(),
    );
    entries
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn metadata_names_the_run_and_the_build() {
        let scenario = Scenario::default();
        let entries = run_metadata("r1", &scenario, "defaults", 1.0);
        assert_eq!(entries["run_id"], "r1");
        let policy = format!("{:?}", scenario.policy).to_lowercase();
        assert!(policy == "kaux" || policy == "mpc");
        assert_eq!(entries["policy"], policy);
        assert_eq!(entries["nc"], scenario.nc.to_string());
        assert_eq!(entries["delta_s"], scenario.params().delta.to_string());
        assert!(!entries["git_revision"].is_empty());
        assert_eq!(entries["project_version"], PROJECT_VERSION);
    }
}
