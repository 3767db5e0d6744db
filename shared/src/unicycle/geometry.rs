//! The design objects of Section VI: `φ`, `φ1`, `φ2`, the heading cone
//! `[φ_m, φ_M]`, `σ_aux`, `Θ`, `S`, `X`, `L` and `W`.
//!
//! Each object exists in two versions, selected by [`Formulas`]:
//!
//! * `Literal` evaluates the printed formulas as written, with raw-number
//!   comparisons `φ_m ≤ θ ≤ φ_M` and `θ ∈ [−π, π)`;
//! * `Corrected` (default) fixes defects D1 and D2 of
//!   `docs/paper-deviations.md`: the aim angles are computed with `atan2`
//!   towards the aim point of the robot's own quadrant and wrapped into
//!   `[−π, π)`, the cone is the *short arc* from `φ_m` to `φ_M` (which may
//!   straddle `±π`), all comparisons are made on the circle, and `S` contains
//!   the whole `ε1`-disk.
//!
//! Headings are wrapped into `[−π, π)` everywhere (see [`crate::angle`]);
//! `L` and `W` use the wrapped heading, so `θ²` and `|θ|` are the squared and
//! absolute *shortest* angle to heading 0 — both continuous across the wrap.

use super::params::{Formulas, UnicycleParams};
use crate::angle::{wrap_to_pi, wrap_to_two_pi};
use std::f64::consts::{FRAC_PI_2, PI};

/// `sign(y)` as the paper uses it: `−1`, `0` or `1`.
fn sign(value: f64) -> f64 {
    if value > 0.0 {
        1.0
    } else if value < 0.0 {
        -1.0
    } else {
        0.0
    }
}

/// `‖(x, y)‖`.
#[inline]
pub fn planar_radius(x: f64, y: f64) -> f64 {
    x.hypot(y)
}

/// `φ(x, y)`: the heading that points from `(x, y)` to the origin, `0` inside
/// the `ε1`-disk.
pub fn phi(params: &UnicycleParams, x: f64, y: f64) -> f64 {
    if planar_radius(x, y) <= params.eps1 {
        return 0.0;
    }
    match params.formulas {
        Formulas::Literal => {
            if x == 0.0 {
                -FRAC_PI_2 * sign(y)
            } else if x > 0.0 {
                (y / x).atan() + PI
            } else {
                (y / x).atan()
            }
        }
        Formulas::Corrected => wrap_to_pi((-y).atan2(-x)),
    }
}

/// `φ1(x, y)`: the heading from `(x, y)` to the aim point on the x-axis,
/// `(ε0, 0)` for `x ≥ 0` and `(−ε0, 0)` for `x < 0`; `0` inside the `ε1`-disk.
pub fn phi1(params: &UnicycleParams, x: f64, y: f64) -> f64 {
    let eps0 = params.eps0;
    if planar_radius(x, y) <= params.eps1 {
        return 0.0;
    }
    match params.formulas {
        Formulas::Literal => {
            if x - eps0 == 0.0 || x + eps0 == 0.0 {
                -FRAC_PI_2 * sign(y)
            } else if x >= 0.0 {
                (y / (x - eps0)).atan() + PI
            } else {
                (y / (x + eps0)).atan()
            }
        }
        Formulas::Corrected => {
            let aim_x = if x >= 0.0 { eps0 } else { -eps0 };
            wrap_to_pi((-y).atan2(aim_x - x))
        }
    }
}

/// `φ2(x, y)`: the heading from `(x, y)` to the aim point on the y-axis,
/// `(0, ε0)` for `y ≥ 0` and `(0, −ε0)` for `y < 0`; `0` inside the `ε1`-disk.
pub fn phi2(params: &UnicycleParams, x: f64, y: f64) -> f64 {
    let eps0 = params.eps0;
    if planar_radius(x, y) <= params.eps1 {
        return 0.0;
    }
    match params.formulas {
        Formulas::Literal => {
            if x == 0.0 {
                -FRAC_PI_2 * sign(y)
            } else if x > 0.0 && y >= 0.0 {
                ((y - eps0) / x).atan() + PI
            } else if x > 0.0 {
                ((y + eps0) / x).atan() + PI
            } else if y >= 0.0 {
                ((y - eps0) / x).atan()
            } else {
                ((y + eps0) / x).atan()
            }
        }
        Formulas::Corrected => {
            let aim_y = if y >= 0.0 { eps0 } else { -eps0 };
            wrap_to_pi((aim_y - y).atan2(-x))
        }
    }
}

