//! `recorder inspect FILE`: a human-readable account of a recording —
//! channels with schema names and message counts, duration, metadata,
//! attachments, and whether the file is complete.

use crate::scan::Scan;
use std::fmt::Write;

/// The report `recorder inspect` prints for `scan` of `path`.
pub fn report(path: &str, scan: &Scan) -> String {
    let mut out = String::new();
    let _ = writeln!(out, "file: {path} ({} bytes)", scan.file_bytes);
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
