//! One run's recording, fed sample by sample: decodes each payload, writes
//! it to its JSON channel and derives the Foxglove channels from it.
//!
//! This is the recorder without IPC, so tests and the throughput bench feed
//! it directly; [`crate::subscribe`] feeds it from iceoryx2.
//!
//! Times come from a [`TimeBase`]: `publish_time` is the plant clock on the
//! Unix axis, `log_time` the plant clock in lockstep and the receive time
//! in realtime (see [`crate::clock`]). Foxglove's well-known messages are
//! stamped with `log_time`, so the 3D panel lines up with the playback
//! clock.
//!
//! Order at the start: the first state sample writes `/tf` first, then the
//! static scene with the same stamp, so the `world` and `robot` frames
//! exist from the first scene entity on; events and notices received
//! before it are held back and written with its stamp, so the file starts
//! with the run's first sample.

pub use crate::clock::RecorderClock;
use crate::clock::{Stamp, TimeBase};
use crate::drops::{DropTracker, Gap};
use crate::foxglove::{Log, LogLevel, Time};
use crate::model::{ModelError, RecordingModel};
use crate::model_records::ModelRecords;
use crate::model_scene::ModelScene;
use crate::records::{self, DecodeError};
use crate::scene::{write_json, SceneBuilder};
use crate::topics::Topic;
use crate::writer::{RecordingWriteError, RecordingWriter, WriteCounts};
use shared::contract::{
    Command, Diagnostics, Event, EventCode, EventLevel, EventSource, GroundTruth, StateSample,
    PREDICTION_CAPACITY,
};
use shared::scenario::ClockMode;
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

/// Messages held back before the first sample beyond this many are
/// written at once with the wall clock (a run whose plant never starts
/// still gets its notices recorded).
const MAX_HELD_BACK: usize = 256;

/// A message received before the time base existed.
enum HeldBack {
    Event(Box<Event>),
    Log {
        level: LogLevel,
        message: String,
        name: &'static str,
    },
}

/// How samples become messages: the unicycle's shipped encoder and scene
/// (its recordings are pinned by golden files), or a described model's.
enum Encoder {
    Unicycle(SceneBuilder),
    Model {
        records: ModelRecords,
        scene: ModelScene,
    },
}

/// A run being recorded.
pub struct Recording {
    writer: RecordingWriter,
    encoder: Encoder,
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
    times: TimeBase,
    held_back: Vec<HeldBack>,
    static_written: bool,
    /// Last stamp per topic, so that no channel's times go back.
    last_stamps: [Stamp; Topic::ALL.len()],
    /// Samples missing from the file, from their sequence numbers.
    drops: DropTracker,
    /// Command and ground-truth gaps found since the last settle.
    unreported: Vec<Gap>,
}

impl Recording {
    /// Starts a recording of a run in `mode` on an open writer. Nothing is
    /// written until the first sample (the static scene comes with it).
    pub fn start(
        writer: RecordingWriter,
        params: UnicycleParams,
        clock: RecorderClock,
        mode: ClockMode,
    ) -> Result<Self, RecordingWriteError> {
        Ok(Self::with_encoder(
            writer,
            Encoder::Unicycle(SceneBuilder::new(params, PREDICTION_CAPACITY)),
            params.delta,
            clock,
            mode,
        ))
    }

    /// Starts a recording of a described model's run: its schemas (checked
    /// here: a component that cannot be a field is an error naming it),
    /// field names and scene; no `/scene/cone`.
    pub fn start_model(
        mut writer: RecordingWriter,
        model: &RecordingModel,
        clock: RecorderClock,
        mode: ClockMode,
    ) -> Result<Self, ModelError> {
        let schemas = model.schemas()?;
        writer.use_schemas(&schemas.by_topic(), &[Topic::Cone]);
        let encoder = Encoder::Model {
            records: ModelRecords::new(model),
            scene: ModelScene::new(&model.drawing, PREDICTION_CAPACITY),
        };
        Ok(Self::with_encoder(
            writer,
            encoder,
            model.delta_s,
            clock,
            mode,
        ))
    }

    fn with_encoder(
        writer: RecordingWriter,
        encoder: Encoder,
        delta_s: f64,
        clock: RecorderClock,
        mode: ClockMode,
    ) -> Self {
        Self {
            writer,
            encoder,
            clock,
            json: Vec::with_capacity(4096),
            derived: Vec::with_capacity(4096),
            log_text: String::with_capacity(512),
            counts: [ServiceCounts::default(); 5],
            sample_times: Box::new([(u64::MAX, f64::NAN); SAMPLE_TIMES]),
            value_at_start: None,
            delta_s,
            events_written: 0,
            logs_written: 0,
            times: TimeBase::new(mode, delta_s),
            held_back: Vec::new(),
            static_written: false,
            last_stamps: [Stamp {
                log_ns: 0,
                publish_ns: 0,
            }; Topic::ALL.len()],
            drops: DropTracker::new(),
            unreported: Vec::new(),
        }
    }

