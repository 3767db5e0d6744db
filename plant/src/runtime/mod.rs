//! The plant runtime: everything safety-critical about being a plant, with
//! the hardware behind a [`PlantDriver`].
//!
//! Why a runtime: the contract's plant rules (the watchdog, the command
//! checks, the realtime deadlines or the lockstep hand-off, the flags, the
//! end-of-run stop, liveness, statistics and events) are the same for the
//! simulator and for any robot, and each is easy to get subtly wrong. As in
//! ros2_control, where the controller manager owns the loop and a hardware
//! component only implements `read` and `write`, the runtime owns the loop
//! and a driver only reads the state, applies a control and stops. The
//! simulator ([`crate::simulator::Simulator`]) is one driver;
//! `examples/udp_robot` is another, for a robot behind a UDP link.
//!
//! Lifecycle (each process goes create → start → step → stop):
//!
//! * **create** — [`Runtime::new`]: checks that the driver can run in the
//!   clock mode (a [`DriverTiming::WallClock`] driver cannot run lockstep).
//! * **start** — [`Runtime::start`]: the driver's `on_start`, then the
//!   scenario confirmation (the one place a plant confirms the run's
//!   scenario; see [`Runtime::confirm_scenario`]), then the `started`
//!   event. Realtime then waits for a controller before starting its clock.
//! * **step** — [`realtime`] samples against absolute deadlines
//!   `start + k δ` from an injected [`Clock`]; [`lockstep`] advances only
//!   on the answer to the current sample, so a simulator run is bit-identical
//!   to the single-process `sim`. Both build samples and check commands
//!   through [`Runtime`], so they differ only in *when* they step.
//! * **stop** — a final sample flagged `FINAL`, a short wait for its stop
//!   answer, then [`PlantDriver::stop`] on every way out (also on a signal or
//!   an error), statistics, and the ports stay open for a linger so the
//!   recorder reads the final sample ([`Runtime::finish`]).
//!
//! [`run_plant`] does all of it for a process: scenario, node, ports, mode
//! (the unicycle; [`run_plant_with`] for any model's design).
//!
//! The runtime is generic over the model's dimensions (`N`, `M`, `P`,
//! default the unicycle's) and its design (`Mo`), so a simulated plant of
//! any registered system runs the same loop, monomorphised.
//!
//! ```no_run
//! use plant::runtime::{run_plant, RunOptions};
//! use plant::simulator::Simulator;
//! use shared::disturbance::DisturbanceSpec;
//! use shared::scenario::Scenario;
//! use shared::unicycle::Unicycle;
//!
//! let scenario = Scenario::for_process(None, "demo-1")?;
//! let model = Unicycle::new(scenario.params())?;
//! let [x, y, theta] = scenario.unicycle_x0();
//! let x0 = Unicycle::state(x, y, theta);
//! let driver = Simulator::new(model, DisturbanceSpec::None, x0);
//! let stats = run_plant(&scenario, driver, &RunOptions::default())?;
//! println!("{:?}", stats.outcome);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod clock;
mod driver;
mod io;
pub mod lockstep;
pub mod realtime;
#[cfg(test)]
mod tests;

pub use clock::{Clock, ManualClock, WallClock};
pub use driver::{
    DriverContext, DriverIdentity, DriverTiming, IntervalTruth, Measurement, PlantDriver,
};
pub use io::{ContractIo, IpcIo, PeerReport, PlantPorts};

use crate::command_check::check_command;
use crate::stats::{LatencyLog, Outcome, PlantStats};
use crate::watchdog::Held;
use shared::contract::liveness::Liveness;
use shared::contract::ports::{create_run_node, PortIoError, PortOpenError};
use shared::contract::{
    state_flags, Command, Event, EventCode, EventLevel, EventSource, GroundTruth, PlantReport,
    ServiceNames, StateSample,
};
use shared::model::{BangBangDesign, Control, State};
use shared::scenario::{ClockMode, Scenario};
use shared::unicycle::Unicycle;
use std::time::Duration;
use thiserror::Error;

/// How long the plant keeps its ports open after the final sample.
pub const FINAL_LINGER: Duration = Duration::from_millis(300);

