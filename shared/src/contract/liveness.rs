//! Peer liveness through iceoryx2's node registry.
//!
//! A publisher keeps sending to a dead subscriber without an error, and
//! silence alone cannot tell "slow" from "dead". iceoryx2 can: every node
//! holds a monitor lock that the kernel releases when its process dies, so
//! `Node::list` reports a SIGKILLed process as [`NodeState::Dead`]. Each
//! process of a run names its node `mmpc/<run_id>/<role>` ([`node_name`]),
//! and a [`Liveness`] watcher lists the nodes every [`CHECK_INTERVAL`]
//! (never in a busy loop: callers check [`Liveness::due`] in their wait
//! loops), reports which peers of *this run* appeared, died or left, and
//! removes a dead peer's stale shared-memory resources at once, so a
//! restarted peer (or the next run) never trips over them.
//!
//! Only the node name ties a node to a run, so another run's nodes are
//! never reported and never cleaned up here.
//!
//! ```
//! use shared::contract::liveness::{node_name, role_of};
//! let name = node_name("demo-1", "plant");
//! assert_eq!(name, "mmpc/demo-1/plant");
//! assert_eq!(role_of(&name, "demo-1"), Some("plant"));
//! assert_eq!(role_of("mmpc/other/plant", "demo-1"), None);
//! ```

use super::event::{Event, EventCode, EventLevel, EventSource};
use super::names::SERVICE_ROOT;
use super::ports::IpcNode;
use iceoryx2::config::Config;
use iceoryx2::node::{NodeState, NodeView};
use iceoryx2::prelude::*;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{mpsc, Arc};
use std::time::{Duration, Instant};
use thiserror::Error;

/// How often a watcher lists the nodes: short against the watchdog's
/// reaction (2δ ≈ 33 ms already stops the robot), long enough that listing
/// costs nothing measurable (a few directory reads per check).
pub const CHECK_INTERVAL: Duration = Duration::from_millis(200);

/// The node name of `role` in run `run_id`: `mmpc/<run_id>/<role>`.
pub fn node_name(run_id: &str, role: &str) -> String {
    format!("{SERVICE_ROOT}/{run_id}/{role}")
}

/// The role of a node named `name` if it belongs to run `run_id`.
pub fn role_of<'a>(name: &'a str, run_id: &str) -> Option<&'a str> {
    let rest = name.strip_prefix(SERVICE_ROOT)?.strip_prefix('/')?;
    let role = rest.strip_prefix(run_id)?.strip_prefix('/')?;
    (!role.is_empty() && !role.contains('/')).then_some(role)
}

/// The node list could not be read.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
#[error("listing the iceoryx2 nodes failed: {reason}")]
pub struct LivenessError {
    /// iceoryx2's reason.
    pub reason: String,
}

/// What changed about one peer since the previous check.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum PeerChange {
    /// A node of the run appeared (a peer started or restarted).
    Appeared {
        /// Its role (`plant`, `controller`, `recorder`, …).
        role: String,
        /// Its process id.
        pid: u32,
    },
    /// A node of the run is dead (its process died without cleaning up).
    Died {
        /// Its role.
        role: String,
        /// Its process id.
        pid: u32,
        /// Its stale resources were removed by this check (`false`: another
        /// process is removing them, or they were already gone).
        cleaned: bool,
    },
    /// A node of the run disappeared without being seen dead: it exited
    /// cleanly, or it died and another process removed it first.
    Left {
        /// Its role.
        role: String,
        /// Its process id.
        pid: u32,
    },
}

impl PeerChange {
    /// The role concerned.
    pub fn role(&self) -> &str {
        match self {
            Self::Appeared { role, .. } | Self::Died { role, .. } | Self::Left { role, .. } => role,
        }
    }

    /// The peer is gone (died or left).
    pub fn is_gone(&self) -> bool {
        !matches!(self, Self::Appeared { .. })
    }

    /// The event `source` publishes about this change: `peer_gone` (warn
    /// if the peer died, info if it left) or `peer_appeared` (info); the
    /// text names the role and pid.
    pub fn event(&self, source: EventSource, time_s: f64, sequence: u64) -> Event {
        let (level, code) = match self {
            Self::Appeared { .. } => (EventLevel::Info, EventCode::PeerAppeared),
            Self::Died { .. } => (EventLevel::Warn, EventCode::PeerGone),
            Self::Left { .. } => (EventLevel::Info, EventCode::PeerGone),
        };
        Event::new(source, level, code, time_s, sequence, &self.to_string())
    }
}

