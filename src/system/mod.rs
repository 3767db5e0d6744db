//! One description of a system: everything the processes and tools need to
//! know about a model.
//!
//! A [`System`] names a model, gives the names and units of its state,
//! control and disturbance components, builds its design (a
//! [`SolverModel`]: U, D, X, L, the step, Θ, S, W, σ_aux, δ, N_p and the
//! optional fast path of the solver's kernel) from a TOML parameter table,
//! and says where runs start (default x0, the X0 grid) and how a run is
//! drawn ([`Drawing`], plain data: the recorder never sees the solver).
//!
//! The dimensions are const generics, so everything downstream of the
//! process boundary is monomorphised per model: the solver's hot loop, the
//! controller's answer path and the simulator's step never go through a
//! virtual call. The type is erased exactly once, at the process boundary:
//! a [`Registry`] maps a model name to a [`RegisteredSystem`], whose
//! methods run one role or tool (controller, plant, sim, …) for that model.
//!
//! The `minmax-mpc` binary uses [`Registry::builtin`] (the unicycle of
//! Section VI). A crate with its own system calls [`crate::main_with`] with
//! a registry that holds it and gets the whole CLI, including the three
//! processes (the launcher restarts the same executable in each role).
//!
//! ```
//! use minmax_mpc::system::Registry;
//! let registry = Registry::builtin();
//! assert_eq!(registry.default_model().unwrap().name(), "unicycle");
//! assert!(registry.get("no-such-model").is_err());
//! ```

pub mod registry;
pub mod unicycle;

pub use registry::{ModelChoiceError, RegisteredSystem, Registry};

use controller::solver::SolverModel;
use serde::de::DeserializeOwned;
use serde::Serialize;
use shared::model::State;
use thiserror::Error;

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
    /// The message paths of the layout's plots (`/plant/state.x`), one
    /// panel per inner vector.
    pub plots: Vec<Vec<String>>,
}

/// A model parameter (or a scenario value the model checks) is out of
/// range. Names the key and the value.
#[derive(Debug, Clone, PartialEq, Error)]
#[error("{key} = {value}: {reason}")]
pub struct ParamInvalid {
    /// The key as written in the scenario (`model.params.d_max`, `delta`, `x0`).
    pub key: String,
    /// The value as given.
    pub value: String,
    /// Why it is rejected.
    pub reason: String,
}

/// One system: a model with its design, parameters, start states and
/// drawing. `N`, `M`, `P` are the state, control and disturbance
/// dimensions.
///
/// Implement it on a unit struct and register it
/// ([`Registry::register`]); see `docs/your-own-system.md`.
pub trait System<const N: usize, const M: usize, const P: usize>: Send + Sync + 'static {
    /// The design the solver, the controller and the simulator run: the
    /// model (1) with its bang–bang design parameters, and optionally the
    /// solver's fast path (an empty `impl SolverModel` gets the generic one).
    type Design: SolverModel<N, M, P> + Clone + Send + Sync + std::fmt::Debug + 'static;
    /// The parameters, read from the scenario's `[model.params]` table
    /// (unknown keys are errors; absent keys take `Default`).
    type Params: Serialize + DeserializeOwned + Default + Clone + std::fmt::Debug;

    /// The model's name: `model = "NAME"` in scenarios, `--model NAME`.
    fn name(&self) -> &'static str;
    /// A one-line description (shown by `--model help`).
    fn summary(&self) -> &'static str;
    /// Names and units of the state components, in order.
    fn state_components(&self) -> [Component; N];
    /// Names and units of the control components.
    fn control_components(&self) -> [Component; M];
    /// Names and units of the disturbance components.
    fn disturbance_components(&self) -> [Component; P];
    /// Validates `params` (and the scenario's `delta` override, if any) and
    /// builds the design. The error names the key and the value.
    fn design(
        &self,
        params: &Self::Params,
        delta_s: Option<f64>,
    ) -> Result<Self::Design, ParamInvalid>;
    /// The initial state of a run that gives none.
    fn default_x0(&self, design: &Self::Design) -> State<N>;
    /// A grid over X0, the set of initial states the design is claimed for
    /// (the acceptance tests and experiments run from it).
    fn x0_grid(&self, design: &Self::Design) -> Vec<State<N>>;
    /// Why `x0` is not an admissible initial state (outside X0), if it is not.
    fn check_x0(&self, design: &Self::Design, x0: &State<N>) -> Result<(), String>;
    /// How runs are drawn.
    fn drawing(&self, design: &Self::Design) -> Drawing;
    /// The disturbance a run uses when the scenario gives none
    /// (`none`, `const:D`, `random:SEED`).
    fn default_disturbance(&self) -> &'static str {
        "none"
    }
}
