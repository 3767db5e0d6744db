//! The Foxglove 3D picture of a described model's run, from its
//! [`Drawing`]: what [`crate::scene`] draws for the unicycle, in general.
//!
//! * static, once per file, in the world frame: each of the drawing's
//!   shapes (a circle or a polyline as a line, points as small spheres),
//!   labelled with its id; plus a marker in the model's frame
//!   ([`STATE_FRAME`]), frame-locked so it moves with each transform (an
//!   arrow along the yaw if the frame has one, else a sphere);
//! * per state sample: the transform `world` → [`STATE_FRAME`] at the
//!   state components the drawing's [`FrameFromState`] names (`/tf`);
//! * per diagnostics sample: the predicted worst-case trajectory, its
//!   states mapped the same way (`/scene/prediction`).
//!
//! A model has no heading cone: `/scene/cone` is the unicycle's.

use crate::foxglove::{
    ArrowPrimitive, Color, FrameTransform, LinePrimitive, LineType, Pose, Quaternion, SceneEntity,
    SpherePrimitive, TextPrimitive, Time, Vector3,
};
use crate::scene::{prediction_update, write_entities, write_json, CIRCLE_VERTICES, RED};
use crate::topics::{STATE_FRAME, WORLD_FRAME};
use shared::contract::Diagnostics;
use shared::describe::{Drawing, FrameFromState, Rgba, Shape};

fn color(rgba: Rgba) -> Color {
    Color {
        r: rgba.r,
        g: rgba.g,
        b: rgba.b,
        a: rgba.a,
    }
}

/// One static shape, its points computed once.
#[derive(Debug, Clone)]
struct DrawnShape {
    id: String,
    points: Vec<Vector3>,
    line: Option<LineType>,
    color: Color,
}

/// Builds the scene messages of one described model.
#[derive(Debug, Clone)]
pub struct ModelScene {
    frame: FrameFromState,
    shapes: Vec<DrawnShape>,
    /// Half the side of the square that holds every static shape.
    extent: f64,
    prediction: Vec<Vector3>,
}

impl ModelScene {
    /// The scene of `drawing`; `max_prediction_points` sizes the
    /// predicted-trajectory buffer (longer predictions are cut).
    pub fn new(drawing: &Drawing, max_prediction_points: usize) -> Self {
        let shapes: Vec<DrawnShape> = drawing
            .static_shapes
            .iter()
            .map(|shape| {
                let planar = |points: &[[f64; 2]]| -> Vec<Vector3> {
                    points.iter().map(|&[x, y]| Vector3::planar(x, y)).collect()
                };
                let (points, line, rgba) = match &shape.shape {
                    Shape::Circle {
                        center,
                        radius,
                        color,
                    } => {
                        let points = (0..CIRCLE_VERTICES)
                            .map(|i| {
                                let angle =
                                    std::f64::consts::TAU * i as f64 / CIRCLE_VERTICES as f64;
                                Vector3::planar(
                                    center[0] + radius * angle.cos(),
                                    center[1] + radius * angle.sin(),
                                )
                            })
                            .collect();
                        (points, Some(LineType::Loop), *color)
                    }
                    Shape::Polyline { points, color } => {
                        (planar(points), Some(LineType::Strip), *color)
                    }
                    Shape::Points { points, color } => (planar(points), None, *color),
                };
                DrawnShape {
                    id: shape.id.to_string(),
                    points,
                    line,
                    color: color(rgba),
                }
            })
            .collect();
        let extent = shapes
            .iter()
            .flat_map(|s| s.points.iter())
            .map(|p| p.x.abs().max(p.y.abs()))
            .fold(0.0, f64::max);
        Self {
            frame: drawing.frame,
            shapes,
            extent,
            prediction: Vec::with_capacity(max_prediction_points),
        }
    }

    /// Half the side of the square around the origin that holds every
    /// static shape (0 if there is none): the layout sizes its grid by it.
    pub fn extent(&self) -> f64 {
        self.extent
    }

