//! The unicycle of Section VI as a [`System`] (`model = "unicycle"`, the
//! default of the `minmax-mpc` binary).
//!
//! Its parameters are the scenario's `formulas` (kept as a top-level key
//! and as `--formulas` for compatibility; `[model.params] formulas` is the
//! same key) and `delta`.

use super::{
    Component, Drawing, FrameFromState, ParamInvalid, RegisteredSystem, Rgba, SceneShape, Shape,
    System,
};
use crate::roles::Role;
use serde::{Deserialize, Serialize};
use shared::model::State;
use shared::unicycle::{Formulas, ParamsError, Unicycle, UnicycleParams};
use std::process::ExitCode;

/// The unicycle of Section VI.
#[derive(Debug, Clone, Copy, Default)]
pub struct UnicycleSystem;

/// `[model.params]` of the unicycle.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct UnicycleTable {
    /// Which version of the paper's formulas (`corrected`, `literal`).
    pub formulas: Formulas,
}

const BLUE: Rgba = Rgba {
    r: 0.2,
    g: 0.4,
    b: 1.0,
    a: 1.0,
};

impl System<3, 2, 1> for UnicycleSystem {
    type Design = Unicycle;
    type Params = UnicycleTable;

    fn name(&self) -> &'static str {
        "unicycle"
    }
    fn summary(&self) -> &'static str {
        "the unicycle of Section VI: (x, y, theta), two wheels, a multiplicative wheel-speed error"
    }
    fn state_components(&self) -> [Component; 3] {
        [
            Component::new("x", "m"),
            Component::new("y", "m"),
            Component::new("theta", "rad"),
        ]
    }
    fn control_components(&self) -> [Component; 2] {
        [Component::new("u1", "1"), Component::new("u2", "1")]
    }
    fn disturbance_components(&self) -> [Component; 1] {
        [Component::new("d", "1")]
    }
    fn design(
        &self,
        params: &UnicycleTable,
        delta_s: Option<f64>,
    ) -> Result<Unicycle, ParamInvalid> {
        let mut unicycle = UnicycleParams::paper(params.formulas);
        if let Some(delta) = delta_s {
            unicycle.delta = delta;
        }
        Unicycle::new(unicycle).map_err(|error| {
            let key = match error {
                ParamsError::DeltaAboveBound { .. }
                | ParamsError::NotPositive { field: "delta", .. }
                | ParamsError::NotFinite { field: "delta", .. } => "delta",
                _ => "model.params",
            };
            ParamInvalid {
                key: key.to_string(),
                value: match key {
                    "delta" => unicycle.delta.to_string(),
                    _ => format!("{params:?}"),
                },
                reason: error.to_string(),
            }
        })
    }
    fn default_x0(&self, _design: &Unicycle) -> State<3> {
        State::<3>::from(shared::scenario::DEMO_X0)
    }
    fn x0_grid(&self, _design: &Unicycle) -> Vec<State<3>> {
        crate::experiments::states::ALL
            .iter()
            .map(|s| Unicycle::state(s.x, s.y, s.theta))
            .collect()
    }
    fn check_x0(&self, design: &Unicycle, x0: &State<3>) -> Result<(), String> {
        let radius = x0[0].hypot(x0[1]);
        let limit = design.params().radius;
        if radius > limit {
            return Err(format!(
                "‖(x, y)‖ = {radius} is outside X (radius R = {limit})"
            ));
        }
        Ok(())
    }
    fn drawing(&self, design: &Unicycle) -> Drawing {
        let params = design.params();
        let e0 = params.eps0;
        Drawing {
            frame: FrameFromState {
                x: Some(0),
                y: Some(1),
                yaw: Some(2),
            },
            static_shapes: vec![
                SceneShape {
                    id: "X",
                    shape: Shape::Circle {
                        center: [0.0, 0.0],
                        radius: params.radius,
                        color: BLUE,
                    },
                },
                SceneShape {
                    id: "Theta",
                    shape: Shape::Circle {
                        center: [0.0, 0.0],
                        radius: params.eps1,
                        color: BLUE,
                    },
                },
                SceneShape {
                    id: "aim_points",
                    shape: Shape::Points {
                        points: vec![[e0, 0.0], [-e0, 0.0], [0.0, e0], [0.0, -e0]],
                        color: BLUE,
                    },
                },
            ],
            plots: vec![
                vec!["/plant/state.x".into(), "/plant/state.y".into()],
                vec!["/plant/state.theta".into()],
                vec![
                    "/controller/command.u1".into(),
                    "/controller/command.u2".into(),
                ],
            ],
        }
    }
    fn default_disturbance(&self) -> &'static str {
        shared::scenario::DEMO_DISTURBANCE
    }
}

/// The unicycle through the code paths that predate the registry (until
/// every role is generic; then it is registered like any other system).
pub(super) struct BuiltinUnicycle;

impl RegisteredSystem for BuiltinUnicycle {
    fn name(&self) -> &'static str {
        UnicycleSystem.name()
    }
    fn summary(&self) -> &'static str {
        UnicycleSystem.summary()
    }
    fn dims(&self) -> (usize, usize, usize) {
        (3, 2, 1)
    }
    fn state_components(&self) -> Vec<Component> {
        UnicycleSystem.state_components().to_vec()
    }
    fn control_components(&self) -> Vec<Component> {
        UnicycleSystem.control_components().to_vec()
    }
    fn disturbance_components(&self) -> Vec<Component> {
        UnicycleSystem.disturbance_components().to_vec()
    }
    fn run(&self, role: Role) -> anyhow::Result<ExitCode> {
        crate::roles::run_unicycle_legacy(role)
    }
}
