//! What a killed process leaves behind, and how a run gets rid of it.
//!
//! iceoryx2 creates a service in two steps: it writes the service's static
//! configuration file with owner read–write permissions ("still being
//! created"), then makes it read-only ("finalised"). A process killed
//! between the two (a SIGKILL during start-up) leaves a file that stays in
//! the "being created" state for good, and every later open of that service
//! fails with `HangsInCreation` — the run id would be unusable forever. The
//! dead node's own cleanup does not remove it, because the service was never
//! registered with the node.
//!
//! Creation takes milliseconds and iceoryx2's own open already waits
//! `creation_timeout` (1 s by default) for it, so a file still "being
//! created" after [`HALF_CREATED_MIN_AGE`] has no living creator: it is
//! removed, which lets the next open create the service afresh. Only files
//! whose recorded service name passes the caller's filter are touched, so
//! one run never removes another's.
//!
//! [`live_roles`] answers the other start-up question — is this run id in
//! use by a living process? — from iceoryx2's node registry, which is
//! also where a dead peer's stale resources are removed.

use super::liveness::{role_of, LivenessError};
use iceoryx2::config::Config;
use iceoryx2::node::{NodeState, NodeView};
use iceoryx2::prelude::*;
use std::os::unix::fs::PermissionsExt;
use std::path::PathBuf;
use std::time::{Duration, SystemTime};

/// A static service file "being created" for longer than this has no
/// living creator (iceoryx2's own open waits 1 s for a creator).
pub const HALF_CREATED_MIN_AGE: Duration = Duration::from_secs(1);

/// The permission bits iceoryx2 gives a static service file while it is
/// being created (it is made read-only once finalised).
const CREATING_MODE: u32 = 0o600;

/// The directory holding iceoryx2's static service files, and their suffix.
fn service_files() -> (PathBuf, String) {
    // Reading the global config logs "no config file" unless quietened.
    set_log_level_from_env_or(LogLevel::Error);
    let global = &Config::global_config().global;
    let dir = PathBuf::from(global.service_dir().to_string());
    let suffix = Config::global_config()
        .global
        .service
        .static_config_storage_suffix
        .to_string();
    (dir, suffix)
}

/// The service name recorded in a static service file (`service_name = "…"`).
fn recorded_service_name(content: &str) -> Option<&str> {
    content.lines().find_map(|line| {
        let value = line.trim().strip_prefix("service_name")?.trim_start();
        value
            .strip_prefix('=')?
            .trim()
            .strip_prefix('"')?
            .strip_suffix('"')
    })
}

/// Removes every static service file that is still "being created" after
/// `min_age` and whose service name passes `belongs`. Returns the service
/// names removed. Files that vanish or cannot be read meanwhile are skipped
/// (another process may be cleaning up at the same time).
pub fn remove_half_created_services(
    belongs: impl Fn(&str) -> bool,
    min_age: Duration,
) -> std::io::Result<Vec<String>> {
    remove_service_files(belongs, min_age, true)
}

/// Removes the static file of the service `name` whatever its state. For a
/// service that iceoryx2 reports as "marked for destruction" for longer
/// than its own open waits: its last user left (so nobody uses it) but died
/// before it removed the file, which would otherwise block the name for
/// good. At worst the dead service's shared-memory segment stays behind.
pub fn remove_abandoned_service(name: &str) -> std::io::Result<Vec<String>> {
    remove_service_files(|service| service == name, Duration::ZERO, false)
}

