//! `recorder verify FILE`: passes only a recording that is complete, has
//! valid CRCs, that a seeking viewer can open (no empty chunk, chunk and
//! index times that are those of their messages, statistics that span the
//! run, schemas Foxglove's JSON Schema reader accepts; see
//! [`crate::structure`]), and on every channel has continuous sequence
//! numbers with times that never go back — except where the run itself
//! explains a break:
//!
//! * a gap on the plant's channels (`/plant/state`, `/tf`, `/scene/cone`,
//!   `/plant/ground_truth`) over which the plant's `overruns` count rose,
//!   or that a `deadline_overrun` event names, or whose every missing `k`
//!   a plant `measurement_lost` event names (the driver had no measurement,
//!   so the sample was never published — the controller's `sample_gap`
//!   warning for the same jump is then explained too);
//! * a gap in the samples the controller answered (`/controller/diagnostics`,
//!   `/scene/prediction`) where each missing `k` was rejected by the
//!   controller (a `sample_*` event naming it), was itself missing from
//!   the plant for an explained reason, or — in a realtime run only — was
//!   recorded from the plant and superseded by a newer sample before the
//!   controller decided (at most as many as the controller's `stopping`
//!   event says it skipped);
//! * a restart: sequence numbers going back or repeating on the plant's
//!   channels within [`RESTART_WINDOW_NS`] of a `peer_appeared` of the
//!   plant, on the controller's within that window of one of the
//!   controller (or, for answered samples, of the plant).
//!
//! Explained breaks are listed as notes, not problems.
//!
//! Every JSON message is also checked against its own channel's schema
//! ([`crate::message_schema`]; [`verify_bytes`]).

use crate::scan::{ChannelScan, Discontinuity, OrderIssue, RunNote, Scan};
use crate::topics::Topic;
use std::fmt::Write;

/// How far (in `log_time`) a `peer_appeared` may be from the restart it
/// explains: liveness is polled, so the note can come a little after the
/// first samples of the new process, or (the controller checks at once)
/// just before them.
pub const RESTART_WINDOW_NS: u64 = 5_000_000_000;

/// The verdict on a scanned recording.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Verdict {
    /// One line per problem; empty means the file passed.
    pub problems: Vec<String>,
    /// Sequence breaks the run's own events explain, one line each.
    pub explained: Vec<String>,
}

impl Verdict {
    /// No problem found.
    pub fn passed(&self) -> bool {
        self.problems.is_empty()
    }
}

/// Scans the file in `bytes` once and checks it: [`verify`], and every
/// JSON message against its own channel's schema.
pub fn verify_bytes(bytes: &[u8]) -> (Scan, Verdict) {
    let mut messages = crate::message_schema::MessageSchemaCheck::default();
    let scan = crate::scan::scan_bytes_visiting(bytes, |_, record| messages.visit(record));
    let mut verdict = verify(&scan);
    verdict.problems.extend(messages.problems());
    (scan, verdict)
}

/// Reads and checks the file at `path` ([`verify_bytes`]).
pub fn verify_file(path: &std::path::Path) -> Result<(Scan, Verdict), crate::scan::ScanOpenError> {
    let bytes = std::fs::read(path).map_err(|reason| crate::scan::ScanOpenError {
        path: path.to_path_buf(),
        reason,
    })?;
    Ok(verify_bytes(&bytes))
}

/// Checks `scan` (the file's structure, order and completeness; not the
/// messages against their schemas, which need the bytes: [`verify_bytes`]).
pub fn verify(scan: &Scan) -> Verdict {
    let mut problems = Vec::new();
    if let (Some(error), true) = (&scan.error, scan.truncated) {
        problems.push(format!(
            "{error} ({} messages readable up to the cut; `minmax-mpc recorder recover` writes a complete copy)",
            scan.messages()
        ));
    } else if let Some(error) = &scan.error {
        problems.push(format!(
            "incomplete or corrupt: {error} (after {} messages)",
            scan.messages()
        ));
    } else if !scan.saw_data_end {
        problems.push("no data-end record".to_string());
    }
    if scan.unknown_channel_messages > 0 {
        problems.push(format!(
            "{} messages on undefined channels",
            scan.unknown_channel_messages
        ));
    }
    if let Some(claimed) = scan.summary_message_count {
        if claimed != scan.messages() {
            problems.push(format!(
                "summary statistics claim {claimed} messages, the data section holds {}",
                scan.messages()
            ));
        }
    }
    problems.extend(crate::structure::chunk_problems(&scan.structure));
    problems.extend(crate::structure::schema_problems(&scan.structure));
    let mut explained = Vec::new();
    let explainer = Explainer::new(scan);
    for channel in scan.channels.values() {
        if channel.schema_name.is_empty() {
            problems.push(format!("{}: no schema", channel.topic));
        }
        let mut listed = 0u64;
        for issue in &channel.issues {
            if matches!(
                issue,
                OrderIssue::LogTimeBackwards { .. } | OrderIssue::PublishTimeBackwards { .. }
            ) {
                problems.push(format!("{}: {issue}", channel.topic));
                listed += 1;
            }
        }
        for (n, break_) in channel.discontinuities.iter().enumerate() {
            match explainer.explain(channel, break_) {
                Some(why) => explained.push(format!("{}: {} ({why})", channel.topic, break_.issue)),
                None if n < crate::scan::MAX_ISSUES => {
                    problems.push(format!("{}: {}", channel.topic, break_.issue))
                }
                None => {}
            }
            listed += 1;
        }
        let breaks_unexplained = channel
            .discontinuities
            .iter()
            .filter(|b| explainer.explain(channel, b).is_none())
            .count() as u64;
        let unlisted = channel.issue_count.saturating_sub(listed)
            + breaks_unexplained.saturating_sub(crate::scan::MAX_ISSUES as u64);
        if unlisted > 0 {
            problems.push(format!(
                "{}: {unlisted} more ordering problems",
                channel.topic
            ));
        }
    }
    if let Some(reported) = explainer.controller_skipped {
        let superseded = explained.iter().filter(|e| e.contains(SUPERSEDED)).count();
        let skipped: u64 = explainer.superseded_count(scan);
        if skipped > reported {
            problems.push(format!(
                "the controller says it skipped {reported} samples, {skipped} answered samples are missing as superseded ({superseded} gaps)"
            ));
        }
    }
    Verdict {
        problems,
        explained,
    }
}

