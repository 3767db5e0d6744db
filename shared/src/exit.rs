//! The exit codes of every process of the project, defined once.
//!
//! The launcher, `sim`, `replay`, `conformance` and the three process roles
//! (`plant`, `controller`, `recorder`) all end with one of these codes, and
//! tests and scripts match on the numbers. Keeping them in `shared` (the
//! crate every process depends on) means no role spells a number of its
//! own. The table in the README ("Exit codes") is checked against
//! [`Exit::ALL`] by a test, so the documentation cannot drift either.

use std::process::ExitCode;

/// How a process ended, as its exit code.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum Exit {
    /// Ran and succeeded (for `sim`, `run` and the plant: Θ reached).
    Success = 0,
    /// Failed for a reason other than bad input (a process failed, `recorder
    /// verify` found a problem).
    Failure = 1,
    /// Malformed flags or configuration; nothing was run or written.
    BadInput = 2,
    /// Ran, but Θ was not reached by t-max (the plant: also when stopped by
    /// a signal).
    NotReached = 3,
    /// Ran, and the state left X.
    LeftX = 4,
    /// `replay`: ran, and some new command differs from the recorded one.
    CommandsDiffer = 5,
    /// `run`: the plant contradicts the scenario (handshake or a sample's
    /// claim: δ, mode, Θ); the run was refused and stopped.
    ContractMismatch = 6,
    /// `run`: the run went to its end (it would have exited 0, 3 or 4), but
    /// it is not fully recorded: the recorder died, could not write (disk
    /// full, file-size limit, I/O error), or its file is not complete. Also
    /// `run` refused to start because the recorder failed before the run
    /// began. The summary and the JSON (`"recorded": false`,
    /// `"recording_error"`) say why; `reached` and `left_x` still tell the
    /// run's outcome. A run that failed (1), was refused (6) or interrupted
    /// (130/143) keeps that code and reports the recording the same way.
    NotRecorded = 7,
    /// `conformance`: the plant broke at least one rule of the contract (the
    /// table says which and why).
    ConformanceFailed = 8,
    /// Stopped by SIGINT (128 + 2).
    Interrupted = 130,
    /// Stopped by SIGTERM (128 + 15).
    Terminated = 143,
}

impl Exit {
    /// Every exit code, in numeric order.
    pub const ALL: [Exit; 11] = [
        Exit::Success,
        Exit::Failure,
        Exit::BadInput,
        Exit::NotReached,
        Exit::LeftX,
        Exit::CommandsDiffer,
        Exit::ContractMismatch,
        Exit::NotRecorded,
        Exit::ConformanceFailed,
        Exit::Interrupted,
        Exit::Terminated,
    ];

    /// The number the process exits with.
    pub const fn code(self) -> u8 {
        self as u8
    }

    /// A stable snake_case name (for logs and the README table).
    pub const fn name(self) -> &'static str {
        match self {
            Exit::Success => "success",
            Exit::Failure => "failure",
            Exit::BadInput => "bad_input",
            Exit::NotReached => "not_reached",
            Exit::LeftX => "left_x",
            Exit::CommandsDiffer => "commands_differ",
            Exit::ContractMismatch => "contract_mismatch",
            Exit::NotRecorded => "not_recorded",
            Exit::ConformanceFailed => "conformance_failed",
            Exit::Interrupted => "interrupted",
            Exit::Terminated => "terminated",
        }
    }

    /// The exit with this code, if it is one of ours.
    pub fn from_code(code: u8) -> Option<Self> {
        Self::ALL.into_iter().find(|exit| exit.code() == code)
    }

    /// The exit with this code, from a process's status (`None` for a code
    /// that is not ours, a negative one or a death by signal).
    pub fn from_status(code: Option<i32>) -> Option<Self> {
        code.and_then(|c| u8::try_from(c).ok())
            .and_then(Self::from_code)
    }
}

impl From<Exit> for ExitCode {
    fn from(exit: Exit) -> Self {
        ExitCode::from(exit.code())
    }
}

/// The number, as a shell shows it (`7`).
impl std::fmt::Display for Exit {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}", self.code())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::BTreeMap;

    #[test]
    fn codes_round_trip_and_names_are_unique() {
        let mut names = std::collections::HashSet::new();
        for exit in Exit::ALL {
            assert_eq!(Exit::from_code(exit.code()), Some(exit));
            assert!(names.insert(exit.name()), "{} twice", exit.name());
        }
        assert!(Exit::ALL.windows(2).all(|w| w[0].code() < w[1].code()));
        assert_eq!(Exit::from_code(9), None);
        assert_eq!(Exit::from_status(Some(-1)), None);
        assert_eq!(Exit::from_status(Some(143)), Some(Exit::Terminated));
    }

    /// The rows `| code | name | meaning |` of the README's "Exit codes"
    /// table, as code → name.
    fn documented_table() -> BTreeMap<u8, String> {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../README.md");
        let readme = std::fs::read_to_string(path).expect("README.md is readable");
        let section = readme
            .split("\n## Exit codes\n")
            .nth(1)
            .expect("README.md has a '## Exit codes' section");
        let section = section.split("\n## ").next().unwrap_or(section);
        let mut table = BTreeMap::new();
        for line in section.lines().filter(|l| l.starts_with('|')) {
            let cells: Vec<&str> = line.trim_matches('|').split('|').map(str::trim).collect();
            let Ok(code) = cells[0].parse::<u8>() else {
                continue; // header and separator
            };
            let name = cells[1].trim_matches('`').to_string();
            assert!(
                table.insert(code, name).is_none(),
                "README lists exit code {code} twice"
            );
        }
        table
    }

    #[test]
    fn the_readme_table_is_the_code() {
        let documented = documented_table();
        let code: BTreeMap<u8, String> = Exit::ALL
            .into_iter()
            .map(|exit| (exit.code(), exit.name().to_string()))
            .collect();
        assert_eq!(
            documented, code,
            "README '## Exit codes' vs shared::exit::Exit"
        );
    }
}
