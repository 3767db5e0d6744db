//! Foxglove's well-known message types, as JSON.
//!
//! Field names, nesting and enum values follow the published JSON Schemas
//! vendored in `recorder/schemas/foxglove/` (from `@foxglove/schemas` 2.1.0);
//! a test validates what these types serialise to against those schemas. In
//! Foxglove's JSON encoding times are `{ "sec", "nsec" }` objects and enums
//! are their integer values; every array the schema lists as required is
//! written, empty if unused.
//!
//! The types borrow their strings and arrays, so building a message on the
//! hot path allocates nothing: callers keep the point buffers.

use serde::Serialize;

/// `time` / `duration`: seconds and nanoseconds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
pub struct Time {
    /// Whole seconds.
    pub sec: u32,
    /// Nanoseconds, `0..1e9`.
    pub nsec: u32,
}

impl Time {
    /// From nanoseconds (saturating at `u32::MAX` seconds, year 2106).
    pub fn from_ns(ns: u64) -> Self {
        let sec = (ns / 1_000_000_000).min(u64::from(u32::MAX)) as u32;
        Self {
            sec,
            nsec: (ns % 1_000_000_000) as u32,
        }
    }

    /// Zero: for a `lifetime`, "forever".
    pub const ZERO: Time = Time { sec: 0, nsec: 0 };
}

/// `foxglove.Vector3` / `foxglove.Point3`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct Vector3 {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
}

impl Vector3 {
    /// A point in the `z = 0` plane.
    pub const fn planar(x: f64, y: f64) -> Self {
        Self { x, y, z: 0.0 }
    }
}

/// `foxglove.Quaternion`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Quaternion {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
    /// w.
    pub w: f64,
}

impl Quaternion {
    /// No rotation.
    pub const IDENTITY: Quaternion = Quaternion {
        x: 0.0,
        y: 0.0,
        z: 0.0,
        w: 1.0,
    };

    /// Rotation by `yaw_rad` about +z.
    pub fn from_yaw(yaw_rad: f64) -> Self {
        let (sin, cos) = (0.5 * yaw_rad).sin_cos();
        Self {
            x: 0.0,
            y: 0.0,
            z: sin,
            w: cos,
        }
    }
}

/// `foxglove.Pose`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Pose {
    /// Position.
    pub position: Vector3,
    /// Orientation.
    pub orientation: Quaternion,
}

impl Pose {
    /// The frame's own origin.
    pub const IDENTITY: Pose = Pose {
        position: Vector3::planar(0.0, 0.0),
        orientation: Quaternion::IDENTITY,
    };
}

/// `foxglove.Color`, components in `[0, 1]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Color {
    /// Red.
    pub r: f64,
    /// Green.
    pub g: f64,
    /// Blue.
    pub b: f64,
    /// Alpha (opacity).
    pub a: f64,
}

/// `foxglove.FrameTransform`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FrameTransform<'a> {
    /// Time of the transform.
    pub timestamp: Time,
    /// Parent frame.
    pub parent_frame_id: &'a str,
    /// Child frame.
    pub child_frame_id: &'a str,
    /// Child origin in the parent frame.
    pub translation: Vector3,
    /// Child orientation in the parent frame.
    pub rotation: Quaternion,
}

/// `foxglove.LogLevel`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LogLevel {
    /// Informational (start, stop, late join).
    Info = 2,
    /// Something worth a look (deadline miss, rejected sample).
    Warning = 3,
    /// A failure (watchdog, write error).
    Error = 4,
}

impl Serialize for LogLevel {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.serialize_u8(*self as u8)
    }
}

/// `foxglove.Log`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Log<'a> {
    /// When it happened.
    pub timestamp: Time,
    /// Severity.
    pub level: LogLevel,
    /// The text.
    pub message: &'a str,
    /// Process that reported it (`plant`, `controller`, `recorder`).
    pub name: &'a str,
    /// Source file (empty: not tracked).
    pub file: &'a str,
    /// Source line (0: not tracked).
    pub line: u32,
}

/// `foxglove.LineType`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LineType {
    /// Connected segments 0-1, 1-2, ….
    Strip = 0,
    /// Closed polygon.
    Loop = 1,
    /// Separate segments 0-1, 2-3, ….
    List = 2,
}

impl Serialize for LineType {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.serialize_u8(*self as u8)
    }
}

/// `foxglove.LinePrimitive`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct LinePrimitive<'a> {
    /// How `points` are joined.
    #[serde(rename = "type")]
    pub line_type: LineType,
    /// Origin of the points.
    pub pose: Pose,
    /// Thickness, metres (or pixels if `scale_invariant`).
    pub thickness: f64,
    /// Thickness in pixels instead of metres.
    pub scale_invariant: bool,
    /// The vertices.
    pub points: &'a [Vector3],
    /// Colour of the whole line.
    pub color: Color,
    /// Per-vertex colours (empty: use `color`).
    pub colors: &'a [Color],
    /// Vertex indices (empty: no indexing).
    pub indices: &'a [u32],
}

