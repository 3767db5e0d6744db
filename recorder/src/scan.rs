//! One linear pass over an MCAP file: what `recorder inspect` shows and
//! what `recorder verify` checks.
//!
//! The pass uses the mcap crate's sans-io reader with every CRC check on
//! (chunk, data section, summary section; attachments are checked when
//! parsed) and without requiring the end magic, so a truncated file — a
//! recorder killed with SIGKILL — is read up to its last whole record and
//! reported as incomplete rather than rejected outright.
//!
//! Per channel it keeps the message count, the first and last sequence
//! numbers and times, and every ordering problem: a sequence number that
//! skips ahead (gap), repeats (duplicate) or goes back, and a `log_time` or
//! (for sampled channels) `publish_time` that decreases.

use crate::topics::Topic;
use mcap::records::Record;
use mcap::sans_io::linear_reader::{LinearReadEvent, LinearReader, LinearReaderOptions};
use std::collections::BTreeMap;
use std::path::Path;
use thiserror::Error;

/// The file could not be read at all.
///
/// The OS error is part of the message and deliberately not a `source`:
/// `anyhow` would print it a second time as the cause.
#[derive(Debug, Error)]
#[error("cannot read {}: {reason}", path.display())]
pub struct ScanOpenError {
    /// The file.
    pub path: std::path::PathBuf,
    /// Why.
    pub reason: std::io::Error,
}

/// The longest record the reader accepts, bytes. Records inside a chunk
/// are limited by their decompressed size, not the file's: a truncated
/// file of 25 kB holds a chunk whose 50 kB JSON Schema record is whole
/// (a limit of the file size refused it and read 0 messages). Nothing the
/// recorder writes comes near this; it only bounds what a corrupt length
/// field can make the reader allocate.
pub const RECORD_LENGTH_LIMIT: usize = 256 * 1024 * 1024;

/// An ordering problem on one channel.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum OrderIssue {
    /// Sequence numbers `expected..got` are missing.
    Gap {
        /// The next expected sequence number.
        expected: u32,
        /// The one found.
        got: u32,
    },
    /// The same sequence number twice in a row.
    Duplicate(u32),
    /// A sequence number lower than the previous one.
    Backwards {
        /// The previous one.
        previous: u32,
        /// The one found.
        got: u32,
    },
    /// `log_time` decreased.
    LogTimeBackwards {
        /// Sequence number of the message.
        sequence: u32,
    },
    /// `publish_time` decreased on a sampled channel.
    PublishTimeBackwards {
        /// Sequence number of the message.
        sequence: u32,
    },
}

impl std::fmt::Display for OrderIssue {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            OrderIssue::Gap { expected, got } => {
                write!(f, "gap: sequence {expected}..{got} missing")
            }
            OrderIssue::Duplicate(seq) => write!(f, "duplicate sequence {seq}"),
            OrderIssue::Backwards { previous, got } => {
                write!(f, "sequence went back from {previous} to {got}")
            }
            OrderIssue::LogTimeBackwards { sequence } => {
                write!(f, "log_time decreased at sequence {sequence}")
            }
            OrderIssue::PublishTimeBackwards { sequence } => {
                write!(f, "publish_time decreased at sequence {sequence}")
            }
        }
    }
}

/// A break in a channel's sequence numbers (gap, duplicate, going back),
/// with what `verify` needs to tell a defect from a documented event.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Discontinuity {
    /// The break.
    pub issue: OrderIssue,
    /// `log_time` of the message after the break, ns.
    pub log_time: u64,
    /// `/plant/state` only: the plant's overrun count before and after.
    pub overruns: Option<(u64, u64)>,
}

/// Sequence breaks kept per channel (beyond this the count is still exact
/// in `issue_count`).
pub const MAX_DISCONTINUITIES: usize = 100_000;

/// What the run's own messages say about breaks in sequences: the events
/// and notices `verify` accepts as explanations.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum RunNote {
    /// A peer process appeared (started or restarted): `peer_appeared` on
    /// `/events`, or the recorder's own notice on `/log`.
    PeerAppeared {
        /// Its role (`plant`, `controller`, …).
        role: String,
        /// `log_time` of the note, ns.
        log_time: u64,
    },
    /// The plant missed a sampling instant (`deadline_overrun`).
    Overrun {
        /// `k` the event refers to, if any.
        sequence: Option<u64>,
    },
    /// The plant had no measurement for sample `k` and did not publish it
    /// (`measurement_lost`, e.g. a lost packet from the robot).
    MeasurementLost {
        /// `k` of the sample that was never published.
        sequence: u64,
    },
    /// The controller rejected a sample (`sample_*` and `policy_failed`
    /// events).
    Rejected {
        /// `k` of the rejected sample.
        sequence: u64,
    },
    /// The controller's own count of samples it skipped because a newer
    /// one was waiting (from its `stopping` event).
    ControllerSkipped(u64),
}

