//! `recorder inspect FILE`: a human-readable account of a recording —
//! channels with schema names and message counts, duration, metadata,
//! attachments, whether the file is complete, and the model it records
//! (read from the file's metadata: field names and dimensions are in its
//! schemas, nothing here assumes the unicycle).

use crate::metadata::{self, RUN_METADATA};
use crate::scan::Scan;
use std::fmt::Write;

/// The model of the recording, with its state components (from the
/// schema of `/plant/state` as the file has it).
fn model_line(scan: &Scan) -> String {
    let named = scan
        .metadata
        .iter()
        .find(|(name, _)| name.as_str() == RUN_METADATA)
        .and_then(|(_, entries)| metadata::model_of(entries).map(str::to_string));
    let model = named
        .unwrap_or_else(|| "unicycle (no model key: recorded before models were named)".into());
    let state = scan
        .metadata
        .iter()
        .find(|(name, _)| name.as_str() == RUN_METADATA)
        .and_then(|(_, entries)| entries.get("state_components").cloned());
    match state {
        Some(components) => format!("{model}; state {components}"),
        None => model,
    }
}

/// The report `recorder inspect` prints for `scan` of `path`.
pub fn report(path: &str, scan: &Scan) -> String {
    let mut out = String::new();
    let _ = writeln!(out, "file: {path} ({} bytes)", scan.file_bytes);
    let _ = writeln!(out, "model: {}", model_line(scan));
    if scan.is_complete() {
        let _ = writeln!(
            out,
            "complete: yes (data end, summary and footer present, CRCs match)"
        );
    } else if scan.truncated {
        let reason = scan.error.as_deref().unwrap_or("no footer");
        let _ = writeln!(
            out,
            "complete: NO, TRUNCATED ({reason}); {} messages readable up to the cut; `minmax-mpc recorder recover {path} OUT` writes a complete, indexed copy",
            scan.messages()
        );
    } else {
        let reason = scan.error.as_deref().unwrap_or("no footer");
        let _ = writeln!(
            out,
            "complete: NO ({reason}); {} messages readable up to that point",
            scan.messages()
        );
    }
    match scan.log_time_range() {
        Some((first, last)) => {
            let _ = writeln!(
                out,
                "duration: {:.3} s (log_time {first} .. {last} ns)",
                (last - first) as f64 * 1e-9
            );
        }
        None => {
            let _ = writeln!(out, "duration: no messages");
        }
    }
    let _ = writeln!(
        out,
        "messages: {} in {} chunks",
        scan.messages(),
        scan.chunks
    );
    let _ = writeln!(out, "channels:");
    for (id, channel) in &scan.channels {
        let sequences = channel
            .sequence_range
            .map_or(String::new(), |(a, b)| format!("  seq {a}..={b}"));
        let _ = writeln!(
            out,
            "  {id:>3} {:<26} {:<26} {:>8} msgs{sequences}",
            channel.topic, channel.schema_name, channel.messages
        );
    }
    for (name, entries) in &scan.metadata {
        let _ = writeln!(out, "metadata '{name}':");
        for (key, value) in entries {
            let _ = writeln!(out, "  {key} = {value}");
        }
    }
    for (name, media_type, size) in &scan.attachments {
        let _ = writeln!(out, "attachment: {name} ({media_type}, {size} bytes)");
    }
    out
}
