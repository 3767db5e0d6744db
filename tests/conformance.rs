//! `minmax-mpc conformance` against real plant processes: the built-in
//! simulator plant passes every rule in both modes, and a plant that
//! breaks one rule on purpose (`examples/conformance_fixture.rs`, built
//! here with `cargo build --release --example conformance_fixture`) fails
//! exactly that rule, with exit code 8. The Python example plant passes
//! in lockstep (the mode it supports).

mod ipc_support;

use ipc_support::*;
use std::collections::BTreeSet;
use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::sync::OnceLock;
use std::time::Duration;

const TIMEOUT: Duration = Duration::from_secs(120);

/// The fixture binary, built once per test process.
fn fixture() -> &'static PathBuf {
    static BUILT: OnceLock<PathBuf> = OnceLock::new();
    BUILT.get_or_init(|| {
        let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
        let manifest = concat!(env!("CARGO_MANIFEST_DIR"), "/Cargo.toml");
        let status = Command::new(cargo)
            .args(["build", "--release", "--example", "conformance_fixture"])
            .args(["--manifest-path", manifest])
            .status()
            .expect("running cargo build for the fixture");
        assert!(status.success(), "building the conformance fixture failed");
        // <target>/release/minmax-mpc → <target>/release/examples/…
        let path = PathBuf::from(BIN)
            .parent()
            .unwrap()
            .join("examples/conformance_fixture");
        assert!(path.exists(), "{} missing", path.display());
        path
    })
}

/// Starts the fixture plant with `fault` in run `id`.
fn start_fixture(id: &str, fault: &str) -> std::process::Child {
    Command::new(fixture())
        .args(["--run-id", id, "--fault", fault])
        .env("IOX2_LOG_LEVEL", "Error")
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .spawn()
        .unwrap()
}

/// Runs `conformance --json` with `args`; returns the exit code and the
/// table.
fn conformance(args: &[&str]) -> (i32, serde_json::Value) {
    let mut child = Command::new(BIN)
        .arg("conformance")
        .args(args)
        .arg("--json")
        .env("IOX2_LOG_LEVEL", "Error")
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    let code = wait_exit(&mut child, TIMEOUT);
    let mut text = String::new();
    std::io::Read::read_to_string(child.stdout.as_mut().unwrap(), &mut text).unwrap();
    let table = serde_json::from_str(&text).unwrap_or_else(|e| panic!("{e}: {text}"));
    (code, table)
}

fn failed_rules(table: &serde_json::Value) -> BTreeSet<String> {
    table["rules"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|r| r["result"] == "FAIL")
        .map(|r| r["rule"].as_str().unwrap().to_string())
        .collect()
}

fn results(table: &serde_json::Value) -> Vec<(String, String)> {
    table["rules"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| {
            (
                r["rule"].as_str().unwrap().to_string(),
                r["result"].as_str().unwrap().to_string(),
            )
        })
        .collect()
}

/// The fixture with `fault` under `conformance --plant external`; returns
/// the exit code and the table.
fn check_fixture(test: &str, mode: &str, fault: &str) -> (i32, serde_json::Value) {
    let id = run_id(test);
    let mut plant = start_fixture(&id, fault);
    let outcome = conformance(&["--plant", "external", "--run-id", &id, "--mode", mode]);
    let _ = wait_status(&mut plant, TIMEOUT);
    outcome
}

fn assert_fails_exactly(test: &str, mode: &str, fault: &str, rules: &[&str]) {
    let (code, table) = check_fixture(test, mode, fault);
    let expected: BTreeSet<String> = rules.iter().map(|r| r.to_string()).collect();
    assert_eq!(
        failed_rules(&table),
        expected,
        "{fault} in {mode}: {table:#}"
    );
    assert_eq!(code, 8, "a failed rule exits 8: {table}");
    assert_eq!(table["passed"], false);
}

#[test]
fn the_simulator_plant_passes_every_rule_in_lockstep() {
    let id = run_id("conf-sim-ls");
    let (code, table) = conformance(&["--plant", "sim", "--run-id", &id, "--mode", "lockstep"]);
    assert_eq!(code, 0, "{table:#}");
    for (rule, result) in results(&table) {
        let expected = if rule == "watchdog" { "n/a" } else { "PASS" };
        assert_eq!(result, expected, "{rule}: {table:#}");
    }
    assert_eq!(table["plant"], "minmax-mpc plant");
}

#[test]
fn the_simulator_plant_passes_every_rule_in_realtime() {
    let id = run_id("conf-sim-rt");
    let (code, table) = conformance(&["--plant", "sim", "--run-id", &id, "--mode", "realtime"]);
    assert_eq!(code, 0, "{table:#}");
    assert!(
        results(&table).iter().all(|(_, r)| r == "PASS"),
        "{table:#}"
    );
}

