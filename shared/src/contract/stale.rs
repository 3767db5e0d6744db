//! What a killed process leaves behind, and how a run gets rid of it.
//!
//! iceoryx2 keeps a service in two places: a static configuration file
//! under its root (`<root>/services/iox2_<hash>.service`, holding the
//! service's name and unique id) and a dynamic configuration segment in
//! shared memory (`/dev/shm/iox2_…_<unique id>.dynamic`, the service's
//! registry of nodes and ports). An opener reads the static file, then
//! waits up to `creation_timeout` (1 s) for the dynamic segment; if it is
//! still not there it gives up with `HangsInCreation`. A process SIGKILLed
//! at the wrong instant leaves a service in one of three states that make
//! every later open of it fail that way, for good:
//!
//! * **static file "being created"**: iceoryx2 writes it with owner
//!   read–write permissions and makes it read-only once written; killed in
//!   between, it stays "being created" (with or without its content);
//! * **static file finalised, no dynamic segment**: the creator was killed
//!   after it finalised the static file and before it created the segment;
//!   or the service's *last user* was killed while removing it: iceoryx2
//!   removes the dynamic segment first and the static file last (after it
//!   removed its node's tag for the service, so no dead-node cleanup ever
//!   finds it). The launcher's start-up wait for the recorder opened and
//!   dropped the state service every 10 ms, so a SIGKILL of the launcher in
//!   its first tens of milliseconds hit this window about once in a
//!   hundred start-ups;
//! * **dynamic segment never initialised**: created write-only and made
//!   readable once initialised; killed in between, it stays unreadable.
//!
//! Each of these takes a living creator milliseconds, and the opener has
//! already waited 1 s, so a service found in one of them with its files
//! older than [`HALF_CREATED_MIN_AGE`] has no living creator: its files are
//! removed ([`remove_stuck_services`]) and the next open creates it
//! afresh. A launcher at start-up waits for the stuck files of its run
//! that are younger than that and then removes those still stuck
//! ([`remove_stuck_services_once_aged`]): that no *role* of its run is
//! alive does not mean that nobody is creating one of its services — an
//! external plant started just before it, or any other process opening
//! them, is in the same states for a few milliseconds, and removing its
//! file then leaves it on a service nobody else finds. Only files whose
//! recorded service name passes the caller's filter are touched, so one
//! run never removes another's.
//!
//! [`live_roles`] answers the other start-up question — is this run id in
//! use by a living process? — from iceoryx2's node registry, which is
//! also where a dead peer's stale resources are removed.

use super::liveness::{list_run_nodes_now, LivenessError};
use iceoryx2::config::Config;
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

/// Removes every service whose name passes `belongs` and that is stuck in
/// a state a killed process left behind (see the module docs): its static
/// file still "being created", or finalised without a usable dynamic
/// segment (missing, or never initialised), its files all older than
/// `min_age`. Returns the service names removed. Files that vanish or
/// cannot be read meanwhile are skipped (another process may be cleaning
/// up at the same time).
pub fn remove_stuck_services(
    belongs: impl Fn(&str) -> bool,
    min_age: Duration,
) -> std::io::Result<Vec<String>> {
    Ok(remove_service_files(belongs, min_age, true)?.removed)
}

/// Removes every stuck service whose name passes `belongs`, as
/// [`remove_stuck_services`] with [`HALF_CREATED_MIN_AGE`], and waits for
/// the stuck ones that are younger than that: a service that looks stuck
/// may be a living process's being created right now (an external plant
/// started before the launcher, a test's witness), and only its age tells
/// the two apart. So it sweeps, sleeps until the youngest spared file is
/// old enough, and sweeps again; a living creator has finished by then
/// and its service is left alone. At most [`HALF_CREATED_MIN_AGE`] and a
/// little more of waiting, and only when something of `belongs` is stuck.
pub fn remove_stuck_services_once_aged(
    belongs: impl Fn(&str) -> bool,
) -> std::io::Result<Vec<String>> {
    let mut removed = Vec::new();
    // A second young file can only come from a creator that started after
    // the first sweep; three sweeps bound the wait whatever happens (no
    // sleep after the last one: nothing would look again).
    for last in [false, false, true] {
        let sweep = remove_service_files(&belongs, HALF_CREATED_MIN_AGE, true)?;
        removed.extend(sweep.removed);
        match sweep.spared_for_age {
            Some(wait) if !last => std::thread::sleep(wait + SWEEP_MARGIN),
            _ => break,
        }
    }
    Ok(removed)
}