const SUPERSEDED: &str = "superseded by a newer sample in a realtime run";

/// Tells a documented event from a defect (see the module docs).
struct Explainer<'a> {
    appeared: Vec<(&'a str, u64)>,
    overrun_sequences: Vec<u64>,
    lost: std::collections::BTreeSet<u64>,
    rejected: std::collections::BTreeSet<u64>,
    controller_skipped: Option<u64>,
    state: Option<&'a ChannelScan>,
    lockstep: bool,
}

impl<'a> Explainer<'a> {
    fn new(scan: &'a Scan) -> Self {
        let mut explainer = Self {
            appeared: Vec::new(),
            overrun_sequences: Vec::new(),
            lost: Default::default(),
            rejected: Default::default(),
            controller_skipped: None,
            state: scan
                .channels
                .values()
                .find(|c| c.topic == Topic::State.name()),
            lockstep: scan.lockstep,
        };
        for note in &scan.notes {
            match note {
                RunNote::PeerAppeared { role, log_time } => {
                    explainer.appeared.push((role.as_str(), *log_time))
                }
                RunNote::Overrun { sequence } => explainer.overrun_sequences.extend(*sequence),
                RunNote::MeasurementLost { sequence } => {
                    explainer.lost.insert(*sequence);
                }
                RunNote::Rejected { sequence } => {
                    explainer.rejected.insert(*sequence);
                }
                RunNote::ControllerSkipped(n) => {
                    *explainer.controller_skipped.get_or_insert(0) += n
                }
            }
        }
        explainer
    }

    fn appeared_near(&self, roles: &[&str], log_time: u64) -> Option<String> {
        self.appeared
            .iter()
            .find(|(role, at)| roles.contains(role) && at.abs_diff(log_time) <= RESTART_WINDOW_NS)
            .map(|(role, _)| format!("restart: peer_appeared of the {role}"))
    }

    /// Why the plant's gap `expected..got` on `/plant/state` is fine.
    fn state_gap(&self, expected: u32, got: u32) -> Option<String> {
        let state = self.state?;
        let break_ = state.discontinuities.iter().find(|b| {
            matches!(b.issue, OrderIssue::Gap { expected: e, got: g } if e == expected && g == got)
        })?;
        if break_
            .overruns
            .is_some_and(|(before, after)| after > before)
        {
            return Some("the plant's overrun count rose".to_string());
        }
        if (u64::from(expected)..u64::from(got)).all(|k| self.lost.contains(&k)) {
            return Some("the plant's measurement_lost events name every missing sample".into());
        }
        let range = u64::from(expected).saturating_sub(1)..=u64::from(got);
        self.overrun_sequences
            .iter()
            .any(|k| range.contains(k))
            .then(|| "a deadline_overrun event names it".to_string())
    }

    /// Whether the plant's state sample `k` is in the file.
    fn state_recorded(&self, k: u32) -> bool {
        self.state.is_some_and(|s| s.sequences.contains(&k))
    }

    /// Whether sample `k` is missing from `/plant/state` for an explained
    /// reason.
    fn state_missing_explained(&self, k: u32) -> bool {
        self.state.is_some_and(|s| {
            s.discontinuities.iter().any(|b| match b.issue {
                OrderIssue::Gap { expected, got } => {
                    (expected..got).contains(&k) && self.state_gap(expected, got).is_some()
                }
                _ => false,
            })
        })
    }