impl std::fmt::Display for PeerChange {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Appeared { role, pid } => write!(f, "peer {role} (pid {pid}) appeared"),
            Self::Died { role, pid, cleaned } => write!(
                f,
                "peer {role} (pid {pid}) died; stale resources {}",
                if *cleaned {
                    "removed"
                } else {
                    "left to another process"
                }
            ),
            Self::Left { role, pid } => write!(f, "peer {role} (pid {pid}) left"),
        }
    }
}

#[derive(Debug, Clone)]
struct Known {
    id: u128,
    role: String,
    pid: u32,
    seen: bool,
}

/// One listing of the run's nodes (this process's own node left out).
#[derive(Debug)]
pub(super) struct Snapshot {
    /// When the listing started: a snapshot older than the last applied
    /// one is stale and skipped.
    taken: Instant,
    /// Living peers: node id, role, pid.
    pub(super) alive: Vec<(u128, String, u32)>,
    /// Dead peers: node id, role, pid, whether this listing removed their
    /// stale resources.
    dead: Vec<(u128, String, u32, bool)>,
}

/// Lists the nodes of run `run_id` other than `own_id`, removing dead
/// nodes' stale resources on the way: this run's (reported) and any other
/// run's (not reported; see [`remove_dead_node`]).
fn list_run_nodes(config: &Config, run_id: &str, own_id: u128) -> Result<Snapshot, LivenessError> {
    crate::timeline::span(
        crate::timeline::Stage::ListingBegin,
        crate::timeline::Stage::ListingEnd,
        || list_run_nodes_now(config, run_id, Some(own_id)),
    )
}

/// The listing of [`list_run_nodes`] without its timeline span: the one
/// listing of a run's nodes, also behind [`super::stale::live_roles`]
/// (which has no node of its own to leave out: `own_id` `None`).
pub(super) fn list_run_nodes_now(
    config: &Config,
    run_id: &str,
    own_id: Option<u128>,
) -> Result<Snapshot, LivenessError> {
    let taken = Instant::now();
    let mut alive = Vec::new();
    let mut dead_views = Vec::new();
    let mut foreign_dead = Vec::new();
    Node::<ipc::Service>::list(config, |state| {
        let (view_id, details, is_dead) = match &state {
            NodeState::Alive(view) => (view.id().value(), view.details().clone(), false),
            NodeState::Dead(view) => (view.id().value(), view.details().clone(), true),
            NodeState::Inaccessible(_) | NodeState::Undefined(_) => {
                return CallbackProgression::Continue
            }
        };
        let role = details
            .as_ref()
            .and_then(|details| role_of(details.name().as_str(), run_id))
            .map(str::to_string);
        let Some(role) = role else {
            // Another run's node, or one killed before it wrote its details.
            if let NodeState::Dead(view) = state {
                foreign_dead.push(view);
            }
            return CallbackProgression::Continue;
        };
        if Some(view_id) == own_id {
            return CallbackProgression::Continue;
        }
        let pid = details.map_or(0, |details| details.process_id().value() as u32);
        if is_dead {
            if let NodeState::Dead(view) = state {
                dead_views.push((view, role, pid));
            }
        } else {
            alive.push((view_id, role, pid));
        }
        CallbackProgression::Continue
    })
    .map_err(|e| LivenessError {
        reason: format!("{e:?}"),
    })?;
    let dead = dead_views
        .into_iter()
        .map(|(view, role, pid)| {
            let id = view.id().value();
            (id, role, pid, remove_dead_node(config, view))
        })
        .collect();
    for view in foreign_dead {
        remove_dead_node(config, view);
    }
    Ok(Snapshot { taken, alive, dead })
}

/// Removes a dead node's stale resources; where iceoryx2 cannot (a node
/// killed while it was being created or removed: no details file, or a
/// service it names is gone, and iceoryx2 answers `InternalError` every
/// time), removes the node's own files, which its monitor lock proves
/// nobody holds. Left in place, every listing by every later run reads
/// them again: 98 such nodes left by start-up kill trials made each
/// listing take 45–64 ms and the realtime IPC p99 7× worse (docs/ipc.md).
/// Whether anything was removed.
fn remove_dead_node(config: &Config, view: iceoryx2::node::DeadNodeView<ipc::Service>) -> bool {
    let id = view.id().value();
    if view.try_remove_stale_resources().is_ok() {
        return true;
    }
    super::stale::remove_dead_node_files(config, id)
}