    /// Whether `log_time` follows the plant clock (a lockstep run).
    pub fn is_lockstep(&self) -> bool {
        self.times.is_lockstep()
    }

    /// Writes one message, never letting its channel's times go back.
    fn put(
        &mut self,
        topic: Topic,
        sequence: u64,
        stamp: Stamp,
        derived: bool,
    ) -> Result<(), RecordingWriteError> {
        let last = &mut self.last_stamps[topic.index()];
        last.log_ns = last.log_ns.max(stamp.log_ns);
        last.publish_ns = last.publish_ns.max(stamp.publish_ns);
        let (log, publish) = (last.log_ns, last.publish_ns);
        let data = if derived { &self.derived } else { &self.json };
        self.writer.write(topic, sequence, log, publish, data)
    }

    /// Writes what was held back before the time base existed.
    fn release_held_back(&mut self) -> Result<(), RecordingWriteError> {
        for message in std::mem::take(&mut self.held_back) {
            match message {
                HeldBack::Event(event) => self.on_event_at(&event, None)?,
                HeldBack::Log {
                    level,
                    message,
                    name,
                } => self.write_log(level, &message, name, None)?,
            }
        }
        Ok(())
    }

    /// The `log_time` for an event or notice received at `received_ns`,
    /// or `None` if it must be held back.
    fn notice_time(&mut self, received_ns: Option<u64>) -> Option<u64> {
        let now = received_ns.unwrap_or_else(|| self.clock.unix_ns(Instant::now()));
        match self.times.now(now) {
            Some(at) => Some(at),
            None if received_ns.is_none() || self.held_back.len() >= MAX_HELD_BACK => {
                Some(self.times.fallback(now))
            }
            None => None,
        }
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
        if let Some(gap) = self.drops.observe(service, sequence) {
            self.unreported.push(gap);
        }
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
        received_ns: u64,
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
        let result = self.log_at(LogLevel::Warning, &text, received_ns);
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
        let received_ns = self.clock.unix_ns(received);
        let first = self.received(Service::State, sample.sequence);
        let decoded = match &self.encoder {
            Encoder::Unicycle(_) => records::state_json(sample, &mut self.json).map(Some),
            Encoder::Model { records, .. } => {
                records.state_json(sample, &mut self.json).map(|_| None)
            }
        };
        let unicycle_pose = match decoded {
            Ok(pose) => pose,
            Err(error) => {
                return self.rejected(Service::State, sample.sequence, &error, received_ns)
            }
        };
        self.sample_times[(sample.sequence % SAMPLE_TIMES as u64) as usize] =
            (sample.sequence, sample.time_s);
        let stamp = self.times.state(sample.time_s, received_ns);
        let seq = sample.sequence;
        let time = Time::from_ns(stamp.log_ns);
        // The frames first: every scene entity refers to them.
        let _ = match &self.encoder {
            Encoder::Unicycle(scene) => {
                // Always `Some` for the unicycle's encoder.
                let [x, y, theta] = unicycle_pose.unwrap_or_default();
                scene.write_transform(time, x, y, theta, &mut self.derived)
            }
            Encoder::Model { scene, .. } => {
                scene.write_transform(time, sample.state(), &mut self.derived)
            }
        };
        self.put(Topic::Transform, seq, stamp, true)?;
        if !self.static_written {
            let _ = match &self.encoder {
                Encoder::Unicycle(scene) => scene.write_static(time, &mut self.derived),
                Encoder::Model { scene, .. } => scene.write_static(time, &mut self.derived),
            };
            self.put(Topic::StaticScene, 0, stamp, true)?;
            self.static_written = true;
        }
        self.put(Topic::State, seq, stamp, false)?;
        if let (Encoder::Unicycle(scene), Some([x, y, _])) = (&mut self.encoder, unicycle_pose) {
            let _ = scene.write_cone(time, x, y, &mut self.derived);
            self.put(Topic::Cone, seq, stamp, true)?;
        }
        self.release_held_back()?;
        if first && sample.sequence > 0 {
            let text = format!(
                "recorder joined late: first state sample k = {} (t = {} s); earlier samples are not in this file",
                sample.sequence, sample.time_s
            );
            self.log_at(LogLevel::Warning, &text, received_ns)?;
        }
        Ok(())
    }

