//! What a file looks like to a viewer that seeks: its chunks, their indexes,
//! the summary statistics and the schemas — the part of `recorder verify`
//! that a valid-but-unviewable file fails.
//!
//! A file can be valid MCAP, pass every CRC and still show nothing in
//! Foxglove. The defects that did that to our own recordings, each checked
//! here:
//!
//! * a chunk without messages (Foxglove Studio 1.48 refuses the whole file;
//!   newer readers take its zero start as the file's start, so the timeline
//!   begins in 1970);
//! * a chunk or chunk index whose start/end times are not those of the
//!   messages inside, or that starts at zero or before the year 2000;
//! * summary statistics whose start/end are not the first and last message;
//! * a JSON Schema that Foxglove's JSON Schema reader rejects: it takes one
//!   `type` per field (no `["number", "null"]` unions) and no arrays of
//!   arrays, and drops the whole channel otherwise ([`foxglove_schema_problems`]).
//!
//! This pass reads the file's top-level records with the mcap crate's
//! linear reader and opens each chunk itself, so it sees the chunk headers
//! that the message-level pass in [`crate::scan`] does not.

use mcap::read::{ChunkReader, LinearReader, Options};
use mcap::records::Record;
use serde_json::Value;
use std::collections::BTreeMap;

/// Unix time of 2000-01-01, ns: a chunk starting earlier has a zero or
/// non-Unix time.
pub const YEAR_2000_NS: u64 = 946_684_800_000_000_000;

/// One chunk as written, with what it holds.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ChunkFacts {
    /// `message_start_time` of the chunk header, ns.
    pub header_start: u64,
    /// `message_end_time` of the chunk header, ns.
    pub header_end: u64,
    /// Messages inside.
    pub messages: u64,
    /// Earliest and latest `log_time` of the messages inside.
    pub log_time_range: Option<(u64, u64)>,
}

/// One chunk index of the summary.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ChunkIndexFacts {
    /// `message_start_time`, ns.
    pub start: u64,
    /// `message_end_time`, ns.
    pub end: u64,
    /// Channels with a message index for this chunk.
    pub indexed_channels: usize,
}

/// The structure of a file.
#[derive(Debug, Clone, Default)]
pub struct Structure {
    /// Chunks, in file order.
    pub chunks: Vec<ChunkFacts>,
    /// Chunk indexes of the summary, in file order.
    pub chunk_indexes: Vec<ChunkIndexFacts>,
    /// `message_start_time`, `message_end_time` of the statistics record.
    pub statistics_range: Option<(u64, u64)>,
    /// Schemas by id: name, encoding, data.
    pub schemas: BTreeMap<u16, (String, String, Vec<u8>)>,
    /// Earliest and latest `log_time` over all messages.
    pub log_time_range: Option<(u64, u64)>,
    /// The error that stopped the pass, if any.
    pub error: Option<String>,
}

fn widen(range: Option<(u64, u64)>, t: u64) -> Option<(u64, u64)> {
    Some(match range {
        None => (t, t),
        Some((lo, hi)) => (lo.min(t), hi.max(t)),
    })
}