/// Settings of one plant run.
#[derive(Debug, Clone, Copy)]
pub struct PlantSettings {
    /// Stop after this many intervals (`⌈t_max / δ⌉`, as `sim`).
    pub max_steps: u64,
    /// Watchdog timeout, seconds (realtime).
    pub watchdog_timeout_s: f64,
    /// Write the IPC latency histogram into the stats (`--stats-raw`).
    pub raw_latencies: bool,
    /// Do not end the run in Θ (benchmarks: a fixed number of samples).
    pub ignore_target: bool,
    /// Realtime: the last stretch before each sampling instant is spent
    /// polling the clock (and the commands) instead of sleeping, which
    /// takes the OS's wake-up latency out of the instant (`--spin-us`).
    /// Zero: sleep to the instant.
    pub spin_before_instant: Duration,
}

impl PlantSettings {
    /// The settings a scenario implies for a model sampling every `delta_s`.
    pub fn of(scenario: &Scenario, delta_s: f64) -> Self {
        Self {
            max_steps: (scenario.t_max / delta_s).ceil() as u64,
            watchdog_timeout_s: scenario.watchdog_timeout_s_for(delta_s),
            raw_latencies: false,
            ignore_target: false,
            spin_before_instant: Duration::ZERO,
        }
    }
}

/// A plant run could not go on.
#[derive(Debug, Error)]
pub enum RunError {
    /// The services of the run cannot be opened.
    #[error("opening the plant's services: {0}")]
    Open(#[from] PortOpenError),
    /// Sending or receiving on a service failed.
    #[error(transparent)]
    Port(#[from] PortIoError),
    /// The driver failed (in `on_start`, `read_state`, `apply` or `stop`).
    #[error("plant driver: {0}")]
    Driver(Box<dyn std::error::Error + Send + Sync>),
    /// The driver cannot run in the scenario's clock mode.
    #[error("mode = {mode:?}: a wall-clock driver (real hardware) runs only in realtime")]
    ModeUnsupported {
        /// The scenario's mode.
        mode: ClockMode,
    },
}

/// How a sample was answered.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Answer<const M: usize = 2> {
    /// A valid command or stop command for the sample.
    Accepted(Held<M>),
    /// A command for the sample that the plant rejected (holds zero).
    Rejected,
}

/// What publishing the current sample did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Published {
    /// Sample `k` is out; the run goes on.
    Sample,
    /// Sample `k` is out and is the final one.
    Final(Outcome),
    /// The driver had no measurement: no sample `k` (the sequence skips it).
    Lost,
}

/// The runtime of one plant run: a driver, the contract I/O, a clock, and
/// the model's design (Θ, X, U, δ) the run's rules are checked with. The
/// bounds (`D: PlantDriver<N, M, P>`, `I: ContractIo`, `C: Clock`,
/// `Mo: BangBangDesign<N, M, P>`) are on its impl blocks, one here and one
/// per mode ([`lockstep`], [`realtime`]).
pub struct Runtime<
    D,
    I,
    C = WallClock,
    Mo = Unicycle,
    const N: usize = 3,
    const M: usize = 2,
    const P: usize = 1,
> {
    driver: D,
    io: I,
    clock: C,
    model: Mo,
    settings: PlantSettings,
    mode: ClockMode,
    stats: PlantStats,
    latencies: LatencyLog,
    started: Duration,
    /// When the current sample was published (round-trip measurement).
    sent_at: Duration,
    /// `k` of the current sample.
    k: u64,
    /// Flags describing the control held over the previous interval.
    previous_interval_flags: u32,
    left_x: bool,
    stopped: bool,
    /// The run's scenario, if the runtime was given one (for the start
    /// phase's confirmation).
    scenario: Option<Scenario>,
}