/// The lister thread of [`Liveness::in_background`]: its snapshots, and a
/// flag it raises when one is waiting (so [`Liveness::due`] stays a load).
struct Background {
    snapshots: mpsc::Receiver<Result<Snapshot, LivenessError>>,
    fresh: Arc<AtomicBool>,
    thread: std::thread::Thread,
}

impl Drop for Background {
    fn drop(&mut self) {
        // The thread ends at its next send (the receiver is gone); wake it
        // now rather than at the end of its interval.
        self.thread.unpark();
    }
}

/// Puts the calling thread back under SCHED_OTHER (threads inherit their
/// creator's policy); failure leaves it as it was.
fn reset_to_normal_scheduling() {
    let param = libc::sched_param { sched_priority: 0 };
    // SAFETY: `param` is a valid sched_param for the call's duration.
    let _ = unsafe { libc::sched_setscheduler(0, libc::SCHED_OTHER, &param) };
}

/// Watches the nodes of one run.
pub struct Liveness {
    run_id: String,
    own_id: u128,
    config: Config,
    known: Vec<Known>,
    next_check: Instant,
    changes: Vec<PeerChange>,
    first: bool,
    /// When the snapshot applied last was taken.
    applied: Option<Instant>,
    background: Option<Background>,
}

impl Liveness {
    /// A watcher for run `run_id`, seen from `node` (which is never
    /// reported). The first check is due at once; it reports dead nodes
    /// (left by an earlier SIGKILL) but not the peers already alive.
    pub fn new(node: &IpcNode, run_id: &str) -> Self {
        Self {
            run_id: run_id.to_string(),
            own_id: node.id().value(),
            config: node.config().clone(),
            known: Vec::new(),
            next_check: Instant::now(),
            changes: Vec::new(),
            first: true,
            applied: None,
            background: None,
        }
    }

    /// The peers of the run alive at the last check, as (role, pid),
    /// including those already alive at the first check (which
    /// [`Liveness::check`] does not report as appeared).
    pub fn alive(&self) -> impl Iterator<Item = (&str, u32)> + '_ {
        self.known.iter().map(|k| (k.role.as_str(), k.pid))
    }

    /// Moves the periodic listing to a thread of its own (listing
    /// the nodes takes milliseconds when the machine holds many nodes, and
    /// on a control loop's thread it delayed samples by as much). The
    /// thread lists every [`CHECK_INTERVAL`] and removes dead peers'
    /// resources; [`Liveness::check_if_due`] then only compares its latest
    /// listing with what is known, without a system call. The first check
    /// The thread's first listing is immediate (it reports dead nodes left
    /// by an earlier run, as a synchronous first check does).
    /// [`Liveness::check`] still lists at once, for a caller that must know
    /// now.
    pub fn in_background(mut self) -> Self {
        if self.background.is_some() {
            return self;
        }
        let (sender, snapshots) = mpsc::channel();
        let fresh = Arc::new(AtomicBool::new(false));
        let thread_fresh = Arc::clone(&fresh);
        let (config, run_id, own_id) = (self.config.clone(), self.run_id.clone(), self.own_id);
        let spawned = std::thread::Builder::new()
            .name("liveness".into())
            .spawn(move || loop {
                // Never real-time: a SCHED_FIFO loop thread (see
                // crate::realtime) must not hand its priority to listing.
                reset_to_normal_scheduling();
                let snapshot = list_run_nodes(&config, &run_id, own_id);
                if sender.send(snapshot).is_err() {
                    return;
                }
                thread_fresh.store(true, Ordering::Release);
                std::thread::park_timeout(CHECK_INTERVAL);
            });
        // Without a thread (the OS refused one), checks stay synchronous.
        if let Ok(handle) = spawned {
            self.background = Some(Background {
                snapshots,
                fresh,
                thread: handle.thread().clone(),
            });
        }
        self
    }

    /// When the next check is due (synchronous mode; in the background
    /// mode a listing may arrive at any time, and this is a bound on it).
    pub fn next_check(&self) -> Instant {
        self.next_check
    }

    /// A check is due at `now` (in the background mode: a listing is
    /// waiting to be compared).
    pub fn due(&self, now: Instant) -> bool {
        match &self.background {
            Some(background) => background.fresh.load(Ordering::Acquire),
            None => now >= self.next_check,
        }
    }

    /// Checks if due; returns the changes (empty if not due). In the
    /// background mode this never lists the nodes itself.
    pub fn check_if_due(&mut self, now: Instant) -> Result<&[PeerChange], LivenessError> {
        if !self.due(now) {
            self.changes.clear();
            return Ok(&self.changes);
        }
        if self.background.is_none() {
            return self.check();
        }
        self.changes.clear();
        let mut pending = Vec::new();
        if let Some(background) = &self.background {
            background.fresh.store(false, Ordering::Release);
            while let Ok(snapshot) = background.snapshots.try_recv() {
                pending.push(snapshot);
            }
        }
        self.next_check = Instant::now() + CHECK_INTERVAL;
        for snapshot in pending {
            self.apply(snapshot?);
        }
        Ok(&self.changes)
    }

    /// Lists the nodes now; removes dead peers' resources; returns what
    /// changed since the previous check.
    pub fn check(&mut self) -> Result<&[PeerChange], LivenessError> {
        self.next_check = Instant::now() + CHECK_INTERVAL;
        self.changes.clear();
        let snapshot = list_run_nodes(&self.config, &self.run_id, self.own_id)?;
        self.apply(snapshot);
        Ok(&self.changes)
    }

    /// Compares `snapshot` with what is known; appends the changes.
    fn apply(&mut self, snapshot: Snapshot) {
        if self.applied.is_some_and(|applied| snapshot.taken < applied) {
            return;
        }
        self.applied = Some(snapshot.taken);
        for known in &mut self.known {
            known.seen = false;
        }
        let report_new = !self.first;
        for (id, role, pid) in snapshot.alive {
            match self.known.iter_mut().find(|k| k.id == id) {
                Some(entry) => entry.seen = true,
                None => {
                    if report_new {
                        self.changes.push(PeerChange::Appeared {
                            role: role.clone(),
                            pid,
                        });
                    }
                    self.known.push(Known {
                        id,
                        role,
                        pid,
                        seen: true,
                    });
                }
            }
        }
        self.first = false;
        let dead_ids: Vec<u128> = snapshot.dead.iter().map(|(id, ..)| *id).collect();
        for (_, role, pid, cleaned) in snapshot.dead {
            self.changes.push(PeerChange::Died { role, pid, cleaned });
        }
        self.known.retain(|k| {
            if k.seen {
                return true;
            }
            if !dead_ids.contains(&k.id) {
                changes_push_left(&mut self.changes, k);
            }
            false
        });
    }
}

