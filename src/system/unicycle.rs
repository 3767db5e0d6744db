//! The unicycle of Section VI as a [`System`] (`model = "unicycle"`, the
//! default of the `minmax-mpc` binary).
//!
//! Its parameters are the scenario's `formulas` (kept as a top-level key
//! and as `--formulas` for compatibility; `[model.params] formulas` is the
//! same key) and `delta`.

use super::{Component, Drawing, FrameFromState, ParamInvalid, Rgba, SceneShape, Shape, System};
use serde::{Deserialize, Serialize};
use shared::contract::ScenarioAnnouncement;
use shared::model::State;
use shared::unicycle::{Formulas, ParamsError, Unicycle, UnicycleParams};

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
    /// Θ, X and the formulas as the contract's unicycle fields, every
    /// value from the design's parameters (as
    /// `ScenarioAnnouncement::from_scenario` has them).
    fn announce(&self, design: &Unicycle, announcement: &mut ScenarioAnnouncement) {
        let params = design.params();
        announcement.target_eps1 = params.eps1;
        announcement.target_eps2 = params.eps2;
        announcement.state_radius = params.radius;
        announcement.d_max = params.d_max;
        announcement.prediction_horizon_s = params.prediction_horizon;
        announcement.formulas = match params.formulas {
            Formulas::Corrected => 0,
            Formulas::Literal => 1,
        };
    }
    /// `‖p‖`, the distance to Θ and the heading.
    fn progress_text(&self, design: &Unicycle, x: &State<3>) -> String {
        let radius = x[0].hypot(x[1]);
        let distance = (radius - design.params().eps1).max(0.0);
        format!(
            "‖p‖ = {radius:.4} m  dist Θ = {distance:.4} m  θ = {:+.4} rad",
            x[2]
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::system::resolve::{announcement, resolve_model};
    use shared::scenario::{ClockMode, Scenario};

    /// The generic announcement of the unicycle is the one the unicycle's
    /// own code built, byte for byte (the handshake did not change).
    #[test]
    fn the_generic_announcement_of_the_unicycle_is_its_own() {
        for scenario in [
            Scenario {
                run_id: "a".into(),
                ..Scenario::default()
            },
            Scenario {
                run_id: "b".into(),
                mode: ClockMode::Lockstep,
                x0: vec![0.3, -0.2, 2.5],
                delta: Some(0.015),
                formulas: Formulas::Literal,
                watchdog_timeout: Some(0.5),
                ..Scenario::default()
            },
        ] {
            let run = resolve_model(&UnicycleSystem, &scenario).unwrap();
            let generic = announcement(&UnicycleSystem, &scenario, &run);
            assert_eq!(generic, ScenarioAnnouncement::from_scenario(&scenario));
        }
    }

    #[test]
    fn unknown_model_params_are_refused_by_name() {
        let mut scenario = Scenario::default();
        scenario
            .model
            .params
            .insert("formulaz".into(), toml::Value::String("literal".into()));
        let error = resolve_model(&UnicycleSystem, &scenario).unwrap_err();
        assert_eq!(error.key, "model.params");
        assert!(error.to_string().contains("formulaz"), "{error}");
    }

    #[test]
    fn x0_is_checked_by_the_model() {
        let scenario = |x0: Vec<f64>| Scenario {
            x0,
            ..Scenario::default()
        };
        let short = resolve_model(&UnicycleSystem, &scenario(vec![0.1, 0.2])).unwrap_err();
        assert!(
            short.key == "x0" && short.reason.contains("expected 3"),
            "{short}"
        );
        let outside = resolve_model(&UnicycleSystem, &scenario(vec![2.0, 0.0, 0.0])).unwrap_err();
        assert!(
            outside.key == "x0" && outside.to_string().contains("outside X"),
            "{outside}"
        );
        let default = resolve_model(&UnicycleSystem, &Scenario::default()).unwrap();
        assert_eq!(default.x0.as_slice(), shared::scenario::DEMO_X0);
    }
}
