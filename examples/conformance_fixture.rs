//! A test fixture for `minmax-mpc conformance`: a plant built on the plant
//! runtime with the simulator as its driver that, like a foreign plant,
//! takes its scenario from the handshake announcement — and can break one
//! rule of the contract on purpose (`--fault`). `tests/conformance.rs`
//! builds it (`cargo build --release --example conformance_fixture`) and
//! checks that each fault fails exactly the conformance rule it breaks.
//! Not part of the product.
//!
//! ```text
//! conformance_fixture --run-id ID [--fault none|wrong-delta|ignore-stop|false-target|false-left-x|early-time-limit|no-watchdog|accept-stale|wrong-name]
//! ```

use anyhow::Context;
use clap::{Parser, ValueEnum};
use plant::runtime::{
    ContractIo, IpcIo, PeerReport, PlantPorts, PlantSettings, Runtime, WallClock,
};
use plant::simulator::Simulator;
use shared::contract::handshake::{read_announcement, PlantReport};
use shared::contract::liveness::Liveness;
use shared::contract::ports::{create_node, create_run_node, PortIoError, PortOpenError};
use shared::contract::{
    command_status, state_flags, Command, Event, GroundTruth, ServiceNames, StateSample,
};
use shared::scenario::{ClockMode, Scenario};
use shared::unicycle::Unicycle;
use std::time::Duration;

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum Fault {
    /// A faithful plant.
    None,
    /// Samples (and reports) 0.75 × the announced δ (a larger δ would
    /// exceed the model's bound and fail to start).
    WrongDelta,
    /// Treats a STOP as "keep the previous control".
    IgnoreStop,
    /// Flags sample 8 IN_TARGET although it is far outside Θ.
    FalseTarget,
    /// Flags sample 8 `LEFT_X | FINAL` although it is far inside X.
    FalseLeftX,
    /// Flags sample 8 `TIME_LIMIT | FINAL`, long before t_max.
    EarlyTimeLimit,
    /// Reports the announced watchdog timeout but never trips.
    NoWatchdog,
    /// Takes every command as answering its current sample (stale and
    /// future ones too).
    AcceptStale,
    /// Names its node `fixture-plant` instead of `mmpc/<run_id>/plant`.
    WrongName,
}

#[derive(Debug, Parser)]
struct Args {
    #[arg(long)]
    run_id: String,
    #[arg(long, value_enum, default_value = "none")]
    fault: Fault,
}

/// The runtime's I/O with one fault injected between it and the ports.
struct Faulty<'a> {
    inner: IpcIo<'a>,
    fault: Fault,
    last_published: u64,
    last_control: [f64; 2],
    announced_watchdog_s: f64,
}

impl ContractIo for Faulty<'_> {
    fn send_state(&mut self, mut sample: StateSample) -> Result<(), PortIoError> {
        self.last_published = sample.sequence;
        if sample.sequence == 8 {
            sample.flags |= match self.fault {
                Fault::FalseTarget => state_flags::IN_TARGET,
                Fault::FalseLeftX => state_flags::LEFT_X | state_flags::FINAL,
                Fault::EarlyTimeLimit => state_flags::TIME_LIMIT | state_flags::FINAL,
                _ => 0,
            };
        }
        self.inner.send_state(sample)
    }
    fn send_ground_truth(&mut self, truth: GroundTruth) -> Result<(), PortIoError> {
        self.inner.send_ground_truth(truth)
    }
    fn send_event(&mut self, event: Event) {
        self.inner.send_event(event)
    }
    fn receive_command(&mut self) -> Result<Option<Command>, PortIoError> {
        let Some(mut command) = self.inner.receive_command()? else {
            return Ok(None);
        };
        match self.fault {
            Fault::IgnoreStop if command.status == command_status::STOP => {
                command.status = command_status::APPLY;
                command.control[..2].copy_from_slice(&self.last_control);
            }
            Fault::AcceptStale => command.answers_sequence = self.last_published,
            _ => {}
        }
        if command.status == command_status::APPLY {
            self.last_control = [command.control[0], command.control[1]];
        }
        Ok(Some(command))
    }
    fn wait_for_command(&mut self, timeout: Duration) -> Result<(), PortIoError> {
        self.inner.wait_for_command(timeout)
    }
    fn wait_for_command_coarse(&mut self, timeout: Duration) -> Result<(), PortIoError> {
        self.inner.wait_for_command_coarse(timeout)
    }
    fn sleep(&mut self, duration: Duration) -> bool {
        self.inner.sleep(duration)
    }
    fn terminated(&mut self) -> bool {
        self.inner.terminated()
    }
    fn controller_connected(&mut self) -> bool {
        self.inner.controller_connected()
    }
    fn check_peers(&mut self, time_s: f64, sequence: u64) -> PeerReport {
        self.inner.check_peers(time_s, sequence)
    }
    fn redeliver_state(&mut self) -> Result<(), PortIoError> {
        self.inner.redeliver_state()
    }
    fn publish_report(
        &mut self,
        run_id: &str,
        mut report: PlantReport,
    ) -> Result<(), PortOpenError> {
        if self.fault == Fault::NoWatchdog {
            // Lies: claims the announced timeout it does not enforce.
            report.watchdog_timeout_s = self.announced_watchdog_s;
        }
        self.inner.publish_report(run_id, report)
    }
}

fn main() -> anyhow::Result<()> {
    shared::contract::ports::catch_termination_signals();
    let args = Args::parse();
    let names = ServiceNames::new(&args.run_id)?;
    let node = match args.fault {
        Fault::WrongName => create_node("fixture-plant")?,
        _ => create_run_node(&args.run_id, "plant")?,
    };
    let announcement = read_announcement(&node, &args.run_id, Duration::from_secs(60))?
        .context("no scenario announcement within 60 s")?;
    let mut x0 = [0.0; 3];
    x0.copy_from_slice(&announcement.x0[..3]);
    let scenario = Scenario {
        run_id: args.run_id.clone(),
        x0: x0.to_vec(),
        disturbance: "none".into(),
        mode: if announcement.lockstep() {
            ClockMode::Lockstep
        } else {
            ClockMode::Realtime
        },
        t_max: announcement.t_max_s,
        delta: Some(match args.fault {
            Fault::WrongDelta => 0.75 * announcement.delta_s,
            _ => announcement.delta_s,
        }),
        watchdog_timeout: Some(announcement.watchdog_timeout_s),
        ..Scenario::default()
    };
    let model = Unicycle::new(scenario.params())?;
    let disturbance = scenario.disturbance_spec()?;
    let state = Unicycle::state(x0[0], x0[1], x0[2]);
    let mut settings = PlantSettings::of(&scenario, model.params().delta);
    // The time limit where the run puts it, so that a wrong δ breaks only
    // the δ rules.
    settings.max_steps = announcement.final_sequence();
    if args.fault == Fault::NoWatchdog {
        settings.watchdog_timeout_s = 1e9;
    }
    let io = Faulty {
        inner: IpcIo::new(
            &node,
            PlantPorts::open(&node, &names)?,
            Liveness::new(&node, &args.run_id),
        ),
        fault: args.fault,
        last_published: 0,
        last_control: [0.0; 2],
        announced_watchdog_s: announcement.watchdog_timeout_s,
    };
    let simulator = Simulator::new(model, disturbance, state);
    Runtime::new(
        simulator,
        io,
        WallClock::new(),
        model,
        settings,
        scenario.mode,
    )?
    .with_scenario(&scenario)
    .run(plant::runtime::FINAL_LINGER)?;
    Ok(())
}
