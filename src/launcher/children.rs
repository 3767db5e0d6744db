//! The child processes: started from this same executable with the role as
//! `argv[0]` (so `ps` shows `plant`, `controller`, `recorder`), stopped with
//! SIGTERM (which their iceoryx2 nodes turn into a clean shutdown) and
//! SIGKILL only if they do not exit in time. Each child also gets SIGTERM
//! from the kernel when the launcher dies (`PR_SET_PDEATHSIG`), so a
//! launcher killed at any instant, even during start-up, leaves no orphan.

use anyhow::Context;
use std::os::unix::process::CommandExt;
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

/// One started child.
pub struct ChildProcess {
    child: Child,
    status: Option<ExitStatus>,
}

impl ChildProcess {
    /// Starts `current_exe() <args…>` as `role`.
    pub fn spawn(role: &'static str, args: &[String]) -> anyhow::Result<Self> {
        let exe = std::env::current_exe().context("locating the minmax-mpc executable")?;
        let mut command = Command::new(exe);
        command
            .arg0(role)
            // Own process group: a terminal's Ctrl-C goes to the launcher
            // only, which then stops the children in a safe order.
            .process_group(0)
            .args(args)
            .stdin(Stdio::null())
            .stdout(Stdio::null());
        if std::env::var_os("IOX2_LOG_LEVEL").is_none() {
            command.env("IOX2_LOG_LEVEL", "Error");
        }
        let launcher_pid = std::process::id();
        // SAFETY: the closure runs in the forked child before exec and calls
        // only async-signal-safe functions (prctl, getppid), allocating
        // nothing.
        unsafe {
            command.pre_exec(move || {
                // The child gets SIGTERM (a clean stop: it records, answers
                // with a stop, frees its services) when the launcher dies,
                // however it dies, including SIGKILL during start-up when no
                // liveness watch runs yet.
                if libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGTERM) != 0 {
                    return Err(std::io::Error::last_os_error());
                }
                // The launcher may have died before prctl: then this child
                // was already re-parented and must not start at all.
                if libc::getppid() as u32 != launcher_pid {
                    return Err(std::io::Error::from_raw_os_error(libc::ESRCH));
                }
                Ok(())
            });
        }
        let child = command
            .spawn()
            .with_context(|| format!("starting the {role} process"))?;
        Ok(Self {
            child,
            status: None,
        })
    }

    /// The process id.
    pub fn pid(&self) -> u32 {
        self.child.id()
    }

    /// The exit status if the child has exited.
    pub fn poll(&mut self) -> Option<ExitStatus> {
        if self.status.is_none() {
            self.status = self.child.try_wait().ok().flatten();
        }
        self.status
    }

    /// Waits up to `timeout` for the child to exit by itself.
    pub fn wait_for_exit(&mut self, timeout: Duration) -> Option<ExitStatus> {
        let deadline = Instant::now() + timeout;
        loop {
            if let Some(status) = self.poll() {
                return Some(status);
            }
            if Instant::now() >= deadline {
                return None;
            }
            // The launcher has no event to wait on for a child's exit;
            // polling at 50 Hz during shutdown only is not a busy loop.
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    /// SIGTERM, wait up to `timeout`, then SIGKILL. Returns the exit status
    /// and whether it had to be killed.
    pub fn stop(&mut self, timeout: Duration) -> (Option<ExitStatus>, bool) {
        if let Some(status) = self.poll() {
            return (Some(status), false);
        }
        // SAFETY: kill(2) with the pid of our own, not yet reaped child
        // (poll() above saw it running), so the pid cannot have been reused.
        let terminated = unsafe { libc::kill(self.pid() as libc::pid_t, libc::SIGTERM) } == 0;
        if terminated {
            if let Some(status) = self.wait_for_exit(timeout) {
                return (Some(status), false);
            }
        }
        let _ = self.child.kill();
        (self.child.wait().ok(), true)
    }
}

/// How long a child dropped without being stopped (an error path of the
/// launcher) gets to stop cleanly on SIGTERM before it is killed. A SIGKILL
/// straight away could hit it while it creates a service and leave that
/// service half-created.
const DROP_STOP_TIMEOUT: Duration = Duration::from_secs(3);

impl Drop for ChildProcess {
    fn drop(&mut self) {
        // Never leave an orphan behind, whatever path led here.
        if self.poll().is_none() {
            let _ = self.stop(DROP_STOP_TIMEOUT);
        }
    }
}
