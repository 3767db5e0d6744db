//! The Foxglove 3D picture of a run: what the paper's Section VI draws.
//!
//! * static, once per file, in the world frame: the state-constraint disk
//!   `X` (radius `R`), the position part of the target set `Θ` (radius `ε1`;
//!   its heading bound `ε2` is in the label), and the four aim points
//!   `(±ε0, 0)`, `(0, ±ε0)` of `φ1`, `φ2`; plus a heading arrow in the robot
//!   frame, frame-locked so it moves with each transform;
//! * per state sample: the transform `world_from_robot` and the heading
//!   cone `S` at the robot's position, drawn as the two rays at `φ_m` and
//!   `φ_M` ([`HeadingCone::at`]);
//! * per diagnostics sample: the predicted worst-case trajectory as a line.
//!
//! A [`SceneBuilder`] owns every point buffer, sized once, so per-sample
//! messages serialise without allocating (the output `Vec` is the caller's
//! and is reused).

use crate::foxglove::{
    ArrowPrimitive, Color, FrameTransform, LinePrimitive, LineType, Pose, Quaternion, SceneEntity,
    SceneUpdate, SpherePrimitive, TextPrimitive, Time, Vector3,
};
use crate::topics::{ROBOT_FRAME, WORLD_FRAME};
use shared::unicycle::geometry::{planar_radius, HeadingCone};
use shared::unicycle::UnicycleParams;

/// Vertices of each drawn circle.
pub const CIRCLE_VERTICES: usize = 128;

const GREY: Color = Color {
    r: 0.6,
    g: 0.6,
    b: 0.6,
    a: 1.0,
};
const GREEN: Color = Color {
    r: 0.1,
    g: 0.8,
    b: 0.2,
    a: 1.0,
};
const BLUE: Color = Color {
    r: 0.2,
    g: 0.4,
    b: 1.0,
    a: 1.0,
};
const ORANGE: Color = Color {
    r: 1.0,
    g: 0.6,
    b: 0.1,
    a: 0.9,
};
/// The colour of the predicted trajectory and of a model's marker.
pub(crate) const RED: Color = Color {
    r: 0.9,
    g: 0.1,
    b: 0.1,
    a: 1.0,
};

/// Builds the scene messages for one run's parameters.
#[derive(Debug, Clone)]
pub struct SceneBuilder {
    params: UnicycleParams,
    constraint_circle: Vec<Vector3>,
    target_circle: Vec<Vector3>,
    cone_rays: [Vector3; 4],
    prediction: Vec<Vector3>,
    labels: [String; 2],
}

impl SceneBuilder {
    /// A builder for `params`; `max_prediction_points` sizes the
    /// predicted-trajectory buffer (longer predictions are cut).
    pub fn new(params: UnicycleParams, max_prediction_points: usize) -> Self {
        let circle = |radius: f64| {
            (0..CIRCLE_VERTICES)
                .map(|i| {
                    let angle = std::f64::consts::TAU * i as f64 / CIRCLE_VERTICES as f64;
                    Vector3::planar(radius * angle.cos(), radius * angle.sin())
                })
                .collect()
        };
        Self {
            constraint_circle: circle(params.radius),
            target_circle: circle(params.eps1),
            cone_rays: [Vector3::default(); 4],
            prediction: Vec::with_capacity(max_prediction_points),
            labels: [
                format!("X: |(x, y)| <= R = {}", params.radius),
                format!("Θ: |(x, y)| <= {}, |θ| <= {}", params.eps1, params.eps2),
            ],
            params,
        }
    }

