//! The unicycle's outputs do not change when the chain is made generic over
//! the model: `sim --json` reports, a lockstep
//! three-process run's launcher report, and every recorded message of that
//! run, field names included, equal the golden files captured from main
//! before the change (commit 271a4b3) under `tests/golden/unicycle/`.
//!
//! What is masked, and why (wall clock or host, never model output):
//! * `solve_us` of `sim` and the launcher's timing figures (`pids`, `files`,
//!   `plant_stats.{compute_us, ipc_latency_us, round_trip_us, cpu_s, wall_s,
//!   max_lateness_us}`), the run id and paths;
//! * `compute_time_ms` (commands), `solve_time_ms` (diagnostics) and every
//!   Foxglove `timestamp` (run start is wall time); MCAP `log_time` is not
//!   compared (the plant's `t` in each payload is);
//! * metadata `git_revision`, `run_id`, `first_segment`, `scenario_source`
//!   and the recorder's `payload_bytes` (the timing fields' text length)
//!   and `flushes` (every flush interval of wall time);
//! * the metadata key `model` is new (the recording names its model): it
//!   must be `unicycle` and is compared apart from the golden file;
//! * `/log` and `/events` texts: the order in which three processes log is
//!   not deterministic and the texts carry pids and latencies, so `/events`
//!   is compared as the sorted multiset of `(source, code_name)` without
//!   the liveness events (`peer_*`: whether the recorder still hears a
//!   peer leave is timing), hence the recorder's `events.received` is
//!   masked too, and `/log`
//!   by its schema and the set of its sources only (the recorder logs
//!   "peer appeared" a varying number of times).
//!
//! Every other value is compared exactly: schemas byte for byte (as a
//! digest plus their property names), the first message of every channel
//! in full and a digest of the whole channel.
//!
//! To regenerate (only ever from a tree whose unicycle output is the
//! reference): `MMPC_UPDATE_GOLDEN=1 cargo test --release --test unicycle_unchanged`.

mod ipc_support;

use ipc_support::*;
use serde_json::{json, Map, Value};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Duration;

fn golden_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden/unicycle")
}

/// FNV-1a 64 of a text (enough to detect any change; not cryptographic).
fn digest(text: &str) -> String {
    let mut hash: u64 = 0xcbf2_9ce4_8422_2325;
    for byte in text.bytes() {
        hash ^= u64::from(byte);
        hash = hash.wrapping_mul(0x0000_0100_0000_01b3);
    }
    format!("{hash:016x}")
}

/// JSON text with object keys sorted at every level.
fn canonical(value: &Value) -> String {
    match value {
        Value::Object(map) => {
            let sorted: BTreeMap<&String, String> =
                map.iter().map(|(k, v)| (k, canonical(v))).collect();
            let body: Vec<String> = sorted
                .iter()
                .map(|(k, v)| format!("{}:{v}", Value::String((*k).clone())))
                .collect();
            format!("{{{}}}", body.join(","))
        }
        Value::Array(items) => {
            let body: Vec<String> = items.iter().map(canonical).collect();
            format!("[{}]", body.join(","))
        }
        other => other.to_string(),
    }
}

/// Replaces the values of `keys` (at any depth) by `"<masked>"`.
fn mask(value: &mut Value, keys: &[&str]) {
    match value {
        Value::Object(map) => {
            for (key, inner) in map.iter_mut() {
                if keys.contains(&key.as_str()) {
                    *inner = json!("<masked>");
                } else {
                    mask(inner, keys);
                }
            }
        }
        Value::Array(items) => items.iter_mut().for_each(|v| mask(v, keys)),
        _ => {}
    }
}

fn compare_or_update(name: &str, actual: &Value) {
    let path = golden_dir().join(format!("{name}.json"));
    let text = serde_json::to_string_pretty(actual).unwrap() + "\n";
    if std::env::var_os("MMPC_UPDATE_GOLDEN").is_some() {
        std::fs::create_dir_all(golden_dir()).unwrap();
        std::fs::write(&path, text).unwrap();
        return;
    }
    let expected: Value = serde_json::from_str(
        &std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display())),
    )
    .unwrap();
    if canonical(&expected) != canonical(actual) {
        let out = std::env::temp_dir().join(format!("{name}.actual.json"));
        std::fs::write(&out, text).unwrap();
        panic!(
            "{name}: differs from {} (actual written to {})",
            path.display(),
            out.display()
        );
    }
}

fn run_bin(args: &[&str]) -> (i32, String) {
    let mut child = spawn(args);
    let code = wait_exit(&mut child, Duration::from_secs(120));
    let mut stdout = String::new();
    use std::io::Read;
    child
        .stdout
        .take()
        .unwrap()
        .read_to_string(&mut stdout)
        .unwrap();
    (code, stdout)
}

const SIM_CASES: [(&str, &[&str]); 4] = [
    ("sim_kaux_default", &["--policy", "kaux"]),
    (
        "sim_mpc_random7",
        &[
            "--policy",
            "mpc",
            "--x0",
            "0.5,-0.3,2.0",
            "--disturbance",
            "random:7",
        ],
    ),
    (
        "sim_mpc_nc1_const",
        &[
            "--policy",
            "mpc",
            "--nc",
            "1",
            "--x0",
            "-0.2,-0.6,0.3",
            "--disturbance",
            "const:0.05",
        ],
    ),
    (
        "sim_kaux_demo_x0",
        &[
            "--policy",
            "kaux",
            "--x0",
            "1,0,0",
            "--disturbance",
            "const:-0.2",
        ],
    ),
];

