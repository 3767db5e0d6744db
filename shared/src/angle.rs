//! Angle wrapping.
//!
//! The paper states `θ ∈ [−π, π]`; we keep every heading in the half-open
//! interval `[−π, π)` so that each physical heading has exactly one
//! representation (`π` is stored as `−π`). Comparisons between headings are
//! made on the circle (see [`signed_difference`]), never on raw numbers —
//! comparing raw numbers across the wrap is one of the printed formulas'
//! defects (docs/paper-deviations.md, D1).

use std::f64::consts::{PI, TAU};

/// Wraps `angle_rad` into `[−π, π)`.
///
/// ```
/// use shared::angle::wrap_to_pi;
/// assert_eq!(wrap_to_pi(std::f64::consts::PI), -std::f64::consts::PI);
/// assert!((wrap_to_pi(3.0 * std::f64::consts::PI / 2.0) + std::f64::consts::PI / 2.0).abs() < 1e-12);
/// ```
#[inline]
pub fn wrap_to_pi(angle_rad: f64) -> f64 {
    let wrapped = (angle_rad + PI).rem_euclid(TAU) - PI;
    // rem_euclid can return TAU itself for inputs a hair below a multiple of TAU.
    if wrapped >= PI {
        wrapped - TAU
    } else {
        wrapped
    }
}

/// Wraps `angle_rad` into `[0, 2π)`.
#[inline]
pub fn wrap_to_two_pi(angle_rad: f64) -> f64 {
    let wrapped = angle_rad.rem_euclid(TAU);
    if wrapped >= TAU {
        wrapped - TAU
    } else {
        wrapped
    }
}

/// The signed shortest rotation from `from_rad` to `to_rad`, in `[−π, π)`.
#[inline]
pub fn signed_difference(to_rad: f64, from_rad: f64) -> f64 {
    wrap_to_pi(to_rad - from_rad)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn wrap_to_pi_lands_in_half_open_interval(a in -100.0f64..100.0) {
            let w = wrap_to_pi(a);
            prop_assert!((-PI..PI).contains(&w));
            // Same physical angle.
            prop_assert!((w - a).sin().abs() < 1e-9 && (w - a).cos() > 0.0);
        }

        #[test]
        fn wrap_to_two_pi_lands_in_range(a in -100.0f64..100.0) {
            let w = wrap_to_two_pi(a);
            prop_assert!((0.0..TAU).contains(&w));
        }
    }
}