fn remove_service_files(
    belongs: impl Fn(&str) -> bool,
    min_age: Duration,
    only_being_created: bool,
) -> std::io::Result<Vec<String>> {
    let (dir, suffix) = service_files();
    let entries = match std::fs::read_dir(&dir) {
        Ok(entries) => entries,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
        Err(e) => return Err(e),
    };
    let now = SystemTime::now();
    let mut removed = Vec::new();
    for entry in entries.flatten() {
        let path = entry.path();
        if !path.to_string_lossy().ends_with(&suffix) {
            continue;
        }
        let Ok(metadata) = entry.metadata() else {
            continue;
        };
        let creating = metadata.permissions().mode() & 0o777 == CREATING_MODE;
        let old_enough = metadata
            .modified()
            .ok()
            .and_then(|m| now.duration_since(m).ok())
            .is_some_and(|age| age >= min_age);
        if !(metadata.is_file() && (creating || !only_being_created) && old_enough) {
            continue;
        }
        let Ok(content) = std::fs::read_to_string(&path) else {
            continue;
        };
        let Some(name) = recorded_service_name(&content) else {
            // Killed between creating the file and writing its content: no
            // name to match, and no living creator (creation writes within
            // milliseconds, and the file is older than `min_age`). It
            // blocks its service for every run alike, so it goes whoever
            // asks.
            if only_being_created && creating && std::fs::remove_file(&path).is_ok() {
                removed.push(format!("(a nameless half-created file {})", path.display()));
            }
            continue;
        };
        if belongs(name) && std::fs::remove_file(&path).is_ok() {
            removed.push(name.to_string());
        }
    }
    Ok(removed)
}

/// Where POSIX shared memory lives on Linux (iceoryx2's dynamic storages).
const SHARED_MEMORY_DIR: &str = "/dev/shm";

/// Removes iceoryx2 shared-memory segments that were never initialised:
/// iceoryx2 creates a segment write-only and makes it readable once it is
/// initialised, so a segment still without read permission after `min_age`
/// belongs to a creator that was killed mid-way. Left there, it blocks for
/// good every process whose node cleans up the dead creator's node
/// (iceoryx2 0.10 waits without a timeout for such a segment to become
/// readable), so every process runs this before it creates its node.
/// Returns the number removed.
pub fn remove_uninitialised_shared_memory(min_age: Duration) -> usize {
    let prefix = Config::global_config().global.prefix.to_string();
    remove_uninitialised_segments(&prefix, min_age)
}

fn remove_uninitialised_segments(prefix: &str, min_age: Duration) -> usize {
    let Ok(entries) = std::fs::read_dir(SHARED_MEMORY_DIR) else {
        return 0;
    };
    let now = SystemTime::now();
    let mut removed = 0;
    for entry in entries.flatten() {
        if !entry.file_name().to_string_lossy().starts_with(prefix) {
            continue;
        }
        let Ok(metadata) = entry.metadata() else {
            continue;
        };
        let unreadable = metadata.permissions().mode() & 0o400 == 0;
        let old_enough = metadata
            .modified()
            .ok()
            .and_then(|m| now.duration_since(m).ok())
            .is_some_and(|age| age >= min_age);
        if metadata.is_file()
            && unreadable
            && old_enough
            && std::fs::remove_file(entry.path()).is_ok()
        {
            removed += 1;
        }
    }
    removed
}

