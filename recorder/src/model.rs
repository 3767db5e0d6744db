//! The model a recording is of, as the recorder needs it: plain data that
//! the binary fills from its `System` (names and units of the components,
//! how a run is drawn, δ), so the recorder never depends on the solver or
//! on the crate that defines the system.
//!
//! From it come the field names of `/plant/state`, `/controller/command`,
//! `/plant/ground_truth` and the predicted states of
//! `/controller/diagnostics`, and their JSON Schemas ([`ModelSchemas`]).
//! The schemas are the shipped ones (`recorder/schemas/minmax/`, the
//! unicycle's) with the model's component fields in place of the
//! unicycle's, so every field every model has is described in one place.
//!
//! The unicycle itself keeps its shipped schemas and encoder byte for byte
//! (its recordings are pinned by golden files, and it has two fields no
//! description gives: `radius` and the heading cone `/scene/cone`); a
//! test checks that its description generates the same fields but those.

use crate::topics::Topic;
use serde_json::{json, Map, Value};
use shared::contract::{CONTROL_CAPACITY, DISTURBANCE_CAPACITY, STATE_CAPACITY};
use shared::describe::{Component, Drawing};
use std::collections::{BTreeMap, BTreeSet};
use thiserror::Error;

/// What the recorder needs to know about the model of a run.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordingModel {
    /// The model's name (`model` in the recording's metadata).
    pub name: String,
    /// Names and units of the state components, in order.
    pub state: Vec<Component>,
    /// Names and units of the control components.
    pub control: Vec<Component>,
    /// Names and units of the disturbance components.
    pub disturbance: Vec<Component>,
    /// How a run is drawn (frame, static scene, plots).
    pub drawing: Drawing,
    /// The sampling interval δ in force, seconds (stamps of commands whose
    /// sample the recorder did not see, the lockstep time base).
    pub delta_s: f64,
    /// The model parameters in force, for the run metadata
    /// (`model.params.KEY`).
    pub params: BTreeMap<String, String>,
}

/// A description the recorder cannot record: names the component.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum ModelError {
    /// A component name that is not an identifier.
    #[error("model '{model}': {vector} component '{name}' is not an identifier (ASCII letters, digits and _, not starting with a digit)")]
    NotIdentifier {
        /// The model.
        model: String,
        /// `state`, `control` or `disturbance`.
        vector: &'static str,
        /// The name.
        name: String,
    },
    /// Two fields of one recorded message would have the same name.
    #[error("model '{model}': the {vector} component '{name}' makes the field '{field}' of {topic} twice")]
    Clash {
        /// The model.
        model: String,
        /// `state`, `control` or `disturbance`.
        vector: &'static str,
        /// The component.
        name: String,
        /// The field that exists twice.
        field: String,
        /// The topic.
        topic: &'static str,
    },
    /// A vector with no component, or more than a payload holds.
    #[error("model '{model}': {count} {vector} components, expected 1..={capacity}")]
    Dimension {
        /// The model.
        model: String,
        /// `state`, `control` or `disturbance`.
        vector: &'static str,
        /// How many it has.
        count: usize,
        /// The payload's capacity.
        capacity: usize,
    },
    /// The drawing's frame names a state component that does not exist.
    #[error(
        "model '{model}': drawing.frame.{axis} = {index}, but the state has {count} components"
    )]
    FrameIndex {
        /// The model.
        model: String,
        /// `x`, `y` or `yaw`.
        axis: &'static str,
        /// The index.
        index: usize,
        /// The state dimension.
        count: usize,
    },
}

fn is_identifier(name: &str) -> bool {
    let mut chars = name.chars();
    chars
        .next()
        .is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
        && chars.all(|c| c.is_ascii_alphanumeric() || c == '_')
}

/// The four schemas of a model's own messages.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelSchemas {
    /// `minmax_mpc.StateSample`.
    pub state: String,
    /// `minmax_mpc.Command`.
    pub command: String,
    /// `minmax_mpc.GroundTruth`.
    pub ground_truth: String,
    /// `minmax_mpc.Diagnostics`.
    pub diagnostics: String,
}

