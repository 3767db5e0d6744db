//! The project's own messages as JSON: one flat object per sample, with the
//! field names Foxglove's Plot panel shows (`/plant/state.theta`,
//! `/controller/command.u1`, `/controller/diagnostics.value`).
//!
//! Each `*_json` function checks the payload a peer sent (dimension fields
//! within capacity and as the unicycle needs, finite state) and serialises
//! it into a reused buffer; a payload that fails is a [`DecodeError`] that
//! the recorder logs and counts instead of writing.
//!
//! JSON has no NaN or infinity, and Foxglove's JSON Schema reader takes one
//! `type` per field and no arrays of arrays, so `["number", "null"]` is not
//! an option. Numbers that may be non-finite or absent are therefore
//! written as (see `docs/recording.md`, "Non-finite and absent numbers"):
//!
//! * a scalar `f`: the field only when finite, and always `f_status`, one
//!   of `finite`, `nan`, `+inf`, `-inf`, `absent`;
//! * a number array `a`: every item a number (a non-finite one as `0`),
//!   and always `a_nonfinite`, the list of `{index, status}` of the items
//!   that are not finite (empty when all are).
//!
//! Numbers that the contract says are always finite (`t_k`, solve and
//! compute times, running cost) are checked: a sample where one is not is a
//! [`DecodeError::NotFinite`] naming the field, logged instead of written.
//! Λ is one flat array with its dimensions (`lambda_intervals`,
//! `lambda_rows`, `lambda_row_len`).

use serde::ser::{SerializeMap, Serializer};
use serde::Serialize;
use shared::contract::{
    command_status, state_flags, Command, Diagnostics, Event, EventLevel, EventSource, GroundTruth,
    StateSample, CONTROL_CAPACITY, DISTURBANCE_CAPACITY, LAMBDA_CAPACITY, PREDICTION_CAPACITY,
    STATE_CAPACITY,
};
use std::borrow::Cow;
use thiserror::Error;

/// State dimension of the unicycle, `[x, y, θ]`.
pub const UNICYCLE_STATE_DIM: u32 = 3;

/// A payload from a peer that cannot be recorded as it is.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum DecodeError {
    /// A `*_dim` / length field is out of range.
    #[error("{field} = {value} is outside 0..={max}")]
    Dimension {
        /// The field.
        field: &'static str,
        /// Its value.
        value: u32,
        /// Largest accepted value.
        max: usize,
    },
    /// The state is not the unicycle's `[x, y, θ]`.
    #[error("state_dim = {0}, expected 3 ([x, y, theta])")]
    NotUnicycle(u32),
    /// A dimension is not the recorded model's.
    #[error("{field} = {value}, expected {expected} (model '{model}')")]
    NotTheModel {
        /// The field (`state_dim`).
        field: &'static str,
        /// Its value.
        value: u32,
        /// The model's dimension.
        expected: usize,
        /// The model's name.
        model: String,
    },
    /// A state component of a described model is NaN or infinite.
    #[error("{field} = {value} is not finite (state component {index})")]
    NotFiniteComponent {
        /// The component's name.
        field: String,
        /// Its index in the state.
        index: usize,
        /// Its value.
        value: f64,
    },
    /// A state component is NaN or infinite.
    #[error("state = {0:?} has a non-finite component")]
    NotFiniteState([f64; 3]),
    /// A number the contract says is finite is not.
    #[error("{field} = {value} is not finite")]
    NotFinite {
        /// The field.
        field: &'static str,
        /// Its value.
        value: f64,
    },
}

pub(crate) fn check_finite(field: &'static str, value: f64) -> Result<f64, DecodeError> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(DecodeError::NotFinite { field, value })
    }
}

/// The `*_status` word of a number that may be non-finite or absent.
pub fn number_status(value: Option<f64>) -> &'static str {
    match value {
        None => "absent",
        Some(v) if v.is_finite() => "finite",
        Some(v) if v.is_nan() => "nan",
        Some(v) if v > 0.0 => "+inf",
        Some(_) => "-inf",
    }
}

