//! Parameters of the unicycle example (Section VI) and their validation.
//!
//! Every inequality the paper states is checked, and each failure names the
//! field and its value, so a user tuning the example sees exactly which knob
//! broke which condition.

use serde::{Deserialize, Serialize};
use std::f64::consts::PI;
use thiserror::Error;

/// Which version of the printed Section VI formulas to use.
///
/// `Corrected` (the default) fixes the three defects documented in
/// `docs/paper-deviations.md`; `Literal` evaluates the formulas exactly as
/// printed so that the defects can be reproduced.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Formulas {
    /// The printed formulas with the corrections D1–D3 (default).
    #[default]
    Corrected,
    /// The formulas exactly as printed in the paper.
    Literal,
}

impl std::str::FromStr for Formulas {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "corrected" => Ok(Self::Corrected),
            "literal" => Ok(Self::Literal),
            other => Err(format!(
                "unknown formulas '{other}': expected 'corrected' or 'literal'"
            )),
        }
    }
}

impl std::fmt::Display for Formulas {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::Corrected => "corrected",
            Self::Literal => "literal",
        })
    }
}

/// The paper's prediction horizon `T_p = 2π/3` seconds (Section VI-C).
pub const PAPER_PREDICTION_HORIZON_S: f64 = 2.0 * PI / 3.0;

/// Parameters of the unicycle example. Build with [`UnicycleParams::default`]
/// (the paper's values, δ from the bound) and check with
/// [`UnicycleParams::validate`]; [`crate::unicycle::Unicycle::new`] validates.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UnicycleParams {
    /// Disturbance bound `d_max` (dimensionless, relative wheel-speed error);
    /// the paper requires `0 < d_max ≤ 1/4`. Default 0.2.
    pub d_max: f64,
    /// Radius `R` of the state constraint disk `X = X0`, metres. Default 1.
    pub radius: f64,
    /// `ε1`: position radius of the target set `Θ`, metres. Default 0.1.
    pub eps1: f64,
    /// `ε2`: heading bound of the target set `Θ`, radians. Default 0.25.
    pub eps2: f64,
    /// `ε0`: the aim points `(±ε0, 0)`, `(0, ±ε0)` of `φ1`, `φ2`, metres.
    /// Requires `ε0 < ε1/2 < ε2/2`. Default 0.04.
    pub eps0: f64,
    /// Inter-sampling time `δ`, seconds. Default: the largest `δ` within the
    /// bound of Section VI-E (the corrected bound for `Corrected`, see D3)
    /// that divides `T_p` into whole intervals (`Corrected`), or the printed
    /// bound itself (`Literal`).
    pub delta: f64,
    /// Prediction horizon `T_p`, seconds; must satisfy
    /// `T_p ≥ π / (2 (1 − d_max))`. Default `2π/3`.
    pub prediction_horizon: f64,
    /// Which version of the formulas to evaluate.
    pub formulas: Formulas,
}

