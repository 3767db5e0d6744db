//! Bad data from a peer: the controller rejects bad samples with a named
//! event and a stop command and keeps running; the plant rejects commands
//! outside U and holds u = 0. The test process plays the other side.

mod ipc_support;

use ipc_support::played::PlayedPlant;
use ipc_support::*;
use shared::contract::ports::{create_node, Receiver, Sender};
use shared::contract::{
    command_status, state_flags, Command, Event, EventCode, ServiceNames, StateSample, COMMAND_QOS,
    EVENTS_QOS, STATE_QOS,
};
use std::time::Duration;

const WAIT: Duration = Duration::from_secs(10);

#[test]
fn controller_rejects_bad_samples_with_named_events_and_stop_commands() {
    let id = run_id("badsamples");
    let dir = temp_dir(&id);
    let scenario = scenario_file(&dir, "policy = \"kaux\"\n");
    let plant = PlayedPlant::open(&id, "test-plant");
    let mut controller = plant.spawn_controller(&scenario, WAIT);
    let PlayedPlant {
        commands,
        events,
        states,
        ..
    } = plant;

    // time_s = k δ, as the handshake requires (another δ is refused).
    let delta = shared::scenario::Scenario::default().params().delta;
    let good = |k: u64| StateSample::new(k, k as f64 * delta, &[0.5, 0.0, 1.0], 0).unwrap();
    let with = |k: u64, x: [f64; 3]| StateSample::new(k, k as f64 * delta, &x, 0).unwrap();
    let mut wrong_dim = good(9);
    wrong_dim.state_dim = 7;
    let cases: Vec<(StateSample, Option<EventCode>)> = vec![
        (good(0), None),
        (
            with(1, [f64::NAN, 0.0, 0.0]),
            Some(EventCode::SampleNotFinite),
        ),
        (
            with(2, [0.0, f64::NEG_INFINITY, 0.0]),
            Some(EventCode::SampleNotFinite),
        ),
        (
            with(3, [1e300, -1e300, 0.0]),
            Some(EventCode::SampleOutsideX),
        ),
        (good(4), None),
        (good(4), Some(EventCode::SampleRepeated)),
        (good(2), Some(EventCode::SampleOutOfOrder)),
        (wrong_dim, Some(EventCode::SampleWrongDimension)),
        (with(10, [f64::MIN_POSITIVE / 4.0, 0.0, 0.0]), None),
        (good(11), None),
    ];
    for (sample, rejection) in cases {
        states.send(sample).unwrap();
        if rejection == Some(EventCode::SampleRepeated) {
            // Sample 4 has its answer already: an event, no second command.
            let event = loop {
                let e = next(&events, WAIT).expect("no event");
                if e.event_code() == Some(EventCode::SampleRepeated) {
                    break e;
                }
            };
            assert_eq!(event.sequence, 4);
            continue;
        }
        let command = next(&commands, WAIT).expect("no answer");
        assert_eq!(command.answers_sequence, sample.sequence);
        match rejection {
            None => assert_eq!(command.status, command_status::APPLY, "{sample:?}"),
            Some(code) => {
                assert_eq!(command.status, command_status::STOP, "{sample:?}");
                assert_eq!(command.control(), &[0.0, 0.0]);
                assert_eq!(command.reason, code as u32);
                // The named event for this sample (skipping the start event).
                let event = loop {
                    let e = next(&events, WAIT).expect("no event");
                    if !matches!(
                        e.event_code(),
                        Some(EventCode::Started | EventCode::SampleGap)
                    ) {
                        break e;
                    }
                };
                assert_eq!(event.event_code(), Some(code), "{}", event.text());
                assert!(event.text().contains(code.name()));
            }
        }
    }
    assert!(
        controller.try_wait().unwrap().is_none(),
        "the controller must keep running"
    );
    terminate(&controller);
    assert_eq!(wait_exit(&mut controller, WAIT), 0);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn plant_rejects_commands_outside_the_bounds_and_holds_zero() {
    let id = run_id("badcommands");
    let dir = temp_dir(&id);
    let scenario = scenario_file(&dir, "mode = \"lockstep\"\nx0 = [0.5, 0.0, 1.0]\n");
    let names = ServiceNames::new(&id).unwrap();
    let node = create_node("test-controller").unwrap();
    let states = Receiver::<StateSample>::open(&node, &names.state, &STATE_QOS).unwrap();
    let events = Receiver::<Event>::open(&node, &names.events, &EVENTS_QOS).unwrap();
    let commands = Sender::<Command>::open(&node, &names.command, &COMMAND_QOS).unwrap();
    let mut plant = spawn(&[
        "plant",
        "--run-id",
        &id,
        "--scenario",
        scenario.to_str().unwrap(),
    ]);
    let mut bad_status = Command::apply(0, &[0.0, 0.0]).unwrap();
    bad_status.status = 42;
    let bad: Vec<(Command, EventCode)> = vec![
        (
            Command::apply(0, &[2.0, 0.0]).unwrap(),
            EventCode::CommandOutOfBounds,
        ),
        (
            Command::apply(0, &[0.0, f64::NAN]).unwrap(),
            EventCode::CommandOutOfBounds,
        ),
        (
            Command::apply(0, &[1.0, 1.0, 1.0]).unwrap(),
            EventCode::CommandWrongDimension,
        ),
        (bad_status, EventCode::CommandBadStatus),
    ];
    let first = next(&states, WAIT).expect("no sample");
    let mut x = first.state().to_vec();
    let mut k = first.sequence;
    for (mut command, code) in bad {
        command.answers_sequence = k;
        commands.send(command).unwrap();
        let sample = next(&states, WAIT).expect("no sample");
        assert_eq!(sample.sequence, k + 1);
        assert!(sample.has(state_flags::STOPPED), "{sample:?}");
        assert_eq!(
            sample.state(),
            &x[..],
            "u = 0 and no disturbance: the state must not move"
        );
        let event = loop {
            let e = next(&events, WAIT).expect("no event");
            if e.event_code() != Some(EventCode::Started) {
                break e;
            }
        };
        assert_eq!(event.event_code(), Some(code), "{}", event.text());
        x = sample.state().to_vec();
        k = sample.sequence;
    }
    // A valid command moves the plant again.
    commands
        .send(Command::apply(k, &[1.0, 1.0]).unwrap())
        .unwrap();
    let sample = next(&states, WAIT).expect("no sample");
    assert!(!sample.has(state_flags::STOPPED));
    assert_ne!(sample.state(), &x[..]);
    terminate(&plant);
    wait_exit(&mut plant, WAIT);
    let _ = std::fs::remove_dir_all(&dir);
}
