//! One run's recording, fed sample by sample: decodes each payload, writes
//! it to its JSON channel and derives the Foxglove channels from it.
//!
//! This is the recorder without IPC, so tests and the throughput bench feed
//! it directly; [`crate::subscribe`] feeds it from iceoryx2.
//!
//! Times: `log_time` is when the recorder received the sample (wall clock,
//! ns since the Unix epoch, from one monotonic clock so it never goes
//! back); `publish_time` is the sample's own time `t_k` on the plant clock,
//! ns. Foxglove's well-known messages are stamped with `log_time`, so the 3D
//! panel lines up with the playback clock.

use crate::clock::seconds_to_ns;
pub use crate::clock::RecorderClock;
use crate::foxglove::{Log, LogLevel, Time};
use crate::records::{self, DecodeError};
use crate::scene::{write_json, SceneBuilder};
use crate::topics::Topic;
use crate::writer::{RecordingWriteError, RecordingWriter, WriteCounts};
use shared::contract::{
    Command, Diagnostics, Event, GroundTruth, StateSample, PREDICTION_CAPACITY,
};
use shared::unicycle::UnicycleParams;
use std::collections::BTreeMap;
use std::time::Instant;

/// The services a recording reads, for per-service counters.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Service {
    /// Plant state.
    State = 0,
    /// Controller commands.
    Command = 1,
    /// Controller diagnostics.
    Diagnostics = 2,
    /// Plant ground truth.
    GroundTruth = 3,
    /// Events.
    Events = 4,
}

impl Service {
    /// Every service.
    pub const ALL: [Service; 5] = [
        Service::State,
        Service::Command,
        Service::Diagnostics,
        Service::GroundTruth,
        Service::Events,
    ];

    /// Short name, as in [`shared::contract::ServiceNames::all`].
    pub fn label(self) -> &'static str {
        match self {
            Service::State => "state",
            Service::Command => "command",
            Service::Diagnostics => "diagnostics",
            Service::GroundTruth => "ground_truth",
            Service::Events => "events",
        }
    }
}

/// Per-service counts of a recording.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ServiceCounts {
    /// Samples received.
    pub received: u64,
    /// Samples that failed to decode (logged on `/log`, not written).
    pub rejected: u64,
    /// Sequence number of the first sample received, if any.
    pub first_sequence: Option<u64>,
}

/// Ring of recent `(k, t_k)`, to stamp a command with its sample's time.
const SAMPLE_TIMES: usize = 1024;

/// A run being recorded.
pub struct Recording {
    writer: RecordingWriter,
    scene: SceneBuilder,
    clock: RecorderClock,
    json: Vec<u8>,
    derived: Vec<u8>,
    log_text: String,
    counts: [ServiceCounts; 5],
    sample_times: Box<[(u64, f64); SAMPLE_TIMES]>,
    value_at_start: Option<f64>,
    delta_s: f64,
    events_written: u64,
    logs_written: u64,
}

impl Recording {
    /// Starts a recording on an open writer: writes the static scene.
    pub fn start(
        writer: RecordingWriter,
        params: UnicycleParams,
        clock: RecorderClock,
    ) -> Result<Self, RecordingWriteError> {
        let mut recording = Self {
            writer,
            scene: SceneBuilder::new(params, PREDICTION_CAPACITY),
            clock,
            json: Vec::with_capacity(4096),
            derived: Vec::with_capacity(4096),
            log_text: String::with_capacity(512),
            counts: [ServiceCounts::default(); 5],
            sample_times: Box::new([(u64::MAX, f64::NAN); SAMPLE_TIMES]),
            value_at_start: None,
            delta_s: params.delta,
            events_written: 0,
            logs_written: 0,
        };
        let now = recording.clock.unix_ns(Instant::now());
        let _ = recording
            .scene
            .write_static(Time::from_ns(now), &mut recording.derived);
        recording
            .writer
            .write(Topic::StaticScene, 0, now, 0, &recording.derived)?;
        Ok(recording)
    }

    /// The clock that stamps `log_time`.
    pub fn clock(&self) -> RecorderClock {
        self.clock
    }

    /// The writer (flush scheduling, counts).
    pub fn writer_mut(&mut self) -> &mut RecordingWriter {
        &mut self.writer
    }

    /// The per-service counts, indexed by [`Service`] as `usize`.
    pub fn service_counts(&self) -> &[ServiceCounts; 5] {
        &self.counts
    }

