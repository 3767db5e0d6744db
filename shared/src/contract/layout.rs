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
