//! Reading a recording back as the payloads it was made from: the state
//! samples and commands of a run, its scenario and its metadata — what
//! `minmax-mpc replay` republishes and compares.
//!
//! A state sample is rebuilt bit for bit from its `/plant/state` JSON
//! (`sequence`, `t`, `state`, `flags`, `overruns`). That needs a JSON float
//! parser that rounds correctly: serde_json's default one may be one unit in
//! the last place off for 17-digit numbers, which is why this crate enables
//! its `float_roundtrip` feature (a test below would fail without it). A
//! command is read back as a [`RecordedCommand`], the same view
//! [`command_view`] gives of a live [`Command`] by passing it through the
//! recorder's own serialiser, so a recorded and a new command are compared
//! in one representation.
//!
//! The file is read in one pass of [`crate::scan`] (all CRCs checked). A
//! file truncated by a killed recorder is read up to its last whole record;
//! [`RecordedRun::complete`] says whether it was whole.

use crate::metadata::{RUN_METADATA, SCENARIO_ATTACHMENT};
use crate::records::{command_json, status_value};
use crate::scan::{scan_bytes_visiting, Scan};
use crate::topics::Topic;
use mcap::records::Record;
use serde::Deserialize;
use shared::contract::{Command, StateSample};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use thiserror::Error;

/// A recording cannot be read as a run.
#[derive(Debug, Error)]
pub enum ReadError {
    /// The file cannot be read (missing, no permission).
    #[error("cannot read {}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// Not an MCAP file, or broken before its first channel.
    #[error("{} is not a readable MCAP recording: {reason}", path.display())]
    NotMcap {
        /// The file.
        path: PathBuf,
        /// The reader's error.
        reason: String,
    },
    /// A channel the caller needs is not in the file.
    #[error("{} has no channel '{topic}' (is it a minmax-mpc recording?)", path.display())]
    MissingChannel {
        /// The file.
        path: PathBuf,
        /// The topic.
        topic: &'static str,
    },
    /// A message on one of the read channels does not decode.
    #[error("{}: message {sequence} on '{topic}' does not decode: {reason}", path.display())]
    BadMessage {
        /// The file.
        path: PathBuf,
        /// The topic.
        topic: &'static str,
        /// The MCAP sequence number of the message.
        sequence: u32,
        /// What is wrong.
        reason: String,
    },
}

/// A command as recorded on `/controller/command`.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordedCommand {
    /// Commands the controller had sent before this one.
    pub command_sequence: u64,
    /// `k` of the answered sample.
    pub answers_sequence: u64,
    /// The control vector `u` (its valid part).
    pub control: Vec<f64>,
    /// `apply`, `stop` or `unknown`.
    pub status: String,
    /// For a stop: the reason's event-code name (`""` for none).
    pub reason: String,
}

/// The parts of a recording a replay needs.
#[derive(Debug, Clone)]
pub struct RecordedRun {
    /// The file.
    pub path: PathBuf,
    /// State samples, in file order.
    pub states: Vec<StateSample>,
    /// Commands, in file order.
    pub commands: Vec<RecordedCommand>,
    /// The `run` metadata record (empty if absent).
    pub run_metadata: BTreeMap<String, String>,
    /// The `scenario.toml` attachment, if present.
    pub scenario_toml: Option<String>,
    /// The file is whole (data end, summary, footer, CRCs).
    pub complete: bool,
    /// Why it is not whole, if it is not.
    pub incomplete_reason: Option<String>,
}

#[derive(Deserialize)]
struct StateFields {
    sequence: u64,
    t: f64,
    state: Vec<f64>,
    flags: u32,
    overruns: u64,
}

#[derive(Deserialize)]
struct CommandFields {
    command_sequence: u64,
    answers_sequence: u64,
    // `null` items: recordings made before `control_nonfinite` existed.
    control: Vec<Option<f64>>,
    #[serde(default)]
    control_nonfinite: Vec<NonFiniteItem>,
    status: String,
    reason: String,
}