    fn received(&mut self, service: Service, sequence: u64) -> bool {
        let counts = &mut self.counts[service as usize];
        counts.received += 1;
        let first = counts.first_sequence.is_none();
        if first {
            counts.first_sequence = Some(sequence);
        }
        first
    }

    fn rejected(
        &mut self,
        service: Service,
        sequence: u64,
        error: &DecodeError,
        log_time: u64,
    ) -> Result<(), RecordingWriteError> {
        self.counts[service as usize].rejected += 1;
        self.log_text.clear();
        use std::fmt::Write;
        let _ = write!(
            self.log_text,
            "rejected {} sample {sequence}: {error}",
            service.label()
        );
        let text = std::mem::take(&mut self.log_text);
        let result = self.log_at(LogLevel::Warning, &text, log_time);
        self.log_text = text;
        result
    }

    /// Records a state sample received at `received`: `/plant/state`,
    /// `/tf` and `/scene/cone`.
    pub fn on_state(
        &mut self,
        sample: &StateSample,
        received: Instant,
    ) -> Result<(), RecordingWriteError> {
        let log_time = self.clock.unix_ns(received);
        let first = self.received(Service::State, sample.sequence);
        let [x, y, theta] = match records::state_json(sample, &mut self.json) {
            Ok(state) => state,
            Err(error) => return self.rejected(Service::State, sample.sequence, &error, log_time),
        };
        if first && sample.sequence > 0 {
            let text = format!(
                "recorder joined late: first state sample k = {} (t = {} s); earlier samples are not in this file",
                sample.sequence, sample.time_s
            );
            self.log_at(LogLevel::Warning, &text, log_time)?;
        }
        self.sample_times[(sample.sequence % SAMPLE_TIMES as u64) as usize] =
            (sample.sequence, sample.time_s);
        let publish_time = seconds_to_ns(sample.time_s);
        let seq = sample.sequence;
        self.writer
            .write(Topic::State, seq, log_time, publish_time, &self.json)?;
        let stamp = Time::from_ns(log_time);
        let _ = self
            .scene
            .write_transform(stamp, x, y, theta, &mut self.derived);
        self.writer
            .write(Topic::Transform, seq, log_time, publish_time, &self.derived)?;
        let _ = self.scene.write_cone(stamp, x, y, &mut self.derived);
        self.writer
            .write(Topic::Cone, seq, log_time, publish_time, &self.derived)
    }

    /// Records a command: `/controller/command`.
    pub fn on_command(
        &mut self,
        command: &Command,
        received: Instant,
    ) -> Result<(), RecordingWriteError> {
        let log_time = self.clock.unix_ns(received);
        let seq = command.command_sequence;
        self.received(Service::Command, seq);
        // `t_k` of the answered sample, as the plant stamped it; if the
        // recorder has not seen that sample (late join, or the command was
        // drained first), `k δ`, which is how the plant clock is defined.
        let slot = self.sample_times[(command.answers_sequence % SAMPLE_TIMES as u64) as usize];
        let answered_time = if slot.0 == command.answers_sequence {
            slot.1
        } else {
            command.answers_sequence as f64 * self.delta_s
        };
        if let Err(error) = records::command_json(command, Some(answered_time), &mut self.json) {
            return self.rejected(Service::Command, seq, &error, log_time);
        }
        let publish_time = seconds_to_ns(answered_time);
        self.writer
            .write(Topic::Command, seq, log_time, publish_time, &self.json)
    }

    /// Records diagnostics: `/controller/diagnostics` and `/scene/prediction`.
    pub fn on_diagnostics(
        &mut self,
        diagnostics: &Diagnostics,
        received: Instant,
    ) -> Result<(), RecordingWriteError> {
        let log_time = self.clock.unix_ns(received);
        let seq = diagnostics.answers_sequence;
        self.received(Service::Diagnostics, seq);
        if self.value_at_start.is_none() && diagnostics.value.is_finite() {
            self.value_at_start = Some(diagnostics.value);
        }
        if let Err(error) =
            records::diagnostics_json(diagnostics, self.value_at_start, &mut self.json)
        {
            return self.rejected(Service::Diagnostics, seq, &error, log_time);
        }
        let publish_time = seconds_to_ns(diagnostics.time_s);
        self.writer
            .write(Topic::Diagnostics, seq, log_time, publish_time, &self.json)?;
        let points = (0..diagnostics.prediction_len as usize)
            .map_while(|i| diagnostics.predicted_state(i))
            .filter_map(|state| match *state {
                [x, y, ..] => Some((x, y)),
                _ => None,
            });
        let _ = self
            .scene
            .write_prediction(Time::from_ns(log_time), points, &mut self.derived);
        self.writer.write(
            Topic::Prediction,
            seq,
            log_time,
            publish_time,
            &self.derived,
        )
    }

