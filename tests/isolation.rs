//! Isolation of runs on one host: two runs started at the same time with
//! different run ids do not exchange a single sample, a process of one run
//! does not attach to another run's services, and the iceoryx2 files behind
//! the services are private to the user who runs them (`docs/bad-input.md`,
//! "Who can read the shared memory").

mod ipc_support;

use ipc_support::fuzz::KillOnDrop;
use ipc_support::*;
use recorder::read::read_run;
use shared::contract::ports::{create_node, port_counts, Receiver, Sender};
use shared::contract::{
    command_status, state_flags, Command, ServiceNames, StateSample, COMMAND_QOS, STATE_QOS,
};
use std::io::Read;
use std::os::unix::fs::PermissionsExt;
use std::path::Path;
use std::time::Duration;

const WAIT: Duration = Duration::from_secs(60);

fn launch(id: &str, x0: &str, output_dir: &Path) -> KillOnDrop {
    KillOnDrop(spawn(&[
        "run",
        "--mode",
        "realtime",
        "--policy",
        "kaux",
        "--x0",
        x0,
        "--t-max",
        "15",
        "--run-id",
        id,
        "--output-dir",
        output_dir.to_str().unwrap(),
        "--json",
        "--quiet",
    ]))
}

fn summary(child: &mut KillOnDrop) -> serde_json::Value {
    let mut text = String::new();
    child
        .stdout
        .take()
        .unwrap()
        .read_to_string(&mut text)
        .unwrap();
    let code = wait_exit(child, WAIT);
    assert_eq!(code, 0, "run failed: {text}");
    serde_json::from_str(&text).unwrap()
}