/// The roles and process ids of the *living* nodes of run `run_id`
/// (`mmpc/<run_id>/<role>`). Dead nodes of the run have their stale
/// resources removed on the way.
pub fn live_roles(run_id: &str) -> Result<Vec<(String, u32)>, LivenessError> {
    set_log_level_from_env_or(LogLevel::Error);
    let mut live = Vec::new();
    let mut dead = Vec::new();
    Node::<ipc::Service>::list(Config::global_config(), |state| {
        match state {
            NodeState::Alive(view) => {
                if let Some(details) = view.details() {
                    if let Some(role) = role_of(details.name().as_str(), run_id) {
                        live.push((role.to_string(), details.process_id().value() as u32));
                    }
                }
            }
            NodeState::Dead(view) => {
                let ours = view
                    .details()
                    .as_ref()
                    .is_some_and(|d| role_of(d.name().as_str(), run_id).is_some());
                if ours {
                    dead.push(view);
                }
            }
            NodeState::Inaccessible(_) | NodeState::Undefined(_) => {}
        }
        CallbackProgression::Continue
    })
    .map_err(|e| LivenessError {
        reason: format!("{e:?}"),
    })?;
    for view in dead {
        let _ = view.try_remove_stale_resources();
    }
    Ok(live)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_the_service_name_of_a_static_file() {
        let content =
            "service_hash = \"4543\"\nservice_name = \"mmpc/su1/plant/state\"\nattributes = []\n";
        assert_eq!(recorded_service_name(content), Some("mmpc/su1/plant/state"));
        assert_eq!(recorded_service_name("attributes = []\n"), None);
    }

    #[test]
    fn removes_only_unreadable_segments() {
        let prefix = format!("iox2_staletest_{}_", std::process::id());
        let dir = std::path::Path::new(SHARED_MEMORY_DIR);
        let make = |stem: &str, mode: u32| {
            let path = dir.join(format!("{prefix}{stem}.dynamic"));
            std::fs::write(&path, b"").unwrap();
            std::fs::set_permissions(&path, std::fs::Permissions::from_mode(mode)).unwrap();
            path
        };
        let never_initialised = make("half", 0o200);
        let initialised = make("done", 0o600);
        assert_eq!(
            remove_uninitialised_segments(&prefix, Duration::from_secs(3600)),
            0,
            "too young"
        );
        assert_eq!(remove_uninitialised_segments(&prefix, Duration::ZERO), 1);
        assert!(!never_initialised.exists());
        assert!(initialised.exists());
        std::fs::remove_file(initialised).unwrap();
    }

    #[test]
    fn removes_only_old_half_created_files_of_the_given_run() {
        // Every file here is made two hours old and the removals ask for an
        // age of an hour or more, so no other test's fresh file is touched.
        let (dir, suffix) = service_files();
        std::fs::create_dir_all(&dir).unwrap();
        let aged = |path: &std::path::Path, mode: u32| {
            let file = std::fs::OpenOptions::new().write(true).open(path).unwrap();
            file.set_modified(SystemTime::now() - Duration::from_secs(7200))
                .unwrap();
            drop(file);
            std::fs::set_permissions(path, std::fs::Permissions::from_mode(mode)).unwrap();
        };
        let write = |stem: &str, service: &str, mode: u32| {
            let path = dir.join(format!(
                "iox2_staletest_{stem}_{}{suffix}",
                std::process::id()
            ));
            std::fs::write(&path, format!("service_name = \"{service}\"\n")).unwrap();
            aged(&path, mode);
            path
        };
        let run = format!("stale-test-{}", std::process::id());
        let half = write("half", &format!("mmpc/{run}/plant/state"), 0o600);
        let done = write("done", &format!("mmpc/{run}/plant/state"), 0o400);
        let other = write("other", "mmpc/another-run/plant/state", 0o600);
        // Killed between creating the file and writing its name.
        let nameless = dir.join(format!(
            "iox2_staletest_nameless_{}{suffix}",
            std::process::id()
        ));
        std::fs::write(&nameless, b"").unwrap();
        aged(&nameless, 0o600);
        let prefix = format!("mmpc/{run}/");
        // Too young: nothing is removed.
        let removed =
            remove_half_created_services(|n| n.starts_with(&prefix), Duration::from_secs(3 * 3600))
                .unwrap();
        assert!(removed.is_empty());
        let removed =
            remove_half_created_services(|n| n.starts_with(&prefix), Duration::from_secs(3600))
                .unwrap();
        assert_eq!(removed.len(), 2, "{removed:?}");
        assert!(
            removed.contains(&format!("mmpc/{run}/plant/state")),
            "{removed:?}"
        );
        assert!(!half.exists());
        assert!(
            !nameless.exists(),
            "a nameless half-created file blocks its service for good"
        );
        assert!(done.exists(), "a finalised service must stay");
        assert!(other.exists(), "another run's file must stay");
        for path in [done, other] {
            std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o600)).unwrap();
            std::fs::remove_file(path).unwrap();
        }
    }
}