    /// Records ground truth: `/plant/ground_truth`.
    pub fn on_ground_truth(
        &mut self,
        truth: &GroundTruth,
        received: Instant,
    ) -> Result<(), RecordingWriteError> {
        let log_time = self.clock.unix_ns(received);
        self.received(Service::GroundTruth, truth.sequence);
        if let Err(error) = records::ground_truth_json(truth, &mut self.json) {
            return self.rejected(Service::GroundTruth, truth.sequence, &error, log_time);
        }
        let publish_time = seconds_to_ns(truth.time_s);
        self.writer.write(
            Topic::GroundTruth,
            truth.sequence,
            log_time,
            publish_time,
            &self.json,
        )
    }

    /// Records an event: `/events` and `/log`.
    pub fn on_event(
        &mut self,
        event: &Event,
        received: Instant,
    ) -> Result<(), RecordingWriteError> {
        let log_time = self.clock.unix_ns(received);
        let seq = self.events_written;
        self.received(Service::Events, seq);
        records::event_json(event, &mut self.json);
        // Events from different processes are not ordered in plant time, so
        // their publish time is the receive time.
        self.writer
            .write(Topic::Events, seq, log_time, log_time, &self.json)?;
        self.events_written += 1;
        let level = match records::level_name(event.level) {
            "info" => LogLevel::Info,
            "error" => LogLevel::Error,
            _ => LogLevel::Warning,
        };
        self.log_text.clear();
        self.log_text.push_str(event.code_name());
        if !event.text().is_empty() {
            self.log_text.push_str(": ");
            self.log_text.push_str(event.text());
        }
        let text = std::mem::take(&mut self.log_text);
        let result = self.write_log(level, &text, records::source_name(event.source), log_time);
        self.log_text = text;
        result
    }

    /// Writes a recorder notice to `/log`, stamped now.
    pub fn log(&mut self, level: LogLevel, message: &str) -> Result<(), RecordingWriteError> {
        let log_time = self.clock.unix_ns(Instant::now());
        self.log_at(level, message, log_time)
    }

    fn log_at(
        &mut self,
        level: LogLevel,
        message: &str,
        log_time: u64,
    ) -> Result<(), RecordingWriteError> {
        self.write_log(level, message, "recorder", log_time)
    }

    fn write_log(
        &mut self,
        level: LogLevel,
        message: &str,
        name: &str,
        log_time: u64,
    ) -> Result<(), RecordingWriteError> {
        let log = Log {
            timestamp: Time::from_ns(log_time),
            level,
            message,
            name,
            file: "",
            line: 0,
        };
        let _ = write_json(&log, &mut self.derived);
        let seq = self.logs_written;
        self.writer
            .write(Topic::Log, seq, log_time, log_time, &self.derived)?;
        self.logs_written += 1;
        Ok(())
    }

    /// The per-service counts as metadata entries (`state.received`, …).
    pub fn summary_entries(&self) -> BTreeMap<String, String> {
        let mut entries = BTreeMap::new();
        for service in Service::ALL {
            let counts = &self.counts[service as usize];
            let label = service.label();
            entries.insert(format!("{label}.received"), counts.received.to_string());
            entries.insert(format!("{label}.rejected"), counts.rejected.to_string());
            if let Some(first) = counts.first_sequence {
                entries.insert(format!("{label}.first_sequence"), first.to_string());
            }
        }
        let writes = self.writer.counts();
        entries.insert("payload_bytes".into(), writes.payload_bytes.to_string());
        entries.insert("flushes".into(), writes.flushes.to_string());
        entries
    }

    /// Writes the `recorder_summary` metadata record, the summary section
    /// and the footer.
    pub fn finish(mut self) -> Result<WriteCounts, RecordingWriteError> {
        let entries = self.summary_entries();
        self.writer.write_metadata("recorder_summary", entries)?;
        self.writer.finish()
    }
}