/// Reads the structure of an MCAP file held in memory (a truncated file is
/// read up to its last whole record).
pub fn read_structure(bytes: &[u8]) -> Structure {
    let mut structure = Structure::default();
    let reader = match LinearReader::new_with_options(bytes, Options::IgnoreEndMagic.into()) {
        Ok(reader) => reader,
        Err(error) => {
            structure.error = Some(error.to_string());
            return structure;
        }
    };
    for record in reader {
        let record = match record {
            Ok(record) => record,
            Err(error) => {
                structure.error = Some(error.to_string());
                break;
            }
        };
        match record {
            Record::Chunk { header, data } => {
                let mut chunk = ChunkFacts {
                    header_start: header.message_start_time,
                    header_end: header.message_end_time,
                    messages: 0,
                    log_time_range: None,
                };
                let inner = match ChunkReader::new(header, &data) {
                    Ok(inner) => inner,
                    Err(error) => {
                        structure.error = Some(error.to_string());
                        break;
                    }
                };
                for record in inner {
                    match record {
                        Ok(Record::Message { header, .. }) => {
                            chunk.messages += 1;
                            chunk.log_time_range = widen(chunk.log_time_range, header.log_time);
                            structure.log_time_range =
                                widen(structure.log_time_range, header.log_time);
                        }
                        Ok(Record::Schema { header, data }) => {
                            structure
                                .schemas
                                .insert(header.id, (header.name, header.encoding, data.into()));
                        }
                        Ok(_) => {}
                        Err(error) => {
                            structure.error = Some(error.to_string());
                            break;
                        }
                    }
                }
                structure.chunks.push(chunk);
            }
            Record::Message { header, .. } => {
                structure.log_time_range = widen(structure.log_time_range, header.log_time);
            }
            Record::Schema { header, data } => {
                structure
                    .schemas
                    .insert(header.id, (header.name, header.encoding, data.into()));
            }
            Record::ChunkIndex(index) => structure.chunk_indexes.push(ChunkIndexFacts {
                start: index.message_start_time,
                end: index.message_end_time,
                indexed_channels: index.message_index_offsets.len(),
            }),
            Record::Statistics(stats) => {
                structure.statistics_range =
                    Some((stats.message_start_time, stats.message_end_time))
            }
            _ => {}
        }
    }
    structure
}

/// Every way the file's chunks, indexes and statistics would mislead or
/// stop a viewer, one line each.
pub fn chunk_problems(structure: &Structure) -> Vec<String> {
    let mut problems = Vec::new();
    for (i, chunk) in structure.chunks.iter().enumerate() {
        let Some((first, last)) = chunk.log_time_range else {
            problems.push(format!(
                "chunk {i} holds no messages (Foxglove Studio 1.48 refuses the file; newer viewers start its timeline at the chunk's time {})",
                chunk.header_start
            ));
            continue;
        };
        if (chunk.header_start, chunk.header_end) != (first, last) {
            problems.push(format!(
                "chunk {i}: header says messages from {} to {} ns, its {} messages run from {first} to {last} ns",
                chunk.header_start, chunk.header_end, chunk.messages
            ));
        }
        if chunk.header_start < YEAR_2000_NS {
            problems.push(format!(
                "chunk {i} starts at {} ns, before the year 2000 (a zero or non-Unix log_time: the timeline would start in 1970)",
                chunk.header_start
            ));
        }
    }
    if !structure.chunk_indexes.is_empty()
        && structure.chunk_indexes.len() != structure.chunks.len()
    {
        problems.push(format!(
            "the summary indexes {} chunks, the file holds {}",
            structure.chunk_indexes.len(),
            structure.chunks.len()
        ));
    }
    for (i, (index, chunk)) in structure
        .chunk_indexes
        .iter()
        .zip(&structure.chunks)
        .enumerate()
    {
        if (index.start, index.end) != (chunk.header_start, chunk.header_end) {
            problems.push(format!(
                "chunk index {i} says {}..{} ns, the chunk itself {}..{} ns",
                index.start, index.end, chunk.header_start, chunk.header_end
            ));
        }
        if index.indexed_channels == 0 && chunk.messages > 0 {
            problems.push(format!(
                "chunk index {i} lists no message indexes for a chunk with {} messages",
                chunk.messages
            ));
        }
    }
    if let (Some(claimed), Some(actual)) = (structure.statistics_range, structure.log_time_range) {
        if claimed != actual {
            problems.push(format!(
                "statistics say the file runs from {} to {} ns, its messages run from {} to {} ns",
                claimed.0, claimed.1, actual.0, actual.1
            ));
        }
    }
    problems
}

/// Every JSON Schema of the file that Foxglove's JSON Schema reader
/// rejects, one line each, named like Foxglove's own error.
pub fn schema_problems(structure: &Structure) -> Vec<String> {
    let mut problems = Vec::new();
    for (name, encoding, data) in structure.schemas.values() {
        if encoding != "jsonschema" {
            continue;
        }
        match serde_json::from_slice::<Value>(data) {
            Ok(schema) => {
                for problem in foxglove_schema_problems(&schema) {
                    problems.push(format!("schema {name}: {problem}"));
                }
            }
            Err(error) => problems.push(format!("schema {name} is not JSON: {error}")),
        }
    }
    problems
}

