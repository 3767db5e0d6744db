//! The handshake: the run announces its scenario, the plant confirms what
//! it will do, and the controller compares the two.
//!
//! Without it a plant had to guess δ, the mode, x0, t_max, Θ and X, and a
//! plant that guessed wrong ended "reached" with no warning. Now:
//!
//! 1. The controller publishes a [`ScenarioAnnouncement`] on
//!    `mmpc/<run_id>/scenario` (history 1, so a plant that starts later
//!    still reads it): run id, model and its parameters (Θ, X, U, d_max), δ,
//!    mode, x0, t_max, watchdog timeout and [`CONTRACT_VERSION`].
//! 2. The plant publishes a [`PlantReport`] on `mmpc/<run_id>/plant/report`
//!    (history 1): the δ, mode, x0, watchdog timeout and contract version it
//!    *will use*, its name, kind and pid. The report is what the plant does,
//!    not an echo: a plant that cannot sample at the announced δ reports its
//!    own δ.
//! 3. The controller compares them ([`ScenarioAnnouncement::compare`]): a
//!    different version, mode, δ, dimension or a slower watchdog is a
//!    [`HandshakeMismatch`], published as the error event
//!    `handshake_mismatch`; from then on every sample is answered with a
//!    `STOP` and the launcher ends the run with exit code 6. A different x0
//!    is only a warning (`x0_differs`): a real robot starts where it stands.
//! 4. Every sample is checked against the announcement as well (`time_s =
//!    k δ`, the `LOCKSTEP` flag, `IN_TARGET` only inside Θ), so a plant that
//!    reports one thing and does another is refused too.
//!
//! Both payloads are fixed-size `#[repr(C)]` (no heap), so a foreign plant
//! reads them with a `ctypes.Structure`; offsets in `docs/plant-contract.md`.

use super::payloads::{text_of, truncate_utf8};
use super::ports::{create_node, IpcNode, PortOpenError, Sender};
use super::{HANDSHAKE_QOS, STATE_CAPACITY};
use crate::scenario::{ClockMode, Scenario};
use crate::unicycle::Formulas;
use iceoryx2::prelude::ZeroCopySend;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;
use thiserror::Error;

/// The contract version both sides must agree on. Bumped on any change of
/// rules a plant must follow (payload layouts have their own `.vN` names).
pub const CONTRACT_VERSION: u32 = 1;

/// `mode` value for realtime.
pub const MODE_REALTIME: u32 = 0;
/// `mode` value for lockstep.
pub const MODE_LOCKSTEP: u32 = 1;

/// The model whose Θ/X rules the announcement's `target_eps1`,
/// `target_eps2`, `state_radius` and the `LEFT_X` check follow (the
/// unicycle of Section VI); see [`ScenarioAnnouncement`].
pub const UNICYCLE_MODEL: &str = "unicycle";

/// Bytes of the run id field.
pub const RUN_ID_CAPACITY: usize = 64;
/// Bytes of the short text fields (model, plant name, disturbance).
pub const NAME_CAPACITY: usize = 32;

/// `time_s` must equal `sequence · δ` within this many seconds (plus
/// 1e-9 relative, for huge sequence numbers).
pub const TIME_TOLERANCE_S: f64 = 1e-6;

/// Launcher: a plant node that is gone (dead or left) for this long without
/// a new plant node appearing ends the run (`plant_lost`, exit 1). Long
/// enough for a supervisor to restart a plant, short against any t_max.
pub const PLANT_GRACE_S: f64 = 3.0;

/// Controller (realtime): no sample for this many δ is a `plant_stalled`
/// warning (and any jump of the sequence number a `sample_gap`).
pub const STALL_INTERVALS: f64 = 10.0;

/// Launcher: how long it waits, after seeing a `FINAL` sample, for the
/// controller's answer to it before stopping the controller.
pub const FINAL_ANSWER_TIMEOUT_S: f64 = 2.0;

/// How often the plant-side report publisher refreshes its connections, so
/// that a controller or recorder that starts later gets the report.
pub const REPORT_REFRESH: Duration = Duration::from_millis(100);