#[test]
fn a_faithful_external_plant_passes_in_both_modes() {
    for mode in ["lockstep", "realtime"] {
        let (code, table) = check_fixture("conf-none", mode, "none");
        assert_eq!(failed_rules(&table), BTreeSet::new(), "{mode}: {table:#}");
        assert_eq!(code, 0);
    }
}

#[test]
fn a_plant_with_another_delta_fails_the_handshake_and_the_time_rule() {
    assert_fails_exactly(
        "conf-delta",
        "lockstep",
        "wrong-delta",
        &["handshake", "sequence and time"],
    );
}

#[test]
fn a_plant_that_ignores_stop_fails_the_stop_rule() {
    for mode in ["lockstep", "realtime"] {
        assert_fails_exactly("conf-stop", mode, "ignore-stop", &["stop"]);
    }
}

#[test]
fn a_false_in_target_claim_fails_the_flags_rule() {
    assert_fails_exactly("conf-target", "lockstep", "false-target", &["flags"]);
}

#[test]
fn a_plant_without_a_watchdog_fails_the_watchdog_rule() {
    assert_fails_exactly("conf-wd", "realtime", "no-watchdog", &["watchdog"]);
}

#[test]
fn a_plant_that_takes_stale_commands_fails_the_stale_rule() {
    for mode in ["lockstep", "realtime"] {
        assert_fails_exactly(
            "conf-stale",
            mode,
            "accept-stale",
            &["stale and future commands"],
        );
    }
}

#[test]
fn a_plant_node_named_otherwise_fails_the_naming_rule() {
    assert_fails_exactly(
        "conf-name",
        "lockstep",
        "wrong-name",
        &["naming and shutdown"],
    );
}

/// The Python example plant (`examples/python_plant` on the `python/`
/// package) under `conformance --plant external`, in both modes.
#[test]
fn the_python_example_plant_passes_in_both_modes() {
    for mode in ["lockstep", "realtime"] {
        let id = run_id(&format!("conf-py-{mode}"));
        let mut plant = python_script("examples/python_plant/plant.py")
            .args(["--run-id", &id])
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .spawn()
            .unwrap();
        let (code, table) = conformance(&["--plant", "external", "--run-id", &id, "--mode", mode]);
        let _ = wait_status(&mut plant, TIMEOUT);
        assert_eq!(failed_rules(&table), BTreeSet::new(), "{mode}: {table:#}");
        assert_eq!(code, 0, "{mode}");
    }
}

/// The controller checks LEFT_X and TIME_LIMIT claims as it does IN_TARGET:
/// a false one under `minmax-mpc run` is a named error event and a refused
/// run (exit 6), never "left X" or "time limit".
#[test]
fn false_left_x_and_time_limit_claims_are_refused_by_the_controller() {
    for (fault, event) in [
        ("false-left-x", "left_x_claim_mismatch"),
        ("early-time-limit", "time_limit_claim_mismatch"),
    ] {
        let id = run_id("conf-claim");
        let dir = temp_dir(&id);
        let mut plant = start_fixture(&id, fault);
        let mut launcher = spawn(&[
            "run",
            "--plant",
            "external",
            "--mode",
            "lockstep",
            "--policy",
            "kaux",
            // Far from the rim of X (the demo's default x0 is on it, where
            // a LEFT_X claim is possible and so is not refused).
            "--x0=-0.5,0.3,0",
            "--run-id",
            &id,
            "--output-dir",
            dir.to_str().unwrap(),
            "--json",
        ]);
        let code = wait_exit(&mut launcher, TIMEOUT);
        let mut text = String::new();
        std::io::Read::read_to_string(launcher.stdout.as_mut().unwrap(), &mut text).unwrap();
        let summary: serde_json::Value = serde_json::from_str(&text).unwrap_or_default();
        let _ = plant.kill();
        let _ = plant.wait();
        let _ = std::fs::remove_dir_all(&dir);
        assert_eq!(code, 6, "{fault}: a refused run exits 6: {summary}");
        assert_eq!(summary["reached"], false, "{summary}");
        let warnings = summary["warnings"].to_string();
        assert!(
            warnings.contains(event),
            "{fault}: no {event} in {warnings}"
        );
    }
}

#[test]
fn too_short_a_run_is_bad_input() {
    let output = Command::new(BIN)
        .args(["conformance", "--plant", "sim", "--t-max", "0.2"])
        .env("IOX2_LOG_LEVEL", "Error")
        .output()
        .unwrap();
    assert_eq!(output.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(stderr.contains("--t-max 0.2"), "{stderr}");
}
