//! The robot stand-in: a unicycle with its own physics, behind an impaired
//! UDP link.
//!
//! The physics are the model of Section VI (`ẋ = (1 + d)(u1 + u2) cos θ`,
//! `ẏ = (1 + d)(u1 + u2) sin θ`, `θ̇ = (1 + d)(u1 − u2)`) integrated by the
//! robot itself in wall time with RK4 steps of at most `step` (1 ms by
//! default), not with the simulator's closed form and not on the plant's
//! sampling grid: the plant only sees it through measurements. The link
//! drops each datagram in either direction with probability `loss`, delays
//! each by `latency`, and adds Gaussian noise to every measurement, all
//! from one seeded generator so a run's impairments are reproducible.
//! Like real hardware it has its own watchdog: no command for
//! `command_timeout` and it holds `u = 0`.

use shared::rng::SplitMix64;
use std::f64::consts::{FRAC_1_SQRT_2, FRAC_PI_4, PI};
use std::time::Duration;

/// Settings of the robot and its link.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobotSettings {
    /// Initial state `[x, y, θ]`, metres, metres, radians.
    pub x0: [f64; 3],
    /// Constant disturbance `d` (dimensionless, `|d| ≤ 0.2` in the paper).
    pub disturbance: f64,
    /// Largest physics step.
    pub step: Duration,
    /// One-way delay of every datagram, each direction.
    pub latency: Duration,
    /// Probability that a datagram (either direction) is lost, `[0, 1]`.
    pub loss: f64,
    /// Standard deviation of the position noise, metres.
    pub noise_pos_m: f64,
    /// Standard deviation of the heading noise, radians.
    pub noise_theta_rad: f64,
    /// The robot's own watchdog: `u = 0` after this long without a command.
    pub command_timeout: Duration,
    /// Seed of the loss and noise generator.
    pub seed: u64,
}

impl Default for RobotSettings {
    fn default() -> Self {
        Self {
            x0: [-FRAC_1_SQRT_2, FRAC_1_SQRT_2, -FRAC_PI_4],
            disturbance: 0.0,
            step: Duration::from_millis(1),
            latency: Duration::from_millis(1),
            loss: 0.0,
            noise_pos_m: 0.0,
            noise_theta_rad: 0.0,
            command_timeout: Duration::from_millis(100),
            seed: 1,
        }
    }
}

/// A settings value out of range.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{field} = {value}: {reason}")]
pub struct SettingsError {
    /// The setting.
    pub field: &'static str,
    /// Its value.
    pub value: String,
    /// Why it is refused.
    pub reason: &'static str,
}

impl RobotSettings {
    /// Checks every value; the error names the field.
    pub fn validate(&self) -> Result<(), SettingsError> {
        let bad = |field, value: f64, reason| SettingsError {
            field,
            value: value.to_string(),
            reason,
        };
        if let Some(v) = self.x0.iter().find(|v| !v.is_finite()) {
            return Err(bad("x0", *v, "must be finite"));
        }
        if !(0.0..=1.0).contains(&self.loss) {
            return Err(bad("loss", self.loss, "must be a probability in [0, 1]"));
        }
        for (field, value) in [
            ("noise_pos", self.noise_pos_m),
            ("noise_theta", self.noise_theta_rad),
        ] {
            if !(value.is_finite() && value >= 0.0) {
                return Err(bad(field, value, "must be a finite standard deviation ≥ 0"));
            }
        }
        if !(self.disturbance.is_finite() && self.disturbance.abs() <= 1.0) {
            return Err(bad("disturbance", self.disturbance, "must be in [-1, 1]"));
        }
        if self.step.is_zero() {
            return Err(bad("step", 0.0, "must be positive"));
        }
        Ok(())
    }
}

/// The unicycle's right-hand side.
fn dynamics(x: &[f64; 3], u: &[f64; 2], d: f64) -> [f64; 3] {
    let gain = 1.0 + d;
    let (sin, cos) = x[2].sin_cos();
    [
        gain * (u[0] + u[1]) * cos,
        gain * (u[0] + u[1]) * sin,
        gain * (u[0] - u[1]),
    ]
}

/// The robot's physical state and what it holds.
#[derive(Debug, Clone)]
pub struct Physics {
    state: [f64; 3],
    control: [f64; 2],
    disturbance: f64,
    step_s: f64,
}

impl Physics {
    /// At rest at `x0`.
    pub fn new(settings: &RobotSettings) -> Self {
        Self {
            state: settings.x0,
            control: [0.0; 2],
            disturbance: settings.disturbance,
            step_s: settings.step.as_secs_f64(),
        }
    }

