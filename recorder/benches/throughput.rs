//! Recorder throughput: pushes synthetic unicycle intervals (one state,
//! command, diagnostics and ground-truth sample each, plus the derived
//! `/tf`, `/scene/cone` and `/scene/prediction` messages) through a
//! [`Recording`] as fast as possible, and reports samples/s and MB/s; then
//! records one minute of a default run (60 s / δ intervals) and reports the
//! file size.
//!
//! Run: `cargo bench -p recorder --bench throughput` (release build).
//! The IPC hop is not included: this measures what the recorder can write.

use recorder::recording::{RecorderClock, Recording};
use recorder::writer::{RecordingWriter, WriterSettings};
use shared::contract::{Command, Diagnostics, GroundTruth, StateSample, STATE_CAPACITY};
use shared::unicycle::UnicycleParams;
use std::time::Instant;

fn samples(k: u64, delta: f64) -> (StateSample, Command, Diagnostics, GroundTruth) {
    let t = k as f64 * delta;
    let (x, y, theta) = (
        0.7 * (0.01 * t).cos(),
        0.7 * (0.01 * t).sin(),
        0.3 * t.sin(),
    );
    let state = StateSample::new(k, t, &[x, y, theta], 0).unwrap_or_else(|_| unreachable!());
    let mut command = Command::apply(k, &[1.0, -1.0]).unwrap_or_else(|_| unreachable!());
    command.command_sequence = k;
    let mut diagnostics = Diagnostics::empty(k, t);
    diagnostics.value = 1.0 / (1.0 + t);
    diagnostics.value_kaux = 2.0 / (1.0 + t);
    diagnostics.policy = 1;
    diagnostics.control_dim = 2;
    diagnostics.state_dim = 3;
    diagnostics.lambda_row_len = 4;
    diagnostics.lambda_intervals = 2;
    diagnostics.prediction_len = 16;
    for i in 0..16 {
        let base = i * STATE_CAPACITY;
        diagnostics.prediction[base..base + 3].copy_from_slice(&[x * 0.9, y * 0.9, theta]);
    }
    diagnostics.set_solve_status(shared::contract::SolveStatusWord::Optimal);
    let truth =
        GroundTruth::new(k, t, &[0.1], &[1.0, -1.0], 0.01).unwrap_or_else(|_| unreachable!());
    (state, command, diagnostics, truth)
}

struct Outcome {
    seconds: f64,
    messages: u64,
    payload_bytes: u64,
    file_bytes: u64,
}

fn record(intervals: u64, delta: f64, path: &std::path::Path) -> Outcome {
    let params = UnicycleParams::default();
    let writer =
        RecordingWriter::create(path, WriterSettings::DEFAULT).unwrap_or_else(|e| panic!("{e}"));
    let mut recording = Recording::start(
        writer,
        params,
        RecorderClock::new(),
        shared::scenario::ClockMode::Realtime,
    )
    .unwrap_or_else(|e| panic!("{e}"));
    let inputs: Vec<_> = (0..intervals).map(|k| samples(k, delta)).collect();
    let start = Instant::now();
    for (state, command, diagnostics, truth) in &inputs {
        let now = Instant::now();
        recording
            .on_state(state, now)
            .unwrap_or_else(|e| panic!("{e}"));
        recording
            .on_command(command, now)
            .unwrap_or_else(|e| panic!("{e}"));
        recording
            .on_diagnostics(diagnostics, now)
            .unwrap_or_else(|e| panic!("{e}"));
        recording
            .on_ground_truth(truth, now)
            .unwrap_or_else(|e| panic!("{e}"));
        recording
            .writer_mut()
            .flush_if_due(now)
            .unwrap_or_else(|e| panic!("{e}"));
    }
    let counts = recording.finish().unwrap_or_else(|e| panic!("{e}"));
    let seconds = start.elapsed().as_secs_f64();
    Outcome {
        seconds,
        messages: counts.messages.iter().sum(),
        payload_bytes: counts.payload_bytes,
        file_bytes: std::fs::metadata(path).map_or(0, |m| m.len()),
    }
}

fn main() {
    let dir = std::env::temp_dir().join(format!("recorder-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap_or_else(|e| panic!("{e}"));
    let delta = UnicycleParams::default().delta;

    let intervals = 50_000;
    let flat_out = record(intervals, delta, &dir.join("throughput.mcap"));
    let samples = intervals * 4;
    println!("recorder throughput ({intervals} intervals = {samples} input samples, {} MCAP messages incl. derived Foxglove ones):", flat_out.messages);
    println!(
        "  {:.0} input samples/s, {:.0} MCAP messages/s",
        samples as f64 / flat_out.seconds,
        flat_out.messages as f64 / flat_out.seconds
    );
    println!(
        "  {:.1} MB/s of JSON written (before zstd), {:.1} MB/s to the file; compression ratio {:.1}",
        flat_out.payload_bytes as f64 / flat_out.seconds / 1e6,
        flat_out.file_bytes as f64 / flat_out.seconds / 1e6,
        flat_out.payload_bytes as f64 / flat_out.file_bytes.max(1) as f64
    );

    let minute = (60.0 / delta).round() as u64;
    let minute_out = record(minute, delta, &dir.join("minute.mcap"));
    println!(
        "default run (delta = {delta:.5} s, {minute} intervals per minute, 16-state predictions): {:.2} MB per minute of run ({:.2} MB of JSON before zstd)",
        minute_out.file_bytes as f64 / 1e6,
        minute_out.payload_bytes as f64 / 1e6
    );
    let _ = std::fs::remove_dir_all(&dir);
}
