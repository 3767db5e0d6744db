//! Realtime reports every sample the recorder drops: a realtime run at
//! 500 Hz whose recorder is SIGSTOPped for 3 s (1500 samples of every
//! topic arrive meanwhile; its subscriber buffers hold 1024) must end with
//! exit 7, `"recorded": false`, and a `samples_dropped` count per topic in
//! the launcher's JSON that equals the number of that topic's samples
//! missing from the file, which also holds one `samples_dropped` event per
//! gap with the same counts (`recorder::drops`). The SIGCONT that resumes
//! the recorder must not end its recording.

mod ipc_support;

use ipc_support::realtime::RealtimeRun;
use ipc_support::*;
use mcap::read::Options;
use mcap::MessageStream;
use std::collections::{BTreeSet, HashMap};
use std::process::Stdio;
use std::time::Duration;

/// Sequence numbers per topic, and the texts of the `samples_dropped`
/// events, of a recording.
fn read_recording(path: &std::path::Path) -> (HashMap<String, Vec<u32>>, Vec<String>) {
    let bytes = std::fs::read(path).expect("read recording");
    let stream = MessageStream::new_with_options(&bytes, Options::IgnoreEndMagic.into())
        .expect("an MCAP file");
    let mut sequences: HashMap<String, Vec<u32>> = HashMap::new();
    let mut drop_events = Vec::new();
    for message in stream.map_while(Result::ok) {
        let topic = message.channel.topic.clone();
        if topic == "/events" {
            let event: serde_json::Value = serde_json::from_slice(&message.data).unwrap();
            if event["code_name"] == "samples_dropped" {
                drop_events.push(event["text"].as_str().unwrap().to_string());
            }
        }
        sequences.entry(topic).or_default().push(message.sequence);
    }
    (sequences, drop_events)
}

/// Sequence numbers missing between the first and the last one.
fn missing(sequences: &[u32]) -> u64 {
    let distinct: BTreeSet<u32> = sequences.iter().copied().collect();
    match (distinct.first(), distinct.last()) {
        (Some(&first), Some(&last)) => u64::from(last - first + 1) - distinct.len() as u64,
        _ => 0,
    }
}

/// The dropped count that the events of `topic` add up to.
fn events_total(events: &[String], topic: &str) -> u64 {
    events
        .iter()
        .filter(|text| text.starts_with(&format!("{topic} samples ")))
        .map(|text| {
            let count = text
                .split(": ")
                .nth(1)
                .and_then(|rest| rest.split(' ').next())
                .and_then(|n| n.parse::<u64>().ok());
            count.unwrap_or_else(|| panic!("no count in {text:?}"))
        })
        .sum()
}

#[test]
fn a_stopped_recorder_in_realtime_reports_exactly_the_samples_missing_from_its_file() {
    let id = run_id("rt-drops");
    let dir = temp_dir(&id);
    let run = RealtimeRun::start(
        &id,
        &dir,
        &["--delta", "0.002", "--t-max", "7"],
        Stdio::inherit(),
    );
    // Let the run go for a while, then stop the recorder for 3 s.
    run.wait_for_sample("rt-drops-watcher", 500);
    let RealtimeRun {
        launcher,
        mut plant,
        ..
    } = run;
    let recorder = launcher_child(launcher.id(), "recorder");
    signal(recorder, "STOP");
    std::thread::sleep(Duration::from_secs(3));
    signal(recorder, "CONT");
    assert_eq!(wait_exit(&mut plant, Duration::from_secs(60)), 3);
    let output = launcher.wait_with_output().unwrap();
    let summary: serde_json::Value = serde_json::from_slice(&output.stdout)
        .unwrap_or_else(|e| panic!("{e}: {}", String::from_utf8_lossy(&output.stdout)));
    assert_eq!(output.status.code(), Some(7), "{summary}");
    assert_eq!(summary["recorded"], false, "{summary}");
    let error = summary["recording_error"].as_str().unwrap();
    assert!(error.contains("did not receive"), "{error}");
    // Resumed by SIGCONT (an EINTR of its wait), the recorder went on to
    // the end of the run and finished its file.
    assert!(!error.contains("exited during the run"), "{error}");
    assert_eq!(summary["exit_codes"][0], 0, "{summary}");
    let dropped = &summary["samples_dropped"];
    let mcap = dir.join(&id).join(format!("{id}.mcap"));
    let (sequences, events) = read_recording(&mcap);
    let mut total = 0;
    for (key, topic, name) in [
        ("state", "/plant/state", "state"),
        ("command", "/controller/command", "command"),
        ("ground_truth", "/plant/ground_truth", "ground_truth"),
    ] {
        let in_file = missing(&sequences[topic]);
        let reported = dropped[key].as_u64().unwrap();
        eprintln!(
            "{topic}: {} recorded, {in_file} missing, {reported} reported",
            sequences[topic].len()
        );
        assert_eq!(reported, in_file, "{key}: {summary}");
        assert_eq!(events_total(&events, name), in_file, "{key}: {events:?}");
        total += reported;
    }
    // At 500 Hz, 3 s stopped: about 1500 - 1024 samples of each topic.
    assert!(dropped["state"].as_u64().unwrap() > 100, "{summary}");
    assert_eq!(dropped["total"].as_u64().unwrap(), total, "{summary}");
    // The launcher heard the recorder's events too.
    assert!(
        summary["warnings"]["by_kind"]["samples_dropped"]
            .as_u64()
            .unwrap_or(0)
            >= 3,
        "{summary}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