    /// Records a command: `/controller/command`.
    pub fn on_command(
        &mut self,
        command: &Command,
        received: Instant,
    ) -> Result<(), RecordingWriteError> {
        let received_ns = self.clock.unix_ns(received);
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
        let encoded = match &self.encoder {
            Encoder::Unicycle(_) => {
                records::command_json(command, Some(answered_time), &mut self.json)
            }
            Encoder::Model { records, .. } => {
                records.command_json(command, Some(answered_time), &mut self.json)
            }
        };
        if let Err(error) = encoded {
            return self.rejected(Service::Command, seq, &error, received_ns);
        }
        let stamp = self.times.sample(answered_time, received_ns);
        self.put(Topic::Command, seq, stamp, false)?;
        self.release_held_back()
    }

    /// Records diagnostics: `/controller/diagnostics` and `/scene/prediction`.
    pub fn on_diagnostics(
        &mut self,
        diagnostics: &Diagnostics,
        received: Instant,
    ) -> Result<(), RecordingWriteError> {
        let received_ns = self.clock.unix_ns(received);
        let seq = diagnostics.answers_sequence;
        self.received(Service::Diagnostics, seq);
        if self.value_at_start.is_none() && diagnostics.value.is_finite() {
            self.value_at_start = Some(diagnostics.value);
        }
        let encoded = match &self.encoder {
            Encoder::Unicycle(_) => {
                records::diagnostics_json(diagnostics, self.value_at_start, &mut self.json)
            }
            Encoder::Model { records, .. } => {
                records.diagnostics_json(diagnostics, self.value_at_start, &mut self.json)
            }
        };
        if let Err(error) = encoded {
            return self.rejected(Service::Diagnostics, seq, &error, received_ns);
        }
        let stamp = self.times.sample(diagnostics.time_s, received_ns);
        self.put(Topic::Diagnostics, seq, stamp, false)?;
        let time = Time::from_ns(stamp.log_ns);
        let _ = match &mut self.encoder {
            Encoder::Unicycle(scene) => {
                let points = (0..diagnostics.prediction_len as usize)
                    .map_while(|i| diagnostics.predicted_state(i))
                    .filter_map(|state| match *state {
                        [x, y, ..] => Some((x, y)),
                        _ => None,
                    });
                scene.write_prediction(time, points, &mut self.derived)
            }
            Encoder::Model { scene, .. } => {
                scene.write_prediction(time, diagnostics, &mut self.derived)
            }
        };
        self.put(Topic::Prediction, seq, stamp, true)?;
        self.release_held_back()
    }

    /// Records ground truth: `/plant/ground_truth`.
    pub fn on_ground_truth(
        &mut self,
        truth: &GroundTruth,
        received: Instant,
    ) -> Result<(), RecordingWriteError> {
        let received_ns = self.clock.unix_ns(received);
        self.received(Service::GroundTruth, truth.sequence);
        let encoded = match &self.encoder {
            Encoder::Unicycle(_) => records::ground_truth_json(truth, &mut self.json),
            Encoder::Model { records, .. } => records.ground_truth_json(truth, &mut self.json),
        };
        if let Err(error) = encoded {
            return self.rejected(Service::GroundTruth, truth.sequence, &error, received_ns);
        }
        let stamp = self.times.sample(truth.time_s, received_ns);
        self.put(Topic::GroundTruth, truth.sequence, stamp, false)?;
        self.release_held_back()
    }

    /// Records an event: `/events` and `/log`.
    pub fn on_event(
        &mut self,
        event: &Event,
        received: Instant,
    ) -> Result<(), RecordingWriteError> {
        let received_ns = self.clock.unix_ns(received);
        self.on_event_at(event, Some(received_ns))
    }

    fn on_event_at(
        &mut self,
        event: &Event,
        received_ns: Option<u64>,
    ) -> Result<(), RecordingWriteError> {
        let Some(log_time) = self.notice_time(received_ns) else {
            self.held_back.push(HeldBack::Event(Box::new(*event)));
            return Ok(());
        };
        let seq = self.events_written;
        self.received(Service::Events, seq);
        if event.event_code() == Some(EventCode::MeasurementLost)
            && event.source == EventSource::Plant as u32
        {
            self.drops.announce_not_published(event.sequence);
        }
        records::event_json(event, &mut self.json);
        // Events from different processes are not ordered in plant time, so
        // their publish time is their log time.
        let stamp = Stamp {
            log_ns: log_time,
            publish_ns: log_time,
        };
        self.put(Topic::Events, seq, stamp, false)?;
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
        let result = self.write_log(
            level,
            &text,
            records::source_name(event.source),
            Some(log_time),
        );
        self.log_text = text;
        result
    }

