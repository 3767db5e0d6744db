//! The unicycle's `k_aux` interval, bit for bit equal to the generic path
//! ([`generic_aux_interval`]) and several times faster.
//!
//! The tail (`k_aux` on intervals `N_c+1…N_p`) is nearly all of the
//! solver's work, and profiling the generic interval showed where it goes:
//! `hypot` (five per step: `Θ`, the two aim angles, both ends in `X`), `fmod`
//! (inside every `wrap_to_pi`), two `atan2` for the heading cone, one
//! `sin_cos`. The kernel removes them without changing a single result:
//!
//! * **Radius tests** `hypot(x, y) ≤ r` are decided from `x² + y²` unless it
//!   lies within a relative `1e-12` of `r²`, where `hypot` is called. The
//!   rounding of `x² + y²` and of `hypot` is a few `1e-16`, so outside that
//!   band both answers agree.
//! * **Wrapping** is `shared::angle::wrap_to_pi`, whose usual case is one
//!   add, one integer compare and one subtract (no `fmod`, no correction;
//!   the argument is in its docs).
//! * **The cone while driving straight.** The heading `θ` is inside the
//!   cone from `φ_m` to `φ_M` (the directions to the two aim points) iff it
//!   lies in the wedge `cross(d_m, h) ≥ 0, cross(h, d_M) ≥ 0`. The exact
//!   `σ_aux` carries `CONE_EDGE_TOLERANCE_RAD = 1e-9` of slack on both edges
//!   and is accurate to ~`1e-14`, so when the cross products certify the
//!   heading inside the cone up to `1e-10` the exact answer is "forward" —
//!   without any `atan2`. Anything not certified (near an edge, inside the
//!   `ε1`-disk, a degenerate cone) takes the exact cone, cached by position:
//!   a rotation step leaves the position unchanged, so a whole rotation
//!   phase computes the cone once.
//! * **The step** is [`Unicycle::closed_form_step`]'s arithmetic: the
//!   expressions of `straight_interval` and `wrapped_square_integral` of
//!   `shared` (Rust does not contract or reorder floating-point operations),
//!   with `sin_cos θ` cached (constant while driving straight) and the
//!   sub-expressions that depend only on `d` and `δ` computed once per
//!   level into [`AuxMemo::levels`]: the same operations on the same
//!   operands give the same bits, and a division per interval
//!   (`speed² δ³ / 3`) was the single hottest instruction of the profile.
//! * **The rotation's wrap test** `(±π − θ) / rate ≥ δ` is decided without
//!   the division outside a relative `1e-12` band around `rate · δ` (the
//!   same argument as the radius tests); inside it, or when `θ` does wrap,
//!   `wrapped_square_integral` itself runs.
//! * **Inlined.** The interval is inlined into the tail loop; the parts that
//!   run once per position or level (the exact cone, a new memo entry, the
//!   wrap) are kept out of line so that the loop stays small.
//! * **Phases** ([`SolverModel::aux_run`]): the interval where the kind of
//!   move changes goes through `aux_interval`; the rest of a phase of
//!   rotations on the spot (most of the strong adversary's intervals) or of
//!   straight moves runs in a [`Phase`] loop that does once what does not
//!   change within it (see there why the bits are the same).
//! * **Recent cones**: the exact cones of the last few positions are kept
//!   ([`AuxMemo::recent`]); the local search's trials from one start
//!   revisit them.
//!
//! `Formulas::Literal` takes the generic path. The test below compares the
//! kernel with the generic path on whole tail rollouts, bit for bit.

use super::model::{
    aux_run_by_intervals, generic_aux_interval, AuxMemo, AuxRun, Interval, LevelMemo, RecentMemo,
    SolverModel, LEVEL_MEMO_SLOTS, RECENT_MEMO_SLOTS,
};
use shared::angle::wrap_to_pi;
use shared::model::{Disturbance, State};
use shared::unicycle::geometry::{HeadingCone, CONE_EDGE_TOLERANCE_RAD};
use shared::unicycle::{
    wrapped_square_integral, Formulas, Unicycle, CONTROL_DIM, DISTURBANCE_DIM, STATE_DIM,
};
use std::f64::consts::PI;

