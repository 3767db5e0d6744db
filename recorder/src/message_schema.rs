//! Every JSON message checked against its own channel's JSON Schema, for
//! `recorder verify`.
//!
//! A schema that Foxglove accepts says nothing about the messages under it:
//! a message with a field the schema lacks, a string where it says number,
//! or a missing required field is shown wrongly or not at all, and a tool
//! reading the file by its schema misreads it. So `verify` checks each
//! message of a `json` channel whose schema is `jsonschema` against that
//! schema, as the message's channel names it.
//!
//! The check covers the keywords the recorder's schemas use (`type`, a
//! list of types included; `properties`, `required`,
//! `additionalProperties: false`; `items`; `enum`, `const`, `oneOf`;
//! `minimum`, `maximum`); others are ignored. It needs no JSON Schema
//! library: that subset is a few dozen lines, and the check must run over
//! every message of a long run.

use mcap::records::Record;
use serde_json::Value;
use std::collections::BTreeMap;

/// Mismatches listed per channel; the count is always exact.
pub const MAX_LISTED_PER_CHANNEL: usize = 3;

/// Why `value` (at `path`) does not match `schema`, if it does not.
pub fn mismatch(value: &Value, schema: &Value, path: &str) -> Option<String> {
    let here = if path.is_empty() { "the message" } else { path };
    if let Some(types) = schema.get("type") {
        let allowed: Vec<&str> = match types {
            Value::String(t) => vec![t.as_str()],
            Value::Array(list) => list.iter().filter_map(Value::as_str).collect(),
            _ => Vec::new(),
        };
        if !allowed.is_empty() && !allowed.iter().any(|t| has_type(value, t)) {
            return Some(format!(
                "{here} is {value}, not of type {}",
                allowed.join(" or ")
            ));
        }
    }
    if let Some(constant) = schema.get("const") {
        if !same(value, constant) {
            return Some(format!("{here} is {value}, not the constant {constant}"));
        }
    }
    if let Some(options) = schema.get("enum").and_then(Value::as_array) {
        if !options.iter().any(|o| same(value, o)) {
            return Some(format!(
                "{here} is {value}, not one of {}",
                Value::from(options.clone())
            ));
        }
    }
    if let Some(options) = schema.get("oneOf").and_then(Value::as_array) {
        let matching = options
            .iter()
            .filter(|o| mismatch(value, o, path).is_none())
            .count();
        if matching != 1 {
            return Some(format!(
                "{here} is {value}: matches {matching} of the {} oneOf options, not exactly one",
                options.len()
            ));
        }
    }
    if let Some(number) = value.as_f64() {
        if let Some(min) = schema.get("minimum").and_then(Value::as_f64) {
            if number < min {
                return Some(format!("{here} is {number}, below the minimum {min}"));
            }
        }
        if let Some(max) = schema.get("maximum").and_then(Value::as_f64) {
            if number > max {
                return Some(format!("{here} is {number}, above the maximum {max}"));
            }
        }
    }
    if let Value::Object(fields) = value {
        let properties = schema.get("properties").and_then(Value::as_object);
        for key in schema
            .get("required")
            .and_then(Value::as_array)
            .into_iter()
            .flatten()
            .filter_map(Value::as_str)
        {
            if !fields.contains_key(key) {
                return Some(format!(
                    "{here} lacks the required field '{}'",
                    join(path, key)
                ));
            }
        }
        let closed = schema.get("additionalProperties") == Some(&Value::Bool(false));
        for (key, field) in fields {
            match properties.and_then(|p| p.get(key)) {
                Some(field_schema) => {
                    if let Some(why) = mismatch(field, field_schema, &join(path, key)) {
                        return Some(why);
                    }
                }
                None if closed => {
                    return Some(format!(
                        "{here} has the field '{}', which its schema does not allow",
                        join(path, key)
                    ))
                }
                None => {}
            }
        }
    }
    if let (Value::Array(items), Some(item_schema)) = (value, schema.get("items")) {
        for (i, item) in items.iter().enumerate() {
            if let Some(why) = mismatch(item, item_schema, &format!("{path}[{i}]")) {
                return Some(why);
            }
        }
    }
    None
}

fn join(path: &str, key: &str) -> String {
    if path.is_empty() {
        key.to_string()
    } else {
        format!("{path}.{key}")
    }
}

fn same(a: &Value, b: &Value) -> bool {
    match (a.as_f64(), b.as_f64()) {
        (Some(x), Some(y)) => x == y,
        _ => a == b,
    }
}