    /// `(x, y, yaw)` of the model's frame at `state` (absent axes: 0).
    pub fn pose(&self, state: &[f64]) -> (f64, f64, f64) {
        let at = |index: Option<usize>| index.and_then(|i| state.get(i)).copied().unwrap_or(0.0);
        (at(self.frame.x), at(self.frame.y), at(self.frame.yaw))
    }

    /// The static scene (`/scene/static`), stamped `time`.
    pub fn write_static(&self, time: Time, out: &mut Vec<u8>) -> serde_json::Result<()> {
        let lines: Vec<LinePrimitive> = self
            .shapes
            .iter()
            .filter_map(|shape| {
                Some(LinePrimitive {
                    line_type: shape.line?,
                    pose: Pose::IDENTITY,
                    thickness: 2.0,
                    scale_invariant: true,
                    points: &shape.points,
                    color: shape.color,
                    colors: &[],
                    indices: &[],
                })
            })
            .collect();
        let dot = (self.extent / 100.0).max(1e-3);
        let sphere = |position: Vector3, color| SpherePrimitive {
            pose: Pose {
                position,
                orientation: Quaternion::IDENTITY,
            },
            size: Vector3 {
                x: dot,
                y: dot,
                z: dot,
            },
            color,
        };
        let spheres: Vec<SpherePrimitive> = self
            .shapes
            .iter()
            .filter(|shape| shape.line.is_none())
            .flat_map(|shape| shape.points.iter().map(|&p| sphere(p, shape.color)))
            .collect();
        let texts: Vec<TextPrimitive> = self
            .shapes
            .iter()
            .filter_map(|shape| {
                let at = *shape.points.first()?;
                Some(TextPrimitive {
                    pose: Pose {
                        position: at,
                        orientation: Quaternion::IDENTITY,
                    },
                    billboard: true,
                    font_size: 12.0,
                    scale_invariant: true,
                    color: shape.color,
                    text: &shape.id,
                })
            })
            .collect();
        let size = (self.extent / 20.0).max(0.01);
        let arrows = [ArrowPrimitive {
            pose: Pose::IDENTITY,
            shaft_length: 2.0 * size,
            shaft_diameter: size / 3.0,
            head_length: size,
            head_diameter: 0.8 * size,
            color: RED,
        }];
        let markers = [SpherePrimitive {
            size: Vector3 {
                x: size,
                y: size,
                z: size,
            },
            ..sphere(Vector3::planar(0.0, 0.0), RED)
        }];
        let model_marker = if self.frame.yaw.is_some() {
            SceneEntity {
                arrows: &arrows,
                frame_locked: true,
                ..SceneEntity::empty(time, STATE_FRAME, "state")
            }
        } else {
            SceneEntity {
                spheres: &markers,
                frame_locked: true,
                ..SceneEntity::empty(time, STATE_FRAME, "state")
            }
        };
        let entities = [
            SceneEntity {
                lines: &lines,
                spheres: &spheres,
                texts: &texts,
                ..SceneEntity::empty(time, WORLD_FRAME, "sets")
            },
            model_marker,
        ];
        write_entities(&entities, out)
    }

    /// `world` → [`STATE_FRAME`] at `state` (`/tf`).
    pub fn write_transform(
        &self,
        time: Time,
        state: &[f64],
        out: &mut Vec<u8>,
    ) -> serde_json::Result<()> {
        let (x, y, yaw) = self.pose(state);
        write_json(
            &FrameTransform {
                timestamp: time,
                parent_frame_id: WORLD_FRAME,
                child_frame_id: STATE_FRAME,
                translation: Vector3::planar(x, y),
                rotation: Quaternion::from_yaw(yaw),
            },
            out,
        )
    }

