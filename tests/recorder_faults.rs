//! A recorder that dies or cannot write, through the real binaries: the
//! run must say so in its summary, its JSON (`"recorded": false` and
//! `"recording_error"`) and its exit code (7, `Exit::NotRecorded`), and
//! nothing may panic or die of SIGXFSZ. A file cut short by a SIGKILL is
//! recovered by `recorder recover` into one the independent Python `mcap`
//! reader opens with its seeking reader, holding every message its
//! streaming reader reads from the cut file.
//!
//! The choice these tests pin down (docs/reliability.md): an unrecordable
//! run is refused before the controller and plant start; a recording that
//! fails during the run is reported, and the run goes on.

mod ipc_support;

use ipc_support::*;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

/// A realtime run long enough (≈ 3–4 s of plant time) to act on the
/// recorder while it goes on.
const LONG_RUN: &[&str] = &[
    "--mode",
    "realtime",
    "--policy",
    "kaux",
    "--x0",
    "0.7,0.5,2.5",
    "--t-max",
    "6",
    "--json",
    "--quiet",
];

fn run_args<'a>(id: &'a str, output_dir: &'a Path, extra: &[&'a str]) -> Vec<String> {
    let mut args = vec!["run".to_string(), "--run-id".into(), id.into()];
    args.extend(["--output-dir".into(), output_dir.display().to_string()]);
    args.extend(extra.iter().map(|s| s.to_string()));
    args
}

fn spawn_run(args: &[String]) -> Child {
    Command::new(BIN)
        .args(args)
        .env("IOX2_LOG_LEVEL", "Error")
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start minmax-mpc run")
}

fn summary_of(output: &Output) -> serde_json::Value {
    serde_json::from_slice(&output.stdout).unwrap_or_else(|e| {
        panic!(
            "no JSON summary ({e}); stdout {} stderr {}",
            String::from_utf8_lossy(&output.stdout),
            String::from_utf8_lossy(&output.stderr)
        )
    })
}

/// The launcher's pid's children (the recorder is started first).
fn children_of(pid: u32) -> Vec<u32> {
    std::fs::read_to_string(format!("/proc/{pid}/task/{pid}/children"))
        .unwrap_or_default()
        .split_whitespace()
        .filter_map(|p| p.parse().ok())
        .collect()
}

