//! The project's own messages as JSON: one flat object per sample, with the
//! field names Foxglove's Plot panel shows (`/plant/state.theta`,
//! `/controller/command.u1`, `/controller/diagnostics.value`).
//!
//! Each `*_json` function checks the payload a peer sent (dimension fields
//! within capacity and as the unicycle needs, finite state) and serialises
//! it into a reused buffer; a payload that fails is a [`DecodeError`] that
//! the recorder logs and counts instead of writing. JSON has no NaN or
//! infinity: non-finite numbers are written as `null` (the schemas in
//! `recorder/schemas/minmax/` allow it where it can happen).

use serde::Serialize;
use shared::contract::{
    command_status, state_flags, Command, Diagnostics, Event, EventLevel, EventSource, GroundTruth,
    StateSample, CONTROL_CAPACITY, DISTURBANCE_CAPACITY, LAMBDA_CAPACITY, PREDICTION_CAPACITY,
    STATE_CAPACITY,
};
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
    /// A state component is NaN or infinite.
    #[error("state = {0:?} has a non-finite component")]
    NotFinite([f64; 3]),
}

fn check_dim(field: &'static str, value: u32, max: usize) -> Result<usize, DecodeError> {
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
        return Err(DecodeError::NotFinite(state));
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
        t: sample.time_s,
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

/// `/controller/command`.
#[derive(Serialize)]
struct CommandJson<'a> {
    command_sequence: u64,
    answers_sequence: u64,
    t: Option<f64>,
    u1: Option<f64>,
    u2: Option<f64>,
    control: &'a [f64],
    status: &'static str,
    reason: &'static str,
    compute_time_ms: f64,
}

/// Serialises a command into `out`; `answered_time_s` is `t_k` of the
/// answered sample if the recorder saw it.
pub fn command_json(
    command: &Command,
    answered_time_s: Option<f64>,
    out: &mut Vec<u8>,
) -> Result<(), DecodeError> {
    check_dim("control_dim", command.control_dim, CONTROL_CAPACITY)?;
    let control = command.control();
    let json = CommandJson {
        command_sequence: command.command_sequence,
        answers_sequence: command.answers_sequence,
        t: answered_time_s,
        u1: control.first().copied(),
        u2: control.get(1).copied(),
        control,
        status: match command.status {
            command_status::APPLY => "apply",
            command_status::STOP => "stop",
            _ => "unknown",
        },
        reason: match command.reason {
            0 => "",
            code => shared::contract::EventCode::from_u32(code).map_or("unknown", |c| c.name()),
        },
        compute_time_ms: command.compute_time_us / 1e3,
    };
    write(&json, out);
    Ok(())
}

/// One predicted state.
#[derive(Serialize)]
struct PoseJson {
    x: f64,
    y: f64,
    theta: f64,
}

/// `/controller/diagnostics`.
#[derive(Serialize)]
struct DiagnosticsJson<'a> {
    answers_sequence: u64,
    t: f64,
    value: f64,
    value_kaux: f64,
    value_at_start: Option<f64>,
    feasible: bool,
    solve_time_ms: f64,
    policy: &'static str,
    solve_status: &'a str,
    nc: u32,
    lambda: LambdaJson<'a>,
    prediction: PredictionJson<'a>,
}

/// Λ as `[interval][component][offset, gains…]`, serialised straight from
/// the payload's flat array.
struct LambdaJson<'a> {
    flat: &'a [f64],
    intervals: usize,
    rows: usize,
    row_len: usize,
}

impl Serialize for LambdaJson<'_> {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        let row_len = self.row_len;
        serializer.collect_seq(
            self.flat
                .chunks(self.rows * row_len)
                .take(self.intervals)
                .map(|interval| Rows { interval, row_len }),
        )
    }
}

/// The rows of one interval of Λ.
struct Rows<'a> {
    interval: &'a [f64],
    row_len: usize,
}

impl Serialize for Rows<'_> {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.collect_seq(self.interval.chunks(self.row_len))
    }
}

/// The valid predicted states as `{x, y, theta}` objects.
struct PredictionJson<'a>(&'a Diagnostics);

impl Serialize for PredictionJson<'_> {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeSeq;
        let len = self.0.prediction_len as usize;
        let mut seq = serializer.serialize_seq(Some(len))?;
        for state in (0..len).map_while(|i| self.0.predicted_state(i)) {
            if let [x, y, theta, ..] = *state {
                seq.serialize_element(&PoseJson { x, y, theta })?;
            }
        }
        seq.end()
    }
}