/// The value a `*_status` word stands for (`None` for `absent` or an
/// unknown word), for reading a recording back.
pub fn status_value(status: &str) -> Option<f64> {
    match status {
        "nan" => Some(f64::NAN),
        "+inf" => Some(f64::INFINITY),
        "-inf" => Some(f64::NEG_INFINITY),
        _ => None,
    }
}

/// A scalar that may be non-finite or absent: the finite value, if any.
pub(crate) fn finite(value: Option<f64>) -> Option<f64> {
    value.filter(|v| v.is_finite())
}

/// A number field that may be non-finite or absent and the name of its
/// status field (`u1` and `u1_status`): the field is written only when
/// finite, the status always.
#[derive(Debug, Clone)]
pub(crate) struct OptionalField {
    field: Cow<'static, str>,
    status: Cow<'static, str>,
}

impl OptionalField {
    /// `field` and `{field}_status`.
    pub(crate) fn named(field: String) -> Self {
        let status = format!("{field}_status");
        Self {
            field: Cow::Owned(field),
            status: Cow::Owned(status),
        }
    }

    const fn fixed(field: &'static str, status: &'static str) -> Self {
        Self {
            field: Cow::Borrowed(field),
            status: Cow::Borrowed(status),
        }
    }

    fn put<M: SerializeMap>(&self, map: &mut M, value: Option<f64>) -> Result<(), M::Error> {
        put_optional(map, &self.field, &self.status, value)
    }
}

/// `field` (only when finite) and `status`, as for every number that may
/// be non-finite or absent.
fn put_optional<M: SerializeMap>(
    map: &mut M,
    field: &str,
    status: &str,
    value: Option<f64>,
) -> Result<(), M::Error> {
    if let Some(v) = finite(value) {
        map.serialize_entry(field, &v)?;
    }
    map.serialize_entry(status, number_status(value))
}

/// Writes `out` with one serde map, replacing its contents; these maps
/// cannot fail to serialise (string keys, numbers, no I/O), so an error
/// leaves `null` as [`write`] does.
pub(crate) fn write_map(
    out: &mut Vec<u8>,
    body: impl FnOnce(
        &mut serde_json::ser::Compound<'_, &mut Vec<u8>, serde_json::ser::CompactFormatter>,
    ) -> serde_json::Result<()>,
) {
    out.clear();
    let mut serializer = serde_json::Serializer::new(&mut *out);
    let written = serializer
        .serialize_map(None)
        .and_then(|mut map| body(&mut map).and_then(|()| SerializeMap::end(map)));
    if written.is_err() {
        out.clear();
        out.extend_from_slice(b"null");
    }
}

/// A number array written with its non-finite items as `0`.
pub(crate) struct Numbers<'a>(pub(crate) &'a [f64]);

impl Serialize for Numbers<'_> {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.collect_seq(self.0.iter().map(|&v| if v.is_finite() { v } else { 0.0 }))
    }
}

/// One non-finite item of a number array.
#[derive(Serialize)]
struct NonFiniteItem {
    index: usize,
    status: &'static str,
}

/// The `{index, status}` of the non-finite items of a number array.
pub(crate) struct NonFinite<'a>(pub(crate) &'a [f64]);

impl Serialize for NonFinite<'_> {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.collect_seq(
            self.0
                .iter()
                .enumerate()
                .filter(|(_, v)| !v.is_finite())
                .map(|(index, &v)| NonFiniteItem {
                    index,
                    status: number_status(Some(v)),
                }),
        )
    }
}

pub(crate) fn check_dim(field: &'static str, value: u32, max: usize) -> Result<usize, DecodeError> {
    if value as usize > max {
        return Err(DecodeError::Dimension { field, value, max });
    }
    Ok(value as usize)
}