/// What kind of plant reports.
pub mod plant_kind {
    /// The project's simulator (`minmax-mpc plant`).
    pub const SIMULATOR: u32 = 1;
    /// Real hardware (or a stand-in for it).
    pub const HARDWARE: u32 = 2;
    /// Any other (e.g. a simulator in another language).
    pub const OTHER: u32 = 3;
}

fn put_text<const N: usize>(field: &mut [u8; N], text: &str) -> u32 {
    let bytes = truncate_utf8(text, N);
    field[..bytes.len()].copy_from_slice(bytes);
    bytes.len() as u32
}

fn mode_value(mode: ClockMode) -> u32 {
    match mode {
        ClockMode::Realtime => MODE_REALTIME,
        ClockMode::Lockstep => MODE_LOCKSTEP,
    }
}

/// The name of a `mode` value.
pub fn mode_name(mode: u32) -> &'static str {
    match mode {
        MODE_REALTIME => "realtime",
        MODE_LOCKSTEP => "lockstep",
        _ => "unknown",
    }
}

/// The run's scenario as the controller plans with it. Type name
/// `mmpc.Scenario.v1`, 264 bytes, alignment 8.
///
/// `model` says which rules the model-specific fields follow. For
/// [`UNICYCLE_MODEL`]: Θ is `‖(x, y)‖ ≤ target_eps1 ∧ |wrap(θ)| ≤
/// target_eps2` (`wrap` to `[−π, π)`), X is `‖(x, y)‖ ≤ state_radius`, and a
/// `LEFT_X` claim must be possible under the unicycle's speed bound
/// ([`ScenarioAnnouncement::left_x_claim_possible`]). For any other model
/// `target_eps1`, `target_eps2` and `state_radius` are NaN and `formulas`
/// is 0: a plant evaluates Θ and X with its own copy of the model `model`
/// names (the built-in simulator does), the controller checks an
/// `IN_TARGET` claim with its model, and a `LEFT_X` claim is not checked
/// against a speed bound. U: `[control_min, control_max]^control_dim`
/// (NaN if the components' bounds differ).
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("mmpc.Scenario.v1")]
pub struct ScenarioAnnouncement {
    /// [`CONTRACT_VERSION`].
    pub contract_version: u32,
    /// [`MODE_REALTIME`] or [`MODE_LOCKSTEP`].
    pub mode: u32,
    /// δ, seconds.
    pub delta_s: f64,
    /// t_max, seconds: the plant flags `TIME_LIMIT | FINAL` at the first
    /// `k` with `k δ ≥ t_max`, i.e. `k = ⌈t_max / δ⌉`.
    pub t_max_s: f64,
    /// Plant watchdog timeout, seconds (realtime).
    pub watchdog_timeout_s: f64,
    /// N (3 for the unicycle).
    pub state_dim: u32,
    /// M (2 for the unicycle).
    pub control_dim: u32,
    /// x0, first `state_dim` valid.
    pub x0: [f64; STATE_CAPACITY],
    /// Θ: position radius ε1, metres.
    pub target_eps1: f64,
    /// Θ: heading bound ε2, radians.
    pub target_eps2: f64,
    /// X: radius R, metres.
    pub state_radius: f64,
    /// Disturbance bound d_max.
    pub d_max: f64,
    /// Lower bound of every control component.
    pub control_min: f64,
    /// Upper bound of every control component.
    pub control_max: f64,
    /// Prediction horizon T_p, seconds (informative).
    pub prediction_horizon_s: f64,
    /// 0 corrected formulas, 1 literal.
    pub formulas: u32,
    /// Valid bytes of `run_id`.
    pub run_id_len: u32,
    /// The run id, UTF-8, zero-padded.
    pub run_id: [u8; RUN_ID_CAPACITY],
    /// The model name, UTF-8, zero-padded (`unicycle`).
    pub model: [u8; NAME_CAPACITY],
}

