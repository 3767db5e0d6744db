//! The recorder as a real process: a three-process run read back from its
//! MCAP, a recorder killed with SIGKILL mid-run, one stopped with SIGTERM
//! after joining late, and an unwritable output path.
//!
//! Each test uses its own run id (service prefix) and temp directory.

use mcap::read::Options;
use mcap::MessageStream;
use shared::contract::ports::{create_node, port_counts, Sender};
use shared::contract::{ServiceNames, StateSample, STATE_QOS};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

const BIN: &str = env!("CARGO_BIN_EXE_minmax-mpc");

fn temp_dir(test: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("recorder-ipc-{}-{test}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir
}

fn run_id(test: &str) -> String {
    format!("rec-{test}-{}", std::process::id())
}

/// `(topic, sequence, data)` of every readable message, stopping at the
/// first error (a truncated tail).
fn read_messages(path: &Path) -> Vec<(String, u32, serde_json::Value)> {
    let bytes = std::fs::read(path).expect("read recording");
    let stream = MessageStream::new_with_options(&bytes, Options::IgnoreEndMagic.into())
        .expect("an MCAP file");
    stream
        .map_while(Result::ok)
        .map(|m| {
            let json = serde_json::from_slice(&m.data).unwrap_or(serde_json::Value::Null);
            (m.channel.topic.clone(), m.sequence, json)
        })
        .collect()
}

fn sequences(messages: &[(String, u32, serde_json::Value)], topic: &str) -> Vec<u32> {
    messages
        .iter()
        .filter(|m| m.0 == topic)
        .map(|m| m.1)
        .collect()
}

fn recorder_tool(tool: &str, file: &Path) -> (bool, String) {
    let output = Command::new(BIN)
        .args(["recorder", tool])
        .arg(file)
        .output()
        .expect("run recorder tool");
    (
        output.status.success(),
        String::from_utf8_lossy(&output.stdout).into_owned(),
    )
}

fn validate_with_python(file: &Path) -> (bool, String) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let python = root.join(".venv/bin/python");
    assert!(
        python.exists(),
        "{} missing: run .ci/setup.d/10-python-venv.sh",
        python.display()
    );
    let output = Command::new(python)
        .arg(root.join("recorder/tests/validate_mcap.py"))
        .arg(file)
        .output()
        .expect("run validator");
    (
        output.status.success(),
        String::from_utf8_lossy(&output.stdout).into_owned(),
    )
}

fn spawn_recorder(run_id: &str, output: &Path, flush_interval_s: f64) -> Child {
    Command::new(BIN)
        .args(["recorder", "record", "--run-id", run_id, "--output"])
        .arg(output)
        .args(["--flush-interval-s", &flush_interval_s.to_string()])
        .env("IOX2_LOG_LEVEL", "Error")
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn recorder")
}

/// Waits (sleeping, up to 20 s) until the recorder subscribed to `sender`.
fn wait_for_subscriber(sender: &Sender<StateSample>, recorder: &mut Child) {
    wait_until_subscribed(recorder, || sender.subscriber_count() > 0);
}

/// Waits (sleeping, up to 20 s) until `subscribed` holds, failing at once
/// if the recorder exits first.
fn wait_until_subscribed(recorder: &mut Child, subscribed: impl Fn() -> bool) {
    let start = Instant::now();
    while !subscribed() {
        assert!(
            recorder.try_wait().expect("poll").is_none(),
            "recorder exited early"
        );
        assert!(
            start.elapsed() < Duration::from_secs(20),
            "recorder never subscribed"
        );
        std::thread::sleep(Duration::from_millis(10));
    }
}

fn state(k: u64) -> StateSample {
    let t = k as f64 * 0.01;
    StateSample::new(k, t, &[0.5 * t.cos(), 0.5 * t.sin(), 0.1], 0).expect("fits")
}

fn spawn_role(role: &str, run_id: &str, scenario: &Path) -> Child {
    let log = std::fs::File::create(scenario.with_file_name(format!("{role}.log"))).expect("log");
    Command::new(BIN)
        .args([role, "--run-id", run_id, "--scenario"])
        .arg(scenario)
        .env("IOX2_LOG_LEVEL", "Error")
        .stdout(Stdio::null())
        .stderr(log)
        .spawn()
        .expect("spawn")
}

fn terminate(child: &mut Child) -> std::process::ExitStatus {
    let status = Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .expect("kill -TERM");
    assert!(status.success());
    child.wait().expect("wait")
}