    /// The static scene (`/scene/static`), stamped `time`.
    pub fn write_static(&self, time: Time, out: &mut Vec<u8>) -> serde_json::Result<()> {
        let p = &self.params;
        let line = |points, color| LinePrimitive {
            line_type: LineType::Loop,
            pose: Pose::IDENTITY,
            thickness: 2.0,
            scale_invariant: true,
            points,
            color,
            colors: &[],
            indices: &[],
        };
        let lines = [
            line(&self.constraint_circle, GREY),
            line(&self.target_circle, GREEN),
        ];
        let aim = |x, y| SpherePrimitive {
            pose: Pose {
                position: Vector3::planar(x, y),
                orientation: Quaternion::IDENTITY,
            },
            size: Vector3 {
                x: 0.01,
                y: 0.01,
                z: 0.01,
            },
            color: BLUE,
        };
        let spheres = [
            aim(p.eps0, 0.0),
            aim(-p.eps0, 0.0),
            aim(0.0, p.eps0),
            aim(0.0, -p.eps0),
        ];
        let label = |x: f64, y: f64, text, color| TextPrimitive {
            pose: Pose {
                position: Vector3::planar(x, y),
                orientation: Quaternion::IDENTITY,
            },
            billboard: true,
            font_size: 12.0,
            scale_invariant: true,
            color,
            text,
        };
        let texts = [
            label(0.0, p.radius, self.labels[0].as_str(), GREY),
            label(0.0, -p.eps1, self.labels[1].as_str(), GREEN),
        ];
        let arrows = [ArrowPrimitive {
            pose: Pose::IDENTITY,
            shaft_length: 0.06,
            shaft_diameter: 0.01,
            head_length: 0.03,
            head_diameter: 0.025,
            color: RED,
        }];
        let entities = [
            SceneEntity {
                lines: &lines,
                spheres: &spheres,
                texts: &texts,
                ..SceneEntity::empty(time, WORLD_FRAME, "sets")
            },
            SceneEntity {
                arrows: &arrows,
                frame_locked: true,
                ..SceneEntity::empty(time, ROBOT_FRAME, "robot")
            },
        ];
        write_entities(&entities, out)
    }

    /// `world_from_robot` at `(x, y, θ)` (`/tf`).
    pub fn write_transform(
        &self,
        time: Time,
        x: f64,
        y: f64,
        theta: f64,
        out: &mut Vec<u8>,
    ) -> serde_json::Result<()> {
        write_json(
            &FrameTransform {
                timestamp: time,
                parent_frame_id: WORLD_FRAME,
                child_frame_id: ROBOT_FRAME,
                translation: Vector3::planar(x, y),
                rotation: Quaternion::from_yaw(theta),
            },
            out,
        )
    }

    /// The heading cone `S` at `(x, y)` (`/scene/cone`): rays at `φ_m` and
    /// `φ_M`, each as long as the distance to the origin (so they end near
    /// the aim points).
    pub fn write_cone(
        &mut self,
        time: Time,
        x: f64,
        y: f64,
        out: &mut Vec<u8>,
    ) -> serde_json::Result<()> {
        let cone = HeadingCone::at(&self.params, x, y);
        let length = planar_radius(x, y).max(self.params.eps1);
        let origin = Vector3::planar(x, y);
        let tip = |angle: f64| Vector3::planar(x + length * angle.cos(), y + length * angle.sin());
        self.cone_rays = [origin, tip(cone.phi_min), origin, tip(cone.phi_max)];
        let lines = [LinePrimitive {
            line_type: LineType::List,
            pose: Pose::IDENTITY,
            thickness: 1.5,
            scale_invariant: true,
            points: &self.cone_rays,
            color: ORANGE,
            colors: &[],
            indices: &[],
        }];
        let entities = [SceneEntity {
            lines: &lines,
            ..SceneEntity::empty(time, WORLD_FRAME, "cone")
        }];
        write_entities(&entities, out)
    }

    /// The predicted worst-case trajectory through `points` (world-frame
    /// `(x, y)`) as a line (`/scene/prediction`). Points beyond the buffer
    /// size given to [`SceneBuilder::new`] are dropped.
    pub fn write_prediction(
        &mut self,
        time: Time,
        points: impl IntoIterator<Item = (f64, f64)>,
        out: &mut Vec<u8>,
    ) -> serde_json::Result<()> {
        let capacity = self.prediction.capacity();
        self.prediction.clear();
        self.prediction.extend(
            points
                .into_iter()
                .take(capacity)
                .map(|(x, y)| Vector3::planar(x, y)),
        );
        prediction_update(&self.prediction, time, out)
    }
}

