//! How a system is described to the tools that never run it: the names and
//! units of its components and how a run of it is drawn.
//!
//! Plain data, no model code and no file format: the root crate's `System`
//! gives these, and the recorder turns them into its field names, JSON
//! Schemas, Foxglove scene and layout without knowing the solver (the crate
//! graph stays `minmax-mpc` → `recorder` → `shared`). Re-exported as
//! `minmax_mpc::system::{Component, Drawing, …}`.

/// One component of a state, control or disturbance vector.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Component {
    /// The field name in recordings, JSON and plots (`x`, `theta`, `u1`):
    /// an identifier, unique within its vector.
    pub name: &'static str,
    /// The unit (`m`, `rad`, `m/s`, `1` for dimensionless).
    pub unit: &'static str,
}

impl Component {
    /// A component named `name` in `unit`.
    pub const fn new(name: &'static str, unit: &'static str) -> Self {
        Self { name, unit }
    }
}

/// A colour, components in `[0, 1]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rgba {
    /// Red.
    pub r: f64,
    /// Green.
    pub g: f64,
    /// Blue.
    pub b: f64,
    /// Alpha.
    pub a: f64,
}

/// A shape of the static scene, in the world frame, metres (z = 0).
#[derive(Debug, Clone, PartialEq)]
pub enum Shape {
    /// A circle's outline.
    Circle {
        /// Centre `(x, y)`.
        center: [f64; 2],
        /// Radius.
        radius: f64,
        /// Colour.
        color: Rgba,
    },
    /// A polyline (closed: first point repeated at the end by the caller).
    Polyline {
        /// The points `(x, y)`.
        points: Vec<[f64; 2]>,
        /// Colour.
        color: Rgba,
    },
    /// Single points (small spheres).
    Points {
        /// The points `(x, y)`.
        points: Vec<[f64; 2]>,
        /// Colour.
        color: Rgba,
    },
}

/// A labelled static shape (an entity of `/scene/static`).
#[derive(Debug, Clone, PartialEq)]
pub struct SceneShape {
    /// Entity id (`X`, `Theta`, `S`).
    pub id: &'static str,
    /// The shape.
    pub shape: Shape,
}

/// Where the configuration frame is, as a function of the state: which
/// state component is the frame's x, y and yaw (absent: 0). The recorder
/// publishes it as `/tf` (`world` → the model's frame).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FrameFromState {
    /// Index of the state component drawn as the frame's x, metres.
    pub x: Option<usize>,
    /// Index of the component drawn as y.
    pub y: Option<usize>,
    /// Index of the component drawn as the yaw, radians.
    pub yaw: Option<usize>,
}

/// How a model is drawn: plain data, so the recorder needs no model code.
#[derive(Debug, Clone, PartialEq)]
pub struct Drawing {
    /// The configuration as a frame.
    pub frame: FrameFromState,
    /// The sets that can be drawn (X, Θ, S), published once.
    pub static_shapes: Vec<SceneShape>,
    /// The message paths of the model's own plots (`/plant/state.x`), one
    /// Plot panel per inner vector. The generated layout
    /// (`recorder layout`) adds the panels every model has after them: the
    /// value `V`, the solve time and the offsets of `Λ`.
    pub plots: Vec<Vec<String>>,
}
