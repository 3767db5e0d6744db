//! The whole chain through a lossy link: the `udp-robot` process (its own
//! physics, 5 % loss each way, 1 ms latency, measurement noise), the
//! example's `udp-robot-plant` (the plant runtime plus the UDP driver) and
//! `minmax-mpc run --plant external` (controller, recorder, launcher) must
//! reach Θ in realtime, with the lost measurements reported as events that
//! the launcher saw and the recorder wrote to the MCAP, and lost commands
//! reported as `actuation_lost`.
//!
//! `minmax-mpc` is the workspace's binary, taken from the same target
//! directory: `cargo test --workspace --release` builds it; alone, build it
//! first (`cargo build --release`).

use mcap::read::{MessageStream, Options};
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

fn minmax_mpc() -> PathBuf {
    // <target>/<profile>/deps/<this test> → <target>/<profile>/minmax-mpc
    let exe = std::env::current_exe().unwrap();
    let path = exe.parent().unwrap().parent().unwrap().join("minmax-mpc");
    assert!(
        path.exists(),
        "{} is missing: build it first (cargo build --release), or run cargo test --workspace --release",
        path.display()
    );
    path
}

fn wait_exit(child: &mut Child, timeout: Duration) -> i32 {
    let deadline = Instant::now() + timeout;
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            return status.code().unwrap_or(-1);
        }
        if Instant::now() > deadline {
            let _ = child.kill();
            panic!("process {} did not exit within {timeout:?}", child.id());
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// Kills the child when the test ends, also on a failed assert.
struct KillOnDrop(Child);

impl Drop for KillOnDrop {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn events_with_code(mcap: &Path, code_name: &str) -> usize {
    let bytes = std::fs::read(mcap).expect("the run's MCAP");
    let stream = MessageStream::new_with_options(&bytes, Options::IgnoreEndMagic.into())
        .expect("an MCAP file");
    stream
        .map_while(Result::ok)
        .filter(|m| m.channel.topic == "/events")
        .filter(|m| {
            m.data
                .windows(code_name.len())
                .any(|w| w == code_name.as_bytes())
        })
        .count()
}

#[test]
fn a_robot_behind_a_lossy_udp_link_reaches_the_target_and_reports_its_losses() {
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .subsec_nanos();
    let id = format!("t-udp-{}-{nanos}", std::process::id());
    let dir = std::env::temp_dir().join("mmpc-tests").join(&id);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let x0 = "0.6,0.2,1.0";

    let mut robot = KillOnDrop(
        Command::new(env!("CARGO_BIN_EXE_udp-robot"))
            .args(["--listen", "127.0.0.1:0", "--x0", x0, "--loss", "0.05"])
            .args([
                "--latency-ms",
                "1",
                "--noise-pos",
                "0.0005",
                "--noise-theta",
                "0.001",
            ])
            .args(["--seed", "7", "--duration-s", "120"])
            .stdout(Stdio::piped())
            .spawn()
            .unwrap(),
    );
    let mut line = String::new();
    BufReader::new(robot.0.stdout.take().unwrap())
        .read_line(&mut line)
        .unwrap();
    let robot_addr = line
        .trim()
        .strip_prefix("listening on ")
        .unwrap()
        .to_string();

    let launcher = Command::new(minmax_mpc())
        .args([
            "run", "--plant", "external", "--mode", "realtime", "--policy", "kaux",
        ])
        .args([
            "--x0", x0, "--t-max", "20", "--run-id", &id, "--json", "--quiet",
        ])
        .arg("--output-dir")
        .arg(&dir)
        .env("IOX2_LOG_LEVEL", "Error")
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    let scenario = dir.join(&id).join("scenario.toml");
    let deadline = Instant::now() + Duration::from_secs(30);
    while !scenario.exists() {
        assert!(Instant::now() < deadline, "the launcher wrote no scenario");
        std::thread::sleep(Duration::from_millis(20));
    }
    let stats_path = dir.join("udp-plant-stats.json");
    let mut plant = KillOnDrop(
        Command::new(env!("CARGO_BIN_EXE_udp-robot-plant"))
            .args(["--run-id", &id, "--robot", &robot_addr])
            .arg("--scenario")
            .arg(&scenario)
            .arg("--stats")
            .arg(&stats_path)
            .env("IOX2_LOG_LEVEL", "Error")
            .spawn()
            .unwrap(),
    );
    let plant_code = wait_exit(&mut plant.0, Duration::from_secs(90));
    let output = launcher.wait_with_output().unwrap();
    let summary: serde_json::Value = serde_json::from_slice(&output.stdout)
        .unwrap_or_else(|e| panic!("launcher summary: {e}: {:?}", output.stdout));
    let stats: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&stats_path).unwrap()).unwrap();

    assert_eq!(
        plant_code, 0,
        "the robot did not reach Θ: {stats}\n{summary}"
    );
    assert_eq!(output.status.code(), Some(0), "{summary}");
    assert_eq!(summary["reached"], true, "{summary}");
    assert_eq!(stats["outcome"], "reached");
    let lost = stats["measurements_lost"].as_u64().unwrap_or(0);
    assert!(
        lost > 0,
        "5 % loss each way, yet no measurement lost: {stats}"
    );
    let warnings = &summary["warnings"];
    let seen = warnings["by_kind"]["measurement_lost"]
        .as_u64()
        .unwrap_or(0);
    assert_eq!(seen, lost, "one event per lost measurement: {warnings}");
    // 5 % of the commands are lost too; the robot's replies show it
    // (≈ 170 commands: none lost has probability < 1e-3).
    assert!(
        warnings["by_kind"]["actuation_lost"].as_u64().unwrap_or(0) > 0,
        "no lost command reported: {warnings}"
    );
    let mcap = PathBuf::from(summary["files"]["mcap"].as_str().unwrap());
    assert_eq!(events_with_code(&mcap, "measurement_lost") as u64, lost);
    // Only samples the robot measured were published: fewer than δ-steps.
    let t_final = summary["t_final_s"].as_f64().unwrap();
    let final_sequence = summary["final_sequence"].as_u64().unwrap();
    assert!(
        stats["samples"].as_u64().unwrap() + lost == final_sequence + 1,
        "{stats}"
    );
    assert!(t_final > 0.5, "{summary}");
    let _ = std::fs::remove_dir_all(&dir);
}