#[test]
fn sim_json_reports_equal_the_golden_ones() {
    for (name, flags) in SIM_CASES {
        let mut args = vec!["sim", "--json"];
        args.extend_from_slice(flags);
        let (code, stdout) = run_bin(&args);
        let mut report: Value = serde_json::from_str(stdout.trim()).unwrap();
        mask(&mut report, &["solve_us"]);
        compare_or_update(name, &json!({ "exit_code": code, "report": report }));
    }
}

/// The decoded, masked content of a recording (see the module docs).
fn recording_summary(path: &Path, run_id: &str) -> Value {
    let bytes = std::fs::read(path).unwrap();
    let mut channels: BTreeMap<String, (String, Vec<Value>)> = BTreeMap::new();
    let mut schemas: BTreeMap<String, Value> = BTreeMap::new();
    for message in mcap::MessageStream::new(&bytes).unwrap() {
        let message = message.unwrap();
        let channel = &message.channel;
        let schema = channel.schema.as_ref().unwrap();
        let schema_text = String::from_utf8(schema.data.to_vec()).unwrap();
        let schema_json: Value = serde_json::from_str(&schema_text).unwrap();
        let properties: Vec<String> = schema_json["properties"]
            .as_object()
            .map(|p| p.keys().cloned().collect())
            .unwrap_or_default();
        schemas.insert(
            schema.name.clone(),
            json!({
                "encoding": schema.encoding,
                "digest": digest(&schema_text),
                "properties": properties,
            }),
        );
        let mut data: Value = serde_json::from_slice(&message.data).unwrap();
        mask(
            &mut data,
            &["compute_time_ms", "solve_time_ms", "timestamp"],
        );
        channels
            .entry(channel.topic.clone())
            .or_insert_with(|| (schema.name.clone(), Vec::new()))
            .1
            .push(data);
    }
    let mut topics = Map::new();
    for (topic, (schema, messages)) in channels {
        let entry = match topic.as_str() {
            "/events" => {
                let mut codes: Vec<String> = messages
                    .iter()
                    .filter(|m| !m["code_name"].as_str().unwrap_or("").starts_with("peer_"))
                    .map(|m| format!("{}:{}", m["source"], m["code_name"]))
                    .collect();
                codes.sort();
                json!({ "schema": schema, "codes": codes })
            }
            "/log" => {
                let sources: std::collections::BTreeSet<String> =
                    messages.iter().map(|m| m["name"].to_string()).collect();
                json!({ "schema": schema, "sources": sources })
            }
            _ => {
                let all: Vec<String> = messages.iter().map(canonical).collect();
                let first = if topic.starts_with("/scene") {
                    json!("<digest only>")
                } else {
                    messages[0].clone()
                };
                json!({
                    "schema": schema,
                    "count": messages.len(),
                    "fields": messages[0].as_object().map(|o| o.keys().cloned().collect::<Vec<_>>()),
                    "first": first,
                    "digest": digest(&all.join("\n")),
                })
            }
        };
        topics.insert(topic, entry);
    }
    let mut metadata = Map::new();
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    for index in &summary.metadata_indexes {
        let record = mcap::read::metadata(&bytes, index).unwrap();
        let mut fields: BTreeMap<String, String> = record.metadata.into_iter().collect();
        if let Some(model) = fields.remove("model") {
            assert_eq!(model, "unicycle", "metadata {}: model", record.name);
        }
        for key in [
            "git_revision",
            "run_id",
            "first_segment",
            "scenario_source",
            "payload_bytes",
            "events.received",
            "flushes",
        ] {
            if let Some(value) = fields.get_mut(key) {
                *value = "<masked>".into();
            }
        }
        metadata.insert(record.name, json!(fields));
    }
    let _ = run_id;
    json!({ "channels": topics, "schemas": schemas, "metadata": metadata })
}

const LOCKSTEP_CASES: [(&str, &[&str]); 2] = [
    (
        "lockstep_kaux_none",
        &[
            "--policy",
            "kaux",
            "--x0",
            "-0.7071,0.7071,-0.7854",
            "--disturbance",
            "none",
        ],
    ),
    (
        "lockstep_mpc_random7",
        &[
            "--policy",
            "mpc",
            "--nc",
            "2",
            "--x0",
            "0.5,-0.3,2.0",
            "--disturbance",
            "random:7",
        ],
    ),
];

#[test]
fn lockstep_runs_and_their_recordings_equal_the_golden_ones() {
    for (name, flags) in LOCKSTEP_CASES {
        let id = run_id(&format!("golden-{name}"));
        let dir = temp_dir(&id);
        let dir_text = dir.display().to_string();
        let mut args = vec![
            "run",
            "--mode",
            "lockstep",
            "--json",
            "--quiet",
            "--run-id",
            &id,
            "--output-dir",
            &dir_text,
        ];
        args.extend_from_slice(flags);
        let (code, stdout) = run_bin(&args);
        let mut report: Value = serde_json::from_str(stdout.trim()).unwrap();
        mask(
            &mut report,
            &[
                "run_id",
                "pids",
                "files",
                "compute_us",
                "ipc_latency_us",
                "round_trip_us",
                "cpu_s",
                "wall_s",
                "max_lateness_us",
            ],
        );
        let mcap = dir.join(&id).join(format!("{id}.mcap"));
        let recording = recording_summary(&mcap, &id);
        compare_or_update(
            name,
            &json!({ "exit_code": code, "report": report, "recording": recording }),
        );
        let _ = std::fs::remove_dir_all(&dir);
    }
}
