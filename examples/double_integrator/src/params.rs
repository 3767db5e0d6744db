//! Parameters of the double integrator and their validation.
//!
//! They come from a TOML table (`[model.params]` in a scenario); every key
//! has a default, unknown keys are rejected, and each failed check names the
//! key and its value, so a user tuning the system sees which knob broke
//! which condition.

use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Parameters of [`crate::DoubleIntegrator`]. All lengths in metres, speeds
/// in m/s, accelerations in m/s², times in seconds.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DoubleIntegratorParams {
    /// Control bound: `U = [−u_max, u_max]`. Default 1.
    pub u_max: f64,
    /// Disturbance bound: `D = [−d_max, d_max]`, `0 ≤ d_max < u_max`.
    /// Default 0.25.
    pub d_max: f64,
    /// State constraint `X`: `|x1| ≤ position_limit`. Default 2.
    pub position_limit: f64,
    /// State constraint `X`: `|x2| ≤ velocity_limit`. Default 1.5.
    pub velocity_limit: f64,
    /// Target set `Θ`: `|x1| ≤ target_position`. Default 0.1.
    pub target_position: f64,
    /// Target set `Θ`: `|x2| ≤ target_velocity`. Default 0.2.
    pub target_velocity: f64,
    /// Inter-sampling time `δ`. Default 0.05.
    pub delta: f64,
    /// Prediction horizon `T_p`, a whole number of `δ`. Default 3.
    pub prediction_horizon: f64,
    /// `κ` in `W = κ J`, `J` the nominal cost-to-go (the paper's factor 2
    /// of Section VI-D). Default 2.
    pub terminal_weight: f64,
}

impl Default for DoubleIntegratorParams {
    fn default() -> Self {
        Self {
            u_max: 1.0,
            d_max: 0.25,
            position_limit: 2.0,
            velocity_limit: 1.5,
            target_position: 0.1,
            target_velocity: 0.2,
            delta: 0.05,
            prediction_horizon: 3.0,
            terminal_weight: 2.0,
        }
    }
}

/// A parameter is out of range; the message names the key and the value.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ParamsError {
    /// A value is NaN, infinite, or not strictly positive.
    #[error("{key} = {value} must be finite and > 0")]
    NotPositive {
        /// The key.
        key: &'static str,
        /// Its value.
        value: f64,
    },
    /// `d_max` is negative or not below `u_max` (no worst-case authority).
    #[error("d_max = {d_max} must be finite, ≥ 0 and < u_max = {u_max}")]
    DisturbanceTooLarge {
        /// `d_max`.
        d_max: f64,
        /// `u_max`.
        u_max: f64,
    },
    /// `Θ` does not lie inside `X`.
    #[error("{key} = {value} must be below {limit_key} = {limit} (Θ ⊂ X)")]
    TargetOutsideX {
        /// The target key.
        key: &'static str,
        /// Its value.
        value: f64,
        /// The matching limit's key.
        limit_key: &'static str,
        /// The limit.
        limit: f64,
    },
    /// `T_p` is not a whole number of `δ` (Section III: `T_p = N_p δ`).
    #[error("prediction_horizon = {value} is not a whole number of delta = {delta} intervals")]
    HorizonNotMultiple {
        /// `T_p`.
        value: f64,
        /// `δ`.
        delta: f64,
    },
    /// `κ < 1`: `W` cannot pay for the running cost (RSC5a).
    #[error("terminal_weight = {0} must be finite and ≥ 1")]
    TerminalWeight(f64),
    /// The TOML table does not parse into the parameters.
    #[error("model parameters: {0}")]
    Toml(String),
}

impl ParamsError {
    /// The key at fault and its value, as written in the TOML table
    /// (`d_max`, `0.9`); the whole table for a parse error.
    pub fn key_value(&self) -> (&'static str, String) {
        match self {
            Self::NotPositive { key, value } | Self::TargetOutsideX { key, value, .. } => {
                (key, value.to_string())
            }
            Self::DisturbanceTooLarge { d_max, .. } => ("d_max", d_max.to_string()),
            Self::HorizonNotMultiple { value, .. } => ("prediction_horizon", value.to_string()),
            Self::TerminalWeight(value) => ("terminal_weight", value.to_string()),
            Self::Toml(text) => ("", text.clone()),
        }
    }
}