    /// Holds `u` from now on (clamped into `[−1, 1]`; non-finite → 0).
    pub fn set_control(&mut self, u: [f64; 2]) {
        self.control = u.map(|v| {
            if v.is_finite() {
                v.clamp(-1.0, 1.0)
            } else {
                0.0
            }
        });
    }

    /// The control held.
    pub fn control(&self) -> [f64; 2] {
        self.control
    }

    /// The true state, θ in `[−π, π)`.
    pub fn state(&self) -> [f64; 3] {
        let [x, y, theta] = self.state;
        [x, y, (theta + PI).rem_euclid(2.0 * PI) - PI]
    }

    /// Integrates `elapsed` seconds with the held control, in RK4 steps of
    /// at most the step size.
    pub fn advance(&mut self, elapsed_s: f64) {
        if elapsed_s.is_nan() || elapsed_s <= 0.0 {
            return;
        }
        let steps = (elapsed_s / self.step_s).ceil().max(1.0) as usize;
        let h = elapsed_s / steps as f64;
        let (u, d) = (self.control, self.disturbance);
        for _ in 0..steps {
            let x = self.state;
            let at = |k: &[f64; 3], s: f64| [x[0] + s * k[0], x[1] + s * k[1], x[2] + s * k[2]];
            let k1 = dynamics(&x, &u, d);
            let k2 = dynamics(&at(&k1, h / 2.0), &u, d);
            let k3 = dynamics(&at(&k2, h / 2.0), &u, d);
            let k4 = dynamics(&at(&k3, h), &u, d);
            for i in 0..3 {
                self.state[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
            }
        }
    }
}

/// A small seeded generator (`shared::rng::SplitMix64`) for losses and
/// noise: the same seed gives the same impairments.
#[derive(Debug, Clone)]
pub struct Rng(SplitMix64);

impl Rng {
    /// A generator from `seed`.
    pub fn new(seed: u64) -> Self {
        Self(SplitMix64::new(seed))
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0.next_u64()
    }

    /// Uniform in `[0, 1)`.
    pub fn uniform(&mut self) -> f64 {
        self.0.next_unit()
    }

    /// `true` with probability `p`.
    pub fn chance(&mut self, p: f64) -> bool {
        p > 0.0 && self.uniform() < p
    }

    /// Standard normal (Box–Muller).
    pub fn normal(&mut self) -> f64 {
        let u1 = 1.0 - self.uniform();
        let u2 = self.uniform();
        (-2.0 * u1.ln()).sqrt() * (2.0 * PI * u2).cos()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn driving_straight_and_turning_match_the_closed_form() {
        let mut physics = Physics::new(&RobotSettings {
            x0: [0.0, 0.0, 0.0],
            ..RobotSettings::default()
        });
        physics.set_control([0.5, 0.5]);
        physics.advance(0.1);
        let [x, y, theta] = physics.state();
        assert!((x - 0.1).abs() < 1e-12 && y.abs() < 1e-12 && theta.abs() < 1e-12);
        // Turning on the spot: θ̇ = u1 − u2 = 2.
        physics.set_control([1.0, -1.0]);
        physics.advance(0.25);
        assert!((physics.state()[2] - 0.5).abs() < 1e-12);
        // Along an arc, RK4 at 1 ms agrees with the exact circle to 1e-9.
        let mut arc = Physics::new(&RobotSettings {
            x0: [0.0, 0.0, 0.0],
            ..RobotSettings::default()
        });
        arc.set_control([0.6, 0.4]); // speed 1, turn rate 0.2
        arc.advance(1.0);
        let [x, y, _] = arc.state();
        let (r, phi): (f64, f64) = (1.0 / 0.2, 0.2);
        assert!((x - r * phi.sin()).abs() < 1e-9, "{x}");
        assert!((y - r * (1.0 - phi.cos())).abs() < 1e-9, "{y}");
    }

    #[test]
    fn controls_are_clamped_and_non_finite_ones_stop() {
        let mut physics = Physics::new(&RobotSettings::default());
        physics.set_control([3.0, f64::NAN]);
        assert_eq!(physics.control(), [1.0, 0.0]);
    }

    #[test]
    fn the_generator_is_seeded_and_loss_has_its_rate() {
        let mut a = Rng::new(5);
        let mut b = Rng::new(5);
        assert_eq!(a.next_u64(), b.next_u64());
        let lost = (0..20_000).filter(|_| a.chance(0.05)).count();
        assert!((800..1200).contains(&lost), "{lost}");
        assert!(!Rng::new(1).chance(0.0));
    }

    #[test]
    fn bad_settings_name_the_field() {
        let bad = RobotSettings {
            loss: 1.5,
            ..RobotSettings::default()
        };
        assert_eq!(bad.validate().unwrap_err().field, "loss");
    }
}
