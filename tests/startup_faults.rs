//! Faults during start-up: the launcher killed (SIGKILL) or signalled
//! (SIGTERM, SIGINT) 1–40 ms after it starts, while it and its children are
//! still creating their iceoryx2 services.
//!
//! Each trial checks, for a fresh run id:
//! * a signalled launcher exits with the signal's code (130 / 143), never 1;
//! * no process of the run is left after a grace period (no orphan);
//! * the same run id then runs to the end (no half-created service left
//!   behind that would make it unusable).
//!
//! `STARTUP_TRIALS` sets the number of trials (CI default 6, two per
//! signal); the full run is
//! `STARTUP_TRIALS=100 cargo test --release --test startup_faults -- --nocapture`.

mod ipc_support;

use ipc_support::{run_id, signal, spawn, temp_dir, wait_exit, wait_status};
use shared::rng::SplitMix64;
use std::time::{Duration, Instant};

/// The arguments of a quiet `minmax-mpc run` of `id` in `mode` up to
/// `t_max` seconds, recording under `out`.
fn run_args<'a>(id: &'a str, mode: &'a str, t_max: &'a str, out: &'a str) -> Vec<&'a str> {
    vec![
        "run",
        "--run-id",
        id,
        "--mode",
        mode,
        "--t-max",
        t_max,
        "--quiet",
        "--output-dir",
        out,
    ]
}

/// Process ids whose command line names `--run-id <id>` (launcher and
/// children all carry it).
fn processes_of_run(id: &str) -> Vec<u32> {
    let Ok(entries) = std::fs::read_dir("/proc") else {
        return Vec::new();
    };
    entries
        .flatten()
        .filter_map(|entry| {
            let pid: u32 = entry.file_name().to_str()?.parse().ok()?;
            let cmdline = std::fs::read(entry.path().join("cmdline")).ok()?;
            let args: Vec<&[u8]> = cmdline.split(|b| *b == 0).collect();
            let named = args
                .windows(2)
                .any(|w| w[0] == b"--run-id" && w[1] == id.as_bytes());
            named.then_some(pid)
        })
        .collect()
}

fn kill_all(pids: &[u32]) {
    for pid in pids {
        let _ = std::process::Command::new("kill")
            .args(["-KILL", &pid.to_string()])
            .status();
    }
}

/// The signal numbers the test sends (Linux).
mod libc_signal {
    pub const INT: i32 = 2;
    pub const TERM: i32 = 15;
}

struct Trial {
    signal: &'static str,
    delay_ms: u64,
}

fn run_trial(trial: &Trial, index: u64) -> Result<(), String> {
    let id = run_id(&format!("su{index}"));
    let dir = temp_dir(&id);
    let out = dir.display().to_string();
    let mut launcher = spawn(&run_args(&id, "lockstep", "0.3", &out));
    std::thread::sleep(Duration::from_millis(trial.delay_ms));
    signal(launcher.id(), trial.signal);
    let status = wait_status(&mut launcher, Duration::from_secs(30));
    let expected = match trial.signal {
        "TERM" => Some((143, libc_signal::TERM)),
        "INT" => Some((130, libc_signal::INT)),
        _ => None,
    };
    let mut problems = Vec::new();
    if let Some((expected, signo)) = expected {
        // 130/143 from the launcher itself; or, for a signal that came
        // before `main` could install the handler (nothing started yet),
        // death by that signal, which a shell reports as the same 130/143.
        // A run that finished before the signal arrived exits 0 or 3.
        use std::os::unix::process::ExitStatusExt;
        let ok = match status.code() {
            Some(code) => code == expected || code == 0 || code == 3,
            None => status.signal() == Some(signo),
        };
        if !ok {
            problems.push(format!(
                "launcher ended with {status}, expected exit {expected}"
            ));
        }
    }
    // Children stop within their own shutdown time (SIGTERM from the
    // kernel when the launcher dies, then a clean stop).
    let deadline = Instant::now() + Duration::from_secs(10);
    let mut left = processes_of_run(&id);
    while !left.is_empty() && Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(50));
        left = processes_of_run(&id);
    }
    if !left.is_empty() {
        problems.push(format!("orphans left after 10 s: pids {left:?}"));
        kill_all(&left);
    }
    // The id must be usable again at once.
    let mut again = spawn(&run_args(&id, "lockstep", "0.1", &out));
    let rerun = wait_exit(&mut again, Duration::from_secs(60));
    if rerun != 0 && rerun != 3 {
        problems.push(format!(
            "the id was unusable afterwards: rerun exited {rerun}"
        ));
    }
    let _ = std::fs::remove_dir_all(&dir);
    if problems.is_empty() {
        Ok(())
    } else {
        Err(format!(
            "trial {index} (SIG{} after {} ms, run {id}): {}",
            trial.signal,
            trial.delay_ms,
            problems.join("; ")
        ))
    }
}

#[test]
fn a_launcher_killed_or_signalled_during_start_up_leaves_no_orphan_and_no_unusable_id() {
    let trials: u64 = std::env::var("STARTUP_TRIALS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(6);
    // A seeded delay per trial, so a failure can be replayed.
    let mut rng = SplitMix64::new(0x5EED_0001);
    let signals = ["KILL", "TERM", "INT"];
    let mut failures = Vec::new();
    for index in 0..trials {
        let trial = Trial {
            signal: signals[(index % 3) as usize],
            delay_ms: 1 + rng.next_u64() % 40,
        };
        if let Err(failure) = run_trial(&trial, index) {
            eprintln!("{failure}");
            failures.push(failure);
        }
    }
    eprintln!(
        "start-up faults: {} trials, {} failed",
        trials,
        failures.len()
    );
    assert!(failures.is_empty(), "{failures:#?}");
}

#[test]
fn a_second_launcher_with_a_running_runs_id_is_refused() {
    let id = run_id("dup");
    let dir = temp_dir(&id);
    let out = dir.display().to_string();
    let mut first_args = run_args(&id, "realtime", "3", &out);
    first_args.push("--x0=-0.7,0.7,2.0");
    let mut first = spawn(&first_args);
    // Wait until the first run's processes are up.
    ipc_support::wait_until(
        "the first run's controller",
        Duration::from_secs(20),
        || {
            shared::contract::stale::live_roles(&id)
                .unwrap()
                .iter()
                .any(|(role, _)| role == "controller")
        },
    );
    let second = std::process::Command::new(ipc_support::BIN)
        .args(run_args(&id, "lockstep", "0.2", &out))
        .env("IOX2_LOG_LEVEL", "Error")
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&second.stderr);
    assert_eq!(second.status.code(), Some(2), "stderr: {stderr}");
    assert!(
        stderr.contains("--run-id") && stderr.contains(&id) && stderr.contains("in use"),
        "{stderr}"
    );
    let code = wait_exit(&mut first, Duration::from_secs(30));
    assert!(
        code == 0 || code == 3,
        "the first run was disturbed: exit {code}"
    );
    // Its recording was not overwritten by the refused run.
    let mcap = dir.join(&id).join(format!("{id}.mcap"));
    assert!(mcap.exists(), "{} missing", mcap.display());
    let _ = std::fs::remove_dir_all(&dir);
}
