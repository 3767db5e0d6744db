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
/// The value is `rem_euclid(angle + π, 2π) − π`, corrected to `−π` where
/// `rem_euclid` returns `2π` itself ([`wrap_to_pi_reference`]), bit for bit.
/// It is on the solver's hot path (three per predicted rotation interval),
/// so the usual case skips both the `fmod` and the correction:
///
/// * for `0 ≤ y < 2π`, `rem_euclid(y, 2π)` is `y` exactly;
/// * for such `y` (a double), `y − π` is below `π`: for `y ≥ π/2` the
///   difference is exact (Sterbenz), so at most `pred(2π) − π < π`; for
///   `y < π/2` it is negative. So the correction never applies.
///
/// The test "`y` is a double in `[0, 2π)`" is one integer compare of the
/// bit patterns (non-negative doubles order like their bits; `−0.0` and
/// NaN have the sign or exponent bits set and take the general path, which
/// gives them the same value as before).
///
/// Every value it returns is a fixed point: `wrap_to_pi(wrap_to_pi(a))`
/// has the bits of `wrap_to_pi(a)`, which lets a caller that feeds its own
/// results back skip the wrap. A result is `−π` or `w = r − π` rounded for
/// a double `r` in `[0, 2π)`. For `r ≥ π/2`, `w = r − π` exactly, so
/// `w + π = r` and the fast path returns `w` again. For `r < π/2`,
/// `w ∈ [−π, −π/2]`, so `w + π = r'` is exact (Sterbenz), `w = r' − π`
/// exactly, and the fast path returns `w`. `−π + π = 0` gives `−π`.
///
/// ```
/// use shared::angle::wrap_to_pi;
/// assert_eq!(wrap_to_pi(std::f64::consts::PI), -std::f64::consts::PI);
/// assert!((wrap_to_pi(3.0 * std::f64::consts::PI / 2.0) + std::f64::consts::PI / 2.0).abs() < 1e-12);
/// ```
#[inline]
pub fn wrap_to_pi(angle_rad: f64) -> f64 {
    let shifted = angle_rad + PI;
    if shifted.to_bits() < TAU.to_bits() {
        shifted - PI
    } else {
        wrap_shifted_general(shifted)
    }
}

/// The general case of [`wrap_to_pi`] for `shifted = angle + π`, out of line.
#[cold]
#[inline(never)]
fn wrap_shifted_general(shifted: f64) -> f64 {
    let wrapped = shifted.rem_euclid(TAU) - PI;
    // rem_euclid can return TAU itself for inputs a hair below a multiple of TAU.
    if wrapped >= PI {
        wrapped - TAU
    } else {
        wrapped
    }
}

/// [`wrap_to_pi`] by its defining formula, without the fast path: the
/// reference the fast path is tested against, bit for bit.
pub fn wrap_to_pi_reference(angle_rad: f64) -> f64 {
    let wrapped = (angle_rad + PI).rem_euclid(TAU) - PI;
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

    /// Inputs next to every boundary of the fast path and of `rem_euclid`.
    fn edge_inputs() -> Vec<f64> {
        let mut inputs = vec![
            0.0,
            -0.0,
            PI,
            -PI,
            TAU,
            -TAU,
            3.0 * PI,
            -3.0 * PI,
            PI / 2.0,
            -PI / 2.0,
            1e-300,
            -1e-300,
            f64::MIN_POSITIVE,
            -f64::MIN_POSITIVE,
            5e-324,
            -5e-324,
            1e-20,
            -1e-20,
            1e300,
            -1e300,
            f64::MAX,
            f64::MIN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
        ];
        for centre in [
            -3.0 * PI,
            -TAU,
            -1.5 * PI,
            -PI,
            -PI / 2.0,
            0.0,
            PI / 2.0,
            PI,
            TAU,
            3.0 * PI,
        ] {
            let mut up = centre;
            let mut down = centre;
            for _ in 0..64 {
                up = up.next_up();
                down = down.next_down();
                inputs.extend([up, down]);
            }
        }
        inputs
    }

    fn same_bits(a: f64, b: f64) -> bool {
        a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan())
    }

    #[test]
    fn the_fast_wrap_equals_the_reference_bit_for_bit_at_the_edges() {
        for a in edge_inputs() {
            assert!(
                same_bits(wrap_to_pi(a), wrap_to_pi_reference(a)),
                "{a:e} ({:#x}): {} vs {}",
                a.to_bits(),
                wrap_to_pi(a),
                wrap_to_pi_reference(a)
            );
        }
    }

    #[test]
    fn every_wrapped_value_is_a_fixed_point_at_the_edges() {
        for a in edge_inputs() {
            let w = wrap_to_pi(a);
            assert!(same_bits(wrap_to_pi(w), w), "{a:e} -> {w:e}");
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(20_000))]
        #[test]
        fn the_fast_wrap_equals_the_reference_bit_for_bit(
            a in prop_oneof![
                -20.0f64..20.0,
                -1e-12f64..1e-12,
                -1e12f64..1e12,
                any::<f64>(),
                (0u64..u64::MAX).prop_map(f64::from_bits),
            ]
        ) {
            let (fast, reference) = (wrap_to_pi(a), wrap_to_pi_reference(a));
            prop_assert!(same_bits(fast, reference), "{:e}: {:e} vs {:e}", a, fast, reference);
            prop_assert!(same_bits(wrap_to_pi(fast), fast), "{:e} -> {:e}", a, fast);
        }
    }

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