/// `(x, y, θ)` of a state sample, checked.
pub fn unicycle_state(sample: &StateSample) -> Result<[f64; 3], DecodeError> {
    check_dim("state_dim", sample.state_dim, STATE_CAPACITY)?;
    if sample.state_dim != UNICYCLE_STATE_DIM {
        return Err(DecodeError::NotUnicycle(sample.state_dim));
    }
    let state = [sample.state[0], sample.state[1], sample.state[2]];
    if !state.iter().all(|v| v.is_finite()) {
        return Err(DecodeError::NotFiniteState(state));
    }
    Ok(state)
}

/// `/plant/state`.
#[derive(Serialize)]
struct StateJson<'a> {
    sequence: u64,
    t: f64,
    x: f64,
    y: f64,
    theta: f64,
    radius: f64,
    state: &'a [f64],
    in_target: bool,
    left_x: bool,
    #[serde(rename = "final")]
    is_final: bool,
    watchdog: bool,
    stopped: bool,
    lockstep: bool,
    time_limit: bool,
    flags: u32,
    overruns: u64,
}

/// Serialises a state sample into `out`; returns `(x, y, θ)`.
pub fn state_json(sample: &StateSample, out: &mut Vec<u8>) -> Result<[f64; 3], DecodeError> {
    let [x, y, theta] = unicycle_state(sample)?;
    let json = StateJson {
        sequence: sample.sequence,
        t: check_finite("time_s", sample.time_s)?,
        x,
        y,
        theta,
        radius: x.hypot(y),
        state: sample.state(),
        in_target: sample.has(state_flags::IN_TARGET),
        left_x: sample.has(state_flags::LEFT_X),
        is_final: sample.has(state_flags::FINAL),
        watchdog: sample.has(state_flags::WATCHDOG),
        stopped: sample.has(state_flags::STOPPED),
        lockstep: sample.has(state_flags::LOCKSTEP),
        time_limit: sample.has(state_flags::TIME_LIMIT),
        flags: sample.flags,
        overruns: sample.overruns,
    };
    write(&json, out);
    Ok([x, y, theta])
}

/// The unicycle's control fields of `/controller/command`.
const UNICYCLE_CONTROL: [OptionalField; 2] = [
    OptionalField::fixed("u1", "u1_status"),
    OptionalField::fixed("u2", "u2_status"),
];

/// Serialises a command into `out`; `answered_time_s` is `t_k` of the
/// answered sample if the recorder saw it.
pub fn command_json(
    command: &Command,
    answered_time_s: Option<f64>,
    out: &mut Vec<u8>,
) -> Result<(), DecodeError> {
    write_command(command, answered_time_s, &UNICYCLE_CONTROL, out)
}

/// `/controller/command` of any model, its control components written as
/// `control_fields` (one per component; a component the command lacks is
/// `absent`), after the common fields `command_sequence`,
/// `answers_sequence` and `t`.
pub(crate) fn write_command(
    command: &Command,
    answered_time_s: Option<f64>,
    control_fields: &[OptionalField],
    out: &mut Vec<u8>,
) -> Result<(), DecodeError> {
    let CheckedCommand {
        control,
        compute_time_ms,
        status,
        reason,
    } = check_command(command)?;
    write_map(out, |map| {
        map.serialize_entry("command_sequence", &command.command_sequence)?;
        map.serialize_entry("answers_sequence", &command.answers_sequence)?;
        put_optional(map, "t", "t_status", answered_time_s)?;
        for (i, field) in control_fields.iter().enumerate() {
            field.put(map, control.get(i).copied())?;
        }
        map.serialize_entry("control", &Numbers(control))?;
        map.serialize_entry("control_nonfinite", &NonFinite(control))?;
        map.serialize_entry("status", status)?;
        map.serialize_entry("reason", reason)?;
        map.serialize_entry("compute_time_ms", &compute_time_ms)
    });
    Ok(())
}

/// A command's fields as every recording writes them, checked.
struct CheckedCommand<'a> {
    /// The control (at most [`CONTROL_CAPACITY`] components).
    pub control: &'a [f64],
    /// The controller's compute time, ms (finite).
    pub compute_time_ms: f64,
    /// `apply`, `stop` or `unknown`.
    pub status: &'static str,
    /// The name of the stop reason's event code ("" for none).
    pub reason: &'static str,
}

