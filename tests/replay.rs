//! `minmax-mpc replay` against a real recording: a lockstep run of the
//! three real processes is recorded once, then replayed to a controller the
//! replay starts itself — with the recorded configuration (no difference,
//! exit 0) and with `k_aux` instead of the MPC (exactly the samples where
//! `k_aux` disagrees with the recorded MPC command differ, exit 5) — and to
//! an external controller started by hand; bad inputs exit 2 naming the file
//! or the channel.

mod ipc_support;

use ipc_support::replay::{
    assert_replayed_identically, listed_differences, samples_where_policy_differs,
};
use ipc_support::{run_id, scenario_file, spawn, temp_dir, terminate, wait_exit, BIN};
use recorder::read::read_run;
use shared::model::k_aux;
use shared::scenario::Scenario;
use shared::unicycle::Unicycle;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::OnceLock;
use std::time::Duration;

/// One recorded lockstep MPC run (N_c = 2, default start state, reaches Θ
/// in about 46 samples), shared by the tests of this file.
fn recording() -> &'static Path {
    static FILE: OnceLock<PathBuf> = OnceLock::new();
    FILE.get_or_init(|| {
        let id = run_id("replay-rec");
        let dir = temp_dir(&id);
        let output = Command::new(BIN)
            .args(["run", "--mode", "lockstep", "--policy", "mpc", "--nc", "2"])
            .args(["--t-max", "2.0", "--quiet", "--run-id", &id, "--output-dir"])
            .arg(&dir)
            .env("IOX2_LOG_LEVEL", "Error")
            .output()
            .expect("run the launcher");
        let file = dir.join(&id).join(format!("{id}.mcap"));
        assert!(
            matches!(output.status.code(), Some(0 | 3)) && file.exists(),
            "run failed: {:?}\n{}",
            output.status,
            String::from_utf8_lossy(&output.stderr)
        );
        file
    })
}

/// `(exit code, stdout, stderr)` of `minmax-mpc <args>`.
fn minmax(args: &[&str]) -> (Option<i32>, String, String) {
    let output = Command::new(BIN)
        .args(args)
        .env("IOX2_LOG_LEVEL", "Error")
        .output()
        .expect("run minmax-mpc");
    (
        output.status.code(),
        String::from_utf8_lossy(&output.stdout).into_owned(),
        String::from_utf8_lossy(&output.stderr).into_owned(),
    )
}

fn replay_json(extra: &[&str]) -> (Option<i32>, serde_json::Value, String) {
    let file = recording().display().to_string();
    let mut args = vec!["replay", file.as_str(), "--json", "--quiet"];
    args.extend_from_slice(extra);
    let (code, stdout, stderr) = minmax(&args);
    let summary = serde_json::from_str(&stdout)
        .unwrap_or_else(|e| panic!("no JSON summary ({e}): {stdout}\n{stderr}"));
    (code, summary, stderr)
}

#[test]
fn replaying_a_lockstep_run_with_the_recorded_controller_finds_no_difference() {
    let recorded = read_run(recording()).expect("readable");
    let (code, summary, stderr) = replay_json(&[]);
    assert_eq!(code, Some(0), "{summary:#}\n{stderr}");
    let states = recorded.states.len() as u64;
    assert!(states > 10, "{states} samples recorded");
    assert_eq!(summary["samples_in_file"], states);
    // Lockstep: every sample was answered, so every one is replayed and compared.
    assert_replayed_identically(&summary, states);
    assert_eq!(summary["max_abs_du"], 0.0);
}