    fn explain(&self, channel: &ChannelScan, break_: &Discontinuity) -> Option<String> {
        let topic = Topic::from_name(&channel.topic)?;
        let restart = matches!(
            break_.issue,
            OrderIssue::Duplicate(_) | OrderIssue::Backwards { .. }
        );
        match topic {
            Topic::State | Topic::Transform | Topic::Cone | Topic::GroundTruth => {
                if restart {
                    return self.appeared_near(&["plant"], break_.log_time);
                }
                let OrderIssue::Gap { expected, got } = break_.issue else {
                    return None;
                };
                if topic == Topic::State {
                    return self.state_gap(expected, got);
                }
                (expected..got)
                    .all(|k| self.state_missing_explained(k))
                    .then(|| "the plant's own gap, explained".to_string())
            }
            Topic::Diagnostics | Topic::Prediction => {
                if restart {
                    return self.appeared_near(&["plant", "controller"], break_.log_time);
                }
                let OrderIssue::Gap { expected, got } = break_.issue else {
                    return None;
                };
                let mut superseded = false;
                for k in expected..got {
                    if self.rejected.contains(&u64::from(k)) || self.state_missing_explained(k) {
                        continue;
                    }
                    if !self.lockstep && self.state_recorded(k) {
                        superseded = true;
                        continue;
                    }
                    return None;
                }
                Some(if superseded {
                    SUPERSEDED.to_string()
                } else {
                    "rejected by the controller or missing from the plant".to_string()
                })
            }
            Topic::Command if restart => self.appeared_near(&["controller"], break_.log_time),
            _ => None,
        }
    }

    /// Answered samples missing as superseded, on `/controller/diagnostics`.
    fn superseded_count(&self, scan: &Scan) -> u64 {
        let Some(diagnostics) = scan
            .channels
            .values()
            .find(|c| c.topic == Topic::Diagnostics.name())
        else {
            return 0;
        };
        let mut count = 0;
        for break_ in &diagnostics.discontinuities {
            if let OrderIssue::Gap { expected, got } = break_.issue {
                count += (expected..got)
                    .filter(|&k| {
                        !self.rejected.contains(&u64::from(k))
                            && !self.state_missing_explained(k)
                            && self.state_recorded(k)
                    })
                    .count() as u64;
            }
        }
        count
    }
}

/// The text `recorder verify` prints.
pub fn report(path: &str, scan: &Scan, verdict: &Verdict) -> String {
    let mut out = String::new();
    if verdict.passed() {
        let breaks = match verdict.explained.len() {
            0 => "sequences continuous".to_string(),
            n => format!("sequences continuous but for {n} breaks the run's events explain"),
        };
        let _ = writeln!(
            out,
            "{path}: OK ({} messages on {} channels, complete, CRCs valid, chunks and schemas viewable, {breaks})",
            scan.messages(),
            scan.channels.len()
        );
    } else {
        let _ = writeln!(out, "{path}: FAILED, {} problems", verdict.problems.len());
        for problem in &verdict.problems {
            let _ = writeln!(out, "  {problem}");
        }
    }
    for note in &verdict.explained {
        let _ = writeln!(out, "  explained: {note}");
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::borrow::Cow;
    use std::collections::BTreeMap;

    /// A complete file with one JSON channel whose schema wants `{k: integer}`,
    /// and three messages, the second being `second`.
    fn file(second: &str) -> Vec<u8> {
        let mut out = std::io::Cursor::new(Vec::new());
        {
            let mut writer = mcap::Writer::new(&mut out).expect("writer");
            let schema = br#"{"type":"object","additionalProperties":false,"required":["k"],"properties":{"k":{"type":"integer"}}}"#;
            let schema_id = writer
                .add_schema("K", "jsonschema", schema)
                .expect("schema");
            let channel = writer
                .add_channel(schema_id, "/k", "json", &BTreeMap::new())
                .expect("channel");
            for (sequence, data) in [r#"{"k":0}"#, second, r#"{"k":2}"#].iter().enumerate() {
                let header = mcap::records::MessageHeader {
                    channel_id: channel,
                    sequence: sequence as u32,
                    log_time: sequence as u64 + 1,
                    publish_time: sequence as u64 + 1,
                };
                writer
                    .write_to_known_channel(&header, Cow::Borrowed(data.as_bytes()).as_ref())
                    .expect("message");
            }
            writer.finish().expect("finish");
        }
        out.into_inner()
    }

    #[test]
    fn a_message_that_does_not_match_its_channels_schema_fails_verify() {
        let (_, good) = verify_bytes(&file(r#"{"k":1}"#));
        assert!(
            !good.problems.iter().any(|p| p.contains("schema")),
            "{:?}",
            good.problems
        );
        let (_, bad) = verify_bytes(&file(r#"{"k":"one"}"#));
        assert!(!bad.passed());
        let listed: Vec<&String> = bad
            .problems
            .iter()
            .filter(|p| p.contains("does not match its schema"))
            .collect();
        assert_eq!(listed.len(), 1, "{:?}", bad.problems);
        assert!(
            listed[0].starts_with("/k: message 1 ")
                && listed[0].contains("k is \"one\", not of type integer"),
            "{}",
            listed[0]
        );
        let (_, extra) = verify_bytes(&file(r#"{"k":1,"j":2}"#));
        assert!(
            extra
                .problems
                .iter()
                .any(|p| p.contains("message 1") && p.contains("'j'")),
            "{:?}",
            extra.problems
        );
    }
}