    /// Writes a recorder notice to `/log`, stamped now (held back until the
    /// first sample if none has arrived yet).
    pub fn log(&mut self, level: LogLevel, message: &str) -> Result<(), RecordingWriteError> {
        let received_ns = self.clock.unix_ns(Instant::now());
        self.log_at(level, message, received_ns)
    }

    fn log_at(
        &mut self,
        level: LogLevel,
        message: &str,
        received_ns: u64,
    ) -> Result<(), RecordingWriteError> {
        self.write_log(level, message, "recorder", Some(received_ns))
    }

    /// Writes a `/log` message; `received_ns = None` means "now, and do not
    /// hold it back".
    fn write_log(
        &mut self,
        level: LogLevel,
        message: &str,
        name: &'static str,
        received_ns: Option<u64>,
    ) -> Result<(), RecordingWriteError> {
        let Some(log_time) = self.notice_time(received_ns) else {
            self.held_back.push(HeldBack::Log {
                level,
                message: message.to_string(),
                name,
            });
            return Ok(());
        };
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
        let stamp = Stamp {
            log_ns: log_time,
            publish_ns: log_time,
        };
        self.put(Topic::Log, seq, stamp, true)?;
        self.logs_written += 1;
        Ok(())
    }

    /// Writes a `samples_dropped` event (on `/events` and `/log`) for every
    /// gap found since the last call (see [`crate::drops`]); call it at the
    /// end of every drain of the subscribers. Returns the gaps written.
    pub fn settle_drops(&mut self) -> Result<Vec<Gap>, RecordingWriteError> {
        let mut gaps = std::mem::take(&mut self.unreported);
        gaps.extend(self.drops.settle());
        for gap in &gaps {
            let total = self.drops.counts(gap.service).dropped;
            let text = format!(
                "{} samples {}..={} not received: {} dropped (the recorder fell behind and its subscriber buffer overflowed); {} dropped so far",
                gap.service.label(),
                gap.first,
                gap.last,
                gap.dropped,
                total
            );
            let time_s = match gap.service {
                Service::Command => f64::NAN,
                _ => gap.first as f64 * self.delta_s,
            };
            let event = Event::new(
                EventSource::Recorder,
                EventLevel::Warn,
                EventCode::SamplesDropped,
                time_s,
                gap.first,
                &text,
            );
            let now = self.clock.unix_ns(Instant::now());
            self.on_event_at(&event, Some(now))?;
        }
        Ok(gaps)
    }

    /// Samples dropped so far over the checked services.
    pub fn samples_dropped(&self) -> u64 {
        self.drops.total_dropped()
    }

    /// The per-service counts as metadata entries (`state.received`, …).
    pub fn summary_entries(&self) -> BTreeMap<String, String> {
        let mut entries = BTreeMap::new();
        for service in Service::ALL {
            let counts = &self.counts[service as usize];
            let label = service.label();
            entries.insert(format!("{label}.received"), counts.received.to_string());
            entries.insert(format!("{label}.rejected"), counts.rejected.to_string());
            if crate::drops::CHECKED.contains(&service) {
                let drops = self.drops.counts(service);
                entries.insert(format!("{label}.dropped"), drops.dropped.to_string());
                if drops.not_published > 0 {
                    entries.insert(
                        format!("{label}.not_published"),
                        drops.not_published.to_string(),
                    );
                }
            }
            if let Some(first) = counts.first_sequence {
                entries.insert(format!("{label}.first_sequence"), first.to_string());
            }
        }
        entries.insert(
            "samples_dropped".into(),
            self.drops.total_dropped().to_string(),
        );
        let writes = self.writer.counts();
        entries.insert("payload_bytes".into(), writes.payload_bytes.to_string());
        entries.insert("flushes".into(), writes.flushes.to_string());
        let (stalls, waited) = self.writer.stalls();
        entries.insert("writer_stalls".into(), stalls.to_string());
        entries.insert(
            "writer_stalled_s".into(),
            format!("{:.6}", waited.as_secs_f64()),
        );
        entries
    }

    /// Writes the `recorder_summary` metadata record, the summary section
    /// and the footer.
    pub fn finish(mut self) -> Result<WriteCounts, RecordingWriteError> {
        // A run without any sample: what was held back, stamped now.
        self.release_held_back()?;
        self.settle_drops()?;
        let entries = self.summary_entries();
        self.writer.write_metadata("recorder_summary", entries)?;
        self.writer.finish()
    }
}
