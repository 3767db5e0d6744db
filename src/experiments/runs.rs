//! The experiment plan (which policies, states and disturbances) and its
//! execution, one closed-loop run at a time with progress on stderr.
//!
//! Runs are sequential on purpose: solve times are measured wall times, and
//! running several solvers at once on a shared machine would distort them.

use super::states::InitialState;
use crate::closed_loop::{run_traced, Trace};
use controller::policy::{AdversaryKind, Policy, PolicyConfig, PolicyKind};
use shared::disturbance::DisturbanceSpec;
use shared::unicycle::Unicycle;
use std::fmt;
use std::time::Instant;

/// A policy of the experiments: `k_aux`, or the MPC with a control horizon.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PolicyLabel {
    /// The auxiliary feedback.
    Kaux,
    /// The MPC with `N_c` intervals and the given adversary.
    Mpc {
        /// `N_c`.
        nc: usize,
        /// The maximiser.
        adversary: AdversaryKind,
    },
}

impl PolicyLabel {
    /// k_aux and MPC `N_c = 1, 2, 3` with the default adversary.
    pub const STANDARD: [PolicyLabel; 4] = [
        PolicyLabel::Kaux,
        PolicyLabel::mpc(1),
        PolicyLabel::mpc(2),
        PolicyLabel::mpc(3),
    ];

    /// The MPC with `nc` intervals and the default adversary.
    pub const fn mpc(nc: usize) -> Self {
        PolicyLabel::Mpc {
            nc,
            adversary: AdversaryKind::Default,
        }
    }

    /// The policy configuration.
    pub fn config(&self) -> PolicyConfig {
        match *self {
            PolicyLabel::Kaux => PolicyConfig {
                kind: PolicyKind::Kaux,
                control_steps: 1,
                adversary: AdversaryKind::Default,
                threads: 1,
            },
            PolicyLabel::Mpc { nc, adversary } => PolicyConfig {
                kind: PolicyKind::Mpc,
                control_steps: nc,
                adversary,
                threads: 1,
            },
        }
    }

    /// A file-name-safe slug: `kaux`, `mpc-nc2`, `mpc-nc2-strong`.
    pub fn slug(&self) -> String {
        match *self {
            PolicyLabel::Kaux => "kaux".to_string(),
            PolicyLabel::Mpc { nc, adversary } => match adversary {
                AdversaryKind::Default => format!("mpc-nc{nc}"),
                AdversaryKind::Strong => format!("mpc-nc{nc}-strong"),
            },
        }
    }

    /// The `sim` flags that reproduce this policy.
    pub fn sim_flags(&self) -> String {
        match *self {
            PolicyLabel::Kaux => "--policy kaux".to_string(),
            PolicyLabel::Mpc { nc, adversary } => format!(
                "--policy mpc --nc {nc}{}",
                match adversary {
                    AdversaryKind::Default => "",
                    AdversaryKind::Strong => " --adversary strong",
                }
            ),
        }
    }
}

impl fmt::Display for PolicyLabel {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            PolicyLabel::Kaux => write!(f, "k_aux"),
            PolicyLabel::Mpc { nc, adversary } => match adversary {
                AdversaryKind::Default => write!(f, "MPC Nc={nc}"),
                AdversaryKind::Strong => write!(f, "MPC Nc={nc} strong"),
            },
        }
    }
}

/// What to run.
#[derive(Debug, Clone)]
pub struct Plan {
    /// The model (parameters of the paper's example).
    pub model: Unicycle,
    /// Initial states.
    pub states: Vec<InitialState>,
    /// Plant disturbances.
    pub disturbances: Vec<DisturbanceSpec>,
    /// Policies requested; unavailable ones are skipped.
    pub policies: Vec<PolicyLabel>,
    /// `t-max` of every run, seconds.
    pub t_max_s: f64,
}

/// One finished run.
#[derive(Debug, Clone)]
pub struct Run {
    /// The initial state.
    pub state: InitialState,
    /// The policy.
    pub policy: PolicyLabel,
    /// The trace and its report.
    pub trace: Trace,
    /// `t-max` of the run, seconds.
    pub t_max_s: f64,
    /// Wall time of the whole run, seconds.
    pub wall_s: f64,
}

/// Builds every policy of `requested` once, so that a configuration the
/// solver refuses fails before the first run, naming the policy.
pub fn check_policies(model: Unicycle, requested: &[PolicyLabel]) -> anyhow::Result<()> {
    for policy in requested {
        Policy::new(model, policy.config())
            .map_err(|error| anyhow::Error::new(error).context(format!("building {policy}")))?;
    }
    Ok(())
}

/// Runs every (policy, state, disturbance) of the plan, printing one
/// progress line per run to stderr.
pub fn execute(plan: &Plan, policies: &[PolicyLabel]) -> anyhow::Result<Vec<Run>> {
    let total = policies.len() * plan.states.len() * plan.disturbances.len();
    let mut runs = Vec::with_capacity(total);
    let started = Instant::now();
    for policy in policies {
        for state in &plan.states {
            for disturbance in &plan.disturbances {
                let x0 = Unicycle::state(state.x, state.y, state.theta);
                let run_started = Instant::now();
                let trace = run_traced(plan.model, x0, policy.config(), *disturbance, plan.t_max_s)
                    .map_err(|error| {
                        error.context(format!("{policy} from {} under {disturbance}", state.name))
                    })?;
                let wall_s = run_started.elapsed().as_secs_f64();
                eprintln!(
                    "[{:>3}/{total}] {:<14} {:<24} {:<11} {:>12}  cost {:>8.4}  ({wall_s:.2} s, total {:.0} s)",
                    runs.len() + 1,
                    policy.to_string(),
                    state.name,
                    disturbance.to_string(),
                    super::table::time_cell(&trace.report),
                    trace.report.cost,
                    started.elapsed().as_secs_f64()
                );
                runs.push(Run {
                    state: *state,
                    policy: *policy,
                    trace,
                    t_max_s: plan.t_max_s,
                    wall_s,
                });
            }
        }
    }
    Ok(runs)
}