/// Checks a command's dimension and compute time, and names its status and
/// reason.
fn check_command(command: &Command) -> Result<CheckedCommand<'_>, DecodeError> {
    check_dim("control_dim", command.control_dim, CONTROL_CAPACITY)?;
    let control = command.control();
    let compute_time_ms = check_finite("compute_time_us", command.compute_time_us)? / 1e3;
    Ok(CheckedCommand {
        control,
        compute_time_ms,
        status: match command.status {
            command_status::APPLY => "apply",
            command_status::STOP => "stop",
            _ => "unknown",
        },
        reason: match command.reason {
            0 => "",
            code => shared::contract::EventCode::from_u32(code).map_or("unknown", |c| c.name()),
        },
    })
}

/// One predicted state.
#[derive(Serialize)]
struct PoseJson {
    x: f64,
    y: f64,
    theta: f64,
}

/// `/controller/diagnostics`; `P` and `Q` write the predicted states and
/// their non-finite components (field names from the model).
#[derive(Serialize)]
pub(crate) struct DiagnosticsJson<'a, P: Serialize, Q: Serialize> {
    answers_sequence: u64,
    t: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    value: Option<f64>,
    value_status: &'static str,
    #[serde(skip_serializing_if = "Option::is_none")]
    value_kaux: Option<f64>,
    value_kaux_status: &'static str,
    #[serde(skip_serializing_if = "Option::is_none")]
    value_at_start: Option<f64>,
    value_at_start_status: &'static str,
    feasible: bool,
    solve_time_ms: f64,
    policy: &'static str,
    solve_status: &'a str,
    nc: u32,
    lambda: Numbers<'a>,
    lambda_nonfinite: NonFinite<'a>,
    lambda_intervals: usize,
    lambda_rows: usize,
    lambda_row_len: usize,
    prediction: P,
    prediction_nonfinite: Q,
}

/// The valid predicted states as `{x, y, theta}` objects.
struct PredictionJson<'a>(&'a Diagnostics);

impl Serialize for PredictionJson<'_> {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeSeq;
        let len = self.0.prediction_len as usize;
        let mut seq = serializer.serialize_seq(Some(len))?;
        let zero = |v: f64| if v.is_finite() { v } else { 0.0 };
        for state in (0..len).map_while(|i| self.0.predicted_state(i)) {
            if let [x, y, theta, ..] = *state {
                let pose = PoseJson {
                    x: zero(x),
                    y: zero(y),
                    theta: zero(theta),
                };
                seq.serialize_element(&pose)?;
            }
        }
        seq.end()
    }
}

/// One non-finite component of a predicted state.
#[derive(Serialize)]
struct PoseNonFinite {
    index: usize,
    field: &'static str,
    status: &'static str,
}

/// The `{index, field, status}` of the non-finite predicted components.
struct PredictionNonFinite<'a>(&'a Diagnostics);

impl Serialize for PredictionNonFinite<'_> {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        let len = self.0.prediction_len as usize;
        let items = (0..len)
            .map_while(|i| self.0.predicted_state(i).map(|state| (i, state)))
            .flat_map(|(index, state)| {
                ["x", "y", "theta"]
                    .into_iter()
                    .zip(state.iter().copied())
                    .filter(|(_, v)| !v.is_finite())
                    .map(move |(field, v)| PoseNonFinite {
                        index,
                        field,
                        status: number_status(Some(v)),
                    })
            });
        serializer.collect_seq(items)
    }
}

/// Serialises diagnostics into `out`. `value_at_start` is the first finite
/// value of the recording.
pub fn diagnostics_json(
    diagnostics: &Diagnostics,
    value_at_start: Option<f64>,
    out: &mut Vec<u8>,
) -> Result<(), DecodeError> {
    let json = diagnostics_fields(
        diagnostics,
        value_at_start,
        |state_dim| {
            if state_dim == UNICYCLE_STATE_DIM {
                Ok(())
            } else {
                Err(DecodeError::NotUnicycle(state_dim))
            }
        },
        PredictionJson(diagnostics),
        PredictionNonFinite(diagnostics),
    )?;
    write(&json, out);
    Ok(())
}

