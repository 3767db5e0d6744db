//! The run scenario: everything that defines one run of the three-process
//! system, as one validated value.
//!
//! The launcher builds it from defaults, an optional `--config FILE.toml` and
//! the command-line flags (in that order of precedence, last wins), writes the
//! resolved scenario into the run directory and hands that file to the
//! recorder, which attaches it to the MCAP. Keeping it in `shared` means the
//! recorder and any tool read the same struct the launcher wrote.
//!
//! Unknown keys are errors (`deny_unknown_fields`), and [`Scenario::validate`]
//! names the key and the value of the first out-of-range entry, so a typo in
//! a TOML file never silently falls back to a default.
//!
//! The scenario knows no model: what depends on the model — `x0`'s length
//! and X0, δ's bound, the disturbance bound, `[model.params]` — is checked
//! by the system the run names (`minmax_mpc::system::resolve_model` in the
//! root crate), with errors that name the key and the value the same way.
//! `validate` checks what holds for every model (finite numbers, ranges of
//! the run's own settings). The unicycle-only helpers ([`Scenario::params`],
//! [`Scenario::unicycle_x0`]) serve the unicycle's own tools.
//!
//! ```
//! use shared::scenario::Scenario;
//! let scenario = Scenario::from_toml_str("run_id = \"r1\"\nx0 = [0.5, 0.0, 1.0]\nmode = \"lockstep\"").unwrap();
//! assert_eq!(scenario.x0, [0.5, 0.0, 1.0]);
//! // x0 unset: the model's default start (the model checks length and X0).
//! assert!(Scenario::from_toml_str("mode = \"lockstep\"").unwrap().x0.is_empty());
//! assert!(Scenario::from_toml_str("t_max = -1").is_err());
//! assert!(Scenario::from_toml_str("tmax = 1").is_err());
//! ```

use crate::contract::{validate_run_id, LAMBDA_CAPACITY};
use crate::disturbance::DisturbanceSpec;
use crate::model::MAX_CONTROL_STEPS;
use crate::unicycle::{Formulas, UnicycleParams};
use clap::ValueEnum;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use thiserror::Error;

/// The largest `N_c` a run accepts: the solver's limit
/// ([`MAX_CONTROL_STEPS`]), and at most what fits Λ into
/// [`crate::contract::Diagnostics`] (8 `f64`s per interval for the
/// unicycle).
pub const NC_MAX: usize = if MAX_CONTROL_STEPS < LAMBDA_CAPACITY / 8 {
    MAX_CONTROL_STEPS
} else {
    LAMBDA_CAPACITY / 8
};

/// Longest accepted watchdog timeout, seconds. The watchdog exists to stop
/// a robot that hears no fresh command; a timeout longer than this lets it
/// drive blind for longer than any controller here plans ahead
/// (T_p = 2π/3 s of the unicycle is the whole prediction).
pub const WATCHDOG_TIMEOUT_MAX_S: f64 = 1.0;

/// The most solver threads a scenario may ask for (the solver's own limit).
pub const THREADS_MAX: usize = 64;

/// Which feedback the controller applies: the scenario's `policy`, the
/// `--policy` flag and the kind of the controller's policy, one type.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum PolicyKind {
    /// The auxiliary law `k_aux` (`Λ = 0` everywhere).
    Kaux,
    /// The robust min–max MPC.
    #[default]
    Mpc,
}

/// Which disturbance family the MPC's maximiser searches (the scenario's
/// `adversary` and the `--adversary` flag).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum AdversaryKind {
    /// The default scenario tree (fast).
    #[default]
    Default,
    /// The stronger, slower adversary.
    Strong,
}

/// Who owns the clock (the scenario's `mode` and the `--mode` flag).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum ClockMode {
    /// The plant samples every δ of wall time against absolute deadlines.
    #[default]
    Realtime,
    /// The plant advances one interval per answered sample, as fast as the
    /// controller allows; deterministic.
    Lockstep,
}

/// Where the plant comes from (the scenario's `plant` and the `--plant` flag).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum PlantSource {
    /// The launcher starts the simulator (`minmax-mpc plant`).
    #[default]
    Sim,
    /// An external plant speaking the contract; the launcher waits for it.
    External,
}