/// Waits (sleeping) for `child` to exit by itself, at most `limit`.
fn wait_with_limit(child: &mut Child, limit: Duration) -> Option<std::process::ExitStatus> {
    let start = Instant::now();
    while start.elapsed() < limit {
        if let Some(status) = child.try_wait().expect("poll") {
            return Some(status);
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let _ = child.kill();
    None
}

/// The three processes started the way the launcher starts them (recorder
/// first, then controller, then plant), in lockstep mode so the run is
/// deterministic; the recorder is stopped with SIGTERM at the end.
#[test]
fn a_three_process_run_is_recorded_exactly_once_in_order_and_validates() {
    let dir = temp_dir("three");
    let id = run_id("three");
    let scenario = dir.join("scenario.toml");
    std::fs::write(
        &scenario,
        format!("run_id = \"{id}\"\nmode = \"lockstep\"\nt_max = 3.0\n"),
    )
    .expect("scenario");
    let file = dir.join("run.mcap");
    let names = ServiceNames::new(&id).expect("names");
    let node = create_node("test-launcher").expect("node");

    let mut recorder = Command::new(BIN)
        .args(["recorder", "record", "--run-id", &id, "--output"])
        .arg(&file)
        .arg("--scenario")
        .arg(&scenario)
        .env("IOX2_LOG_LEVEL", "Error")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("spawn recorder");
    wait_until_subscribed(&mut recorder, || {
        port_counts::<StateSample>(&node, &names.state, &STATE_QOS)
            .expect("counts")
            .0
            > 0
    });
    let mut controller = spawn_role("controller", &id, &scenario);
    let mut plant = spawn_role("plant", &id, &scenario);
    let plant_exit = wait_with_limit(&mut plant, Duration::from_secs(60));
    let _ = terminate(&mut controller);
    let recorder_exit = terminate(&mut recorder);
    assert!(plant_exit.is_some(), "the plant did not finish within 60 s");
    assert!(recorder_exit.success(), "recorder exit {recorder_exit}");

    let messages = read_messages(&file);
    let states = sequences(&messages, "/plant/state");
    let logs = ["controller", "plant"]
        .map(|role| std::fs::read_to_string(dir.join(format!("{role}.log"))).unwrap_or_default());
    assert!(
        states.len() > 10,
        "states {states:?}, plant {plant_exit:?}, logs {logs:?}"
    );
    // Every state sample of the run, once, in order, up to the final one.
    assert_eq!(states, (0..states.len() as u32).collect::<Vec<_>>());
    let last = messages
        .iter()
        .rev()
        .find(|m| m.0 == "/plant/state")
        .expect("a state");
    assert_eq!(
        last.2["final"], true,
        "the last recorded sample is the plant's final one"
    );
    // Commands: continuous, each answering a recorded sample once, in order.
    let commands = sequences(&messages, "/controller/command");
    assert!(!commands.is_empty());
    let first = commands[0];
    assert_eq!(
        commands,
        (first..first + commands.len() as u32).collect::<Vec<_>>()
    );
    // In lockstep every sample is answered by exactly one applied command;
    // the only other commands are the controller's stop answers.
    let applied: Vec<u64> = messages
        .iter()
        .filter(|m| m.0 == "/controller/command" && m.2["status"] == "apply")
        .map(|m| m.2["answers_sequence"].as_u64().expect("answers_sequence"))
        .collect();
    // (The final sample, in Θ or at t-max, may be answered by a stop.)
    let n = states.len() as u64;
    assert!(applied.windows(2).all(|w| w[0] < w[1]), "{applied:?}");
    assert_eq!(
        applied[..n as usize - 1],
        (0..n - 1).collect::<Vec<_>>()[..]
    );
    assert!(applied.len() as u64 <= n);
    let others = messages
        .iter()
        .filter(|m| m.0 == "/controller/command" && m.2["status"] != "apply");
    assert!(others.clone().all(|m| m.2["status"] == "stop"));
    assert_eq!(commands.len(), applied.len() + others.count());
    assert_eq!(sequences(&messages, "/tf").len(), states.len());

    let (verified, report) = recorder_tool("verify", &file);
    assert!(verified, "{report}");
    let (_, inspect) = recorder_tool("inspect", &file);
    assert!(inspect.contains("complete: yes"), "{inspect}");
    assert!(inspect.contains(&format!("run_id = {id}")), "{inspect}");
    assert!(inspect.contains("mode = lockstep"), "{inspect}");
    assert!(inspect.contains("attachment: scenario.toml"), "{inspect}");
    let (valid, report) = validate_with_python(&file);
    assert!(valid, "{report}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn recorder_survives_sigkill_up_to_the_last_flush() {
    let dir = temp_dir("kill");
    let id = run_id("kill");
    let file = dir.join("run.mcap");
    let flush_interval_s = 0.25;
    let names = ServiceNames::new(&id).expect("names");
    let node = create_node("test-plant").expect("node");
    let sender = Sender::<StateSample>::open(&node, &names.state, &STATE_QOS).expect("sender");
    let mut recorder = spawn_recorder(&id, &file, flush_interval_s);
    wait_for_subscriber(&sender, &mut recorder);

    let mut sent_at = Vec::new();
    let start = Instant::now();
    let mut k = 0;
    while start.elapsed() < Duration::from_millis(1500) {
        sender.send(state(k)).expect("send");
        sent_at.push(Instant::now());
        k += 1;
        std::thread::sleep(Duration::from_millis(2));
    }
    recorder.kill().expect("SIGKILL");
    let killed_at = Instant::now();
    let _ = recorder.wait();

    let readable = sequences(&read_messages(&file), "/plant/state");
    assert!(!readable.is_empty(), "nothing readable after the kill");
    assert_eq!(
        readable,
        (0..readable.len() as u32).collect::<Vec<_>>(),
        "continuous up to the cut"
    );
    let lost = sent_at.len() - readable.len();
    let loss_window = sent_at
        .get(readable.len())
        .map_or(Duration::ZERO, |first_lost| {
            killed_at.duration_since(*first_lost)
        });
    eprintln!(
        "SIGKILL loss: {lost} of {} samples, the last {:.3} s before the kill (flush interval {flush_interval_s} s)",
        sent_at.len(),
        loss_window.as_secs_f64()
    );
    // The bound is one flush interval; the margin covers one scheduling
    // delay of the recorder on a loaded 2-core machine.
    assert!(
        loss_window.as_secs_f64() <= flush_interval_s + 0.5,
        "lost {lost} samples spanning {loss_window:?}"
    );
    let (verified, report) = recorder_tool("verify", &file);
    assert!(!verified, "a killed recording is incomplete: {report}");
    let (_, inspect) = recorder_tool("inspect", &file);
    assert!(inspect.contains("complete: NO"), "{inspect}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_late_recorder_stopped_with_sigterm_leaves_a_complete_file_and_says_where_it_joined() {
    let dir = temp_dir("late");
    let id = run_id("late");
    let file = dir.join("run.mcap");
    let names = ServiceNames::new(&id).expect("names");
    let node = create_node("test-plant").expect("node");
    let sender = Sender::<StateSample>::open(&node, &names.state, &STATE_QOS).expect("sender");
    for k in 0..20 {
        sender.send(state(k)).expect("send");
    }
    let mut recorder = spawn_recorder(&id, &file, 1.0);
    wait_for_subscriber(&sender, &mut recorder);
    for k in 20..60 {
        sender.send(state(k)).expect("send");
        std::thread::sleep(Duration::from_millis(2));
    }
    std::thread::sleep(Duration::from_millis(200));
    let status = Command::new("kill")
        .args(["-TERM", &recorder.id().to_string()])
        .status()
        .expect("kill -TERM");
    assert!(status.success());
    let exit = recorder.wait().expect("wait");
    assert!(exit.success(), "recorder exit {exit}");

    let (verified, report) = recorder_tool("verify", &file);
    assert!(verified, "{report}");
    let messages = read_messages(&file);
    let states = sequences(&messages, "/plant/state");
    assert!(states[0] >= 19, "joined late: {states:?}");
    assert_eq!(states.last(), Some(&59));
    let joined = messages.iter().any(|m| {
        m.0 == "/log"
            && m.2["message"].as_str().is_some_and(|t| {
                t.contains(&format!(
                    "joined late: first state sample k = {}",
                    states[0]
                ))
            })
    });
    assert!(joined, "no late-join notice on /log");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn an_unwritable_output_path_is_a_clear_error_at_start() {
    let output = Command::new(BIN)
        .args([
            "recorder",
            "record",
            "--run-id",
            &run_id("unwritable"),
            "--output",
            "/nonexistent-dir/x.mcap",
        ])
        .output()
        .expect("run");
    assert_eq!(output.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        stderr.contains("--output") && stderr.contains("/nonexistent-dir/x.mcap"),
        "{stderr}"
    );
}