/// Relative band around `r²` inside which a radius test calls `hypot`.
const RADIUS_BAND: f64 = 1e-12;
/// A cross product certifies "inside the cone" above `−CONE_CERTIFY · |d|₁`
/// (an angle of about `−1.4e-10` rad, well inside the `1e-9` edge slack).
const CONE_CERTIFY: f64 = 1e-10;
/// Below this `|sin|` of the cone width the certificate is not attempted.
const CONE_DEGENERATE: f64 = 1e-9;
/// Relative band around `rate · δ` inside which the rotation's "no wrap
/// within the interval" test divides, as `wrapped_square_integral` does.
const WRAP_BAND: f64 = 1e-12;

/// The terms of one interval that depend only on the disturbance and `δ`,
/// for the signed speed (or turn rate) `2 (1 + d)` (index 0) and
/// `−2 (1 + d)` (index 1), each computed with the expression of
/// `straight_interval` / `wrapped_square_integral` it replaces.
#[derive(Clone, Copy)]
struct LevelTerms {
    /// `gain · (u₁ ± u₂)`: the speed, or the turn rate.
    signed: [f64; 2],
    /// `signed · δ`.
    signed_dt: [f64; 2],
    /// `speed² δ³ / 3` as `straight_interval` evaluates it.
    straight_cubic: [f64; 2],
    /// `b² (δ³ − 0³) / 3` of `wrapped_square_integral`'s first piece.
    rotation_cubic: [f64; 2],
    /// `rate · δ` widened outwards and inwards by [`WRAP_BAND`].
    wrap_far: [f64; 2],
    /// See `wrap_far`.
    wrap_near: [f64; 2],
}

impl LevelTerms {
    fn compute(d: f64, dt: f64) -> Self {
        let gain = 1.0 + d;
        let mut terms = LevelTerms {
            signed: [0.0; 2],
            signed_dt: [0.0; 2],
            straight_cubic: [0.0; 2],
            rotation_cubic: [0.0; 2],
            wrap_far: [0.0; 2],
            wrap_near: [0.0; 2],
        };
        for (i, u) in [1.0_f64, -1.0].into_iter().enumerate() {
            // u₁ + u₂ for u = (u, u) equals u₁ − u₂ for u = (u, −u): ±2.
            let signed = gain * (u + u);
            let (t0, t1) = (0.0_f64, dt);
            terms.signed[i] = signed;
            terms.signed_dt[i] = signed * dt;
            terms.straight_cubic[i] = signed * signed * dt * dt * dt / 3.0;
            terms.rotation_cubic[i] = signed * signed * (t1.powi(3) - t0.powi(3)) / 3.0;
            terms.wrap_far[i] = terms.signed_dt[i] * (1.0 + WRAP_BAND);
            terms.wrap_near[i] = terms.signed_dt[i] * (1.0 - WRAP_BAND);
        }
        terms
    }

    fn store(&self, key: [u64; 2]) -> LevelMemo {
        let mut data = [0.0; 12];
        for i in 0..2 {
            data[6 * i..6 * i + 6].copy_from_slice(&[
                self.signed[i],
                self.signed_dt[i],
                self.straight_cubic[i],
                self.rotation_cubic[i],
                self.wrap_far[i],
                self.wrap_near[i],
            ]);
        }
        LevelMemo { key, data }
    }
}

/// One direction's constants out of a [`LevelMemo`].
#[derive(Clone, Copy)]
struct Terms {
    signed: f64,
    signed_dt: f64,
    straight_cubic: f64,
    rotation_cubic: f64,
    wrap_far: f64,
    wrap_near: f64,
}

/// The generic interval (`Formulas::Literal`), out of line.
#[cold]
#[inline(never)]
fn generic_out_of_line(
    model: &Unicycle,
    x: &State<STATE_DIM>,
    d: &Disturbance<DISTURBANCE_DIM>,
) -> Interval<STATE_DIM> {
    generic_aux_interval(model, x, d)
}

/// `wrapped_square_integral` out of line (a wrap within the interval is rare).
#[cold]
#[inline(never)]
fn wrapped_square_integral_out_of_line(theta: f64, rate: f64, dt: f64) -> f64 {
    wrapped_square_integral(theta, rate, dt)
}

/// The [`LevelTerms`] of `(d, δ)` for direction `index`, from the memo.
#[inline]
fn level_terms(memo: &mut AuxMemo, d: f64, dt: f64, index: usize) -> Terms {
    let slot = level_slot(memo, d, dt);
    terms_of(&memo.levels[slot].data, index)
}

/// The memo slot holding the [`LevelTerms`] of `(d, δ)`.
#[inline]
fn level_slot(memo: &mut AuxMemo, d: f64, dt: f64) -> usize {
    let key = [d.to_bits(), dt.to_bits()];
    let last = memo.levels_last;
    if memo.levels_filled > last && memo.levels[last].key == key {
        last
    } else {
        find_level(memo, d, dt, key)
    }
}