#[derive(Deserialize)]
struct NonFiniteItem {
    index: usize,
    status: String,
}

impl RecordedRun {
    /// The model the recording names in its metadata; a recording made
    /// before models were named is the unicycle's.
    pub fn model(&self) -> &str {
        crate::metadata::model_of(&self.run_metadata).unwrap_or("unicycle")
    }
}

/// Rebuilds a [`StateSample`] from its `/plant/state` JSON.
pub fn parse_state(json: &[u8]) -> Result<StateSample, String> {
    let fields: StateFields = serde_json::from_slice(json).map_err(|e| e.to_string())?;
    let mut sample = StateSample::new(fields.sequence, fields.t, &fields.state, fields.flags)
        .map_err(|e| e.to_string())?;
    sample.overruns = fields.overruns;
    Ok(sample)
}

/// Reads a `/controller/command` JSON: a non-finite control item, written
/// as `0` and listed in `control_nonfinite`, reads back as the NaN or
/// infinity it was (a `null` item of an older recording reads as NaN).
pub fn parse_command(json: &[u8]) -> Result<RecordedCommand, String> {
    let fields: CommandFields = serde_json::from_slice(json).map_err(|e| e.to_string())?;
    let mut control: Vec<f64> = fields
        .control
        .into_iter()
        .map(|u| u.unwrap_or(f64::NAN))
        .collect();
    let len = control.len();
    for item in &fields.control_nonfinite {
        let value = status_value(&item.status).ok_or_else(|| {
            format!(
                "control_nonfinite: status '{}' is not nan, +inf or -inf",
                item.status
            )
        })?;
        let slot = control.get_mut(item.index).ok_or_else(|| {
            format!(
                "control_nonfinite: index {} is outside the {} control items",
                item.index, len
            )
        })?;
        *slot = value;
    }
    Ok(RecordedCommand {
        command_sequence: fields.command_sequence,
        answers_sequence: fields.answers_sequence,
        control,
        status: fields.status,
        reason: fields.reason,
    })
}

/// A live command as the recorder would have recorded it.
pub fn command_view(command: &Command, buffer: &mut Vec<u8>) -> Result<RecordedCommand, String> {
    command_json(command, None, buffer).map_err(|e| e.to_string())?;
    parse_command(buffer)
}