/// Slack added to both edges of the corrected cone, radians.
///
/// A robot driving exactly along a cone edge keeps aiming at the same aim
/// point, but the aim angle recomputed from its new position differs from
/// its heading by rounding (~1e-16 rad); without slack it would leave the
/// cone on rounding alone and break RSC5b. 1e-9 rad is far below any
/// physical resolution and far above rounding.
pub const CONE_EDGE_TOLERANCE_RAD: f64 = 1e-9;

/// The heading cone of `k_aux`: the headings from `φ_m` anticlockwise to
/// `φ_M`, which point to the segment between the two aim points (every point
/// of which lies within `ε0` of the origin).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HeadingCone {
    /// `φ_m`, radians.
    pub phi_min: f64,
    /// `φ_M`, radians.
    pub phi_max: f64,
    /// Which comparison rule applies.
    pub formulas: Formulas,
}

impl HeadingCone {
    /// The cone at `(x, y)`.
    pub fn at(params: &UnicycleParams, x: f64, y: f64) -> Self {
        let a = phi1(params, x, y);
        let b = phi2(params, x, y);
        let (phi_min, phi_max) = match params.formulas {
            // φ_m = min{φ1, φ2}, φ_M = max{φ1, φ2} on raw numbers.
            Formulas::Literal => (a.min(b), a.max(b)),
            // The short arc: φ_m is the end from which the other lies
            // anticlockwise by less than π.
            Formulas::Corrected => {
                if wrap_to_two_pi(b - a) <= PI {
                    (a, b)
                } else {
                    (b, a)
                }
            }
        };
        Self {
            phi_min,
            phi_max,
            formulas: params.formulas,
        }
    }

    /// Angular width of the cone, radians (`φ_M − φ_m` along the arc).
    pub fn width(&self) -> f64 {
        match self.formulas {
            Formulas::Literal => self.phi_max - self.phi_min,
            Formulas::Corrected => wrap_to_two_pi(self.phi_max - self.phi_min),
        }
    }

    /// `σ_aux(θ) = (φ_M − θ, θ − φ_m)`, Section VI-A.
    ///
    /// `Corrected` measures both differences on the circle, relative to the
    /// cone's bisector `c`: with `a = wrap(θ − c)` and half-width `w/2`,
    /// `σ_aux = (w/2 − a, a + w/2)`. Inside the cone both are `≥ 0`
    /// (forward); before it (`a < −w/2`) the robot turns anticlockwise;
    /// after it, clockwise — always the shorter way round. Both edges carry
    /// [`CONE_EDGE_TOLERANCE_RAD`] of slack.
    pub fn sigma_aux(&self, theta: f64) -> [f64; 2] {
        match self.formulas {
            Formulas::Literal => [self.phi_max - theta, theta - self.phi_min],
            Formulas::Corrected => {
                let half_width = 0.5 * self.width();
                let bisector = self.phi_min + half_width;
                let offset = wrap_to_pi(theta - bisector);
                let reach = half_width + CONE_EDGE_TOLERANCE_RAD;
                [reach - offset, offset + reach]
            }
        }
    }

    /// `φ_m ≤ θ ≤ φ_M` (on the circle for `Corrected`).
    pub fn contains(&self, theta: f64) -> bool {
        let [s1, s2] = self.sigma_aux(theta);
        s1 >= 0.0 && s2 >= 0.0
    }
}

/// `φ_m(x, y) = min{φ1, φ2}` (Corrected: the clockwise end of the cone).
pub fn phi_min(params: &UnicycleParams, x: f64, y: f64) -> f64 {
    HeadingCone::at(params, x, y).phi_min
}

