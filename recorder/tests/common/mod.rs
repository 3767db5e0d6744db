//! Helpers shared by the recorder's tests: unique temp paths, synthetic
//! samples shaped like a unicycle run, and the Python schema validator.
#![allow(dead_code)]

use recorder::recording::{RecorderClock, Recording};
use recorder::writer::{RecordingWriter, WriterSettings};
use shared::contract::{
    state_flags, Command, Diagnostics, Event, EventCode, EventLevel, EventSource, GroundTruth,
    StateSample, STATE_CAPACITY,
};
use shared::scenario::ClockMode;
use shared::unicycle::UnicycleParams;
use std::path::{Path, PathBuf};
use std::process::Command as Process;
use std::time::Instant;

/// A fresh path under the system temp dir, unique per test and process.
pub fn temp_path(test: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("recorder-tests-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir.join(format!("{test}.mcap"))
}

/// The state of sample `k` of a made-up spiral towards the origin.
pub fn state(k: u64, delta: f64) -> StateSample {
    let t = k as f64 * delta;
    let r = 0.8 * (-0.1 * t).exp();
    let angle = 2.4 + 0.3 * t;
    let theta = shared::angle::wrap_to_pi(angle + std::f64::consts::PI);
    StateSample::new(k, t, &[r * angle.cos(), r * angle.sin(), theta], 0).expect("fits")
}

/// The command answering sample `k`.
pub fn command(k: u64) -> Command {
    let mut command =
        Command::apply(k, &[1.0, if k.is_multiple_of(3) { -1.0 } else { 1.0 }]).expect("fits");
    command.command_sequence = k;
    command.compute_time_us = 250.0;
    command
}

/// Diagnostics for sample `k`: MPC with N_c = 2 and a 4-state prediction.
pub fn diagnostics(k: u64, delta: f64) -> Diagnostics {
    let mut d = Diagnostics::empty(k, k as f64 * delta);
    d.value = 1.0 / (1.0 + k as f64);
    d.value_kaux = 2.0 / (1.0 + k as f64);
    d.solve_time_us = 1500.0;
    d.policy = 1;
    d.control_dim = 2;
    d.state_dim = 3;
    d.lambda_row_len = 4;
    d.lambda_intervals = 2;
    for (i, v) in d.lambda.iter_mut().take(16).enumerate() {
        *v = i as f64 * 0.1;
    }
    d.prediction_len = 4;
    for i in 0..4 {
        let s = state(k + i as u64, delta);
        d.prediction[i * STATE_CAPACITY..i * STATE_CAPACITY + 3].copy_from_slice(s.state());
    }
    d.set_solve_status(shared::contract::SolveStatusWord::Optimal);
    d
}

/// Ground truth of interval `k`.
pub fn ground_truth(k: u64, delta: f64) -> GroundTruth {
    GroundTruth::new(k, k as f64 * delta, &[0.1], &[1.0, -1.0], 0.01).expect("fits")
}

/// A plant event about sample `k`.
pub fn event(k: u64, delta: f64) -> Event {
    Event::new(
        EventSource::Plant,
        EventLevel::Warn,
        EventCode::DeadlineOverrun,
        k as f64 * delta,
        k,
        "sampling instant missed by 0.3 ms",
    )
}

/// Feeds `n` intervals of every service to `recording`; the last state
/// sample carries the FINAL flag.
pub fn feed(recording: &mut Recording, n: u64, delta: f64) {
    for k in 0..n {
        let mut sample = state(k, delta);
        if k + 1 == n {
            sample.flags |= state_flags::FINAL;
        }
        recording.on_state(&sample, Instant::now()).expect("state");
        recording
            .on_command(&command(k), Instant::now())
            .expect("command");
        recording
            .on_diagnostics(&diagnostics(k, delta), Instant::now())
            .expect("diagnostics");
        recording
            .on_ground_truth(&ground_truth(k, delta), Instant::now())
            .expect("ground truth");
        if k % 10 == 5 {
            recording
                .on_event(&event(k, delta), Instant::now())
                .expect("event");
        }
    }
}

/// A recording of the default parameters at `path`.
pub fn start(path: &Path, settings: WriterSettings) -> Recording {
    let writer = RecordingWriter::create(path, settings).expect("create");
    Recording::start(
        writer,
        UnicycleParams::default(),
        RecorderClock::new(),
        ClockMode::Realtime,
    )
    .expect("start")
}

/// Runs `validate_mcap.py` on `path` with the project venv's Python and
/// returns its JSON report and whether it passed.
pub fn validate_with_python(path: &Path) -> (serde_json::Value, bool) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let python = root.join(".venv/bin/python");
    assert!(
        python.exists(),
        "{} missing: run .ci/setup.d/10-python-venv.sh",
        python.display()
    );
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/validate_mcap.py");
    let output = Process::new(python)
        .arg(script)
        .arg(path)
        .output()
        .expect("run python");
    let stdout = String::from_utf8_lossy(&output.stdout);
    let report = serde_json::from_str(&stdout).unwrap_or_else(|_| {
        panic!(
            "validator output is not JSON: {stdout}\nstderr: {}",
            String::from_utf8_lossy(&output.stderr)
        )
    });
    (report, output.status.success())
}
