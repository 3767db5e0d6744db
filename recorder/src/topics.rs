//! The channels of a recording: topic name, schema and encodings, in one
//! table.
//!
//! Every channel is JSON with a JSON Schema (MCAP's `json` message encoding
//! and `jsonschema` schema encoding, which Foxglove reads natively). Two kinds
//! of channel live side by side:
//!
//! * the project's own messages, one channel per iceoryx2 service, with flat
//!   field names chosen for Foxglove's Plot panel (`/plant/state.theta`,
//!   `/controller/diagnostics.value`); their schemas are ours, in
//!   `recorder/schemas/minmax/`;
//! * Foxglove's well-known messages (`foxglove.FrameTransform`,
//!   `foxglove.SceneUpdate`, `foxglove.Log`) derived from them, so the 3D and
//!   Log panels work without any set-up; their schemas are Foxglove's
//!   published ones, vendored unchanged in `recorder/schemas/foxglove/`.
//!
//! All channels are registered together, with the first message (see
//! [`crate::writer`] for why not earlier), so each one has its schema in the
//! file even if no message ever arrives on it. Every schema of ours follows
//! Foxglove's JSON Schema rules (one `type` per field, no arrays of arrays;
//! checked by `recorder verify` and [`crate::structure`]'s tests).

/// MCAP message encoding of every channel.
pub const MESSAGE_ENCODING: &str = "json";
/// MCAP schema encoding of every channel.
pub const SCHEMA_ENCODING: &str = "jsonschema";

/// Foxglove frame id of the fixed world frame (the paper's `(x, y)` plane).
pub const WORLD_FRAME: &str = "world";
/// Foxglove frame id of the robot body frame (origin at `(x, y)`, x axis
/// along the heading `θ`).
pub const ROBOT_FRAME: &str = "robot";
/// Foxglove frame id of a described model's configuration frame (where its
/// drawing's `FrameFromState` puts it; the unicycle's is [`ROBOT_FRAME`]).
pub const STATE_FRAME: &str = "state";

/// One channel of a recording.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Topic {
    /// Plant state samples, `minmax_mpc.StateSample`.
    State,
    /// Controller commands, `minmax_mpc.Command`.
    Command,
    /// Controller diagnostics (value, Λ, worst-case prediction), `minmax_mpc.Diagnostics`.
    Diagnostics,
    /// The disturbance the simulated plant applied, `minmax_mpc.GroundTruth`.
    GroundTruth,
    /// Run events as published, `minmax_mpc.Event`.
    Events,
    /// World → robot transform per state sample, `foxglove.FrameTransform`.
    Transform,
    /// The static scene (X, Θ, aim points, robot marker), `foxglove.SceneUpdate`.
    StaticScene,
    /// The heading cone `S` at the current position, `foxglove.SceneUpdate`.
    Cone,
    /// The predicted worst-case trajectory, `foxglove.SceneUpdate`.
    Prediction,
    /// Events and recorder notices for the Log panel, `foxglove.Log`.
    Log,
}

impl Topic {
    /// Every topic, in channel-id order.
    pub const ALL: [Topic; 10] = [
        Topic::State,
        Topic::Command,
        Topic::Diagnostics,
        Topic::GroundTruth,
        Topic::Events,
        Topic::Transform,
        Topic::StaticScene,
        Topic::Cone,
        Topic::Prediction,
        Topic::Log,
    ];

    /// Index into [`Topic::ALL`].
    pub fn index(self) -> usize {
        self as usize
    }

    /// The MCAP topic name.
    pub fn name(self) -> &'static str {
        match self {
            Topic::State => "/plant/state",
            Topic::Command => "/controller/command",
            Topic::Diagnostics => "/controller/diagnostics",
            Topic::GroundTruth => "/plant/ground_truth",
            Topic::Events => "/events",
            Topic::Transform => "/tf",
            Topic::StaticScene => "/scene/static",
            Topic::Cone => "/scene/cone",
            Topic::Prediction => "/scene/prediction",
            Topic::Log => "/log",
        }
    }

    /// The schema name (`minmax_mpc.*` for ours, `foxglove.*` for Foxglove's).
    pub fn schema_name(self) -> &'static str {
        match self {
            Topic::State => "minmax_mpc.StateSample",
            Topic::Command => "minmax_mpc.Command",
            Topic::Diagnostics => "minmax_mpc.Diagnostics",
            Topic::GroundTruth => "minmax_mpc.GroundTruth",
            Topic::Events => "minmax_mpc.Event",
            Topic::Transform => "foxglove.FrameTransform",
            Topic::StaticScene | Topic::Cone | Topic::Prediction => "foxglove.SceneUpdate",
            Topic::Log => "foxglove.Log",
        }
    }

    /// The JSON Schema text.
    pub fn schema(self) -> &'static str {
        match self {
            Topic::State => include_str!("../schemas/minmax/StateSample.json"),
            Topic::Command => include_str!("../schemas/minmax/Command.json"),
            Topic::Diagnostics => include_str!("../schemas/minmax/Diagnostics.json"),
            Topic::GroundTruth => include_str!("../schemas/minmax/GroundTruth.json"),
            Topic::Events => include_str!("../schemas/minmax/Event.json"),
            Topic::Transform => include_str!("../schemas/foxglove/foxglove.FrameTransform.json"),
            Topic::StaticScene | Topic::Cone | Topic::Prediction => {
                include_str!("../schemas/foxglove/foxglove.SceneUpdate.json")
            }
            Topic::Log => include_str!("../schemas/foxglove/foxglove.Log.json"),
        }
    }

    /// The topic with this MCAP topic name.
    pub fn from_name(name: &str) -> Option<Topic> {
        Topic::ALL.into_iter().find(|topic| topic.name() == name)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_schema_is_json_whose_title_is_the_schema_name() {
        for topic in Topic::ALL {
            let schema: serde_json::Value =
                serde_json::from_str(topic.schema()).expect("schema parses");
            assert_eq!(schema["title"], topic.schema_name(), "{topic:?}");
            assert_eq!(Topic::from_name(topic.name()), Some(topic));
            assert_eq!(Topic::ALL[topic.index()], topic);
        }
    }

    #[test]
    fn the_solve_status_description_lists_the_contracts_words() {
        let schema: serde_json::Value =
            serde_json::from_str(Topic::Diagnostics.schema()).expect("schema parses");
        let text = schema["properties"]["solve_status"]["description"]
            .as_str()
            .expect("a description");
        let words = shared::contract::SolveStatusWord::ALL
            .iter()
            .map(|word| word.name())
            .collect::<Vec<_>>();
        let (last, rest) = words.split_last().expect("statuses");
        let listed = format!("solver status: {} or {last} ", rest.join(", "));
        assert!(
            text.starts_with(&listed),
            "{text:?} should start {listed:?}"
        );
    }
}
