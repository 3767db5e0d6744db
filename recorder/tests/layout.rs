//! `docs/foxglove-layout.json` only refers to what the recorder writes:
//! every plotted `/topic.field` (or `/topic.array[i]`) is a topic with that
//! field in its schema, the 3D panel is world-fixed and shows the scene
//! topics, and the Log panel reads the `foxglove.Log` topic.

use recorder::topics::{Topic, WORLD_FRAME};
use serde_json::Value;

fn layout() -> Value {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../docs/foxglove-layout.json");
    let text = std::fs::read_to_string(path).expect("layout exists");
    serde_json::from_str(&text).expect("layout is JSON")
}

/// A plot path's field: `name` (a number) or `name[i]` (an item of a
/// number array; Foxglove's message-path syntax).
fn schema_has_field(topic: Topic, field: &str) -> bool {
    let schema: Value = serde_json::from_str(topic.schema()).expect("schema");
    match field.split_once('[') {
        None => {
            let t = &schema["properties"][field]["type"];
            t == "number" || t == "integer"
        }
        Some((name, index)) => {
            let property = &schema["properties"][name];
            index.trim_end_matches(']').parse::<usize>().is_ok()
                && property["type"] == "array"
                && property["items"]["type"] == "number"
        }
    }
}

#[test]
fn every_plotted_path_is_a_recorded_field() {
    let layout = layout();
    let configs = layout["configById"].as_object().expect("configById");
    let mut plotted = Vec::new();
    for (id, config) in configs.iter().filter(|(id, _)| id.starts_with("Plot!")) {
        for path in config["paths"].as_array().expect("paths") {
            let value = path["value"].as_str().expect("value");
            let (topic, field) = value.split_once('.').expect("topic.field");
            let topic =
                Topic::from_name(topic).unwrap_or_else(|| panic!("{id}: unknown topic in {value}"));
            assert!(
                schema_has_field(topic, field),
                "{id}: {value} is not in {}",
                topic.schema_name()
            );
            plotted.push(value.to_string());
        }
    }
    for wanted in [
        "/plant/state.x",
        "/plant/state.y",
        "/plant/state.theta",
        "/controller/command.u1",
        "/controller/command.u2",
        "/controller/diagnostics.value",
        "/controller/diagnostics.value_at_start",
        "/controller/diagnostics.solve_time_ms",
    ] {
        assert!(
            plotted.iter().any(|p| p == wanted),
            "{wanted} is not plotted"
        );
    }
}

#[test]
fn the_3d_panel_is_world_fixed_and_the_log_panel_reads_foxglove_logs() {
    let layout = layout();
    let configs = layout["configById"].as_object().expect("configById");
    let three_d = configs
        .iter()
        .find(|(id, _)| id.starts_with("3D!"))
        .map(|(_, c)| c)
        .expect("a 3D panel");
    // World-fixed: the display frame is the root frame, so no follow mode
    // can rotate the picture by the robot's first heading.
    assert_eq!(three_d["followTf"], WORLD_FRAME);
    for topic in three_d["topics"].as_object().expect("topics").keys() {
        let topic = Topic::from_name(topic).expect("recorded topic");
        assert_eq!(topic.schema_name(), "foxglove.SceneUpdate");
    }
    let log = configs
        .iter()
        .find(|(id, _)| id.starts_with("RosOut!"))
        .map(|(_, c)| c)
        .expect("a Log panel");
    let topic = Topic::from_name(log["topicToRender"].as_str().expect("topic")).expect("recorded");
    assert_eq!(topic.schema_name(), "foxglove.Log");
    // Every panel in the tree has a config and vice versa.
    fn leaves(node: &Value, out: &mut Vec<String>) {
        match node {
            Value::String(id) => out.push(id.clone()),
            Value::Object(split) => {
                leaves(&split["first"], out);
                leaves(&split["second"], out);
            }
            _ => panic!("bad layout node {node}"),
        }
    }
    let mut ids = Vec::new();
    leaves(&layout["layout"], &mut ids);
    ids.sort();
    let mut configured: Vec<String> = configs.keys().cloned().collect();
    configured.sort();
    assert_eq!(ids, configured);
}
