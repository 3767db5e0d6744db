//! The command-line flags that set scenario values, one struct per
//! concern, defined once and flattened (`#[command(flatten)]`) into every
//! command that takes them: `run` and `sim` take all four, as one
//! [`ScenarioFlags`], `replay` the policy's, the `controller` process the
//! solver's.
//!
//! Every field is an `Option`: unset means "the command's default", which
//! is not the same everywhere (`run` defaults to the scenario's MPC, `sim`
//! to `k_aux`, `replay` to the recorded values). The checks that need no
//! model live here, in `apply`, so every command refuses a value with the
//! same words (`--nc 0: …`); the model's part (x0 against X0, δ's bound,
//! the disturbance's bound) is checked where the model is known, by the
//! scenario resolution of the root crate.

use crate::scenario::{AdversaryKind, BadInput, PolicyKind, Scenario, NC_MAX, THREADS_MAX};
use clap::Args;

/// Which system runs, and its design: `--model`, `--formulas`, `--delta`.
#[derive(Debug, Clone, Default, PartialEq, Args)]
pub struct ModelFlags {
    /// The system to run (a registered model's name; for `run` it
    /// overrides the config file's `model`; default: the binary's first).
    #[arg(long)]
    pub model: Option<String>,
    /// Which version of the paper's formulas (the unicycle: corrected,
    /// literal; default corrected).
    #[arg(long)]
    pub formulas: Option<String>,
    /// Inter-sampling time δ in seconds (default: the bound of Section VI-E).
    #[arg(long, allow_negative_numbers = true)]
    pub delta: Option<f64>,
}

/// Where the run starts, what disturbs it and how long it may take:
/// `--x0`, `--disturbance`, `--t-max`.
#[derive(Debug, Clone, Default, PartialEq, Args)]
pub struct StartFlags {
    /// Initial state, one number per state component, comma-separated (the
    /// unicycle: `x,y,theta` in metres, metres, radians, `‖(x, y)‖ ≤ R`;
    /// default for `run` 1,0,0, on the rim, facing away from Θ, for `sim`
    /// -0.7071,0.7071,-0.7854; another model: its default start).
    #[arg(long, allow_hyphen_values = true)]
    pub x0: Option<String>,
    /// Disturbance the (simulated) plant applies: `none`, `const:D`,
    /// `random:SEED` (default for `run` the model's, the unicycle's
    /// const:-0.2, i.e. −d_max; for `sim` none).
    #[arg(long, allow_hyphen_values = true)]
    pub disturbance: Option<String>,
    /// Stop after this many seconds of plant time if Θ is not reached
    /// (default 20).
    #[arg(long, allow_negative_numbers = true)]
    pub t_max: Option<f64>,
}

impl StartFlags {
    /// Sets `--t-max` in `scenario`, checked (`--x0` and `--disturbance`
    /// depend on the model and are checked by the scenario resolution).
    pub fn apply_t_max(&self, scenario: &mut Scenario) -> Result<(), BadInput> {
        if let Some(t_max) = self.t_max {
            if !(t_max.is_finite() && t_max > 0.0) {
                return Err(BadInput(format!(
                    "--t-max {t_max}: must be a positive number of seconds"
                )));
            }
            scenario.t_max = t_max;
        }
        Ok(())
    }
}

/// The feedback: `--policy`, `--nc`, `--adversary`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Args)]
pub struct PolicyFlags {
    /// Feedback policy (default for `run` mpc, for `sim` kaux; for `replay`
    /// the recorded one).
    #[arg(long, value_enum)]
    pub policy: Option<PolicyKind>,
    /// Control horizon `N_c` in intervals (MPC only; at most the solver's
    /// limit; default 2; for `replay` the recorded one).
    #[arg(long, allow_negative_numbers = true)]
    pub nc: Option<usize>,
    /// The MPC's adversary (default: default; for `replay` the recorded one).
    #[arg(long, value_enum)]
    pub adversary: Option<AdversaryKind>,
}

