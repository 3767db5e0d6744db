//! The Python plant (`examples/python_plant` on the `python/` package)
//! under the real `minmax-mpc run --plant external`: it reaches Θ in
//! lockstep and in realtime with δ, x0 and Θ from the handshake, and it
//! survives being killed mid-run and started again (checked in the MCAP
//! with the Python `mcap` reader). Also runs the package's own unit tests.

mod ipc_support;

use ipc_support::load::CpuHogs;
use ipc_support::*;
use std::process::{Child, Stdio};
use std::time::{Duration, Instant};

const X0: &str = "0.6,0.2,1.0";

fn python_plant(id: &str) -> Child {
    python_script("examples/python_plant/plant.py")
        .args(["--run-id", id])
        .stdout(Stdio::piped())
        .spawn()
        .unwrap()
}

fn assert_reached(summary: &serde_json::Value, code: Option<i32>) {
    assert_eq!(code, Some(0), "{summary}");
    assert_eq!(summary["reached"], true, "{summary}");
    assert!(
        summary["final_sequence"].as_u64().unwrap() > 10,
        "{summary}"
    );
    let warnings = summary["warnings"].to_string();
    assert!(!warnings.contains("mismatch"), "{warnings}");
    assert!(
        !warnings.contains("x0_differs"),
        "x0 from the handshake: {warnings}"
    );
}