/// Slack on top of the time until a spared file is old enough (file
/// times and the sleep are not exact).
const SWEEP_MARGIN: Duration = Duration::from_millis(20);

/// Removes the static file of the service `name` whatever its state. For a
/// service that iceoryx2 reports as "marked for destruction" for longer
/// than its own open waits: its last user left (so nobody uses it) but died
/// before it removed the file, which would otherwise block the name for
/// good. At worst the dead service's shared-memory segment stays behind.
pub fn remove_abandoned_service(name: &str) -> std::io::Result<Vec<String>> {
    Ok(remove_service_files(|service| service == name, Duration::ZERO, false)?.removed)
}

/// The age of a file from its modification time (zero if in the future).
fn age_of(metadata: &std::fs::Metadata, now: SystemTime) -> Option<Duration> {
    let modified = metadata.modified().ok()?;
    Some(now.duration_since(modified).unwrap_or(Duration::ZERO))
}

/// What one pass over the static service files did.
#[derive(Debug, Default)]
struct Sweep {
    /// The service names (or file paths, for nameless files) removed.
    removed: Vec<String>,
    /// Stuck files were spared only for being younger than the minimum
    /// age: the time until the youngest of them is old enough.
    spared_for_age: Option<Duration>,
}

impl Sweep {
    /// Notes a stuck file spared for its `age` under `min_age`.
    fn spare(&mut self, age: Duration, min_age: Duration) {
        let wait = min_age.saturating_sub(age);
        self.spared_for_age = Some(self.spared_for_age.map_or(wait, |w| w.max(wait)));
    }
}

fn remove_service_files(
    belongs: impl Fn(&str) -> bool,
    min_age: Duration,
    only_stuck: bool,
) -> std::io::Result<Sweep> {
    let (dir, suffix) = service_files();
    let entries = match std::fs::read_dir(&dir) {
        Ok(entries) => entries,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Sweep::default()),
        Err(e) => return Err(e),
    };
    let now = SystemTime::now();
    let mut sweep = Sweep::default();
    for entry in entries.flatten() {
        let path = entry.path();
        if !path.to_string_lossy().ends_with(&suffix) {
            continue;
        }
        let Ok(metadata) = entry.metadata() else {
            continue;
        };
        if !metadata.is_file() {
            continue;
        }
        let creating = metadata.permissions().mode() & 0o777 == CREATING_MODE;
        let age = age_of(&metadata, now).unwrap_or(Duration::ZERO);
        let Ok(content) = std::fs::read_to_string(&path) else {
            continue;
        };
        let Some(name) = recorded_service_name(&content) else {
            // Killed between creating the file and writing its content: no
            // name to match, and no living creator (creation writes within
            // milliseconds, and the file is older than `min_age`). It
            // blocks its service for every run alike, so it goes whoever
            // asks — but only after the full age: an empty file of another
            // run may be a living creator's, whatever this run knows of its
            // own processes.
            if !(only_stuck && creating) {
                continue;
            }
            let min_age = min_age.max(HALF_CREATED_MIN_AGE);
            if age < min_age {
                sweep.spare(age, min_age);
            } else if std::fs::remove_file(&path).is_ok() {
                sweep
                    .removed
                    .push(format!("(a nameless half-created file {})", path.display()));
            }
            continue;
        };
        if !belongs(name) {
            continue;
        }
        let segment = if creating {
            None
        } else {
            match recorded_unique_service_id(&content).map(|id| dynamic_segment(id, now)) {
                // A finalised service in use (or being set up right now).
                Some(Segment::Ready) => {
                    if only_stuck {
                        continue;
                    }
                    None
                }
                // The creator or the last user died between the static
                // file and the dynamic segment.
                Some(Segment::Missing) => None,
                Some(Segment::Uninitialised {
                    path,
                    age: segment_age,
                }) => {
                    if segment_age < min_age {
                        sweep.spare(segment_age, min_age);
                        continue;
                    }
                    Some(path)
                }
                // A finalised file without a readable id: not a state a
                // killed process leaves; leave it to iceoryx2.
                None => {
                    if only_stuck {
                        continue;
                    }
                    None
                }
            }
        };
        if age < min_age {
            sweep.spare(age, min_age);
            continue;
        }
        if let Some(segment) = segment {
            let _ = std::fs::remove_file(segment);
        }
        if std::fs::remove_file(&path).is_ok() {
            sweep.removed.push(name.to_string());
        }
    }
    Ok(sweep)
}

