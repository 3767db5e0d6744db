//! Peer liveness through iceoryx2's node registry (issue 6, item 2).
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
use iceoryx2::node::{NodeState, NodeView};
use iceoryx2::prelude::*;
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

/// Watches the nodes of one run.
pub struct Liveness {
    run_id: String,
    own_id: u128,
    config: Config,
    known: Vec<Known>,
    next_check: Instant,
    changes: Vec<PeerChange>,
    first: bool,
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
        }
    }

    /// The peers of the run alive at the last check, as (role, pid),
    /// including those already alive at the first check (which
    /// [`Liveness::check`] does not report as appeared).
    pub fn alive(&self) -> impl Iterator<Item = (&str, u32)> + '_ {
        self.known.iter().map(|k| (k.role.as_str(), k.pid))
    }

    /// When the next check is due.
    pub fn next_check(&self) -> Instant {
        self.next_check
    }

    /// A check is due at `now`.
    pub fn due(&self, now: Instant) -> bool {
        now >= self.next_check
    }

    /// Checks if due; returns the changes (empty if not due).
    pub fn check_if_due(&mut self, now: Instant) -> Result<&[PeerChange], LivenessError> {
        if !self.due(now) {
            self.changes.clear();
            return Ok(&self.changes);
        }
        self.check()
    }

    /// Lists the nodes now; removes dead peers' resources; returns what
    /// changed since the previous check.
    pub fn check(&mut self) -> Result<&[PeerChange], LivenessError> {
        self.next_check = Instant::now() + CHECK_INTERVAL;
        self.changes.clear();
        for known in &mut self.known {
            known.seen = false;
        }
        let mut dead = Vec::new();
        let (run_id, own_id) = (self.run_id.as_str(), self.own_id);
        let known = &mut self.known;
        let changes = &mut self.changes;
        let report_new = !self.first;
        Node::<ipc::Service>::list(&self.config, |state| {
            let (view_id, details, is_dead) = match &state {
                NodeState::Alive(view) => (view.id().value(), view.details().clone(), false),
                NodeState::Dead(view) => (view.id().value(), view.details().clone(), true),
                NodeState::Inaccessible(_) | NodeState::Undefined(_) => {
                    return CallbackProgression::Continue
                }
            };
            let Some(details) = details else {
                return CallbackProgression::Continue;
            };
            let Some(role) = role_of(details.name().as_str(), run_id) else {
                return CallbackProgression::Continue;
            };
            if view_id == own_id {
                return CallbackProgression::Continue;
            }
            let pid = details.process_id().value() as u32;
            if is_dead {
                if let NodeState::Dead(view) = state {
                    dead.push((view, role.to_string(), pid));
                }
                return CallbackProgression::Continue;
            }
            match known.iter_mut().find(|k| k.id == view_id) {
                Some(entry) => entry.seen = true,
                None => {
                    known.push(Known {
                        id: view_id,
                        role: role.to_string(),
                        pid,
                        seen: true,
                    });
                    if report_new {
                        changes.push(PeerChange::Appeared {
                            role: role.to_string(),
                            pid,
                        });
                    }
                }
            }
            CallbackProgression::Continue
        })
        .map_err(|e| LivenessError {
            reason: format!("{e:?}"),
        })?;
        self.first = false;
        let dead_ids: Vec<u128> = dead.iter().map(|(v, _, _)| v.id().value()).collect();
        for (view, role, pid) in dead {
            let cleaned = view.try_remove_stale_resources().is_ok();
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
        Ok(&self.changes)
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