/// The checked fields of a diagnostics sample, with `prediction` and
/// `prediction_nonfinite` as given. `model_state_dim` checks the state
/// dimension against the recording's model when there is a prediction
/// (after the dimension checks, before the control and λ checks).
pub(crate) fn diagnostics_fields<'a, P: Serialize, Q: Serialize>(
    diagnostics: &'a Diagnostics,
    value_at_start: Option<f64>,
    model_state_dim: impl FnOnce(u32) -> Result<(), DecodeError>,
    prediction: P,
    prediction_nonfinite: Q,
) -> Result<DiagnosticsJson<'a, P, Q>, DecodeError> {
    check_dim(
        "prediction_len",
        diagnostics.prediction_len,
        PREDICTION_CAPACITY,
    )?;
    check_dim("state_dim", diagnostics.state_dim, STATE_CAPACITY)?;
    if diagnostics.prediction_len > 0 {
        model_state_dim(diagnostics.state_dim)?;
    }
    let rows = check_dim("control_dim", diagnostics.control_dim, CONTROL_CAPACITY)?;
    let row_len = check_dim(
        "lambda_row_len",
        diagnostics.lambda_row_len,
        LAMBDA_CAPACITY,
    )?;
    let intervals = check_dim(
        "lambda_intervals",
        diagnostics.lambda_intervals,
        LAMBDA_CAPACITY / (rows * row_len).max(1),
    )?;
    let (intervals, rows, row_len) = if rows * row_len == 0 {
        (0, 0, 0)
    } else {
        (intervals, rows, row_len)
    };
    let lambda = &diagnostics.lambda[..intervals * rows * row_len];
    let (value, value_kaux) = (Some(diagnostics.value), Some(diagnostics.value_kaux));
    Ok(DiagnosticsJson {
        answers_sequence: diagnostics.answers_sequence,
        t: check_finite("time_s", diagnostics.time_s)?,
        value: finite(value),
        value_status: number_status(value),
        value_kaux: finite(value_kaux),
        value_kaux_status: number_status(value_kaux),
        value_at_start: finite(value_at_start),
        value_at_start_status: number_status(value_at_start),
        feasible: diagnostics.value != f64::INFINITY,
        solve_time_ms: check_finite("solve_time_us", diagnostics.solve_time_us)? / 1e3,
        policy: match diagnostics.policy {
            0 => "kaux",
            1 => "mpc",
            _ => "unknown",
        },
        solve_status: diagnostics.solve_status(),
        nc: diagnostics.lambda_intervals,
        lambda: Numbers(lambda),
        lambda_nonfinite: NonFinite(lambda),
        lambda_intervals: intervals,
        lambda_rows: rows,
        lambda_row_len: row_len,
        prediction,
        prediction_nonfinite,
    })
}

/// The unicycle's disturbance fields of `/plant/ground_truth`.
const UNICYCLE_DISTURBANCE: [OptionalField; 1] = [OptionalField::fixed("d", "d_status")];

/// The unicycle's applied-control fields of `/plant/ground_truth`.
const UNICYCLE_APPLIED: [OptionalField; 2] = [
    OptionalField::fixed("u1_applied", "u1_applied_status"),
    OptionalField::fixed("u2_applied", "u2_applied_status"),
];

/// Serialises a ground-truth record into `out`.
pub fn ground_truth_json(truth: &GroundTruth, out: &mut Vec<u8>) -> Result<(), DecodeError> {
    write_ground_truth(truth, &UNICYCLE_DISTURBANCE, &UNICYCLE_APPLIED, out)
}