impl ScenarioAnnouncement {
    /// The announcement of `scenario` for any model: its name, x0 (the
    /// resolved one, `facts.x0`) and bounds from `facts`; the unicycle's
    /// fields (`target_eps1`, `target_eps2`, `state_radius`) are NaN and
    /// `formulas` 0 (a model with its own rules fills them in).
    pub fn for_model(scenario: &Scenario, facts: &ModelFacts<'_>) -> Self {
        let dim = facts.x0.len().min(STATE_CAPACITY);
        let mut x0 = [0.0; STATE_CAPACITY];
        x0[..dim].copy_from_slice(&facts.x0[..dim]);
        let mut announcement = Self {
            contract_version: CONTRACT_VERSION,
            mode: mode_value(scenario.mode),
            delta_s: facts.delta_s,
            t_max_s: scenario.t_max,
            watchdog_timeout_s: scenario.watchdog_timeout_s_for(facts.delta_s),
            state_dim: dim as u32,
            control_dim: facts.control_dim,
            x0,
            target_eps1: f64::NAN,
            target_eps2: f64::NAN,
            state_radius: f64::NAN,
            d_max: facts.d_max,
            control_min: facts.control_min,
            control_max: facts.control_max,
            prediction_horizon_s: facts.prediction_horizon_s,
            formulas: 0,
            run_id_len: 0,
            run_id: [0; RUN_ID_CAPACITY],
            model: [0; NAME_CAPACITY],
        };
        announcement.run_id_len = put_text(&mut announcement.run_id, &scenario.run_id);
        put_text(&mut announcement.model, facts.name);
        announcement
    }

    /// The announcement of `scenario` for the unicycle of Section VI.
    pub fn from_scenario(scenario: &Scenario) -> Self {
        let params = scenario.params();
        let mut x0 = [0.0; STATE_CAPACITY];
        x0[..3].copy_from_slice(&scenario.unicycle_x0());
        let mut announcement = Self {
            contract_version: CONTRACT_VERSION,
            mode: mode_value(scenario.mode),
            delta_s: params.delta,
            t_max_s: scenario.t_max,
            watchdog_timeout_s: scenario.watchdog_timeout_s(),
            state_dim: 3,
            control_dim: 2,
            x0,
            target_eps1: params.eps1,
            target_eps2: params.eps2,
            state_radius: params.radius,
            d_max: params.d_max,
            control_min: -1.0,
            control_max: 1.0,
            prediction_horizon_s: params.prediction_horizon,
            formulas: match params.formulas {
                Formulas::Corrected => 0,
                Formulas::Literal => 1,
            },
            run_id_len: 0,
            run_id: [0; RUN_ID_CAPACITY],
            model: [0; NAME_CAPACITY],
        };
        announcement.run_id_len = put_text(&mut announcement.run_id, &scenario.run_id);
        put_text(&mut announcement.model, UNICYCLE_MODEL);
        announcement
    }

    /// The run id ("" if not UTF-8).
    pub fn run_id(&self) -> &str {
        let len = (self.run_id_len as usize).min(RUN_ID_CAPACITY);
        text_of(&self.run_id[..len])
    }

    /// The model name.
    pub fn model(&self) -> &str {
        text_of(&self.model)
    }

    /// The announced mode is lockstep.
    pub fn lockstep(&self) -> bool {
        self.mode == MODE_LOCKSTEP
    }