/// `foxglove.SpherePrimitive`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SpherePrimitive {
    /// Centre.
    pub pose: Pose,
    /// Diameters along each axis, metres.
    pub size: Vector3,
    /// Colour.
    pub color: Color,
}

/// `foxglove.ArrowPrimitive`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ArrowPrimitive {
    /// Tail position; identity orientation points along +x.
    pub pose: Pose,
    /// Shaft length, metres.
    pub shaft_length: f64,
    /// Shaft diameter, metres.
    pub shaft_diameter: f64,
    /// Head length, metres.
    pub head_length: f64,
    /// Head diameter, metres.
    pub head_diameter: f64,
    /// Colour.
    pub color: Color,
}

/// `foxglove.TextPrimitive`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TextPrimitive<'a> {
    /// Anchor.
    pub pose: Pose,
    /// Always face the camera.
    pub billboard: bool,
    /// Font size (pixels if `scale_invariant`).
    pub font_size: f64,
    /// Size in pixels instead of metres.
    pub scale_invariant: bool,
    /// Colour.
    pub color: Color,
    /// The text.
    pub text: &'a str,
}

/// Placeholder element type of the primitive arrays the recorder never
/// fills (cubes, cylinders, triangles, models, metadata): Foxglove's schema
/// requires the arrays, so they are written empty.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Unused {}

/// `foxglove.SceneEntity`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SceneEntity<'a> {
    /// Time of the entity.
    pub timestamp: Time,
    /// Frame the primitives are expressed in.
    pub frame_id: &'a str,
    /// Id; a later entity with the same id on the same topic replaces it.
    pub id: &'a str,
    /// How long it stays visible ([`Time::ZERO`]: until replaced).
    pub lifetime: Time,
    /// Follow `frame_id` as it moves (`true`) or stay put in the fixed frame.
    pub frame_locked: bool,
    /// Key/value metadata (unused).
    pub metadata: &'a [Unused],
    /// Arrows.
    pub arrows: &'a [ArrowPrimitive],
    /// Cubes (unused).
    pub cubes: &'a [Unused],
    /// Spheres.
    pub spheres: &'a [SpherePrimitive],
    /// Cylinders (unused).
    pub cylinders: &'a [Unused],
    /// Lines.
    pub lines: &'a [LinePrimitive<'a>],
    /// Triangle lists (unused).
    pub triangles: &'a [Unused],
    /// Texts.
    pub texts: &'a [TextPrimitive<'a>],
    /// Models (unused).
    pub models: &'a [Unused],
}

impl<'a> SceneEntity<'a> {
    /// An entity with no primitives; fill in the arrays you need with
    /// struct-update syntax.
    pub const fn empty(timestamp: Time, frame_id: &'a str, id: &'a str) -> Self {
        Self {
            timestamp,
            frame_id,
            id,
            lifetime: Time::ZERO,
            frame_locked: false,
            metadata: &[],
            arrows: &[],
            cubes: &[],
            spheres: &[],
            cylinders: &[],
            lines: &[],
            triangles: &[],
            texts: &[],
            models: &[],
        }
    }
}

/// `foxglove.SceneEntityDeletion` (unused: entities are replaced by id).
pub type SceneEntityDeletion = Unused;

/// `foxglove.SceneUpdate`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SceneUpdate<'a> {
    /// Deletions (always empty).
    pub deletions: &'a [SceneEntityDeletion],
    /// Entities added or replaced.
    pub entities: &'a [SceneEntity<'a>],
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn time_splits_nanoseconds() {
        assert_eq!(Time::from_ns(3_000_000_007), Time { sec: 3, nsec: 7 });
    }

    #[test]
    fn yaw_quaternion_is_unit_and_rotates_about_z() {
        let q = Quaternion::from_yaw(std::f64::consts::FRAC_PI_2);
        assert!((q.z * q.z + q.w * q.w - 1.0).abs() < 1e-15);
        // cos(yaw) = w² − z², sin(yaw) = 2wz.
        assert!((q.w * q.w - q.z * q.z).abs() < 1e-15);
        assert!((2.0 * q.w * q.z - 1.0).abs() < 1e-15);
    }

    #[test]
    fn enums_serialise_as_their_integer_values() {
        let text = serde_json::to_string(&(LogLevel::Warning, LineType::List)).expect("json");
        assert_eq!(text, "[3,2]");
    }
}
