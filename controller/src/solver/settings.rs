//! Solver settings: the control horizon and how the maximiser's scenario set
//! is built (the *adversary*), with named presets and validation.
//!
//! The scenario set is what turns "max over measurable `d`" into a finite
//! problem (see `docs/solver.md`): `d` is piecewise constant on the `δ` grid;
//! on each of the first `N_c` intervals it branches over
//! [`SolverSettings::branch_levels`]; on the tail (`k_aux`) it follows every
//! signal made of [`SolverSettings::tail_blocks`] equal blocks, each block at
//! one of [`SolverSettings::tail_levels`]; optionally a coordinate-ascent
//! local search ([`SolverSettings::local_search_segments`]) then tries to
//! make the worst tail signal of each leaf worse.

use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Largest `N_c` the solver accepts (defined in `shared`, where the
/// scenario's limit is derived from it).
pub use shared::model::MAX_CONTROL_STEPS;
/// Largest number of disturbance levels per component.
pub const MAX_LEVELS: usize = 9;
/// Largest number of tail blocks.
pub const MAX_TAIL_BLOCKS: usize = 6;

/// How the solver is configured. Build from a preset
/// ([`SolverSettings::default_adversary`], [`SolverSettings::strong_adversary`]) and adjust
/// fields; [`crate::solver::Solver::new`] validates.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SolverSettings {
    /// `N_c`, the control horizon in intervals (`1 ≤ N_c ≤ min(N_p, 6)`).
    /// Default 2.
    pub control_steps: usize,
    /// Disturbance levels on each control-horizon interval, as fractions of
    /// the box: `−1` is `d_min`, `+1` is `d_max`, `0` is `d = 0`, applied per
    /// component (the levels of a `P`-dimensional `d` are the product).
    /// Default `[-1, 0, 1]`.
    pub branch_levels: Vec<f64>,
    /// Levels of each tail block, same convention. Default `[-1, 1]`.
    pub tail_levels: Vec<f64>,
    /// Number of equal blocks the tail (intervals `N_c+1..N_p`) is split
    /// into; every combination of block levels is one tail signal. Default 2.
    pub tail_blocks: usize,
    /// Segments of the tail over which a coordinate-ascent local search
    /// tries every other tail level on the worst signal of each leaf; `0`
    /// turns it off (clamped to the tail length). Default 0; strong preset 16.
    pub local_search_segments: usize,
    /// Margin `μ > 0` required on the switching function when checking that
    /// a sign assignment is realisable: `σ_j ≥ μ` for `u_max`, `σ_j ≤ −μ`
    /// for `u_min`. Default `1e-7`.
    pub sign_margin: f64,
    /// Bound `B` on every entry of `Λ` in the realisability LP. Default 1e4.
    pub lambda_bound: f64,
    /// Enforce the decrease of Lemma 4.4 across solves: apply the optimum
    /// only if `V* ≤ V_prev − ∫L` (estimated over the branch levels);
    /// otherwise keep the previous plan (shifted strategy or `k_aux`,
    /// whichever is cheaper). Default `true` (docs/solver.md §5).
    pub enforce_decrease: bool,
    /// Threads that evaluate the scenario tree's leaves (`1..=64`; the
    /// calling thread is one of them). The result is bit for bit the same
    /// for every value (docs/solver.md §4). Default 1.
    #[serde(default = "one_thread")]
    pub threads: usize,
    /// Search the first controls in their natural order even where the
    /// strong adversary would take its nominal guess of the winner first
    /// (a switch for the test that both orders give the same result bit
    /// for bit; the order only changes how much the budgets prune).
    /// Default `false`.
    #[doc(hidden)]
    #[serde(default, skip_serializing_if = "is_false")]
    pub natural_order: bool,
}

fn is_false(value: &bool) -> bool {
    !*value
}

fn one_thread() -> usize {
    1
}

/// Largest [`SolverSettings::threads`].
pub const MAX_THREADS: usize = 64;

impl SolverSettings {
    /// Common values of the presets (the level lists are filled in by the
    /// preset functions: a `const` cannot hold a non-empty `Vec`).
    const BASE: Self = Self {
        control_steps: 2,
        branch_levels: Vec::new(),
        tail_levels: Vec::new(),
        tail_blocks: 2,
        local_search_segments: 0,
        sign_margin: 1e-7,
        lambda_bound: 1e4,
        enforce_decrease: true,
        threads: 1,
        natural_order: false,
    };

