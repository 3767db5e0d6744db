//! The Python plant (`examples/python_plant` on the `python/` package)
//! under the real `minmax-mpc run --plant external`: it reaches Θ in
//! lockstep and in realtime with δ, x0 and Θ from the handshake, and it
//! survives being killed mid-run and started again (checked in the MCAP
//! with the Python `mcap` reader). Also runs the package's own unit tests.

mod ipc_support;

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
    wait_until("sample 10", Duration::from_secs(30), || {
        std::iter::from_fn(|| states.receive().ok().flatten()).any(|s| s.sequence >= 10)
    });
    plant.kill().unwrap();
    let _ = plant.wait();
    let killed = Instant::now();
    std::thread::sleep(Duration::from_millis(500));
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
