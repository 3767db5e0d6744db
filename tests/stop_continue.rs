//! A stray EINTR is not a termination: SIGSTOP then SIGCONT of the plant
//! and of the controller in the middle of a realtime run. A stopped process
//! wakes with its wait interrupted (a socket wait with a timeout returns
//! EINTR after a stop, with no signal handler involved); iceoryx2 reports
//! any EINTR as an interrupt, which a process must not take for SIGINT or
//! SIGTERM. The run must go on to its end: the plant may hold u = 0 on a
//! stale command meanwhile (its watchdog), but neither process exits as if
//! it had been told to stop.

mod ipc_support;

use ipc_support::realtime::RealtimeRun;
use ipc_support::*;
use std::process::Stdio;
use std::time::Duration;

#[test]
fn sigstop_and_sigcont_of_the_plant_and_the_controller_do_not_end_a_realtime_run() {
    let _turn = realtime_turn();
    let id = run_id("stopcont");
    let dir = temp_dir(&id);
    let t_max = 4.0;
    let run = RealtimeRun::start(
        &id,
        &dir,
        &["--delta", "0.01", "--t-max", &t_max.to_string()],
        Stdio::inherit(),
    );
    run.wait_for_sample("stopcont-watcher", 30);
    let RealtimeRun {
        launcher,
        mut plant,
        ..
    } = run;
    let controller = launcher_child(launcher.id(), "controller");
    // Three stops of each, 200 ms apart, so that each is caught in one of
    // its waits (sleep, command wait, state wait).
    for _ in 0..3 {
        for pid in [plant.id(), controller] {
            signal(pid, "STOP");
            std::thread::sleep(Duration::from_millis(150));
            signal(pid, "CONT");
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
