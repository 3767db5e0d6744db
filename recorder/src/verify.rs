//! `recorder verify FILE`: passes only a recording that is complete, has
//! valid CRCs, and on every channel has continuous sequence numbers (no gap,
//! no duplicate) with times that never go back.

use crate::scan::Scan;
use std::fmt::Write;

/// The verdict on a scanned recording.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Verdict {
    /// One line per problem; empty means the file passed.
    pub problems: Vec<String>,
}

impl Verdict {
    /// No problem found.
    pub fn passed(&self) -> bool {
        self.problems.is_empty()
    }
}

/// Checks `scan`.
pub fn verify(scan: &Scan) -> Verdict {
    let mut problems = Vec::new();
    if let Some(error) = &scan.error {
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
    for channel in scan.channels.values() {
        if channel.schema_name.is_empty() {
            problems.push(format!("{}: no schema", channel.topic));
        }
        for issue in &channel.issues {
            problems.push(format!("{}: {issue}", channel.topic));
        }
        let unlisted = channel.issue_count - channel.issues.len() as u64;
        if unlisted > 0 {
            problems.push(format!(
                "{}: {unlisted} more ordering problems",
                channel.topic
            ));
        }
    }
    Verdict { problems }
}

/// The text `recorder verify` prints.
pub fn report(path: &str, scan: &Scan, verdict: &Verdict) -> String {
    let mut out = String::new();
    if verdict.passed() {
        let _ = writeln!(
            out,
            "{path}: OK ({} messages on {} channels, complete, CRCs valid, sequences continuous)",
            scan.messages(),
            scan.channels.len()
        );
    } else {
        let _ = writeln!(out, "{path}: FAILED, {} problems", verdict.problems.len());
        for problem in &verdict.problems {
            let _ = writeln!(out, "  {problem}");
        }
    }
    out
}
