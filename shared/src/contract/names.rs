//! Service names of one run: everything lives under `mmpc/<run_id>/`.

use thiserror::Error;

/// The first segment of every service name of this project.
pub const SERVICE_ROOT: &str = "mmpc";

/// Longest accepted run id, bytes (keeps every service name well below
/// iceoryx2's limit).
pub const RUN_ID_MAX_LEN: usize = 64;

/// A run id that cannot be used as a service-name segment.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum RunIdError {
    /// The run id is empty.
    #[error("run id is empty")]
    Empty,
    /// The run id is longer than [`RUN_ID_MAX_LEN`] bytes.
    #[error("run id '{0}' is longer than {RUN_ID_MAX_LEN} bytes")]
    TooLong(String),
    /// The run id starts with `.` (`.`, `..`, or a hidden name): it would
    /// name the output directory itself, its parent, or a hidden directory.
    #[error("run id '{0}' starts with '.'; a run id is a name, never a path (no '.', '..' or hidden names)")]
    LeadingDot(String),
    /// The run id contains a character other than `A–Z a–z 0–9 - _ .`.
    #[error("run id '{id}' contains '{character}'; only A-Z a-z 0-9 - _ . are allowed")]
    BadCharacter {
        /// The run id.
        id: String,
        /// The first offending character.
        character: char,
    },
}

/// Checks that `run_id` can be a service-name segment (and a file name).
pub fn validate_run_id(run_id: &str) -> Result<(), RunIdError> {
    if run_id.is_empty() {
        return Err(RunIdError::Empty);
    }
    if run_id.len() > RUN_ID_MAX_LEN {
        return Err(RunIdError::TooLong(run_id.to_string()));
    }
    if run_id.starts_with('.') {
        // `.`, `..` and hidden names: a run id is a directory name under
        // the output directory and must never resolve outside it.
        return Err(RunIdError::LeadingDot(run_id.to_string()));
    }
    if let Some(character) = run_id
        .chars()
        .find(|c| !(c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.')))
    {
        return Err(RunIdError::BadCharacter {
            id: run_id.to_string(),
            character,
        });
    }
    Ok(())
}

/// A run id nobody passed: `<kind>-<unix seconds>-<pid>` (`run-…`,
/// `replay-…`, `conformance-…`), unique on one host (one process starts
/// one run) and sorted by start time in a directory listing.
pub fn generated_run_id(kind: &str) -> String {
    let seconds = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    format!("{kind}-{seconds}-{}", std::process::id())
}

/// The names of every service of one run. Each pub-sub service has an event
/// service of the same name that its publisher notifies after each send.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ServiceNames {
    /// The run id.
    pub run_id: String,
    /// `mmpc/<run_id>/plant/state` — [`super::StateSample`], plant → all.
    pub state: String,
    /// `mmpc/<run_id>/controller/command` — [`super::Command`], controller → plant.
    pub command: String,
    /// `mmpc/<run_id>/controller/diagnostics` — [`super::Diagnostics`].
    pub diagnostics: String,
    /// `mmpc/<run_id>/plant/ground_truth` — [`super::GroundTruth`] (simulator only).
    pub ground_truth: String,
    /// `mmpc/<run_id>/events` — [`super::Event`], any process.
    pub events: String,
    /// `mmpc/<run_id>/scenario`: the run's [`super::ScenarioAnnouncement`]
    /// (the handshake; published by the controller, history 1).
    pub scenario: String,
    /// `mmpc/<run_id>/plant/report`: the plant's [`super::PlantReport`]
    /// (its confirmation of the handshake, history 1).
    pub plant_report: String,
    /// `mmpc/<run_id>/recorder/progress`: the newest state sequence the
    /// recorder has taken in (a `u64`, history 1), the backpressure that
    /// keeps lockstep lossless (see [`super::backpressure`]).
    pub recorder_progress: String,
}

impl ServiceNames {
    /// The names for `run_id`.
    pub fn new(run_id: &str) -> Result<Self, RunIdError> {
        validate_run_id(run_id)?;
        let name = |suffix: &str| format!("{SERVICE_ROOT}/{run_id}/{suffix}");
        Ok(Self {
            run_id: run_id.to_string(),
            state: name("plant/state"),
            command: name("controller/command"),
            diagnostics: name("controller/diagnostics"),
            ground_truth: name("plant/ground_truth"),
            events: name("events"),
            scenario: name("scenario"),
            plant_report: name("plant/report"),
            recorder_progress: name("recorder/progress"),
        })
    }

    /// Every service name with its topic label, in a fixed order.
    pub fn all(&self) -> [(&'static str, &str); 5] {
        [
            ("state", &self.state),
            ("command", &self.command),
            ("diagnostics", &self.diagnostics),
            ("ground_truth", &self.ground_truth),
            ("events", &self.events),
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_prefixed_by_run_id() {
        let a = ServiceNames::new("a").unwrap();
        let b = ServiceNames::new("b").unwrap();
        for ((_, x), (_, y)) in a.all().iter().zip(b.all().iter()) {
            assert_ne!(x, y);
            assert!(x.starts_with("mmpc/a/"));
        }
    }

    #[test]
    fn rejects_separators_and_empty_ids() {
        assert_eq!(ServiceNames::new(""), Err(RunIdError::Empty));
        assert!(matches!(
            ServiceNames::new("a/b"),
            Err(RunIdError::BadCharacter { character: '/', .. })
        ));
        assert!(matches!(
            ServiceNames::new(&"x".repeat(65)),
            Err(RunIdError::TooLong(_))
        ));
    }

    #[test]
    fn a_run_id_is_a_name_never_a_path() {
        for id in [".", "..", ".hidden", "..."] {
            assert_eq!(
                validate_run_id(id),
                Err(RunIdError::LeadingDot(id.to_string())),
                "{id}"
            );
        }
        assert!(validate_run_id("run.1").is_ok());
    }
}