    /// The default adversary: 3 levels per control interval, 4 two-block
    /// tail signals (each half at `d_min` or `d_max`), no local search.
    pub fn default_adversary(control_steps: usize) -> Self {
        Self {
            control_steps,
            branch_levels: vec![-1.0, 0.0, 1.0],
            tail_levels: vec![-1.0, 1.0],
            ..Self::BASE
        }
    }

    /// The strong, slower adversary: 5 levels per control interval, two
    /// tail blocks over 5 levels (25 signals), then a local search that tries
    /// every other level on each of 16 tail segments of each leaf's worst
    /// signal, keeping every change that raises the leaf's cost.
    pub fn strong_adversary(control_steps: usize) -> Self {
        Self {
            control_steps,
            branch_levels: vec![-1.0, -0.5, 0.0, 0.5, 1.0],
            tail_levels: vec![-1.0, -0.5, 0.0, 0.5, 1.0],
            tail_blocks: 2,
            local_search_segments: 16,
            ..Self::BASE
        }
    }

    /// Checks every field; the error names the field and its value.
    pub fn validate(&self, prediction_steps: usize) -> Result<(), SettingsError> {
        let nc = self.control_steps;
        if nc == 0 || nc > prediction_steps {
            return Err(SettingsError::ControlSteps {
                value: nc,
                prediction_steps,
            });
        }
        if nc > MAX_CONTROL_STEPS {
            return Err(SettingsError::ControlStepsAboveLimit(nc));
        }
        for (field, levels) in [
            ("branch_levels", &self.branch_levels),
            ("tail_levels", &self.tail_levels),
        ] {
            if levels.is_empty() || levels.len() > MAX_LEVELS {
                return Err(SettingsError::LevelCount {
                    field,
                    count: levels.len(),
                });
            }
            if let Some(value) = levels.iter().find(|v| !(v.is_finite() && v.abs() <= 1.0)) {
                return Err(SettingsError::Level {
                    field,
                    value: *value,
                });
            }
        }
        if self.tail_blocks == 0 || self.tail_blocks > MAX_TAIL_BLOCKS {
            return Err(SettingsError::TailBlocks(self.tail_blocks));
        }
        if !(self.sign_margin.is_finite() && self.sign_margin > 0.0) {
            return Err(SettingsError::SignMargin(self.sign_margin));
        }
        if !(self.lambda_bound.is_finite() && self.lambda_bound >= 1.0) {
            return Err(SettingsError::LambdaBound(self.lambda_bound));
        }
        if !(1..=MAX_THREADS).contains(&self.threads) {
            return Err(SettingsError::Threads(self.threads));
        }
        Ok(())
    }
}

impl Default for SolverSettings {
    fn default() -> Self {
        Self::default_adversary(2)
    }
}

/// A [`SolverSettings`] field is out of range.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SettingsError {
    /// `N_c = 0` or `N_c > N_p`.
    #[error("control_steps = {value}: need 1 <= N_c <= N_p = {prediction_steps}")]
    ControlSteps {
        /// The requested `N_c`.
        value: usize,
        /// `N_p`.
        prediction_steps: usize,
    },
    /// `N_c` above [`MAX_CONTROL_STEPS`].
    #[error("control_steps = {0} exceeds the solver's limit of {MAX_CONTROL_STEPS}")]
    ControlStepsAboveLimit(usize),
    /// A level list is empty or longer than [`MAX_LEVELS`].
    #[error("{field} has {count} entries: need 1..={MAX_LEVELS}")]
    LevelCount {
        /// `branch_levels` or `tail_levels`.
        field: &'static str,
        /// Its length.
        count: usize,
    },
    /// A level is not a finite number in `[−1, 1]`.
    #[error("{field} contains {value}: levels must be finite and within [-1, 1]")]
    Level {
        /// `branch_levels` or `tail_levels`.
        field: &'static str,
        /// The bad level.
        value: f64,
    },
    /// `tail_blocks` outside `1..=MAX_TAIL_BLOCKS`.
    #[error("tail_blocks = {0}: need 1..={MAX_TAIL_BLOCKS}")]
    TailBlocks(usize),
    /// `sign_margin` not a positive finite number.
    #[error("sign_margin = {0} must be a positive finite number")]
    SignMargin(f64),
    /// `lambda_bound` not finite or below 1.
    #[error("lambda_bound = {0} must be a finite number >= 1")]
    LambdaBound(f64),
    /// `threads` outside `1..=MAX_THREADS`.
    #[error("threads = {0}: need 1..={MAX_THREADS}")]
    Threads(usize),
}
