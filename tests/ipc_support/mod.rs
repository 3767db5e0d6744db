//! Helpers shared by the cross-process tests: unique run ids and temp
//! directories, spawning the real binary, and a bounded wait for samples.
#![allow(dead_code)]

pub mod fuzz;
pub mod load;
pub mod lockstep;
pub mod played;
pub mod realtime;
pub mod replay;

use shared::contract::ports::{port_counts, IpcNode, Receiver};
use shared::contract::{Command, StateSample, COMMAND_QOS, STATE_QOS};
use std::path::PathBuf;
use std::process::{Child, Command as Process, Stdio};
use std::time::{Duration, Instant};

/// The binary under test.
pub const BIN: &str = env!("CARGO_BIN_EXE_minmax-mpc");

/// A run id unique to this test and process.
pub fn run_id(test: &str) -> String {
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .subsec_nanos();
    format!("t-{test}-{}-{nanos}", std::process::id())
}

/// A fresh temporary directory for `run_id`.
pub fn temp_dir(run_id: &str) -> PathBuf {
    let dir = std::env::temp_dir().join("mmpc-tests").join(run_id);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Writes a scenario file and returns its path.
pub fn scenario_file(dir: &std::path::Path, toml: &str) -> PathBuf {
    let path = dir.join("scenario.toml");
    std::fs::write(&path, toml).unwrap();
    path
}

/// Spawns `minmax-mpc <args>` with iceoryx2 warnings silenced.
pub fn spawn(args: &[&str]) -> Child {
    Process::new(BIN)
        .args(args)
        .env("IOX2_LOG_LEVEL", "Error")
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .spawn()
        .unwrap()
}

/// The scenario of the lossless lockstep runs (Rust and Python plant):
/// `k_aux` from the origin, no disturbance, 6000 samples (t-max 99.7 s at
/// the default δ), far more than the recorder's 1024-sample buffers.
pub const LOSSLESS_SCENARIO: &str = "policy = \"kaux\"\nmode = \"lockstep\"\nt_max = 99.7\nx0 = [0.0, 0.0, 0.0]\ndisturbance = \"none\"\n";

/// Spawns `minmax-mpc recorder record` of `run_id` into `file`, with the
/// `scenario` file attached and a 0.5 s linger after the run's processes
/// have gone; iceoryx2 warnings silenced, stdout discarded.
pub fn spawn_lingering_recorder(run_id: &str, file: &std::path::Path, scenario: &str) -> Child {
    Process::new(BIN)
        .args(["recorder", "record", "--run-id", run_id, "--output"])
        .arg(file)
        .args(["--scenario", scenario, "--linger-s", "0.5"])
        .env("IOX2_LOG_LEVEL", "Error")
        .stdout(Stdio::null())
        .spawn()
        .unwrap()
}

/// The pid of the child of process `launcher` that runs `role` (the
/// launcher starts each of its processes with its role as `argv[0]`).
pub fn launcher_child(launcher: u32, role: &str) -> u32 {
    let children =
        std::fs::read_to_string(format!("/proc/{launcher}/task/{launcher}/children")).unwrap();
    children
        .split_whitespace()
        .filter_map(|pid| pid.parse::<u32>().ok())
        .find(|pid| {
            std::fs::read(format!("/proc/{pid}/cmdline"))
                .map(|c| c.split(|b| *b == 0).next() == Some(role.as_bytes()))
                .unwrap_or(false)
        })
        .unwrap_or_else(|| panic!("the launcher's {role}"))
}

/// Sends the signal `name` (`STOP`, `CONT`, …) to `pid` with `kill`;
/// panics if it was not delivered.
pub fn signal(pid: u32, name: &str) {
    let status = Process::new("kill")
        .args([&format!("-{name}"), &pid.to_string()])
        .status()
        .unwrap();
    assert!(status.success(), "kill -{name} {pid}");
}

/// Sends SIGTERM.
pub fn terminate(child: &Child) {
    let _ = Process::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status();
}

/// Waits up to `timeout` for `child` to end; kills it and panics otherwise.
pub fn wait_status(child: &mut Child, timeout: Duration) -> std::process::ExitStatus {
    let deadline = Instant::now() + timeout;
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            return status;
        }
        if Instant::now() > deadline {
            let _ = child.kill();
            panic!("process {} did not exit within {timeout:?}", child.id());
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// Waits up to `timeout` for `child` to exit and returns its exit code (-1
/// if a signal ended it); kills it and panics otherwise.
pub fn wait_exit(child: &mut Child, timeout: Duration) -> i32 {
    wait_status(child, timeout).code().unwrap_or(-1)
}

/// `run --plant external` in `mode` with the k_aux policy, its run
/// directory under `dir` and a JSON summary on stdout; `extra` flags are
/// appended (e.g. `--x0`). The launcher waits for a plant of run `id`.
pub fn external_launcher(id: &str, dir: &std::path::Path, mode: &str, extra: &[&str]) -> Child {
    external_launcher_command(id, dir, mode, extra)
        .spawn()
        .unwrap()
}

/// The command of [`external_launcher`], not yet spawned (stdin null,
/// stdout piped, iceoryx2 warnings silenced), for a caller that redirects
/// more of it.
pub fn external_launcher_command(
    id: &str,
    dir: &std::path::Path,
    mode: &str,
    extra: &[&str],
) -> Process {
    let mut command = Process::new(BIN);
    command
        .args(["run", "--plant", "external", "--mode", mode])
        .args(["--policy", "kaux", "--run-id", id, "--output-dir"])
        .arg(dir)
        .arg("--json")
        .args(extra)
        .env("IOX2_LOG_LEVEL", "Error")
        .stdin(Stdio::null())
        .stdout(Stdio::piped());
    command
}

/// A turn for a realtime run: the tests of one binary run in parallel
/// threads, and a realtime plant's deadlines (what such a test looks at)
/// would otherwise be loaded by the other tests' processes. Hold the guard
/// for the whole run.
pub fn realtime_turn() -> std::sync::MutexGuard<'static, ()> {
    static TURN: std::sync::Mutex<()> = std::sync::Mutex::new(());
    // A panicking test poisons the lock; the next one may still run.
    TURN.lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner)
}

