//! The parameters of the double integrator: the `[model.params]` table of
//! a scenario. Every key has a default, an unknown key is an error, and
//! each check names the key and its value, so a user tuning the system
//! sees which knob broke which condition.

use minmax_mpc::system::{ParamChecks, ParamInvalid};

minmax_mpc::model_params! {
    /// Parameters of [`crate::DoubleIntegrator`]: lengths in m, speeds in
    /// m/s, accelerations in m/s², times in s.
    #[derive(Copy)]
    pub struct DoubleIntegratorParams {
        /// Control bound: `U = [−u_max, u_max]`.
        u_max: f64 = 1.0,
        /// Disturbance bound: `D = [−d_max, d_max]`, `0 ≤ d_max < u_max`.
        d_max: f64 = 0.25,
        /// State constraint `X`: `|x1| ≤ position_limit`.
        position_limit: f64 = 2.0,
        /// State constraint `X`: `|x2| ≤ velocity_limit`.
        velocity_limit: f64 = 1.5,
        /// Target set `Θ`: `|x1| ≤ target_position`.
        target_position: f64 = 0.1,
        /// Target set `Θ`: `|x2| ≤ target_velocity`.
        target_velocity: f64 = 0.2,
        /// Inter-sampling time `δ`.
        delta: f64 = 0.05,
        /// Prediction horizon `N_p` in intervals (`T_p = N_p δ` = 3 s).
        prediction_steps: usize = 60,
        /// `κ` in `W = κ J`, `J` the nominal cost-to-go (Section VI-D's 2).
        terminal_weight: f64 = 2.0,
    }
}

impl DoubleIntegratorParams {
    /// Checks every key (`Θ ⊂ X`, `κ ≥ 1` for RSC5a); the error names the
    /// first bad one.
    pub fn validate(&self) -> Result<(), ParamInvalid> {
        let c = ParamChecks::new(self);
        c.positive(&["u_max", "position_limit", "velocity_limit", "delta"])?;
        c.positive(&["prediction_steps", "target_position", "target_velocity"])?;
        let ok = self.d_max >= 0.0 && self.d_max < self.u_max;
        c.require("d_max", ok, "must be ≥ 0 and < u_max = {u_max}")?;
        let ok = self.target_position < self.position_limit;
        c.require("target_position", ok, "must be < position_limit")?;
        let ok = self.target_velocity < self.velocity_limit;
        c.require("target_velocity", ok, "must be < velocity_limit")?;
        let ok = self.terminal_weight >= 1.0 && self.terminal_weight.is_finite();
        c.require("terminal_weight", ok, "must be finite and ≥ 1")
    }
}
