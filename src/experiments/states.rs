//! The fixed, documented set of initial states the experiments start from.
//!
//! `X0 = X` is the unit disk (`R = 1`) times all headings. The set is chosen
//! to hit every case the auxiliary law `k_aux` and the MPC treat differently:
//! the boundary `‖(x, y)‖ = R` and the interior, all four quadrants and the
//! axes, headings that need a 180° turn before moving, the strip `|x| < ε0`
//! (where the two aim points of `φ1` switch sides), headings next to the wrap
//! at `±π`, and a state close to `Θ` but facing away. The names are stable:
//! tables, plots and the peer comparison refer to states by name.

// The states are written with four decimals (0.7071, 0.7854, …) on purpose:
// they print exactly on a `sim --x0` command line and 45° points lie inside
// the rim, so clippy's "use the constant" advice does not apply.
#![allow(clippy::approx_constant)]

/// One initial state of the experiment set.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InitialState {
    /// Stable short name used in tables, plots and file names.
    pub name: &'static str,
    /// `x`, metres.
    pub x: f64,
    /// `y`, metres.
    pub y: f64,
    /// `θ`, radians.
    pub theta: f64,
    /// Why the state is in the set.
    pub why: &'static str,
}

/// √2 / 2 to four places (as the `sim` default `--x0`), so that points at 45°
/// lie just inside the rim and print exactly on a command line.
const HALF_SQRT2: f64 = 0.7071;

/// The full set (`R = 1`, `ε0 = 0.04`, `ε1 = 0.1` of the paper's example).
pub const ALL: [InitialState; 12] = [
    InitialState {
        name: "q2-rim-facing-in",
        x: -HALF_SQRT2,
        y: HALF_SQRT2,
        theta: -0.7854,
        why: "boundary, quadrant II, already heading at the origin (the `sim` default)",
    },
    InitialState {
        name: "q1-rim-facing-out",
        x: HALF_SQRT2,
        y: HALF_SQRT2,
        theta: 0.7854,
        why: "boundary, quadrant I, heading straight away: a 180° turn",
    },
    InitialState {
        name: "x-rim-facing-out",
        x: 1.0,
        y: 0.0,
        theta: 0.0,
        why: "boundary on the +x axis, heading away: 180° turn, narrowest cone",
    },
    InitialState {
        name: "y-rim-facing-out",
        x: 0.0,
        y: -1.0,
        theta: -1.5708,
        why: "boundary on the −y axis (inside the strip |x| < ε0), heading away",
    },
    InitialState {
        name: "q3-inside-east",
        x: -0.4,
        y: -0.3,
        theta: 0.0,
        why: "interior, quadrant III, heading 0: a small turn",
    },
    InitialState {
        name: "q4-inside-north",
        x: 0.5,
        y: -0.5,
        theta: 1.5,
        why: "interior, quadrant IV, heading roughly north",
    },
    InitialState {
        name: "strip-up-east",
        x: 0.02,
        y: 0.8,
        theta: 0.0,
        why: "strip 0 < x < ε0, aim points on both sides of the robot",
    },
    InitialState {
        name: "strip-down-west",
        x: -0.03,
        y: -0.6,
        theta: 3.0,
        why: "strip −ε0 < x < 0, heading near π",
    },
    InitialState {
        name: "q2-heading-pi",
        x: -0.6,
        y: 0.2,
        theta: 3.1,
        why: "interior, quadrant II, heading just below +π (away from the origin)",
    },
    InitialState {
        name: "q1-heading-minus-pi",
        x: 0.3,
        y: 0.6,
        theta: -3.1,
        why: "interior, quadrant I, heading just above −π",
    },
    InitialState {
        name: "near-target-facing-out",
        x: 0.15,
        y: 0.0,
        theta: 0.0,
        why: "just outside the ε1-disk, heading away",
    },
    InitialState {
        name: "q4-rim-heading-pi",
        x: HALF_SQRT2,
        y: -HALF_SQRT2,
        theta: 3.13,
        why: "boundary, quadrant IV, heading near ±π",
    },
];

/// The reduced set of `--quick` (and of the test): a ready state, a 180°
/// turn on the rim, and a heading at the wrap.
pub const QUICK: [&str; 3] = ["q2-rim-facing-in", "x-rim-facing-out", "q2-heading-pi"];

/// Looks a state of [`ALL`] up by name.
pub fn by_name(name: &str) -> Option<InitialState> {
    ALL.iter().copied().find(|state| state.name == name)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn every_state_lies_in_x0_and_names_are_unique() {
        for (i, state) in ALL.iter().enumerate() {
            assert!(state.x.hypot(state.y) <= 1.0, "{}", state.name);
            assert!(state.theta.abs() <= PI, "{}", state.name);
            assert!(ALL[i + 1..].iter().all(|other| other.name != state.name));
        }
        assert!(QUICK.iter().all(|name| by_name(name).is_some()));
    }
}