/// Waits until `cond` holds, sleeping between checks; panics after `timeout`.
pub fn wait_until(what: &str, timeout: Duration, mut cond: impl FnMut() -> bool) {
    let deadline = Instant::now() + timeout;
    while !cond() {
        assert!(Instant::now() < deadline, "timed out waiting for {what}");
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// Number of subscribers of the state service and publishers of the
/// command service of a run.
pub fn peers(node: &IpcNode, names: &shared::contract::ServiceNames) -> (usize, usize) {
    let (state_subscribers, _) =
        port_counts::<StateSample>(node, &names.state, &STATE_QOS).unwrap();
    let (_, command_publishers) =
        port_counts::<Command>(node, &names.command, &COMMAND_QOS).unwrap();
    (state_subscribers, command_publishers)
}

/// Receives the next value within `timeout`, sleeping on the event service.
pub fn next<T: std::fmt::Debug + shared::contract::ports::ZeroCopySend + Copy + 'static>(
    receiver: &Receiver<T>,
    timeout: Duration,
) -> Option<T> {
    let deadline = Instant::now() + timeout;
    loop {
        if let Some(value) = receiver.receive().unwrap() {
            return Some(value);
        }
        let now = Instant::now();
        if now >= deadline {
            return None;
        }
        let _ = receiver.wait((deadline - now).min(Duration::from_millis(50)));
    }
}

/// The path of the project's Python, or a panic that says how to create it.
pub fn python() -> PathBuf {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(".venv/bin/python");
    assert!(
        path.exists(),
        "{} is missing: run .ci/setup.d/10-python-venv.sh (creates the venv with iceoryx2==0.10.0)",
        path.display()
    );
    path
}

/// A command that runs `script` (relative to the workspace root) with the
/// project's Python and this checkout's `python/` package first on the path
/// (so a test runs the package as checked out, even if an older copy is
/// installed in the venv).
pub fn python_script(script: &str) -> std::process::Command {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut command = std::process::Command::new(python());
    command
        .arg(root.join(script))
        .env("PYTHONPATH", root.join("python"))
        .env("PYTHONDONTWRITEBYTECODE", "1")
        .env("IOX2_LOG_LEVEL", "Error");
    command
}
