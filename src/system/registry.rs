//! The registry: model names to systems, and the one place where a
//! system's type is erased.
//!
//! Each [`RegisteredSystem`] runs a whole role or tool (one call per
//! process), so the dynamic dispatch happens once per process and every
//! loop inside it is monomorphised for the model's dimensions.

use super::{Component, System};
use crate::roles::Role;
use std::process::ExitCode;
use thiserror::Error;

/// A system behind the process boundary: what the CLI needs to run any
/// role for it without knowing its type.
pub trait RegisteredSystem: Send + Sync {
    /// The model's name.
    fn name(&self) -> &'static str;
    /// One line about it.
    fn summary(&self) -> &'static str;
    /// `(n, m, p)`: state, control and disturbance dimensions.
    fn dims(&self) -> (usize, usize, usize);
    /// Names and units of the state components.
    fn state_components(&self) -> Vec<Component>;
    /// Names and units of the control components.
    fn control_components(&self) -> Vec<Component>;
    /// Names and units of the disturbance components.
    fn disturbance_components(&self) -> Vec<Component>;
    /// Runs one role or tool for this model.
    fn run(&self, role: Role) -> anyhow::Result<ExitCode>;
}

/// A [`System`] with its dimensions, erased.
struct Erased<S, const N: usize, const M: usize, const P: usize>(S);

impl<S, const N: usize, const M: usize, const P: usize> RegisteredSystem for Erased<S, N, M, P>
where
    S: System<N, M, P>,
{
    fn name(&self) -> &'static str {
        self.0.name()
    }
    fn summary(&self) -> &'static str {
        self.0.summary()
    }
    fn dims(&self) -> (usize, usize, usize) {
        (N, M, P)
    }
    fn state_components(&self) -> Vec<Component> {
        self.0.state_components().to_vec()
    }
    fn control_components(&self) -> Vec<Component> {
        self.0.control_components().to_vec()
    }
    fn disturbance_components(&self) -> Vec<Component> {
        self.0.disturbance_components().to_vec()
    }
    fn run(&self, role: Role) -> anyhow::Result<ExitCode> {
        crate::roles::run_generic::<S, N, M, P>(&self.0, role)
    }
}

/// No system of that name is registered.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum ModelChoiceError {
    /// `model = NAME` / `--model NAME` names no registered system.
    #[error("model '{name}': no such model (this binary has: {known})")]
    Unknown {
        /// The name asked for.
        name: String,
        /// The registered names, comma-separated.
        known: String,
    },
    /// The registry is empty.
    #[error("no model is registered")]
    Empty,
    /// Two systems with one name.
    #[error("model '{0}' is registered twice")]
    Duplicate(String),
}

/// Model names to systems. The first registered system is the default
/// (used when neither the scenario nor the command line names one).
#[derive(Default)]
pub struct Registry {
    systems: Vec<Box<dyn RegisteredSystem>>,
}

impl std::fmt::Debug for Registry {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_list()
            .entries(self.systems.iter().map(|s| s.name()))
            .finish()
    }
}

impl Registry {
    /// An empty registry.
    pub fn new() -> Self {
        Self::default()
    }

    /// The systems of the `minmax-mpc` binary: the unicycle of Section VI.
    pub fn builtin() -> Self {
        Self::new().with_builtin_unicycle()
    }

    /// Adds the unicycle of Section VI.
    pub fn with_builtin_unicycle(self) -> Self {
        self.register(super::unicycle::UnicycleSystem)
    }

    /// Adds `system` (its dimensions are inferred from its `System` impl).
    ///
    /// # Panics
    /// If a system of the same name is already registered (a programming
    /// error in the binary that builds the registry).
    pub fn register<S, const N: usize, const M: usize, const P: usize>(mut self, system: S) -> Self
    where
        S: System<N, M, P>,
    {
        let name = system.name();
        assert!(
            self.get(name).is_err(),
            "{}",
            ModelChoiceError::Duplicate(name.to_string())
        );
        self.systems.push(Box::new(Erased::<S, N, M, P>(system)));
        self
    }

    /// The names, in registration order.
    pub fn names(&self) -> Vec<&'static str> {
        self.systems.iter().map(|s| s.name()).collect()
    }

    /// The system called `name`.
    pub fn get(&self, name: &str) -> Result<&dyn RegisteredSystem, ModelChoiceError> {
        self.systems
            .iter()
            .find(|s| s.name() == name)
            .map(|s| s.as_ref())
            .ok_or_else(|| ModelChoiceError::Unknown {
                name: name.to_string(),
                known: self.names().join(", "),
            })
    }

    /// The default system (the first registered).
    pub fn default_model(&self) -> Result<&dyn RegisteredSystem, ModelChoiceError> {
        self.systems
            .first()
            .map(|s| s.as_ref())
            .ok_or(ModelChoiceError::Empty)
    }

    /// `name` if given, else the default.
    pub fn choose(&self, name: Option<&str>) -> Result<&dyn RegisteredSystem, ModelChoiceError> {
        match name {
            Some(name) => self.get(name),
            None => self.default_model(),
        }
    }
}