/// One run. Every field has a default, so a TOML file may give any subset.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Scenario {
    /// Run id: the service prefix `mmpc/<run_id>/` and the file stem of the
    /// recording. Empty means "let the launcher generate one".
    pub run_id: String,
    /// Initial state, one number per state component of the model (the
    /// unicycle: `[x m, y m, θ rad]`, `‖(x, y)‖ ≤ R`); the model checks
    /// the length and X0. Empty (absent): the model's default start.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub x0: Vec<f64>,
    /// Feedback policy.
    pub policy: PolicyKind,
    /// `N_c`, control horizon in intervals (MPC only), `1..=NC_MAX`.
    pub nc: usize,
    /// The MPC's adversary.
    pub adversary: AdversaryKind,
    /// Solver threads (MPC only), `1..=THREADS_MAX`; the results are the
    /// same for every value.
    pub threads: usize,
    /// Disturbance the simulated plant applies: `none`, `const:D`, `random:SEED`.
    pub disturbance: String,
    /// Clock mode.
    pub mode: ClockMode,
    /// Stop after this many seconds of plant time if Θ is not reached.
    pub t_max: f64,
    /// Which version of the paper's formulas.
    pub formulas: Formulas,
    /// δ, seconds (default: the bound of Section VI-E).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub delta: Option<f64>,
    /// Plant watchdog timeout, seconds (realtime; default 2δ).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub watchdog_timeout: Option<f64>,
    /// Simulator or external plant.
    pub plant: PlantSource,
    /// Which registered system runs, and its parameters: `model = "NAME"`,
    /// or a `[model]` table with `name` and a `[model.params]` table (read
    /// by the system's own parameter type). Absent: the binary's default
    /// system.
    #[serde(skip_serializing_if = "ModelChoice::is_unset")]
    pub model: ModelChoice,
}

/// The scenario's model: a registered system's name and its parameter
/// table (validated by that system, not here: the contract knows no model).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ModelChoice {
    /// The system's name; empty means the binary's default system.
    pub name: String,
    /// `[model.params]`, as written.
    pub params: toml::Table,
}

impl ModelChoice {
    /// Neither a name nor parameters.
    pub fn is_unset(&self) -> bool {
        self.name.is_empty() && self.params.is_empty()
    }
}

#[derive(Deserialize)]
#[serde(untagged)]
enum ModelChoiceRepr {
    Name(String),
    Table(ModelTable),
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct ModelTable {
    #[serde(default)]
    name: String,
    #[serde(default)]
    params: toml::Table,
}

impl<'de> Deserialize<'de> for ModelChoice {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        Ok(match ModelChoiceRepr::deserialize(deserializer).map_err(|_| {
            serde::de::Error::custom(
                "model: expected a name (model = \"NAME\") or a table with `name` and `params` ([model] name = \"NAME\", [model.params] ...)",
            )
        })? {
            ModelChoiceRepr::Name(name) => Self {
                name,
                params: toml::Table::new(),
            },
            ModelChoiceRepr::Table(table) => Self {
                name: table.name,
                params: table.params,
            },
        })
    }
}

impl Serialize for ModelChoice {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        if self.params.is_empty() {
            serializer.serialize_str(&self.name)
        } else {
            ModelTable {
                name: self.name.clone(),
                params: self.params.clone(),
            }
            .serialize(serializer)
        }
    }
}

/// The demo's start state: on the rim of `X` at `(R, 0)` with `R = 1`,
/// heading `θ = 0`, i.e. facing straight away from `Θ`. From here the
/// methods differ: `k_aux` turns on the spot to face `Θ`, drives in, then
/// turns again to meet the heading bound `ε2`; the MPC drives straight in
/// backwards (under the default disturbance, `sim`: cost 0.21 vs 20.2, `Θ`
/// at 0.57 s vs 4.3 s).
pub const DEMO_X0: [f64; 3] = [1.0, 0.0, 0.0];

/// The demo's disturbance: the constant `d = −d_max` (the wheels 20% slow),
/// the bound the robust design is built against. A constant is
/// deterministic and the same in realtime and lockstep, and it is the
/// `const:-0.2` row of the experiments' table.
pub const DEMO_DISTURBANCE: &str = "const:-0.2";

impl Default for Scenario {
    fn default() -> Self {
        Self {
            run_id: String::new(),
            x0: Vec::new(),
            policy: PolicyKind::default(),
            nc: 2,
            adversary: AdversaryKind::default(),
            threads: 1,
            disturbance: DEMO_DISTURBANCE.to_string(),
            mode: ClockMode::default(),
            t_max: 20.0,
            formulas: Formulas::default(),
            delta: None,
            watchdog_timeout: None,
            plant: PlantSource::default(),
            model: ModelChoice::default(),
        }
    }
}