/// `φ_M(x, y) = max{φ1, φ2}` (Corrected: the anticlockwise end of the cone).
pub fn phi_max(params: &UnicycleParams, x: f64, y: f64) -> f64 {
    HeadingCone::at(params, x, y).phi_max
}

/// `σ_aux(x, y, θ) = (φ_M(x, y) − θ, −φ_m(x, y) + θ)`.
pub fn sigma_aux(params: &UnicycleParams, x: f64, y: f64, theta: f64) -> [f64; 2] {
    HeadingCone::at(params, x, y).sigma_aux(theta)
}

/// `(x, y, θ) ∈ Θ`: `‖(x, y)‖ ≤ ε1` and `|θ| ≤ ε2`.
pub fn in_target(params: &UnicycleParams, x: f64, y: f64, theta: f64) -> bool {
    planar_radius(x, y) <= params.eps1 && wrap_to_pi(theta).abs() <= params.eps2
}

/// `(x, y, θ) ∈ X`: `‖(x, y)‖ ≤ R`.
pub fn in_state_constraint(params: &UnicycleParams, x: f64, y: f64) -> bool {
    planar_radius(x, y) <= params.radius
}

/// `(x, y, θ) ∈ S`, Section VI-B.
///
/// Literal: `φ_m ≤ θ ≤ φ_M ∨ (x, y, θ) ∈ Θ ∨ (x, y) = (0, 0)`.
/// Corrected (D2, D4): `(θ` in the cone `∨ Θ ∨ ‖(x, y)‖ ≤ ε1) ∧ x ∈ X` —
/// the whole `ε1`-disk, where `k_aux` only rotates towards heading 0, which
/// is what makes `S` invariant under `k_aux` (RSC5b); and intersected with
/// `X`, as RSC1 requires `S ⊂ X`.
pub fn in_terminal_set(params: &UnicycleParams, x: f64, y: f64, theta: f64) -> bool {
    if in_target(params, x, y, theta) {
        return true;
    }
    let radius = planar_radius(x, y);
    if params.formulas == Formulas::Corrected && radius > params.radius {
        return false;
    }
    let in_extra_part = match params.formulas {
        Formulas::Literal => radius == 0.0,
        Formulas::Corrected => radius <= params.eps1,
    };
    in_extra_part || HeadingCone::at(params, x, y).contains(wrap_to_pi(theta))
}

/// `L(x, y, θ) = x² + y² + θ²` with `θ` wrapped into `[−π, π)`.
#[inline]
pub fn running_cost(x: f64, y: f64, theta: f64) -> f64 {
    let theta = wrap_to_pi(theta);
    x * x + y * y + theta * theta
}

/// `W(x, y, θ) = (1/3)(r³ + |θ|³) + r θ²`, `r = ‖(x, y)‖`, `θ` wrapped.
///
/// This is `2 ∫ L` along the nominal (`d = 0`, `ε0 = 0`) `k_aux` trajectory
/// from a state that already heads to the origin (Section VI-D).
///
/// ```
/// use shared::unicycle::geometry::terminal_cost;
/// assert!((terminal_cost(1.0, 0.0, 0.0) - 1.0 / 3.0).abs() < 1e-15);
/// ```
#[inline]
pub fn terminal_cost(x: f64, y: f64, theta: f64) -> f64 {
    let r = planar_radius(x, y);
    let theta = wrap_to_pi(theta).abs();
    (r * r * r + theta * theta * theta) / 3.0 + r * theta * theta
}

#[cfg(test)]
mod tests {
    use super::*;

    fn corrected() -> UnicycleParams {
        UnicycleParams::default()
    }

    fn literal() -> UnicycleParams {
        UnicycleParams::paper(Formulas::Literal)
    }

