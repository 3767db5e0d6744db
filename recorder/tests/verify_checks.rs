//! `recorder verify` catches what makes a valid file unviewable (empty
//! chunks, chunk times that are not their messages', 1970 starts, schemas
//! Foxglove rejects), and tells sequence breaks that the run's events
//! explain (overruns, skipped samples, restarts) from those they do not.
//! Each check runs on a crafted file with the defect and fails it.

mod common;

use common::{command, diagnostics, ground_truth, state, temp_path};
use recorder::recording::{RecorderClock, Recording};
use recorder::scan::scan_file;
use recorder::verify::{verify, Verdict};
use recorder::writer::{RecordingWriter, WriterSettings};
use shared::contract::{state_flags, Event, EventCode, EventLevel, EventSource};
use shared::scenario::ClockMode;
use shared::unicycle::UnicycleParams;
use std::collections::BTreeMap;
use std::path::Path;
use std::time::Instant;

const DELTA: f64 = 0.01;
const T0: u64 = 1_700_000_000_000_000_000;
const STATE_SCHEMA: &str = r#"{"type":"object","properties":{"x":{"type":"number"}}}"#;

fn verdict(path: &Path) -> Verdict {
    verify(&scan_file(path).expect("scan"))
}

fn has(verdict: &Verdict, needle: &str) -> bool {
    verdict.problems.iter().any(|p| p.contains(needle))
}

