//! The handshake and the plant faults it exists for, each against the real
//! binaries: a plant with the wrong δ, the wrong mode or a false Θ claim is
//! refused with a named error (exit 6, never "reached"); a plant that dies
//! ends the run within the stated grace (exit 1, `plant_lost`); a realtime
//! stall is reported; a final sample is answered even when the controller
//! is stopped right after it.

mod ipc_support;

use ipc_support::played::PlayedPlant;
use ipc_support::*;
use shared::contract::handshake::PLANT_GRACE_S;
use shared::contract::ports::{create_node, Receiver, Sender};
use shared::contract::{
    command_status, state_flags, Command, EventCode, ServiceNames, StateSample, COMMAND_QOS,
    STATE_QOS,
};
use shared::scenario::Scenario;
use std::process::{Child, Stdio};
use std::time::{Duration, Instant};

const WAIT: Duration = Duration::from_secs(20);

/// The example's Python plant with test faults (`tests/python_plant/faulty_plant.py`).
fn python_plant(id: &str, extra: &[&str]) -> Child {
    python_script("tests/python_plant/faulty_plant.py")
        .args(["--run-id", id])
        .args(extra)
        .stdout(Stdio::null())
        .spawn()
        .unwrap()
}

/// Runs the Python plant with `extra` flags under a launcher in `mode`;
/// returns the launcher's exit code, its JSON summary and the elapsed time.
fn run_pair(test: &str, mode: &str, extra: &[&str]) -> (Option<i32>, serde_json::Value, Child) {
    let id = run_id(test);
    let dir = temp_dir(&id);
    let plant = python_plant(&id, extra);
    let output = external_launcher(&id, &dir, mode, &[])
        .wait_with_output()
        .unwrap();
    let summary = serde_json::from_slice(&output.stdout).unwrap_or_default();
    let _ = std::fs::remove_dir_all(&dir);
    (output.status.code(), summary, plant)
}

fn assert_refused(code: Option<i32>, summary: &serde_json::Value, name: &str) {
    assert_eq!(code, Some(6), "a refused run exits 6: {summary}");
    assert_eq!(summary["reached"], false, "{summary}");
    let warnings = summary["warnings"].to_string();
    assert!(warnings.contains(name), "no {name} in {warnings}");
}

#[test]
fn a_plant_with_another_delta_is_refused() {
    let (code, summary, mut plant) = run_pair("hs-delta", "lockstep", &["--delta", "0.03"]);
    assert_refused(code, &summary, "handshake_mismatch");
    let _ = plant.kill();
    let _ = plant.wait();
}

#[test]
fn a_lockstep_plant_under_a_realtime_run_is_refused() {
    let (code, summary, mut plant) = run_pair("hs-mode", "realtime", &["--mode", "lockstep"]);
    assert_refused(code, &summary, "handshake_mismatch");
    let _ = plant.kill();
    let _ = plant.wait();
}

/// Before the handshake, a plant that guessed Θ flagged IN_TARGET at θ = −0.6 and the
/// run ended "reached". Now the claim is checked against Θ.
#[test]
fn a_false_target_claim_is_refused_not_reached() {
    let (code, summary, mut plant) = run_pair("hs-theta", "lockstep", &["--claim-target-at", "3"]);
    assert_refused(code, &summary, "target_claim_mismatch");
    let _ = plant.kill();
    let _ = plant.wait();
}

/// Without liveness, a dead plant ended the run only at the wall-clock limit
/// (32.7 s realtime, 398 s lockstep). Now within the grace.
#[test]
fn a_dead_plant_ends_the_run_within_the_grace() {
    a_dead_plant_ends_the_run_within_the_grace_with("hs-dead", &[]);
}

/// A plant no node listing ever shows (here: its node has another name; in
/// a loaded run: it lived and died between two of the launcher's listings
/// and another process's listing removed its dead node first, which kept
/// a CI run waiting 400 s for the wall-clock limit): its report's pid
/// tells the launcher it is gone.
#[test]
fn a_dead_plant_no_listing_showed_ends_the_run_within_the_grace() {
    a_dead_plant_ends_the_run_within_the_grace_with("hs-unlisted", &["--unlisted"]);
}