    #[test]
    fn corrected_phi_points_to_the_origin_in_every_quadrant() {
        let p = corrected();
        for (x, y) in [
            (0.5, 0.5),
            (-0.5, 0.5),
            (-0.5, -0.5),
            (0.5, -0.5),
            (0.7, 0.0),
            (0.0, -0.7),
        ] {
            let heading = phi(&p, x, y);
            // Moving along the heading from (x, y) reaches the origin.
            let r = planar_radius(x, y);
            let (ex, ey) = (x + r * heading.cos(), y + r * heading.sin());
            assert!(
                ex.abs() < 1e-12 && ey.abs() < 1e-12,
                "({x}, {y}) -> {heading}"
            );
            assert!((-PI..PI).contains(&heading));
        }
    }

    #[test]
    fn corrected_aim_angles_hit_their_aim_points() {
        let p = corrected();
        for (x, y) in [
            (0.5, 0.3),
            (-0.5, 0.3),
            (-0.2, -0.9),
            (0.02, -0.5),
            (0.03, 0.6),
        ] {
            let r = planar_radius(x, y);
            let a1 = phi1(&p, x, y);
            let aim1 = (if x >= 0.0 { p.eps0 } else { -p.eps0 }, 0.0);
            let d1 = ((aim1.0 - x).hypot(aim1.1 - y), 0.0).0;
            assert!((x + d1 * a1.cos() - aim1.0).abs() < 1e-12);
            assert!((y + d1 * a1.sin() - aim1.1).abs() < 1e-12);
            let a2 = phi2(&p, x, y);
            let aim2 = (0.0, if y >= 0.0 { p.eps0 } else { -p.eps0 });
            let d2 = (aim2.0 - x).hypot(aim2.1 - y);
            assert!((x + d2 * a2.cos() - aim2.0).abs() < 1e-12);
            assert!((y + d2 * a2.sin() - aim2.1).abs() < 1e-12);
            assert!(r > p.eps1);
        }
    }

    #[test]
    fn literal_aim_angle_leaves_the_heading_range_in_the_first_quadrant() {
        // D1: atan(y/x) + π for x, y > 0 is in (π, 3π/2), above every θ.
        let p = literal();
        assert!(phi1(&p, 0.5, 0.5) > PI);
        assert!(phi2(&p, 0.5, 0.5) > PI);
        // ... and for 0 ≤ x < ε0 φ1 points away from its aim point.
        let heading = phi1(&p, 0.02, 0.5);
        assert!(
            heading.sin() > 0.0,
            "points up, away from (ε0, 0): {heading}"
        );
    }

    #[test]
    fn corrected_cone_straddling_pi_is_the_short_arc() {
        let p = corrected();
        let cone = HeadingCone::at(&p, 1.0, 0.01);
        assert!(cone.width() < 0.1, "width {}", cone.width());
        assert!(cone.contains(PI - 0.01) || cone.contains(-PI + 0.005));
        assert!(!cone.contains(0.0));
        // Literal min/max turns the same cone inside out.
        let lit = HeadingCone::at(&literal(), 1.0, -0.01);
        assert!(lit.width() > 0.0);
    }

    #[test]
    fn w_known_value() {
        assert!((terminal_cost(1.0, 0.0, 0.0) - 1.0 / 3.0).abs() < 1e-15);
        assert!((terminal_cost(0.0, 0.0, -1.0) - 1.0 / 3.0).abs() < 1e-15);
        assert!((terminal_cost(0.0, 0.0, PI) - PI.powi(3) / 3.0).abs() < 1e-12);
    }

    #[test]
    fn target_and_terminal_set_membership() {
        let p = corrected();
        assert!(in_target(&p, 0.05, 0.0, 0.2));
        assert!(!in_target(&p, 0.05, 0.0, 0.3));
        // The whole ε1-disk is in the corrected S, not in the literal one.
        assert!(in_terminal_set(&p, 0.05, 0.0, 2.0));
        assert!(!in_terminal_set(&literal(), 0.05, 0.0, 2.0));
        // Heading to the origin from afar is in S.
        assert!(in_terminal_set(&p, -0.7, 0.7, -PI / 4.0));
        assert!(!in_terminal_set(&p, -0.7, 0.7, PI / 4.0));
    }
}
