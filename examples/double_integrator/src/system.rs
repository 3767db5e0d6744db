//! The double integrator as a [`System`]: what the processes and tools need
//! to know (names and units, parameters, `x0`, `X0`, the sets to draw), so
//! that [`minmax_mpc::main_with`] gives it the whole CLI.
//!
//! The default drawing puts the frame at `(x1, x2)`: the 3D panel shows the
//! phase portrait, with `X` and `Θ` outlined. `S` is a level set of `W`
//! and is not drawn.

use crate::{DoubleIntegrator, DoubleIntegratorParams};
use minmax_mpc::system::{BoxSet, Component, ParamInvalid, System};
use shared::model::State;

/// `model = "double_integrator"`.
#[derive(Debug, Clone, Copy, Default)]
pub struct DoubleIntegratorSystem;

impl System<2, 1, 1> for DoubleIntegratorSystem {
    type Design = DoubleIntegrator;
    type Params = DoubleIntegratorParams;

    fn name(&self) -> &'static str {
        "double_integrator"
    }
    fn summary(&self) -> &'static str {
        "the double integrator x1' = x2, x2' = u + d with |d| <= d_max < u_max, in a box X"
    }
    fn state_components(&self) -> [Component; 2] {
        [Component::new("x1", "m"), Component::new("x2", "m/s")]
    }
    fn control_components(&self) -> [Component; 1] {
        [Component::new("u", "m/s^2")]
    }
    fn disturbance_components(&self) -> [Component; 1] {
        [Component::new("d", "m/s^2")]
    }
    /// The scenario's `delta` (or `--delta`), if given, replaces the table's.
    fn design(
        &self,
        params: &DoubleIntegratorParams,
        delta_s: Option<f64>,
    ) -> Result<DoubleIntegrator, ParamInvalid> {
        let delta = delta_s.unwrap_or(params.delta);
        DoubleIntegrator::new(DoubleIntegratorParams { delta, ..*params })
    }
    /// At rest at the left end of `X0` (`(−1.5, 0)`).
    fn default_x0(&self, m: &DoubleIntegrator) -> State<2> {
        State::<2>::from([m.x0.lower[0], 0.0])
    }
    fn x0_grid(&self, m: &DoubleIntegrator) -> Vec<State<2>> {
        m.x0.grid([9, 7])
    }
    fn check_x0(&self, m: &DoubleIntegrator, x0: &State<2>) -> Result<(), String> {
        m.x0.check(x0, "X0")
    }
    fn state_box(&self, m: &DoubleIntegrator) -> Option<BoxSet<2>> {
        Some(m.x)
    }
    fn target_box(&self, m: &DoubleIntegrator) -> Option<BoxSet<2>> {
        Some(m.theta)
    }
    fn default_disturbance(&self) -> &'static str {
        "random:7"
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use minmax_mpc::system::{design_from_toml, Shape};

    fn error(table: &str) -> String {
        design_from_toml(&DoubleIntegratorSystem, table)
            .unwrap_err()
            .to_string()
    }

    #[test]
    fn bad_parameters_name_the_scenario_key_and_value() {
        let design =
            design_from_toml(&DoubleIntegratorSystem, "d_max = 0.1\ndelta = 0.025").unwrap();
        assert_eq!((design.params.d_max, design.params.delta), (0.1, 0.025));
        assert_eq!(design.params.u_max, 1.0);
        assert_eq!(
            error("delta = -1.0"),
            "model.params.delta = -1.0: must be finite and > 0"
        );
        assert_eq!(
            error("d_max = 1.0"),
            "model.params.d_max = 1.0: must be ≥ 0 and < u_max = 1.0"
        );
        assert_eq!(
            error("target_velocity = 2.0"),
            "model.params.target_velocity = 2.0: must be < velocity_limit"
        );
        assert!(error("prediction_steps = 0").starts_with("model.params.prediction_steps = 0:"));
        assert!(error("terminal_weight = 0.5").starts_with("model.params.terminal_weight = 0.5:"));
        assert!(
            error("u_maxx = 1").contains("unknown field `u_maxx`"),
            "{}",
            error("u_maxx = 1")
        );
        assert!(
            error("u_max = \"big\"").contains("u_max"),
            "{}",
            error("u_max = \"big\"")
        );
        let params = DoubleIntegratorParams::default();
        let error = DoubleIntegratorSystem
            .design(&params, Some(-0.5))
            .unwrap_err();
        assert_eq!(
            (error.key.as_str(), error.value.as_str()),
            ("model.params.delta", "-0.5")
        );
        let design = DoubleIntegratorSystem.design(&params, Some(0.025)).unwrap();
        assert_eq!(design.params.delta, 0.025);
    }

    #[test]
    fn start_states_are_in_x0_and_the_drawing_lies_in_x() {
        let system = DoubleIntegratorSystem;
        let design = system
            .design(&DoubleIntegratorParams::default(), None)
            .unwrap();
        let grid = system.x0_grid(&design);
        assert_eq!(grid.len(), 63);
        for x0 in grid.iter().chain([system.default_x0(&design)].iter()) {
            system.check_x0(&design, x0).unwrap();
        }
        assert_eq!(system.default_x0(&design).as_slice(), [-1.5, 0.0]);
        let far = State::<2>::from([0.0, 1.4]);
        assert_eq!(
            system.check_x0(&design, &far).unwrap_err(),
            "(0, 1.4) is outside X0 = [-1.5, 1.5] x [-0.75, 0.75]"
        );
        let drawing = system.drawing(&design);
        let ids: Vec<&str> = drawing.static_shapes.iter().map(|s| s.id).collect();
        assert_eq!(ids, ["X", "Theta"]);
        for shape in drawing.static_shapes {
            let Shape::Polyline { points, .. } = shape.shape else {
                panic!("{}", shape.id)
            };
            assert!(points
                .iter()
                .all(|p| design.x.contains(&State::<2>::from(*p))));
        }
        assert_eq!(
            drawing.plots[1],
            ["/controller/command.u", "/plant/ground_truth.d"]
        );
    }
}