impl PolicyFlags {
    /// Sets the given values in `scenario`; an `N_c` outside `1..=NC_MAX`
    /// is refused under every policy (a flag that means nothing for
    /// `k_aux` must still not be a silent typo).
    pub fn apply(&self, scenario: &mut Scenario) -> Result<(), BadInput> {
        if let Some(policy) = self.policy {
            scenario.policy = policy;
        }
        if let Some(nc) = self.nc {
            if nc == 0 {
                return Err(BadInput(
                    "--nc 0: the control horizon needs at least one interval".to_string(),
                ));
            }
            if nc > NC_MAX {
                return Err(BadInput(format!(
                    "--nc {nc}: at most {NC_MAX} intervals (the solver's limit)"
                )));
            }
            scenario.nc = nc;
        }
        if let Some(adversary) = self.adversary {
            scenario.adversary = adversary;
        }
        Ok(())
    }
}

/// The solver's resources: `--threads`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Args)]
pub struct SolverFlags {
    /// Solver threads (MPC only, 1..=64; default 1, for the `controller`
    /// process the scenario's; the same results for every value).
    #[arg(long)]
    pub threads: Option<usize>,
}

impl SolverFlags {
    /// Sets `--threads` in `scenario`, checked against `1..=THREADS_MAX`.
    pub fn apply(&self, scenario: &mut Scenario) -> Result<(), BadInput> {
        if let Some(threads) = self.threads {
            if !(1..=THREADS_MAX).contains(&threads) {
                return Err(BadInput(format!(
                    "--threads {threads}: must be in 1..={THREADS_MAX}"
                )));
            }
            scenario.threads = threads;
        }
        Ok(())
    }
}

/// Every flag that sets a scenario value, by concern: what `run` and `sim`
/// both take (flattened into each, so the two define no flag twice).
#[derive(Debug, Clone, Default, Args)]
pub struct ScenarioFlags {
    /// `--model`, `--formulas`, `--delta`.
    #[command(flatten)]
    pub model: ModelFlags,
    /// `--x0`, `--disturbance`, `--t-max`.
    #[command(flatten)]
    pub start: StartFlags,
    /// `--policy`, `--nc`, `--adversary`.
    #[command(flatten)]
    pub policy: PolicyFlags,
    /// `--threads` (of the solver; for `run`, the controller's).
    #[command(flatten)]
    pub solver: SolverFlags,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flags_set_what_they_name_and_refuse_bad_values_by_flag_and_value() {
        let mut scenario = Scenario::default();
        PolicyFlags {
            policy: Some(PolicyKind::Kaux),
            nc: Some(NC_MAX),
            adversary: Some(AdversaryKind::Strong),
        }
        .apply(&mut scenario)
        .expect("valid");
        assert_eq!(
            (scenario.policy, scenario.nc, scenario.adversary),
            (PolicyKind::Kaux, NC_MAX, AdversaryKind::Strong)
        );
        for nc in [0, NC_MAX + 1] {
            let error = PolicyFlags {
                nc: Some(nc),
                ..PolicyFlags::default()
            }
            .apply(&mut scenario)
            .expect_err("out of range");
            assert!(error.0.starts_with(&format!("--nc {nc}:")), "{error}");
        }
        assert_eq!(scenario.nc, NC_MAX, "a refused value changes nothing");
        let error = SolverFlags {
            threads: Some(THREADS_MAX + 1),
        }
        .apply(&mut scenario)
        .expect_err("too many threads");
        assert!(
            error
                .0
                .starts_with(&format!("--threads {}:", THREADS_MAX + 1)),
            "{error}"
        );
        let error = StartFlags {
            t_max: Some(f64::NAN),
            ..StartFlags::default()
        }
        .apply_t_max(&mut scenario)
        .expect_err("NaN");
        assert!(error.0.starts_with("--t-max NaN:"), "{error}");
    }
}
