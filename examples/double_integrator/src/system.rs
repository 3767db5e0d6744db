//! The double integrator as a [`System`]: what the processes and tools need
//! to know (names and units, parameters, `x0`, `X0`, the drawing), so that
//! [`minmax_mpc::main_with`] gives it the whole CLI.
//!
//! Drawn in the phase plane: the configuration frame is at `(x1, x2)`, so
//! the 3D panel shows the phase portrait, with `X`, `Θ` and the worst-case
//! switching curve `x1 = −x2|x2|/(2a)` (along which `k_aux` brakes). `S`
//! is a level set of `W` and is not drawn.

use crate::{DoubleIntegrator, DoubleIntegratorParams};
use minmax_mpc::system::{
    Component, Drawing, FrameFromState, ParamInvalid, Rgba, SceneShape, Shape, System,
};
use shared::model::State;

/// `model = "double_integrator"`.
#[derive(Debug, Clone, Copy, Default)]
pub struct DoubleIntegratorSystem;

const GREY: Rgba = Rgba {
    r: 0.6,
    g: 0.6,
    b: 0.6,
    a: 1.0,
};
const GREEN: Rgba = Rgba {
    r: 0.1,
    g: 0.8,
    b: 0.3,
    a: 1.0,
};
const ORANGE: Rgba = Rgba {
    r: 1.0,
    g: 0.6,
    b: 0.1,
    a: 1.0,
};

/// The closed outline of the box `|x1| ≤ p, |x2| ≤ v`.
fn rectangle(p: f64, v: f64) -> Vec<[f64; 2]> {
    vec![[-p, -v], [p, -v], [p, v], [-p, v], [-p, -v]]
}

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
    fn design(
        &self,
        params: &DoubleIntegratorParams,
        delta_s: Option<f64>,
    ) -> Result<DoubleIntegrator, ParamInvalid> {
        let mut params = *params;
        if let Some(delta) = delta_s {
            params.delta = delta;
        }
        DoubleIntegrator::new(params).map_err(|error| {
            let (key, value) = error.key_value();
            ParamInvalid {
                key: if key.is_empty() {
                    "model.params".into()
                } else {
                    format!("model.params.{key}")
                },
                value,
                reason: error.to_string(),
            }
        })
    }
    fn default_x0(&self, design: &DoubleIntegrator) -> State<2> {
        design.default_initial_state()
    }
    fn x0_grid(&self, design: &DoubleIntegrator) -> Vec<State<2>> {
        design.initial_state_grid()
    }
    fn check_x0(&self, design: &DoubleIntegrator, x0: &State<2>) -> Result<(), String> {
        let p = design.params();
        let (pl, vl) = (0.75 * p.position_limit, 0.5 * p.velocity_limit);
        if x0[0].abs() > pl || x0[1].abs() > vl {
            return Err(format!(
                "({}, {}) is outside X0 = [-{pl}, {pl}] x [-{vl}, {vl}] (the states checked playable)",
                x0[0], x0[1]
            ));
        }
        Ok(())
    }
    fn drawing(&self, design: &DoubleIntegrator) -> Drawing {
        let p = design.params();
        let a = p.worst_authority();
        let curve = (0..=40)
            .map(|k| {
                let v = p.velocity_limit * (-1.0 + k as f64 / 20.0);
                [
                    (-v * v.abs() / (2.0 * a)).clamp(-p.position_limit, p.position_limit),
                    v,
                ]
            })
            .collect();
        Drawing {
            frame: FrameFromState {
                x: Some(0),
                y: Some(1),
                yaw: None,
            },
            static_shapes: vec![
                SceneShape {
                    id: "X",
                    shape: Shape::Polyline {
                        points: rectangle(p.position_limit, p.velocity_limit),
                        color: GREY,
                    },
                },
                SceneShape {
                    id: "Theta",
                    shape: Shape::Polyline {
                        points: rectangle(p.target_position, p.target_velocity),
                        color: GREEN,
                    },
                },
                SceneShape {
                    id: "switching_curve",
                    shape: Shape::Polyline {
                        points: curve,
                        color: ORANGE,
                    },
                },
            ],
            plots: vec![
                vec!["/plant/state.x1".into(), "/plant/state.x2".into()],
                vec![
                    "/controller/command.u".into(),
                    "/plant/ground_truth.d".into(),
                ],
            ],
        }
    }
    fn default_disturbance(&self) -> &'static str {
        "random:7"
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bad_parameters_name_the_scenario_key_and_value() {
        let params = DoubleIntegratorParams {
            d_max: 1.5,
            ..DoubleIntegratorParams::default()
        };
        let error = DoubleIntegratorSystem.design(&params, None).unwrap_err();
        assert_eq!(error.key, "model.params.d_max");
        assert_eq!(error.value, "1.5");
        let error = DoubleIntegratorSystem
            .design(&DoubleIntegratorParams::default(), Some(0.07))
            .unwrap_err();
        assert_eq!(error.key, "model.params.prediction_horizon");
        assert!(error.reason.contains("delta = 0.07"), "{error}");
        let design = DoubleIntegratorSystem
            .design(&DoubleIntegratorParams::default(), Some(0.025))
            .unwrap();
        assert_eq!(design.params().delta, 0.025);
    }

    #[test]
    fn start_states_are_in_x0_and_the_drawing_lies_in_x() {
        let system = DoubleIntegratorSystem;
        let design = system
            .design(&DoubleIntegratorParams::default(), None)
            .unwrap();
        for x0 in system
            .x0_grid(&design)
            .iter()
            .chain([system.default_x0(&design)].iter())
        {
            system.check_x0(&design, x0).unwrap();
        }
        let far = DoubleIntegrator::state(0.0, 1.0);
        assert!(system
            .check_x0(&design, &far)
            .unwrap_err()
            .contains("outside X0"));
        let p = design.params();
        for shape in system.drawing(&design).static_shapes {
            let Shape::Polyline { points, .. } = shape.shape else {
                panic!("{}", shape.id)
            };
            assert!(points
                .iter()
                .all(|[x1, x2]| x1.abs() <= p.position_limit && x2.abs() <= p.velocity_limit));
        }
    }
}
