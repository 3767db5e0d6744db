//! Whether a run is recorded, and what the launcher does when it is not.
//!
//! The choice (docs/reliability.md, "An unrecordable run"): a run whose
//! recording cannot even start is **refused** before the controller and
//! the plant exist — the output path is checked before the recorder
//! starts (bad input, exit 2), and a recorder that exits before it
//! subscribes (its file cannot be written: `/dev/full`, a file-size limit,
//! an I/O error) refuses the run with exit 7. A recorder that dies or
//! cannot write **during** the run does not stop it: the plant's safety
//! never depends on the recorder, and stopping a robot because its log
//! broke is the wrong trade. The launcher says so at once, and the
//! summary, the JSON (`"recorded": false`, `"recording_error"`) and the
//! exit code (7 instead of 0, 3 or 4) say so at the end. "Recorded" is
//! checked, not assumed: the recorder subscribed in time, exited 0 after
//! the run, and its file reads back complete.

use super::children::ChildProcess;
use serde::Serialize;
use shared::contract::ports::{sleep, subscribers_of, termination_received, termination_signal};
use shared::contract::ports::{IpcNode, StateService, Termination};
use std::path::Path;
use std::process::ExitStatus;
use std::time::{Duration, Instant};

/// How long the launcher waits for the recorder to subscribe.
const RECORDER_START_TIMEOUT: Duration = Duration::from_secs(10);

/// How the recorder's start went.
pub enum RecorderStart {
    /// It subscribed to the state service: it misses no sample.
    Subscribed,
    /// SIGINT/SIGTERM to the launcher meanwhile.
    Interrupted(Termination),
    /// It exited before subscribing: the run is refused.
    Failed(String),
    /// It did not subscribe in time; the run goes on, and the samples
    /// before it subscribes are not recorded.
    Late(String),
}

/// Waits until the recorder subscribes to the state service (so it misses
/// no sample), which the caller holds open. `others` is the number of
/// subscribers that were there before it started (tools, tests).
pub fn wait_for_recorder(
    node: &IpcNode,
    state_service: &StateService,
    recorder: &mut ChildProcess,
    others: usize,
) -> anyhow::Result<RecorderStart> {
    let start = Instant::now();
    loop {
        if let Some(signal) = termination_signal(node) {
            return Ok(RecorderStart::Interrupted(signal));
        }
        if subscribers_of(state_service) > others {
            return Ok(RecorderStart::Subscribed);
        }
        if let Some(status) = recorder.poll() {
            return Ok(RecorderStart::Failed(format!(
                "the recorder exited ({status}) before the run started (its error is printed above)"
            )));
        }
        if start.elapsed() > RECORDER_START_TIMEOUT {
            let why = format!(
                "the recorder did not subscribe within {RECORDER_START_TIMEOUT:?}; the first samples are not recorded"
            );
            eprintln!("warning: {why}; continuing");
            return Ok(RecorderStart::Late(why));
        }
        if !sleep(node, Duration::from_millis(10)) {
            // `sleep` consumed the signal; it was latched on the way.
            return Ok(RecorderStart::Interrupted(
                termination_received().unwrap_or(Termination::Terminate),
            ));
        }
    }
}

/// What the launcher saw of the recorder during the run.
#[derive(Debug, Default)]
pub struct RecorderWatch {
    /// It exited during the run: its status and the plant time of the
    /// newest sample then.
    pub died: Option<(ExitStatus, Option<f64>)>,
}

impl RecorderWatch {
    /// Polls the recorder; reports its death once, at once.
    pub fn check(&mut self, recorder: &mut ChildProcess, plant_time_s: Option<f64>) {
        if self.died.is_some() {
            return;
        }
        if let Some(status) = recorder.poll() {
            let at = plant_time_s.map_or(String::new(), |t| format!(" at t = {t:.3} s"));
            eprintln!(
                "warning: the recorder exited ({status}){at}; the run goes on, the rest of it is NOT recorded"
            );
            self.died = Some((status, plant_time_s));
        }
    }
}

/// Samples missing from the recording because the recorder did not
/// receive them (realtime: it fell behind and a subscriber buffer
/// overflowed), from the `recorder_summary` of its file
/// (`recorder::drops`; each gap is also a `samples_dropped` event).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct SamplesDropped {
    /// Over every checked topic.
    pub total: u64,
    /// Plant state samples.
    pub state: u64,
    /// Controller commands.
    pub command: u64,
    /// Plant ground truth.
    pub ground_truth: u64,
}