/// A parameter violates one of the paper's conditions.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ParamsError {
    /// A parameter is NaN or infinite.
    #[error("{field} = {value} is not a finite number")]
    NotFinite {
        /// The parameter's name.
        field: &'static str,
        /// Its value.
        value: f64,
    },
    /// `d_max` outside `(0, 1/4]`.
    #[error("d_max = {0} is outside (0, 0.25] (Section VI requires 0 < d_max <= 1/4)")]
    DisturbanceBound(f64),
    /// A length or time that must be positive is not.
    #[error("{field} = {value} must be > 0")]
    NotPositive {
        /// The parameter's name.
        field: &'static str,
        /// Its value.
        value: f64,
    },
    /// `ε0 < ε1/2 < ε2/2` does not hold.
    #[error(
        "eps0 = {eps0}, eps1 = {eps1}, eps2 = {eps2} violate eps0 < eps1/2 < eps2/2 (Section VI-A)"
    )]
    EpsilonOrder {
        /// `ε0`.
        eps0: f64,
        /// `ε1`.
        eps1: f64,
        /// `ε2`.
        eps2: f64,
    },
    /// `ε1 ≥ R`: the target disk would cover the whole constraint disk.
    #[error("eps1 = {eps1} must be smaller than radius = {radius}")]
    TargetLargerThanConstraint {
        /// `ε1`.
        eps1: f64,
        /// `R`.
        radius: f64,
    },
    /// `δ` above the bound of Section VI-E.
    #[error("delta = {value} s exceeds the {formulas} bound {bound} s of Section VI-E")]
    DeltaAboveBound {
        /// The requested `δ`.
        value: f64,
        /// The bound it exceeds.
        bound: f64,
        /// Which version of the bound.
        formulas: Formulas,
    },
    /// `T_p < π / (2 (1 − d_max))`.
    #[error("prediction_horizon = {value} s is shorter than pi/(2(1-d_max)) = {required} s (Section VI-C)")]
    HorizonTooShort {
        /// The requested `T_p`.
        value: f64,
        /// The least admissible `T_p`.
        required: f64,
    },
    /// `T_p / δ` is more intervals than the solver is built for.
    #[error("prediction_horizon / delta = {0} intervals exceeds the limit of 100000")]
    TooManyIntervals(f64),
}

impl UnicycleParams {
    /// The paper's parameters with `δ` from the bound of the chosen formulas.
    pub fn paper(formulas: Formulas) -> Self {
        let mut params = Self {
            d_max: 0.2,
            radius: 1.0,
            eps1: 0.1,
            eps2: 0.25,
            eps0: 0.04,
            delta: 0.0,
            prediction_horizon: PAPER_PREDICTION_HORIZON_S,
            formulas,
        };
        params.delta = params.default_delta();
        params
    }

    /// The δ bound of Section VI-E for these parameters and formulas.
    ///
    /// Printed: `min{ε1, ε2, asin(ε0/R) / (2(1 + d_max))}`.
    /// Corrected (D3): `asin` replaced by `atan`, the narrowest cone width, at
    /// `‖(x, y)‖ = R` on an axis, so one rotation step can never jump the cone.
    pub fn delta_bound(&self) -> f64 {
        let ratio = self.eps0 / self.radius;
        let cone_width = match self.formulas {
            Formulas::Literal => ratio.asin(),
            Formulas::Corrected => ratio.atan(),
        };
        self.eps1
            .min(self.eps2)
            .min(cone_width / (2.0 * (1.0 + self.d_max)))
    }

    /// The default δ: `Corrected` takes the largest δ within the bound that
    /// makes `T_p` a whole number of intervals (the paper asks `T_p = N_p δ`);
    /// `Literal` takes the printed bound itself.
    pub fn default_delta(&self) -> f64 {
        let bound = self.delta_bound();
        match self.formulas {
            Formulas::Literal => bound,
            Formulas::Corrected => {
                let intervals = (self.prediction_horizon / bound).ceil().max(1.0);
                self.prediction_horizon / intervals
            }
        }
    }

    /// `N_p`: intervals in the prediction horizon, `⌈T_p / δ⌉` (a relative
    /// slack of 1e-9 absorbs rounding when `T_p` is a multiple of `δ`).
    pub fn prediction_steps(&self) -> usize {
        ((self.prediction_horizon / self.delta) * (1.0 - 1e-9))
            .ceil()
            .max(1.0) as usize
    }

