//! Fuzz-style test of the real plant process: the test process plays a
//! foreign controller and answers each state sample with a seeded random
//! command — valid, stop, NaN/±∞, outside the control box, wrong dimension,
//! unknown status, garbage in the fields a reader must ignore — preceded by
//! noise the plant must ignore: stale commands (answering an older sample),
//! commands from the future and duplicates of the previous command.
//!
//! Lockstep: an in-test [`Simulator`] replays what the plant must have done,
//! so every state sample is checked bit for bit; a rejected command must
//! produce its named event, the `STOPPED` flag, `u = 0` in the ground truth
//! and no motion (no disturbance). Realtime: the timing decides which
//! command is held, so the check is the safety property — the control
//! actually applied is always zero or one of the valid commands, never a
//! rejected one — plus one named event per rejected command.
//!
//! `FUZZ_SEED` (default 1) and `FUZZ_CASES` (default 600 lockstep commands,
//! a third of that in realtime) widen the search; a failure prints its seed.

mod ipc_support;

use ipc_support::fuzz::{
    collect_events, fuzz_settings, KillOnDrop, Rng, SeedReport, Tally, NON_FINITE,
};
use ipc_support::*;
use plant::simulator::Simulator;
use shared::contract::ports::{create_node, IpcNode, Receiver, Sender};
use shared::contract::{
    state_flags, Command, Event, EventCode, EventSource, GroundTruth, ServiceNames, StateSample,
    COMMAND_QOS, EVENTS_QOS, GROUND_TRUTH_QOS, STATE_QOS,
};
use shared::disturbance::DisturbanceSpec;
use shared::scenario::Scenario;
use shared::unicycle::{Unicycle, UnicycleControl};
use std::time::Duration;

const WAIT: Duration = Duration::from_secs(10);

/// One generated answer to sample `k`.
#[derive(Debug, Clone, Copy)]
struct Case {
    kind: &'static str,
    command: Command,
    /// `None`: the plant must reject it with this code and hold zero.
    expect: Result<UnicycleControl, Option<EventCode>>,
}

const KINDS: &[&str] = &[
    "valid",
    "valid",
    "valid_box_edge",
    "valid_garbage_tail",
    "stop",
    "out_of_bounds",
    "not_finite",
    "wrong_dimension",
    "bad_status",
];

fn small(rng: &mut Rng) -> [f64; 2] {
    [rng.uniform(-0.3, 0.3), rng.uniform(-0.3, 0.3)]
}

/// A command answering `k` of `kind`; `Err(None)` is a stop command.
fn case(rng: &mut Rng, kind: &'static str, k: u64) -> Case {
    let apply = |u: [f64; 2]| Command::apply(k, &u).unwrap();
    let (mut command, expect) = match kind {
        "valid_box_edge" => {
            // Turning on the spot at full wheel command: exactly on ∂U.
            let u = rng.pick(&[[1.0, -1.0], [-1.0, 1.0], [-0.0, 0.0]]);
            (apply(u), Ok(u))
        }
        "valid_garbage_tail" => {
            let u = small(rng);
            let mut c = apply(u);
            c.control[2] = f64::NAN;
            c.control[3] = 1e300;
            c.reason = rng.next_u64() as u32;
            c._reserved = rng.next_u64() as u32;
            (c, Ok(u))
        }
        "stop" => (Command::stop(k, 2, rng.next_u64() as u32), Err(None)),
        "out_of_bounds" => {
            let mut u = small(rng);
            u[rng.below(2) as usize] = rng.pick(&[
                1.0 + f64::EPSILON,
                -1.000_001,
                2.0,
                1e300,
                f64::MIN,
                f64::MAX,
            ]);
            (apply(u), Err(Some(EventCode::CommandOutOfBounds)))
        }
        "not_finite" => {
            let mut u = small(rng);
            u[rng.below(2) as usize] = rng.pick(&NON_FINITE);
            (apply(u), Err(Some(EventCode::CommandOutOfBounds)))
        }
        "wrong_dimension" => {
            let mut c = apply(small(rng));
            c.control_dim = rng.pick(&[0, 1, 3, 4, 5, u32::MAX]);
            (c, Err(Some(EventCode::CommandWrongDimension)))
        }
        "bad_status" => {
            let mut c = apply(small(rng));
            c.status = rng.pick(&[2, 3, 7, u32::MAX]);
            (c, Err(Some(EventCode::CommandBadStatus)))
        }
        _ => {
            let u = small(rng);
            (apply(u), Ok(u))
        }
    };
    // The plant subtracts this to report IPC latency: garbage must not hurt.
    command.compute_time_us = rng.pick(&[0.0, 12.5, -1.0, 1e300]);
    command.command_sequence = rng.next_u64();
    Case {
        kind,
        command,
        expect: expect.map(UnicycleControl::from),
    }
}

fn is_command_event(event: &Event) -> bool {
    event.source == EventSource::Plant as u32 && (30..=32).contains(&event.code)
}

