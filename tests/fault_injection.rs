//! Fault injection into the real three-process system.
//!
//! Each seeded trial starts recorder, controller and plant (lockstep and
//! realtime trials alternate) under one run id, SIGKILLs one of them at a
//! random sample, restarts it after a random pause (the recorder with
//! `--continue-run`, so it writes the next segment), and checks:
//!
//! * **safe stop**: after a controller kill the realtime plant holds u = 0
//!   within the watchdog timeout + δ of the last fresh command (from the
//!   samples' `WATCHDOG` flag and the witnessed commands); the lockstep
//!   plant publishes no new sample until a controller answers again;
//! * **no sample lost**: every state sample the plant published while a
//!   recorder was alive (from the recorder's `started` event + margin; for
//!   a killed recorder up to the newest sample its segment holds, so how
//!   long it was descheduled before the kill does not matter) is in one of
//!   the MCAP segments;
//! * **recovery**: the run still reaches Θ, with no manual cleanup of
//!   shared memory in between.
//!
//! A witness (this test process) subscribes to state, command and events
//! to know what was published and when. `FAULT_TRIALS` sets the number of
//! trials (default 6, about 30 s); the documented long run is
//! `FAULT_TRIALS=100 cargo test --release --test fault_injection -- --nocapture`.

mod ipc_support;

use ipc_support::{run_id, scenario_file, spawn, temp_dir, terminate, wait_exit, wait_until};
use mcap::read::Options;
use mcap::MessageStream;
use shared::contract::ports::{create_node, Receiver};
use shared::contract::{
    state_flags, Command, Event, EventCode, EventSource, ServiceNames, StateSample, COMMAND_QOS,
    EVENTS_QOS, STATE_QOS,
};
use shared::rng::SplitMix64;
use std::collections::HashSet;
use std::path::{Path, PathBuf};
use std::process::Child;
use std::time::{Duration, Instant};

/// The recorder's flush interval in these runs, seconds.
const FLUSH_S: f64 = 0.02;
/// Slack around a recorder's life for samples in flight, on top of the flush interval.
const MARGIN: Duration = Duration::from_millis(60);
/// Watchdog timeout in sampling intervals (the default, 2δ).
const WATCHDOG_DELTAS: f64 = 2.0;

