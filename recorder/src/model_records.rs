//! The messages of a described model as JSON, field names from its
//! components (`/plant/state.x1`, `/controller/command.u`,
//! `/plant/ground_truth.d`, `/plant/ground_truth.u_applied`): the same
//! messages as [`crate::records`] writes for the unicycle, with the same
//! rules for non-finite and absent numbers, and without the unicycle's
//! `radius`. Commands and ground truth go through the writers the unicycle
//! uses ([`crate::records`]), with this model's field names.
//!
//! Every key is built once, when the encoder is made; a sample serialises
//! into the caller's reused buffer without allocating.

use crate::model::RecordingModel;
use crate::records::{
    check_dim, check_finite, diagnostics_fields, number_status, write, write_command,
    write_ground_truth, write_map, DecodeError, OptionalField,
};
use serde::ser::{SerializeMap, SerializeSeq, Serializer};
use serde::Serialize;
use shared::contract::{
    state_flags, Command, Diagnostics, GroundTruth, StateSample, STATE_CAPACITY,
};

/// Serialises a described model's samples.
#[derive(Debug, Clone)]
pub struct ModelRecords {
    model: String,
    state: Vec<&'static str>,
    control: Vec<OptionalField>,
    disturbance: Vec<OptionalField>,
    applied: Vec<OptionalField>,
}

impl ModelRecords {
    /// The encoder for `model` (checked by [`RecordingModel::schemas`]).
    pub fn new(model: &RecordingModel) -> Self {
        Self {
            model: model.name.clone(),
            state: model.state_names().collect(),
            control: model
                .control
                .iter()
                .map(|c| OptionalField::named(c.name.to_string()))
                .collect(),
            disturbance: model
                .disturbance
                .iter()
                .map(|c| OptionalField::named(c.name.to_string()))
                .collect(),
            applied: model
                .control
                .iter()
                .map(|c| OptionalField::named(format!("{}_applied", c.name)))
                .collect(),
        }
    }

    fn expect_dim(&self, field: &'static str, value: u32) -> Result<(), DecodeError> {
        if value as usize != self.state.len() {
            return Err(DecodeError::NotTheModel {
                field,
                value,
                expected: self.state.len(),
                model: self.model.clone(),
            });
        }
        Ok(())
    }

    /// Checks a state sample: the model's dimension, every component finite.
    pub fn state<'s>(&self, sample: &'s StateSample) -> Result<&'s [f64], DecodeError> {
        check_dim("state_dim", sample.state_dim, STATE_CAPACITY)?;
        self.expect_dim("state_dim", sample.state_dim)?;
        let state = sample.state();
        if let Some((index, &value)) = state.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(DecodeError::NotFiniteComponent {
                field: self.state[index].to_string(),
                index,
                value,
            });
        }
        Ok(state)
    }

    /// Serialises a state sample into `out`; returns its state.
    pub fn state_json<'s>(
        &self,
        sample: &'s StateSample,
        out: &mut Vec<u8>,
    ) -> Result<&'s [f64], DecodeError> {
        let state = self.state(sample)?;
        let t = check_finite("time_s", sample.time_s)?;
        write_map(out, |map| {
            map.serialize_entry("sequence", &sample.sequence)?;
            map.serialize_entry("t", &t)?;
            for (name, value) in self.state.iter().zip(state) {
                map.serialize_entry(name, value)?;
            }
            map.serialize_entry("state", state)?;
            for (key, flag) in [
                ("in_target", state_flags::IN_TARGET),
                ("left_x", state_flags::LEFT_X),
                ("final", state_flags::FINAL),
                ("watchdog", state_flags::WATCHDOG),
                ("stopped", state_flags::STOPPED),
                ("lockstep", state_flags::LOCKSTEP),
                ("time_limit", state_flags::TIME_LIMIT),
            ] {
                map.serialize_entry(key, &sample.has(flag))?;
            }
            map.serialize_entry("flags", &sample.flags)?;
            map.serialize_entry("overruns", &sample.overruns)
        });
        Ok(state)
    }

    /// Serialises a command into `out` (`answered_time_s` as for
    /// [`crate::records::command_json`]).
    pub fn command_json(
        &self,
        command: &Command,
        answered_time_s: Option<f64>,
        out: &mut Vec<u8>,
    ) -> Result<(), DecodeError> {
        write_command(command, answered_time_s, &self.control, out)
    }

    /// Serialises a ground-truth record into `out`.
    pub fn ground_truth_json(
        &self,
        truth: &GroundTruth,
        out: &mut Vec<u8>,
    ) -> Result<(), DecodeError> {
        write_ground_truth(truth, &self.disturbance, &self.applied, out)
    }

    /// Serialises diagnostics into `out`; the predicted states are objects
    /// with the state components' names.
    pub fn diagnostics_json(
        &self,
        diagnostics: &Diagnostics,
        value_at_start: Option<f64>,
        out: &mut Vec<u8>,
    ) -> Result<(), DecodeError> {
        let json = diagnostics_fields(
            diagnostics,
            value_at_start,
            |state_dim| self.expect_dim("state_dim", state_dim),
            NamedPrediction(diagnostics, &self.state),
            NamedPredictionNonFinite(diagnostics, &self.state),
        )?;
        write(&json, out);
        Ok(())
    }
}

/// The predicted states as objects of the state's component names (a
/// non-finite component written as 0).
struct NamedPrediction<'a>(&'a Diagnostics, &'a [&'static str]);