/// `/plant/ground_truth` of any model, its disturbance and applied control
/// components written as `disturbance_fields` and `applied_fields` (one
/// per component; a component the record lacks is `absent`).
pub(crate) fn write_ground_truth(
    truth: &GroundTruth,
    disturbance_fields: &[OptionalField],
    applied_fields: &[OptionalField],
    out: &mut Vec<u8>,
) -> Result<(), DecodeError> {
    let CheckedTruth {
        t,
        disturbance,
        control,
        running_cost,
    } = check_ground_truth(truth)?;
    write_map(out, |map| {
        map.serialize_entry("sequence", &truth.sequence)?;
        map.serialize_entry("t", &t)?;
        for (i, field) in disturbance_fields.iter().enumerate() {
            field.put(map, disturbance.get(i).copied())?;
        }
        map.serialize_entry("disturbance", &Numbers(disturbance))?;
        map.serialize_entry("disturbance_nonfinite", &NonFinite(disturbance))?;
        for (i, field) in applied_fields.iter().enumerate() {
            field.put(map, control.get(i).copied())?;
        }
        map.serialize_entry("control_applied", &Numbers(control))?;
        map.serialize_entry("control_applied_nonfinite", &NonFinite(control))?;
        map.serialize_entry("running_cost", &running_cost)
    });
    Ok(())
}

/// A ground-truth record's fields as every recording writes them, checked.
struct CheckedTruth<'a> {
    /// `t_k`, seconds (finite).
    pub t: f64,
    /// The disturbance (at most [`DISTURBANCE_CAPACITY`] components).
    pub disturbance: &'a [f64],
    /// The control applied (at most [`CONTROL_CAPACITY`] components).
    pub control: &'a [f64],
    /// The running cost of the interval (finite).
    pub running_cost: f64,
}

/// Checks a ground-truth record's dimensions, time and running cost.
fn check_ground_truth(truth: &GroundTruth) -> Result<CheckedTruth<'_>, DecodeError> {
    check_dim(
        "disturbance_dim",
        truth.disturbance_dim,
        DISTURBANCE_CAPACITY,
    )?;
    check_dim("control_dim", truth.control_dim, CONTROL_CAPACITY)?;
    Ok(CheckedTruth {
        control: truth.control_applied(),
        disturbance: truth.disturbance(),
        t: check_finite("time_s", truth.time_s)?,
        running_cost: check_finite("running_cost", truth.running_cost)?,
    })
}

/// The name of an [`EventSource`] value.
pub fn source_name(source: u32) -> &'static str {
    EventSource::name_of(source)
}

/// The name of an [`EventLevel`] value.
pub fn level_name(level: u32) -> &'static str {
    EventLevel::name_of(level)
}

/// `/events`.
#[derive(Serialize)]
struct EventJson<'a> {
    #[serde(skip_serializing_if = "Option::is_none")]
    t: Option<f64>,
    t_status: &'static str,
    #[serde(skip_serializing_if = "Option::is_none")]
    sequence: Option<u64>,
    sequence_status: &'static str,
    source: &'static str,
    level: &'static str,
    code: u32,
    code_name: &'static str,
    text: &'a str,
}

/// Serialises an event into `out` (events always decode: unknown codes,
/// sources and levels are written as `unknown`, invalid text as "").
pub fn event_json(event: &Event, out: &mut Vec<u8>) {
    // NaN is the contract's "no time": it reads as absent, not as nan.
    let t = (!event.time_s.is_nan()).then_some(event.time_s);
    let sequence = (event.sequence != u64::MAX).then_some(event.sequence);
    let json = EventJson {
        t: finite(t),
        t_status: number_status(t),
        sequence,
        sequence_status: if sequence.is_some() {
            "present"
        } else {
            "absent"
        },
        source: source_name(event.source),
        level: level_name(event.level),
        code: event.code,
        code_name: event.code_name(),
        text: event.text(),
    };
    write(&json, out);
}

/// Serialises into `out`, replacing its contents. Serialising these types
/// to a `Vec` cannot fail (no maps with non-string keys, no I/O), so an
/// error here would be a bug; it leaves `out` as `null`.
pub(crate) fn write(value: &impl Serialize, out: &mut Vec<u8>) {
    out.clear();
    if serde_json::to_writer(&mut *out, value).is_err() {
        out.clear();
        out.extend_from_slice(b"null");
    }
}
