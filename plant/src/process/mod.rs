//! The plant process: the simulator behind the contract's services.
//!
//! Lifecycle: create (open services) → start (realtime: wait for a
//! controller; lockstep: nothing) → step (one sample, one interval) → stop
//! (a final sample flagged `FINAL`, wait briefly for its stop answer, drop
//! the ports). [`realtime`] owns the wall clock with absolute deadlines;
//! [`lockstep`] advances only on an answer, so that it is bit-identical to
//! the single-process `sim`. Both build samples and apply commands through
//! [`Plant`], so they differ only in *when* they step.

pub mod lockstep;
pub mod realtime;

use crate::command_check::check_command;
use crate::simulator::{IntervalRecord, Simulator};
use crate::stats::{LatencyLog, Outcome, PlantStats};
use crate::watchdog::Held;
use shared::contract::liveness::Liveness;
use shared::contract::ports::{IpcNode, PortIoError, PortOpenError, Receiver, Sender};
use shared::contract::{
    state_flags, Command, Event, EventCode, EventLevel, EventSource, GroundTruth, ServiceNames,
    StateSample, COMMAND_QOS, EVENTS_QOS, GROUND_TRUTH_QOS, STATE_QOS,
};
use shared::model::{BangBangDesign, Model};
use shared::unicycle::UnicycleControl;
use std::time::Duration;

/// The plant's ports.
pub struct PlantPorts {
    /// State samples out.
    pub state: Sender<StateSample>,
    /// Commands in.
    pub command: Receiver<Command>,
    /// Ground truth out.
    pub ground_truth: Sender<GroundTruth>,
    /// Events out.
    pub events: Sender<Event>,
}

impl PlantPorts {
    /// Opens every service the plant uses. The command subscriber is
    /// opened first so a controller that appears sees a reader at once.
    pub fn open(node: &IpcNode, names: &ServiceNames) -> Result<Self, PortOpenError> {
        let command = Receiver::open(node, &names.command, &COMMAND_QOS)?;
        Ok(Self {
            events: Sender::open(node, &names.events, &EVENTS_QOS)?,
            ground_truth: Sender::open(node, &names.ground_truth, &GROUND_TRUTH_QOS)?,
            state: Sender::open(node, &names.state, &STATE_QOS)?,
            command,
        })
    }
}

/// Settings of one plant run.
#[derive(Debug, Clone, Copy)]
pub struct PlantSettings {
    /// Stop after this many intervals (`⌈t_max / δ⌉`, as `sim`).
    pub max_steps: u64,
    /// Watchdog timeout, seconds (realtime).
    pub watchdog_timeout_s: f64,
    /// Keep every IPC latency in the stats.
    pub raw_latencies: bool,
    /// Do not end the run in Θ (benchmarks: a fixed number of samples).
    pub ignore_target: bool,
}

/// The simulator, its ports and its counters.
pub struct Plant<'a> {
    node: &'a IpcNode,
    ports: PlantPorts,
    sim: Simulator,
    settings: PlantSettings,
    stats: PlantStats,
    latencies: LatencyLog,
    lockstep: bool,
    started: std::time::Instant,
    /// Flags describing the control held over the previous interval.
    previous_interval_flags: u32,
    left_x: bool,
    liveness: Liveness,
    /// The launcher that started this run died or left: stop like on SIGTERM.
    launcher_gone: bool,
}

/// How a sample was answered.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Answer {
    /// A valid command or stop command for the sample.
    Accepted(Held<2>),
    /// A command for the sample that the plant rejected (holds zero).
    Rejected,
}

impl<'a> Plant<'a> {
    /// A plant about to publish its first sample.
    pub fn new(
        node: &'a IpcNode,
        ports: PlantPorts,
        sim: Simulator,
        settings: PlantSettings,
        lockstep: bool,
        liveness: Liveness,
    ) -> Self {
        let x = *sim.state();
        Self {
            node,
            ports,
            settings,
            stats: PlantStats {
                outcome: Outcome::Interrupted,
                samples: 0,
                t_final_s: 0.0,
                x_final: [x[0], x[1], x[2]],
                cost: 0.0,
                overruns: 0,
                max_lateness_us: 0.0,
                watchdog_trips: 0,
                rejected_commands: 0,
                stale_commands: 0,
                stop_commands: 0,
                round_trip_us: None,
                ipc_latency_us: None,
                compute_us: None,
                wall_s: 0.0,
                cpu_s: 0.0,
                ipc_latency_raw_us: Vec::new(),
            },
            latencies: LatencyLog::with_capacity(settings.max_steps.min(1 << 22) as usize + 1),
            sim,
            lockstep,
            started: std::time::Instant::now(),
            previous_interval_flags: 0,
            left_x: false,
            liveness,
            launcher_gone: false,
        }
    }

    /// Checks the run's peers if a check is due (see
    /// [`shared::contract::liveness`]): reports each change as an event and
    /// removes a dead peer's stale resources. Returns `true` if a
    /// controller appeared (a restarted controller: lockstep re-sends the
    /// current sample at once). A failed check is reported once per
    /// interval and otherwise ignored: the watchdog still protects the plant.
    pub fn check_peers(&mut self) -> bool {
        let now = std::time::Instant::now();
        if !self.liveness.due(now) {
            return false;
        }
        let (time_s, sequence) = (self.sim.time_s(), self.sim.interval());
        let mut controller_appeared = false;
        match self.liveness.check() {
            Ok(changes) => {
                for change in changes {
                    controller_appeared |= !change.is_gone() && change.role() == "controller";
                    self.launcher_gone |= change.is_gone() && change.role() == "launcher";
                    let event = change.event(EventSource::Plant, time_s, sequence);
                    let _ = self.ports.events.send(event);
                }
            }
            Err(error) => self.event(EventLevel::Warn, EventCode::PeerGone, &error.to_string()),
        }
        controller_appeared
    }