/// Direction `index`'s [`Terms`] out of a [`LevelMemo`]'s data.
#[inline]
fn terms_of(data: &[f64; 12], index: usize) -> Terms {
    let base = 6 * (index & 1);
    Terms {
        signed: data[base],
        signed_dt: data[base + 1],
        straight_cubic: data[base + 2],
        rotation_cubic: data[base + 3],
        wrap_far: data[base + 4],
        wrap_near: data[base + 5],
    }
}

/// The memo slot of `key` (filled in if missing), out of line: the level
/// changes only at block and segment boundaries.
#[cold]
#[inline(never)]
fn find_level(memo: &mut AuxMemo, d: f64, dt: f64, key: [u64; 2]) -> usize {
    let slot = if let Some(found) = memo.levels[..memo.levels_filled]
        .iter()
        .position(|entry| entry.key == key)
    {
        found
    } else {
        let slot = if memo.levels_filled < LEVEL_MEMO_SLOTS {
            memo.levels_filled += 1;
            memo.levels_filled - 1
        } else {
            (memo.levels_last + 1) % LEVEL_MEMO_SLOTS
        };
        memo.levels[slot] = LevelTerms::compute(d, dt).store(key);
        slot
    };
    memo.levels_last = slot;
    slot
}

/// `wrapped_square_integral(θ, rate, δ)`, bit for bit: without its
/// divisions when `θ` surely does not wrap within the interval.
#[inline]
fn rotation_integral(theta: f64, dt: f64, terms: &Terms) -> f64 {
    let rate = terms.signed;
    // wrapped_square_integral's first boundary test, `(±π − θ) / rate ≥ δ`,
    // decided from `±π − θ` against `rate · δ` outside a band around it.
    let no_wrap = if rate > 0.0 {
        let gap = PI - theta;
        if gap >= terms.wrap_far {
            Some(true)
        } else if gap <= terms.wrap_near {
            Some(false)
        } else {
            None
        }
    } else if rate < 0.0 {
        let gap = -PI - theta;
        if gap <= terms.wrap_far {
            Some(true)
        } else if gap >= terms.wrap_near {
            Some(false)
        } else {
            None
        }
    } else {
        None
    };
    if no_wrap != Some(true) {
        return wrapped_square_integral_out_of_line(theta, rate, dt);
    }
    // `total + piece(θ, 0, δ)` with `total = 0`, the same operations.
    let (a, b, t0, t1) = (theta, rate, 0.0_f64, dt);
    0.0 + (a * a * (t1 - t0) + a * b * (t1 * t1 - t0 * t0) + terms.rotation_cubic)
}

/// `x.hypot(y) <= limit`, bit for bit, calling `hypot` only near the edge.
#[inline]
pub(crate) fn radius_at_most(x: f64, y: f64, limit: f64) -> bool {
    let squared = x * x + y * y;
    let limit_squared = limit * limit;
    if squared <= limit_squared * (1.0 - RADIUS_BAND) {
        true
    } else if squared >= limit_squared * (1.0 + RADIUS_BAND) {
        false
    } else {
        hypot_at_most(x, y, limit)
    }
}

/// `x.hypot(y) <= limit`, out of line (only within the band).
#[cold]
#[inline(never)]
fn hypot_at_most(x: f64, y: f64, limit: f64) -> bool {
    x.hypot(y) <= limit
}

/// `true` only if the exact `σ_aux` at `(px, py)` (outside the `ε1`-disk)
/// is `≥ 0` in both components for the heading `(cos, sin)`: forward.
/// `false` means "not certified", not "not forward".
#[inline]
fn surely_forward(eps0: f64, px: f64, py: f64, (sin, cos): (f64, f64)) -> bool {
    // The aim points of the corrected φ1, φ2 (geometry::phi1, phi2).
    let aim_x = if px >= 0.0 { eps0 } else { -eps0 };
    let aim_y = if py >= 0.0 { eps0 } else { -eps0 };
    let (d1x, d1y) = (aim_x - px, -py);
    let (d2x, d2y) = (-px, aim_y - py);
    let n1 = d1x.abs() + d1y.abs();
    let n2 = d2x.abs() + d2y.abs();
    let cross12 = d1x * d2y - d1y * d2x;
    if cross12.abs() <= CONE_DEGENERATE * n1 * n2 {
        return false;
    }
    // φ_m is the end from which the other lies anticlockwise (short arc).
    let (mx, my, nm, bx, by, nb) = if cross12 > 0.0 {
        (d1x, d1y, n1, d2x, d2y, n2)
    } else {
        (d2x, d2y, n2, d1x, d1y, n1)
    };
    let after_min = mx * sin - my * cos; // cross(d_m, h)
    let before_max = cos * by - sin * bx; // cross(h, d_M)
    let towards = cos * (mx + bx) + sin * (my + by); // h · bisector direction
    towards > 0.0 && after_min > -CONE_CERTIFY * nm && before_max > -CONE_CERTIFY * nb
}