/// A scenario value is out of range. Names the TOML key (which is also the
/// flag name with `_` for `-`).
#[derive(Debug, Clone, PartialEq, Error)]
#[error("{key} = {value}: {reason}")]
pub struct ScenarioInvalid {
    /// The key.
    pub key: &'static str,
    /// The value as given.
    pub value: String,
    /// Why it is rejected.
    pub reason: String,
}

/// Bad input to a process (a flag or scenario value): the message names the
/// flag or key and the value. The binary maps it to exit code 2.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
#[error("{0}")]
pub struct BadInput(pub String);

/// A scenario file cannot be loaded.
#[derive(Debug, Error)]
pub enum ScenarioLoadError {
    /// The file cannot be read.
    #[error("cannot read scenario {path}: {source}")]
    Read {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// Not valid TOML, an unknown key or a value of the wrong type (the
    /// message from `toml` names the key and line).
    #[error("scenario {origin}: {message}")]
    Parse {
        /// The file, or `<string>`.
        origin: String,
        /// The parser's message.
        message: String,
    },
    /// Parsed, but a value is out of range.
    #[error("scenario {origin}: {source}")]
    Invalid {
        /// The file, or `<string>`.
        origin: String,
        /// What is wrong.
        source: ScenarioInvalid,
    },
}

/// " (line N: '…')" for a parse error at byte `at`. If the line is not
/// the one whose `key = value` the error is in (an unclosed `x0 = [` is
/// only noticed on a later line, or at the end of the file), the line
/// that opened the value is quoted first: that is the one to fix.
fn quote_toml_position(text: &str, at: usize) -> String {
    let at = at.min(text.len());
    let lines: Vec<&str> = text.split('\n').collect();
    let index = text[..at].matches('\n').count();
    let here = lines.get(index).copied().unwrap_or("").trim();
    // Brackets still open at the start of the error's line, counted from
    // the `key = ` that opened them (strings and comments skipped).
    let mut depth = 0i64;
    let mut opened_at = None;
    for (i, line) in lines.iter().enumerate().take(index) {
        let line = line.trim();
        let value = if depth == 0 {
            match line.split_once('=') {
                Some((_, value)) if !line.starts_with('[') && !line.starts_with('#') => {
                    opened_at = Some(i);
                    value
                }
                _ => continue,
            }
        } else {
            line
        };
        depth += bracket_balance(value);
        if depth <= 0 {
            depth = 0;
            opened_at = None;
        }
    }
    match opened_at {
        Some(i) if depth > 0 => format!(
            " (in the value that starts at line {}: '{}', still open where the parser stopped, line {}: '{here}')",
            i + 1,
            lines[i].trim(),
            index + 1
        ),
        _ => format!(" (line {}: '{here}')", index + 1),
    }
}

/// Opening minus closing `[`/`{` outside strings, up to a comment.
fn bracket_balance(value: &str) -> i64 {
    let mut balance = 0;
    let mut quote = None;
    for c in value.chars() {
        match (quote, c) {
            (Some(q), c) if c == q => quote = None,
            (Some(_), _) => {}
            (None, '"' | '\'') => quote = Some(c),
            (None, '#') => break,
            (None, '[' | '{') => balance += 1,
            (None, ']' | '}') => balance -= 1,
            _ => {}
        }
    }
    balance
}

impl Scenario {
    /// Parses and validates a TOML text.
    pub fn from_toml_str(text: &str) -> Result<Self, ScenarioLoadError> {
        Self::parse(text, "<string>")
    }

    /// Reads, parses and validates a TOML file.
    pub fn load(path: &Path) -> Result<Self, ScenarioLoadError> {
        let text = std::fs::read_to_string(path).map_err(|source| ScenarioLoadError::Read {
            path: path.to_path_buf(),
            source,
        })?;
        Self::parse(&text, &path.display().to_string())
    }

    /// Parses a TOML text without validating it (for merging with flags
    /// before one final [`Scenario::validate`]).
    pub fn parse_unvalidated(text: &str, origin: &str) -> Result<Self, ScenarioLoadError> {
        toml::from_str(text).map_err(|error| ScenarioLoadError::Parse {
            origin: origin.to_string(),
            // The parser's message names the value but not always the key
            // (a wrong type), so the offending line is quoted too.
            message: error.message().to_string()
                + &error
                    .span()
                    .map(|span| quote_toml_position(text, span.start))
                    .unwrap_or_default(),
        })
    }

    fn parse(text: &str, origin: &str) -> Result<Self, ScenarioLoadError> {
        let scenario = Self::parse_unvalidated(text, origin)?;
        scenario
            .validate()
            .map_err(|source| ScenarioLoadError::Invalid {
                origin: origin.to_string(),
                source,
            })?;
        Ok(scenario)
    }