impl<D, I, C, Mo, const N: usize, const M: usize, const P: usize> Runtime<D, I, C, Mo, N, M, P>
where
    D: PlantDriver<N, M, P>,
    I: ContractIo,
    C: Clock,
    Mo: BangBangDesign<N, M, P>,
{
    /// A runtime about to start; `Err` if the driver cannot run in `mode`.
    pub fn new(
        driver: D,
        io: I,
        clock: C,
        model: Mo,
        settings: PlantSettings,
        mode: ClockMode,
    ) -> Result<Self, RunError> {
        if D::TIMING == DriverTiming::WallClock && mode == ClockMode::Lockstep {
            return Err(RunError::ModeUnsupported { mode });
        }
        let now = clock.now();
        Ok(Self {
            driver,
            io,
            model,
            settings,
            mode,
            stats: PlantStats::empty(N),
            latencies: LatencyLog::new(),
            clock,
            started: now,
            sent_at: now,
            k: 0,
            previous_interval_flags: 0,
            left_x: false,
            stopped: false,
            scenario: None,
        })
    }

    /// Gives the runtime the run's scenario, which the start phase confirms
    /// (see [`Runtime::confirm_scenario`]).
    pub fn with_scenario(mut self, scenario: &Scenario) -> Self {
        self.scenario = Some(scenario.clone());
        self
    }

    /// Start phase: the driver's `on_start`, the scenario confirmation,
    /// the `started` event.
    pub fn start(&mut self) -> Result<(), RunError> {
        self.with_driver(|driver, context| driver.on_start(context))?;
        self.confirm_scenario()?;
        let delta = self.delta();
        self.event(
            EventLevel::Info,
            EventCode::Started,
            &format!("plant started ({:?}, δ = {delta:.6} s)", self.mode),
        );
        Ok(())
    }

    /// Where the plant confirms the run's scenario before its first sample:
    /// it publishes its [`PlantReport`] — what it will do: the mode, δ and
    /// watchdog timeout it runs with, the scenario's x0, and the driver's
    /// [`identity`](PlantDriver::identity) — on `mmpc/<run_id>/plant/report`
    /// (kept available to late subscribers for the whole run). The
    /// controller compares it with the scenario it announced and refuses a
    /// mismatch. Every driver gets this, the simulator and
    /// `examples/udp_robot` alike. Without a scenario
    /// ([`Runtime::with_scenario`] not called: unit tests) nothing is sent.
    fn confirm_scenario(&mut self) -> Result<(), RunError> {
        let Some(scenario) = self.scenario.as_ref() else {
            return Ok(());
        };
        let identity = self.driver.identity();
        let disturbance = identity.disturbance.unwrap_or_else(|| match D::TIMING {
            DriverTiming::Simulated => scenario.disturbance.clone(),
            DriverTiming::WallClock => "unknown".to_string(),
        });
        let report = PlantReport::new(
            &identity.name,
            identity.kind,
            self.mode,
            self.model.sampling_interval(),
            &scenario.x0,
            self.settings.watchdog_timeout_s,
            &disturbance,
        );
        let run_id = scenario.run_id.clone();
        self.io.publish_report(&run_id, report)?;
        Ok(())
    }

    /// Runs the whole run in the scenario's mode and returns the report;
    /// the driver is stopped on every way out.
    pub fn run(mut self, linger: Duration) -> Result<PlantStats, RunError> {
        let result = self.start().and_then(|()| match self.mode {
            ClockMode::Lockstep => self.run_lockstep(),
            ClockMode::Realtime => self.run_realtime(),
        });
        let stopped = self.stop_driver();
        result?;
        stopped?;
        Ok(self.finish(linger))
    }

    /// Calls the driver with a context for the current sample; its events
    /// go out as plant events of that sample.
    fn with_driver<T>(
        &mut self,
        call: impl FnOnce(&mut D, &mut DriverContext<'_>) -> Result<T, D::Error>,
    ) -> Result<T, RunError> {
        let (time_s, sequence) = (self.time_s(), self.k);
        let io = &mut self.io;
        let mut sink = |level: EventLevel, code: EventCode, text: &str| {
            io.send_event(Event::new(
                EventSource::Plant,
                level,
                code,
                time_s,
                sequence,
                text,
            ));
        };
        let mut context = DriverContext {
            sequence,
            time_s,
            delta_s: self.model.sampling_interval(),
            events: &mut sink,
        };
        call(&mut self.driver, &mut context).map_err(|e| RunError::Driver(Box::new(e)))
    }

    /// Stops the driver (once; later calls do nothing) and shuts it down.
    pub fn stop_driver(&mut self) -> Result<(), RunError> {
        if self.stopped {
            return Ok(());
        }
        self.stopped = true;
        let result = self.with_driver(|driver, context| driver.stop(context));
        self.driver.on_shutdown();
        result
    }

    /// δ, seconds.
    pub fn delta(&self) -> f64 {
        self.model.sampling_interval()
    }

    /// `k` of the current sample.
    pub fn sequence(&self) -> u64 {
        self.k
    }

    /// `t_k = k δ`, seconds (the same product as the simulator's).
    pub fn time_s(&self) -> f64 {
        self.k as f64 * self.model.sampling_interval()
    }

    /// The clock.
    pub fn clock(&self) -> &C {
        &self.clock
    }

    /// The contract I/O.
    pub fn io(&mut self) -> &mut I {
        &mut self.io
    }

    /// The driver.
    pub fn driver(&self) -> &D {
        &self.driver
    }

    /// Checks the run's peers if due; `true` if a controller appeared.
    pub fn check_peers(&mut self) -> bool {
        let (time_s, k) = (self.time_s(), self.k);
        self.io.check_peers(time_s, k).controller_appeared
    }

    /// A termination signal was received, or the launcher is gone.
    pub fn terminated(&mut self) -> bool {
        self.io.terminated()
    }

    /// The flags of the current sample, and whether it ends the run.
    fn current_flags(&self, x: &State<N>) -> (u32, Option<Outcome>) {
        let mut flags = self.previous_interval_flags;
        if self.mode == ClockMode::Lockstep {
            flags |= state_flags::LOCKSTEP;
        }
        let mut outcome = None;
        if self.left_x {
            flags |= state_flags::LEFT_X | state_flags::FINAL;
            outcome = Some(Outcome::LeftX);
        } else if !self.settings.ignore_target && self.model.in_target(x) {
            flags |= state_flags::IN_TARGET | state_flags::FINAL;
            outcome = Some(Outcome::Reached);
        } else if self.k >= self.settings.max_steps {
            flags |= state_flags::TIME_LIMIT | state_flags::FINAL;
            outcome = Some(Outcome::TimeLimit);
        }
        (flags, outcome)
    }

    /// Restarts the wall clock of the statistics (when the run starts).
    pub fn mark_start(&mut self) {
        self.started = self.clock.now();
    }

    /// Reads the driver and publishes sample `k`.
    pub fn publish_sample(&mut self) -> Result<Published, RunError> {
        let x = match self.with_driver(|driver, context| driver.read_state(context))? {
            Measurement::Fresh(x) => x,
            Measurement::Lost { reason } => {
                self.stats.measurements_lost += 1;
                let lost = self.stats.measurements_lost;
                self.event(
                    EventLevel::Warn,
                    EventCode::MeasurementLost,
                    &format!(
                        "no measurement for sample {}: {reason} (lost {lost})",
                        self.k
                    ),
                );
                return Ok(Published::Lost);
            }
        };
        let x = if self.model.is_normalized(&x) {
            x
        } else {
            self.model.normalize_state(&x)
        };
        if D::TIMING == DriverTiming::WallClock
            && !(x.iter().all(|v| v.is_finite()) && self.model.satisfies_state_constraint(&x))
        {
            // Only a simulator knows the whole interval; a robot's
            // constraint is checked at its samples.
            self.left_x = true;
        }
        let (flags, outcome) = self.current_flags(&x);
        let mut sample = StateSample {
            sequence: self.k,
            time_s: self.time_s(),
            state: [0.0; shared::contract::STATE_CAPACITY],
            state_dim: N as u32,
            flags,
            overruns: self.stats.overruns,
        };
        sample.state[..N].copy_from_slice(x.as_slice());
        self.sent_at = self.clock.now();
        shared::timeline::stamp(shared::timeline::Stage::Publish, self.k);
        self.io.send_state(sample)?;
        self.stats.samples += 1;
        self.stats.t_final_s = sample.time_s;
        // Copied into the vector allocated at the start: no allocation.
        self.stats.x_final.clear();
        self.stats.x_final.extend_from_slice(x.as_slice());
        let Some(outcome) = outcome else {
            return Ok(Published::Sample);
        };
        self.stats.outcome = outcome;
        let code = match outcome {
            Outcome::Reached => EventCode::TargetReached,
            Outcome::LeftX => EventCode::LeftStateConstraint,
            _ => EventCode::TimeLimit,
        };
        self.event(
            EventLevel::Info,
            code,
            &format!("final sample at t = {:.4} s", sample.time_s),
        );
        Ok(Published::Final(outcome))
    }

    /// Checks a received command against `U`; counts and reports rejections.
    pub fn check(&mut self, command: &Command) -> Answer<M> {
        let model = &self.model;
        match check_command::<M>(command, &model.control_min(), &model.control_max()) {
            Ok(held) => {
                if held == Held::Stop {
                    self.stats.stop_commands += 1;
                }
                Answer::Accepted(held)
            }
            Err(rejection) => {
                self.stats.rejected_commands += 1;
                self.event(
                    EventLevel::Warn,
                    rejection.code(),
                    &format!(
                        "rejected the command answering sample {}: {rejection}; holding u = 0",
                        command.answers_sequence
                    ),
                );
                Answer::Rejected
            }
        }
    }

    /// Counts and reports a command that answers another sample (ignored).
    pub fn note_stale(&mut self, text: &str) {
        self.stats.stale_commands += 1;
        self.event(EventLevel::Warn, EventCode::CommandStale, text);
    }

    /// Hands `control` to a wall-clock driver: hold it from now on.
    pub fn hold_now(&mut self, control: &Control<M>) -> Result<(), RunError> {
        self.with_driver(|driver, context| driver.apply(control, context))?;
        Ok(())
    }

    /// Ends interval `k`: a simulated driver integrates it with `control`
    /// (and the ground truth is published); a wall-clock driver has held
    /// its controls already. `interval_flags` describe what was held; the
    /// next sample carries them.
    pub fn end_interval(
        &mut self,
        control: &Control<M>,
        interval_flags: u32,
    ) -> Result<(), RunError> {
        if D::TIMING == DriverTiming::Simulated {
            let truth = self.with_driver(|driver, context| driver.apply(control, context))?;
            if let Some(truth) = truth {
                self.stats.cost += truth.running_cost;
                self.left_x = !truth.stayed_in_state_constraint;
                let mut ground_truth = GroundTruth {
                    sequence: self.k,
                    time_s: self.time_s(),
                    disturbance: [0.0; 4],
                    disturbance_dim: P as u32,
                    control_dim: M as u32,
                    control_applied: [0.0; 4],
                    running_cost: truth.running_cost,
                };
                ground_truth.disturbance[..P].copy_from_slice(truth.disturbance.as_slice());
                ground_truth.control_applied[..M].copy_from_slice(control.as_slice());
                self.io.send_ground_truth(ground_truth)?;
            }
        }
        self.previous_interval_flags = interval_flags;
        self.k += 1;
        Ok(())
    }

    /// Publishes an event about the current sample (best effort).
    pub fn event(&mut self, level: EventLevel, code: EventCode, text: &str) {
        use shared::timeline::{span, Stage};
        span(Stage::EventBegin, Stage::EventEnd, || {
            let event = Event::new(EventSource::Plant, level, code, self.time_s(), self.k, text);
            self.io.send_event(event);
        });
    }

    /// Mutable counters.
    pub fn stats_mut(&mut self) -> &mut PlantStats {
        &mut self.stats
    }

    /// The counters so far.
    pub fn stats(&self) -> &PlantStats {
        &self.stats
    }

    /// Records the latency of the first command answering the current
    /// sample (from its publication to now).
    pub fn record_latency(&mut self, compute_us: f64) {
        shared::timeline::stamp(shared::timeline::Stage::Receive, self.k);
        let round_trip = self.clock.now().saturating_sub(self.sent_at);
        self.latencies
            .push(round_trip.as_secs_f64() * 1e6, compute_us);
    }

    /// The settings.
    pub fn settings(&self) -> &PlantSettings {
        &self.settings
    }

    /// Ends the run: summarises the latencies, reports them, keeps the
    /// ports open for `linger` (unless interrupted: a subscriber cannot read
    /// the samples of a publisher that has gone, so this gives the recorder
    /// and the launcher time to read the final sample) and returns the
    /// report.
    pub fn finish(mut self, linger: Duration) -> PlantStats {
        let raw = self.settings.raw_latencies;
        self.stats.wall_s = self.clock.now().saturating_sub(self.started).as_secs_f64();
        self.stats.cpu_s = crate::stats::process_cpu_seconds();
        self.latencies.summarize_into(&mut self.stats, raw);
        let text = summary_text(&self.stats);
        self.event(EventLevel::Info, EventCode::Stopping, &text);
        if self.stats.outcome != Outcome::Interrupted {
            self.io.sleep(linger);
        }
        self.stats
    }
}

fn summary_text(stats: &PlantStats) -> String {
    let ipc = stats
        .ipc_latency_us
        .map(|p| {
            format!(
                "IPC latency µs p50 {:.1} p99 {:.1} max {:.1}",
                p.p50, p.p99, p.max
            )
        })
        .unwrap_or_else(|| "no latency samples".to_string());
    let lost = if stats.measurements_lost > 0 {
        format!(", measurements lost {}", stats.measurements_lost)
    } else {
        String::new()
    };
    format!(
        "{:?} after {} samples; overruns {}, watchdog trips {}, rejected commands {}{lost}; {ipc}",
        stats.outcome, stats.samples, stats.overruns, stats.watchdog_trips, stats.rejected_commands
    )
}

/// Process-level options of [`run_plant`].
#[derive(Debug, Clone, Copy)]
pub struct RunOptions {
    /// Write the IPC latency histogram into the stats (`--stats-raw`).
    pub raw_latencies: bool,
    /// Do not end the run in Θ (benchmarks).
    pub ignore_target: bool,
    /// How long the ports stay open after the final sample.
    pub linger: Duration,
    /// Realtime: spin this long before each instant instead of sleeping
    /// ([`PlantSettings::spin_before_instant`]); keep it well below δ.
    pub spin_before_instant: Duration,
}

impl Default for RunOptions {
    fn default() -> Self {
        Self {
            raw_latencies: false,
            ignore_target: false,
            linger: FINAL_LINGER,
            spin_before_instant: Duration::ZERO,
        }
    }
}

/// Runs `driver` as the plant of `scenario`'s run of the unicycle: creates
/// the node `mmpc/<run_id>/plant`, opens the run's services, runs the
/// scenario's clock mode on the wall clock and returns the report. The
/// handshake reports the scenario's x0 (the unicycle's default if it gives
/// none).
pub fn run_plant<D: PlantDriver>(
    scenario: &Scenario,
    driver: D,
    options: &RunOptions,
) -> Result<PlantStats, RunError> {
    let model = Unicycle::new(scenario.params()).map_err(|e| RunError::Driver(Box::new(e)))?;
    let scenario = Scenario {
        x0: scenario.unicycle_x0().to_vec(),
        ..scenario.clone()
    };
    run_plant_with(&scenario, driver, model, options)
}

/// [`run_plant`] for any model: `model` is the design whose Θ, X, U and δ
/// the run follows, `scenario.x0` the start state the handshake reports
/// (one number per state component).
pub fn run_plant_with<D, Mo, const N: usize, const M: usize, const P: usize>(
    scenario: &Scenario,
    driver: D,
    model: Mo,
    options: &RunOptions,
) -> Result<PlantStats, RunError>
where
    D: PlantDriver<N, M, P>,
    Mo: BangBangDesign<N, M, P>,
{
    let delta = model.sampling_interval();
    let names = ServiceNames::new(&scenario.run_id).map_err(|e| RunError::Driver(Box::new(e)))?;
    let node = create_run_node(&scenario.run_id, "plant")?;
    let ports = PlantPorts::open(&node, &names)?;
    // Listing the nodes stays off the loop thread (docs/ipc.md).
    let liveness = Liveness::new(&node, &scenario.run_id).in_background();
    let io = IpcIo::new(&node, ports, liveness);
    let settings = PlantSettings {
        raw_latencies: options.raw_latencies,
        ignore_target: options.ignore_target,
        spin_before_instant: options.spin_before_instant,
        ..PlantSettings::of(scenario, delta)
    };
    Runtime::new(driver, io, WallClock::new(), model, settings, scenario.mode)?
        .with_scenario(scenario)
        .run(options.linger)
}