impl SamplesDropped {
    /// The counts in a `recorder_summary` metadata record; `None` if it
    /// has none (a recorder of an older build, or a file without summary).
    fn of(summary: &std::collections::BTreeMap<String, String>) -> Option<Self> {
        let count = |key: &str| summary.get(key).and_then(|v| v.parse::<u64>().ok());
        Some(Self {
            total: count("samples_dropped")?,
            state: count("state.dropped").unwrap_or(0),
            command: count("command.dropped").unwrap_or(0),
            ground_truth: count("ground_truth.dropped").unwrap_or(0),
        })
    }
}

/// What the launcher found of the recording after the run.
#[derive(Debug, Default)]
pub struct RecordingCheck {
    /// Why the run is not fully recorded, or `None` if it is.
    pub problem: Option<String>,
    /// Samples the recorder did not receive (`None`: its file has no
    /// summary to say).
    pub samples_dropped: Option<SamplesDropped>,
}

/// Whether the run is fully recorded: the recorder subscribed in time,
/// exited 0 after the run (`stopped`: its status and whether it had to be
/// killed), left a complete file, and dropped no sample.
pub fn recording_problem(
    mcap: &Path,
    stopped: (Option<ExitStatus>, bool),
    watch: &RecorderWatch,
    late: Option<String>,
    recorder_error: Option<&str>,
) -> RecordingCheck {
    let mut samples_dropped = None;
    let mut problems = Vec::new();
    problems.extend(late);
    let said = recorder_error.map_or(String::new(), |text| format!(": {text}"));
    match (watch.died, stopped) {
        (Some((status, at)), _) => {
            let at = at.map_or(String::new(), |t| format!(" at t = {t:.3} s"));
            problems.push(format!(
                "the recorder exited during the run ({status}){at}{said}"
            ));
        }
        (None, (_, true)) => problems.push(format!(
            "the recorder did not finish its file in time and was killed{said}"
        )),
        (None, (None, false)) => problems.push("the recorder's exit status is unknown".into()),
        (None, (Some(status), false)) if !status.success() => {
            problems.push(format!("the recorder failed ({status}){said}"))
        }
        (None, (Some(_), false)) => {}
    }
    let scan = recorder::scan::scan_file(mcap);
    if let Ok(scan) = &scan {
        samples_dropped = scan
            .metadata
            .get("recorder_summary")
            .and_then(SamplesDropped::of);
    }
    if let Some(dropped) = samples_dropped.filter(|d| d.total > 0) {
        problems.push(format!(
            "the recorder did not receive {} samples (state {}, command {}, ground truth {}: it fell behind; `samples_dropped` events in the file name each gap)",
            dropped.total, dropped.state, dropped.command, dropped.ground_truth
        ));
    }
    match scan {
        Err(error) => problems.push(error.to_string()),
        Ok(scan) if scan.is_complete() => {}
        Ok(scan) => {
            let recover = if scan.truncated {
                format!(
                    "; `minmax-mpc recorder recover {} OUT` writes a complete copy",
                    mcap.display()
                )
            } else {
                String::new()
            };
            problems.push(format!(
                "the file is incomplete ({}; {} messages readable){recover}",
                scan.error.as_deref().unwrap_or("no footer"),
                scan.messages()
            ));
        }
    }
    RecordingCheck {
        problem: (!problems.is_empty()).then(|| problems.join("; ")),
        samples_dropped,
    }
}

/// A file-size limit (`ulimit -f`) makes every write past it fail: the
/// recorder's file, and iceoryx2's shared-memory segments (several MB per
/// service), which every process sizes with `ftruncate`. Said up front so
/// that the errors that follow are understood.
pub fn warn_about_file_size_limit() {
    let mut limit = libc::rlimit {
        rlim_cur: 0,
        rlim_max: 0,
    };
    // SAFETY: getrlimit writes into the struct we own.
    let ok = unsafe { libc::getrlimit(libc::RLIMIT_FSIZE, &mut limit) } == 0;
    if ok && limit.rlim_cur != libc::RLIM_INFINITY {
        eprintln!(
            "warning: the file-size limit (ulimit -f) is {} bytes: a write past it fails (EFBIG) — iceoryx2's shared memory (several MB per service) and the recording must stay below it",
            limit.rlim_cur
        );
    }
}
