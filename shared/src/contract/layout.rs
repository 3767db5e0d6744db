//! Checks the byte layout documented in `docs/plant-contract.md`. If one of
//! these fails, the document (and any foreign plant) is out of date.

use super::*;
use std::mem::{align_of, offset_of, size_of};

#[test]
fn state_sample_layout() {
    assert_eq!(size_of::<StateSample>(), 96);
    assert_eq!(align_of::<StateSample>(), 8);
    assert_eq!(offset_of!(StateSample, sequence), 0);
    assert_eq!(offset_of!(StateSample, time_s), 8);
    assert_eq!(offset_of!(StateSample, state), 16);
    assert_eq!(offset_of!(StateSample, state_dim), 80);
    assert_eq!(offset_of!(StateSample, flags), 84);
    assert_eq!(offset_of!(StateSample, overruns), 88);
}

#[test]
fn command_layout() {
    assert_eq!(size_of::<Command>(), 72);
    assert_eq!(align_of::<Command>(), 8);
    assert_eq!(offset_of!(Command, answers_sequence), 0);
    assert_eq!(offset_of!(Command, control), 8);
    assert_eq!(offset_of!(Command, control_dim), 40);
    assert_eq!(offset_of!(Command, status), 44);
    assert_eq!(offset_of!(Command, compute_time_us), 48);
    assert_eq!(offset_of!(Command, command_sequence), 56);
    assert_eq!(offset_of!(Command, reason), 64);
    assert_eq!(offset_of!(Command, _reserved), 68);
}

#[test]
fn diagnostics_layout() {
    assert_eq!(size_of::<Diagnostics>(), 1632);
    assert_eq!(align_of::<Diagnostics>(), 8);
    assert_eq!(offset_of!(Diagnostics, answers_sequence), 0);
    assert_eq!(offset_of!(Diagnostics, time_s), 8);
    assert_eq!(offset_of!(Diagnostics, value), 16);
    assert_eq!(offset_of!(Diagnostics, value_kaux), 24);
    assert_eq!(offset_of!(Diagnostics, solve_time_us), 32);
    assert_eq!(offset_of!(Diagnostics, policy), 40);
    assert_eq!(offset_of!(Diagnostics, lambda_intervals), 44);
    assert_eq!(offset_of!(Diagnostics, lambda_row_len), 48);
    assert_eq!(offset_of!(Diagnostics, control_dim), 52);
    assert_eq!(offset_of!(Diagnostics, state_dim), 56);
    assert_eq!(offset_of!(Diagnostics, prediction_len), 60);
    assert_eq!(offset_of!(Diagnostics, lambda), 64);
    assert_eq!(offset_of!(Diagnostics, prediction), 576);
    assert_eq!(offset_of!(Diagnostics, solve_status), 1600);
}

#[test]
fn ground_truth_layout() {
    assert_eq!(size_of::<GroundTruth>(), 96);
    assert_eq!(align_of::<GroundTruth>(), 8);
    assert_eq!(offset_of!(GroundTruth, sequence), 0);
    assert_eq!(offset_of!(GroundTruth, time_s), 8);
    assert_eq!(offset_of!(GroundTruth, disturbance), 16);
    assert_eq!(offset_of!(GroundTruth, disturbance_dim), 48);
    assert_eq!(offset_of!(GroundTruth, control_dim), 52);
    assert_eq!(offset_of!(GroundTruth, control_applied), 56);
    assert_eq!(offset_of!(GroundTruth, running_cost), 88);
}

#[test]
fn event_layout() {
    assert_eq!(size_of::<Event>(), 256);
    assert_eq!(align_of::<Event>(), 8);
    assert_eq!(offset_of!(Event, time_s), 0);
    assert_eq!(offset_of!(Event, sequence), 8);
    assert_eq!(offset_of!(Event, source), 16);
    assert_eq!(offset_of!(Event, level), 20);
    assert_eq!(offset_of!(Event, code), 24);
    assert_eq!(offset_of!(Event, text_len), 28);
    assert_eq!(offset_of!(Event, text), 32);
}

#[test]
fn type_names_are_explicit_and_versioned() {
    use iceoryx2::prelude::ZeroCopySend;
    // SAFETY: `type_name` only returns the string given to the derive.
    let names = unsafe {
        [
            StateSample::type_name(),
            Command::type_name(),
            Diagnostics::type_name(),
            GroundTruth::type_name(),
            Event::type_name(),
        ]
    };
    assert_eq!(
        names,
        [
            "mmpc.StateSample.v1",
            "mmpc.Command.v1",
            "mmpc.Diagnostics.v1",
            "mmpc.GroundTruth.v1",
            "mmpc.Event.v1"
        ]
    );
}

#[test]
fn scenario_announcement_layout() {
    use super::handshake::ScenarioAnnouncement as A;
    assert_eq!(size_of::<A>(), 264);
    assert_eq!(align_of::<A>(), 8);
    let offsets = [
        (offset_of!(A, contract_version), 0),
        (offset_of!(A, mode), 4),
        (offset_of!(A, delta_s), 8),
        (offset_of!(A, t_max_s), 16),
        (offset_of!(A, watchdog_timeout_s), 24),
        (offset_of!(A, state_dim), 32),
        (offset_of!(A, control_dim), 36),
        (offset_of!(A, x0), 40),
        (offset_of!(A, target_eps1), 104),
        (offset_of!(A, target_eps2), 112),
        (offset_of!(A, state_radius), 120),
        (offset_of!(A, d_max), 128),
        (offset_of!(A, control_min), 136),
        (offset_of!(A, control_max), 144),
        (offset_of!(A, prediction_horizon_s), 152),
        (offset_of!(A, formulas), 160),
        (offset_of!(A, run_id_len), 164),
        (offset_of!(A, run_id), 168),
        (offset_of!(A, model), 232),
    ];
    for (i, (got, want)) in offsets.iter().enumerate() {
        assert_eq!(got, want, "field {i}");
    }
}

#[test]
fn plant_report_layout() {
    use super::handshake::PlantReport as R;
    assert_eq!(size_of::<R>(), 168);
    assert_eq!(align_of::<R>(), 8);
    let offsets = [
        (offset_of!(R, contract_version), 0),
        (offset_of!(R, mode), 4),
        (offset_of!(R, delta_s), 8),
        (offset_of!(R, x0), 16),
        (offset_of!(R, state_dim), 80),
        (offset_of!(R, kind), 84),
        (offset_of!(R, pid), 88),
        (offset_of!(R, name_len), 92),
        (offset_of!(R, name), 96),
        (offset_of!(R, disturbance), 128),
        (offset_of!(R, watchdog_timeout_s), 160),
    ];
    for (i, (got, want)) in offsets.iter().enumerate() {
        assert_eq!(got, want, "field {i}");
    }
}