/// A straight move from `(px, py)` with heading `θ` (`sin θ`, `cos θ`):
/// the end position and `∫ L`, with `straight_interval`'s expressions
/// (speed · δ and speed² δ³ / 3 from the memo).
#[inline(always)]
fn straight_move(
    px: f64,
    py: f64,
    theta: f64,
    (sin, cos): (f64, f64),
    dt: f64,
    terms: &Terms,
) -> (f64, f64, f64) {
    let speed = terms.signed;
    let (ex, ey) = (px + terms.signed_dt * cos, py + terms.signed_dt * sin);
    let along = px * cos + py * sin;
    let cost = (px * px + py * py) * dt
        + along * speed * dt * dt
        + terms.straight_cubic
        + theta * theta * dt;
    (ex, ey, cost)
}

/// `sin θ, cos θ`, cached by the bits of `θ`.
#[inline]
fn trig(memo: &mut AuxMemo, theta: f64) -> (f64, f64) {
    if !(memo.trig_valid && memo.trig_key == theta.to_bits()) {
        let (sin, cos) = theta.sin_cos();
        memo.trig_valid = true;
        memo.trig_key = theta.to_bits();
        memo.trig = [sin, cos];
    }
    (memo.trig[0], memo.trig[1])
}

/// Computes the exact cone at `(px, py)` into the memo: once per position,
/// kept out of line so that the per-interval code stays small enough to
/// inline into the tail loop.
#[cold]
#[inline(never)]
fn store_cone(model: &Unicycle, memo: &mut AuxMemo, px: f64, py: f64, key: [u64; 2]) {
    memo.valid = true;
    memo.key = key;
    if let Some(recent) = memo.recent[..memo.recent_filled]
        .iter()
        .find(|entry| entry.key == key)
    {
        memo.data = recent.data;
        return;
    }
    let cone = HeadingCone::at(model.params(), px, py);
    let half_width = 0.5 * cone.width();
    memo.data = [
        cone.phi_min + half_width,
        half_width + CONE_EDGE_TOLERANCE_RAD,
        0.0,
        0.0,
        0.0,
        0.0,
    ];
    let slot = memo.recent_next;
    memo.recent[slot] = RecentMemo {
        key,
        data: memo.data,
    };
    memo.recent_next = (slot + 1) % RECENT_MEMO_SLOTS;
    memo.recent_filled = (memo.recent_filled + 1).min(RECENT_MEMO_SLOTS);
}

/// The exact `σ_aux` signs at `(px, py, θ)` with the cone cached by position
/// (`HeadingCone::sigma_aux` with the `fmod`-free wrap).
#[inline]
fn exact_signs(model: &Unicycle, memo: &mut AuxMemo, px: f64, py: f64, theta: f64) -> [bool; 2] {
    let key = [px.to_bits(), py.to_bits()];
    if !(memo.valid && memo.key == key) {
        store_cone(model, memo, px, py, key);
    }
    let (bisector, reach) = (memo.data[0], memo.data[1]);
    let offset = wrap_to_pi(theta - bisector);
    [reach - offset >= 0.0, offset + reach >= 0.0]
}