    /// The predicted worst-case trajectory of `diagnostics` as a line
    /// (`/scene/prediction`); points beyond the buffer size are dropped.
    pub fn write_prediction(
        &mut self,
        time: Time,
        diagnostics: &Diagnostics,
        out: &mut Vec<u8>,
    ) -> serde_json::Result<()> {
        let capacity = self.prediction.capacity();
        self.prediction.clear();
        let frame = self.frame;
        let at = |state: &[f64], index: Option<usize>| {
            index
                .and_then(|i| state.get(i))
                .copied()
                .filter(|v| v.is_finite())
                .unwrap_or(0.0)
        };
        self.prediction.extend(
            (0..diagnostics.prediction_len as usize)
                .map_while(|i| diagnostics.predicted_state(i))
                .take(capacity)
                .map(|state| Vector3::planar(at(state, frame.x), at(state, frame.y))),
        );
        prediction_update(&self.prediction, time, out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use shared::describe::SceneShape;

    fn drawing() -> Drawing {
        let grey = Rgba {
            r: 0.5,
            g: 0.5,
            b: 0.5,
            a: 1.0,
        };
        Drawing {
            frame: FrameFromState {
                x: Some(1),
                y: None,
                yaw: None,
            },
            static_shapes: vec![
                SceneShape {
                    id: "X",
                    shape: Shape::Polyline {
                        points: vec![[-2.0, -1.0], [2.0, -1.0], [2.0, 1.0]],
                        color: grey,
                    },
                },
                SceneShape {
                    id: "Theta",
                    shape: Shape::Circle {
                        center: [1.0, 0.0],
                        radius: 0.5,
                        color: grey,
                    },
                },
                SceneShape {
                    id: "aims",
                    shape: Shape::Points {
                        points: vec![[0.0, 0.5], [0.0, -0.5]],
                        color: grey,
                    },
                },
            ],
            plots: Vec::new(),
        }
    }

    #[test]
    fn the_static_scene_draws_every_shape_of_the_drawing() {
        let scene = ModelScene::new(&drawing(), 4);
        assert_eq!(scene.extent(), 2.0);
        let mut out = Vec::new();
        scene.write_static(Time::ZERO, &mut out).expect("json");
        let json: serde_json::Value = serde_json::from_slice(&out).expect("json");
        let sets = &json["entities"][0];
        assert_eq!(sets["lines"].as_array().map(Vec::len), Some(2));
        assert_eq!(sets["lines"][0]["points"][2]["x"], 2.0);
        for point in sets["lines"][1]["points"].as_array().expect("circle") {
            let (x, y) = (point["x"].as_f64().unwrap(), point["y"].as_f64().unwrap());
            assert!(((x - 1.0).hypot(y) - 0.5).abs() < 1e-12);
        }
        assert_eq!(sets["spheres"].as_array().map(Vec::len), Some(2));
        assert_eq!(sets["texts"][1]["text"], "Theta");
        assert_eq!(json["entities"][1]["frame_id"], STATE_FRAME);
        assert_eq!(json["entities"][1]["frame_locked"], true);
    }

    #[test]
    fn the_frame_follows_the_state_components_the_drawing_names() {
        let mut scene = ModelScene::new(&drawing(), 2);
        assert_eq!(scene.pose(&[7.0, -3.0]), (-3.0, 0.0, 0.0));
        let mut out = Vec::new();
        scene
            .write_transform(Time::ZERO, &[7.0, -3.0], &mut out)
            .expect("json");
        let json: serde_json::Value = serde_json::from_slice(&out).expect("json");
        assert_eq!(json["translation"]["x"], -3.0);
        assert_eq!(json["child_frame_id"], STATE_FRAME);
        let mut diagnostics = Diagnostics::empty(0, 0.0);
        diagnostics.state_dim = 2;
        diagnostics.prediction_len = 3;
        for i in 0..3 {
            let at = i * shared::contract::STATE_CAPACITY;
            diagnostics.prediction[at..at + 2].copy_from_slice(&[0.0, i as f64]);
        }
        scene
            .write_prediction(Time::ZERO, &diagnostics, &mut out)
            .expect("json");
        let json: serde_json::Value = serde_json::from_slice(&out).expect("json");
        let points = json["entities"][0]["lines"][0]["points"]
            .as_array()
            .expect("points");
        assert_eq!(points.len(), 2, "cut at the buffer size");
        assert_eq!(points[1]["x"], 1.0);
    }
}