    /// The scenario of a process: the file at `path` if given, else the
    /// defaults, with `run_id` replacing the file's. All errors are
    /// [`BadInput`] naming the file, key and value.
    pub fn for_process(path: Option<&Path>, run_id: &str) -> Result<Self, BadInput> {
        let mut scenario = match path {
            Some(path) => Self::load(path).map_err(|e| BadInput(e.to_string()))?,
            None => Self::default(),
        };
        scenario.run_id = run_id.to_string();
        if run_id.is_empty() {
            return Err(BadInput("--run-id '': a run id is required".to_string()));
        }
        scenario
            .validate()
            .map_err(|e| BadInput(format!("--run-id: {e}")))?;
        Ok(scenario)
    }

    /// The model a scenario file names (`None`: none, the default system).
    pub fn model_name_in(path: &Path) -> Result<Option<String>, BadInput> {
        let text = std::fs::read_to_string(path).map_err(|source| {
            BadInput(
                ScenarioLoadError::Read {
                    path: path.to_path_buf(),
                    source,
                }
                .to_string(),
            )
        })?;
        let scenario = Self::parse_unvalidated(&text, &path.display().to_string())
            .map_err(|e| BadInput(e.to_string()))?;
        Ok(Some(scenario.model.name).filter(|name| !name.is_empty()))
    }

    /// The TOML text of this scenario (what the launcher writes to the run
    /// directory).
    pub fn to_toml_string(&self) -> String {
        // Serialising plain fields, enums and arrays cannot fail.
        toml::to_string(self).unwrap_or_default()
    }

    /// The formulas in force: `[model.params] formulas` if the table has a
    /// valid one (it is the unicycle's parameter, and the table wins, as
    /// the unicycle's design reads it), else the top-level `formulas`.
    pub fn formulas_in_force(&self) -> Formulas {
        self.model
            .params
            .get("formulas")
            .and_then(toml::Value::as_str)
            .and_then(|text| text.parse().ok())
            .unwrap_or(self.formulas)
    }

    /// The model parameters this scenario implies (formulas, as
    /// [`Scenario::formulas_in_force`], and δ).
    pub fn params(&self) -> UnicycleParams {
        let mut params = UnicycleParams::paper(self.formulas_in_force());
        if let Some(delta) = self.delta {
            params.delta = delta;
        }
        params
    }

    /// The unicycle's watchdog timeout, seconds: the given one or 2δ of
    /// [`Scenario::params`] (for any model: [`Scenario::watchdog_timeout_s_for`]).
    pub fn watchdog_timeout_s(&self) -> f64 {
        self.watchdog_timeout_s_for(self.params().delta)
    }

    /// The watchdog timeout of a model sampling every `delta_s`: the given
    /// one or `2 delta_s`.
    pub fn watchdog_timeout_s_for(&self, delta_s: f64) -> f64 {
        self.watchdog_timeout.unwrap_or(2.0 * delta_s)
    }

    /// `x0` as the unicycle's three numbers: the scenario's, or
    /// [`DEMO_X0`] if it gives none (the unicycle-only tools and plants;
    /// the length was checked by the model when the run was resolved).
    pub fn unicycle_x0(&self) -> [f64; 3] {
        <[f64; 3]>::try_from(self.x0.as_slice()).unwrap_or(DEMO_X0)
    }

    /// The parsed disturbance, checked against the unicycle's `d_max`
    /// (for any model: [`Scenario::disturbance_spec_within`]).
    pub fn disturbance_spec(&self) -> Result<DisturbanceSpec, ScenarioInvalid> {
        self.disturbance_spec_within(self.params().d_max)
    }

    /// The parsed disturbance, checked against the bound `d_max` (a
    /// constant must lie in `[−d_max, d_max]`).
    pub fn disturbance_spec_within(&self, d_max: f64) -> Result<DisturbanceSpec, ScenarioInvalid> {
        let invalid = |reason: String| ScenarioInvalid {
            key: "disturbance",
            value: format!("'{}'", self.disturbance),
            reason,
        };
        let spec: DisturbanceSpec = self
            .disturbance
            .parse()
            .map_err(|e: crate::disturbance::DisturbanceSpecError| invalid(e.to_string()))?;
        spec.validate(d_max).map_err(|e| invalid(e.to_string()))?;
        Ok(spec)
    }

