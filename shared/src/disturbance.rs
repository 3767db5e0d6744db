//! Disturbance signals a simulated plant applies: none, constant, or seeded
//! random, piecewise constant on the sampling grid.
//!
//! The random signal is a pure function of `(seed, interval index)` — a
//! SplitMix64 hash — rather than a stateful generator, so that a restarted
//! plant, a replay, or a plant written in another language reproduces the
//! same sequence from the sample number alone.

use crate::rng::{splitmix64, unit_from_bits};
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Which disturbance the plant applies, as given on the command line
/// (`none`, `const:D`, `random:SEED`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
pub enum DisturbanceSpec {
    /// `d ≡ 0`.
    None,
    /// `d ≡ value`.
    Const {
        /// The constant value.
        value: f64,
    },
    /// `d` uniform in `[−d_max, d_max]`, independent per interval.
    Random {
        /// The seed.
        seed: u64,
    },
}

/// A disturbance specification cannot be parsed or is out of range.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum DisturbanceSpecError {
    /// Not one of the three forms.
    #[error("disturbance '{0}' is not one of none, const:D, random:SEED")]
    Malformed(String),
    /// A constant outside `[−d_max, d_max]` or not finite.
    #[error("disturbance const:{value} is outside [-{d_max}, {d_max}]")]
    OutOfRange {
        /// The constant.
        value: f64,
        /// The bound.
        d_max: f64,
    },
}

impl std::str::FromStr for DisturbanceSpec {
    type Err = DisturbanceSpecError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let malformed = || DisturbanceSpecError::Malformed(s.to_string());
        if s == "none" {
            return Ok(Self::None);
        }
        if let Some(value) = s.strip_prefix("const:") {
            let value: f64 = value.trim().parse().map_err(|_| malformed())?;
            return Ok(Self::Const { value });
        }
        if let Some(seed) = s.strip_prefix("random:") {
            let seed: u64 = seed.trim().parse().map_err(|_| malformed())?;
            return Ok(Self::Random { seed });
        }
        Err(malformed())
    }
}

impl std::fmt::Display for DisturbanceSpec {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::None => write!(f, "none"),
            Self::Const { value } => write!(f, "const:{value}"),
            Self::Random { seed } => write!(f, "random:{seed}"),
        }
    }
}

impl DisturbanceSpec {
    /// Checks a constant against `[−d_max, d_max]`.
    pub fn validate(&self, d_max: f64) -> Result<(), DisturbanceSpecError> {
        if let Self::Const { value } = *self {
            if !value.is_finite() || value.abs() > d_max {
                return Err(DisturbanceSpecError::OutOfRange { value, d_max });
            }
        }
        Ok(())
    }

    /// The disturbance on interval `interval` (`[t_k, t_k + δ)`), in
    /// `[−d_max, d_max]`.
    pub fn value(&self, interval: u64, d_max: f64) -> f64 {
        match *self {
            Self::None => 0.0,
            Self::Const { value } => value,
            Self::Random { seed } => d_max * (2.0 * unit_interval(seed, interval) - 1.0),
        }
    }
}

/// A uniform number in `[0, 1)` from `(seed, index)`:
/// `splitmix64(seed ⊕ splitmix64(index)) >> 11` scaled by `2⁻⁵³`.
pub fn unit_interval(seed: u64, index: u64) -> f64 {
    unit_from_bits(splitmix64(seed ^ splitmix64(index)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_the_three_forms_and_rejects_others() {
        assert_eq!(
            "none".parse::<DisturbanceSpec>().unwrap(),
            DisturbanceSpec::None
        );
        assert_eq!(
            "const:-0.2".parse::<DisturbanceSpec>().unwrap(),
            DisturbanceSpec::Const { value: -0.2 }
        );
        assert_eq!(
            "random:7".parse::<DisturbanceSpec>().unwrap(),
            DisturbanceSpec::Random { seed: 7 }
        );
        assert!("const:x".parse::<DisturbanceSpec>().is_err());
        assert!("gauss".parse::<DisturbanceSpec>().is_err());
        assert!(DisturbanceSpec::Const { value: 0.3 }.validate(0.2).is_err());
        assert!(DisturbanceSpec::Const { value: f64::NAN }
            .validate(0.2)
            .is_err());
    }

    #[test]
    fn random_signal_is_reproducible_bounded_and_spread() {
        let spec = DisturbanceSpec::Random { seed: 42 };
        let values: Vec<f64> = (0..10_000).map(|k| spec.value(k, 0.2)).collect();
        assert_eq!(values[17], spec.value(17, 0.2));
        assert!(values.iter().all(|v| v.abs() <= 0.2));
        let mean = values.iter().sum::<f64>() / values.len() as f64;
        assert!(mean.abs() < 0.01, "mean {mean}");
        assert!(values.iter().any(|v| *v > 0.19) && values.iter().any(|v| *v < -0.19));
        let other = DisturbanceSpec::Random { seed: 43 };
        assert_ne!(values[0], other.value(0, 0.2));
    }
}
