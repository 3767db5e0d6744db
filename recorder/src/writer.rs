//! The MCAP file of one run: chunked, zstd-compressed, indexed, and readable
//! up to the last flush if the recorder dies.
//!
//! Crash safety comes from two choices:
//!
//! * chunks are assembled in memory (`disable_seeking`, the mcap crate's
//!   buffered chunk mode) and reach the file only whole, followed by their
//!   message indexes, so after a SIGKILL the file is a valid MCAP data
//!   section that ends at a chunk boundary (at worst with one torn record
//!   after it, if the kill hit while a chunk was being written);
//! * a chunk is closed and the file buffer written out at least every
//!   `flush_interval` ([`RecordingWriter::flush_if_due`]), so a kill loses
//!   at most the messages received in the last `flush_interval` (plus the
//!   time the loop takes to notice, one wake-up).
//!
//! The `write(2)` calls run on a writer thread
//! ([`crate::file_thread`]), so a slow disk does not stop the receive loop;
//! a flush hands the closed chunk over and returns. Only the header's flush
//! at [`RecordingWriter::create`] and [`RecordingWriter::finish`] wait for
//! the thread, so an unwritable file still fails at start and the end of
//! the file is on disk when `finish` returns.
//!
//! No chunk is ever empty: Foxglove Studio 1.48 refuses a file with a chunk
//! that has no messages, and newer readers take such a chunk's zero start
//! time as the file's start (1970). The mcap crate writes schema and channel
//! records into the current chunk, so the channels are registered together
//! with the first message ([`RecordingWriter::write`]), and metadata and
//! attachments written before it (the `run` record, the scenario) land
//! outside any chunk. Every chunk therefore holds at least one message and
//! its index carries the real first and last `log_time` of its messages.
//!
//! [`RecordingWriter::finish`] (normal stop, SIGINT, SIGTERM) writes the
//! summary section (schemas, channels, statistics, chunk, metadata and
//! attachment indexes) and the footer, which makes the file seekable and
//! "complete" for `recorder inspect` and `recorder verify`.
//!
//! The write path allocates nothing per message: the mcap crate appends into
//! its reused chunk buffer, and callers serialise into their own reused
//! buffers.

use crate::file_thread::{FileThread, WriterStalls, QUEUE_DEPTH};
use crate::topics::{Topic, MESSAGE_ENCODING, SCHEMA_ENCODING};
use mcap::records::MessageHeader;
use std::collections::BTreeMap;
use std::fs::File;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};
use thiserror::Error;

/// Settings of a [`RecordingWriter`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WriterSettings {
    /// Longest time a received message may stay only in memory, seconds.
    /// This bounds the loss on SIGKILL. Must be finite and `> 0`. Default
    /// 0.25: a SIGKILL lost 0.17 s of a realtime run on average (0.82 s at
    /// 1 s) for a file 10 % larger (docs/reliability.md, "Loss at a kill").
    pub flush_interval_s: f64,
    /// zstd level (1–19; 0 means zstd's default, 3). Default 3.
    pub zstd_level: u32,
    /// Uncompressed chunk size at which a chunk is closed early, bytes.
    /// Default 4 MiB.
    pub chunk_size_bytes: u64,
}

impl WriterSettings {
    /// The defaults: flush every 0.25 s, zstd level 3, 4 MiB chunks.
    pub const DEFAULT: WriterSettings = WriterSettings {
        flush_interval_s: 0.25,
        zstd_level: 3,
        chunk_size_bytes: 4 * 1024 * 1024,
    };

    /// Checks every field; the error names the field and its value.
    pub fn validate(&self) -> Result<(), WriterSettingsError> {
        if !(self.flush_interval_s.is_finite() && self.flush_interval_s > 0.0) {
            return Err(WriterSettingsError::FlushInterval(self.flush_interval_s));
        }
        if self.zstd_level > 19 {
            return Err(WriterSettingsError::ZstdLevel(self.zstd_level));
        }
        if self.chunk_size_bytes == 0 {
            return Err(WriterSettingsError::ChunkSize);
        }
        Ok(())
    }

    /// `flush_interval_s` as a [`Duration`] (call after [`Self::validate`]).
    pub fn flush_interval(&self) -> Duration {
        Duration::from_secs_f64(self.flush_interval_s)
    }
}

impl Default for WriterSettings {
    fn default() -> Self {
        Self::DEFAULT
    }
}

