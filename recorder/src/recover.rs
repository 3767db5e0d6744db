//! `recorder recover IN OUT`: a complete, indexed MCAP from a truncated one
//! (what `mcap recover` does).
//!
//! A recorder killed with SIGKILL (or one whose disk filled up) leaves a
//! file that ends after its last whole chunk, perhaps with a torn record
//! after it, and without summary or footer: streaming readers read it, but
//! a seeking viewer (Foxglove) and `recorder verify` refuse it. Recovery
//! reads the input once with the same CRC-checked linear pass as
//! [`crate::scan`] and writes every whole record up to the cut into a new
//! file — schemas and channels (with their ids), messages in file order
//! with their sequence numbers and both times, metadata and attachments —
//! and lets the mcap writer rebuild chunks, message indexes, statistics and
//! the summary. A `recovered` metadata record says where the copy came
//! from and where the input was cut.
//!
//! What cannot be recovered: messages in a chunk the cut tore (a chunk is
//! one compressed block; its CRC cannot be checked and its zstd stream
//! cannot be finished), and the `recorder_summary` record, which the
//! recorder writes only when it finishes.

use crate::scan::{scan_bytes_visiting, ScanOpenError};
use crate::writer::WriterSettings;
use mcap::records::{MessageHeader, Record};
use std::borrow::Cow;
use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use thiserror::Error;

/// Name of the metadata record a recovered file carries.
pub const RECOVERED_METADATA: &str = "recovered";

/// Why a recovery failed.
#[derive(Debug, Error)]
pub enum RecoverError {
    /// The input cannot be read.
    #[error(transparent)]
    Read(#[from] ScanOpenError),
    /// Input and output are the same file.
    #[error("OUT {} is the input file; recover writes a new file", path.display())]
    SameFile {
        /// The path.
        path: PathBuf,
    },
    /// Nothing in the input is an MCAP record.
    #[error("{} is not an MCAP file: {reason}", path.display())]
    NotMcap {
        /// The input.
        path: PathBuf,
        /// The reader's error.
        reason: String,
    },
    /// The output cannot be created.
    #[error("cannot create {}: {reason}", path.display())]
    Create {
        /// The output.
        path: PathBuf,
        /// The OS error.
        reason: std::io::Error,
    },
    /// Writing the output failed.
    #[error("writing {} failed: {reason}", path.display())]
    Write {
        /// The output.
        path: PathBuf,
        /// The writer's error.
        reason: mcap::McapError,
    },
}

/// What a recovery found and wrote.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Recovered {
    /// Input size, bytes.
    pub input_bytes: u64,
    /// The input was already complete (summary and footer).
    pub input_complete: bool,
    /// Why the input pass stopped (`None`: it was complete).
    pub cut: Option<String>,
    /// Messages copied, per topic.
    pub messages: BTreeMap<String, u64>,
    /// Schemas, channels, metadata records and attachments copied.
    pub schemas: u64,
    /// Channels copied.
    pub channels: u64,
    /// Metadata records copied (not counting `recovered`).
    pub metadata: u64,
    /// Attachments copied.
    pub attachments: u64,
}

impl Recovered {
    /// Messages copied in total.
    pub fn total_messages(&self) -> u64 {
        self.messages.values().sum()
    }

    /// The text `recorder recover` prints.
    pub fn report(&self, input: &Path, output: &Path) -> String {
        let state = if self.input_complete {
            "was complete".to_string()
        } else {
            format!(
                "was cut short ({})",
                self.cut.as_deref().unwrap_or("no footer")
            )
        };
        let mut text = format!(
            "recovered {} ({} bytes, {state}) into {}: {} messages on {} channels, {} schemas, {} metadata records, {} attachments; summary and indexes rebuilt\n",
            input.display(),
            self.input_bytes,
            output.display(),
            self.total_messages(),
            self.channels,
            self.schemas,
            self.metadata,
            self.attachments
        );
        for (topic, count) in &self.messages {
            text.push_str(&format!("  {topic:<26} {count:>8} msgs\n"));
        }
        text
    }
}