/// What one channel holds.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ChannelScan {
    /// Topic name.
    pub topic: String,
    /// Schema name ("" if none).
    pub schema_name: String,
    /// Schema encoding ("" if none).
    pub schema_encoding: String,
    /// Message encoding.
    pub message_encoding: String,
    /// Messages read.
    pub messages: u64,
    /// First and last sequence numbers.
    pub sequence_range: Option<(u32, u32)>,
    /// First and last `log_time`, ns.
    pub log_time_range: Option<(u64, u64)>,
    /// Ordering problems, in file order (at most [`MAX_ISSUES`] kept).
    pub issues: Vec<OrderIssue>,
    /// Ordering problems in total.
    pub issue_count: u64,
    /// Every sequence break (up to [`MAX_DISCONTINUITIES`]).
    pub discontinuities: Vec<Discontinuity>,
    /// Sequence numbers of the messages (`/plant/state` only).
    pub sequences: Vec<u32>,
    last_publish_time: u64,
    last_overruns: Option<u64>,
}

/// Ordering problems kept per channel (the count is always exact).
pub const MAX_ISSUES: usize = 20;

/// Everything one pass found.
#[derive(Debug, Clone, Default)]
pub struct Scan {
    /// File size, bytes.
    pub file_bytes: u64,
    /// Channels by id.
    pub channels: BTreeMap<u16, ChannelScan>,
    /// Metadata records by name.
    pub metadata: BTreeMap<String, BTreeMap<String, String>>,
    /// Attachments: name, media type, size in bytes.
    pub attachments: Vec<(String, String, u64)>,
    /// Chunks, as listed by the summary's chunk indexes (0 for a file
    /// without a summary).
    pub chunks: u64,
    /// The data-end record was read (and its CRC matched).
    pub saw_data_end: bool,
    /// The footer was read (and the summary CRC matched).
    pub saw_footer: bool,
    /// The error that stopped the pass, if any (truncation, bad CRC, …).
    pub error: Option<String>,
    /// The file was cut short: it ends inside a record, or after a whole
    /// record but before the footer (a recorder killed, or out of disk,
    /// before it finished). Everything before the cut was read.
    pub truncated: bool,
    /// Messages on a channel id that was never defined.
    pub unknown_channel_messages: u64,
    /// Message count the summary's statistics record claims, if present.
    pub summary_message_count: Option<u64>,
    /// Chunks, chunk indexes, statistics and schemas as a seeking viewer
    /// sees them.
    pub structure: crate::structure::Structure,
    /// Events and notices that explain sequence breaks.
    pub notes: Vec<RunNote>,
    /// Some state sample carried the LOCKSTEP flag.
    pub lockstep: bool,
}

impl Scan {
    /// Total messages read.
    pub fn messages(&self) -> u64 {
        self.channels.values().map(|c| c.messages).sum()
    }

    /// The file ends with a data-end record, a footer and the end magic.
    pub fn is_complete(&self) -> bool {
        self.saw_data_end && self.saw_footer && self.error.is_none()
    }

    /// `(first, last)` `log_time` over all channels, ns.
    pub fn log_time_range(&self) -> Option<(u64, u64)> {
        let ranges = self.channels.values().filter_map(|c| c.log_time_range);
        ranges.fold(None, |acc, (lo, hi)| match acc {
            None => Some((lo, hi)),
            Some((a, b)) => Some((a.min(lo), b.max(hi))),
        })
    }
}

/// Reads the file at `path` and scans it.
pub fn scan_file(path: &Path) -> Result<Scan, ScanOpenError> {
    let bytes = std::fs::read(path).map_err(|reason| ScanOpenError {
        path: path.to_path_buf(),
        reason,
    })?;
    Ok(scan_bytes(&bytes))
}

/// Scans an MCAP file held in memory.
pub fn scan_bytes(bytes: &[u8]) -> Scan {
    scan_bytes_visiting(bytes, |_, _| {})
}

