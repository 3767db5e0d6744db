//! Real-time scheduling of a role process, as robotics users run their
//! control loops (ros2_control's guidance for an RT kernel): a `SCHED_FIFO`
//! priority, locked memory (no page fault on the loop) and a CPU of its own.
//!
//! Each option is applied at start, before any service is opened, and each
//! fails clearly when the OS refuses it, naming the flag and the OS error
//! (typically `EPERM`: `SCHED_FIFO` needs `CAP_SYS_NICE` or an
//! `RLIMIT_RTPRIO` ≥ the priority, `mlockall` needs `CAP_IPC_LOCK` or a
//! large `RLIMIT_MEMLOCK`). Risks (see `docs/ipc.md`): a `SCHED_FIFO`
//! thread that spins starves everything of lower priority on its CPU,
//! including the recorder and the shell; only the plant and the controller
//! should get it, and both sleep between samples.

use clap::Args;
use thiserror::Error;

/// Real-time options of one role (flattened into its command line).
#[derive(Debug, Clone, Default, Args)]
pub struct RealtimeArgs {
    /// Run this process under SCHED_FIFO with this priority (1–99).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(i32).range(1..=99))]
    pub realtime_priority: Option<i32>,
    /// Lock all current and future memory (mlockall), so the loop never
    /// takes a page fault.
    #[arg(long)]
    pub lock_memory: bool,
    /// Pin this process to CPU K (sched_setaffinity).
    #[arg(long, value_name = "K")]
    pub cpu: Option<usize>,
}

/// The OS refused a real-time option.
#[derive(Debug, Error)]
pub enum RealtimeError {
    /// `sched_setscheduler(SCHED_FIFO)` failed.
    #[error("--realtime-priority {priority}: sched_setscheduler(SCHED_FIFO) failed: {source} (needs CAP_SYS_NICE or RLIMIT_RTPRIO >= {priority})")]
    Priority {
        /// The priority asked for.
        priority: i32,
        /// The OS error.
        source: std::io::Error,
    },
    /// `mlockall` failed.
    #[error("--lock-memory: mlockall(MCL_CURRENT | MCL_FUTURE) failed: {source} (needs CAP_IPC_LOCK or a large enough RLIMIT_MEMLOCK)")]
    LockMemory {
        /// The OS error.
        source: std::io::Error,
    },
    /// `sched_setaffinity` failed (e.g. no such CPU).
    #[error("--cpu {cpu}: sched_setaffinity failed: {source}")]
    Cpu {
        /// The CPU asked for.
        cpu: usize,
        /// The OS error.
        source: std::io::Error,
    },
}

impl RealtimeArgs {
    /// Nothing asked for.
    pub fn is_empty(&self) -> bool {
        self.realtime_priority.is_none() && !self.lock_memory && self.cpu.is_none()
    }

    /// The same options as command-line arguments (for a launcher passing
    /// them on to a role).
    pub fn to_args(&self) -> Vec<String> {
        let mut args = Vec::new();
        if let Some(priority) = self.realtime_priority {
            args.extend(["--realtime-priority".to_string(), priority.to_string()]);
        }
        if self.lock_memory {
            args.push("--lock-memory".into());
        }
        if let Some(cpu) = self.cpu {
            args.extend(["--cpu".to_string(), cpu.to_string()]);
        }
        args
    }

    /// Applies the options to this process (affinity, then memory lock,
    /// then priority); the first refusal is returned.
    pub fn apply(&self) -> Result<(), RealtimeError> {
        if let Some(cpu) = self.cpu {
            if cpu >= libc::CPU_SETSIZE as usize {
                return Err(RealtimeError::Cpu {
                    cpu,
                    source: std::io::Error::from_raw_os_error(libc::EINVAL),
                });
            }
            // SAFETY: a zeroed cpu_set_t is a valid empty set; CPU_SET is
            // given an index below CPU_SETSIZE (checked above).
            let rc = unsafe {
                let mut set: libc::cpu_set_t = std::mem::zeroed();
                libc::CPU_SET(cpu, &mut set);
                libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set)
            };
            if rc != 0 {
                return Err(RealtimeError::Cpu {
                    cpu,
                    source: std::io::Error::last_os_error(),
                });
            }
        }
        if self.lock_memory {
            // SAFETY: plain system call with flag arguments.
            if unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) } != 0 {
                return Err(RealtimeError::LockMemory {
                    source: std::io::Error::last_os_error(),
                });
            }
        }
        if let Some(priority) = self.realtime_priority {
            let param = libc::sched_param {
                sched_priority: priority,
            };
            // SAFETY: `param` is a valid sched_param for the call's duration.
            if unsafe { libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) } != 0 {
                return Err(RealtimeError::Priority {
                    priority,
                    source: std::io::Error::last_os_error(),
                });
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn options_round_trip_to_arguments() {
        let options = RealtimeArgs {
            realtime_priority: Some(80),
            lock_memory: true,
            cpu: Some(1),
        };
        assert_eq!(
            options.to_args(),
            ["--realtime-priority", "80", "--lock-memory", "--cpu", "1"]
        );
        assert!(RealtimeArgs::default().is_empty());
        assert!(RealtimeArgs::default().apply().is_ok());
    }

    #[test]
    fn an_impossible_cpu_names_the_flag_and_the_os_error() {
        let options = RealtimeArgs {
            cpu: Some(100_000),
            ..RealtimeArgs::default()
        };
        let text = options.apply().unwrap_err().to_string();
        assert!(
            text.starts_with("--cpu 100000: sched_setaffinity failed"),
            "{text}"
        );
    }
}
