//! A Foxglove layout for a model's recordings, generated from its
//! description (`recorder layout --model NAME > layout.json`): the 3D panel
//! on the world frame with the model's frame and scene topics, a grid sized
//! to its drawing, one Plot panel per group of the drawing's `plots`, then
//! the panels every model has (the value `V`, the solve time, the offsets
//! of `Λ` on the first interval) and the Log panel.
//!
//! `docs/foxglove-layout.json` (the unicycle's) is this generator's output,
//! checked by a test of the root crate: one source for both.

use crate::model::RecordingModel;
use crate::model_scene::ModelScene;
use crate::topics::{Topic, ROBOT_FRAME, STATE_FRAME, WORLD_FRAME};
use serde_json::{json, Map, Value};
use shared::describe::Component;

/// Which scene a recording of the model has.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SceneKind {
    /// The unicycle's: frame `robot`, with the heading cone `/scene/cone`.
    Unicycle,
    /// A described model's: frame `state`, no cone.
    Described,
}

/// The unit of the component a plotted path reads, if it reads one.
fn unit_of<'a>(model: &'a RecordingModel, path: &str) -> Option<&'a str> {
    let (topic, field) = path.split_once('.')?;
    let find = |components: &'a [Component], name: &str| {
        components.iter().find(|c| c.name == name).map(|c| c.unit)
    };
    match Topic::from_name(topic)? {
        Topic::State => find(&model.state, field),
        Topic::Command => find(&model.control, field),
        Topic::GroundTruth => find(&model.disturbance, field).or_else(|| {
            field
                .strip_suffix("_applied")
                .and_then(|name| find(&model.control, name))
        }),
        _ => None,
    }
}

fn plot_panel(title: &str, series: &[(String, String)]) -> Value {
    let paths: Vec<Value> = series
        .iter()
        .map(|(path, label)| {
            json!({
                "value": path,
                "enabled": true,
                "timestampMethod": "receiveTime",
                "label": label,
            })
        })
        .collect();
    json!({
        "foxglovePanelTitle": title,
        "paths": paths,
        "showXAxisLabels": true,
        "showYAxisLabels": true,
        "showLegend": true,
        "legendDisplay": "floating",
        "showPlotValuesInLegend": true,
        "isSynced": true,
        "xAxisVal": "timestamp",
        "sidebarDimension": 240,
    })
}

/// The title of a panel of the model's own plots: the fields, with their
/// unit once if they share it (`x, y [m]`), else each with its own.
fn plot_title(model: &RecordingModel, paths: &[String]) -> String {
    let fields: Vec<(&str, Option<&str>)> = paths
        .iter()
        .map(|p| {
            let field = p.split_once('.').map_or(p.as_str(), |(_, f)| f);
            (field, unit_of(model, p))
        })
        .collect();
    let with_unit = |field: &str, unit: Option<&str>| match unit {
        Some(unit) if unit != "1" => format!("{field} [{unit}]"),
        _ => field.to_string(),
    };
    let first_unit = fields.first().and_then(|f| f.1);
    if fields.iter().all(|f| f.1 == first_unit) {
        let names: Vec<&str> = fields.iter().map(|f| f.0).collect();
        with_unit(&names.join(", "), first_unit)
    } else {
        let parts: Vec<String> = fields.iter().map(|&(f, u)| with_unit(f, u)).collect();
        parts.join(", ")
    }
}

/// Nests `rows` (each one panel or two side by side) into one column.
fn column(mut rows: Vec<Value>) -> Value {
    match rows.len() {
        0 => Value::Null,
        1 => rows.remove(0),
        n => {
            let first = rows.remove(0);
            json!({
                "direction": "column",
                "first": first,
                "second": column(rows),
                "splitPercentage": 100 / n,
            })
        }
    }
}