fn changes_push_left(changes: &mut Vec<PeerChange>, known: &Known) {
    changes.push(PeerChange::Left {
        role: known.role.clone(),
        pid: known.pid,
    });
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::contract::ports::create_run_node;
    use std::os::unix::fs::PermissionsExt;

    #[test]
    fn roles_belong_to_one_run_only() {
        assert_eq!(role_of("mmpc/r1/plant", "r1"), Some("plant"));
        assert_eq!(role_of("mmpc/r1/plant", "r"), None);
        assert_eq!(role_of("mmpc/r10/plant", "r1"), None);
        assert_eq!(role_of("mmpc/r1/", "r1"), None);
        assert_eq!(role_of("mmpc/r1/a/b", "r1"), None);
        assert_eq!(role_of("plant", "r1"), None);
    }

    #[test]
    fn sees_peers_of_its_run_appear_and_leave_but_not_other_runs() {
        let run = format!("liveness-{}", std::process::id());
        let me = create_run_node(&run, "controller").unwrap();
        let mut watcher = Liveness::new(&me, &run);
        assert!(watcher.check().unwrap().is_empty());
        let other_run = create_run_node(&format!("{run}-other"), "plant").unwrap();
        let plant = create_run_node(&run, "plant").unwrap();
        let changes = watcher.check().unwrap().to_vec();
        assert_eq!(
            changes,
            vec![PeerChange::Appeared {
                role: "plant".into(),
                pid: std::process::id()
            }]
        );
        drop(plant);
        let changes = watcher.check().unwrap().to_vec();
        assert_eq!(changes.len(), 1);
        assert!(changes[0].is_gone() && changes[0].role() == "plant");
        assert!(watcher.check().unwrap().is_empty());
        drop(other_run);
    }

    /// Polls `check_if_due` until it reports something (at most 5 s).
    fn next_changes(watcher: &mut Liveness) -> Vec<PeerChange> {
        let until = Instant::now() + Duration::from_secs(5);
        while Instant::now() < until {
            let changes = watcher.check_if_due(Instant::now()).unwrap().to_vec();
            if !changes.is_empty() {
                return changes;
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        Vec::new()
    }

    /// Writes what a start-up kill leaves under iceoryx2's node directory
    /// (98 such nodes were found after the start-up trials): a free monitor
    /// (so the node is dead), no details, and a service tag naming a
    /// service that does not exist, so iceoryx2's own clean-up of it fails
    /// every time (`InternalError`). Returns the node's directory.
    fn write_a_node_killed_in_creation(id: u128) -> std::path::PathBuf {
        let global = &Config::global_config().global;
        let node_dir = std::path::PathBuf::from(global.node_dir().to_string());
        let own_dir = node_dir.join(id.to_string());
        std::fs::create_dir_all(&own_dir).expect("node dir");
        std::fs::write(
            own_dir.join(format!(
                "{}2c7cbcc7f47adbd9b721585eaa025bb3a41c848b.service_tag",
                global.prefix
            )),
            b"",
        )
        .expect("tag");
        let monitor = |suffix: &str| node_dir.join(format!("{}{id}.{suffix}", global.prefix));
        std::fs::write(monitor("node_monitor"), b"").expect("monitor");
        std::fs::write(monitor("node_monitor_owner_lock"), b"").expect("owner lock");
        // The context as iceoryx2 wrote it for the killed process.
        let context = monitor("node_monitor_context");
        std::fs::write(
            &context,
            [
                0xa4, 0x2f, 0, 0, 0x8d, 0xaf, 0x6b, 0x26, 0x5b, 0x4e, 0, 0, 0, 0, 0, 0,
            ],
        )
        .expect("context");
        std::fs::set_permissions(&context, std::fs::Permissions::from_mode(0o400))
            .expect("read-only");
        own_dir
    }

    #[test]
    fn a_dead_node_iceoryx2_cannot_clean_is_removed_by_any_runs_listing() {
        let id = 999_000_000_000_000_000_000_000_000_000_000 + u128::from(std::process::id());
        // The node first: creating one runs iceoryx2's own dead-node
        // clean-up, and the listing alone must remove this one.
        let me =
            create_run_node(&format!("lv-other-{}", std::process::id()), "launcher").expect("node");
        let own_dir = write_a_node_killed_in_creation(id);
        let mut watcher = Liveness::new(&me, "lv-other");
        watcher.check().expect("listing");
        assert!(!own_dir.exists(), "{} is still there", own_dir.display());
        let global = &Config::global_config().global;
        let node_dir = std::path::PathBuf::from(global.node_dir().to_string());
        let monitor = format!("{}{id}.", global.prefix);
        let left: Vec<_> = std::fs::read_dir(&node_dir)
            .expect("nodes")
            .flatten()
            .filter(|e| e.file_name().to_string_lossy().starts_with(&monitor))
            .map(|e| e.file_name())
            .collect();
        assert!(left.is_empty(), "monitor files left: {left:?}");
    }

    #[test]
    fn the_background_lister_sees_peers_appear_and_leave() {
        let run = format!("liveness-bg-{}", std::process::id());
        let me = create_run_node(&run, "controller").unwrap();
        let mut watcher = Liveness::new(&me, &run).in_background();
        // The first listing reports nothing alive that was already there.
        let early = create_run_node(&run, "recorder").unwrap();
        std::thread::sleep(CHECK_INTERVAL * 2);
        let _ = watcher.check_if_due(Instant::now()).unwrap();
        let plant = create_run_node(&run, "plant").unwrap();
        assert_eq!(
            next_changes(&mut watcher),
            vec![PeerChange::Appeared {
                role: "plant".into(),
                pid: std::process::id()
            }]
        );
        drop(plant);
        let changes = next_changes(&mut watcher);
        assert_eq!(changes.len(), 1, "{changes:?}");
        assert!(changes[0].is_gone() && changes[0].role() == "plant");
        // A synchronous check in between does not let an older background
        // listing undo what it saw.
        let again = create_run_node(&run, "plant").unwrap();
        assert_eq!(watcher.check().unwrap().len(), 1);
        std::thread::sleep(CHECK_INTERVAL * 2);
        assert!(watcher.check_if_due(Instant::now()).unwrap().is_empty());
        drop((again, early));
    }

    #[test]
    fn checks_are_not_due_before_the_interval() {
        let run = format!("liveness-due-{}", std::process::id());
        let me = create_run_node(&run, "plant").unwrap();
        let mut watcher = Liveness::new(&me, &run);
        let now = Instant::now();
        assert!(watcher.due(now));
        watcher.check().unwrap();
        assert!(!watcher.due(Instant::now()));
        assert!(watcher.check_if_due(Instant::now()).unwrap().is_empty());
        assert!(watcher.due(Instant::now() + CHECK_INTERVAL));
    }
}
