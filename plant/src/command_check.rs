//! The plant's check of an incoming command: it is applied only if it has
//! the model's dimension, a known status and every component finite and in
//! `U`. A peer's bad data is turned into a named rejection, never a panic.
//!
//! Decisions (also in `docs/bad-input.md`): the edges of `U` are inside
//! (`|u| = 1` is a full wheel command), subnormal numbers are finite values
//! like any other, and the fields a reader must ignore (entries past
//! `control_dim`, `reason` of an `APPLY`, `_reserved`) are not read. A
//! `STOP` holds `u = 0` whatever its control array holds. Which sample a
//! command answers is checked by the caller (lockstep and realtime differ).

use crate::watchdog::Held;
use shared::contract::{command_status, Command, EventCode};
use shared::model::Control;

/// Why the plant rejected a command.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum CommandRejection {
    /// `control_dim` differs from the model's `M`.
    WrongDimension {
        /// The dimension given.
        given: u32,
    },
    /// `status` is not a [`command_status`] value.
    BadStatus {
        /// The status given.
        status: u32,
    },
    /// A component is NaN, infinite or outside `[min, max]`.
    OutOfBounds {
        /// Which component.
        index: usize,
        /// Its value.
        value: f64,
    },
}

impl CommandRejection {
    /// The event code reported for this rejection.
    pub fn code(&self) -> EventCode {
        match self {
            Self::WrongDimension { .. } => EventCode::CommandWrongDimension,
            Self::BadStatus { .. } => EventCode::CommandBadStatus,
            Self::OutOfBounds { .. } => EventCode::CommandOutOfBounds,
        }
    }
}

impl std::fmt::Display for CommandRejection {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::WrongDimension { given } => write!(f, "control_dim = {given}"),
            Self::BadStatus { status } => write!(f, "status = {status}"),
            Self::OutOfBounds { index, value } => write!(f, "control[{index}] = {value}"),
        }
    }
}

/// Checks `command` against the control box `[min, max]`.
pub fn check_command<const M: usize>(
    command: &Command,
    min: &Control<M>,
    max: &Control<M>,
) -> Result<Held<M>, CommandRejection> {
    if command.control_dim as usize != M {
        return Err(CommandRejection::WrongDimension {
            given: command.control_dim,
        });
    }
    match command.status {
        command_status::STOP => return Ok(Held::Stop),
        command_status::APPLY => {}
        status => return Err(CommandRejection::BadStatus { status }),
    }
    let mut u = Control::<M>::zeros();
    for (index, (&value, slot)) in command.control().iter().zip(u.iter_mut()).enumerate() {
        if !(value.is_finite() && value >= min[index] && value <= max[index]) {
            return Err(CommandRejection::OutOfBounds { index, value });
        }
        *slot = value;
    }
    Ok(Held::Apply(u))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn bounds() -> (Control<2>, Control<2>) {
        (
            Control::<2>::from([-1.0, -1.0]),
            Control::<2>::from([1.0, 1.0]),
        )
    }

    #[test]
    fn accepts_in_bounds_and_stop_commands() {
        let (min, max) = bounds();
        let ok = Command::apply(0, &[1.0, -1.0]).unwrap();
        assert_eq!(
            check_command(&ok, &min, &max),
            Ok(Held::Apply(Control::<2>::from([1.0, -1.0])))
        );
        assert_eq!(
            check_command(&Command::stop(0, 2, 0), &min, &max),
            Ok(Held::Stop)
        );
    }

    /// One case per check, so removing any check lets its case through.
    #[test]
    fn rejects_every_kind_of_bad_command() {
        let (min, max) = bounds();
        for (values, index) in [
            ([1.5, 0.0], 0),
            ([0.0, -1.0 - f64::EPSILON], 1),
            ([1e300, 0.0], 0),
            ([0.0, f64::MIN], 1),
            ([0.0, f64::NAN], 1),
            ([f64::NEG_INFINITY, 0.0], 0),
            ([0.0, f64::INFINITY], 1),
        ] {
            let command = Command::apply(0, &values).unwrap();
            let rejection = check_command(&command, &min, &max).unwrap_err();
            assert!(
                matches!(rejection, CommandRejection::OutOfBounds { index: i, .. } if i == index),
                "{values:?}: {rejection:?}"
            );
            assert_eq!(rejection.code(), EventCode::CommandOutOfBounds);
        }
        for dim in [0, 1, 3, 4, u32::MAX] {
            let mut wrong_dim = Command::apply(0, &[0.0, 0.0]).unwrap();
            wrong_dim.control_dim = dim;
            assert_eq!(
                check_command(&wrong_dim, &min, &max).unwrap_err(),
                CommandRejection::WrongDimension { given: dim }
            );
        }
        for status in [2, 7, u32::MAX] {
            let mut bad_status = Command::apply(0, &[0.0, 0.0]).unwrap();
            bad_status.status = status;
            assert_eq!(
                check_command(&bad_status, &min, &max).unwrap_err().code(),
                EventCode::CommandBadStatus
            );
        }
    }

    #[test]
    fn the_box_edges_subnormals_and_ignored_fields_are_accepted() {
        let (min, max) = bounds();
        let tiny = f64::MIN_POSITIVE / 8.0;
        for values in [[1.0, -1.0], [-1.0, 1.0], [tiny, -tiny], [-0.0, 0.0]] {
            let command = Command::apply(0, &values).unwrap();
            assert_eq!(
                check_command(&command, &min, &max),
                Ok(Held::Apply(Control::<2>::from(values)))
            );
        }
        // Entries past control_dim, reason and _reserved are not read.
        let mut tail = Command::apply(0, &[0.5, 0.5]).unwrap();
        tail.control[2] = f64::NAN;
        tail.control[3] = 1e300;
        tail.reason = 99;
        tail._reserved = 7;
        tail.compute_time_us = f64::NAN;
        assert!(check_command(&tail, &min, &max).is_ok());
    }

    #[test]
    fn a_stop_command_stops_whatever_its_control_holds() {
        let (min, max) = bounds();
        let mut stop = Command::stop(0, 2, 0);
        stop.control[0] = f64::NAN;
        assert_eq!(check_command(&stop, &min, &max), Ok(Held::Stop));
        // ...but a stop of the wrong dimension is still a wrong dimension.
        stop.control_dim = 5;
        assert!(check_command(&stop, &min, &max).is_err());
    }
}
