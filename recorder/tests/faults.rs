//! What happens when things go wrong: the recorder is killed, a peer sends
//! a bad sample, the file is corrupted or has gaps, the path is unwritable.

mod common;

use common::{feed, start, state, temp_path, validate_with_python};
use mcap::read::Options;
use mcap::MessageStream;
use recorder::scan::{scan_bytes, scan_file, OrderIssue};
use recorder::topics::Topic;
use recorder::verify::verify;
use recorder::writer::{RecordingOpenError, RecordingWriter, WriterSettings};
use std::time::{Duration, Instant};

const DELTA: f64 = 0.02;

fn state_sequences_readable(bytes: &[u8]) -> Vec<u32> {
    let mut sequences = Vec::new();
    let stream = MessageStream::new_with_options(bytes, Options::IgnoreEndMagic.into())
        .expect("starts like an MCAP");
    for message in stream {
        match message {
            Ok(m) if m.channel.topic == Topic::State.name() => sequences.push(m.sequence),
            Ok(_) => {}
            Err(_) => break,
        }
    }
    sequences
}

#[test]
fn a_killed_recorder_leaves_a_file_readable_up_to_the_last_flush() {
    let path = temp_path("killed");
    let mut recording = start(&path, WriterSettings::DEFAULT);
    feed(&mut recording, 120, DELTA);
    recording
        .writer_mut()
        .flush_and_wait(Instant::now())
        .expect("flush");
    let flushed_bytes = std::fs::metadata(&path).expect("meta").len();
    for k in 120..150 {
        recording
            .on_state(&state(k, DELTA), Instant::now())
            .expect("state");
    }
    // What SIGKILL does: no destructor, no finish, buffers lost.
    std::mem::forget(recording);
    let bytes = std::fs::read(&path).expect("read");
    assert_eq!(
        bytes.len() as u64,
        flushed_bytes,
        "nothing after the flush reached the file"
    );
    assert_eq!(
        state_sequences_readable(&bytes),
        (0..120).collect::<Vec<_>>()
    );
    let scan = scan_bytes(&bytes);
    assert!(!scan.is_complete());
    assert_eq!(
        scan.channels
            .values()
            .find(|c| c.topic == "/plant/state")
            .map(|c| c.messages),
        Some(120)
    );
    assert!(!verify(&scan).passed());
    // A torn last write (killed while a chunk was being written) still
    // reads up to the chunk before it.
    let torn = &bytes[..bytes.len() - 7];
    assert!(state_sequences_readable(torn).len() <= 120);
    assert!(!scan_bytes(torn).is_complete());
}

#[test]
fn a_flush_is_due_exactly_when_the_interval_has_passed() {
    let path = temp_path("flush_due");
    let settings = WriterSettings {
        flush_interval_s: 0.5,
        ..WriterSettings::DEFAULT
    };
    let mut writer = RecordingWriter::create(&path, settings).expect("create");
    let start = Instant::now();
    writer.flush(start).expect("flush");
    assert_eq!(writer.time_until_flush(start), Duration::from_millis(500));
    assert!(!writer
        .flush_if_due(start + Duration::from_millis(499))
        .expect("io"));
    assert!(writer
        .flush_if_due(start + Duration::from_millis(500))
        .expect("io"));
    assert_eq!(
        writer.time_until_flush(start + Duration::from_millis(500)),
        Duration::from_millis(500)
    );
    assert_eq!(writer.counts().flushes, 2);
}

#[test]
fn a_sample_that_fails_to_decode_is_logged_counted_and_the_file_stays_valid() {
    let path = temp_path("rejected");
    let mut recording = start(&path, WriterSettings::DEFAULT);
    for k in 0..10 {
        let mut sample = state(k, DELTA);
        if k == 4 {
            sample.state_dim = 1000;
        }
        recording.on_state(&sample, Instant::now()).expect("state");
    }
    recording.finish().expect("finish");
    let scan = scan_file(&path).expect("scan");
    assert!(scan.is_complete(), "{:?}", scan.error);
    assert_eq!(scan.metadata["recorder_summary"]["state.rejected"], "1");
    assert_eq!(scan.metadata["recorder_summary"]["state.received"], "10");
    let state_channel = scan
        .channels
        .values()
        .find(|c| c.topic == "/plant/state")
        .expect("state");
    assert_eq!(
        state_channel.issues,
        vec![OrderIssue::Gap {
            expected: 4,
            got: 5
        }]
    );
    let bytes = std::fs::read(&path).expect("read");
    let logs: Vec<String> = MessageStream::new(&bytes)
        .expect("stream")
        .filter_map(Result::ok)
        .filter(|m| m.channel.topic == "/log")
        .map(|m| String::from_utf8_lossy(&m.data).into_owned())
        .collect();
    assert!(
        logs.iter()
            .any(|l| l.contains("rejected state sample 4") && l.contains("state_dim = 1000")),
        "{logs:?}"
    );
    let (report, passed) = validate_with_python(&path);
    assert!(passed, "{report}");
}