/// What Foxglove's JSON Schema reader (Studio 1.48's and current
/// Lichtblick's `parseJsonSchema`) rejects in `schema`, an object schema:
/// a field whose `type` is not one of `boolean`, `string`, `number`,
/// `integer`, `object`, `array` (a union such as `["number", "null"]`
/// included), a `oneOf` whose options are not all `const`s, and an array
/// whose items are arrays. Each makes Foxglove drop the whole channel.
pub fn foxglove_schema_problems(schema: &Value) -> Vec<String> {
    let mut problems = Vec::new();
    check_object(schema, "", &mut problems);
    problems
}

fn check_object(schema: &Value, prefix: &str, problems: &mut Vec<String>) {
    let Some(properties) = schema.get("properties").and_then(Value::as_object) else {
        return;
    };
    for (name, field) in properties {
        let path = format!("{prefix}{name}");
        if let Some(options) = field.get("oneOf") {
            let all_const = options.as_array().is_some_and(|o| {
                o.iter()
                    .all(|o| o.get("const").is_some_and(Value::is_number))
            });
            if !all_const {
                problems.push(format!(
                    "{path}: oneOf other than numeric constants is not supported"
                ));
            }
            continue;
        }
        match field.get("type") {
            Some(Value::String(t)) if matches!(t.as_str(), "boolean" | "string" | "number" | "integer") => {}
            Some(Value::String(t)) if t == "object" => {
                check_object(field, &format!("{path}."), problems)
            }
            Some(Value::String(t)) if t == "array" => check_items(field, &path, problems),
            other => problems.push(format!(
                "{path}: unsupported type {} (one type per field: a union such as [\"number\", \"null\"] drops the channel)",
                other.map_or_else(|| "(none)".to_string(), Value::to_string)
            )),
        }
    }
}

fn check_items(field: &Value, path: &str, problems: &mut Vec<String>) {
    let Some(items) = field.get("items") else {
        problems.push(format!("{path}: an array without items"));
        return;
    };
    if items.get("oneOf").is_some() {
        return;
    }
    match items.get("type") {
        Some(Value::String(t)) if matches!(t.as_str(), "boolean" | "string" | "number" | "integer") => {}
        Some(Value::String(t)) if t == "object" => check_object(items, &format!("{path}[]."), problems),
        Some(Value::String(t)) if t == "array" => problems.push(format!(
            "{path}: an array of arrays (unsupported type \"array\" for array item; use a flat array with its dimensions)"
        )),
        other => problems.push(format!(
            "{path}: unsupported type {} for array item (one type per item: a union such as [\"number\", \"null\"] drops the channel)",
            other.map_or_else(|| "(none)".to_string(), Value::to_string)
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::topics::Topic;
    use serde_json::json;

    #[test]
    fn every_schema_we_write_passes_foxglove_rules() {
        for topic in Topic::ALL {
            let schema: Value = serde_json::from_str(topic.schema()).expect("schema");
            assert_eq!(
                foxglove_schema_problems(&schema),
                Vec::<String>::new(),
                "{}",
                topic.schema_name()
            );
        }
    }

    #[test]
    fn unions_and_arrays_of_arrays_are_caught_where_foxglove_fails() {
        let schema = json!({
            "type": "object",
            "properties": {
                "d": {"type": ["number", "null"]},
                "state": {"type": "array", "items": {"type": ["number", "null"]}},
                "lambda": {"type": "array", "items": {"type": "array", "items": {"type": "number"}}},
                "ok": {"type": "array", "items": {"type": "object", "properties": {
                    "x": {"type": "number"}, "bad": {"type": "null"}}}},
                "level": {"oneOf": [{"const": 0}, {"const": 1}]},
            }
        });
        let problems = foxglove_schema_problems(&schema);
        assert_eq!(problems.len(), 4, "{problems:#?}");
        for name in ["d:", "state:", "lambda:", "ok[].bad:"] {
            assert!(
                problems.iter().any(|p| p.starts_with(name)),
                "{name}: {problems:#?}"
            );
        }
        assert!(problems.iter().any(|p| p.contains("array of arrays")));
    }
}