/// Serialises diagnostics into `out`. `value_at_start` is the first finite
/// value of the recording.
pub fn diagnostics_json(
    diagnostics: &Diagnostics,
    value_at_start: Option<f64>,
    out: &mut Vec<u8>,
) -> Result<(), DecodeError> {
    check_dim(
        "prediction_len",
        diagnostics.prediction_len,
        PREDICTION_CAPACITY,
    )?;
    let state_dim = check_dim("state_dim", diagnostics.state_dim, STATE_CAPACITY)?;
    if diagnostics.prediction_len > 0 && state_dim != UNICYCLE_STATE_DIM as usize {
        return Err(DecodeError::NotUnicycle(diagnostics.state_dim));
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
        (0, 1, 1)
    } else {
        (intervals, rows, row_len)
    };
    let json = DiagnosticsJson {
        answers_sequence: diagnostics.answers_sequence,
        t: diagnostics.time_s,
        value: diagnostics.value,
        value_kaux: diagnostics.value_kaux,
        value_at_start,
        feasible: diagnostics.value != f64::INFINITY,
        solve_time_ms: diagnostics.solve_time_us / 1e3,
        policy: match diagnostics.policy {
            0 => "kaux",
            1 => "mpc",
            _ => "unknown",
        },
        solve_status: diagnostics.solve_status(),
        nc: diagnostics.lambda_intervals,
        lambda: LambdaJson {
            flat: &diagnostics.lambda,
            intervals,
            rows,
            row_len,
        },
        prediction: PredictionJson(diagnostics),
    };
    write(&json, out);
    Ok(())
}

/// `/plant/ground_truth`.
#[derive(Serialize)]
struct GroundTruthJson<'a> {
    sequence: u64,
    t: f64,
    d: Option<f64>,
    disturbance: &'a [f64],
    u1_applied: Option<f64>,
    u2_applied: Option<f64>,
    control_applied: &'a [f64],
    running_cost: f64,
}

/// Serialises a ground-truth record into `out`.
pub fn ground_truth_json(truth: &GroundTruth, out: &mut Vec<u8>) -> Result<(), DecodeError> {
    check_dim(
        "disturbance_dim",
        truth.disturbance_dim,
        DISTURBANCE_CAPACITY,
    )?;
    check_dim("control_dim", truth.control_dim, CONTROL_CAPACITY)?;
    let control = truth.control_applied();
    let json = GroundTruthJson {
        sequence: truth.sequence,
        t: truth.time_s,
        d: truth.disturbance().first().copied(),
        disturbance: truth.disturbance(),
        u1_applied: control.first().copied(),
        u2_applied: control.get(1).copied(),
        control_applied: control,
        running_cost: truth.running_cost,
    };
    write(&json, out);
    Ok(())
}

/// The name of an [`EventSource`] value.
pub fn source_name(source: u32) -> &'static str {
    match source {
        s if s == EventSource::Plant as u32 => "plant",
        s if s == EventSource::Controller as u32 => "controller",
        s if s == EventSource::Recorder as u32 => "recorder",
        s if s == EventSource::Launcher as u32 => "launcher",
        _ => "unknown",
    }
}

/// The name of an [`EventLevel`] value.
pub fn level_name(level: u32) -> &'static str {
    match level {
        l if l == EventLevel::Info as u32 => "info",
        l if l == EventLevel::Warn as u32 => "warn",
        l if l == EventLevel::Error as u32 => "error",
        _ => "unknown",
    }
}

/// `/events`.
#[derive(Serialize)]
struct EventJson<'a> {
    t: f64,
    sequence: Option<u64>,
    source: &'static str,
    level: &'static str,
    code: u32,
    code_name: &'static str,
    text: &'a str,
}

/// Serialises an event into `out` (events always decode: unknown codes,
/// sources and levels are written as `unknown`, invalid text as "").
pub fn event_json(event: &Event, out: &mut Vec<u8>) {
    let json = EventJson {
        t: event.time_s,
        sequence: (event.sequence != u64::MAX).then_some(event.sequence),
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
fn write(value: &impl Serialize, out: &mut Vec<u8>) {
    out.clear();
    if serde_json::to_writer(&mut *out, value).is_err() {
        out.clear();
        out.extend_from_slice(b"null");
    }
}