/// A rejected command's event, or the `command_stale` event of an ignored one.
fn is_command_or_stale_event(event: &Event) -> bool {
    is_command_event(event)
        || (event.source == EventSource::Plant as u32
            && event.code == EventCode::CommandStale as u32)
}

/// The ports of the foreign controller this test plays on run `id`.
struct ForeignController {
    _node: IpcNode,
    states: Receiver<StateSample>,
    truths: Receiver<GroundTruth>,
    events: Receiver<Event>,
    commands: Sender<Command>,
}

impl ForeignController {
    fn open(id: &str) -> Self {
        let names = ServiceNames::new(id).unwrap();
        let node = create_node("fuzz-controller").unwrap();
        Self {
            states: Receiver::open(&node, &names.state, &STATE_QOS).unwrap(),
            truths: Receiver::open(&node, &names.ground_truth, &GROUND_TRUTH_QOS).unwrap(),
            events: Receiver::open(&node, &names.events, &EVENTS_QOS).unwrap(),
            commands: Sender::open(&node, &names.command, &COMMAND_QOS).unwrap(),
            _node: node,
        }
    }
}

/// The plant of run `id` on `scenario`, with the `extra` flags.
fn spawn_plant(id: &str, scenario: &std::path::Path, extra: &[&str]) -> KillOnDrop {
    let scenario = scenario.to_str().unwrap();
    let mut args = vec!["plant", "--run-id", id, "--scenario", scenario];
    args.extend_from_slice(extra);
    KillOnDrop(spawn(&args))
}

/// Asserts the plant survived the fuzzing, then stops it with SIGTERM: it
/// must exit as a run that ended (0, 3 or 4), not with a failure.
fn stop_running_plant(plant: &mut KillOnDrop) {
    assert!(
        plant.try_wait().unwrap().is_none(),
        "the plant must keep running"
    );
    terminate(plant);
    let code = wait_exit(plant, WAIT);
    assert!(matches!(code, 0 | 3 | 4), "plant exit code {code}");
}

fn plant_stats(path: &std::path::Path) -> serde_json::Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap()
}