    /// Compares a plant's report with this announcement. `Ok` carries the
    /// warnings that do not refuse the run (an x0 other than the
    /// scenario's).
    pub fn compare(&self, report: &PlantReport) -> Result<Option<String>, HandshakeMismatch> {
        if report.contract_version != self.contract_version {
            return Err(HandshakeMismatch::Version {
                plant: report.contract_version,
                run: self.contract_version,
            });
        }
        if report.mode != self.mode {
            return Err(HandshakeMismatch::Mode {
                plant: mode_name(report.mode),
                run: mode_name(self.mode),
            });
        }
        if report.state_dim != self.state_dim {
            return Err(HandshakeMismatch::StateDim {
                plant: report.state_dim,
                run: self.state_dim,
            });
        }
        let close = (report.delta_s - self.delta_s).abs() <= TIME_TOLERANCE_S * 1e-3;
        if !close {
            return Err(HandshakeMismatch::Delta {
                plant: report.delta_s,
                run: self.delta_s,
            });
        }
        if self.mode == MODE_REALTIME
            && (report.watchdog_timeout_s.is_nan()
                || report.watchdog_timeout_s > self.watchdog_timeout_s + TIME_TOLERANCE_S)
        {
            return Err(HandshakeMismatch::Watchdog {
                plant: report.watchdog_timeout_s,
                run: self.watchdog_timeout_s,
            });
        }
        let dim = (self.state_dim as usize).min(STATE_CAPACITY);
        let differs = report.x0[..dim]
            .iter()
            .zip(&self.x0[..dim])
            .any(|(a, b)| (a - b).is_nan() || (a - b).abs() > 1e-9);
        Ok(differs.then(|| {
            format!(
                "plant '{}' starts at x0 = {:?}, the scenario's x0 is {:?}",
                report.name(),
                &report.x0[..dim],
                &self.x0[..dim]
            )
        }))
    }

    /// The sequence number of the time-limit sample, `⌈t_max / δ⌉` (the
    /// plant flags `TIME_LIMIT | FINAL` there).
    pub fn final_sequence(&self) -> u64 {
        (self.t_max_s / self.delta_s).ceil() as u64
    }

    /// Whether a `TIME_LIMIT` claim on sample `sequence` is true: `k ≥
    /// ⌈t_max / δ⌉`, or `k δ ≥ t_max` within [`TIME_TOLERANCE_S`] (so a
    /// plant that compares times instead of numbers is not refused for a
    /// rounding difference).
    pub fn time_limit_claim_holds(&self, sequence: u64) -> bool {
        sequence >= self.final_sequence()
            || sequence as f64 * self.delta_s >= self.t_max_s - TIME_TOLERANCE_S
    }

    /// Whether a `LEFT_X` claim ("the state left X in the previous
    /// interval") is possible for the sampled `state`: the unicycle moves at
    /// most `v_max δ` in an interval, `v_max = (1 + d_max) · 2 · max|u|`, so
    /// a state that left X (`‖(x, y)‖ > R`) during the interval is at least
    /// `R − v_max δ` from the origin at its end. A state nearer the origin
    /// cannot have left X.
    ///
    /// Only for [`UNICYCLE_MODEL`]: another model's claim is always
    /// possible (the announcement carries no speed bound for it).
    pub fn left_x_claim_possible(&self, state: &[f64]) -> bool {
        if self.model() != UNICYCLE_MODEL {
            return true;
        }
        let [x, y, ..] = state else {
            return false;
        };
        let u_max = self.control_min.abs().max(self.control_max.abs());
        let reach = (1.0 + self.d_max) * 2.0 * u_max * self.delta_s;
        x.hypot(*y) >= self.state_radius - reach - TIME_TOLERANCE_S
    }

    /// `time_s` of sample `sequence` is `sequence · δ` (within
    /// [`TIME_TOLERANCE_S`] + 1e-9 relative).
    pub fn time_matches(&self, sequence: u64, time_s: f64) -> bool {
        let expected = sequence as f64 * self.delta_s;
        (time_s - expected).abs() <= TIME_TOLERANCE_S + 1e-9 * expected.abs()
    }
}

/// What [`ScenarioAnnouncement::for_model`] needs to know of the model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModelFacts<'a> {
    /// The registered model's name.
    pub name: &'a str,
    /// The run's start state, one number per state component.
    pub x0: &'a [f64],
    /// δ, seconds.
    pub delta_s: f64,
    /// M.
    pub control_dim: u32,
    /// The lower bound of every control component (NaN if they differ).
    pub control_min: f64,
    /// The upper bound of every control component (NaN if they differ).
    pub control_max: f64,
    /// The disturbance bound (the smallest component bound).
    pub d_max: f64,
    /// T_p = N_p δ, seconds.
    pub prediction_horizon_s: f64,
}