fn has_type(value: &Value, name: &str) -> bool {
    match name {
        "null" => value.is_null(),
        "boolean" => value.is_boolean(),
        "string" => value.is_string(),
        "object" => value.is_object(),
        "array" => value.is_array(),
        "number" => value.is_number(),
        "integer" => {
            value.is_i64() || value.is_u64() || value.as_f64().is_some_and(|x| x.fract() == 0.0)
        }
        _ => true,
    }
}

/// The per-message check over one pass of a file (fed by
/// [`crate::scan::scan_bytes_visiting`]).
#[derive(Debug, Default)]
pub struct MessageSchemaCheck {
    schemas: BTreeMap<u16, Value>,
    /// Channel id → (topic, schema id) of the channels checked.
    channels: BTreeMap<u16, (String, u16)>,
    /// Topic → (mismatches in total, the first few).
    found: BTreeMap<String, (u64, Vec<String>)>,
    /// Messages checked.
    pub checked: u64,
}

impl MessageSchemaCheck {
    /// Looks at one record of the file.
    pub fn visit(&mut self, record: &Record<'_>) {
        match record {
            Record::Schema { header, data } if header.encoding == "jsonschema" => {
                if let Ok(schema) = serde_json::from_slice::<Value>(data) {
                    self.schemas.insert(header.id, schema);
                }
            }
            Record::Channel(channel) if channel.message_encoding == "json" => {
                self.channels
                    .insert(channel.id, (channel.topic.clone(), channel.schema_id));
            }
            Record::Message { header, data } => {
                let Some((topic, schema_id)) = self.channels.get(&header.channel_id) else {
                    return;
                };
                let Some(schema) = self.schemas.get(schema_id) else {
                    return;
                };
                self.checked += 1;
                let why = match serde_json::from_slice::<Value>(data) {
                    Ok(value) => mismatch(&value, schema, ""),
                    Err(error) => Some(format!("not JSON: {error}")),
                };
                if let Some(why) = why {
                    let entry = self.found.entry(topic.clone()).or_default();
                    entry.0 += 1;
                    if entry.1.len() < MAX_LISTED_PER_CHANNEL {
                        entry.1.push(format!(
                            "{topic}: message {} does not match its schema: {why}",
                            header.sequence
                        ));
                    }
                }
            }
            _ => {}
        }
    }

    /// One line per listed mismatch, and per channel with more.
    pub fn problems(&self) -> Vec<String> {
        let mut problems = Vec::new();
        for (topic, (count, listed)) in &self.found {
            problems.extend(listed.iter().cloned());
            let more = count.saturating_sub(listed.len() as u64);
            if more > 0 {
                problems.push(format!(
                    "{topic}: {more} more messages do not match its schema"
                ));
            }
        }
        problems
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn schema() -> Value {
        json!({
            "type": "object",
            "additionalProperties": false,
            "required": ["k", "u"],
            "properties": {
                "k": {"type": "integer", "minimum": 0},
                "u": {"type": "array", "items": {"type": "number"}},
                "status": {"type": "string", "enum": ["apply", "stop"]},
                "t": {"type": ["number", "null"]},
                "level": {"oneOf": [{"const": 1}, {"const": 2}]}
            }
        })
    }

    #[test]
    fn a_message_that_matches_passes_and_each_kind_of_mismatch_is_named() {
        let s = schema();
        let ok = json!({"k": 3, "u": [1.0, -1.0], "status": "stop", "t": null, "level": 2});
        assert_eq!(mismatch(&ok, &s, ""), None);
        let cases = [
            (json!({"k": 3}), "lacks the required field 'u'"),
            (json!({"k": 3, "u": [], "x": 1}), "has the field 'x'"),
            (
                json!({"k": "3", "u": []}),
                "k is \"3\", not of type integer",
            ),
            (json!({"k": -1, "u": []}), "below the minimum"),
            (json!({"k": 1, "u": [1.0, "a"]}), "u[1] is \"a\""),
            (json!({"k": 1, "u": [], "status": "go"}), "not one of"),
            (json!({"k": 1, "u": [], "level": 3}), "0 of the 2 oneOf"),
            (
                json!({"k": 1, "u": [], "t": "now"}),
                "not of type number or null",
            ),
            (json!([1]), "the message is [1], not of type object"),
        ];
        for (value, needle) in cases {
            let why = mismatch(&value, &s, "").unwrap_or_else(|| panic!("{value} passed"));
            assert!(why.contains(needle), "{value}: {why}");
        }
    }
}