impl SolverModel<STATE_DIM, CONTROL_DIM, DISTURBANCE_DIM> for Unicycle {
    // Inlined into the tail loop: the call, its register saves and the
    // returned `Interval` through memory were a tenth of the profile.
    #[inline(always)]
    fn aux_interval(
        &self,
        x: &State<STATE_DIM>,
        d: &Disturbance<DISTURBANCE_DIM>,
        memo: &mut AuxMemo,
    ) -> Interval<STATE_DIM> {
        let params = self.params();
        if params.formulas != Formulas::Corrected {
            return generic_out_of_line(self, x, d);
        }
        let (px, py) = (x[0], x[1]);
        let theta = wrap_to_pi(x[2]);
        let in_disk = radius_at_most(px, py, params.eps1);
        if in_disk && theta.abs() <= params.eps2 {
            return Interval::InTarget;
        }
        // Rotating on the spot (same position as the last exact cone): the
        // cached cone is cheaper than a certificate and needs no sin_cos.
        let rotating = memo.valid && memo.key == [px.to_bits(), py.to_bits()];
        let [s1, s2] =
            if !rotating && !in_disk && surely_forward(params.eps0, px, py, trig(memo, theta)) {
                [true, true]
            } else {
                exact_signs(self, memo, px, py, x[2])
            };
        // bang_bang over the box [−1, 1]²: u = (±1, ±1), and the step uses
        // only the constants of `gain · (u₁ ± u₂) = ±2 (1 + d)`.
        let dt = params.delta;
        let radius = params.radius;
        let terms = level_terms(memo, d[0], dt, if s1 { 0 } else { 1 });
        // Unicycle::closed_form_step, expression for expression.
        if s1 == s2 {
            let (ex, ey, cost) = straight_move(px, py, theta, trig(memo, theta), dt, &terms);
            if radius_at_most(px, py, radius) && radius_at_most(ex, ey, radius) {
                Interval::Next(State::<STATE_DIM>::from([ex, ey, theta]), cost)
            } else {
                Interval::LeftX
            }
        } else {
            let cost = (px * px + py * py) * dt + rotation_integral(theta, dt, &terms);
            if radius_at_most(px, py, radius) {
                let next = wrap_to_pi(theta + terms.signed_dt);
                Interval::Next(State::<STATE_DIM>::from([px, py, next]), cost)
            } else {
                Interval::LeftX
            }
        }
    }

    // Interval by interval where the kind of interval changes; the rest of
    // a phase of rotations on the spot, or of straight moves, runs in a
    // `Phase` loop.
    #[inline(always)]
    fn aux_run(
        &self,
        mut x: State<STATE_DIM>,
        mut acc: f64,
        range: (usize, usize),
        budget: f64,
        d_at: impl Fn(usize) -> Disturbance<DISTURBANCE_DIM>,
        memo: &mut AuxMemo,
        steps: &mut u64,
    ) -> AuxRun<STATE_DIM> {
        if self.params().formulas != Formulas::Corrected {
            return aux_run_by_intervals(self, x, acc, range, budget, d_at, memo, steps);
        }
        let mut k = range.0;
        while k < range.1 {
            match self.aux_interval(&x, &d_at(k), memo) {
                Interval::InTarget => return AuxRun::Done(acc),
                Interval::LeftX => {
                    *steps += 1;
                    return AuxRun::Cut;
                }
                Interval::Next(next, cost) => {
                    *steps += 1;
                    acc += cost;
                    if acc >= budget {
                        return AuxRun::Cut;
                    }
                    let on_the_spot =
                        next[0].to_bits() == x[0].to_bits() && next[1].to_bits() == x[1].to_bits();
                    x = next;
                    k += 1;
                    if k < range.1 {
                        let run = Phase {
                            model: self,
                            end: range.1,
                            budget,
                        };
                        let end = if on_the_spot {
                            run.rotations(x, acc, k, &d_at, memo, steps)
                        } else {
                            run.straight(x, acc, k, &d_at, memo, steps)
                        };
                        match end {
                            PhaseEnd::Ended(end) => return end,
                            PhaseEnd::Changed(at_x, at_acc, at) => {
                                x = at_x;
                                acc = at_acc;
                                k = at;
                            }
                        }
                    }
                }
            }
        }
        AuxRun::Continue(x, acc)
    }
}

/// How a [`Phase`] ended.
enum PhaseEnd {
    /// The run is over (the end of the range, `Θ`, leaving `X`, the budget).
    Ended(AuxRun<STATE_DIM>),
    /// Interval `k` (third field) is of the other kind: the state, the cost
    /// so far, and `k`; the interval-by-interval path takes over there.
    Changed(State<STATE_DIM>, f64, usize),
}

/// A phase of like intervals, one after another, as `aux_interval`
/// computes them, with what does not change between them done once. The
/// same expressions on the same operands, so the same bits:
///
/// * the heading `x[2]` at each interval is an output of `wrap_to_pi`,
///   which is a fixed point of it (`shared::angle::wrap_to_pi`), so
///   `aux_interval`'s `wrap_to_pi(x[2])` is `x[2]` itself;
/// * which path `aux_interval` takes to the signs (the cached cone, the
///   certificate, the exact cone) never changes them: the certificate
///   answers only where it agrees with the exact cone;
/// * an interval of the other kind is handed back untouched, as is the end
///   of the range.
struct Phase<'a> {
    model: &'a Unicycle,
    end: usize,
    budget: f64,
}

