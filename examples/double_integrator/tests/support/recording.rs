//! Publishes a real closed loop of the double integrator to this crate's
//! recorder process and returns the recording (shared by the recorder and
//! viewer tests, included with `#[path]`).

use controller::policy::PolicyConfig;
use double_integrator::{DoubleIntegrator, DoubleIntegratorParams, DoubleIntegratorSystem};
use minmax_mpc::closed_loop::run_traced_for;
use minmax_mpc::system::System;
use shared::contract::ports::{create_node, Sender};
use shared::contract::{
    state_flags, Command, Diagnostics, GroundTruth, ServiceNames, StateSample, COMMAND_QOS,
    DIAGNOSTICS_QOS, GROUND_TRUTH_QOS, STATE_QOS,
};
use shared::disturbance::DisturbanceSpec;
use shared::model::BangBangDesign;
use std::path::{Path, PathBuf};
use std::process::{Command as Process, Stdio};
use std::time::{Duration, Instant};

pub const BIN: &str = env!("CARGO_BIN_EXE_double_integrator");

pub fn temp_dir(test: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("di-recorder-{}-{test}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir
}

/// The closed loop from the default x0 under a random disturbance, as
/// the payloads the plant and the controller publish.
pub fn closed_loop() -> (
    Vec<StateSample>,
    Vec<Command>,
    Vec<GroundTruth>,
    Vec<Diagnostics>,
) {
    let design = DoubleIntegrator::new(DoubleIntegratorParams::default()).expect("design");
    let x0 = DoubleIntegratorSystem.default_x0(&design);
    let trace = run_traced_for(
        design,
        x0,
        PolicyConfig::default(),
        DisturbanceSpec::Random { seed: 7 },
        20.0,
        None,
    )
    .expect("closed loop");
    assert!(design.in_target(&nalgebra::SVector::from(trace.x_final)));
    let delta = design.sampling_interval();
    let (mut states, mut commands, mut truths, mut diagnostics) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for (k, step) in trace.steps.iter().enumerate() {
        let k = k as u64;
        let sample = StateSample::new(k, step.t_s, &step.x, state_flags::LOCKSTEP).expect("state");
        states.push(sample);
        let mut diag = Diagnostics::empty(k, step.t_s);
        if let Some(solve) = &step.solve {
            diag.value = solve.value;
            diag.value_kaux = solve.value_kaux;
            diag.solve_time_us = solve.solve_time_us;
            diag.policy = 1;
        }
        diagnostics.push(diag);
        let mut command = Command::apply(k, &step.u).expect("command");
        command.command_sequence = k;
        commands.push(command);
        truths.push(
            GroundTruth::new(k, step.t_s, &step.d_all, &step.u, step.running_cost).expect("truth"),
        );
    }
    let k = trace.steps.len() as u64;
    let flags = state_flags::LOCKSTEP | state_flags::IN_TARGET | state_flags::FINAL;
    states.push(StateSample::new(k, k as f64 * delta, &trace.x_final, flags).expect("final state"));
    (states, commands, truths, diagnostics)
}

/// Publishes a closed loop of the double integrator to a real recorder
/// and returns the recording.
pub fn record_closed_loop(dir: &Path, test: &str) -> PathBuf {
    let run_id = format!("di-rec-{test}-{}", std::process::id());
    let file = dir.join(format!("{run_id}.mcap"));
    let names = ServiceNames::new(&run_id).expect("names");
    let node = create_node("test-publisher").expect("node");
    let state = Sender::<StateSample>::open(&node, &names.state, &STATE_QOS).expect("state");
    let command = Sender::<Command>::open(&node, &names.command, &COMMAND_QOS).expect("command");
    let truth =
        Sender::<GroundTruth>::open(&node, &names.ground_truth, &GROUND_TRUTH_QOS).expect("gt");
    let diag = Sender::<Diagnostics>::open(&node, &names.diagnostics, &DIAGNOSTICS_QOS)
        .expect("diagnostics");
    let mut recorder = Process::new(BIN)
        .args([
            "recorder",
            "record",
            "--run-id",
            &run_id,
            "--linger-s",
            "0.5",
        ])
        .arg("--output")
        .arg(&file)
        .env("IOX2_LOG_LEVEL", "Error")
        .stdout(Stdio::null())
        .stderr(Stdio::inherit())
        .spawn()
        .expect("spawn the recorder");
    let start = Instant::now();
    while state.subscriber_count() == 0
        || command.subscriber_count() == 0
        || truth.subscriber_count() == 0
        || diag.subscriber_count() == 0
    {
        assert!(
            recorder.try_wait().expect("poll").is_none(),
            "recorder exited early"
        );
        assert!(
            start.elapsed() < Duration::from_secs(30),
            "never subscribed"
        );
        std::thread::sleep(Duration::from_millis(10));
    }
    let (states, commands, truths, diagnostics) = closed_loop();
    for (k, sample) in states.iter().enumerate() {
        state.send(*sample).expect("send state");
        if let (Some(d), Some(c), Some(g)) = (diagnostics.get(k), commands.get(k), truths.get(k)) {
            diag.send(*d).expect("send diagnostics");
            command.send(*c).expect("send command");
            truth.send(*g).expect("send ground truth");
        }
        // Paced as a fast lockstep plant: no subscriber buffer overflows.
        std::thread::sleep(Duration::from_millis(3));
    }
    let deadline = Instant::now() + Duration::from_secs(30);
    let status = loop {
        if let Some(status) = recorder.try_wait().expect("poll") {
            break status;
        }
        assert!(Instant::now() < deadline, "the recorder did not finish");
        std::thread::sleep(Duration::from_millis(20));
    };
    assert!(status.success(), "recorder exit {status}");
    file
}
