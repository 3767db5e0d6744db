//! Output that cannot be written, made honestly: the tests run as root, and
//! `chmod` does not stop root, so "no write permission" is a read-only
//! file system (a tmpfs mounted `ro`) and "disk full" is a tiny tmpfs
//! (`size=256k`) that the recording fills during the run. Each test skips,
//! saying why, where mounting is not permitted.
//!
//! * read-only output directory: refused up front, exit 2, naming
//!   `--output-dir`, the path and the OS error (EROFS);
//! * the disk fills during the run: the run goes on to its end and is
//!   reported not recorded (exit 7) with the recording's path and the OS
//!   error (ENOSPC), the recorder exits 1 (no panic, no signal).

mod ipc_support;

use ipc_support::realtime::RealtimeRun;
use ipc_support::*;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Duration;

/// A tmpfs mounted for one test, unmounted when dropped.
struct Tmpfs {
    dir: PathBuf,
}

impl Tmpfs {
    /// Mounts a tmpfs with `options` on a new directory; `Err` says why not.
    fn mount(name: &str, options: &str) -> Result<Self, String> {
        let dir = std::env::temp_dir().join(format!("mmpc-{name}-{}", std::process::id()));
        std::fs::create_dir_all(&dir).map_err(|e| format!("mkdir {}: {e}", dir.display()))?;
        let output = Command::new("mount")
            .args(["-t", "tmpfs", "-o", options, "tmpfs"])
            .arg(&dir)
            .output()
            .map_err(|e| format!("running mount: {e}"))?;
        if !output.status.success() {
            let _ = std::fs::remove_dir(&dir);
            return Err(format!(
                "mount -t tmpfs -o {options}: {}",
                String::from_utf8_lossy(&output.stderr).trim()
            ));
        }
        Ok(Self { dir })
    }
}

impl Drop for Tmpfs {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg("-l").arg(&self.dir).status();
        let _ = std::fs::remove_dir(&self.dir);
    }
}

fn mounted_or_skip(name: &str, options: &str) -> Option<Tmpfs> {
    match Tmpfs::mount(name, options) {
        Ok(mount) => Some(mount),
        Err(why) => {
            eprintln!("SKIPPED: cannot mount a tmpfs here ({why})");
            None
        }
    }
}

fn launcher(id: &str, output_dir: &Path, extra: &[&str]) -> Command {
    let mut command = Command::new(BIN);
    command
        .args(["run", "--run-id", id, "--json", "--quiet", "--output-dir"])
        .arg(output_dir)
        .args(extra)
        .env("IOX2_LOG_LEVEL", "Error")
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    command
}

#[test]
fn a_read_only_output_directory_is_refused_up_front_naming_the_flag_and_the_os_error() {
    let Some(mount) = mounted_or_skip("ro-out", "size=64k,ro") else {
        return;
    };
    let id = run_id("ro-out");
    let output = launcher(&id, &mount.dir, &["--mode", "lockstep"])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(2), "{stderr}");
    for needle in [
        "--output-dir",
        mount.dir.to_str().unwrap(),
        "Read-only file system (os error 30)",
    ] {
        assert!(stderr.contains(needle), "'{needle}' not in: {stderr}");
    }
    // Refused before anything started: no process of the run left a node.
    let live = shared::contract::stale::live_roles(&id).unwrap();
    assert!(live.is_empty(), "{live:?}");
}

#[test]
fn a_disk_that_fills_during_the_run_is_reported_not_recorded_with_the_path_and_the_os_error() {
    let Some(mount) = mounted_or_skip("full-out", "size=256k") else {
        return;
    };
    let id = run_id("full-out");
    // 6 s at 200 Hz with a plant that never ends in Θ: ≈ 0.6 MB of
    // recording, the tmpfs is full after about 2 s.
    let RealtimeRun {
        launcher,
        mut plant,
        ..
    } = RealtimeRun::start(
        &id,
        &mount.dir,
        &["--delta", "0.005", "--t-max", "6"],
        Stdio::piped(),
    );
    assert_eq!(wait_exit(&mut plant, Duration::from_secs(60)), 3);
    let output = launcher.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    let summary: serde_json::Value =
        serde_json::from_slice(&output.stdout).unwrap_or_else(|e| panic!("{e}: {stderr}"));
    assert_eq!(output.status.code(), Some(7), "{summary} {stderr}");
    assert_eq!(summary["recorded"], false, "{summary}");
    let why = summary["recording_error"].as_str().unwrap();
    let mcap = mount.dir.join(&id).join(format!("{id}.mcap"));
    for needle in [
        mcap.to_str().unwrap(),
        "No space left on device (os error 28)",
    ] {
        assert!(why.contains(needle), "'{needle}' not in '{why}'");
    }
    // The recorder failed with its own code; the run went on to its end.
    assert_eq!(summary["exit_codes"][0], 1, "{summary}");
    assert_eq!(summary["exit_codes"][1], 0, "{summary}");
    assert_eq!(summary["final_sequence"], 1200, "{summary}");
    assert!(!stderr.contains("panicked"), "{stderr}");
}