impl Phase<'_> {
    /// Rotations on the spot: the cone, `Θ`'s disk test, the `X` test and
    /// `(px² + py²) δ` once for the position.
    #[inline(always)]
    fn rotations(
        &self,
        x: State<STATE_DIM>,
        mut acc: f64,
        mut k: usize,
        d_at: &impl Fn(usize) -> Disturbance<DISTURBANCE_DIM>,
        memo: &mut AuxMemo,
        steps: &mut u64,
    ) -> PhaseEnd {
        let params = self.model.params();
        let (px, py, mut theta) = (x[0], x[1], x[2]);
        let key = [px.to_bits(), py.to_bits()];
        if !(memo.valid && memo.key == key) {
            store_cone(self.model, memo, px, py, key);
        }
        let (bisector, reach) = (memo.data[0], memo.data[1]);
        if !radius_at_most(px, py, params.radius) {
            // Not after a rotation that stayed in X: the general path.
            return PhaseEnd::Changed(x, acc, k);
        }
        let dt = params.delta;
        let in_disk = radius_at_most(px, py, params.eps1);
        let position_cost = (px * px + py * py) * dt;
        // The terms of the level and direction, while both stay the same
        // (the memo is keyed by the bits of `d` and `δ`).
        let first_d = d_at(k)[0];
        let mut terms_key = (first_d.to_bits(), true);
        let mut terms = level_terms(memo, first_d, dt, 0);
        // Counted here, added to `steps` on the way out.
        let mut counted = 0u64;
        while k < self.end {
            if in_disk && theta.abs() <= params.eps2 {
                *steps += counted;
                return PhaseEnd::Ended(AuxRun::Done(acc));
            }
            let offset = wrap_to_pi(theta - bisector);
            let (s1, s2) = (reach - offset >= 0.0, offset + reach >= 0.0);
            if s1 == s2 {
                *steps += counted;
                return PhaseEnd::Changed(State::<STATE_DIM>::from([px, py, theta]), acc, k);
            }
            let d = d_at(k)[0];
            if (d.to_bits(), s1) != terms_key {
                terms_key = (d.to_bits(), s1);
                terms = level_terms(memo, d, dt, if s1 { 0 } else { 1 });
            }
            let cost = position_cost + rotation_integral(theta, dt, &terms);
            counted += 1;
            acc += cost;
            if acc >= self.budget {
                *steps += counted;
                return PhaseEnd::Ended(AuxRun::Cut);
            }
            theta = wrap_to_pi(theta + terms.signed_dt);
            k += 1;
        }
        *steps += counted;
        PhaseEnd::Ended(AuxRun::Continue(
            State::<STATE_DIM>::from([px, py, theta]),
            acc,
        ))
    }

    /// Straight moves: the heading, its `sin`/`cos` once.
    #[inline(always)]
    fn straight(
        &self,
        x: State<STATE_DIM>,
        mut acc: f64,
        mut k: usize,
        d_at: &impl Fn(usize) -> Disturbance<DISTURBANCE_DIM>,
        memo: &mut AuxMemo,
        steps: &mut u64,
    ) -> PhaseEnd {
        let params = self.model.params();
        let (mut px, mut py, theta) = (x[0], x[1], x[2]);
        let dt = params.delta;
        let trig_theta = trig(memo, theta);
        let first_d = d_at(k)[0];
        let mut level = (
            first_d.to_bits(),
            memo.levels[level_slot(memo, first_d, dt)].data,
        );
        let mut counted = 0u64;
        while k < self.end {
            let in_disk = radius_at_most(px, py, params.eps1);
            if in_disk && theta.abs() <= params.eps2 {
                *steps += counted;
                return PhaseEnd::Ended(AuxRun::Done(acc));
            }
            let [s1, s2] = if !in_disk && surely_forward(params.eps0, px, py, trig_theta) {
                [true, true]
            } else {
                exact_signs(self.model, memo, px, py, theta)
            };
            if s1 != s2 {
                *steps += counted;
                return PhaseEnd::Changed(State::<STATE_DIM>::from([px, py, theta]), acc, k);
            }
            let d = d_at(k)[0];
            if d.to_bits() != level.0 {
                level = (d.to_bits(), memo.levels[level_slot(memo, d, dt)].data);
            }
            let terms = terms_of(&level.1, if s1 { 0 } else { 1 });
            let (ex, ey, cost) = straight_move(px, py, theta, trig_theta, dt, &terms);
            counted += 1;
            if !(radius_at_most(px, py, params.radius) && radius_at_most(ex, ey, params.radius)) {
                *steps += counted;
                return PhaseEnd::Ended(AuxRun::Cut);
            }
            acc += cost;
            if acc >= self.budget {
                *steps += counted;
                return PhaseEnd::Ended(AuxRun::Cut);
            }
            (px, py) = (ex, ey);
            k += 1;
        }
        *steps += counted;
        PhaseEnd::Ended(AuxRun::Continue(
            State::<STATE_DIM>::from([px, py, theta]),
            acc,
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::solver::WithoutFastPath;
    use shared::disturbance::unit_interval;
    use shared::unicycle::UnicycleParams;
    use std::f64::consts::TAU;

    fn same(a: &Interval<3>, b: &Interval<3>) -> bool {
        match (a, b) {
            (Interval::Next(x, c), Interval::Next(y, e)) => {
                c.to_bits() == e.to_bits()
                    && x.iter()
                        .zip(y.iter())
                        .all(|(p, q)| p.to_bits() == q.to_bits())
            }
            _ => a == b,
        }
    }

    #[test]
    fn the_radius_test_equals_hypot_bit_for_bit() {
        for i in 0..20_000 {
            let r = 1.0 + 4e-12 * (unit_interval(4, i) - 0.5);
            let a = TAU * unit_interval(5, i);
            let (x, y) = (r * a.cos(), r * a.sin());
            assert_eq!(radius_at_most(x, y, 1.0), x.hypot(y) <= 1.0, "{x} {y}");
        }
    }

    /// The rotation's cost next to a wrap at `±π`, where the band test
    /// hands over to the division: equal to `wrapped_square_integral`.
    #[test]
    fn the_rotation_integral_equals_the_shared_one_next_to_a_wrap() {
        let dt = UnicycleParams::default().delta;
        let mut memo = AuxMemo::default();
        let mut checked = 0usize;
        for d in [-0.3, -0.1, 0.0, 0.05, 0.3] {
            for index in 0..2 {
                let terms = level_terms(&mut memo, d, dt, index);
                let edge = if terms.signed > 0.0 {
                    PI - terms.signed_dt
                } else {
                    -PI - terms.signed_dt
                };
                for i in -2000_i64..=2000 {
                    let mut theta = edge + (i as f64) * 1e-15;
                    if i.abs() > 1000 {
                        theta = edge + (i as f64) * 1e-9 * unit_interval(6, i as u64 + 5000);
                    }
                    let fast = rotation_integral(theta, dt, &terms);
                    let shared = wrapped_square_integral(theta, terms.signed, dt);
                    assert_eq!(fast.to_bits(), shared.to_bits(), "d {d} θ {theta}");
                    checked += 1;
                }
            }
        }
        assert!(checked > 10_000);
    }

    fn same_run(a: &AuxRun<3>, b: &AuxRun<3>) -> bool {
        match (a, b) {
            (AuxRun::Continue(x, c), AuxRun::Continue(y, e)) => {
                c.to_bits() == e.to_bits()
                    && x.iter()
                        .zip(y.iter())
                        .all(|(p, q)| p.to_bits() == q.to_bits())
            }
            (AuxRun::Done(c), AuxRun::Done(e)) => c.to_bits() == e.to_bits(),
            _ => a == b,
        }
    }

    /// Whole runs (the kernel's `aux_run`, with its rotations on the spot)
    /// against the generic intervals one at a time: same end, same bits,
    /// same step count, under piecewise-constant `d` on the solver's tail
    /// levels, budgets from "cut early" to `+∞`, and ranges that start and
    /// end anywhere (also inside a rotation).
    #[test]
    fn the_kernel_run_equals_the_generic_intervals_bit_for_bit() {
        let model = Unicycle::new(UnicycleParams::default()).unwrap();
        let generic = WithoutFastPath(model);
        let d_max = model.params().d_max;
        let levels = [-d_max, -0.5 * d_max, 0.0, 0.5 * d_max, d_max];
        let mut memo = AuxMemo::default();
        let mut generic_memo = AuxMemo::default();
        let (mut ends, mut rotation_steps) = ([0usize; 3], 0u64);
        for i in 0..4000u64 {
            let r = 1.05 * unit_interval(17, 8 * i).sqrt();
            let a = TAU * unit_interval(17, 8 * i + 1);
            let mut th = 4.0 * PI * (unit_interval(17, 8 * i + 2) - 0.5);
            if i % 2 == 1 {
                // Heading roughly at the origin: long straight phases.
                th = (-a.sin()).atan2(-a.cos()) + 0.6 * (unit_interval(17, 8 * i + 3) - 0.5);
            }
            let mut x = Unicycle::state(r * a.cos(), r * a.sin(), th);
            if i < 8 {
                x = Unicycle::state(
                    [0.0, -0.0, 0.5, 0.0][i as usize % 4],
                    [0.3, 0.0, -0.0, 0.0][i as usize % 4],
                    th,
                );
            }
            let signal: Vec<Disturbance<1>> = (0..126u64)
                .map(|k| {
                    let block = k / (1 + i % 21);
                    let pick = unit_interval(18, i * 1000 + block);
                    let level = if i % 3 == 0 {
                        d_max * (2.0 * pick - 1.0)
                    } else {
                        levels[(pick * 5.0) as usize % 5]
                    };
                    Disturbance::<1>::from([level])
                })
                .collect();
            let from = (unit_interval(19, i) * 60.0) as usize;
            let to = from + (unit_interval(20, i) * (126 - from) as f64) as usize;
            let budget = match i % 4 {
                0 => f64::INFINITY,
                _ => 0.01 + 4.0 * unit_interval(21, i),
            };
            let acc = 0.1 * unit_interval(22, i);
            let (mut fast_steps, mut slow_steps) = (0u64, 0u64);
            let fast = model.aux_run(
                x,
                acc,
                (from, to),
                budget,
                |k| signal[k],
                &mut memo,
                &mut fast_steps,
            );
            let slow = aux_run_by_intervals(
                &generic,
                x,
                acc,
                (from, to),
                budget,
                |k| signal[k],
                &mut generic_memo,
                &mut slow_steps,
            );
            assert!(
                same_run(&fast, &slow),
                "{i}: state {x:?} range {from}..{to} budget {budget}: {fast:?} vs {slow:?}"
            );
            assert_eq!(fast_steps, slow_steps, "{i}: steps");
            ends[match fast {
                AuxRun::Continue(..) => 0,
                AuxRun::Done(_) => 1,
                AuxRun::Cut => 2,
            }] += 1;
            rotation_steps += fast_steps;
        }
        // Every way a run ends is exercised, over many intervals.
        assert!(ends.iter().all(|&n| n > 100), "{ends:?}");
        assert!(rotation_steps > 100_000, "{rotation_steps}");
    }

    /// Whole tail rollouts under piecewise-constant `d`, fast against
    /// generic, every interval compared bit for bit.
    #[test]
    fn the_kernel_equals_the_generic_interval_bit_for_bit() {
        let model = Unicycle::new(UnicycleParams::default()).unwrap();
        let d_max = model.params().d_max;
        let mut memo = AuxMemo::default();
        let mut steps = 0usize;
        for i in 0..3000u64 {
            let r = unit_interval(7, 4 * i).sqrt();
            let a = TAU * unit_interval(7, 4 * i + 1);
            let th = PI * (2.0 * unit_interval(7, 4 * i + 2) - 1.0);
            let mut x = Unicycle::state(r * a.cos(), r * a.sin(), th);
            if i < 8 {
                // On the axes and at the origin, where aim points switch.
                x = Unicycle::state(
                    [0.0, -0.0, 0.5, 0.0][i as usize % 4],
                    [0.3, 0.0, -0.0, 0.0][i as usize % 4],
                    th,
                );
            }
            let mut level = unit_interval(8, i);
            for k in 0..126u64 {
                if k % 21 == 0 {
                    level = unit_interval(9, i * 126 + k);
                }
                let d = Disturbance::<1>::from([d_max * (2.0 * level - 1.0)]);
                let fast = model.aux_interval(&x, &d, &mut memo);
                let slow = generic_aux_interval(&model, &x, &d);
                assert!(
                    same(&fast, &slow),
                    "state {x:?} d {d:?}: {fast:?} vs {slow:?}"
                );
                steps += 1;
                match fast {
                    Interval::Next(next, _) => x = next,
                    _ => break,
                }
            }
        }
        assert!(steps > 100_000, "{steps}");
    }
}