fn a_dead_plant_ends_the_run_within_the_grace_with(name: &str, plant_args: &[&str]) {
    let id = run_id(name);
    let dir = temp_dir(&id);
    let mut args = vec!["--hang-at", "5"];
    args.extend(plant_args);
    let mut plant = python_plant(&id, &args);
    let launcher = external_launcher(&id, &dir, "lockstep", &[]);
    let names = ServiceNames::new(&id).unwrap();
    let node = create_node("test-watcher").unwrap();
    let commands = Receiver::<Command>::open(&node, &names.command, &COMMAND_QOS).unwrap();
    // The answer to sample 4 is what sends the plant into its hang (it
    // stops before publishing sample 5): the plant is killed while
    // hanging, not while a sample is in flight.
    wait_until("the answer to sample 4", WAIT, || {
        std::iter::from_fn(|| commands.receive().ok().flatten()).any(|c| c.answers_sequence >= 4)
    });
    plant.kill().unwrap();
    let killed = Instant::now();
    let _ = plant.wait();
    let output = launcher.wait_with_output().unwrap();
    let elapsed = killed.elapsed().as_secs_f64();
    let summary: serde_json::Value = serde_json::from_slice(&output.stdout).unwrap();
    assert_eq!(output.status.code(), Some(1), "{summary}");
    assert_eq!(summary["reached"], false);
    // Grace + liveness period + shutdown of controller and recorder.
    assert!(
        elapsed < PLANT_GRACE_S + 8.0,
        "the run ended {elapsed:.1} s after the plant died"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// The test plays a realtime plant: samples 0..=9, then 71 (a stall of 61
/// samples), then silence: the controller reports `sample_gap` and
/// `plant_stalled`.
#[test]
fn a_realtime_stall_is_reported() {
    let id = run_id("hs-stall");
    let dir = temp_dir(&id);
    let scenario_path = scenario_file(&dir, "policy = \"kaux\"\nmode = \"realtime\"\n");
    let delta = Scenario::load(&scenario_path).unwrap().params().delta;
    let plant = PlayedPlant::open(&id, "test-plant");
    let mut controller = plant.spawn_controller(&scenario_path, WAIT);
    let PlayedPlant {
        commands,
        events,
        states,
        ..
    } = plant;
    let sample = |k: u64| StateSample::new(k, k as f64 * delta, &[0.5, 0.0, 1.0], 0).unwrap();
    for k in (0..=9).chain([71]) {
        states.send(sample(k)).unwrap();
        let command = next(&commands, WAIT).expect("an answer");
        assert_eq!(command.answers_sequence, k);
        assert_eq!(command.status, command_status::APPLY);
    }
    let mut seen = Vec::new();
    wait_until("sample_gap and plant_stalled", WAIT, || {
        while let Ok(Some(e)) = events.receive() {
            seen.push((e.event_code(), e.sequence, e.text().to_string()));
        }
        let _ = events.wait(Duration::from_millis(50));
        [EventCode::SampleGap, EventCode::PlantStalled]
            .iter()
            .all(|c| seen.iter().any(|(code, _, _)| *code == Some(*c)))
    });
    let gap = seen
        .iter()
        .find(|(c, _, _)| *c == Some(EventCode::SampleGap))
        .unwrap();
    assert_eq!(gap.1, 71);
    assert!(gap.2.contains("9 -> 71"), "{}", gap.2);
    terminate(&controller);
    assert_eq!(wait_exit(&mut controller, WAIT), 0);
    let _ = std::fs::remove_dir_all(&dir);
}

/// The final-sample race: the launcher stopped the controller ~1 ms
/// after FINAL, and the controller answered the sample before it with a
/// stop of reason `stopping`. The controller now drains before it exits:
/// the final sample gets its own answer (reason `target_reached`).
#[test]
fn the_final_sample_is_answered_even_when_the_controller_is_stopped_at_once() {
    for round in 0..5 {
        let id = run_id(&format!("hs-final{round}"));
        let dir = temp_dir(&id);
        let scenario_path = scenario_file(&dir, "policy = \"kaux\"\nmode = \"lockstep\"\n");
        let delta = Scenario::load(&scenario_path).unwrap().params().delta;
        let names = ServiceNames::new(&id).unwrap();
        let node = create_node("test-plant").unwrap();
        let commands = Receiver::<Command>::open(&node, &names.command, &COMMAND_QOS).unwrap();
        let states = Sender::<StateSample>::open(&node, &names.state, &STATE_QOS).unwrap();
        let mut controller = spawn(&[
            "controller",
            "--run-id",
            &id,
            "--scenario",
            scenario_path.to_str().unwrap(),
        ]);
        wait_until("the controller", WAIT, || peers(&node, &names).1 > 0);
        let lockstep = state_flags::LOCKSTEP;
        let first = StateSample::new(0, 0.0, &[0.5, 0.0, 1.0], lockstep).unwrap();
        states.send(first).unwrap();
        assert_eq!(next(&commands, WAIT).unwrap().answers_sequence, 0);
        let flags = lockstep | state_flags::IN_TARGET | state_flags::FINAL;
        let last = StateSample::new(1, delta, &[0.01, 0.0, 0.1], flags).unwrap();
        states.send(last).unwrap();
        terminate(&controller);
        let answer = next(&commands, WAIT).expect("the final sample must be answered");
        assert_eq!(answer.answers_sequence, 1, "round {round}: {answer:?}");
        assert_eq!(answer.status, command_status::STOP);
        assert_eq!(answer.reason, EventCode::TargetReached as u32, "{answer:?}");
        assert_eq!(wait_exit(&mut controller, WAIT), 0);
        let _ = std::fs::remove_dir_all(&dir);
    }
}