#[test]
fn lockstep_plant_rejects_bad_commands_and_holds_zero() {
    let (seed, cases) = fuzz_settings(600);
    let _report = SeedReport {
        test: "fuzz_plant",
        seed,
        cases,
    };
    let id = run_id("fuzzplant");
    let dir = temp_dir(&id);
    let scenario_path = scenario_file(
        &dir,
        "mode = \"lockstep\"\nx0 = [0.5, 0.0, 1.0]\nt_max = 10000.0\ndisturbance = \"none\"\n",
    );
    let scenario = Scenario::load(&scenario_path).unwrap();
    let model = Unicycle::new(scenario.params()).unwrap();
    let x0 = Unicycle::state(scenario.x0[0], scenario.x0[1], scenario.x0[2]);
    let mut oracle = Simulator::new(model, DisturbanceSpec::None, x0);
    let stats_path = dir.join("plant-stats.json");

    let ports = ForeignController::open(&id);
    let mut plant = spawn_plant(
        &id,
        &scenario_path,
        &["--stats", stats_path.to_str().unwrap()],
    );

    let mut rng = Rng::new(seed);
    let mut tally = Tally::default();
    let (mut ignored, mut rejected, mut stops) = (0u64, 0u64, 0u64);
    let mut previous: Option<Command> = None;
    let mut expected_flags = 0;
    let mut sample = next(&ports.states, WAIT).expect("no first sample");
    for _ in 0..cases {
        let k = sample.sequence;
        assert_eq!(k, oracle.interval(), "{sample:?}");
        assert_eq!(sample.state(), oracle.state().as_slice(), "sample {k}");
        assert_eq!(
            sample.flags & !state_flags::LOCKSTEP,
            expected_flags,
            "flags of sample {k}"
        );
        if sample.has(state_flags::FINAL) {
            break;
        }
        // Noise the plant must ignore without moving.
        let mut noise_sent = 0;
        for _ in 0..rng.below(3) {
            let noise = match (rng.below(3), previous) {
                (0, Some(p)) => ("duplicate", p),
                (1, _) if k > 0 => {
                    let j = k - 1 - rng.below(k.min(5));
                    let stale = case(&mut rng, "valid", j);
                    ("stale", stale.command)
                }
                _ => {
                    let kind = rng.pick(KINDS);
                    let future = k + 1 + rng.below(1000);
                    ("future", case(&mut rng, kind, future).command)
                }
            };
            tally.add(noise.0);
            ignored += 1;
            noise_sent += 1;
            ports.commands.send(noise.1).unwrap();
        }
        let kind = rng.pick(KINDS);
        let case = case(&mut rng, kind, k);
        tally.add(case.kind);
        ports.commands.send(case.command).unwrap();
        previous = Some(case.command);

        // The plant reads the noise first: one `command_stale` event each,
        // then the real command's own event if it is rejected.
        let rejected_code = match case.expect {
            Err(Some(code)) => Some(code),
            _ => None,
        };
        let reported = collect_events(
            &ports.events,
            noise_sent + usize::from(rejected_code.is_some()),
            is_command_or_stale_event,
            WAIT,
        );
        for stale in &reported[..noise_sent] {
            assert_eq!(
                stale.event_code(),
                Some(EventCode::CommandStale),
                "{}",
                stale.text()
            );
            assert_eq!(stale.sequence, k, "{}", stale.text());
        }
        let u = match case.expect {
            Ok(u) => {
                expected_flags = 0;
                u
            }
            Err(code) => {
                expected_flags = state_flags::STOPPED;
                match code {
                    Some(code) => {
                        rejected += 1;
                        let event = reported[noise_sent];
                        assert_eq!(event.event_code(), Some(code), "{}", event.text());
                        assert_eq!(event.sequence, k, "{}", event.text());
                    }
                    None => stops += 1,
                }
                UnicycleControl::zeros()
            }
        };
        let before = *oracle.state();
        let record = oracle.advance(&u);
        let truth = next(&ports.truths, WAIT).expect("no ground truth");
        assert_eq!(truth.sequence, k);
        assert_eq!(
            truth.control_applied(),
            record.control.as_slice(),
            "{case:?}"
        );
        sample = next(&ports.states, WAIT).expect("no sample");
        if case.expect.is_err() {
            assert_eq!(
                truth.control_applied(),
                &[0.0, 0.0],
                "u = 0 after {}",
                case.kind
            );
            assert_eq!(
                sample.state(),
                before.as_slice(),
                "no motion after {}",
                case.kind
            );
        }
    }
    stop_running_plant(&mut plant);
    let stats = plant_stats(&stats_path);
    assert_eq!(stats["rejected_commands"], rejected, "{stats}");
    assert_eq!(stats["stale_commands"], ignored, "{stats}");
    assert_eq!(stats["stop_commands"], stops, "{stats}");
    println!("fuzz_plant lockstep seed {seed}: {cases} answers, {ignored} ignored; kinds: {tally}");
    println!("fuzz_plant lockstep: {rejected} rejected with a named event, {stops} stop commands");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn realtime_plant_never_applies_a_rejected_command() {
    let (seed, cases) = fuzz_settings(600);
    let cases = (cases / 3).max(10);
    let _report = SeedReport {
        test: "fuzz_plant",
        seed,
        cases,
    };
    let id = run_id("fuzzplantrt");
    let dir = temp_dir(&id);
    let scenario_path = scenario_file(
        &dir,
        "mode = \"realtime\"\nx0 = [0.5, 0.0, 1.0]\nt_max = 10000.0\ndelta = 0.005\ndisturbance = \"none\"\n",
    );
    let ports = ForeignController::open(&id);
    let mut plant = spawn_plant(&id, &scenario_path, &[]);
    let mut rng = Rng::new(seed ^ 0x5EED);
    let mut valid: Vec<(u64, UnicycleControl)> = Vec::new();
    let mut rejected = 0;
    let mut tally = Tally::default();
    let mut last_state: Option<StateSample> = None;
    let mut checked_truths = 0;
    for _ in 0..cases {
        let sample = next(&ports.states, WAIT).expect("no sample");
        let kind = rng.pick(KINDS);
        let case = case(&mut rng, kind, sample.sequence);
        tally.add(case.kind);
        ports.commands.send(case.command).unwrap();
        match case.expect {
            Ok(u) => valid.push((sample.sequence, u)),
            Err(Some(_)) => rejected += 1,
            Err(None) => {}
        }
        while let Some(truth) = ports.truths.receive().unwrap() {
            check_applied(&truth, &valid);
            checked_truths += 1;
        }
        last_state = Some(sample);
    }
    // Every rejected command is reported once, however late it arrived.
    let reported = collect_events(&ports.events, rejected, is_command_event, WAIT);
    assert_eq!(reported.len(), rejected);
    stop_running_plant(&mut plant);
    while let Some(truth) = ports.truths.receive().unwrap() {
        check_applied(&truth, &valid);
        checked_truths += 1;
    }
    assert!(checked_truths > 0 && last_state.is_some());
    println!(
        "fuzz_plant realtime seed {seed}: {cases} answers, {rejected} rejected with a named event, \
         {checked_truths} intervals checked; kinds: {tally}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// The control held over an interval is zero or a valid command answering
/// that interval's sample or the one before (the watchdog's freshness).
fn check_applied(truth: &GroundTruth, valid: &[(u64, UnicycleControl)]) {
    let applied = truth.control_applied();
    assert!(applied.iter().all(|u| u.abs() <= 1.0), "{truth:?}");
    if applied == [0.0, 0.0] {
        return;
    }
    let k = truth.sequence;
    assert!(
        valid
            .iter()
            .any(|(j, u)| (*j == k || *j + 1 == k) && u.as_slice() == applied),
        "interval {k} held {applied:?}, not a valid fresh command"
    );
}