impl ModelSchemas {
    /// `(topic, schema)` for [`crate::writer::RecordingWriter::use_schemas`].
    pub fn by_topic(&self) -> Vec<(Topic, String)> {
        vec![
            (Topic::State, self.state.clone()),
            (Topic::Command, self.command.clone()),
            (Topic::GroundTruth, self.ground_truth.clone()),
            (Topic::Diagnostics, self.diagnostics.clone()),
        ]
    }
}

/// The status field of a number that may be non-finite or absent.
fn status_schema(field: &str) -> Value {
    json!({
        "type": "string",
        "enum": ["finite", "nan", "+inf", "-inf", "absent"],
        "description": format!("finite, nan, +inf, -inf, or absent (then {field} is left out)"),
    })
}

fn unit_text(unit: &str) -> &str {
    if unit == "1" {
        "dimensionless"
    } else {
        unit
    }
}

/// A shipped schema as a JSON object.
fn shipped(topic: Topic) -> Map<String, Value> {
    match serde_json::from_str(topic.schema()) {
        Ok(Value::Object(map)) => map,
        // The shipped schemas are checked by `topics`' tests.
        _ => Map::new(),
    }
}

/// Replaces the unicycle's component fields of a shipped schema
/// (`removed`) by `added` (field, schema, required), checking for clashes.
fn edit_schema(
    topic: Topic,
    removed: &[&str],
    added: Vec<(String, Value, bool)>,
    origin: &dyn Fn(&str) -> (&'static str, String),
    model: &str,
) -> Result<String, ModelError> {
    let mut schema = shipped(topic);
    let mut properties = match schema.remove("properties") {
        Some(Value::Object(map)) => map,
        _ => Map::new(),
    };
    let mut required: Vec<Value> = match schema.remove("required") {
        Some(Value::Array(items)) => items,
        _ => Vec::new(),
    };
    for field in removed {
        properties.remove(*field);
        required.retain(|r| r != field);
    }
    for (field, property, is_required) in added {
        if properties.insert(field.clone(), property).is_some() {
            let (vector, name) = origin(&field);
            return Err(ModelError::Clash {
                model: model.to_string(),
                vector,
                name,
                field,
                topic: topic.name(),
            });
        }
        if is_required {
            required.push(Value::String(field));
        }
    }
    schema.insert("properties".into(), Value::Object(properties));
    schema.insert("required".into(), Value::Array(required));
    Ok(serde_json::to_string_pretty(&Value::Object(schema)).unwrap_or_default())
}

impl RecordingModel {
    /// The state component names, in order.
    pub fn state_names(&self) -> impl Iterator<Item = &'static str> + '_ {
        self.state.iter().map(|c| c.name)
    }

    /// Checks that every component can be a field (identifiers, no clash
    /// with each other or with the fields every model has, dimensions
    /// within the payloads) and the frame indexes; returns the schemas.
    pub fn schemas(&self) -> Result<ModelSchemas, ModelError> {
        let model = self.name.as_str();
        for (vector, components, capacity) in [
            ("state", &self.state, STATE_CAPACITY),
            ("control", &self.control, CONTROL_CAPACITY),
            ("disturbance", &self.disturbance, DISTURBANCE_CAPACITY),
        ] {
            if components.is_empty() || components.len() > capacity {
                return Err(ModelError::Dimension {
                    model: model.into(),
                    vector,
                    count: components.len(),
                    capacity,
                });
            }
            if let Some(bad) = components.iter().find(|c| !is_identifier(c.name)) {
                return Err(ModelError::NotIdentifier {
                    model: model.into(),
                    vector,
                    name: bad.name.into(),
                });
            }
        }
        let frame = self.drawing.frame;
        for (axis, index) in [("x", frame.x), ("y", frame.y), ("yaw", frame.yaw)] {
            if let Some(index) = index.filter(|&i| i >= self.state.len()) {
                return Err(ModelError::FrameIndex {
                    model: model.into(),
                    axis,
                    index,
                    count: self.state.len(),
                });
            }
        }
        // Which component a generated field comes from (for the error).
        let origin = |field: &str| -> (&'static str, String) {
            let stem = field.strip_suffix("_status").unwrap_or(field);
            let stem = stem.strip_suffix("_applied").unwrap_or(stem);
            for (vector, components) in [
                ("state", &self.state),
                ("control", &self.control),
                ("disturbance", &self.disturbance),
            ] {
                if let Some(c) = components.iter().find(|c| c.name == stem) {
                    return (vector, c.name.to_string());
                }
            }
            ("state", field.to_string())
        };

        let state_fields = self
            .state
            .iter()
            .map(|c| {
                let description = format!("{}, {}", c.name, unit_text(c.unit));
                (
                    c.name.to_string(),
                    json!({"type": "number", "description": description}),
                    true,
                )
            })
            .collect();
        let state = edit_schema(
            Topic::State,
            &["x", "y", "theta", "radius"],
            state_fields,
            &origin,
            model,
        )?;

        let optional = |field: String, description: String| {
            [
                (
                    field.clone(),
                    json!({"type": "number", "description": format!("{description}; written only when finite, see {field}_status")}),
                    false,
                ),
                (format!("{field}_status"), status_schema(&field), true),
            ]
        };
        let command_fields = self
            .control
            .iter()
            .enumerate()
            .flat_map(|(i, c)| {
                optional(
                    c.name.to_string(),
                    format!("control component {} ({})", i + 1, unit_text(c.unit)),
                )
            })
            .collect();
        let command = edit_schema(
            Topic::Command,
            &["u1", "u1_status", "u2", "u2_status"],
            command_fields,
            &origin,
            model,
        )?;

        let truth_fields = self
            .disturbance
            .iter()
            .enumerate()
            .flat_map(|(i, c)| {
                optional(
                    c.name.to_string(),
                    format!("disturbance component {} ({})", i + 1, unit_text(c.unit)),
                )
            })
            .chain(self.control.iter().enumerate().flat_map(|(i, c)| {
                optional(
                    format!("{}_applied", c.name),
                    format!(
                        "control component {} actually held ({})",
                        i + 1,
                        unit_text(c.unit)
                    ),
                )
            }))
            .collect();
        let ground_truth = edit_schema(
            Topic::GroundTruth,
            &[
                "d",
                "d_status",
                "u1_applied",
                "u1_applied_status",
                "u2_applied",
                "u2_applied_status",
            ],
            truth_fields,
            &origin,
            model,
        )?;

        let diagnostics = self.diagnostics_schema()?;
        Ok(ModelSchemas {
            state,
            command,
            ground_truth,
            diagnostics,
        })
    }

    /// The diagnostics schema: the shipped one with the predicted state's
    /// fields named from the state components.
    fn diagnostics_schema(&self) -> Result<String, ModelError> {
        let mut names = BTreeSet::new();
        for c in &self.state {
            if !names.insert(c.name) {
                return Err(ModelError::Clash {
                    model: self.name.clone(),
                    vector: "state",
                    name: c.name.into(),
                    field: c.name.into(),
                    topic: Topic::Diagnostics.name(),
                });
            }
        }
        let mut schema = Value::Object(shipped(Topic::Diagnostics));
        let properties: Map<String, Value> = self
            .state
            .iter()
            .map(|c| {
                (
                    c.name.to_string(),
                    json!({"type": "number", "description": unit_text(c.unit)}),
                )
            })
            .collect();
        let names: Vec<&str> = self.state_names().collect();
        let prediction = &mut schema["properties"]["prediction"]["items"];
        prediction["properties"] = Value::Object(properties);
        prediction["required"] = json!(names);
        schema["properties"]["prediction_nonfinite"]["items"]["properties"]["field"]["enum"] =
            json!(names);
        Ok(serde_json::to_string_pretty(&schema).unwrap_or_default())
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use shared::describe::FrameFromState;

    /// A made-up 2-state model: position `p` and speed `v`, one control
    /// `a`, one disturbance `w`.
    pub(crate) fn two_state() -> RecordingModel {
        RecordingModel {
            name: "cart".into(),
            state: vec![Component::new("p", "m"), Component::new("v", "m/s")],
            control: vec![Component::new("a", "m/s^2")],
            disturbance: vec![Component::new("w", "m/s^2")],
            drawing: Drawing {
                frame: FrameFromState {
                    x: Some(0),
                    y: Some(1),
                    yaw: None,
                },
                static_shapes: Vec::new(),
                plots: vec![vec!["/plant/state.p".into(), "/plant/state.v".into()]],
            },
            delta_s: 0.05,
            params: BTreeMap::new(),
        }
    }

    fn properties(schema: &str) -> BTreeSet<String> {
        let value: Value = serde_json::from_str(schema).expect("schema is JSON");
        value["properties"]
            .as_object()
            .expect("properties")
            .keys()
            .cloned()
            .collect()
    }

    fn set(names: &[&str]) -> BTreeSet<String> {
        names.iter().map(|s| s.to_string()).collect()
    }

    #[test]
    fn a_two_state_model_gets_its_own_fields_and_none_of_the_unicycles() {
        let schemas = two_state().schemas().expect("valid model");
        let state = properties(&schemas.state);
        assert!(state.is_superset(&set(&["p", "v", "t", "sequence", "state", "in_target"])));
        assert!(state.is_disjoint(&set(&["x", "y", "theta", "radius"])));
        let command = properties(&schemas.command);
        assert!(command.is_superset(&set(&["a", "a_status", "control"])));
        assert!(command.is_disjoint(&set(&["u1", "u2", "u1_status"])));
        let truth = properties(&schemas.ground_truth);
        assert!(truth.is_superset(&set(&["w", "w_status", "a_applied", "a_applied_status"])));
        assert!(truth.is_disjoint(&set(&["d", "u1_applied", "u2_applied"])));
        let diagnostics: Value = serde_json::from_str(&schemas.diagnostics).expect("JSON");
        let item = &diagnostics["properties"]["prediction"]["items"];
        assert_eq!(item["required"], json!(["p", "v"]));
        assert_eq!(
            diagnostics["properties"]["prediction_nonfinite"]["items"]["properties"]["field"]
                ["enum"],
            json!(["p", "v"])
        );
        let required: Value =
            serde_json::from_str::<Value>(&schemas.state).expect("JSON")["required"].clone();
        assert!(required.as_array().expect("required").contains(&json!("p")));
    }

    #[test]
    fn the_unicycles_description_generates_the_shipped_fields_but_radius() {
        let unicycle = RecordingModel {
            name: "unicycle".into(),
            state: vec![
                Component::new("x", "m"),
                Component::new("y", "m"),
                Component::new("theta", "rad"),
            ],
            control: vec![Component::new("u1", "1"), Component::new("u2", "1")],
            disturbance: vec![Component::new("d", "1")],
            ..two_state()
        };
        let schemas = unicycle.schemas().expect("valid");
        let mut shipped_state = properties(Topic::State.schema());
        shipped_state.remove("radius");
        assert_eq!(properties(&schemas.state), shipped_state);
        for (generated, topic) in [
            (&schemas.command, Topic::Command),
            (&schemas.ground_truth, Topic::GroundTruth),
            (&schemas.diagnostics, Topic::Diagnostics),
        ] {
            assert_eq!(
                properties(generated),
                properties(topic.schema()),
                "{topic:?}"
            );
        }
    }

    #[test]
    fn a_component_that_clashes_with_a_fixed_field_is_named() {
        let mut model = two_state();
        model.state[1] = Component::new("t", "s");
        let error = model.schemas().unwrap_err();
        assert!(
            matches!(&error, ModelError::Clash { field, topic, .. } if field == "t" && *topic == "/plant/state"),
            "{error}"
        );
        let mut model = two_state();
        model.control[0] = Component::new("2a", "1");
        assert!(model.schemas().unwrap_err().to_string().contains("'2a'"));
        let mut model = two_state();
        model.drawing.frame.yaw = Some(2);
        assert!(matches!(
            model.schemas().unwrap_err(),
            ModelError::FrameIndex { axis: "yaw", .. }
        ));
    }
}