/// Waits until the recording has had several flushes (30 kB: the first
/// chunk alone, schemas and a few samples, is ≈ 10 kB) and returns the
/// recorder's pid.
fn recorder_once_flushed(launcher: &Child, mcap: &Path) -> u32 {
    let start = Instant::now();
    loop {
        let size = std::fs::metadata(mcap).map(|m| m.len()).unwrap_or(0);
        let children = children_of(launcher.id());
        if size > 30_000 && children.len() >= 3 {
            return children[0];
        }
        assert!(
            start.elapsed() < Duration::from_secs(60),
            "no flushed recording at {} after 60 s ({size} bytes)",
            mcap.display()
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn assert_not_recorded(output: &Output, summary: &serde_json::Value, needles: &[&str]) {
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(
        output.status.code(),
        Some(7),
        "exit code: {summary} {stderr}"
    );
    assert_eq!(summary["recorded"], false, "{summary}");
    let why = summary["recording_error"].as_str().unwrap_or_default();
    for needle in needles {
        assert!(why.contains(needle), "'{needle}' not in '{why}'");
    }
    assert!(!stderr.contains("panicked"), "a panic: {stderr}");
    assert!(!stderr.contains("SIGXFSZ"), "a death by SIGXFSZ: {stderr}");
}

#[test]
fn a_recording_path_that_is_a_directory_refuses_the_run_up_front() {
    let id = run_id("rf-dir");
    let dir = temp_dir(&id);
    std::fs::create_dir_all(dir.join(&id).join(format!("{id}.mcap"))).unwrap();
    let output = spawn_run(&run_args(&id, &dir, LONG_RUN))
        .wait_with_output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("is a directory"), "{stderr}");
    assert!(stderr.contains(&format!("{id}.mcap")), "{stderr}");
    assert!(output.stdout.is_empty(), "a refused run prints no summary");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_recording_that_cannot_be_written_refuses_the_run_without_a_panic() {
    // /dev/full: every write fails with ENOSPC (was: a panic inside the
    // mcap writer, "self.writer should never be None").
    let id = run_id("rf-full");
    let dir = temp_dir(&id);
    std::fs::create_dir_all(dir.join(&id)).unwrap();
    std::os::unix::fs::symlink("/dev/full", dir.join(&id).join(format!("{id}.mcap"))).unwrap();
    let output = spawn_run(&run_args(&id, &dir, LONG_RUN))
        .wait_with_output()
        .unwrap();
    let summary = summary_of(&output);
    assert_not_recorded(&output, &summary, &["before the run started"]);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(stderr.contains("No space left on device"), "{stderr}");
    // Refused up front: neither controller nor plant was started.
    assert_eq!(summary["pids"][1], 0, "{summary}");
    assert_eq!(summary["pids"][2], 0, "{summary}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_file_size_limit_is_an_error_not_a_death_by_sigxfsz() {
    // Was: every child killed by SIGXFSZ, yet "recorded": true.
    let id = run_id("rf-ulimit");
    let dir = temp_dir(&id);
    let args = run_args(&id, &dir, LONG_RUN).join(" ");
    let output = Command::new("sh")
        .arg("-c")
        .arg(format!("ulimit -f 64 && exec {BIN} {args}"))
        .env("IOX2_LOG_LEVEL", "Error")
        .stdin(Stdio::null())
        .output()
        .unwrap();
    let summary = summary_of(&output);
    assert_not_recorded(&output, &summary, &[]);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(stderr.contains("file-size limit"), "{stderr}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_file_size_limit_hit_during_the_run_is_reported_and_the_run_goes_on() {
    // The limit is put on the running recorder only (prlimit), past its
    // first flush: the next flush fails with EFBIG instead of SIGXFSZ.
    let id = run_id("rf-efbig");
    let dir = temp_dir(&id);
    let mcap = dir.join(&id).join(format!("{id}.mcap"));
    let launcher = spawn_run(&run_args(&id, &dir, LONG_RUN));
    let recorder = recorder_once_flushed(&launcher, &mcap);
    let size = std::fs::metadata(&mcap).unwrap().len();
    let limit = libc::rlimit {
        rlim_cur: size + 4_000,
        rlim_max: size + 4_000,
    };
    // SAFETY: prlimit on a child of our child, with a limit we own.
    let set = unsafe {
        libc::prlimit(
            recorder as libc::pid_t,
            libc::RLIMIT_FSIZE,
            &limit,
            std::ptr::null_mut(),
        )
    };
    assert_eq!(set, 0, "prlimit: {}", std::io::Error::last_os_error());
    let output = launcher.wait_with_output().unwrap();
    let summary = summary_of(&output);
    assert_not_recorded(&output, &summary, &["File too large"]);
    // The recorder exited with its own failure code, not a signal; the
    // controller and the plant ran to the end.
    assert_eq!(summary["exit_codes"][0], 1, "{summary}");
    assert_eq!(summary["exit_codes"][1], 0, "{summary}");
    assert!(
        summary["final_sequence"].as_u64().unwrap_or(0) > 60,
        "{summary}"
    );
    // The file is good up to the last flush that fitted.
    let inspect = recorder_tool(&["inspect", mcap.to_str().unwrap()]);
    assert!(inspect.contains("TRUNCATED"), "{inspect}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_recorder_killed_mid_run_is_reported_and_its_file_recovered() {
    let id = run_id("rf-kill");
    let dir = temp_dir(&id);
    let mcap = dir.join(&id).join(format!("{id}.mcap"));
    let launcher = spawn_run(&run_args(&id, &dir, LONG_RUN));
    let recorder = recorder_once_flushed(&launcher, &mcap);
    // SAFETY: kill(2) on the recorder (a living child of our child).
    assert_eq!(
        unsafe { libc::kill(recorder as libc::pid_t, libc::SIGKILL) },
        0
    );
    let output = launcher.wait_with_output().unwrap();
    let summary = summary_of(&output);
    assert_not_recorded(
        &output,
        &summary,
        &["exited during the run", "SIGKILL", "recorder recover"],
    );
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        stderr.contains("the rest of it is NOT recorded"),
        "no warning when it died: {stderr}"
    );
    assert_eq!(summary["exit_codes"][1], 0, "{summary}");

    // inspect reads what there is and says it is truncated.
    let inspect = recorder_tool(&["inspect", mcap.to_str().unwrap()]);
    assert!(inspect.contains("TRUNCATED"), "{inspect}");
    let streamed = python_counts(&mcap, "stream");
    let states = streamed.get("/plant/state").copied().unwrap_or(0);
    assert!(states > 10, "the streaming reader read {streamed:?}");
    assert!(
        inspect.contains(&format!(
            "{} messages readable",
            streamed.values().sum::<u64>()
        )),
        "inspect and Python's streaming reader disagree: {streamed:?} vs {inspect}"
    );

    let recovered = dir.join("recovered.mcap");
    recorder_tool(&[
        "recover",
        mcap.to_str().unwrap(),
        recovered.to_str().unwrap(),
    ]);
    // The independent reader opens it by its summary and index, and finds
    // every message the streaming reader read from the cut file.
    let indexed = python_counts(&recovered, "indexed");
    assert_eq!(indexed, streamed, "recovered vs cut file");
    let validated = Command::new(python())
        .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("recorder/tests/validate_mcap.py"))
        .arg(&recovered)
        .output()
        .unwrap();
    assert!(
        validated.status.success(),
        "schema validation of the recovered file: {}",
        String::from_utf8_lossy(&validated.stdout)
    );
    let inspect = recorder_tool(&["inspect", recovered.to_str().unwrap()]);
    assert!(inspect.contains("complete: yes"), "{inspect}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// `minmax-mpc recorder <args>`: stdout; panics unless it exits 0.
fn recorder_tool(args: &[&str]) -> String {
    let output = Command::new(BIN)
        .arg("recorder")
        .args(args)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&output.stdout).into_owned();
    assert!(
        output.status.success(),
        "recorder {args:?}: {stdout} {}",
        String::from_utf8_lossy(&output.stderr)
    );
    stdout
}

/// Messages per topic as the Python `mcap` package reads them: `stream`
/// (its streaming reader, which reads a truncated file up to the cut) or
/// `indexed` (its seeking reader, through summary and chunk indexes).
fn python_counts(path: &PathBuf, how: &str) -> std::collections::BTreeMap<String, u64> {
    const SCRIPT: &str = r#"
import json, sys
from mcap.reader import make_reader
from mcap.stream_reader import StreamReader
from mcap.records import Channel, Message
path, how = sys.argv[1], sys.argv[2]
counts = {}
with open(path, "rb") as f:
    if how == "indexed":
        for _, channel, _ in make_reader(f).iter_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
    else:
        topics = {}
        try:
            for record in StreamReader(f, skip_magic=False).records:
                if isinstance(record, Channel):
                    topics[record.id] = record.topic
                elif isinstance(record, Message):
                    topic = topics[record.channel_id]
                    counts[topic] = counts.get(topic, 0) + 1
        except Exception:
            pass  # the cut
print(json.dumps(counts))
"#;
    let output = Command::new(python())
        .args(["-c", SCRIPT])
        .arg(path)
        .arg(how)
        .output()
        .unwrap();
    assert!(
        output.status.success(),
        "python: {}",
        String::from_utf8_lossy(&output.stderr)
    );
    serde_json::from_slice(&output.stdout).unwrap()
}