/// Reads the state samples, commands, metadata and scenario of the
/// recording at `path`. Both `/plant/state` and `/controller/command` must
/// be present as channels (they may be empty).
pub fn read_run(path: &Path) -> Result<RecordedRun, ReadError> {
    let bytes = std::fs::read(path).map_err(|source| ReadError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let mut states = Vec::new();
    let mut commands = Vec::new();
    let mut scenario_toml = None;
    let mut first_error: Option<(&'static str, u32, String)> = None;
    let scan = scan_bytes_visiting(&bytes, |scan, record| match record {
        Record::Message { header, data } if first_error.is_none() => {
            let topic = scan
                .channels
                .get(&header.channel_id)
                .and_then(|c| Topic::from_name(&c.topic));
            let result = match topic {
                Some(Topic::State) => parse_state(data).map(|s| states.push(s)),
                Some(Topic::Command) => parse_command(data).map(|c| commands.push(c)),
                _ => Ok(()),
            };
            if let (Err(reason), Some(topic)) = (result, topic) {
                first_error = Some((topic.name(), header.sequence, reason));
            }
        }
        Record::Attachment { header, data, .. } if header.name == SCENARIO_ATTACHMENT => {
            scenario_toml = Some(String::from_utf8_lossy(data).into_owned());
        }
        _ => {}
    });
    if let Some((topic, sequence, reason)) = first_error {
        return Err(ReadError::BadMessage {
            path: path.to_path_buf(),
            topic,
            sequence,
            reason,
        });
    }
    check_channels(path, &scan)?;
    Ok(RecordedRun {
        path: path.to_path_buf(),
        states,
        commands,
        run_metadata: scan.metadata.get(RUN_METADATA).cloned().unwrap_or_default(),
        scenario_toml,
        complete: scan.is_complete(),
        incomplete_reason: scan.error.clone(),
    })
}

fn check_channels(path: &Path, scan: &Scan) -> Result<(), ReadError> {
    if scan.channels.is_empty() {
        if let Some(reason) = &scan.error {
            return Err(ReadError::NotMcap {
                path: path.to_path_buf(),
                reason: reason.clone(),
            });
        }
    }
    for topic in [Topic::State, Topic::Command] {
        if !scan.channels.values().any(|c| c.topic == topic.name()) {
            return Err(ReadError::MissingChannel {
                path: path.to_path_buf(),
                topic: topic.name(),
            });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::records::state_json;

    #[test]
    fn a_state_sample_survives_its_json_bit_for_bit() {
        // 17-digit values where a parser that is not correctly rounded
        // (serde_json without float_roundtrip) is one ulp off.
        let mut buffer = Vec::new();
        let mut x = 0.123_456_789_012_345_67_f64;
        for k in 0..2000u64 {
            x = (x * 3.987_654_321 + 0.1).fract() - 0.5;
            let state = [x, -x * 0.7, (x * 5.0).sin() * 3.0];
            let mut sample =
                StateSample::new(k, k as f64 * 0.016_622_183_352_326_948, &state, 5).expect("fits");
            sample.overruns = k / 3;
            state_json(&sample, &mut buffer).expect("serialises");
            let back = parse_state(&buffer).expect("parses");
            assert_eq!(back.state.map(f64::to_bits), sample.state.map(f64::to_bits));
            assert_eq!(back.time_s.to_bits(), sample.time_s.to_bits());
            assert_eq!(back, sample);
        }
    }

    #[test]
    fn a_command_reads_back_as_recorded() {
        let mut buffer = Vec::new();
        let mut command = Command::apply(7, &[1.0, -1.0]).expect("fits");
        command.command_sequence = 9;
        let view = command_view(&command, &mut buffer).expect("view");
        assert_eq!(view.answers_sequence, 7);
        assert_eq!(view.command_sequence, 9);
        assert_eq!(view.control, vec![1.0, -1.0]);
        assert_eq!(view.status, "apply");
        assert_eq!(view.reason, "");
        let stop = Command::stop(8, 2, shared::contract::EventCode::TargetReached as u32);
        let view = command_view(&stop, &mut buffer).expect("view");
        assert_eq!(
            (view.status.as_str(), view.reason.as_str()),
            ("stop", "target_reached")
        );
        assert_eq!(view.control, vec![0.0, 0.0]);
    }

    #[test]
    fn a_non_finite_control_reads_back_as_the_value_it_was() {
        let mut buffer = Vec::new();
        let mut command = Command::apply(3, &[0.5, 0.5]).expect("fits");
        command.control[0] = f64::NEG_INFINITY;
        command.control[1] = f64::NAN;
        let view = command_view(&command, &mut buffer).expect("view");
        let json: serde_json::Value = serde_json::from_slice(&buffer).expect("json");
        assert_eq!(json["control"], serde_json::json!([0.0, 0.0]));
        assert_eq!(json["u1_status"], "-inf");
        assert!(json.get("u1").is_none());
        assert_eq!(view.control[0], f64::NEG_INFINITY);
        assert!(view.control[1].is_nan());
    }

    #[test]
    fn a_file_that_is_not_mcap_is_named_in_the_error() {
        let path = std::env::temp_dir().join(format!("not-mcap-{}.mcap", std::process::id()));
        std::fs::write(&path, "hello, not an mcap file").expect("write");
        let error = read_run(&path).expect_err("not MCAP");
        let _ = std::fs::remove_file(&path);
        assert!(matches!(error, ReadError::NotMcap { .. }), "{error}");
        assert!(error.to_string().contains(&path.display().to_string()));
    }
}