    /// Checks every condition of Section VI. The first violated one is
    /// returned, naming the field and its value.
    pub fn validate(&self) -> Result<(), ParamsError> {
        for (field, value) in [
            ("d_max", self.d_max),
            ("radius", self.radius),
            ("eps1", self.eps1),
            ("eps2", self.eps2),
            ("eps0", self.eps0),
            ("delta", self.delta),
            ("prediction_horizon", self.prediction_horizon),
        ] {
            if !value.is_finite() {
                return Err(ParamsError::NotFinite { field, value });
            }
        }
        if !(self.d_max > 0.0 && self.d_max <= 0.25) {
            return Err(ParamsError::DisturbanceBound(self.d_max));
        }
        for (field, value) in [
            ("radius", self.radius),
            ("eps0", self.eps0),
            ("delta", self.delta),
            ("prediction_horizon", self.prediction_horizon),
        ] {
            if value <= 0.0 {
                return Err(ParamsError::NotPositive { field, value });
            }
        }
        if !(self.eps0 < self.eps1 / 2.0 && self.eps1 / 2.0 < self.eps2 / 2.0) {
            return Err(ParamsError::EpsilonOrder {
                eps0: self.eps0,
                eps1: self.eps1,
                eps2: self.eps2,
            });
        }
        if self.eps1 >= self.radius {
            return Err(ParamsError::TargetLargerThanConstraint {
                eps1: self.eps1,
                radius: self.radius,
            });
        }
        let bound = self.delta_bound();
        if self.delta > bound * (1.0 + 1e-12) {
            return Err(ParamsError::DeltaAboveBound {
                value: self.delta,
                bound,
                formulas: self.formulas,
            });
        }
        let required = PI / (2.0 * (1.0 - self.d_max));
        if self.prediction_horizon < required * (1.0 - 1e-12) {
            return Err(ParamsError::HorizonTooShort {
                value: self.prediction_horizon,
                required,
            });
        }
        let intervals = self.prediction_horizon / self.delta;
        if intervals > 100_000.0 {
            return Err(ParamsError::TooManyIntervals(intervals));
        }
        Ok(())
    }
}

impl Default for UnicycleParams {
    fn default() -> Self {
        Self::paper(Formulas::Corrected)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_defaults_validate_and_delta_is_about_16_7_ms() {
        let p = UnicycleParams::default();
        p.validate().unwrap();
        assert!((p.delta - 0.016_62).abs() < 1e-4, "delta = {}", p.delta);
        assert!(p.delta <= p.delta_bound());
        // T_p is a whole number of intervals.
        let np = p.prediction_steps();
        assert!((np as f64 * p.delta - p.prediction_horizon).abs() < 1e-12);
        let lit = UnicycleParams::paper(Formulas::Literal);
        lit.validate().unwrap();
        assert!((lit.delta - (0.04f64).asin() / 2.4).abs() < 1e-15);
    }

    #[test]
    fn each_violation_names_its_field() {
        let base = UnicycleParams::default();
        let cases: Vec<(UnicycleParams, &str)> = vec![
            (UnicycleParams { d_max: 0.3, ..base }, "d_max = 0.3"),
            (UnicycleParams { d_max: 0.0, ..base }, "d_max = 0"),
            (UnicycleParams { eps0: 0.06, ..base }, "eps0 = 0.06"),
            (UnicycleParams { eps2: 0.05, ..base }, "eps2 = 0.05"),
            (
                UnicycleParams {
                    delta: 0.02,
                    ..base
                },
                "delta = 0.02",
            ),
            (
                UnicycleParams {
                    delta: f64::NAN,
                    ..base
                },
                "delta = NaN",
            ),
            (
                UnicycleParams {
                    radius: -1.0,
                    ..base
                },
                "radius = -1",
            ),
            (
                UnicycleParams {
                    prediction_horizon: 1.0,
                    ..base
                },
                "prediction_horizon = 1",
            ),
        ];
        for (params, needle) in cases {
            let message = params.validate().unwrap_err().to_string();
            assert!(message.contains(needle), "'{message}' lacks '{needle}'");
        }
    }

    #[test]
    fn corrected_bound_rejects_the_printed_delta() {
        let literal_delta = UnicycleParams::paper(Formulas::Literal).delta;
        let corrected = UnicycleParams {
            delta: literal_delta,
            ..UnicycleParams::default()
        };
        assert!(matches!(
            corrected.validate(),
            Err(ParamsError::DeltaAboveBound { .. })
        ));
    }
}