/// Writes to `output` every whole record of `input`, then a summary, the
/// indexes and the footer.
pub fn recover(input: &Path, output: &Path) -> Result<Recovered, RecoverError> {
    let same = match (input.canonicalize(), output.canonicalize()) {
        (Ok(a), Ok(b)) => a == b,
        _ => false,
    };
    if same {
        return Err(RecoverError::SameFile {
            path: output.to_path_buf(),
        });
    }
    let bytes = std::fs::read(input).map_err(|reason| ScanOpenError {
        path: input.to_path_buf(),
        reason,
    })?;
    let write_error = |reason| RecoverError::Write {
        path: output.to_path_buf(),
        reason,
    };
    let file = File::create(output).map_err(|reason| RecoverError::Create {
        path: output.to_path_buf(),
        reason,
    })?;
    let options = mcap::WriteOptions::new()
        .compression(Some(mcap::Compression::Zstd))
        .chunk_size(Some(WriterSettings::DEFAULT.chunk_size_bytes))
        .profile("")
        .library(concat!(
            "minmax-mpc-recorder-recover-",
            env!("CARGO_PKG_VERSION")
        ));
    let mut writer =
        mcap::Writer::with_options(BufWriter::new(file), options).map_err(write_error)?;
    let mut copy = Copy::default();
    let scan = scan_bytes_visiting(&bytes, |_, record| {
        if copy.error.is_none() {
            if let Err(error) = copy.record(&mut writer, record) {
                copy.error = Some(error);
            }
        }
    });
    if let Some(error) = copy.error.take() {
        return Err(write_error(error));
    }
    let input_complete = scan.is_complete();
    if scan.channels.is_empty() && scan.error.is_some() && copy.found.messages.is_empty() {
        drop(writer);
        let _ = std::fs::remove_file(output);
        return Err(RecoverError::NotMcap {
            path: input.to_path_buf(),
            reason: scan.error.unwrap_or_default(),
        });
    }
    let mut found = copy.found;
    found.input_bytes = bytes.len() as u64;
    found.input_complete = input_complete;
    found.cut = (!input_complete).then(|| scan.error.clone().unwrap_or_default());
    let mut note = BTreeMap::new();
    note.insert("source".to_string(), input.display().to_string());
    note.insert("source_bytes".to_string(), bytes.len().to_string());
    note.insert("source_complete".to_string(), input_complete.to_string());
    if let Some(cut) = &found.cut {
        note.insert("cut".to_string(), cut.clone());
    }
    note.insert("messages".to_string(), found.total_messages().to_string());
    writer
        .write_metadata(&mcap::records::Metadata {
            name: RECOVERED_METADATA.to_string(),
            metadata: note,
        })
        .map_err(write_error)?;
    writer.finish().map_err(write_error)?;
    let mut file = writer.into_inner();
    std::io::Write::flush(&mut file).map_err(|e| write_error(mcap::McapError::from(e)))?;
    Ok(found)
}

/// The copy in progress: ids of the input mapped to the output's.
#[derive(Default)]
struct Copy {
    /// The data-end record was read: what follows is the input's summary
    /// section (its schemas and channels again), which is rebuilt, not
    /// copied.
    data_ended: bool,
    schemas: BTreeMap<u16, u16>,
    channels: BTreeMap<u16, (u16, String)>,
    found: Recovered,
    error: Option<mcap::McapError>,
}

impl Copy {
    fn record<W: std::io::Write + std::io::Seek>(
        &mut self,
        writer: &mut mcap::Writer<W>,
        record: &Record<'_>,
    ) -> Result<(), mcap::McapError> {
        if self.data_ended {
            return Ok(());
        }
        match record {
            Record::DataEnd(_) => self.data_ended = true,
            Record::Schema { header, data } => {
                let id = writer.add_schema(&header.name, &header.encoding, data)?;
                self.schemas.insert(header.id, id);
                self.found.schemas += 1;
            }
            Record::Channel(channel) => {
                // Schema id 0 means "no schema" in MCAP.
                let schema_id = match channel.schema_id {
                    0 => 0,
                    id => self.schemas.get(&id).copied().unwrap_or(0),
                };
                let id = writer.add_channel(
                    schema_id,
                    &channel.topic,
                    &channel.message_encoding,
                    &channel.metadata,
                )?;
                self.channels
                    .insert(channel.id, (id, channel.topic.clone()));
                self.found.channels += 1;
            }
            Record::Message { header, data } => {
                // A message on a channel the input never defined cannot be
                // written (a seeking reader could not decode it); the scan
                // counts it and `verify` reports it.
                if let Some((id, topic)) = self.channels.get(&header.channel_id) {
                    let header = MessageHeader {
                        channel_id: *id,
                        ..*header
                    };
                    writer.write_to_known_channel(&header, data)?;
                    *self.found.messages.entry(topic.clone()).or_default() += 1;
                }
            }
            Record::Metadata(metadata) => {
                writer.write_metadata(metadata)?;
                self.found.metadata += 1;
            }
            Record::Attachment { header, data, .. } => {
                writer.attach(&mcap::Attachment {
                    log_time: header.log_time,
                    create_time: header.create_time,
                    name: header.name.clone(),
                    media_type: header.media_type.clone(),
                    data: Cow::Borrowed(data),
                })?;
                self.found.attachments += 1;
            }
            _ => {}
        }
        Ok(())
    }
}