    /// A termination signal (SIGINT/SIGTERM) was received, or the
    /// launcher of the run is gone (no orphaned plant).
    pub fn terminated(&self) -> bool {
        self.launcher_gone || self.node.wait(Duration::ZERO).is_err()
    }

    /// Sleeps `duration` on the node (returns early on a signal); `false`
    /// if a termination signal was received.
    pub fn sleep(&self, duration: Duration) -> bool {
        self.node.wait(duration).is_ok()
    }

    /// The flags of the current sample, and whether it ends the run.
    fn current_flags(&self) -> (u32, Option<Outcome>) {
        let model = self.sim.model();
        let mut flags = self.previous_interval_flags;
        if self.lockstep {
            flags |= state_flags::LOCKSTEP;
        }
        let mut outcome = None;
        if self.left_x {
            flags |= state_flags::LEFT_X | state_flags::FINAL;
            outcome = Some(Outcome::LeftX);
        } else if !self.settings.ignore_target && model.in_target(self.sim.state()) {
            flags |= state_flags::IN_TARGET | state_flags::FINAL;
            outcome = Some(Outcome::Reached);
        } else if self.sim.interval() >= self.settings.max_steps {
            flags |= state_flags::TIME_LIMIT | state_flags::FINAL;
            outcome = Some(Outcome::TimeLimit);
        }
        (flags, outcome)
    }

    /// Restarts the wall clock of the statistics (when the run starts).
    pub fn mark_start(&mut self) {
        self.started = std::time::Instant::now();
    }

    /// Publishes the current sample; returns the outcome if it is the final one.
    pub fn publish_sample(&mut self) -> Result<Option<Outcome>, PortIoError> {
        let (flags, outcome) = self.current_flags();
        let x = *self.sim.state();
        let mut sample = StateSample {
            sequence: self.sim.interval(),
            time_s: self.sim.time_s(),
            state: [0.0; shared::contract::STATE_CAPACITY],
            state_dim: 3,
            flags,
            overruns: self.stats.overruns,
        };
        sample.state[..3].copy_from_slice(x.as_slice());
        self.ports.state.send(sample)?;
        self.stats.samples += 1;
        self.stats.t_final_s = sample.time_s;
        self.stats.x_final = [x[0], x[1], x[2]];
        if let Some(outcome) = outcome {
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
        }
        Ok(outcome)
    }

    /// Checks a received command against `U`; counts and reports rejections.
    pub fn check(&mut self, command: &Command) -> Answer {
        let model = self.sim.model();
        match check_command::<2>(command, &model.control_min(), &model.control_max()) {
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

    /// Holds `control` over the current interval and publishes the ground truth.
    pub fn advance(
        &mut self,
        control: &UnicycleControl,
        interval_flags: u32,
    ) -> Result<IntervalRecord, PortIoError> {
        let record = self.sim.advance(control);
        self.stats.cost += record.running_cost;
        self.left_x = !record.stayed_in_state_constraint;
        self.previous_interval_flags = interval_flags;
        let truth = GroundTruth {
            sequence: record.interval,
            time_s: record.interval as f64 * self.sim.model().params().delta,
            disturbance: [record.disturbance, 0.0, 0.0, 0.0],
            disturbance_dim: 1,
            control_dim: 2,
            control_applied: [record.control[0], record.control[1], 0.0, 0.0],
            running_cost: record.running_cost,
        };
        self.ports.ground_truth.send(truth)?;
        Ok(record)
    }

    /// Publishes an event about the current sample. A failure to publish an
    /// event is not worth stopping the plant for, so it is dropped.
    pub fn event(&self, level: EventLevel, code: EventCode, text: &str) {
        let event = Event::new(
            EventSource::Plant,
            level,
            code,
            self.sim.time_s(),
            self.sim.interval(),
            text,
        );
        let _ = self.ports.events.send(event);
    }

    /// The ports.
    pub fn ports(&self) -> &PlantPorts {
        &self.ports
    }

    /// The simulator.
    pub fn sim(&self) -> &Simulator {
        &self.sim
    }

    /// Mutable counters.
    pub fn stats_mut(&mut self) -> &mut PlantStats {
        &mut self.stats
    }

    /// Records one answered sample's latency.
    pub fn record_latency(&mut self, round_trip_us: f64, compute_us: f64) {
        self.latencies.push(round_trip_us, compute_us);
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
        self.stats.wall_s = self.started.elapsed().as_secs_f64();
        self.stats.cpu_s = crate::stats::process_cpu_seconds();
        self.latencies.summarize_into(&mut self.stats, raw);
        self.event(
            EventLevel::Info,
            EventCode::Stopping,
            &summary_text(&self.stats),
        );
        if self.stats.outcome != Outcome::Interrupted {
            self.sleep(linger);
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
    format!(
        "{:?} after {} samples; overruns {}, watchdog trips {}, rejected commands {}; {ipc}",
        stats.outcome, stats.samples, stats.overruns, stats.watchdog_trips, stats.rejected_commands
    )
}
