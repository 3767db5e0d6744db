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
pub const CONFORMANCE_FAILED: u8 = 8;

/// `run`: the run went to its end (it would have exited 0, 3 or 4), but
/// it is not fully recorded: the recorder died, could not write (disk
/// full, file-size limit, I/O error), or its file is not complete. Also
/// `run` refused to start because the recorder failed before the run
/// began. The summary and the JSON (`"recorded": false`,
/// `"recording_error"`) say why; `reached` and `left_x` still tell the
/// run's outcome. A run that failed (1), was refused (6) or interrupted
/// (130/143) keeps that code and reports the recording the same way.
pub const NOT_RECORDED: u8 = 7;

/// Makes a file-size limit (`ulimit -f`) a write error instead of a
/// death: with SIGXFSZ ignored, a write or `ftruncate` past the limit
/// fails with `EFBIG`, which the recorder reports (its file stays readable
/// up to the last flush) and every other role turns into an error naming
/// the file. Without it, SIGXFSZ kills the process (by default it even
/// dumps core). Inherited by the children.
pub fn ignore_file_size_signal() {
    // SAFETY: sets the disposition of one signal to "ignore" before any
    // thread exists; no handler runs.
    unsafe {
        libc::signal(libc::SIGXFSZ, libc::SIG_IGN);
    }
}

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