/// A plant's report and the announcement disagree: the run is refused.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum HandshakeMismatch {
    /// Contract versions differ.
    #[error("contract_version: the plant speaks {plant}, the run {run}")]
    Version {
        /// The plant's.
        plant: u32,
        /// The run's.
        run: u32,
    },
    /// Modes differ.
    #[error("mode: the plant runs {plant}, the run is {run}")]
    Mode {
        /// The plant's.
        plant: &'static str,
        /// The run's.
        run: &'static str,
    },
    /// δ differs.
    #[error("delta: the plant samples every {plant} s, the controller plans with {run} s")]
    Delta {
        /// The plant's.
        plant: f64,
        /// The run's.
        run: f64,
    },
    /// The state dimension differs.
    #[error("state_dim: the plant has {plant}, the model {run}")]
    StateDim {
        /// The plant's.
        plant: u32,
        /// The run's.
        run: u32,
    },
    /// The plant's watchdog is slower than the scenario's (or NaN).
    #[error("watchdog_timeout: the plant's is {plant} s, the run allows at most {run} s")]
    Watchdog {
        /// The plant's.
        plant: f64,
        /// The run's.
        run: f64,
    },
}

/// What a plant will do. Type name `mmpc.PlantReport.v1`, 168 bytes,
/// alignment 8.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("mmpc.PlantReport.v1")]
pub struct PlantReport {
    /// The contract version the plant follows.
    pub contract_version: u32,
    /// [`MODE_REALTIME`] or [`MODE_LOCKSTEP`]: how the plant will clock.
    pub mode: u32,
    /// The δ the plant samples with, seconds.
    pub delta_s: f64,
    /// The plant's first state, first `state_dim` valid.
    pub x0: [f64; STATE_CAPACITY],
    /// N.
    pub state_dim: u32,
    /// [`plant_kind`] value.
    pub kind: u32,
    /// The plant's process id.
    pub pid: u32,
    /// Valid bytes of `name`.
    pub name_len: u32,
    /// The plant's name, UTF-8, zero-padded.
    pub name: [u8; NAME_CAPACITY],
    /// The disturbance the plant applies, UTF-8 (`none`, `const:0.1`,
    /// `random:7`; `unknown` for a real plant).
    pub disturbance: [u8; NAME_CAPACITY],
    /// The watchdog timeout the plant enforces, seconds (realtime).
    pub watchdog_timeout_s: f64,
}

impl PlantReport {
    /// A report of this process (`pid` filled in).
    pub fn new(
        name: &str,
        kind: u32,
        mode: ClockMode,
        delta_s: f64,
        x0: &[f64],
        watchdog_timeout_s: f64,
        disturbance: &str,
    ) -> Self {
        let mut report = Self {
            contract_version: CONTRACT_VERSION,
            mode: mode_value(mode),
            delta_s,
            x0: [0.0; STATE_CAPACITY],
            state_dim: x0.len().min(STATE_CAPACITY) as u32,
            kind,
            pid: std::process::id(),
            name_len: 0,
            name: [0; NAME_CAPACITY],
            disturbance: [0; NAME_CAPACITY],
            watchdog_timeout_s,
        };
        let n = x0.len().min(STATE_CAPACITY);
        report.x0[..n].copy_from_slice(&x0[..n]);
        report.name_len = put_text(&mut report.name, name);
        put_text(&mut report.disturbance, disturbance);
        report
    }

    /// The plant's name.
    pub fn name(&self) -> &str {
        let len = (self.name_len as usize).min(NAME_CAPACITY);
        text_of(&self.name[..len])
    }

    /// The disturbance text.
    pub fn disturbance(&self) -> &str {
        text_of(&self.disturbance)
    }

    /// The kind's name.
    pub fn kind_name(&self) -> &'static str {
        match self.kind {
            plant_kind::SIMULATOR => "simulator",
            plant_kind::HARDWARE => "hardware",
            plant_kind::OTHER => "other",
            _ => "unknown",
        }
    }

    /// One line for people: what the plant will do.
    pub fn describe(&self) -> String {
        let dim = (self.state_dim as usize).min(STATE_CAPACITY);
        format!(
            "plant '{}' ({}, pid {}): {} mode, δ = {} s, x0 = {:?}, disturbance {}, watchdog {} s, contract v{}",
            self.name(),
            self.kind_name(),
            self.pid,
            mode_name(self.mode),
            self.delta_s,
            &self.x0[..dim],
            self.disturbance(),
            self.watchdog_timeout_s,
            self.contract_version
        )
    }
}