/// Scans an MCAP file held in memory and shows every record to `visit`
/// first, with the scan so far (so a message's channel is already in
/// [`Scan::channels`]). Readers that need message payloads or attachment
/// data ([`crate::read`]) use this, so there is one pass with one set of
/// CRC checks rather than a second reader.
pub fn scan_bytes_visiting(bytes: &[u8], mut visit: impl FnMut(&Scan, &Record<'_>)) -> Scan {
    let mut scan = Scan {
        file_bytes: bytes.len() as u64,
        ..Scan::default()
    };
    let mut schemas: BTreeMap<u16, (String, String)> = BTreeMap::new();
    let mut reader = LinearReader::new_with_options(
        LinearReaderOptions::default()
            .with_skip_end_magic(true)
            .with_validate_chunk_crcs(true)
            .with_validate_data_section_crc(true)
            .with_validate_summary_section_crc(true)
            .with_record_length_limit(RECORD_LENGTH_LIMIT),
    );
    let mut remaining = bytes;
    while let Some(event) = reader.next_event() {
        let (opcode, data) = match event {
            Err(error) => {
                scan.truncated = matches!(error, mcap::McapError::UnexpectedEof);
                scan.error = Some(match scan.truncated {
                    true => format!("truncated: {error} at byte {}", bytes.len()),
                    false => error.to_string(),
                });
                break;
            }
            Ok(LinearReadEvent::ReadRequest(need)) => {
                let n = need.min(remaining.len());
                reader.insert(n).copy_from_slice(&remaining[..n]);
                reader.notify_read(n);
                remaining = &remaining[n..];
                continue;
            }
            Ok(LinearReadEvent::Record { opcode, data }) => (opcode, data),
        };
        let record = match mcap::parse_record(opcode, data) {
            Ok(record) => record,
            Err(error) => {
                scan.error = Some(error.to_string());
                break;
            }
        };
        visit(&scan, &record);
        on_record(&mut scan, &mut schemas, record);
    }
    if scan.error.is_none() && !scan.saw_footer {
        scan.truncated = true;
        scan.error = Some("truncated: the file ends before the footer".to_string());
    }
    scan.structure = crate::structure::read_structure(bytes);
    scan
}

fn on_record(scan: &mut Scan, schemas: &mut BTreeMap<u16, (String, String)>, record: Record) {
    match record {
        Record::Schema { header, .. } => {
            schemas.insert(header.id, (header.name, header.encoding));
        }
        Record::Channel(channel) => {
            let (schema_name, schema_encoding) =
                schemas.get(&channel.schema_id).cloned().unwrap_or_default();
            scan.channels.entry(channel.id).or_insert(ChannelScan {
                topic: channel.topic,
                schema_name,
                schema_encoding,
                message_encoding: channel.message_encoding,
                ..ChannelScan::default()
            });
        }
        Record::Message { header, data } => match scan.channels.get_mut(&header.channel_id) {
            Some(channel) => {
                let topic = Topic::from_name(&channel.topic);
                let overruns = match topic {
                    Some(Topic::State) => {
                        let fields = serde_json::from_slice::<StateNote>(&data).ok();
                        scan.lockstep |= fields.as_ref().is_some_and(|f| f.lockstep);
                        fields.map(|f| f.overruns)
                    }
                    _ => None,
                };
                on_message(channel, &header, overruns);
                match topic {
                    Some(Topic::Events) => scan.notes.extend(event_note(&data, header.log_time)),
                    Some(Topic::Log) => scan.notes.extend(log_note(&data, header.log_time)),
                    _ => {}
                }
            }
            None => scan.unknown_channel_messages += 1,
        },
        Record::ChunkIndex(_) => scan.chunks += 1,
        Record::Metadata(metadata) => {
            scan.metadata.insert(metadata.name, metadata.metadata);
        }
        Record::Attachment { header, data, .. } => {
            scan.attachments
                .push((header.name, header.media_type, data.len() as u64));
        }
        Record::Statistics(stats) => scan.summary_message_count = Some(stats.message_count),
        Record::DataEnd(_) => scan.saw_data_end = true,
        Record::Footer(_) => scan.saw_footer = true,
        _ => {}
    }
}

/// The fields of `/plant/state` that explain breaks.
#[derive(serde::Deserialize)]
struct StateNote {
    #[serde(default)]
    overruns: u64,
    #[serde(default)]
    lockstep: bool,
}

/// The fields of `/events` that explain breaks.
#[derive(serde::Deserialize)]
struct EventNote {
    #[serde(default)]
    sequence: Option<u64>,
    #[serde(default)]
    source: String,
    #[serde(default)]
    code_name: String,
    #[serde(default)]
    text: String,
}

/// The role in a liveness text "peer <role> (pid N) appeared".
fn appeared_role(text: &str) -> Option<String> {
    let rest = text.split("peer ").nth(1)?;
    if !text.contains(") appeared") {
        return None;
    }
    rest.split_whitespace().next().map(str::to_string)
}

fn event_note(data: &[u8], log_time: u64) -> Option<RunNote> {
    let event: EventNote = serde_json::from_slice(data).ok()?;
    match event.code_name.as_str() {
        "peer_appeared" => Some(RunNote::PeerAppeared {
            role: appeared_role(&event.text)?,
            log_time,
        }),
        "deadline_overrun" => Some(RunNote::Overrun {
            sequence: event.sequence,
        }),
        "measurement_lost" if event.source == "plant" => Some(RunNote::MeasurementLost {
            sequence: event.sequence?,
        }),
        "sample_not_finite"
        | "sample_outside_x"
        | "sample_out_of_order"
        | "sample_repeated"
        | "sample_wrong_dimension"
        | "policy_failed"
            if event.source == "controller" =>
        {
            Some(RunNote::Rejected {
                sequence: event.sequence?,
            })
        }
        "stopping" if event.source == "controller" => {
            let counts = shared::contract::ControllerCounters::from_stopping_text(&event.text)?;
            Some(RunNote::ControllerSkipped(counts.skipped))
        }
        _ => None,
    }
}

/// The fields of `/log` that explain breaks.
#[derive(serde::Deserialize)]
struct LogNote {
    #[serde(default)]
    message: String,
}

fn log_note(data: &[u8], log_time: u64) -> Option<RunNote> {
    let log: LogNote = serde_json::from_slice(data).ok()?;
    // The recorder's own liveness notices are on /log only; an event's
    // /log copy starts with its code name and is counted from /events.
    if log.message.starts_with("peer_appeared") {
        return None;
    }
    Some(RunNote::PeerAppeared {
        role: appeared_role(&log.message)?,
        log_time,
    })
}

fn on_message(
    channel: &mut ChannelScan,
    header: &mcap::records::MessageHeader,
    overruns: Option<u64>,
) {
    let seq = header.sequence;
    let mut issue = None;
    if let (Some((_, last_seq)), Some((_, last_log))) =
        (channel.sequence_range, channel.log_time_range)
    {
        let expected = last_seq.wrapping_add(1);
        if seq == last_seq {
            issue = Some(OrderIssue::Duplicate(seq));
        } else if seq != expected {
            // Compare modulo 2³²: "ahead" means less than half the range.
            issue = Some(if seq.wrapping_sub(expected) < u32::MAX / 2 {
                OrderIssue::Gap { expected, got: seq }
            } else {
                OrderIssue::Backwards {
                    previous: last_seq,
                    got: seq,
                }
            });
        } else if header.log_time < last_log {
            issue = Some(OrderIssue::LogTimeBackwards { sequence: seq });
        } else if is_sampled(&channel.topic) && header.publish_time < channel.last_publish_time {
            issue = Some(OrderIssue::PublishTimeBackwards { sequence: seq });
        }
    }
    if let Some(issue) = issue {
        channel.issue_count += 1;
        let is_break = matches!(
            issue,
            OrderIssue::Gap { .. } | OrderIssue::Duplicate(_) | OrderIssue::Backwards { .. }
        );
        if is_break && channel.discontinuities.len() < MAX_DISCONTINUITIES {
            channel.discontinuities.push(Discontinuity {
                issue: issue.clone(),
                log_time: header.log_time,
                overruns: channel.last_overruns.zip(overruns),
            });
        }
        if channel.issues.len() < MAX_ISSUES {
            channel.issues.push(issue);
        }
    }
    if overruns.is_some() {
        channel.last_overruns = overruns;
        channel.sequences.push(seq);
    }
    channel.messages += 1;
    channel.sequence_range = Some(match channel.sequence_range {
        None => (seq, seq),
        Some((first, _)) => (first, seq),
    });
    channel.log_time_range = Some(match channel.log_time_range {
        None => (header.log_time, header.log_time),
        Some((first, last)) => (first, last.max(header.log_time)),
    });
    channel.last_publish_time = channel.last_publish_time.max(header.publish_time);
}

/// Channels whose publish time is the plant's `t_k` and must not decrease.
fn is_sampled(topic: &str) -> bool {
    matches!(
        Topic::from_name(topic),
        Some(
            Topic::State
                | Topic::Command
                | Topic::Diagnostics
                | Topic::GroundTruth
                | Topic::Transform
                | Topic::Cone
                | Topic::Prediction
        )
    )
}