fn reaches_the_target(mode: &str) {
    let id = run_id(&format!("python-{mode}"));
    let dir = temp_dir(&id);
    let mut plant = python_plant(&id);
    let launcher = external_launcher(&id, &dir, mode, &["--x0", X0]);
    let plant_code = wait_exit(&mut plant, Duration::from_secs(60));
    let output = launcher.wait_with_output().unwrap();
    let summary: serde_json::Value = serde_json::from_slice(&output.stdout).unwrap();
    assert_eq!(plant_code, 0, "the Python plant did not reach Θ: {summary}");
    assert_reached(&summary, output.status.code());
    // The controller confirmed the plant's own report (the handshake).
    let (_, events) = recorded(&dir.join(&id).join(format!("{id}.mcap")));
    let confirmed = events
        .iter()
        .find(|e| e.contains("handshake_confirmed"))
        .unwrap_or_else(|| panic!("no handshake_confirmed in {events:?}"));
    assert!(confirmed.contains("python plant.py"), "{confirmed}");
    assert!(confirmed.contains(&format!("{mode} mode")), "{confirmed}");
    let overruns = events
        .iter()
        .filter(|e| e.contains("deadline_overrun"))
        .count();
    eprintln!(
        "{mode}: {overruns} deadline_overrun events, final sample {}",
        summary["final_sequence"]
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_python_plant_reaches_the_target_in_lockstep() {
    reaches_the_target("lockstep");
}

#[test]
fn the_python_plant_reaches_the_target_in_realtime() {
    reaches_the_target("realtime");
}

/// The state sequence numbers and the event names of a recording, read
/// with the Python `mcap` package (independent of our recorder).
fn recorded(mcap: &std::path::Path) -> (Vec<u64>, Vec<String>) {
    const SCRIPT: &str = r#"
import json, sys
from mcap.reader import make_reader
states, events = [], []
with open(sys.argv[1], "rb") as f:
    for _, channel, message in make_reader(f).iter_messages(topics=["/plant/state", "/events"]):
        data = json.loads(message.data)
        if channel.topic == "/plant/state":
            states.append(data["sequence"])
        else:
            events.append(data)
json.dump({"states": states, "events": events}, sys.stdout)
"#;
    let output = std::process::Command::new(python())
        .args(["-c", SCRIPT])
        .arg(mcap)
        .output()
        .unwrap();
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let value: serde_json::Value = serde_json::from_slice(&output.stdout).unwrap();
    let states = value["states"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s.as_u64().unwrap())
        .collect();
    let events = value["events"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| e.to_string())
        .collect();
    (states, events)
}

/// Kill the Python plant (SIGKILL) after sample 10, start it again within
/// the launcher's 3 s grace: the controller takes the new plant's samples
/// (from 0 again, a new node and publisher), the run reaches Θ and the
/// recording shows both lives with `peer_gone` and `peer_appeared`.
fn survives_a_restart(mode: &str) {
    let id = run_id(&format!("python-restart-{mode}"));
    let dir = temp_dir(&id);
    let mut plant = python_plant(&id);
    let launcher = external_launcher(&id, &dir, mode, &["--x0", X0]);
    let names = shared::contract::ServiceNames::new(&id).unwrap();
    let node = shared::contract::ports::create_node("test-watcher").unwrap();
    let states = shared::contract::ports::Receiver::<shared::contract::StateSample>::open(
        &node,
        &names.state,
        &shared::contract::STATE_QOS,
    )
    .unwrap();
    let events = shared::contract::ports::Receiver::<shared::contract::Event>::open(
        &node,
        &names.events,
        &shared::contract::EVENTS_QOS,
    )
    .unwrap();
    wait_until("sample 10", Duration::from_secs(30), || {
        std::iter::from_fn(|| states.receive().ok().flatten()).any(|s| s.sequence >= 10)
    });
    plant.kill().unwrap();
    let _ = plant.wait();
    let killed = Instant::now();
    // The new plant starts once the run has seen the old one die (the
    // `peer_gone` the recording must show), not after a guessed pause.
    wait_until(
        "peer_gone of the killed plant",
        Duration::from_secs(30),
        || {
            std::iter::from_fn(|| events.receive().ok().flatten())
                .any(|e| e.event_code() == Some(shared::contract::EventCode::PeerGone))
        },
    );
    let mut plant = python_plant(&id);
    let plant_code = wait_exit(&mut plant, Duration::from_secs(60));
    let output = launcher.wait_with_output().unwrap();
    let summary: serde_json::Value = serde_json::from_slice(&output.stdout).unwrap();
    assert_eq!(
        plant_code, 0,
        "the restarted plant did not reach Θ: {summary}"
    );
    assert_reached(&summary, output.status.code());
    assert!(killed.elapsed() < Duration::from_secs(60));

    let (sequences, events) = recorded(&dir.join(&id).join(format!("{id}.mcap")));
    let restart = sequences
        .windows(2)
        .position(|w| w[1] < w[0])
        .unwrap_or_else(|| panic!("no restart in the recorded sequence: {sequences:?}"));
    assert!(sequences[restart] >= 10, "{sequences:?}");
    assert_eq!(sequences[restart + 1], 0, "the new plant starts at 0");
    // After the restart, one sample per number up to the final one.
    let after = &sequences[restart + 1..];
    assert!(
        after
            .windows(2)
            .all(|w| w[1] == w[0] + 1 || mode == "realtime"),
        "{after:?}"
    );
    assert_eq!(
        *after.last().unwrap(),
        summary["final_sequence"].as_u64().unwrap()
    );
    for name in ["peer_gone", "peer_appeared"] {
        assert!(
            events
                .iter()
                .any(|e| e.contains(name) && e.contains("plant")),
            "no {name} event for the plant in {events:?}"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_python_plant_survives_a_restart_in_lockstep() {
    survives_a_restart("lockstep");
}

#[test]
fn the_python_plant_survives_a_restart_in_realtime() {
    survives_a_restart("realtime");
}

/// The package's pure-Python tests (layout against Rust's, command checks,
/// watchdog, Θ/X) with `unittest` from the venv.
#[test]
fn python_package_unit_tests_pass() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let output = std::process::Command::new(python())
        .args(["-m", "unittest", "discover", "-s"])
        .arg(root.join("python/tests"))
        .env("PYTHONPATH", root.join("python"))
        .env("PYTHONDONTWRITEBYTECODE", "1")
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&output.stderr);
    assert!(output.status.success(), "{text}");
    assert!(text.contains("OK"), "{text}");
}

/// The Python lockstep plant honours the recorder's backpressure
/// (`RecorderBackpressure` in python/minmax_mpc_plant/runtime.py, the
/// semantics of shared::contract::backpressure): a fast lockstep run (a
/// plant that never ends in Θ, thousands of samples per second) under two
/// busy-loop CPU hogs, with the recorder SIGSTOPped for 1.5 s mid-run — a
/// plant that did not wait would publish far more than the recorder's
/// 1024-sample buffers meanwhile — records every sample, counted with the
/// Python `mcap` reader.
#[test]
fn the_python_lockstep_plant_waits_for_the_recorder_and_loses_no_sample() {
    let hogs = CpuHogs::start(2);
    let id = run_id("python-lossless");
    let dir = temp_dir(&id);
    // 6000 samples at the default δ.
    let scenario = scenario_file(&dir, LOSSLESS_SCENARIO);
    let scenario = scenario.to_str().unwrap();
    let file = dir.join("run.mcap");
    let mut recorder = spawn_lingering_recorder(&id, &file, scenario);
    // The controller and the plant start once the recorder subscribes to
    // the states (so it sees the first one), not after a guessed pause.
    let names = shared::contract::ServiceNames::new(&id).unwrap();
    let witness = shared::contract::ports::create_node("test-lossless-witness").unwrap();
    wait_until(
        "the recorder's state subscriber",
        Duration::from_secs(30),
        || {
            shared::contract::ports::port_counts::<shared::contract::StateSample>(
                &witness,
                &names.state,
                &shared::contract::STATE_QOS,
            )
            .is_ok_and(|(subscribers, _)| subscribers >= 1)
        },
    );
    let mut controller = spawn(&["controller", "--run-id", &id, "--scenario", scenario]);
    let mut plant = python_script("tests/python_plant/fast_lockstep_plant.py")
        .args(["--run-id", &id])
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    // A failed assertion must not leave the run's processes behind.
    struct StopOnDrop(Vec<u32>);
    impl Drop for StopOnDrop {
        fn drop(&mut self) {
            for pid in &self.0 {
                for signal in ["-CONT", "-TERM"] {
                    let _ = std::process::Command::new("kill")
                        .args([signal, &pid.to_string()])
                        .stderr(Stdio::null())
                        .status();
                }
            }
        }
    }
    let _stop_on_drop = StopOnDrop(vec![recorder.id(), controller.id(), plant.id()]);
    // Once the run is going, stop the recorder for 1.5 s (below the 2 s
    // after which the plant gives up waiting).
    let names = shared::contract::ServiceNames::new(&id).unwrap();
    let node = shared::contract::ports::create_node("python-lossless-watcher").unwrap();
    let states = shared::contract::ports::Receiver::<shared::contract::StateSample>::open(
        &node,
        &names.state,
        &shared::contract::STATE_QOS,
    )
    .unwrap();
    wait_until("sample 500", Duration::from_secs(60), || {
        std::iter::from_fn(|| states.receive().ok().flatten()).any(|s| s.sequence >= 500)
    });
    let signal = |name: &str| {
        let status = std::process::Command::new("kill")
            .args([name, &recorder.id().to_string()])
            .status()
            .unwrap();
        assert!(status.success());
    };
    let started = Instant::now();
    signal("-STOP");
    std::thread::sleep(Duration::from_millis(1500));
    signal("-CONT");
    let plant_code = wait_exit(&mut plant, Duration::from_secs(300));
    let wall = started.elapsed().as_secs_f64();
    let mut stdout = String::new();
    use std::io::Read;
    plant
        .stdout
        .take()
        .unwrap()
        .read_to_string(&mut stdout)
        .unwrap();
    assert_eq!(plant_code, 3, "time limit expected: {stdout}");
    assert_eq!(wait_exit(&mut recorder, Duration::from_secs(30)), 0);
    terminate(&controller);
    let _ = wait_exit(&mut controller, Duration::from_secs(10));
    hogs.stop();
    let samples: u64 = stdout
        .lines()
        .find_map(|l| l.strip_prefix("samples "))
        .and_then(|n| n.trim().parse().ok())
        .unwrap_or_else(|| panic!("no sample count in {stdout:?}"));
    assert!(samples > 5000, "{samples}");
    // How fast the plant ran (a plant that did not wait would have
    // published about this rate × 1.5 s while the recorder was stopped).
    eprintln!(
        "{samples} samples; ≈ {:.0} samples/s from the stop to the end (stop included)",
        (samples - 500) as f64 / wall
    );
    let (sequences, events) = recorded(&file);
    let expected: Vec<u64> = (0..samples).collect();
    assert_eq!(
        sequences.len() as u64,
        samples,
        "the file misses {} of {samples} states",
        samples as i64 - sequences.len() as i64
    );
    assert_eq!(sequences, expected);
    assert!(
        !events.iter().any(|e| e.contains("recorder_behind")),
        "the plant gave up waiting: {events:?}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