#[test]
fn a_late_recorder_says_from_which_sample_it_recorded() {
    let path = temp_path("late");
    let mut recording = start(&path, WriterSettings::DEFAULT);
    for k in 40..50 {
        recording
            .on_state(&state(k, DELTA), Instant::now())
            .expect("state");
    }
    recording.finish().expect("finish");
    let bytes = std::fs::read(&path).expect("read");
    let late = MessageStream::new(&bytes)
        .expect("stream")
        .filter_map(Result::ok)
        .filter(|m| m.channel.topic == "/log")
        .any(|m| {
            String::from_utf8_lossy(&m.data).contains("joined late: first state sample k = 40")
        });
    assert!(late);
    assert!(verify(&scan_file(&path).expect("scan")).passed());
}

#[test]
fn verify_reports_gaps_duplicates_and_times_that_go_back() {
    let path = temp_path("ordering");
    let mut writer = RecordingWriter::create(&path, WriterSettings::DEFAULT).expect("create");
    let data = b"{}";
    // Unix times (a chunk starting before 2000 is a problem of its own).
    const T0: u64 = 1_700_000_000_000_000_000;
    for (seq, log, publish) in [
        (0, 10, 0),
        (1, 20, 1),
        (1, 30, 2),
        (4, 40, 3),
        (5, 35, 4),
        (6, 50, 1),
    ] {
        writer
            .write(Topic::State, seq, T0 + log, T0 + publish, data)
            .expect("write");
    }
    writer.finish().expect("finish");
    let scan = scan_file(&path).expect("scan");
    let state = scan
        .channels
        .values()
        .find(|c| c.topic == "/plant/state")
        .expect("state");
    assert_eq!(
        state.issues,
        vec![
            OrderIssue::Duplicate(1),
            OrderIssue::Gap {
                expected: 2,
                got: 4
            },
            OrderIssue::LogTimeBackwards { sequence: 5 },
            OrderIssue::PublishTimeBackwards { sequence: 6 },
        ]
    );
    assert_eq!(verify(&scan).problems.len(), 4);
}

#[test]
fn verify_rejects_a_flipped_byte_through_the_crcs() {
    let path = temp_path("crc");
    let mut recording = start(&path, WriterSettings::DEFAULT);
    feed(&mut recording, 50, DELTA);
    recording.finish().expect("finish");
    let mut bytes = std::fs::read(&path).expect("read");
    assert!(verify(&scan_bytes(&bytes)).passed());
    // A byte in the middle of the data section (inside a compressed chunk).
    let middle = bytes.len() / 2;
    bytes[middle] ^= 0x5a;
    let verdict = verify(&scan_bytes(&bytes));
    assert!(!verdict.passed());
    assert!(
        verdict.problems[0].contains("incomplete or corrupt"),
        "{:?}",
        verdict.problems
    );
}

#[test]
fn an_unwritable_output_path_fails_at_start_naming_the_path() {
    let path = std::path::Path::new("/nonexistent-dir/run.mcap");
    let error = RecordingWriter::create(path, WriterSettings::DEFAULT)
        .err()
        .expect("fails");
    assert!(matches!(error, RecordingOpenError::Create { .. }));
    assert!(
        error.to_string().contains("/nonexistent-dir/run.mcap"),
        "{error}"
    );
    let bad = WriterSettings {
        flush_interval_s: 0.0,
        ..WriterSettings::DEFAULT
    };
    let error = RecordingWriter::create(&temp_path("bad_settings"), bad)
        .err()
        .expect("fails");
    assert!(
        error.to_string().contains("flush-interval-s = 0"),
        "{error}"
    );
}

#[test]
fn the_schema_check_catches_a_foxglove_message_missing_a_required_field() {
    let path = temp_path("invalid_tf");
    let mut writer = RecordingWriter::create(&path, WriterSettings::DEFAULT).expect("create");
    let no_rotation = br#"{"timestamp":{"sec":1,"nsec":0},"parent_frame_id":"world","child_frame_id":"robot","translation":{"x":0,"y":0,"z":0}}"#;
    writer
        .write(Topic::Transform, 0, 1, 1, no_rotation)
        .expect("write");
    writer.finish().expect("finish");
    let (report, passed) = validate_with_python(&path);
    assert!(!passed);
    assert_eq!(report["invalid"][0]["topic"], "/tf");
    assert!(
        report["invalid"][0]["error"]
            .as_str()
            .is_some_and(|e| e.contains("rotation")),
        "{report}"
    );
}

#[test]
fn a_file_that_cannot_be_written_fails_at_start_without_a_panic() {
    // /dev/full: the header write fails with ENOSPC. Was: a panic in the
    // mcap writer's drop ("self.writer should never be None").
    let error = RecordingWriter::create(std::path::Path::new("/dev/full"), WriterSettings::DEFAULT)
        .err()
        .expect("/dev/full cannot hold a recording");
    let text = error.to_string();
    assert!(text.contains("/dev/full"), "{text}");
    assert!(text.contains("No space left on device"), "{text}");
}