#[test]
fn replaying_against_k_aux_reports_exactly_the_samples_where_it_disagrees() {
    let recorded = read_run(recording()).expect("readable");
    let scenario = Scenario::from_toml_str(
        recorded
            .scenario_toml
            .as_deref()
            .expect("scenario attached"),
    )
    .expect("valid scenario");
    let model = Unicycle::new(scenario.params()).expect("model");
    // Independently of the replay: where does k_aux differ from the MPC's
    // recorded command? (The final sample is answered by a stop either way.)
    let expected = samples_where_policy_differs(&recorded, |sample| {
        let x = Unicycle::state(sample.state[0], sample.state[1], sample.state[2]);
        let u = k_aux(&model, &x);
        vec![u[0], u[1]]
    });
    assert!(
        !expected.is_empty(),
        "this recording should contain MPC commands that k_aux would not give"
    );

    let (code, summary, stderr) = replay_json(&["--policy", "kaux", "--show", "1000"]);
    assert_eq!(code, Some(5), "{summary:#}\n{stderr}");
    assert_eq!(summary["commands_differing"], expected.len() as u64);
    assert_eq!(listed_differences(&summary), expected);
    assert_eq!(summary["max_abs_du"], 2.0, "bang-bang controls differ by 2");
    assert_eq!(summary["identical"], false);
    assert_eq!(summary["policy"], "kaux");

    let (code, text, _) = minmax(&[
        "replay",
        &recording().display().to_string(),
        "--policy",
        "kaux",
        "--show",
        "2",
        "--quiet",
    ]);
    assert_eq!(code, Some(5));
    assert!(
        text.contains(&format!("differing: {}", expected.len())),
        "{text}"
    );
    assert!(text.contains(&format!("k = {:>6}", expected[0])), "{text}");
    assert!(text.contains("result: DIFFERENT"), "{text}");
}

#[test]
fn bad_inputs_exit_2_and_name_the_file_or_the_channel() {
    let dir = temp_dir(&run_id("replay-bad"));
    let missing = dir.join("missing.mcap");
    let text = dir.join("text.mcap");
    std::fs::write(&text, "this is not an MCAP file, just some text").expect("write");
    let foreign = dir.join("foreign.mcap");
    {
        let file = std::io::BufWriter::new(std::fs::File::create(&foreign).expect("create"));
        let mut writer = mcap::Writer::new(file).expect("writer");
        let channel = writer
            .add_channel(0, "/other", "json", &Default::default())
            .expect("channel");
        let header = mcap::records::MessageHeader {
            channel_id: channel,
            sequence: 0,
            log_time: 0,
            publish_time: 0,
        };
        writer
            .write_to_known_channel(&header, b"{}")
            .expect("message");
        writer.finish().expect("finish");
    }
    for (file, named) in [
        (&missing, missing.display().to_string()),
        (&text, text.display().to_string()),
        (&foreign, "/plant/state".to_string()),
    ] {
        let (code, _, stderr) = minmax(&["replay", &file.display().to_string()]);
        assert_eq!(code, Some(2), "{}: {stderr}", file.display());
        assert!(stderr.contains(&file.display().to_string()), "{stderr}");
        assert!(stderr.contains(&named), "{stderr}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn an_external_controller_started_by_hand_is_replayed_against() {
    let recorded = read_run(recording()).expect("readable");
    let id = run_id("replay-ext");
    let dir = temp_dir(&id);
    let scenario = scenario_file(&dir, recorded.scenario_toml.as_deref().expect("attached"));
    let mut replay = Command::new(BIN)
        .arg("replay")
        .arg(recording())
        .args([
            "--controller",
            "external",
            "--run-id",
            &id,
            "--json",
            "--quiet",
        ])
        .args(["--connect-timeout-s", "20"])
        .env("IOX2_LOG_LEVEL", "Error")
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .expect("spawn replay");
    // Started after the replay, as a user would; the replay waits for it.
    let mut controller = spawn(&[
        "controller",
        "--run-id",
        &id,
        "--scenario",
        &scenario.display().to_string(),
    ]);
    let code = wait_exit(&mut replay, Duration::from_secs(30));
    terminate(&controller);
    let _ = wait_exit(&mut controller, Duration::from_secs(10));
    let mut stdout = String::new();
    std::io::Read::read_to_string(&mut replay.stdout.take().expect("stdout"), &mut stdout)
        .expect("read");
    let summary: serde_json::Value = serde_json::from_str(&stdout).expect("JSON summary");
    assert_eq!(code, 0, "{summary:#}");
    assert_eq!(summary["controller"], "external");
    assert_eq!(summary["run_id"], id.as_str());
    assert_eq!(summary["commands_compared"], recorded.states.len() as u64);
    assert_eq!(summary["commands_differing"], 0);
    let _ = std::fs::remove_dir_all(&dir);
}