/// The unique service id recorded in a static service file (its
/// `[unique_service_id]` table: `payload_value` the low, `unique_value` the
/// high 64 bits), which names the service's dynamic segment.
fn recorded_unique_service_id(content: &str) -> Option<u128> {
    let mut in_table = false;
    let (mut low, mut high) = (None, None);
    for line in content.lines().map(str::trim) {
        if line.starts_with('[') {
            in_table = line == "[unique_service_id]";
            continue;
        }
        if !in_table {
            continue;
        }
        let Some((key, value)) = line.split_once('=') else {
            continue;
        };
        let value: u64 = value.trim().parse().ok()?;
        match key.trim() {
            "payload_value" => low = Some(value),
            "unique_value" => high = Some(value),
            _ => {}
        }
    }
    Some((u128::from(high?) << 64) | u128::from(low?))
}

/// The state of a service's dynamic segment in shared memory.
#[derive(Debug, PartialEq)]
enum Segment {
    /// Readable: initialised.
    Ready,
    /// There is none.
    Missing,
    /// Still write-only (never initialised), this old.
    Uninitialised { path: PathBuf, age: Duration },
}

/// The state of the dynamic segment of the service with unique id `id`.
fn dynamic_segment(id: u128, now: SystemTime) -> Segment {
    match find_dynamic_segment(id) {
        None => Segment::Missing,
        Some((_, metadata)) if metadata.permissions().mode() & 0o400 != 0 => Segment::Ready,
        Some((path, metadata)) => Segment::Uninitialised {
            path,
            age: age_of(&metadata, now).unwrap_or(Duration::ZERO),
        },
    }
}

/// The dynamic segment of the service with unique id `id`, if any.
fn find_dynamic_segment(id: u128) -> Option<(PathBuf, std::fs::Metadata)> {
    let global = &Config::global_config().global;
    let prefix = global.prefix.to_string();
    let tail = format!("{id}{}", global.service.dynamic_config_storage_suffix);
    let entries = std::fs::read_dir(SHARED_MEMORY_DIR).ok()?;
    entries.flatten().find_map(|entry| {
        let file_name = entry.file_name();
        let file_name = file_name.to_string_lossy();
        // `<prefix><hash of the root>_<id><suffix>`.
        let ours = file_name.starts_with(&prefix)
            && file_name
                .strip_suffix(&tail)
                .is_some_and(|head| head.len() == prefix.len() || head.ends_with('_'));
        if !ours {
            return None;
        }
        Some((entry.path(), entry.metadata().ok()?))
    })
}