/// The plant side of the handshake: publishes the report and keeps it
/// available (history 1) to subscribers that join later — a controller or
/// recorder that starts after the plant, or restarts.
///
/// A publisher delivers its history to a new subscriber only when it
/// refreshes its connections, so a thread does that every
/// [`REPORT_REFRESH`]. The thread has its own iceoryx2 node (ports are not
/// `Send`), named `mmpc-handshake/<run_id>/plant` — outside the run's
/// liveness names, so it is not mistaken for a peer. It never waits on a
/// node, so it never consumes the process's SIGINT/SIGTERM. Dropping the
/// guard stops the thread.
pub struct ReportPublisher {
    stop: Arc<AtomicBool>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl ReportPublisher {
    /// Publishes `report` for run `run_id` and keeps it available.
    pub fn start(run_id: &str, report: PlantReport) -> Result<Self, PortOpenError> {
        let names = super::ServiceNames::new(run_id).map_err(|source| PortOpenError::RunId {
            run_id: run_id.to_string(),
            source,
        })?;
        let stop = Arc::new(AtomicBool::new(false));
        let (ready_tx, ready_rx) = std::sync::mpsc::channel();
        let node_name = format!("mmpc-handshake/{run_id}/plant");
        let thread_stop = Arc::clone(&stop);
        let thread = std::thread::Builder::new()
            .name("plant-report".into())
            .spawn(move || {
                let opened = create_node(&node_name).and_then(|node| {
                    let sender =
                        Sender::<PlantReport>::open(&node, &names.plant_report, &HANDSHAKE_QOS)?;
                    Ok((node, sender))
                });
                let (_node, sender) = match opened {
                    Ok(pair) => {
                        let _ = ready_tx.send(Ok(()));
                        pair
                    }
                    Err(error) => {
                        let _ = ready_tx.send(Err(error));
                        return;
                    }
                };
                let _ = sender.send(report);
                let mut subscribers = sender.subscriber_count();
                while !thread_stop.load(Ordering::Relaxed) {
                    std::thread::sleep(REPORT_REFRESH);
                    let _ = sender.update_connections();
                    let now = sender.subscriber_count();
                    if now != subscribers {
                        let _ = sender.notify();
                        subscribers = now;
                    }
                }
            })
            .map_err(|source| PortOpenError::Thread {
                role: "plant-report",
                source,
            })?;
        let opened = ready_rx.recv().unwrap_or(Err(PortOpenError::ThreadEnded {
            role: "plant-report",
        }));
        let guard = Self {
            stop,
            thread: Some(thread),
        };
        opened.map(|()| guard)
    }
}

impl Drop for ReportPublisher {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(thread) = self.thread.take() {
            let _ = thread.join();
        }
    }
}