/// A [`WriterSettings`] field is out of range.
#[derive(Debug, Clone, Copy, PartialEq, Error)]
pub enum WriterSettingsError {
    /// `flush_interval_s` is not a finite number `> 0`.
    #[error("flush-interval-s = {0} must be a finite number of seconds > 0")]
    FlushInterval(f64),
    /// `zstd_level` is above 19.
    #[error("zstd level = {0} must be in 0..=19")]
    ZstdLevel(u32),
    /// `chunk_size_bytes` is 0.
    #[error("chunk size = 0 bytes must be > 0")]
    ChunkSize,
}

/// The recording could not be started.
#[derive(Debug, Error)]
pub enum RecordingOpenError {
    /// The settings are out of range.
    #[error(transparent)]
    Settings(#[from] WriterSettingsError),
    /// The output file could not be created (missing directory, no
    /// permission, read-only file system, …).
    #[error("cannot create the recording {}: {source}", path.display())]
    Create {
        /// The output path.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// The file was created but writing its header failed (disk full,
    /// `/dev/full`, file-size limit, I/O error).
    #[error("cannot write the start of the recording {}: {reason}", path.display())]
    Start {
        /// The output path.
        path: PathBuf,
        /// Why, with the OS cause.
        reason: String,
    },
}

/// Writing to an open recording failed (disk full, file-size limit, I/O
/// error). What was flushed before stays readable. The first failure is
/// final: the writer writes nothing more (a later write would land after
/// a torn record, and the mcap crate's writer is not usable after some of
/// its errors), so every later call returns [`Self::Failed`] with the
/// first failure's text.
#[derive(Debug, Clone, Error)]
pub enum RecordingWriteError {
    /// This write failed.
    #[error("writing the recording {} failed: {reason}", path.display())]
    Write {
        /// The file.
        path: PathBuf,
        /// The writer's error with its OS cause (`File too large`, `No
        /// space left on device`, …).
        reason: String,
    },
    /// An earlier write failed; nothing was written.
    #[error("the recording failed earlier ({0}); nothing more is written")]
    Failed(String),
    /// A message for a topic this recording has no channel for (a
    /// described model has no `/scene/cone`).
    #[error("the recording has no channel {0}")]
    NoChannel(&'static str),
}

/// The channel id of a topic that has no channel.
const NO_CHANNEL: u16 = u16::MAX;

/// An mcap error with its cause: the crate's I/O error says only "I/O
/// error from writing", the OS error is its source.
fn describe(error: &mcap::McapError) -> String {
    // An I/O error is told by its OS cause alone: mcap's own wording ("I/O
    // error from writing, or reading a compression stream") adds nothing
    // and pushed the cause past the end of the recorder's error event.
    if let mcap::McapError::Io(cause) = error {
        return cause.to_string();
    }
    match std::error::Error::source(error) {
        Some(cause) => format!("{error}: {cause}"),
        None => error.to_string(),
    }
}

/// Counts kept while writing, for the final summary.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct WriteCounts {
    /// Messages written, per topic (indexed by [`Topic::index`]).
    pub messages: [u64; Topic::ALL.len()],
    /// Bytes of message payload written (before compression).
    pub payload_bytes: u64,
    /// Chunk flushes triggered by the flush interval or an explicit flush.
    pub flushes: u64,
}

/// The MCAP file of a run, open for writing.
pub struct RecordingWriter {
    /// `None` once a write failed (see [`RecordingWriteError`]).
    mcap: Option<mcap::Writer<FileThread>>,
    /// The first failure, for every later call.
    failure: Option<String>,
    /// Channel ids, once registered (with the first message).
    channel_ids: Option<[u16; Topic::ALL.len()]>,
    /// The schema text of each topic (`None`: no channel for it).
    schemas: [Option<std::borrow::Cow<'static, str>>; Topic::ALL.len()],
    flush_interval: Duration,
    last_flush: Instant,
    counts: WriteCounts,
    /// How often the receive thread waited for the file writer thread.
    stalls: Arc<WriterStalls>,
    /// The file thread's switch: while `true`, a flush waits until the
    /// bytes are in the file.
    synchronous: Arc<AtomicBool>,
    path: PathBuf,
}

impl RecordingWriter {
    /// Creates (or truncates) `path`, writes the header and flushes it, so
    /// that an unwritable path fails here, at start. The channels and their
    /// schemas follow with the first message (see the module docs).
    pub fn create(path: &Path, settings: WriterSettings) -> Result<Self, RecordingOpenError> {
        settings.validate()?;
        let file = File::create(path).map_err(|source| RecordingOpenError::Create {
            path: path.to_path_buf(),
            source,
        })?;
        let start_error = |reason| RecordingOpenError::Start {
            path: path.to_path_buf(),
            reason,
        };
        let options = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            .compression_level(settings.zstd_level)
            // Compress on this thread: the machine is small and a chunk per
            // second is little work.
            .compression_threads(0)
            .chunk_size(Some(settings.chunk_size_bytes))
            // Buffered chunks: a chunk reaches the file only whole.
            .disable_seeking(true)
            .profile("")
            .library(concat!("minmax-mpc-recorder-", env!("CARGO_PKG_VERSION")));
        let file_thread = FileThread::spawn(file, QUEUE_DEPTH)
            .map_err(|e| start_error(format!("cannot start the recording's writer thread: {e}")))?;
        let stalls = file_thread.stalls();
        // The header's flush waits for the thread: an unwritable file fails
        // here, at start; later flushes only hand the bytes over.
        let synchronous = file_thread.synchronous();
        synchronous.store(true, Ordering::Relaxed);
        let mut mcap = mcap::Writer::with_options(file_thread, options)
            .map_err(|e| start_error(describe(&e)))?;
        // No chunk is open yet, so this writes the header out without
        // creating an (empty) chunk.
        if let Err(error) = mcap.flush() {
            // Dropping the mcap writer would try to finish the file (and
            // may panic on a writer it left half-built); the file is
            // unusable anyway, so it is closed without that.
            std::mem::forget(mcap);
            return Err(start_error(describe(&error)));
        }
        synchronous.store(false, Ordering::Relaxed);
        Ok(Self {
            stalls,
            synchronous,
            mcap: Some(mcap),
            failure: None,
            channel_ids: None,
            schemas: Topic::ALL.map(|topic| Some(std::borrow::Cow::Borrowed(topic.schema()))),
            flush_interval: settings.flush_interval(),
            last_flush: Instant::now(),
            counts: WriteCounts::default(),
            path: path.to_path_buf(),
        })
    }

    /// The output path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Sets the channels of a described model before the first message:
    /// `schemas` replace the shipped (unicycle) schemas of their topics, and
    /// the `omitted` topics get no channel. Has no effect once a message
    /// was written (the channels are registered with it).
    pub fn use_schemas(&mut self, schemas: &[(Topic, String)], omitted: &[Topic]) {
        if self.channel_ids.is_some() {
            return;
        }
        for (topic, text) in schemas {
            self.schemas[topic.index()] = Some(std::borrow::Cow::Owned(text.clone()));
        }
        for topic in omitted {
            self.schemas[topic.index()] = None;
        }
    }

    /// Registers every channel with its schema (in the chunk that the
    /// first message opens), so each one is in the file even if no message
    /// ever arrives on it.
    fn channel_ids(&mut self) -> Result<[u16; Topic::ALL.len()], RecordingWriteError> {
        if let Some(ids) = self.channel_ids {
            return Ok(ids);
        }
        let schemas = std::mem::replace(&mut self.schemas, Topic::ALL.map(|_| None));
        let ids = self.attempt(|mcap| {
            let mut ids = [NO_CHANNEL; Topic::ALL.len()];
            let no_metadata = BTreeMap::new();
            for topic in Topic::ALL {
                let Some(schema) = &schemas[topic.index()] else {
                    continue;
                };
                let schema_id =
                    mcap.add_schema(topic.schema_name(), SCHEMA_ENCODING, schema.as_bytes())?;
                ids[topic.index()] =
                    mcap.add_channel(schema_id, topic.name(), MESSAGE_ENCODING, &no_metadata)?;
            }
            Ok(ids)
        })?;
        self.channel_ids = Some(ids);
        Ok(ids)
    }

    /// Runs one call of the mcap writer; its first error makes the writer
    /// final (see [`RecordingWriteError`]).
    fn attempt<T>(
        &mut self,
        call: impl FnOnce(&mut mcap::Writer<FileThread>) -> mcap::McapResult<T>,
    ) -> Result<T, RecordingWriteError> {
        let Some(mcap) = self.mcap.as_mut() else {
            return Err(RecordingWriteError::Failed(
                self.failure.clone().unwrap_or_default(),
            ));
        };
        call(mcap).map_err(|error| {
            let reason = describe(&error);
            // Never drop it: its `Drop` would try to finish the file,
            // writing after a torn record, and panics on a writer its
            // failed call left without an inner writer.
            if let Some(mcap) = self.mcap.take() {
                std::mem::forget(mcap);
            }
            self.failure = Some(reason.clone());
            RecordingWriteError::Write {
                path: self.path.clone(),
                reason,
            }
        })
    }

    /// The first write failure, if one happened.
    pub fn failure(&self) -> Option<&str> {
        self.failure.as_deref()
    }

    /// Whether any message has been written.
    pub fn has_messages(&self) -> bool {
        self.channel_ids.is_some()
    }

    /// Appends one message. `sequence` is the sample's own sequence number
    /// (truncated to MCAP's 32 bits); `log_time_ns` and `publish_time_ns`
    /// are Unix ns (see [`crate::recording`] for what each carries).
    pub fn write(
        &mut self,
        topic: Topic,
        sequence: u64,
        log_time_ns: u64,
        publish_time_ns: u64,
        data: &[u8],
    ) -> Result<(), RecordingWriteError> {
        let channel_id = self.channel_ids()?[topic.index()];
        if channel_id == NO_CHANNEL {
            return Err(RecordingWriteError::NoChannel(topic.name()));
        }
        let header = MessageHeader {
            channel_id,
            // MCAP sequence numbers are 32 bits; `verify` compares them
            // modulo 2³², so a run longer than 2³² samples still checks.
            sequence: sequence as u32,
            log_time: log_time_ns,
            publish_time: publish_time_ns,
        };
        self.attempt(|mcap| mcap.write_to_known_channel(&header, data))?;
        self.counts.messages[topic.index()] += 1;
        self.counts.payload_bytes += data.len() as u64;
        Ok(())
    }

    /// Writes a metadata record (closes the current chunk first).
    pub fn write_metadata(
        &mut self,
        name: &str,
        entries: BTreeMap<String, String>,
    ) -> Result<(), RecordingWriteError> {
        let metadata = mcap::records::Metadata {
            name: name.to_owned(),
            metadata: entries,
        };
        self.attempt(|mcap| mcap.write_metadata(&metadata))
    }

    /// Writes an attachment (closes the current chunk first).
    pub fn attach(
        &mut self,
        name: &str,
        media_type: &str,
        time_ns: u64,
        data: &[u8],
    ) -> Result<(), RecordingWriteError> {
        let attachment = mcap::Attachment {
            log_time: time_ns,
            create_time: time_ns,
            name: name.to_owned(),
            media_type: media_type.to_owned(),
            data: std::borrow::Cow::Borrowed(data),
        };
        self.attempt(|mcap| mcap.attach(&attachment))
    }

    /// Closes the current chunk (if one is open: a flush with nothing new
    /// writes no chunk) and writes everything buffered to the file.
    pub fn flush(&mut self, now: Instant) -> Result<(), RecordingWriteError> {
        self.attempt(|mcap| mcap.flush())?;
        self.last_flush = now;
        self.counts.flushes += 1;
        Ok(())
    }

    /// Like [`Self::flush`], then waits until the writer thread has put
    /// every byte into the file (a plain flush only hands them over): what
    /// a caller needs that reads the file next, or that must know the
    /// bytes survive a SIGKILL of this process.
    pub fn flush_and_wait(&mut self, now: Instant) -> Result<(), RecordingWriteError> {
        self.synchronous.store(true, Ordering::Relaxed);
        let flushed = self.flush(now);
        self.synchronous.store(false, Ordering::Relaxed);
        flushed
    }

    /// Flushes if `flush_interval` has passed since the last flush; returns
    /// whether it did.
    pub fn flush_if_due(&mut self, now: Instant) -> Result<bool, RecordingWriteError> {
        if now.saturating_duration_since(self.last_flush) >= self.flush_interval {
            self.flush(now)?;
            return Ok(true);
        }
        Ok(false)
    }

    /// How long until the next flush is due (zero if it is overdue): the
    /// longest the subscription loop may sleep.
    pub fn time_until_flush(&self, now: Instant) -> Duration {
        self.flush_interval
            .saturating_sub(now.saturating_duration_since(self.last_flush))
    }

    /// The counts so far.
    pub fn counts(&self) -> &WriteCounts {
        &self.counts
    }

    /// How often, and for how long in total, a flush waited because the
    /// file writer thread was [`QUEUE_DEPTH`] buffers behind.
    pub fn stalls(&self) -> (u64, Duration) {
        (self.stalls.count(), self.stalls.waited())
    }

    /// Writes the summary section and footer and closes the file.
    pub fn finish(mut self) -> Result<WriteCounts, RecordingWriteError> {
        self.attempt(|mcap| mcap.finish().map(drop))?;
        // `finish` wrote the footer into the writer thread's buffer; wait
        // until the thread has written everything and surface its error
        // instead of losing it in a drop.
        if let Some(mcap) = self.mcap.take() {
            mcap.into_inner().close().map_err(|error| {
                let reason = describe(&mcap::McapError::from(error));
                RecordingWriteError::Write {
                    path: self.path.clone(),
                    reason,
                }
            })?;
        }
        Ok(std::mem::take(&mut self.counts))
    }
}