#[test]
fn two_simultaneous_runs_record_only_their_own_samples() {
    let (a, b) = (run_id("iso-a"), run_id("iso-b"));
    let dir = temp_dir(&a);
    // Realtime, so both runs last seconds and surely overlap.
    let x0 = [[0.6, 0.2, 1.0], [-0.5, -0.4, -2.0]];
    let mut runs = [
        launch(&a, "0.6,0.2,1.0", &dir),
        launch(&b, "-0.5,-0.4,-2.0", &dir),
    ];
    let summaries = [summary(&mut runs[0]), summary(&mut runs[1])];
    let recordings: Vec<_> = [&a, &b]
        .iter()
        .map(|id| read_run(&dir.join(id).join(format!("{id}.mcap"))).expect("readable MCAP"))
        .collect();
    for (i, (run, summary)) in recordings.iter().zip(&summaries).enumerate() {
        assert_eq!(summary["reached"], true, "{summary}");
        let last = summary["final_sequence"].as_u64().unwrap();
        let sequences: Vec<u64> = run.states.iter().map(|s| s.sequence).collect();
        assert_eq!(
            sequences,
            (0..=last).collect::<Vec<_>>(),
            "run {i}: exactly its own samples 0..={last}, once each"
        );
        assert_eq!(
            run.states[0].state(),
            &x0[i],
            "run {i} starts at its own x0"
        );
        assert!(
            run.commands.iter().all(|c| c.answers_sequence <= last),
            "run {i}: a command answers a sample it never had"
        );
    }
    let other_states = |i: usize| -> Vec<Vec<u64>> {
        recordings[i]
            .states
            .iter()
            .map(|s| s.state().iter().map(|v| v.to_bits()).collect())
            .collect()
    };
    let (sa, sb) = (other_states(0), other_states(1));
    assert!(
        sa.iter().all(|s| !sb.contains(s)),
        "a state of one run appears in the other"
    );
    println!(
        "isolation: run A {} samples, run B {} samples, no state shared",
        sa.len(),
        sb.len()
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_controller_of_one_run_never_attaches_to_another_runs_plant() {
    let (a, b) = (run_id("iso-ctl"), run_id("iso-plant"));
    let dir = temp_dir(&b);
    let scenario = scenario_file(&dir, "mode = \"lockstep\"\npolicy = \"kaux\"\n");
    let (names_a, names_b) = (
        ServiceNames::new(&a).unwrap(),
        ServiceNames::new(&b).unwrap(),
    );
    let node = create_node("isolation-test").unwrap();
    let commands_a = Receiver::<Command>::open(&node, &names_a.command, &COMMAND_QOS).unwrap();
    let states_a = Sender::<StateSample>::open(&node, &names_a.state, &STATE_QOS).unwrap();
    let scenario_arg = scenario.to_str().unwrap();
    let mut plant_b = KillOnDrop(spawn(&[
        "plant",
        "--run-id",
        &b,
        "--scenario",
        scenario_arg,
    ]));
    let mut controller_a = KillOnDrop(spawn(&[
        "controller",
        "--run-id",
        &a,
        "--scenario",
        scenario_arg,
    ]));
    let b_ports = || {
        let (state_subscribers, state_publishers) =
            port_counts::<StateSample>(&node, &names_b.state, &STATE_QOS).unwrap();
        let (_, command_publishers) =
            port_counts::<Command>(&node, &names_b.command, &COMMAND_QOS).unwrap();
        (state_subscribers, state_publishers, command_publishers)
    };
    wait_until("plant B and controller A", WAIT, || {
        b_ports().1 > 0 && peers(&node, &names_a).1 > 0
    });
    // Controller A is alive and answers its own run...
    states_a
        // A lockstep run's samples carry the LOCKSTEP flag (the controller
        // refuses a sample whose flag contradicts the scenario's mode).
        .send(StateSample::new(0, 0.0, &[0.5, 0.0, 1.0], state_flags::LOCKSTEP).unwrap())
        .unwrap();
    let answer = next(&commands_a, WAIT).expect("controller A answers run A");
    assert_eq!(answer.status, command_status::APPLY);
    // ...and has attached nothing to run B: plant B has no reader and no
    // controller.
    assert_eq!(
        b_ports(),
        (0, 1, 0),
        "(B state subscribers, B state publishers, B command publishers)"
    );
    print_iceoryx2_files();
    assert_private_files();
    // Plant B's newest sample (history 1, delivered to a late reader) is
    // still its first: no command of run A reached it.
    let states_b = Receiver::<StateSample>::open(&node, &names_b.state, &STATE_QOS).unwrap();
    let newest = next(&states_b, WAIT).expect("plant B's current sample");
    assert_eq!(newest.sequence, 0, "plant B advanced: {newest:?}");
    terminate(&controller_a);
    assert_eq!(wait_exit(&mut controller_a, WAIT), 0);
    terminate(&plant_b);
    wait_exit(&mut plant_b, WAIT);
    let _ = std::fs::remove_dir_all(&dir);
}

/// Every iceoryx2 file under `/dev/shm` and the iceoryx2 root path.
fn iceoryx2_files() -> Vec<(std::path::PathBuf, u32, bool)> {
    let mut out = Vec::new();
    let mut stack = vec![Path::new("/tmp/iceoryx2").to_path_buf()];
    if let Ok(entries) = std::fs::read_dir("/dev/shm") {
        for entry in entries.flatten() {
            if entry.file_name().to_string_lossy().starts_with("iox2_") {
                stack.push(entry.path());
            }
        }
    }
    while let Some(path) = stack.pop() {
        // Files of other processes come and go while we look: skip those.
        let Ok(meta) = std::fs::symlink_metadata(&path) else {
            continue;
        };
        if meta.is_dir() {
            if let Ok(entries) = std::fs::read_dir(&path) {
                stack.extend(entries.flatten().map(|e| e.path()));
            }
        }
        out.push((path, meta.permissions().mode() & 0o7777, meta.is_dir()));
    }
    out
}

fn print_iceoryx2_files() {
    let mut modes = std::collections::BTreeMap::<String, usize>::new();
    for (path, mode, dir) in iceoryx2_files() {
        let name = path
            .file_name()
            .unwrap_or_default()
            .to_string_lossy()
            .to_string();
        let kind = name
            .rsplit('.')
            .next()
            .filter(|k| *k != name)
            .unwrap_or(if dir { "dir" } else { "file" });
        *modes.entry(format!("{:o} {}", mode, kind)).or_default() += 1;
    }
    println!("iceoryx2 files during a run (mode kind: count): {modes:?}");
}

/// Data, service and node files are the owner's alone; only the one
/// global management file (the node id counter, 16 bytes) is shared.
fn assert_private_files() {
    for (path, mode, dir) in iceoryx2_files() {
        let name = path.to_string_lossy();
        if name.ends_with(".global_mgmt") {
            continue;
        }
        if dir {
            assert_eq!(
                mode & 0o022,
                0,
                "{name}: writable by group/others ({mode:o})"
            );
        } else {
            assert_eq!(mode & 0o077, 0, "{name}: open to group/others ({mode:o})");
        }
    }
}