impl DoubleIntegratorParams {
    /// Parses a `[model.params]` table (missing keys take their defaults)
    /// and validates it.
    pub fn from_toml(table: &str) -> Result<Self, ParamsError> {
        let params: Self = toml::from_str(table).map_err(|e| ParamsError::Toml(e.to_string()))?;
        params.validate()?;
        Ok(params)
    }

    /// The worst-case authority `a = u_max − d_max`: the acceleration the
    /// control is sure of whatever the disturbance does.
    pub fn worst_authority(&self) -> f64 {
        self.u_max - self.d_max
    }

    /// `N_p = T_p / δ`.
    pub fn prediction_steps(&self) -> usize {
        (self.prediction_horizon / self.delta).round() as usize
    }

    /// Checks every key; the error names the first bad one.
    pub fn validate(&self) -> Result<(), ParamsError> {
        let positive = [
            ("u_max", self.u_max),
            ("position_limit", self.position_limit),
            ("velocity_limit", self.velocity_limit),
            ("target_position", self.target_position),
            ("target_velocity", self.target_velocity),
            ("delta", self.delta),
            ("prediction_horizon", self.prediction_horizon),
        ];
        for (key, value) in positive {
            if !(value.is_finite() && value > 0.0) {
                return Err(ParamsError::NotPositive { key, value });
            }
        }
        if !(self.d_max.is_finite() && self.d_max >= 0.0 && self.d_max < self.u_max) {
            return Err(ParamsError::DisturbanceTooLarge {
                d_max: self.d_max,
                u_max: self.u_max,
            });
        }
        for (key, value, limit_key, limit) in [
            (
                "target_position",
                self.target_position,
                "position_limit",
                self.position_limit,
            ),
            (
                "target_velocity",
                self.target_velocity,
                "velocity_limit",
                self.velocity_limit,
            ),
        ] {
            if value >= limit {
                return Err(ParamsError::TargetOutsideX {
                    key,
                    value,
                    limit_key,
                    limit,
                });
            }
        }
        let steps = self.prediction_horizon / self.delta;
        if steps.round() < 1.0 || (steps - steps.round()).abs() > 1e-9 * steps.max(1.0) {
            return Err(ParamsError::HorizonNotMultiple {
                value: self.prediction_horizon,
                delta: self.delta,
            });
        }
        if !(self.terminal_weight.is_finite() && self.terminal_weight >= 1.0) {
            return Err(ParamsError::TerminalWeight(self.terminal_weight));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid_and_toml_overrides_single_keys() {
        DoubleIntegratorParams::default().validate().unwrap();
        let p = DoubleIntegratorParams::from_toml("d_max = 0.1\ndelta = 0.025").unwrap();
        assert_eq!(p.d_max, 0.1);
        assert_eq!(p.delta, 0.025);
        assert_eq!(p.prediction_steps(), 120);
        assert_eq!(p.u_max, 1.0);
    }

    #[test]
    fn bad_values_are_named() {
        let err = |t: &str| {
            DoubleIntegratorParams::from_toml(t)
                .unwrap_err()
                .to_string()
        };
        assert_eq!(err("delta = -1"), "delta = -1 must be finite and > 0");
        assert!(
            err("d_max = 1.0").contains("d_max = 1 must be"),
            "{}",
            err("d_max = 1.0")
        );
        assert!(err("target_velocity = 2")
            .contains("target_velocity = 2 must be below velocity_limit = 1.5"));
        assert!(err("delta = 0.07").contains("prediction_horizon = 3"));
        assert!(err("terminal_weight = 0.5").contains("terminal_weight = 0.5"));
        assert!(
            err("u_maxx = 1").contains("unknown field `u_maxx`"),
            "{}",
            err("u_maxx = 1")
        );
        assert!(
            err("u_max = \"big\"").contains("u_max"),
            "{}",
            err("u_max = \"big\"")
        );
    }
}
