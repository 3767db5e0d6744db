//! Exit codes, and the error type that carries "bad input" through `anyhow`.

/// The exit codes, defined once for every process (`shared::exit`).
pub use shared::exit::Exit;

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
/// role maps bad input to [`Exit::BadInput`].
pub use shared::scenario::BadInput;

/// Shorthand for a [`BadInput`] error.
pub fn bad_input(message: impl Into<String>) -> anyhow::Error {
    anyhow::Error::new(BadInput(message.into()))
}

/// The exit code for an error: [`Exit::BadInput`] if any cause is a
/// [`BadInput`], else [`Exit::Failure`].
pub fn code_for(error: &anyhow::Error) -> Exit {
    if error.chain().any(|cause| cause.is::<BadInput>()) {
        Exit::BadInput
    } else {
        Exit::Failure
    }
}