/// `lo..=hi` from a seeded `shared::rng::SplitMix64`.
fn range(rng: &mut SplitMix64, lo: u64, hi: u64) -> u64 {
    lo + rng.next_u64() % (hi - lo + 1)
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
enum Role {
    Plant,
    Controller,
    Recorder,
}

const ROLES: [Role; 3] = [Role::Plant, Role::Controller, Role::Recorder];

/// What the witness saw of one state sample.
#[derive(Debug, Clone, Copy)]
struct Seen {
    generation: u32,
    sequence: u64,
    flags: u32,
    at: Instant,
}

struct Run {
    id: String,
    dir: PathBuf,
    scenario: PathBuf,
    mcap: PathBuf,
}

impl Run {
    fn start(&self, role: Role) -> Child {
        let scenario = self.scenario.to_str().unwrap();
        match role {
            Role::Plant => spawn(&["plant", "--run-id", &self.id, "--scenario", scenario]),
            Role::Controller => {
                spawn(&["controller", "--run-id", &self.id, "--scenario", scenario])
            }
            Role::Recorder => spawn(&[
                "recorder",
                "record",
                "--run-id",
                &self.id,
                "--output",
                self.mcap.to_str().unwrap(),
                "--scenario",
                scenario,
                "--flush-interval-s",
                &FLUSH_S.to_string(),
                "--continue-run",
            ]),
        }
    }
}

/// The witness's view of a run.
struct Witness {
    state: Receiver<StateSample>,
    command: Receiver<Command>,
    events: Receiver<Event>,
    samples: Vec<Seen>,
    /// `(answers_sequence, generation, at)` of every command.
    commands: Vec<(u64, u32, Instant)>,
    recorder_started: Vec<Instant>,
    generation: u32,
}

impl Witness {
    fn drain(&mut self) {
        while let Some(s) = self.state.receive().unwrap() {
            if let Some(last) = self.samples.last() {
                if s.sequence < last.sequence {
                    self.generation += 1;
                }
                if s.sequence == last.sequence {
                    continue; // history re-delivery
                }
            }
            self.samples.push(Seen {
                generation: self.generation,
                sequence: s.sequence,
                flags: s.flags,
                at: Instant::now(),
            });
        }
        while let Some(c) = self.command.receive().unwrap() {
            self.commands
                .push((c.answers_sequence, self.generation, Instant::now()));
        }
        while let Some(e) = self.events.receive().unwrap() {
            if e.source == EventSource::Recorder as u32 && e.code == EventCode::Started as u32 {
                self.recorder_started.push(Instant::now());
            }
        }
    }

    fn pump(&mut self, wait: Duration) {
        let _ = self.state.wait(wait);
        self.drain();
    }

    fn reached(&self) -> bool {
        self.samples.last().is_some_and(|s| {
            s.flags & state_flags::FINAL != 0 && s.flags & state_flags::IN_TARGET != 0
        })
    }
}

/// `(generation, sequence)` of every state message in the segments, in order.
/// The `(generation, sequence)` of every state sample in the MCAP
/// segments of `base`, one set per segment (in segment order).
fn recorded_states(base: &Path) -> Vec<HashSet<(u32, u64)>> {
    let mut out = Vec::new();
    let mut generation = 0u32;
    let mut last: Option<u64> = None;
    for index in 0.. {
        let path = recorder::metadata::segment_path(base, index);
        let Ok(bytes) = std::fs::read(&path) else {
            break;
        };
        let mut segment = HashSet::new();
        let Ok(stream) = MessageStream::new_with_options(&bytes, Options::IgnoreEndMagic.into())
        else {
            out.push(segment);
            continue;
        };
        for message in stream.map_while(Result::ok) {
            if message.channel.topic != "/plant/state" {
                continue;
            }
            let sequence = u64::from(message.sequence);
            if last.is_some_and(|l| sequence < l) {
                generation += 1;
            }
            last = Some(sequence);
            segment.insert((generation, sequence));
        }
        out.push(segment);
    }
    out
}

/// The result of one trial.
#[derive(Debug, Default)]
struct TrialReport {
    passed: bool,
    /// Time from the last fresh command to u = 0, in δ (realtime controller kills).
    stop_deltas: Option<f64>,
    lost: usize,
    in_kill_window: usize,
    why: Vec<String>,
}

fn trial(seed: u64, lockstep: bool) -> (Role, TrialReport) {
    let mut rng = SplitMix64::new(seed);
    let victim = ROLES[range(&mut rng, 0, 2) as usize];
    let kill_at = range(&mut rng, 5, 30);
    let pause = Duration::from_millis(range(&mut rng, 100, 400));
    let mode = if lockstep { "lockstep" } else { "realtime" };
    let id = run_id(&format!("fault{seed}"));
    let dir = temp_dir(&id);
    let scenario = scenario_file(
        &dir,
        &format!("mode = \"{mode}\"\nx0 = [0.7, 0.5, 2.5]\nt_max = 20.0\ndisturbance = \"random:{seed}\"\n"),
    );
    let run = Run {
        mcap: dir.join(format!("{id}.mcap")),
        id: id.clone(),
        dir,
        scenario,
    };
    let names = ServiceNames::new(&id).unwrap();
    let node = create_node("fault-witness").unwrap();
    let mut w = Witness {
        state: Receiver::open(&node, &names.state, &STATE_QOS).unwrap(),
        command: Receiver::open(&node, &names.command, &COMMAND_QOS).unwrap(),
        events: Receiver::open(&node, &names.events, &EVENTS_QOS).unwrap(),
        samples: Vec::new(),
        commands: Vec::new(),
        recorder_started: Vec::new(),
        generation: 0,
    };
    let mut recorder = run.start(Role::Recorder);
    let deadline = Instant::now() + Duration::from_secs(10);
    while w.recorder_started.is_empty() && Instant::now() < deadline {
        w.pump(Duration::from_millis(10));
    }
    let mut controller = run.start(Role::Controller);
    let mut plant = run.start(Role::Plant);

    let mut report = TrialReport::default();
    let deadline = Instant::now() + Duration::from_secs(40);
    while w.samples.len() < kill_at as usize && !w.reached() && Instant::now() < deadline {
        w.pump(Duration::from_millis(2));
    }
    let killed_at = Instant::now();
    let child = match victim {
        Role::Plant => &mut plant,
        Role::Controller => &mut controller,
        Role::Recorder => &mut recorder,
    };
    child.kill().unwrap();
    let _ = child.wait();
    let pause_end = Instant::now() + pause;
    while Instant::now() < pause_end {
        w.pump(Duration::from_millis(5));
    }
    let restarted_at = Instant::now();
    *child = run.start(victim);
    while !w.reached() && Instant::now() < deadline {
        w.pump(Duration::from_millis(20));
    }
    if !w.reached() {
        report.why.push("Θ not reached after recovery".into());
    }
    // Shut down in the launcher's order.
    let _ = wait_exit(&mut plant, Duration::from_secs(5));
    terminate(&controller);
    let _ = wait_exit(&mut controller, Duration::from_secs(5));
    let end = Instant::now();
    w.drain();
    terminate(&recorder);
    let _ = wait_exit(&mut recorder, Duration::from_secs(10));

    if victim == Role::Controller {
        check_safe_stop(&w, lockstep, killed_at, restarted_at, &mut report);
    }
    check_recording(&w, &run, victim, killed_at, end, &mut report);
    report.passed = report.why.is_empty();
    if report.passed {
        let _ = std::fs::remove_dir_all(&run.dir);
    }
    (victim, report)
}

fn check_safe_stop(
    w: &Witness,
    lockstep: bool,
    killed_at: Instant,
    restarted_at: Instant,
    report: &mut TrialReport,
) {
    let Some(&(last_fresh, generation, _)) = w.commands.iter().rev().find(|c| c.2 <= killed_at)
    else {
        return; // killed before it answered anything
    };
    let after: Vec<&Seen> = w
        .samples
        .iter()
        .filter(|s| s.generation == generation && s.sequence > last_fresh)
        .collect();
    if lockstep {
        // The plant may publish the sample answered last, never more until
        // a controller is back.
        let early = after
            .iter()
            .filter(|s| s.sequence > last_fresh + 1 && s.at < restarted_at)
            .count();
        if early > 0 {
            report.why.push(format!(
                "lockstep plant advanced {early} samples without a controller"
            ));
        }
        report.stop_deltas = Some(0.0);
        return;
    }
    match after.iter().find(|s| s.flags & state_flags::WATCHDOG != 0) {
        Some(first) => {
            // WATCHDOG on sample k: u = 0 was held from t_{k-1}.
            let deltas = (first.sequence - 1 - last_fresh) as f64;
            report.stop_deltas = Some(deltas);
            if deltas > WATCHDOG_DELTAS + 1.0 {
                report
                    .why
                    .push(format!("stopped {deltas} δ after the last fresh command"));
            }
        }
        None => report
            .why
            .push("no watchdog stop after the controller was killed".into()),
    }
}

fn check_recording(
    w: &Witness,
    run: &Run,
    victim: Role,
    killed_at: Instant,
    end: Instant,
    report: &mut TrialReport,
) {
    let segments = recorded_states(&run.mcap);
    let recorded: HashSet<(u32, u64)> = segments.iter().flatten().copied().collect();
    // The killed recorder's window ends at the newest sample its segment
    // holds, as the witness saw it. Samples arrive in order, so every
    // sample the witness saw before that one reached the recorder too, and
    // one missing from the file is lost, however long the recorder was
    // descheduled before the kill (a window ending a fixed time before the
    // kill counted a recorder descheduled for longer as losing samples).
    let killed_recorder_stop = segments.first().and_then(|first| {
        w.samples
            .iter()
            .filter(|s| first.contains(&(s.generation, s.sequence)))
            .map(|s| s.at)
            .max()
    });
    let mut windows = Vec::new();
    for (i, &started) in w.recorder_started.iter().enumerate() {
        let stop = if victim == Role::Recorder && i == 0 {
            killed_recorder_stop.unwrap_or(started).min(killed_at)
        } else {
            end
        };
        windows.push((started + MARGIN, stop));
    }
    for s in &w.samples {
        let key = (s.generation, s.sequence);
        if recorded.contains(&key) {
            continue;
        }
        if windows.iter().any(|&(a, b)| s.at >= a && s.at <= b) {
            report.lost += 1;
        } else {
            report.in_kill_window += 1;
        }
    }
    if report.lost > 0 {
        report
            .why
            .push(format!("{} samples missing from the MCAP", report.lost));
    }
}

#[test]
fn random_sigkills_keep_the_robot_safe_and_lose_no_recorded_sample() {
    let trials: u64 = std::env::var("FAULT_TRIALS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(6);
    let base_seed: u64 = std::env::var("FAULT_SEED")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(1);
    let mut faults = [0u32; 3];
    let mut passed = 0;
    let mut worst_stop: f64 = 0.0;
    let (mut lost, mut in_window) = (0, 0);
    let mut failures = Vec::new();
    for t in 0..trials {
        let lockstep = t % 2 == 0;
        let (victim, report) = trial(base_seed * 1000 + t, lockstep);
        faults[ROLES.iter().position(|&r| r == victim).unwrap()] += 1;
        if let Some(d) = report.stop_deltas {
            worst_stop = worst_stop.max(d);
        }
        lost += report.lost;
        in_window += report.in_kill_window;
        eprintln!(
            "trial {t} ({}): killed {victim:?}: {} stop {:?} δ, lost {}, unrecorded in kill window {} {:?}",
            if lockstep { "lockstep" } else { "realtime" },
            if report.passed { "ok" } else { "FAILED" },
            report.stop_deltas,
            report.lost,
            report.in_kill_window,
            report.why
        );
        if report.passed {
            passed += 1;
        } else {
            failures.push((t, victim, report.why));
        }
    }
    eprintln!(
        "fault injection: {trials} trials, {passed} passed; faults: plant {}, controller {}, recorder {}; \
         worst time to safe stop {worst_stop} δ (bound {} δ); samples lost {lost}; \
         unrecorded samples inside kill windows {in_window}",
        faults[0],
        faults[1],
        faults[2],
        WATCHDOG_DELTAS + 1.0
    );
    assert!(failures.is_empty(), "failed trials: {failures:?}");
}

/// SIGINT or SIGTERM to the launcher: every process stops, the plant's
/// last command is a stop, the MCAP is complete, and the exit code says
/// which signal it was (130 / 143).
#[test]
fn a_signal_to_the_launcher_stops_everything_cleanly_with_the_signal_exit_code() {
    for (signal, code) in [("INT", 130), ("TERM", 143)] {
        let id = run_id(&format!("sig{signal}"));
        let dir = temp_dir(&id);
        let mut launcher = spawn(&[
            "run",
            "--mode",
            "realtime",
            "--x0",
            "0.7,0.5,2.5",
            "--t-max",
            "20",
            "--run-id",
            &id,
            "--output-dir",
            dir.to_str().unwrap(),
            "--json",
        ]);
        // The launcher cleans up this id's services before it writes the
        // scenario: a witness that opened the state service before that
        // would be left on a removed service.
        let scenario = dir.join(&id).join("scenario.toml");
        wait_until("the scenario file", Duration::from_secs(30), || {
            scenario.exists()
        });
        let names = ServiceNames::new(&id).unwrap();
        let node = create_node("signal-witness").unwrap();
        let state = Receiver::<StateSample>::open(&node, &names.state, &STATE_QOS).unwrap();
        // Signal once the run is under way (a few samples in).
        let mut seen = 0;
        let deadline = Instant::now() + Duration::from_secs(20);
        while seen < 10 && Instant::now() < deadline {
            let _ = state.wait(Duration::from_millis(20));
            while state.receive().unwrap().is_some() {
                seen += 1;
            }
        }
        assert!(seen >= 10, "the run did not start");
        std::process::Command::new("kill")
            .args([&format!("-{signal}"), &launcher.id().to_string()])
            .status()
            .unwrap();
        assert_eq!(wait_exit(&mut launcher, Duration::from_secs(30)), code);
        let mut out = String::new();
        std::io::Read::read_to_string(launcher.stdout.as_mut().unwrap(), &mut out).unwrap();
        let summary: serde_json::Value = serde_json::from_str(out.trim()).unwrap();
        // recorder and controller exit 0, the plant 3 (stopped before Θ):
        // none had to be killed.
        assert_eq!(
            summary["exit_codes"],
            serde_json::json!([0, 0, 3]),
            "{signal}"
        );
        let stats = &summary["plant_stats"];
        assert!(
            stats["stop_commands"].as_u64().unwrap() >= 1,
            "{signal}: {stats}"
        );
        let mcap = dir.join(&id).join(format!("{id}.mcap"));
        // Finished: summary and footer written (a controller that skipped
        // samples under load leaves diagnostics gaps, which `verify` also
        // reports; completeness is what the shutdown is responsible for).
        let scan = recorder::scan::scan_file(&mcap).unwrap();
        assert!(scan.is_complete(), "{signal}: the MCAP was not finished");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