/// Serialises the predicted worst-case trajectory through `points` (world
/// frame) as the red line of `/scene/prediction` into `out`: the one
/// message the unicycle's [`SceneBuilder`] and a described model's
/// [`crate::model_scene::ModelScene`] both write, so the two pictures
/// draw it alike.
pub fn prediction_update(
    points: &[Vector3],
    time: Time,
    out: &mut Vec<u8>,
) -> serde_json::Result<()> {
    let lines = [LinePrimitive {
        line_type: LineType::Strip,
        pose: Pose::IDENTITY,
        thickness: 2.0,
        scale_invariant: true,
        points,
        color: RED,
        colors: &[],
        indices: &[],
    }];
    let entities = [SceneEntity {
        lines: &lines,
        ..SceneEntity::empty(time, WORLD_FRAME, "worst_case_prediction")
    }];
    write_entities(&entities, out)
}

/// Serialises a scene update that adds (or replaces) `entities` and
/// deletes nothing into `out`: every scene message the recorder writes.
pub fn write_entities(entities: &[SceneEntity<'_>], out: &mut Vec<u8>) -> serde_json::Result<()> {
    write_json(
        &SceneUpdate {
            deletions: &[],
            entities,
        },
        out,
    )
}

/// Serialises `value` into `out`, replacing its contents.
pub fn write_json(value: &impl serde::Serialize, out: &mut Vec<u8>) -> serde_json::Result<()> {
    out.clear();
    serde_json::to_writer(&mut *out, value)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn json(out: &[u8]) -> serde_json::Value {
        serde_json::from_slice(out).expect("valid json")
    }

    #[test]
    fn static_scene_draws_both_circles_at_their_radii() {
        let params = UnicycleParams::default();
        let builder = SceneBuilder::new(params, 8);
        let mut out = Vec::new();
        builder.write_static(Time::ZERO, &mut out).expect("json");
        let scene = json(&out);
        let lines = &scene["entities"][0]["lines"];
        for (line, radius) in [(0, params.radius), (1, params.eps1)] {
            for point in lines[line]["points"].as_array().expect("points") {
                let r = point["x"]
                    .as_f64()
                    .expect("x")
                    .hypot(point["y"].as_f64().expect("y"));
                assert!((r - radius).abs() < 1e-12);
            }
        }
        assert_eq!(
            scene["entities"][0]["spheres"].as_array().map(Vec::len),
            Some(4)
        );
        assert_eq!(scene["entities"][1]["frame_id"], ROBOT_FRAME);
    }

    #[test]
    fn cone_rays_point_along_phi_min_and_phi_max() {
        let params = UnicycleParams::default();
        let mut builder = SceneBuilder::new(params, 8);
        let mut out = Vec::new();
        let (x, y) = (-0.6, 0.5);
        builder
            .write_cone(Time::ZERO, x, y, &mut out)
            .expect("json");
        let cone = HeadingCone::at(&params, x, y);
        let points = &json(&out)["entities"][0]["lines"][0]["points"];
        for (tip, angle) in [(1, cone.phi_min), (3, cone.phi_max)] {
            let dx = points[tip]["x"].as_f64().expect("x") - x;
            let dy = points[tip]["y"].as_f64().expect("y") - y;
            let drawn = dy.atan2(dx);
            assert!(shared::angle::wrap_to_pi(drawn - angle).abs() < 1e-12);
        }
    }

    #[test]
    fn prediction_is_cut_at_the_buffer_size_without_growing_it() {
        let mut builder = SceneBuilder::new(UnicycleParams::default(), 3);
        let mut out = Vec::new();
        let points = (0..10).map(|i| (i as f64, 0.0));
        builder
            .write_prediction(Time::ZERO, points, &mut out)
            .expect("json");
        let line = &json(&out)["entities"][0]["lines"][0];
        assert_eq!(line["points"].as_array().map(Vec::len), Some(3));
        assert_eq!(builder.prediction.capacity(), 3);
    }
}