/// The smallest of 1, 2, 5 × 10^k that is at least `value`.
fn nice_ceiling(value: f64) -> f64 {
    if value <= 0.0 || !value.is_finite() {
        return 1.0;
    }
    let decade = 10f64.powf(value.log10().floor());
    [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .map(|m| m * decade)
        .find(|&v| v >= value * (1.0 - 1e-12))
        .unwrap_or(10.0 * decade)
}

/// The layout for recordings of `model` with `scene`.
pub fn layout(model: &RecordingModel, scene: SceneKind) -> Value {
    let mut configs = Map::new();
    let (frame, three_d_id) = match scene {
        SceneKind::Unicycle => (ROBOT_FRAME, "3D!robot"),
        SceneKind::Described => (STATE_FRAME, "3D!state"),
    };
    let half = nice_ceiling(ModelScene::new(&model.drawing, 0).extent());
    let size = 2.0 * half;
    let shapes: Vec<&str> = model.drawing.static_shapes.iter().map(|s| s.id).collect();
    let mut scene_topics = Map::new();
    let mut topics = vec![Topic::StaticScene];
    if scene == SceneKind::Unicycle {
        topics.push(Topic::Cone);
    }
    topics.push(Topic::Prediction);
    for topic in topics {
        scene_topics.insert(topic.name().into(), json!({"visible": true}));
    }
    let title = format!(
        "World: {} ({}), {}{}worst-case prediction",
        model.name,
        frame,
        shapes.iter().map(|s| format!("{s}, ")).collect::<String>(),
        if scene == SceneKind::Unicycle {
            "cone S, "
        } else {
            ""
        }
    );
    configs.insert(
        three_d_id.into(),
        json!({
            "foxglovePanelTitle": title,
            "cameraState": {
                "distance": 1.3 * size,
                "perspective": false,
                "phi": 0.0001,
                "thetaOffset": 0,
                "target": [0, 0, 0],
                "targetOffset": [0, 0, 0],
                "targetOrientation": [0, 0, 0, 1],
                "fovy": 45,
                "near": 0.01,
                "far": 5000,
            },
            "followMode": "follow-pose",
            "followTf": WORLD_FRAME,
            "scene": {
                "enableStats": false,
                "transforms": {"showLabel": false, "axisScale": 0.5},
            },
            "transforms": {
                format!("frame:{WORLD_FRAME}"): {"visible": true},
                format!("frame:{frame}"): {"visible": true},
            },
            "topics": scene_topics,
            "layers": {
                "grid": {
                    "visible": true,
                    "frameLocked": true,
                    "label": format!("Grid ({} m)", size / 20.0),
                    "instanceId": "grid",
                    "layerId": "foxglove.Grid",
                    "frameId": WORLD_FRAME,
                    "size": size,
                    "divisions": 20,
                    "lineWidth": 1,
                    "color": "#248eff40",
                    "position": [0, 0, 0],
                    "rotation": [0, 0, 0],
                    "order": 1,
                },
            },
            "publish": {
                "type": "point",
                "poseTopic": "/move_base_simple/goal",
                "pointTopic": "/clicked_point",
                "poseEstimateTopic": "/initialpose",
                "poseEstimateXDeviation": 0.5,
                "poseEstimateYDeviation": 0.5,
                "poseEstimateThetaDeviation": 0.26179939,
            },
            "imageMode": {},
        }),
    );

    let mut panels = Vec::new();
    for (i, paths) in model.drawing.plots.iter().enumerate() {
        let series: Vec<(String, String)> = paths
            .iter()
            .map(|p| {
                let label = p.split_once('.').map_or(p.as_str(), |(_, f)| f);
                (p.clone(), label.to_string())
            })
            .collect();
        let id = format!("Plot!model{}", i + 1);
        configs.insert(id.clone(), plot_panel(&plot_title(model, paths), &series));
        panels.push(id);
    }
    let value = [
        ("/controller/diagnostics.value", "V(x(t_k))"),
        ("/controller/diagnostics.value_at_start", "V(0) = V(x(0))"),
        ("/controller/diagnostics.value_kaux", "V with Λ = 0 (k_aux)"),
    ];
    let solve = [
        ("/controller/diagnostics.solve_time_ms", "solve time"),
        ("/controller/command.compute_time_ms", "sample→command"),
    ];
    let owned = |items: &[(&str, &str)]| -> Vec<(String, String)> {
        items
            .iter()
            .map(|(p, l)| (p.to_string(), l.to_string()))
            .collect()
    };
    configs.insert(
        "Plot!value".into(),
        plot_panel("Value V(x(t_k)) vs V(0)", &owned(&value)),
    );
    configs.insert(
        "Plot!solve".into(),
        plot_panel("Solve time [ms]", &owned(&solve)),
    );
    // Λ is M rows of 1 + N coefficients per interval; row i's offset is
    // item i (N + 1) of the first interval.
    let row_len = model.state.len() + 1;
    let offsets: Vec<(String, String)> = model
        .control
        .iter()
        .enumerate()
        .map(|(i, c)| {
            (
                format!("/controller/diagnostics.lambda[{}]", i * row_len),
                format!("λ_{}0 ({} offset)", i + 1, c.name),
            )
        })
        .collect();
    let lambda_names: Vec<String> = (1..=model.control.len())
        .map(|i| format!("λ_{i}0"))
        .collect();
    configs.insert(
        "Plot!lambda".into(),
        plot_panel(
            &format!("Λ, first interval: offsets {}", lambda_names.join(", ")),
            &offsets,
        ),
    );
    configs.insert(
        "RosOut!log".into(),
        json!({
            "foxglovePanelTitle": "Events",
            "searchTerms": [],
            "minLogLevel": 1,
            "topicToRender": Topic::Log.name(),
        }),
    );
    panels.extend(["Plot!value", "Plot!solve", "Plot!lambda", "RosOut!log"].map(String::from));
    let rows: Vec<Value> = panels
        .chunks(2)
        .map(|pair| match pair {
            [one] => json!(one),
            [first, second] => json!({
                "direction": "row",
                "first": first,
                "second": second,
                "splitPercentage": 50,
            }),
            _ => Value::Null,
        })
        .collect();
    json!({
        "configById": configs,
        "globalVariables": {},
        "userNodes": {},
        "playbackConfig": {"speed": 1},
        "layout": {
            "direction": "row",
            "first": three_d_id,
            "second": column(rows),
            "splitPercentage": 45,
        },
    })
}

/// [`layout`] as the text `recorder layout` prints (pretty JSON, newline).
pub fn layout_text(model: &RecordingModel, scene: SceneKind) -> String {
    serde_json::to_string_pretty(&layout(model, scene)).unwrap_or_default() + "\n"
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::tests::two_state;

    #[test]
    fn a_two_state_layout_plots_its_own_fields_and_draws_its_frame() {
        let model = two_state();
        let layout = layout(&model, SceneKind::Described);
        let configs = layout["configById"].as_object().expect("configs");
        let own = &configs["Plot!model1"];
        assert_eq!(own["foxglovePanelTitle"], "p [m], v [m/s]");
        assert_eq!(own["paths"][0]["value"], "/plant/state.p");
        let lambda = &configs["Plot!lambda"]["paths"];
        assert_eq!(lambda[0]["value"], "/controller/diagnostics.lambda[0]");
        assert_eq!(lambda.as_array().map(Vec::len), Some(1));
        let three_d = &configs["3D!state"];
        assert!(three_d["transforms"]["frame:state"].is_object());
        assert!(three_d["topics"].get("/scene/cone").is_none());
        assert_eq!(nice_ceiling(1.0), 1.0);
        assert_eq!(nice_ceiling(1.5), 2.0);
        assert_eq!(nice_ceiling(0.3), 0.5);
    }
}
