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

pub mod drawing;
pub mod params;
pub mod recording;
pub mod registry;
pub mod resolve;
pub mod unicycle;

pub use drawing::{default_drawing, default_plots};
pub use params::{require, require_positive, ParamChecks};
pub use registry::{ModelChoiceError, RegisteredSystem, Registry};
pub use resolve::{design_from_toml, resolve_model, ModelRun};
pub use shared::box_set::BoxSet;

use controller::solver::SolverModel;
use serde::de::DeserializeOwned;
use serde::Serialize;
use shared::contract::ScenarioAnnouncement;
use shared::model::State;
use thiserror::Error;

pub use shared::describe::{Component, Drawing, FrameFromState, Rgba, SceneShape, Shape};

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
    /// A one-line description (shown by `--model help`). The default: the
    /// name.
    fn summary(&self) -> &'static str {
        self.name()
    }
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
    /// The largest `N_c` this model accepts (checked with the scenario,
    /// `nc` names it). Default: [`resolve::nc_limit`], the solver's limit
    /// or what fits `Λ` into the controller's diagnostics, whichever is
    /// smaller; override it only to go lower (values above the default are
    /// capped to it).
    fn max_control_steps(&self) -> usize {
        resolve::nc_limit::<N, M>()
    }
    /// `X`, where it is a box (the default [`System::drawing`] draws it).
    /// The default: `None`, not a box.
    fn state_box(&self, _design: &Self::Design) -> Option<BoxSet<N>> {
        None
    }
    /// `Θ`, where it is a box (the default [`System::drawing`] draws it).
    /// The default: `None`, not a box.
    fn target_box(&self, _design: &Self::Design) -> Option<BoxSet<N>> {
        None
    }
    /// How runs are drawn. The default ([`default_drawing`]): the frame at
    /// the first two state components (the worst-case prediction is drawn
    /// the same way), `X` and `Θ` where [`System::state_box`] and
    /// [`System::target_box`] give boxes, and one plot of the states and
    /// one of the controls with the disturbances ([`default_plots`]).
    fn drawing(&self, design: &Self::Design) -> Drawing {
        default_drawing(self, design)
    }
    /// The disturbance a run uses when the scenario gives none
    /// (`none`, `const:D`, `random:SEED`).
    fn default_disturbance(&self) -> &'static str {
        "none"
    }
    /// Fills in the model's own fields of the run's announcement (the
    /// handshake a plant reads, `docs/plant-contract.md`). The default
    /// leaves the unicycle's Θ/X fields NaN: a plant of another model
    /// evaluates Θ and X with its own copy of the model the announcement
    /// names.
    fn announce(&self, _design: &Self::Design, _announcement: &mut ScenarioAnnouncement) {}
    /// The state part of `run`'s progress line. Default: `name = value`
    /// for every state component.
    fn progress_text(&self, _design: &Self::Design, x: &State<N>) -> String {
        self.state_components()
            .iter()
            .zip(x.iter())
            .map(|(component, value)| {
                format!("{} = {value:+.4} {}", component.name, component.unit)
            })
            .collect::<Vec<_>>()
            .join("  ")
    }
}