/// Reads the run's announcement if one is available within `timeout` (a
/// plant that needs δ, x0 and Θ from the run calls this before its first
/// sample). `None` if no controller announced within `timeout`.
pub fn read_announcement(
    node: &IpcNode,
    run_id: &str,
    timeout: Duration,
) -> Result<Option<ScenarioAnnouncement>, PortOpenError> {
    let names = super::ServiceNames::new(run_id).map_err(|source| PortOpenError::RunId {
        run_id: run_id.to_string(),
        source,
    })?;
    let receiver = super::ports::Receiver::<ScenarioAnnouncement>::open(
        node,
        &names.scenario,
        &HANDSHAKE_QOS,
    )?;
    let deadline = std::time::Instant::now() + timeout;
    loop {
        let mut newest = None;
        while let Ok(Some(value)) = receiver.receive() {
            newest = Some(value);
        }
        if newest.is_some() {
            return Ok(newest);
        }
        let now = std::time::Instant::now();
        if now >= deadline {
            return Ok(None);
        }
        if receiver.wait((deadline - now).min(REPORT_REFRESH)).is_err() {
            return Ok(None);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pair(mode: ClockMode) -> (ScenarioAnnouncement, PlantReport) {
        let scenario = Scenario {
            run_id: "hs".into(),
            mode,
            ..Scenario::default()
        };
        let announcement = ScenarioAnnouncement::from_scenario(&scenario);
        let report = PlantReport::new(
            "sim",
            plant_kind::SIMULATOR,
            mode,
            announcement.delta_s,
            &scenario.unicycle_x0(),
            scenario.watchdog_timeout_s(),
            "none",
        );
        (announcement, report)
    }

    #[test]
    fn a_faithful_report_matches() {
        let (a, r) = pair(ClockMode::Realtime);
        assert_eq!(a.compare(&r), Ok(None));
        assert_eq!(a.run_id(), "hs");
        assert_eq!(a.model(), "unicycle");
        assert!(r.describe().contains("realtime mode"));
    }

    /// Each field that must agree, broken alone, gives its own mismatch.
    #[test]
    fn each_mismatch_is_named() {
        let (a, good) = pair(ClockMode::Realtime);
        let mut delta = good;
        delta.delta_s = 0.03;
        let mut mode = good;
        mode.mode = MODE_LOCKSTEP;
        let mut version = good;
        version.contract_version = 0;
        let mut dim = good;
        dim.state_dim = 2;
        let mut watchdog = good;
        watchdog.watchdog_timeout_s = f64::NAN;
        for (report, field) in [
            (delta, "delta"),
            (mode, "mode"),
            (version, "contract_version"),
            (dim, "state_dim"),
            (watchdog, "watchdog_timeout"),
        ] {
            let error = a.compare(&report).unwrap_err();
            assert!(error.to_string().starts_with(field), "{error}");
        }
        // A lockstep run has no watchdog to compare.
        let (a, mut r) = pair(ClockMode::Lockstep);
        r.watchdog_timeout_s = 10.0;
        assert_eq!(a.compare(&r), Ok(None));
    }

    /// The unicycle's speed-bound rule for `LEFT_X` claims is the
    /// unicycle's only: another model's announcement does not apply it.
    #[test]
    fn the_left_x_rule_applies_to_the_unicycle_only() {
        let (unicycle, _) = pair(ClockMode::Lockstep);
        assert!(!unicycle.left_x_claim_possible(&[0.0, 0.0, 0.0]));
        let scenario = Scenario {
            run_id: "hs".into(),
            ..Scenario::default()
        };
        let other = ScenarioAnnouncement::for_model(
            &scenario,
            &ModelFacts {
                name: "double_integrator",
                x0: &[-1.5, 0.0],
                delta_s: 0.05,
                control_dim: 1,
                control_min: -1.0,
                control_max: 1.0,
                d_max: 0.25,
                prediction_horizon_s: 3.0,
            },
        );
        assert_eq!(
            (other.model(), other.state_dim, other.control_dim),
            ("double_integrator", 2, 1)
        );
        assert!(other.target_eps1.is_nan() && other.state_radius.is_nan());
        assert_eq!(other.watchdog_timeout_s, 0.1);
        assert!(other.left_x_claim_possible(&[0.0, 0.0]));
    }

    #[test]
    fn another_x0_is_a_warning_not_a_refusal() {
        let (a, mut r) = pair(ClockMode::Lockstep);
        r.x0[0] += 0.1;
        assert!(a.compare(&r).unwrap().unwrap().contains("x0"));
    }

    #[test]
    fn time_must_be_k_delta() {
        let (a, _) = pair(ClockMode::Realtime);
        assert!(a.time_matches(0, 0.0));
        assert!(a.time_matches(60, 60.0 * a.delta_s));
        assert!(!a.time_matches(60, 60.0 * 0.03));
        assert!(!a.time_matches(1, 0.0));
        let huge = u64::MAX - 7;
        assert!(a.time_matches(huge, huge as f64 * a.delta_s));
    }
}
