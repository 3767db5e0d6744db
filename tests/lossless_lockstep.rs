//! Lossless lockstep: fast lockstep under CPU load records every sample.
//!
//! The plant runs lockstep inside Θ with `--ignore-target` (13–21k
//! samples/s on a quiet machine), two busy-loop threads load both cores and
//! a third subscriber that never reads is attached to the state service.
//! Before the recorder's backpressure (`shared::contract::backpressure`)
//! the file missed samples in 12 of 12 such runs; now the state, command
//! and ground-truth counts must equal the plant's sample count.
//! `MMPC_LOSSLESS_RUNS=N` repeats the run N times (default 1).

mod ipc_support;

use ipc_support::load::CpuHogs;
use ipc_support::{
    run_id, scenario_file, spawn, spawn_lingering_recorder, temp_dir, wait_exit, LOSSLESS_SCENARIO,
};
use mcap::read::Options;
use mcap::MessageStream;
use shared::contract::ports::{create_node, Receiver};
use shared::contract::{ServiceNames, StateSample, STATE_QOS};
use std::time::Duration;

fn topic_counts(path: &std::path::Path) -> std::collections::HashMap<String, u64> {
    let bytes = std::fs::read(path).expect("read recording");
    let stream = MessageStream::new_with_options(&bytes, Options::IgnoreEndMagic.into())
        .expect("an MCAP file");
    let mut counts = std::collections::HashMap::new();
    for message in stream.map_while(Result::ok) {
        *counts.entry(message.channel.topic.clone()).or_insert(0) += 1;
    }
    counts
}

#[test]
fn fast_lockstep_under_cpu_hogs_with_a_third_subscriber_loses_no_sample() {
    let runs: usize = std::env::var("MMPC_LOSSLESS_RUNS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(1);
    let hogs = CpuHogs::start(2);
    for run in 0..runs {
        let id = run_id(&format!("lossless-{run}"));
        let dir = temp_dir(&id);
        // 6000 samples: 100 s of plant time at the default δ, well past the
        // 1024-sample buffer a recorder falling behind would overflow.
        let scenario = scenario_file(&dir, LOSSLESS_SCENARIO);
        let scenario = scenario.to_str().unwrap();
        let names = ServiceNames::new(&id).unwrap();
        let node = create_node(&format!("lossless-third-{run}")).unwrap();
        // The third reader: attached, never reads (its buffer overflows;
        // the recorder's must not).
        let _third = Receiver::<StateSample>::open(&node, &names.state, &STATE_QOS).unwrap();
        let file = dir.join("run.mcap");
        let mut recorder = spawn_lingering_recorder(&id, &file, scenario);
        std::thread::sleep(Duration::from_millis(500));
        let mut controller = spawn(&["controller", "--run-id", &id, "--scenario", scenario]);
        let stats = dir.join("plant-stats.json");
        let mut plant = spawn(&[
            "plant",
            "--run-id",
            &id,
            "--scenario",
            scenario,
            "--ignore-target",
            "--stats",
            stats.to_str().unwrap(),
        ]);
        assert_eq!(
            wait_exit(&mut plant, Duration::from_secs(240)),
            3,
            "time limit"
        );
        assert_eq!(wait_exit(&mut recorder, Duration::from_secs(30)), 0);
        ipc_support::terminate(&controller);
        let _ = wait_exit(&mut controller, Duration::from_secs(10));
        let stats: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap();
        let samples = stats["samples"].as_u64().unwrap();
        assert!(samples > 5000, "{samples}");
        let counts = topic_counts(&file);
        let count = |topic: &str| counts.get(topic).copied().unwrap_or(0);
        assert_eq!(count("/plant/state"), samples, "run {run}: {counts:?}");
        // Every sample but the final one is integrated and answered.
        assert!(
            count("/plant/ground_truth") >= samples - 1,
            "run {run}: {counts:?}"
        );
        assert!(
            count("/controller/command") >= samples - 1,
            "run {run}: {counts:?}"
        );
        let _ = std::fs::remove_dir_all(&dir);
    }
    hogs.stop();
}
