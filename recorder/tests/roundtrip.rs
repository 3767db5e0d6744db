//! A recording fed directly (no IPC) and read back: with the mcap crate,
//! with our own scan, and with the independent Python reader plus
//! `jsonschema` against the schemas stored in the file.

mod common;

use common::{feed, start, temp_path, validate_with_python};
use mcap::MessageStream;
use recorder::scan::scan_file;
use recorder::topics::Topic;
use recorder::verify::verify;
use recorder::writer::WriterSettings;
use std::collections::BTreeMap;

const DELTA: f64 = 0.02;
const N: u64 = 300;

fn recorded(test: &str) -> std::path::PathBuf {
    let path = temp_path(test);
    let mut recording = start(&path, WriterSettings::DEFAULT);
    feed(&mut recording, N, DELTA);
    recording.finish().expect("finish");
    path
}

/// `(sequence, log_time, publish_time, data)` of one message.
type Row = (u32, u64, u64, Vec<u8>);

fn messages_by_topic(path: &std::path::Path) -> BTreeMap<String, Vec<Row>> {
    let bytes = std::fs::read(path).expect("read");
    let mut by_topic: BTreeMap<String, Vec<_>> = BTreeMap::new();
    for message in MessageStream::new(&bytes).expect("stream") {
        let message = message.expect("message");
        by_topic
            .entry(message.channel.topic.clone())
            .or_default()
            .push((
                message.sequence,
                message.log_time,
                message.publish_time,
                message.data.to_vec(),
            ));
    }
    by_topic
}

#[test]
fn every_state_and_command_appears_once_in_order_with_continuous_sequences() {
    let path = recorded("once_in_order");
    let by_topic = messages_by_topic(&path);
    for topic in [Topic::State, Topic::Command, Topic::Transform, Topic::Cone] {
        let messages = &by_topic[topic.name()];
        let sequences: Vec<u32> = messages.iter().map(|m| m.0).collect();
        assert_eq!(
            sequences,
            (0..N as u32).collect::<Vec<_>>(),
            "{}",
            topic.name()
        );
        assert!(
            messages.windows(2).all(|w| w[0].1 <= w[1].1),
            "log_time sorted"
        );
        assert!(
            messages.windows(2).all(|w| w[0].2 <= w[1].2),
            "publish_time sorted"
        );
    }
    // publish_time is the run's start instant plus the sample's own t_k.
    let start = by_topic[Topic::State.name()][0].2;
    assert!(start > 1_600_000_000_000_000_000, "a Unix time, not 1970");
    for (k, message) in by_topic[Topic::State.name()].iter().enumerate() {
        let json: serde_json::Value = serde_json::from_slice(&message.3).expect("json");
        assert_eq!(json["sequence"], k as u64);
        let t = k as f64 * DELTA;
        assert_eq!(message.2 - start, (t * 1e9).round() as u64);
        assert!((json["t"].as_f64().expect("t") - t).abs() < 1e-12);
    }
    let verdict = verify(&scan_file(&path).expect("scan"));
    assert!(verdict.passed(), "{:?}", verdict.problems);
}

#[test]
fn file_is_complete_with_summary_metadata_and_every_channel_has_a_schema() {
    let path = recorded("complete");
    let bytes = std::fs::read(&path).expect("read");
    let summary = mcap::Summary::read(&bytes)
        .expect("summary")
        .expect("present");
    assert!(!summary.chunk_indexes.is_empty(), "chunked and indexed");
    assert!(summary
        .chunk_indexes
        .iter()
        .all(|c| c.compression == "zstd"));
    assert_eq!(summary.channels.len(), Topic::ALL.len());
    for channel in summary.channels.values() {
        let schema = channel.schema.as_ref().expect("schema");
        assert_eq!(schema.encoding, "jsonschema");
        assert_eq!(channel.message_encoding, "json");
        assert_eq!(
            Topic::from_name(&channel.topic).map(Topic::schema_name),
            Some(schema.name.as_str())
        );
    }
    let scan = scan_file(&path).expect("scan");
    assert!(scan.is_complete());
    assert_eq!(scan.chunks, summary.chunk_indexes.len() as u64);
    let summary_meta = &scan.metadata["recorder_summary"];
    assert_eq!(summary_meta["state.received"], N.to_string());
    assert_eq!(summary_meta["state.rejected"], "0");
}

#[test]
fn every_message_validates_against_its_schema_in_an_independent_reader() {
    let path = recorded("schemas");
    let (report, passed) = validate_with_python(&path);
    assert!(passed, "{report}");
    assert_eq!(report["messages"]["/plant/state"], N);
    assert_eq!(report["messages"]["/controller/diagnostics"], N);
    assert_eq!(report["messages"]["/scene/static"], 1);
    assert_eq!(report["schemas"]["/tf"], "foxglove.FrameTransform");
    assert_eq!(report["schemas"]["/scene/cone"], "foxglove.SceneUpdate");
    assert_eq!(report["schemas"]["/log"], "foxglove.Log");
}

#[test]
fn transform_follows_the_state_and_prediction_is_a_line_through_the_predicted_states() {
    let path = recorded("transform");
    let by_topic = messages_by_topic(&path);
    let state = &by_topic[Topic::State.name()];
    let tf = &by_topic[Topic::Transform.name()];
    for (s, t) in state.iter().zip(tf) {
        let s: serde_json::Value = serde_json::from_slice(&s.3).expect("json");
        let t: serde_json::Value = serde_json::from_slice(&t.3).expect("json");
        assert_eq!(t["parent_frame_id"], "world");
        assert_eq!(t["child_frame_id"], "robot");
        assert_eq!(t["translation"]["x"], s["x"]);
        assert_eq!(t["translation"]["y"], s["y"]);
        let (z, w) = (
            t["rotation"]["z"].as_f64().expect("z"),
            t["rotation"]["w"].as_f64().expect("w"),
        );
        let yaw = 2.0 * z.atan2(w);
        let theta = s["theta"].as_f64().expect("theta");
        assert!(shared::angle::wrap_to_pi(yaw - theta).abs() < 1e-12);
    }
    let prediction: serde_json::Value =
        serde_json::from_slice(&by_topic[Topic::Prediction.name()][7].3).expect("json");
    let diagnostics: serde_json::Value =
        serde_json::from_slice(&by_topic[Topic::Diagnostics.name()][7].3).expect("json");
    let points = prediction["entities"][0]["lines"][0]["points"]
        .as_array()
        .expect("points");
    let predicted = diagnostics["prediction"].as_array().expect("prediction");
    assert_eq!(points.len(), 4);
    for (p, s) in points.iter().zip(predicted) {
        assert_eq!(p["x"], s["x"]);
        assert_eq!(p["y"], s["y"]);
    }
    // Λ: flat, N_c = 2 intervals x 2 controls x (1 + 3) coefficients.
    let lambda = diagnostics["lambda"].as_array().expect("lambda");
    assert_eq!(lambda.len(), 16);
    assert_eq!(
        (
            &diagnostics["lambda_intervals"],
            &diagnostics["lambda_rows"],
            &diagnostics["lambda_row_len"]
        ),
        (&2.into(), &2.into(), &4.into())
    );
    // lambda[(i * rows + j) * row_len + c] is the payload's flat entry.
    assert_eq!(lambda[(2 + 1) * 4 + 2], 14.0 * 0.1);
    assert_eq!(diagnostics["value_at_start"], 1.0);
}
