//! Exit codes, and the error type that carries "bad input" through `anyhow`.

/// Ran and succeeded (for `sim`: Θ reached).
pub const SUCCESS: u8 = 0;
/// Failed for a reason other than bad input.
pub const FAILURE: u8 = 1;
/// Malformed flags or configuration; nothing was run or written.
pub const BAD_INPUT: u8 = 2;
/// Ran, but Θ was not reached by t-max.
pub const NOT_REACHED: u8 = 3;
/// Ran, and the state left X.
pub const LEFT_X: u8 = 4;
/// `replay`: ran, and some new command differs from the recorded one.
pub const COMMANDS_DIFFER: u8 = 5;
/// `run`: the plant contradicts the scenario (handshake or a sample's
/// claim: δ, mode, Θ); the run was refused and stopped.
pub const CONTRACT_MISMATCH: u8 = 6;
/// `conformance`: the plant broke at least one rule of the contract (the
/// table says which and why).
pub const CONFORMANCE_FAILED: u8 = 7;

/// A bad-input error: the message names the flag or key and the value.
/// The same type the process roles (`plant`, `controller`) raise, so every
/// role maps bad input to [`BAD_INPUT`].
pub use shared::scenario::BadInput;

/// Shorthand for a [`BadInput`] error.
pub fn bad_input(message: impl Into<String>) -> anyhow::Error {
    anyhow::Error::new(BadInput(message.into()))
}

/// The exit code for an error: [`BAD_INPUT`] if any cause is a [`BadInput`].
pub fn code_for(error: &anyhow::Error) -> u8 {
    if error.chain().any(|cause| cause.is::<BadInput>()) {
        BAD_INPUT
    } else {
        FAILURE
    }
}
