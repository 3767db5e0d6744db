//! A stray EINTR is not a termination: SIGSTOP then SIGCONT of the plant
//! and of the controller in the middle of a realtime run. A stopped process
//! wakes with its wait interrupted (a socket wait with a timeout returns
//! EINTR after a stop, with no signal handler involved); iceoryx2 reports
//! any EINTR as an interrupt, which a process must not take for SIGINT or
//! SIGTERM. The run must go on to its end: the plant may hold u = 0 on a
//! stale command meanwhile (its watchdog), but neither process exits as if
//! it had been told to stop.

mod ipc_support;

use ipc_support::*;
use std::process::{Command as Process, Stdio};
use std::time::Duration;

fn controller_pid(launcher: u32) -> u32 {
    let children =
        std::fs::read_to_string(format!("/proc/{launcher}/task/{launcher}/children")).unwrap();
    children
        .split_whitespace()
        .filter_map(|pid| pid.parse::<u32>().ok())
        .find(|pid| {
            std::fs::read(format!("/proc/{pid}/cmdline"))
                .map(|c| c.split(|b| *b == 0).next() == Some(b"controller"))
                .unwrap_or(false)
        })
        .expect("the launcher's controller")
}

fn signal(pid: u32, name: &str) {
    assert!(Process::new("kill")
        .args([name, &pid.to_string()])
        .status()
        .unwrap()
        .success());
}

#[test]
fn sigstop_and_sigcont_of_the_plant_and_the_controller_do_not_end_a_realtime_run() {
    let _turn = realtime_turn();
    let id = run_id("stopcont");
    let dir = temp_dir(&id);
    let t_max = 4.0;
    let launcher = Process::new(BIN)
        .args([
            "run", "--plant", "external", "--mode", "realtime", "--policy", "kaux",
        ])
        .args(["--delta", "0.01", "--x0", "0,0,0", "--run-id", &id])
        .args(["--t-max", &t_max.to_string()])
        .args(["--json", "--quiet", "--output-dir"])
        .arg(&dir)
        .env("IOX2_LOG_LEVEL", "Error")
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    let scenario = dir.join(&id).join("scenario.toml");
    wait_until("the scenario file", Duration::from_secs(30), || {
        scenario.exists()
    });
    let mut plant = spawn(&[
        "plant",
        "--run-id",
        &id,
        "--scenario",
        scenario.to_str().unwrap(),
        "--ignore-target",
    ]);
    let names = shared::contract::ServiceNames::new(&id).unwrap();
    let node = shared::contract::ports::create_node("stopcont-watcher").unwrap();
    let states = shared::contract::ports::Receiver::<shared::contract::StateSample>::open(
        &node,
        &names.state,
        &shared::contract::STATE_QOS,
    )
    .unwrap();
    wait_until("sample 30", Duration::from_secs(30), || {
        std::iter::from_fn(|| states.receive().ok().flatten()).any(|s| s.sequence >= 30)
    });
    let controller = controller_pid(launcher.id());
    // Three stops of each, 200 ms apart, so that each is caught in one of
    // its waits (sleep, command wait, state wait).
    for _ in 0..3 {
        for pid in [plant.id(), controller] {
            signal(pid, "-STOP");
            std::thread::sleep(Duration::from_millis(150));
            signal(pid, "-CONT");
            std::thread::sleep(Duration::from_millis(200));
        }
    }
    let plant_exit = wait_exit(&mut plant, Duration::from_secs(60));
    let output = launcher.wait_with_output().unwrap();
    let summary: serde_json::Value = serde_json::from_slice(&output.stdout)
        .unwrap_or_else(|e| panic!("{e}: {}", String::from_utf8_lossy(&output.stdout)));
    // Not reached (the plant ignores Θ) by t-max: the run went to its end.
    assert_eq!(output.status.code(), Some(3), "{summary}");
    assert_eq!(plant_exit, 3, "{summary}");
    let t_final = summary["t_final_s"].as_f64().unwrap_or(0.0);
    assert!(
        t_final >= t_max - 0.011,
        "the plant stopped at t = {t_final} s, before t-max {t_max} s: {summary}"
    );
    assert_eq!(summary["exit_codes"][1], 0, "the controller: {summary}");
    let _ = std::fs::remove_dir_all(&dir);
}
