//! The solve status a controller reports in [`super::Diagnostics`].
//!
//! It crosses the wire as a short UTF-8 word (`solve_status`, 32 bytes), so
//! that a recording stays readable without this table, but the words
//! themselves are fixed here: the controller writes only these, and a
//! reader tells a known word from a foreign one with
//! [`SolveStatusWord::from_name`].

use serde::{Deserialize, Serialize};

/// How the decision behind one command was found (serialised as its name).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SolveStatusWord {
    /// No solve: the `k_aux` policy decided.
    Kaux,
    /// The MPC's strategy is optimal over the scenario set.
    Optimal,
    /// `N_c ≥ 3`: the strategy's value is within a gap of the lower bound.
    Bounded,
    /// Every strategy is infeasible (`V = +∞`); `k_aux` was applied.
    Infeasible,
    /// The solve's deadline passed; the best strategy found so far.
    DeadlineReached,
}

impl SolveStatusWord {
    /// Every status.
    pub const ALL: &'static [SolveStatusWord] = &[
        Self::Kaux,
        Self::Optimal,
        Self::Bounded,
        Self::Infeasible,
        Self::DeadlineReached,
    ];

    /// The word on the wire.
    pub fn name(self) -> &'static str {
        match self {
            Self::Kaux => "kaux",
            Self::Optimal => "optimal",
            Self::Bounded => "bounded",
            Self::Infeasible => "infeasible",
            Self::DeadlineReached => "deadline_reached",
        }
    }

    /// The status this word stands for, if it is one of ours.
    pub fn from_name(word: &str) -> Option<Self> {
        Self::ALL
            .iter()
            .copied()
            .find(|status| status.name() == word)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::contract::{Diagnostics, SOLVE_STATUS_CAPACITY};

    /// The serialised name (through TOML, the serde format `shared` has).
    fn serde_json_like(status: SolveStatusWord) -> String {
        #[derive(Serialize)]
        struct Wrapper {
            status: SolveStatusWord,
        }
        let text = toml::to_string(&Wrapper { status }).expect("serialises");
        text.trim()
            .trim_start_matches("status = ")
            .trim_matches('"')
            .to_string()
    }

    #[test]
    fn every_word_fits_the_payload_and_reads_back() {
        for &status in SolveStatusWord::ALL {
            assert!(status.name().len() <= SOLVE_STATUS_CAPACITY);
            let mut d = Diagnostics::empty(0, 0.0);
            d.set_solve_status(status);
            assert_eq!(d.solve_status(), status.name());
            assert_eq!(d.solve_status_word(), Some(status));
        }
        for &status in SolveStatusWord::ALL {
            let json = serde_json_like(status);
            assert_eq!(json, status.name());
        }
        // The word the documentation used to give, never written by anyone.
        assert_eq!(SolveStatusWord::from_name("converged"), None);
    }
}