/// One predicted state.
struct NamedState<'a>(&'a [&'static str], &'a [f64]);

impl Serialize for NamedState<'_> {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        let mut map = serializer.serialize_map(Some(self.0.len()))?;
        for (name, &v) in self.0.iter().zip(self.1) {
            map.serialize_entry(name, &if v.is_finite() { v } else { 0.0 })?;
        }
        map.end()
    }
}

impl Serialize for NamedPrediction<'_> {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        let len = self.0.prediction_len as usize;
        let mut seq = serializer.serialize_seq(Some(len))?;
        for state in (0..len).map_while(|i| self.0.predicted_state(i)) {
            seq.serialize_element(&NamedState(self.1, state))?;
        }
        seq.end()
    }
}

/// One non-finite predicted component.
#[derive(Serialize)]
struct ComponentNonFinite {
    index: usize,
    field: &'static str,
    status: &'static str,
}

/// The `{index, field, status}` of the non-finite predicted components.
struct NamedPredictionNonFinite<'a>(&'a Diagnostics, &'a [&'static str]);

impl Serialize for NamedPredictionNonFinite<'_> {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        let len = self.0.prediction_len as usize;
        let names = self.1;
        let items = (0..len)
            .map_while(|i| self.0.predicted_state(i).map(|state| (i, state)))
            .flat_map(|(index, state)| {
                names
                    .iter()
                    .zip(state.iter().copied())
                    .filter(|(_, v)| !v.is_finite())
                    .map(move |(&field, v)| ComponentNonFinite {
                        index,
                        field,
                        status: number_status(Some(v)),
                    })
            });
        serializer.collect_seq(items)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::tests::two_state;
    use serde_json::Value;

    fn parse(out: &[u8]) -> Value {
        serde_json::from_slice(out).expect("valid JSON")
    }

    /// Every property of `value` is in `schema`, and every required one is
    /// in `value` (the schema's `additionalProperties: false`).
    fn conforms(value: &Value, schema: &str) {
        let schema: Value = serde_json::from_str(schema).expect("schema");
        let properties = schema["properties"].as_object().expect("properties");
        for key in value.as_object().expect("object").keys() {
            assert!(properties.contains_key(key), "{key} not in the schema");
        }
        for key in schema["required"].as_array().expect("required") {
            let key = key.as_str().expect("name");
            assert!(value.get(key).is_some(), "required {key} missing");
        }
    }

    #[test]
    fn a_two_state_sample_is_written_with_its_component_names() {
        let model = two_state();
        let records = ModelRecords::new(&model);
        let schemas = model.schemas().expect("valid");
        let mut out = Vec::new();
        let sample = StateSample::new(4, 0.2, &[0.5, -1.25], 0).expect("sample");
        records.state_json(&sample, &mut out).expect("state");
        let json = parse(&out);
        assert_eq!(
            (json["p"].as_f64(), json["v"].as_f64()),
            (Some(0.5), Some(-1.25))
        );
        assert_eq!(json["state"], serde_json::json!([0.5, -1.25]));
        conforms(&json, &schemas.state);

        let unicycle_sized = StateSample::new(5, 0.25, &[0.0, 0.0, 0.0], 0).expect("sample");
        let error = records.state_json(&unicycle_sized, &mut out).unwrap_err();
        assert!(
            error
                .to_string()
                .contains("state_dim = 3, expected 2 (model 'cart')"),
            "{error}"
        );
        let bad = StateSample::new(6, 0.3, &[0.0, f64::NAN], 0).expect("sample");
        let error = records.state_json(&bad, &mut out).unwrap_err();
        assert!(error.to_string().starts_with("v = NaN"), "{error}");

        let mut command = Command::apply(4, &[0.5]).expect("command");
        command.control[0] = f64::INFINITY;
        records
            .command_json(&command, Some(0.2), &mut out)
            .expect("command");
        let json = parse(&out);
        assert_eq!(json["a_status"], "+inf");
        assert!(json.get("a").is_none());
        assert_eq!(json["control_nonfinite"][0]["status"], "+inf");
        conforms(&json, &schemas.command);

        let truth = GroundTruth::new(4, 0.2, &[-0.1], &[0.75], 0.0).expect("truth");
        records.ground_truth_json(&truth, &mut out).expect("truth");
        let json = parse(&out);
        assert_eq!(
            (json["w"].as_f64(), json["a_applied"].as_f64()),
            (Some(-0.1), Some(0.75))
        );
        conforms(&json, &schemas.ground_truth);

        let mut diagnostics = Diagnostics::empty(4, 0.2);
        diagnostics.state_dim = 2;
        diagnostics.prediction_len = 2;
        diagnostics.prediction[..2].copy_from_slice(&[1.0, 2.0]);
        diagnostics.prediction[STATE_CAPACITY..STATE_CAPACITY + 2]
            .copy_from_slice(&[3.0, f64::NAN]);
        records
            .diagnostics_json(&diagnostics, None, &mut out)
            .expect("diagnostics");
        let json = parse(&out);
        assert_eq!(
            json["prediction"],
            serde_json::json!([{"p": 1.0, "v": 2.0}, {"p": 3.0, "v": 0.0}])
        );
        assert_eq!(
            json["prediction_nonfinite"],
            serde_json::json!([{"index": 1, "field": "v", "status": "nan"}])
        );
        conforms(&json, &schemas.diagnostics);
    }
}
