//! Process-level behaviour: start-order independence, realtime deadlines
//! (reported, not asserted) and the plant watchdog. The tests take turns
//! ([`realtime_turn`]): each runs a realtime plant.

mod ipc_support;

use ipc_support::*;
use shared::contract::ports::{create_node, port_counts, Receiver, Sender};
use shared::contract::{
    state_flags, Command, Event, EventCode, ServiceNames, StateSample, COMMAND_QOS, EVENTS_QOS,
    STATE_QOS,
};
use std::time::{Duration, Instant};

fn start(role: &str, id: &str, scenario: &std::path::Path, extra: &[&str]) -> std::process::Child {
    let mut args = vec![
        role,
        "--run-id",
        id,
        "--scenario",
        scenario.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    spawn(&args)
}

#[test]
fn processes_started_in_any_order_complete_the_run() {
    let _turn = realtime_turn();
    for (i, (mode, plant_first)) in [("lockstep", true), ("lockstep", false), ("realtime", true)]
        .into_iter()
        .enumerate()
    {
        let id = run_id(&format!("order{i}"));
        let dir = temp_dir(&id);
        let scenario = scenario_file(
            &dir,
            &format!("policy = \"kaux\"\nmode = \"{mode}\"\nx0 = [0.3, 0.4, 0.0]\n"),
        );
        // The order is made to happen, not hoped for: the second process
        // starts only once the first one's ports are attached, and while
        // the second one's are not.
        let names = ServiceNames::new(&id).unwrap();
        let witness = create_node(&format!("order-witness-{i}")).unwrap();
        let state_publishers = || {
            port_counts::<StateSample>(&witness, &names.state, &STATE_QOS)
                .unwrap()
                .1
        };
        let command_publishers = || peers(&witness, &names).1;
        let (mut plant, mut controller);
        if plant_first {
            plant = start("plant", &id, &scenario, &[]);
            wait_until(
                "the plant's state publisher",
                Duration::from_secs(20),
                || state_publishers() >= 1,
            );
            assert_eq!(
                command_publishers(),
                0,
                "a controller before the controller"
            );
            controller = start("controller", &id, &scenario, &[]);
        } else {
            controller = start("controller", &id, &scenario, &[]);
            wait_until(
                "the controller's command publisher",
                Duration::from_secs(20),
                || command_publishers() >= 1,
            );
            assert_eq!(state_publishers(), 0, "a plant before the plant");
            plant = start("plant", &id, &scenario, &[]);
        }
        let plant_code = wait_exit(&mut plant, Duration::from_secs(30));
        terminate(&controller);
        let controller_code = wait_exit(&mut controller, Duration::from_secs(10));
        assert_eq!(
            (plant_code, controller_code),
            (0, 0),
            "{mode}, plant first: {plant_first}"
        );
        assert_ne!(plant.id(), controller.id());
        let _ = std::fs::remove_dir_all(&dir);
    }
}

#[test]
fn realtime_run_of_two_seconds_reports_its_deadline_misses() {
    let _turn = realtime_turn();
    let id = run_id("realtime");
    let dir = temp_dir(&id);
    // A run of at most 2 s (t-max), long enough for ~120 deadlines.
    let out = spawn(&[
        "run",
        "--mode",
        "realtime",
        "--policy",
        "kaux",
        "--x0",
        "0.05,0.0,3.0",
        "--disturbance",
        "random:3",
        "--t-max",
        "2",
        "--run-id",
        &id,
        "--output-dir",
        dir.to_str().unwrap(),
        "--json",
    ])
    .wait_with_output()
    .unwrap();
    let summary: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let stats = &summary["plant_stats"];
    let samples = stats["samples"].as_u64().unwrap();
    assert_eq!(samples, summary["final_sequence"].as_u64().unwrap() + 1);
    // Timing is reported, not asserted: on a loaded machine answers can
    // miss their interval. What must hold, whatever the load, is that the
    // report accounts for every miss.
    let overruns = stats["overruns"].as_u64().unwrap();
    let trips = stats["watchdog_trips"].as_u64().unwrap();
    let max_lateness_us = stats["max_lateness_us"].as_f64().unwrap();
    // The plant's clock: sample k is at t = k δ.
    let final_sequence = summary["final_sequence"].as_u64().unwrap();
    let delta = summary["t_final_s"].as_f64().unwrap() / final_sequence as f64;
    // The run covers its t-max: one sample per δ up to t = 2 s, unless Θ
    // came first.
    let reached = summary["reached"].as_bool().unwrap();
    let last_k = (2.0 / delta).ceil() as u64;
    assert!(
        samples <= last_k + 1 && (reached || samples == last_k + 1),
        "{samples} samples for t-max 2 s at δ = {delta}: {stats}"
    );
    // An overrun is a sample later than 10% of δ: the count and the worst
    // lateness agree.
    let tolerance_us = 0.1 * delta * 1e6;
    assert_eq!(
        overruns > 0,
        max_lateness_us > tolerance_us,
        "overruns {overruns} vs max lateness {max_lateness_us} µs (tolerance {tolerance_us} µs)"
    );
    // An unanswered sample is an overrun or a watchdog trip.
    let answered = stats["ipc_latency_us"]["count"].as_u64().unwrap();
    assert!(answered <= samples, "{stats}");
    if answered + 2 < samples - 1 {
        assert!(
            overruns + trips > 0,
            "unanswered samples not reported: {stats}"
        );
    }
    // Every trip and overrun the plant counted is in the recording as an
    // event (overruns in full up to 10, then every 100th).
    let mcap = dir.join(&id).join(format!("{id}.mcap"));
    let recorded = |code: &str| event_count(&mcap, code);
    assert_eq!(recorded("watchdog_tripped"), trips, "{stats}");
    let reported_overruns = (1..=overruns).filter(|n| *n <= 10 || n % 100 == 0).count() as u64;
    assert_eq!(recorded("deadline_overrun"), reported_overruns, "{stats}");
    eprintln!(
        "realtime 2 s: {samples} samples, overruns {}, max lateness {} µs, IPC latency µs {}",
        stats["overruns"], stats["max_lateness_us"], stats["ipc_latency_us"]
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// `/events` messages of `code` (its `code_name`) in the recording `mcap`.
fn event_count(mcap: &std::path::Path, code: &str) -> u64 {
    let bytes = std::fs::read(mcap).unwrap_or_else(|e| panic!("{}: {e}", mcap.display()));
    mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(Result::unwrap)
        .filter(|m| m.channel.topic == "/events")
        .filter(|m| {
            let event: serde_json::Value = serde_json::from_slice(&m.data).unwrap();
            event["code_name"] == code
        })
        .count() as u64
}

#[test]
fn plant_holds_zero_when_commands_stop_and_resumes_when_they_return() {
    let _turn = realtime_turn();
    let id = run_id("watchdog");
    let dir = temp_dir(&id);
    let scenario = scenario_file(
        &dir,
        "mode = \"realtime\"\nx0 = [0.5, 0.0, 0.0]\nt_max = 3.0\n",
    );
    let names = ServiceNames::new(&id).unwrap();
    let node = create_node("test-controller").unwrap();
    let states = Receiver::<StateSample>::open(&node, &names.state, &STATE_QOS).unwrap();
    let events = Receiver::<Event>::open(&node, &names.events, &EVENTS_QOS).unwrap();
    let commands = Sender::<Command>::open(&node, &names.command, &COMMAND_QOS).unwrap();
    let mut plant = start("plant", &id, &scenario, &[]);
    // Phase 1: answer 10 samples with "turn" (u = (1, -1)); phase 2: stay
    // silent for 10 samples; phase 3: answer again.
    let mut watchdog_samples = 0;
    let mut answered_after_silence = 0;
    let start_time = Instant::now();
    let mut phase_samples = 0u64;
    // Events are read while the plant runs: a subscriber cannot read the
    // samples of a publisher that has gone.
    let mut codes = Vec::new();
    while answered_after_silence < 10 {
        assert!(
            start_time.elapsed() < Duration::from_secs(10),
            "plant too slow"
        );
        let Some(sample) = next(&states, Duration::from_secs(5)) else {
            panic!("no sample")
        };
        phase_samples += 1;
        while let Some(e) = events.receive().unwrap() {
            codes.push(e.event_code());
        }
        if sample.has(state_flags::WATCHDOG) {
            watchdog_samples += 1;
        }
        let silent = (10..20).contains(&phase_samples);
        if !silent {
            commands
                .send(Command::apply(sample.sequence, &[1.0, -1.0]).unwrap())
                .unwrap();
            if phase_samples >= 20 {
                answered_after_silence += 1;
            }
        }
    }
    std::thread::sleep(Duration::from_millis(50));
    while let Some(e) = events.receive().unwrap() {
        codes.push(e.event_code());
    }
    terminate(&plant);
    wait_exit(&mut plant, Duration::from_secs(5));
    let tripped = codes
        .iter()
        .position(|c| *c == Some(EventCode::WatchdogTripped));
    let cleared = codes
        .iter()
        .position(|c| *c == Some(EventCode::WatchdogCleared));
    assert!(tripped.is_some() && cleared > tripped, "{codes:?}");
    // 10 silent samples: the first interval is still covered by the timeout
    // (2δ), the 9 after it hold u = 0 (more if answers come late).
    assert!(watchdog_samples >= 8, "{watchdog_samples}");
    let _ = std::fs::remove_dir_all(&dir);
}