/// Removes the files of the dead node `id` under iceoryx2's node directory:
/// its directory (details, service and port tags) and its monitor files
/// (`iox2_<id>.node_monitor*`). For a node iceoryx2 reported dead (its
/// monitor lock is free: its process is gone) whose own clean-up failed.
/// Whether anything was removed.
pub fn remove_dead_node_files(config: &Config, id: u128) -> bool {
    let global = &config.global;
    let dir = PathBuf::from(global.node_dir().to_string());
    let name = id.to_string();
    let mut removed = std::fs::remove_dir_all(dir.join(&name)).is_ok();
    let monitor_prefix = format!("{}{name}.", global.prefix);
    if let Ok(entries) = std::fs::read_dir(&dir) {
        for entry in entries.flatten() {
            let file = entry.file_name();
            if file.to_string_lossy().starts_with(&monitor_prefix) {
                removed |= std::fs::remove_file(entry.path()).is_ok();
            }
        }
    }
    removed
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
/// (`mmpc/<run_id>/<role>`), from the same listing a [`Liveness`] watcher
/// makes: dead nodes have their stale resources removed on the way (this
/// run's and any other run's).
///
/// [`Liveness`]: super::liveness::Liveness
pub fn live_roles(run_id: &str) -> Result<Vec<(String, u32)>, LivenessError> {
    set_log_level_from_env_or(LogLevel::Error);
    let snapshot = list_run_nodes_now(Config::global_config(), run_id, None)?;
    Ok(snapshot
        .alive
        .into_iter()
        .map(|(_, role, pid)| (role, pid))
        .collect())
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
            remove_stuck_services(|n| n.starts_with(&prefix), Duration::from_secs(3 * 3600))
                .unwrap();
        assert!(removed.is_empty());
        let removed =
            remove_stuck_services(|n| n.starts_with(&prefix), Duration::from_secs(3600)).unwrap();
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

    #[test]
    fn removes_a_finalised_service_without_a_usable_dynamic_segment() {
        // Static files two hours old, fake segments in /dev/shm named as
        // iceoryx2 names them (`<prefix>…_<id><suffix>`); the ids are far
        // from any iceoryx2 would generate.
        let (dir, suffix) = service_files();
        std::fs::create_dir_all(&dir).unwrap();
        let global = &Config::global_config().global;
        let prefix = global.prefix.to_string();
        let dynamic_suffix = global.service.dynamic_config_storage_suffix.to_string();
        let pid = std::process::id();
        let run = format!("stale-dyn-test-{pid}");
        let two_hours_ago = SystemTime::now() - Duration::from_secs(7200);
        let age = |path: &std::path::Path, mode: u32| {
            let file = std::fs::OpenOptions::new().write(true).open(path).unwrap();
            file.set_modified(two_hours_ago).unwrap();
            drop(file);
            std::fs::set_permissions(path, std::fs::Permissions::from_mode(mode)).unwrap();
        };
        let service = |stem: &str, high: u64| {
            let path = dir.join(format!("iox2_staletest_{stem}_{pid}{suffix}"));
            std::fs::write(
                &path,
                format!(
                    "service_name = \"mmpc/{run}/{stem}\"\n[unique_service_id]\npayload_value = {pid}\nunique_value = {high}\n\n[messaging_pattern.Event]\nmax_nodes = 12\n"
                ),
            )
            .unwrap();
            age(&path, 0o400);
            path
        };
        let segment = |high: u64, mode: u32| {
            let id = (u128::from(high) << 64) | u128::from(pid);
            let path = std::path::Path::new(SHARED_MEMORY_DIR)
                .join(format!("{prefix}staletest_{id}{dynamic_suffix}"));
            std::fs::write(&path, b"").unwrap();
            age(&path, mode);
            path
        };
        let base = u64::MAX - 1000;
        // Removed by its last user killed half-way: no segment.
        let half_removed = service("half-removed", base);
        // Creator killed while initialising the segment.
        let uninitialised = service("uninitialised", base + 1);
        let uninitialised_segment = segment(base + 1, 0o200);
        // A service in use.
        let in_use = service("in-use", base + 2);
        let in_use_segment = segment(base + 2, 0o600);
        let removed = remove_stuck_services(
            |n| n.starts_with(&format!("mmpc/{run}/")),
            Duration::from_secs(3600),
        )
        .unwrap();
        assert_eq!(removed.len(), 2, "{removed:?}");
        assert!(!half_removed.exists(), "a half-removed service must go");
        assert!(!uninitialised.exists());
        assert!(
            !uninitialised_segment.exists(),
            "its never initialised segment goes with it"
        );
        assert!(in_use.exists(), "a service in use must stay");
        assert!(in_use_segment.exists());
        std::fs::set_permissions(&in_use, std::fs::Permissions::from_mode(0o600)).unwrap();
        std::fs::remove_file(in_use).unwrap();
        std::fs::remove_file(in_use_segment).unwrap();
    }

    #[test]
    fn a_young_service_being_created_is_waited_for_not_removed() {
        // Two fresh static files "being created" of one run: one whose
        // creator lives and finishes 200 ms later (finalised, a readable
        // segment), one whose creator is gone. Removing at once, as the
        // launcher did when no role of the run was alive, takes both and
        // leaves the living creator on a service nobody else finds.
        let (dir, suffix) = service_files();
        std::fs::create_dir_all(&dir).unwrap();
        let global = &Config::global_config().global;
        let shm_prefix = global.prefix.to_string();
        let dynamic_suffix = global.service.dynamic_config_storage_suffix.to_string();
        let pid = std::process::id();
        let run = format!("stale-young-{pid}");
        let high = u64::MAX - 2000;
        let write = |stem: &str| {
            let path = dir.join(format!("iox2_staletest_{stem}_{pid}{suffix}"));
            std::fs::write(
                &path,
                format!(
                    "service_name = \"mmpc/{run}/{stem}\"\n[unique_service_id]\npayload_value = {pid}\nunique_value = {high}\n"
                ),
            )
            .unwrap();
            std::fs::set_permissions(&path, std::fs::Permissions::from_mode(CREATING_MODE))
                .unwrap();
            path
        };
        let living = write("living");
        let dead = write("dead");
        let prefix = format!("mmpc/{run}/");
        let segment = std::path::Path::new(SHARED_MEMORY_DIR).join(format!(
            "{shm_prefix}staletest_{}{dynamic_suffix}",
            (u128::from(high) << 64) | u128::from(pid)
        ));
        let creator = {
            let (living, segment) = (living.clone(), segment.clone());
            std::thread::spawn(move || {
                std::thread::sleep(Duration::from_millis(200));
                std::fs::write(&segment, b"").unwrap();
                std::fs::set_permissions(&segment, std::fs::Permissions::from_mode(0o600)).unwrap();
                std::fs::set_permissions(&living, std::fs::Permissions::from_mode(0o400)).unwrap();
            })
        };
        let removed = remove_stuck_services_once_aged(|n| n.starts_with(&prefix)).unwrap();
        creator.join().unwrap();
        assert_eq!(removed, vec![format!("mmpc/{run}/dead")]);
        assert!(living.exists(), "a living creator's service must stay");
        assert!(!dead.exists(), "a stuck service goes once it is old enough");
        std::fs::set_permissions(&living, std::fs::Permissions::from_mode(0o600)).unwrap();
        std::fs::remove_file(living).unwrap();
        std::fs::remove_file(segment).unwrap();
    }

    #[test]
    fn a_service_whose_last_user_was_killed_while_removing_it_opens_again() {
        // The exact state a launcher SIGKILLed half-way through dropping
        // the last handle of a service leaves: iceoryx2 removed the node's
        // tag and the dynamic segment, not yet the static file. Every open
        // then waited 1 s for the segment and failed with HangsInCreation.
        use crate::contract::ports::{create_node, open_pubsub};
        use crate::contract::{StateSample, STATE_QOS};
        let run = format!("stale-real-{}", std::process::id());
        let name = format!("mmpc/{run}/plant/state");
        let node = create_node(&format!("mmpc/{run}/killed")).unwrap();
        let service = open_pubsub::<StateSample>(&node, &name, &STATE_QOS).unwrap();
        let (dir, suffix) = service_files();
        let static_file = std::fs::read_dir(&dir)
            .unwrap()
            .flatten()
            .map(|e| e.path())
            .find(|p| {
                p.to_string_lossy().ends_with(&suffix)
                    && std::fs::read_to_string(p)
                        .is_ok_and(|c| recorded_service_name(&c) == Some(name.as_str()))
            })
            .expect("the service's static file");
        let content = std::fs::read_to_string(&static_file).unwrap();
        let id = recorded_unique_service_id(&content).expect("its unique id");
        let segment = find_dynamic_segment(id).expect("its dynamic segment").0;
        // Kill it half-way through the removal: nothing of it runs on.
        std::mem::forget(service);
        std::fs::remove_file(&segment).unwrap();
        let hash = static_file
            .file_stem()
            .unwrap()
            .to_string_lossy()
            .to_string();
        let node_dir = PathBuf::from(Config::global_config().global.node_dir().to_string())
            .join(node.id().value().to_string());
        let _ = std::fs::remove_file(node_dir.join(format!("{hash}.service_tag")));
        let opener = create_node(&format!("mmpc/{run}/rerun")).unwrap();
        let reopened = open_pubsub::<StateSample>(&opener, &name, &STATE_QOS);
        assert!(reopened.is_ok(), "{:?}", reopened.err());
    }
}