    /// Checks every value that does not depend on the model; the error
    /// names the first bad key. An empty `run_id` is accepted (the launcher
    /// fills it in). The model's checks (x0's length and X0, δ's bound,
    /// the disturbance bound, `[model.params]`) come after, from the
    /// system the run names.
    pub fn validate(&self) -> Result<(), ScenarioInvalid> {
        if !self.run_id.is_empty() {
            validate_run_id(&self.run_id).map_err(|e| ScenarioInvalid {
                key: "run_id",
                value: format!("'{}'", self.run_id),
                reason: e.to_string(),
            })?;
        }
        if let Some(delta) = self.delta {
            if !(delta.is_finite() && delta > 0.0) {
                return Err(ScenarioInvalid {
                    key: "delta",
                    value: delta.to_string(),
                    reason: "must be finite and > 0 seconds".to_string(),
                });
            }
        }
        if let Some(v) = self.x0.iter().find(|v| !v.is_finite()) {
            return Err(ScenarioInvalid {
                key: "x0",
                value: format!("{:?}", self.x0),
                reason: format!("{v} is not finite"),
            });
        }
        if !(1..=THREADS_MAX).contains(&self.threads) {
            return Err(ScenarioInvalid {
                key: "threads",
                value: self.threads.to_string(),
                reason: format!("must be in 1..={THREADS_MAX}"),
            });
        }
        if !(1..=NC_MAX).contains(&self.nc) {
            return Err(ScenarioInvalid {
                key: "nc",
                value: self.nc.to_string(),
                reason: format!("must be in 1..={NC_MAX}"),
            });
        }
        self.disturbance_spec_within(f64::INFINITY)?;
        if !(self.t_max.is_finite() && self.t_max > 0.0) {
            return Err(ScenarioInvalid {
                key: "t_max",
                value: self.t_max.to_string(),
                reason: "must be a positive number of seconds".to_string(),
            });
        }
        if let Some(timeout) = self.watchdog_timeout {
            if !(timeout.is_finite() && timeout > 0.0 && timeout <= WATCHDOG_TIMEOUT_MAX_S) {
                return Err(ScenarioInvalid {
                    key: "watchdog_timeout",
                    value: timeout.to_string(),
                    reason: format!(
                        "must be in (0, {WATCHDOG_TIMEOUT_MAX_S}] seconds: the plant keeps applying the last command this long without a fresh one"
                    ),
                });
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid_and_round_trip_through_toml() {
        let mut scenario = Scenario {
            run_id: "r".into(),
            delta: Some(0.01),
            ..Scenario::default()
        };
        scenario.validate().unwrap();
        scenario.mode = ClockMode::Lockstep;
        let back = Scenario::from_toml_str(&scenario.to_toml_string()).unwrap();
        assert_eq!(back, scenario);
    }

    #[test]
    fn unknown_keys_are_rejected_by_name() {
        let error = Scenario::from_toml_str("t_mx = 3.0")
            .unwrap_err()
            .to_string();
        assert!(error.contains("t_mx"), "{error}");
    }

    #[test]
    fn out_of_range_values_name_key_and_value() {
        let cases = [
            ("x0 = [0.0, 0.0, nan]", "x0"),
            ("nc = 0", "nc"),
            ("nc = 99", "nc"),
            ("t_max = 0.0", "t_max"),
            ("disturbance = \"const:inf\"", "disturbance"),
            ("disturbance = \"wind\"", "disturbance"),
            ("delta = -1.0", "delta"),
            ("delta = nan", "delta"),
            ("watchdog_timeout = 0.0", "watchdog_timeout"),
            ("watchdog_timeout = 100.0", "watchdog_timeout"),
            ("run_id = \"a/b\"", "run_id"),
        ];
        for (text, key) in cases {
            match Scenario::from_toml_str(text) {
                Err(ScenarioLoadError::Invalid { source, .. }) => {
                    assert_eq!(source.key, key, "{text}");
                }
                other => panic!("{text}: {other:?}"),
            }
        }
    }

    #[test]
    fn the_model_tables_formulas_are_the_ones_in_force() {
        let top = Scenario::from_toml_str("formulas = \"literal\"").unwrap();
        assert_eq!(top.params().formulas, Formulas::Literal);
        let table = Scenario::from_toml_str(
            "[model]\nname = \"unicycle\"\n[model.params]\nformulas = \"literal\"",
        )
        .unwrap();
        assert_eq!(
            table.formulas,
            Formulas::Corrected,
            "the top-level key is unset"
        );
        assert_eq!(table.params().formulas, Formulas::Literal);
    }

    #[test]
    fn wrong_types_are_parse_errors() {
        assert!(matches!(
            Scenario::from_toml_str("mode = \"fast\""),
            Err(ScenarioLoadError::Parse { .. })
        ));
    }
}