/// A file written with the mcap crate directly: one channel with `schema`,
/// `messages` as `(log_time, sequence)`, optionally a flush (a chunk
/// boundary) right after the channel is added.
fn craft(path: &Path, schema: &str, messages: &[(u64, u32)], flush_first: bool) {
    let file = std::io::BufWriter::new(std::fs::File::create(path).expect("create"));
    let mut writer = mcap::WriteOptions::new()
        .compression(None)
        .disable_seeking(true)
        .create(file)
        .expect("writer");
    let schema_id = writer
        .add_schema("test.State", "jsonschema", schema.as_bytes())
        .expect("schema");
    let channel = writer
        .add_channel(schema_id, "/plant/state", "json", &BTreeMap::new())
        .expect("channel");
    if flush_first {
        writer.flush().expect("flush");
    }
    for &(log_time, sequence) in messages {
        let header = mcap::records::MessageHeader {
            channel_id: channel,
            sequence,
            log_time,
            publish_time: log_time,
        };
        writer
            .write_to_known_channel(&header, br#"{"x":1.0}"#)
            .expect("write");
    }
    writer.finish().expect("finish");
}

#[test]
fn a_chunk_without_messages_fails_and_the_same_file_without_it_passes() {
    let path = temp_path("empty_chunk");
    let messages = [(T0, 0), (T0 + 10, 1)];
    craft(&path, STATE_SCHEMA, &messages, true);
    let bad = verdict(&path);
    assert!(has(&bad, "holds no messages"), "{:?}", bad.problems);
    craft(&path, STATE_SCHEMA, &messages, false);
    let good = verdict(&path);
    assert!(good.passed(), "{:?}", good.problems);
}

#[test]
fn a_chunk_that_starts_in_1970_fails() {
    let path = temp_path("chunk_1970");
    craft(&path, STATE_SCHEMA, &[(0, 0), (10, 1)], false);
    let verdict = verdict(&path);
    assert!(
        has(&verdict, "before the year 2000"),
        "{:?}",
        verdict.problems
    );
}

#[test]
fn a_chunk_whose_header_times_are_not_its_messages_fails() {
    let path = temp_path("chunk_times");
    craft(&path, STATE_SCHEMA, &[(T0, 0), (T0 + 10, 1)], false);
    // Rewrite the chunk header's message_start_time: magic (8), header
    // record (op 1 + length 8 + body), then the chunk: op 1 + length 8,
    // then message_start_time.
    let mut bytes = std::fs::read(&path).expect("read");
    let header_len = u64::from_le_bytes(bytes[9..17].try_into().expect("8 bytes")) as usize;
    let chunk = 8 + 9 + header_len;
    assert_eq!(bytes[chunk], 0x06, "a chunk record follows the header");
    bytes[chunk + 9..chunk + 17].copy_from_slice(&(T0 - 5_000).to_le_bytes());
    std::fs::write(&path, &bytes).expect("write");
    let verdict = verdict(&path);
    assert!(
        has(&verdict, "chunk 0: header says messages from"),
        "{:?}",
        verdict.problems
    );
    assert!(
        has(&verdict, "chunk index 0 says"),
        "{:?}",
        verdict.problems
    );
}

#[test]
fn schemas_foxglove_rejects_fail_union_types_and_arrays_of_arrays() {
    let path = temp_path("bad_schemas");
    let union = r#"{"type":"object","properties":{"d":{"type":["number","null"]}}}"#;
    craft(&path, union, &[(T0, 0)], false);
    let verdict_union = verdict(&path);
    assert!(
        has(&verdict_union, "d: unsupported type"),
        "{:?}",
        verdict_union.problems
    );
    let nested = r#"{"type":"object","properties":{"lambda":{"type":"array","items":{"type":"array","items":{"type":"number"}}}}}"#;
    craft(&path, nested, &[(T0, 0)], false);
    let verdict_nested = verdict(&path);
    assert!(
        has(&verdict_nested, "lambda: an array of arrays"),
        "{:?}",
        verdict_nested.problems
    );
}

#[test]
fn our_own_recordings_pass_every_structural_check() {
    for mode in [ClockMode::Realtime, ClockMode::Lockstep] {
        let path = temp_path(&format!("own_{mode:?}"));
        let mut recording = start(&path, mode);
        recording
            .log(
                recorder::foxglove::LogLevel::Info,
                "before the first sample",
            )
            .expect("log");
        for k in 0..30 {
            interval(&mut recording, k, mode, 0, true);
        }
        recording.finish().expect("finish");
        let scan = scan_file(&path).expect("scan");
        let verdict = verify(&scan);
        assert!(verdict.passed(), "{mode:?}: {:?}", verdict.problems);
        assert!(!scan.structure.chunks.is_empty());
        // The file starts with the first sample, /tf before /scene/static.
        let (first, last) = scan.structure.log_time_range.expect("messages");
        let state = scan
            .channels
            .values()
            .find(|c| c.topic == "/plant/state")
            .expect("state");
        assert_eq!(state.log_time_range.expect("state").0, first, "{mode:?}");
        if mode == ClockMode::Lockstep {
            // 29 δ of plant time, however fast the loop above ran.
            assert_eq!(last - first, 290_000_000, "{mode:?}");
        }
    }
}

fn start(path: &Path, mode: ClockMode) -> Recording {
    let writer = RecordingWriter::create(path, WriterSettings::DEFAULT).expect("create");
    Recording::start(
        writer,
        UnicycleParams::default(),
        RecorderClock::new(),
        mode,
    )
    .expect("start")
}

/// Records sample `k` with `overruns`, and (if `answered`) its command and
/// diagnostics. Commands count the answered samples.
fn interval(recording: &mut Recording, k: u64, mode: ClockMode, overruns: u64, answered: bool) {
    let mut sample = state(k, DELTA);
    sample.overruns = overruns;
    if mode == ClockMode::Lockstep {
        sample.flags |= state_flags::LOCKSTEP;
    }
    recording.on_state(&sample, Instant::now()).expect("state");
    recording
        .on_ground_truth(&ground_truth(k, DELTA), Instant::now())
        .expect("truth");
    if answered {
        recording
            .on_diagnostics(&diagnostics(k, DELTA), Instant::now())
            .expect("diagnostics");
    }
}

fn appeared(role: &str) -> Event {
    Event::new(
        EventSource::Controller,
        EventLevel::Info,
        EventCode::PeerAppeared,
        f64::NAN,
        u64::MAX,
        &format!("peer {role} (pid 4242) appeared"),
    )
}

#[test]
fn samples_the_controller_skipped_pass_in_realtime_and_fail_in_lockstep() {
    for mode in [ClockMode::Realtime, ClockMode::Lockstep] {
        let path = temp_path(&format!("skipped_{mode:?}"));
        let mut recording = start(&path, mode);
        for k in 0..20 {
            // 7, 8, 9 superseded: the controller answered 10 next.
            interval(&mut recording, k, mode, 0, !(7..10).contains(&k));
        }
        recording.finish().expect("finish");
        let verdict = verdict(&path);
        match mode {
            ClockMode::Realtime => {
                assert!(verdict.passed(), "{:?}", verdict.problems);
                assert!(
                    verdict.explained.iter().any(|e| e.contains("superseded")),
                    "{:?}",
                    verdict.explained
                );
            }
            ClockMode::Lockstep => {
                assert!(
                    has(&verdict, "gap: sequence 7..10 missing"),
                    "{:?}",
                    verdict.problems
                )
            }
        }
    }
}

#[test]
fn a_plant_gap_passes_with_its_overruns_and_fails_without() {
    for overran in [true, false] {
        let path = temp_path(&format!("plant_gap_{overran}"));
        let mut recording = start(&path, ClockMode::Realtime);
        for k in (0..10).chain(14..20) {
            let overruns = if overran && k >= 14 { 4 } else { 0 };
            interval(&mut recording, k, ClockMode::Realtime, overruns, true);
        }
        recording.finish().expect("finish");
        let verdict = verdict(&path);
        if overran {
            assert!(verdict.passed(), "{:?}", verdict.problems);
        } else {
            assert!(
                has(&verdict, "/plant/state: gap: sequence 10..14"),
                "{:?}",
                verdict.problems
            );
            // The controller's gap follows the plant's: not explained either.
            assert!(
                has(&verdict, "/controller/diagnostics: gap"),
                "{:?}",
                verdict.problems
            );
        }
    }
}

/// A robot driver that lost the measurements of samples 10..13 publishes
/// `measurement_lost` for each and never publishes those samples; the
/// controller warns `sample_gap` for the jump 9 → 14. Explained only when
/// every missing sample has its event.
#[test]
fn a_plant_gap_passes_with_a_measurement_lost_event_per_sample_and_fails_without() {
    for lost_events in [10..14, 10..13] {
        let path = temp_path(&format!("lost_{}", lost_events.end));
        let mut recording = start(&path, ClockMode::Realtime);
        for k in 0..10 {
            interval(&mut recording, k, ClockMode::Realtime, 0, true);
        }
        for k in lost_events.clone() {
            let lost = Event::new(
                EventSource::Plant,
                EventLevel::Warn,
                EventCode::MeasurementLost,
                k as f64 * DELTA,
                k,
                &format!("no measurement for sample {k}: packet lost"),
            );
            recording.on_event(&lost, Instant::now()).expect("event");
        }
        let gap = Event::new(
            EventSource::Controller,
            EventLevel::Warn,
            EventCode::SampleGap,
            14.0 * DELTA,
            14,
            "sample_gap: sequence jumped from 9 to 14",
        );
        recording.on_event(&gap, Instant::now()).expect("event");
        for k in 14..20 {
            interval(&mut recording, k, ClockMode::Realtime, 0, true);
        }
        recording.finish().expect("finish");
        let verdict = verdict(&path);
        if lost_events.end == 14 {
            assert!(verdict.passed(), "{:?}", verdict.problems);
            assert!(
                verdict
                    .explained
                    .iter()
                    .any(|e| e.contains("/plant/state") && e.contains("measurement_lost")),
                "{:?}",
                verdict.explained
            );
            assert!(
                verdict
                    .explained
                    .iter()
                    .any(|e| e.contains("/controller/diagnostics")),
                "{:?}",
                verdict.explained
            );
        } else {
            // Sample 13 has no event: the gap is a defect.
            assert!(
                has(&verdict, "/plant/state: gap: sequence 10..14"),
                "{:?}",
                verdict.problems
            );
        }
    }
}

#[test]
fn a_restart_passes_with_its_peer_appeared_event_and_fails_without() {
    for announced in [true, false] {
        let path = temp_path(&format!("restart_{announced}"));
        let mut recording = start(&path, ClockMode::Realtime);
        for k in 0..15 {
            interval(&mut recording, k, ClockMode::Realtime, 0, true);
        }
        if announced {
            recording
                .on_event(&appeared("plant"), Instant::now())
                .expect("event");
        }
        // The restarted plant counts from 0 again.
        for k in 0..10 {
            interval(&mut recording, k, ClockMode::Realtime, 0, true);
        }
        recording.finish().expect("finish");
        let verdict = verdict(&path);
        if announced {
            assert!(verdict.passed(), "{:?}", verdict.problems);
            assert!(
                verdict
                    .explained
                    .iter()
                    .any(|e| e.contains("peer_appeared of the plant")),
                "{:?}",
                verdict.explained
            );
        } else {
            assert!(
                has(&verdict, "sequence went back from 14 to 0"),
                "{:?}",
                verdict.problems
            );
        }
    }
}

#[test]
fn a_controller_restart_is_explained_only_by_the_controller_appearing() {
    for role in ["controller", "recorder"] {
        let path = temp_path(&format!("controller_restart_{role}"));
        let mut recording = start(&path, ClockMode::Realtime);
        for k in 0..10 {
            recording
                .on_state(&state(k, DELTA), Instant::now())
                .expect("state");
            recording
                .on_command(&command(k), Instant::now())
                .expect("command");
        }
        recording
            .on_event(&appeared(role), Instant::now())
            .expect("event");
        // A new controller: its command count starts again.
        for k in 10..15 {
            recording
                .on_state(&state(k, DELTA), Instant::now())
                .expect("state");
            recording
                .on_command(&command(k - 10), Instant::now())
                .expect("command");
        }
        recording.finish().expect("finish");
        let verdict = verdict(&path);
        assert_eq!(
            verdict.passed(),
            role == "controller",
            "{role}: {:?}",
            verdict.problems
        );
    }
}

#[test]
fn more_superseded_samples_than_the_controller_says_it_skipped_fail() {
    for reported in [3, 2] {
        let path = temp_path(&format!("skipped_count_{reported}"));
        let mut recording = start(&path, ClockMode::Realtime);
        for k in 0..20 {
            interval(
                &mut recording,
                k,
                ClockMode::Realtime,
                0,
                !(7..10).contains(&k),
            );
        }
        let stopping = Event::new(
            EventSource::Controller,
            EventLevel::Info,
            EventCode::Stopping,
            f64::NAN,
            u64::MAX,
            &format!("controller stopping: 17 decided, 0 rejected, {reported} skipped"),
        );
        recording
            .on_event(&stopping, Instant::now())
            .expect("event");
        recording.finish().expect("finish");
        let verdict = verdict(&path);
        assert_eq!(
            verdict.passed(),
            reported == 3,
            "{reported}: {:?}",
            verdict.problems
        );
        if reported == 2 {
            assert!(
                has(&verdict, "the controller says it skipped 2 samples, 3"),
                "{:?}",
                verdict.problems
            );
        }
    }
}
