//! The realtime and lockstep loops run against scripted I/O and a
//! [`ManualClock`]: a fake controller answers each published sample after a
//! chosen delay, the I/O advances the clock whenever the loop waits, and a
//! fake driver records at which instant it was told to hold what. Nothing
//! sleeps and nothing asserts on wall time: every instant is exact.

use super::*;
use crate::simulator::Simulator;
use shared::disturbance::DisturbanceSpec;
use shared::unicycle::{UnicycleControl, UnicycleState};
use std::cell::RefCell;
use std::rc::Rc;

const DELTA: f64 = 0.016;
const START: Duration = Duration::ZERO;

fn instant(k: u64) -> Duration {
    START + Duration::from_secs_f64(k as f64 * DELTA)
}

fn ms(v: f64) -> Duration {
    Duration::from_secs_f64(v * 1e-3)
}

type Responder = Box<dyn FnMut(&StateSample) -> Vec<(Duration, Command)>>;

/// Contract I/O driven by a fake controller and the manual clock.
struct ScriptedIo {
    clock: ManualClock,
    respond: Responder,
    pending: Vec<(Duration, Command)>,
    /// Extra time one wait during interval `k` oversleeps (a late wake-up).
    late_wake: Vec<(u64, Duration)>,
    log: Rc<RefCell<Log>>,
}

#[derive(Default)]
struct Log {
    states: Vec<(Duration, StateSample)>,
    truths: Vec<GroundTruth>,
    events: Vec<Event>,
    /// Each handshake report with its run id and the samples sent before it.
    reports: Vec<(String, PlantReport, usize)>,
    /// Turns of the busy wait before an instant.
    spin_turns: u64,
}

/// How far the manual clock moves in one turn of the busy wait.
const SPIN_TURN: Duration = Duration::from_micros(7);

impl Log {
    fn codes(&self, code: EventCode) -> Vec<u64> {
        self.events
            .iter()
            .filter(|e| e.code == code as u32)
            .map(|e| e.sequence)
            .collect()
    }
    fn sample(&self, k: u64) -> Option<(Duration, StateSample)> {
        self.states.iter().copied().find(|(_, s)| s.sequence == k)
    }
}

impl ScriptedIo {
    fn new(clock: &ManualClock, respond: Responder) -> (Self, Rc<RefCell<Log>>) {
        let log = Rc::new(RefCell::new(Log::default()));
        let io = Self {
            clock: clock.clone(),
            respond,
            pending: Vec::new(),
            late_wake: Vec::new(),
            log: log.clone(),
        };
        (io, log)
    }

    /// Advances the clock by up to `timeout`, stopping at the next pending
    /// command.
    fn advance(&mut self, timeout: Duration) {
        let until = self.clock.now() + timeout;
        let next = self.pending.iter().map(|(t, _)| *t).min();
        self.clock.advance_to(next.map_or(until, |t| t.min(until)));
    }

    fn current_interval(&self) -> Option<u64> {
        self.log.borrow().states.last().map(|(_, s)| s.sequence)
    }
}

impl ContractIo for ScriptedIo {
    fn send_state(&mut self, sample: StateSample) -> Result<(), PortIoError> {
        let now = self.clock.now();
        for (delay, command) in (self.respond)(&sample) {
            self.pending.push((now + delay, command));
        }
        self.log.borrow_mut().states.push((now, sample));
        Ok(())
    }
    fn send_ground_truth(&mut self, truth: GroundTruth) -> Result<(), PortIoError> {
        self.log.borrow_mut().truths.push(truth);
        Ok(())
    }
    fn send_event(&mut self, event: Event) {
        self.log.borrow_mut().events.push(event);
    }
    fn receive_command(&mut self) -> Result<Option<Command>, PortIoError> {
        let now = self.clock.now();
        let due = self
            .pending
            .iter()
            .enumerate()
            .filter(|(_, (t, _))| *t <= now)
            .min_by_key(|(_, (t, _))| *t)
            .map(|(i, _)| i);
        Ok(due.map(|i| self.pending.remove(i).1))
    }
    fn wait_for_command(&mut self, timeout: Duration) -> Result<(), PortIoError> {
        self.advance(timeout);
        Ok(())
    }
    fn wait_for_command_coarse(&mut self, timeout: Duration) -> Result<(), PortIoError> {
        self.advance(timeout);
        Ok(())
    }
    fn sleep(&mut self, duration: Duration) -> bool {
        let k = self.current_interval();
        let extra = match self.late_wake.iter().position(|(i, _)| Some(*i) == k) {
            Some(i) => self.late_wake.remove(i).1,
            None => Duration::ZERO,
        };
        self.clock.advance(duration + extra);
        true
    }
    fn spin(&mut self) {
        self.log.borrow_mut().spin_turns += 1;
        self.clock.advance(SPIN_TURN);
    }
    fn terminated(&mut self) -> bool {
        false
    }
    fn controller_connected(&mut self) -> bool {
        true
    }
    fn check_peers(&mut self, _: f64, _: u64) -> PeerReport {
        PeerReport::default()
    }
    fn redeliver_state(&mut self) -> Result<(), PortIoError> {
        Ok(())
    }
    fn publish_report(&mut self, run_id: &str, report: PlantReport) -> Result<(), PortOpenError> {
        let mut log = self.log.borrow_mut();
        let sent = log.states.len();
        log.reports.push((run_id.to_string(), report, sent));
        Ok(())
    }
}

/// What a fake robot was told: when, in which interval, which control.
type HoldLog = Rc<RefCell<Vec<(Duration, u64, [f64; 2])>>>;

/// A robot stand-in: stays at one state, records every hold with its
/// instant, loses the readings of chosen samples.
struct FakeRobot {
    clock: ManualClock,
    lose: Vec<u64>,
    holds: HoldLog,
    stops: Rc<RefCell<u32>>,
}

#[derive(Debug, thiserror::Error)]
#[error("never")]
struct Never;

impl PlantDriver for FakeRobot {
    type Error = Never;
    const TIMING: DriverTiming = DriverTiming::WallClock;
    fn read_state(&mut self, context: &mut DriverContext<'_>) -> Result<Measurement, Never> {
        if self.lose.contains(&context.sequence) {
            return Ok(Measurement::Lost { reason: "test" });
        }
        Ok(Measurement::Fresh(UnicycleState::from([0.5, 0.2, 1.0])))
    }
    fn apply(
        &mut self,
        u: &UnicycleControl,
        context: &mut DriverContext<'_>,
    ) -> Result<Option<IntervalTruth>, Never> {
        self.holds
            .borrow_mut()
            .push((self.clock.now(), context.sequence, [u[0], u[1]]));
        Ok(None)
    }
    fn stop(&mut self, _: &mut DriverContext<'_>) -> Result<(), Never> {
        *self.stops.borrow_mut() += 1;
        Ok(())
    }
}

fn model() -> Unicycle {
    Unicycle::new(shared::unicycle::UnicycleParams {
        delta: DELTA,
        ..Default::default()
    })
    .unwrap()
}

fn settings(max_steps: u64) -> PlantSettings {
    PlantSettings {
        max_steps,
        watchdog_timeout_s: 2.0 * DELTA,
        raw_latencies: false,
        ignore_target: true,
        spin_before_instant: Duration::ZERO,
    }
}

/// A controller answering every sample after `delay` with `u = (v, v)`,
/// where `v` is 0.01 (k + 1), silent for the samples in `silent`.
fn answering(delay: Duration, silent: std::ops::Range<u64>) -> Responder {
    Box::new(move |s: &StateSample| {
        if silent.contains(&s.sequence) || s.has(state_flags::FINAL) {
            return Vec::new();
        }
        let v = 0.01 * (s.sequence + 1) as f64;
        vec![(delay, Command::apply(s.sequence, &[v, v]).unwrap())]
    })
}

struct RobotRun {
    log: Rc<RefCell<Log>>,
    holds: Vec<(Duration, u64, [f64; 2])>,
    stops: u32,
    stats: PlantStats,
}

fn run_robot(respond: Responder, lose: Vec<u64>, steps: u64) -> RobotRun {
    let clock = ManualClock::default();
    let (io, log) = ScriptedIo::new(&clock, respond);
    let holds = Rc::new(RefCell::new(Vec::new()));
    let stops = Rc::new(RefCell::new(0));
    let robot = FakeRobot {
        clock: clock.clone(),
        lose,
        holds: holds.clone(),
        stops: stops.clone(),
    };
    let runtime = Runtime::new(
        robot,
        io,
        clock,
        model(),
        settings(steps),
        ClockMode::Realtime,
    )
    .unwrap();
    let stats = runtime.run(Duration::ZERO).unwrap();
    let holds = holds.borrow().clone();
    let stops = *stops.borrow();
    RobotRun {
        log,
        holds,
        stops,
        stats,
    }
}

#[test]
fn a_robot_holds_each_command_from_its_arrival_and_is_stopped_at_the_end() {
    let run = run_robot(answering(ms(3.0), 0..0), Vec::new(), 6);
    let log = run.log.borrow();
    // Samples go out exactly on their absolute instants.
    for k in 0..=6 {
        assert_eq!(log.sample(k).unwrap().0, instant(k), "sample {k}");
    }
    // Interval k: the previous command at t_k (u = 0 before the first),
    // the answer to k the moment it arrives, 3 ms later.
    for k in 1..6u64 {
        let in_k: Vec<_> = run.holds.iter().filter(|h| h.1 == k).collect();
        let previous = 0.01 * k as f64;
        let answer = 0.01 * (k + 1) as f64;
        assert_eq!(
            in_k,
            vec![
                &(instant(k), k, [previous, previous]),
                &(instant(k) + ms(3.0), k, [answer, answer]),
            ]
        );
    }
    assert_eq!(run.holds[0], (instant(0), 0, [0.0, 0.0]));
    assert_eq!(run.stops, 1);
    assert_eq!(run.stats.outcome, Outcome::TimeLimit);
    assert_eq!(run.stats.watchdog_trips, 0);
    assert!(log.truths.is_empty(), "a robot publishes no ground truth");
    // Every round trip was exactly the controller's 3 ms.
    let rt = run.stats.round_trip_us.unwrap();
    assert!((rt.max - 3000.0).abs() < 1e-6 && (rt.p50 - 3000.0).abs() < 1e-6);
}

#[test]
fn the_watchdog_stops_a_robot_exactly_at_the_timeout_when_commands_stop() {
    // The controller answers samples 0..=5, then goes silent.
    let run = run_robot(answering(ms(2.0), 6..100), Vec::new(), 12);
    let log = run.log.borrow();
    let last_nonzero = run.holds.iter().rev().find(|h| h.2 != [0.0, 0.0]).unwrap();
    // The answer to sample 5 (t_5) is held through interval 6 (1 δ old)…
    assert_eq!(last_nonzero.1, 6);
    // …and u = 0 is held from t_7: the answered sample is 2 δ = timeout old.
    let first_zero_after = run
        .holds
        .iter()
        .find(|h| h.1 > 5 && h.2 == [0.0, 0.0])
        .unwrap();
    assert_eq!(*first_zero_after, (instant(7), 7, [0.0, 0.0]));
    assert_eq!(log.codes(EventCode::WatchdogTripped), vec![7]);
    assert!(log.sample(8).unwrap().1.has(state_flags::WATCHDOG));
    assert!(!log.sample(7).unwrap().1.has(state_flags::WATCHDOG));
    assert_eq!(run.stats.watchdog_trips, 1);
}

#[test]
fn a_simulator_integrates_with_what_the_watchdog_held_when_commands_stop() {
    let clock = ManualClock::default();
    let (io, log) = ScriptedIo::new(&clock, answering(ms(2.0), 6..100));
    let sim = Simulator::new(
        model(),
        DisturbanceSpec::None,
        Unicycle::state(0.5, 0.2, 1.0),
    );
    let runtime = Runtime::new(sim, io, clock, model(), settings(10), ClockMode::Realtime).unwrap();
    let stats = runtime.run(Duration::ZERO).unwrap();
    let log = log.borrow();
    let applied: Vec<[f64; 2]> = log
        .truths
        .iter()
        .map(|t| [t.control_applied[0], t.control_applied[1]])
        .collect();
    assert_eq!(applied.len(), 10);
    for (k, u) in applied.iter().enumerate().take(6) {
        let v = 0.01 * (k + 1) as f64;
        assert_eq!(*u, [v, v], "interval {k} holds the answer to sample {k}");
    }
    assert_eq!(applied[6], [0.06, 0.06], "one interval old: still fresh");
    assert_eq!(
        applied[7],
        [0.0, 0.0],
        "two intervals old: the watchdog holds 0"
    );
    assert_eq!(log.codes(EventCode::WatchdogTripped), vec![7]);
    assert_eq!(stats.watchdog_trips, 1);
}

/// A realtime run of 8 intervals under `settings` whose last sleep of
/// interval 3 wakes 5 ms (0.31 δ) late and of interval 5 1 ms (0.06 δ,
/// within the 0.1 δ tolerance).
fn run_with_late_wake_ups(settings: PlantSettings) -> (PlantStats, Rc<RefCell<Log>>) {
    let clock = ManualClock::default();
    let (mut io, log) = ScriptedIo::new(&clock, answering(ms(2.0), 0..0));
    io.late_wake = vec![(3, ms(5.0)), (5, ms(1.0))];
    let sim = Simulator::new(
        model(),
        DisturbanceSpec::None,
        Unicycle::state(0.5, 0.2, 1.0),
    );
    let runtime = Runtime::new(sim, io, clock, model(), settings, ClockMode::Realtime).unwrap();
    (runtime.run(Duration::ZERO).unwrap(), log)
}

#[test]
fn a_late_wake_up_is_an_overrun_and_does_not_shift_later_instants() {
    let (stats, log) = run_with_late_wake_ups(settings(8));
    let log = log.borrow();
    assert_eq!(log.sample(4).unwrap().0, instant(4) + ms(5.0));
    assert_eq!(log.sample(5).unwrap().0, instant(5), "absolute deadlines");
    assert_eq!(log.sample(6).unwrap().0, instant(6) + ms(1.0));
    assert_eq!(stats.overruns, 1);
    assert!((stats.max_lateness_us - 5000.0).abs() < 1e-6);
    assert_eq!(log.codes(EventCode::DeadlineOverrun), vec![4]);
    // The overrun count travels in every later sample.
    assert_eq!(log.sample(3).unwrap().1.overruns, 0);
    assert_eq!(log.sample(7).unwrap().1.overruns, 1);
}

#[test]
fn a_spin_before_the_instant_absorbs_a_late_wake_up_shorter_than_it() {
    // The same late wake-ups as above (5 ms in interval 3, 1 ms in 5), with
    // the last 6 ms before each instant spun instead of slept: the sleep
    // ends 6 ms early, so waking up to 5 ms late still leaves the instant to
    // the spin, and no sample is late by more than one turn of it.
    let (stats, log) = run_with_late_wake_ups(PlantSettings {
        spin_before_instant: ms(6.0),
        ..settings(8)
    });
    let log = log.borrow();
    for k in 1..8 {
        let published = log.sample(k).unwrap().0;
        assert!(
            published >= instant(k) && published < instant(k) + SPIN_TURN,
            "sample {k} at {published:?}, its instant {:?}",
            instant(k)
        );
    }
    assert_eq!(stats.overruns, 0);
    assert!(log.codes(EventCode::DeadlineOverrun).is_empty());
    // About 6 ms of 7 µs turns per interval (less where a wake-up was late).
    let turns_per_interval = log.spin_turns as f64 / 7.0;
    assert!(
        (600.0..=860.0).contains(&turns_per_interval),
        "{turns_per_interval} turns per interval"
    );
}

#[test]
fn without_a_spin_the_plant_never_busy_waits() {
    let clock = ManualClock::default();
    let (io, log) = ScriptedIo::new(&clock, answering(ms(2.0), 0..0));
    let sim = Simulator::new(
        model(),
        DisturbanceSpec::None,
        Unicycle::state(0.5, 0.2, 1.0),
    );
    let runtime = Runtime::new(sim, io, clock, model(), settings(8), ClockMode::Realtime).unwrap();
    runtime.run(Duration::ZERO).unwrap();
    assert_eq!(log.borrow().spin_turns, 0);
}

#[test]
fn future_commands_are_ignored_with_an_event_and_stale_ones_never_override() {
    // Each sample k is answered by a command from the future (k + 5, first),
    // a stale one (k − 2, u = 0.9) and then the real answer.
    let respond: Responder = Box::new(|s: &StateSample| {
        let k = s.sequence;
        if s.has(state_flags::FINAL) {
            return Vec::new();
        }
        let v = 0.01 * (k + 1) as f64;
        let mut out = vec![
            (ms(1.0), Command::apply(k + 5, &[-0.7, -0.7]).unwrap()),
            (ms(3.0), Command::apply(k, &[v, v]).unwrap()),
        ];
        if k >= 2 {
            out.push((ms(4.0), Command::apply(k - 2, &[0.9, 0.9]).unwrap()));
        }
        out
    });
    let run = run_robot(respond, Vec::new(), 6);
    let log = run.log.borrow();
    assert!(
        run.holds
            .iter()
            .all(|h| h.2 != [-0.7, -0.7] && h.2 != [0.9, 0.9]),
        "{:?}",
        run.holds
    );
    // One command_stale event per future command, of the sample it came in.
    assert_eq!(log.codes(EventCode::CommandStale), vec![0, 1, 2, 3, 4, 5]);
    // stale_commands counts future and stale ones (6 + 4).
    assert_eq!(run.stats.stale_commands, 10);
}

#[test]
fn lost_measurements_skip_their_samples_and_age_the_commands() {
    let run = run_robot(answering(ms(2.0), 0..0), vec![4, 5], 10);
    let log = run.log.borrow();
    let published: Vec<u64> = log.states.iter().map(|(_, s)| s.sequence).collect();
    assert_eq!(published, vec![0, 1, 2, 3, 6, 7, 8, 9, 10]);
    assert_eq!(log.codes(EventCode::MeasurementLost), vec![4, 5]);
    assert_eq!(run.stats.measurements_lost, 2);
    // Interval 4 still holds the answer to sample 3 (1 δ old); from t_5 it
    // is 2 δ old: u = 0 until the answer to sample 6 arrives.
    assert!(run.holds.contains(&(instant(4), 4, [0.04, 0.04])));
    assert!(run.holds.contains(&(instant(5), 5, [0.0, 0.0])));
    assert!(run.holds.contains(&(instant(6), 6, [0.0, 0.0])));
    assert!(run.holds.contains(&(instant(6) + ms(2.0), 6, [0.07, 0.07])));
    assert_eq!(log.codes(EventCode::WatchdogTripped), vec![5]);
    assert_eq!(log.codes(EventCode::WatchdogCleared), vec![6]);
    // Sample 7's flag covers interval 6, which began at u = 0 for want of
    // a fresh command; interval 7 held the answer throughout.
    assert!(log.sample(6).unwrap().1.has(state_flags::WATCHDOG));
    assert!(log.sample(7).unwrap().1.has(state_flags::WATCHDOG));
    assert!(!log.sample(8).unwrap().1.has(state_flags::WATCHDOG));
}

#[test]
fn a_wall_clock_driver_cannot_run_in_lockstep() {
    let clock = ManualClock::default();
    let (io, _) = ScriptedIo::new(&clock, answering(ms(1.0), 0..0));
    let robot = FakeRobot {
        clock: clock.clone(),
        lose: Vec::new(),
        holds: Rc::default(),
        stops: Rc::default(),
    };
    let result = Runtime::new(robot, io, clock, model(), settings(3), ClockMode::Lockstep);
    assert!(matches!(
        result,
        Err(RunError::ModeUnsupported {
            mode: ClockMode::Lockstep
        })
    ));
}

#[test]
fn lockstep_with_the_simulator_steps_exactly_like_the_simulator_alone() {
    let clock = ManualClock::default();
    let (io, log) = ScriptedIo::new(&clock, answering(ms(7.0), 0..0));
    let x0 = Unicycle::state(0.5, 0.2, 1.0);
    let sim = Simulator::new(model(), DisturbanceSpec::Const { value: 0.1 }, x0);
    let runtime = Runtime::new(sim, io, clock, model(), settings(5), ClockMode::Lockstep).unwrap();
    runtime.run(Duration::ZERO).unwrap();
    let mut oracle = Simulator::new(model(), DisturbanceSpec::Const { value: 0.1 }, x0);
    let log = log.borrow();
    for (_, sample) in &log.states {
        assert_eq!(sample.sequence, oracle.interval());
        assert_eq!(sample.time_s.to_bits(), oracle.time_s().to_bits());
        for i in 0..3 {
            assert_eq!(sample.state[i].to_bits(), oracle.state()[i].to_bits());
        }
        assert!(sample.has(state_flags::LOCKSTEP));
        let v = 0.01 * (sample.sequence + 1) as f64;
        oracle.advance(&UnicycleControl::from([v, v]));
    }
    assert_eq!(log.states.len(), 6);
}

/// Every driver's run publishes one handshake report, before its first
/// sample, with the runtime's mode and δ and the driver's identity.
#[test]
fn the_start_phase_publishes_one_report_for_any_driver() {
    use shared::contract::handshake::{plant_kind, MODE_LOCKSTEP, MODE_REALTIME};
    let scenario = |mode| Scenario {
        run_id: "rt-report".into(),
        mode,
        disturbance: "const:0.1".into(),
        ..Scenario::default()
    };
    let clock = ManualClock::default();
    let (io, log) = ScriptedIo::new(&clock, answering(ms(7.0), 0..0));
    let sim = Simulator::new(
        model(),
        DisturbanceSpec::None,
        Unicycle::state(0.5, 0.2, 1.0),
    );
    let runtime = Runtime::new(sim, io, clock, model(), settings(3), ClockMode::Lockstep).unwrap();
    runtime
        .with_scenario(&scenario(ClockMode::Lockstep))
        .run(Duration::ZERO)
        .unwrap();
    let reports = log.borrow().reports.clone();
    assert_eq!(reports.len(), 1);
    let (run_id, report, samples_before) = &reports[0];
    assert_eq!((run_id.as_str(), *samples_before), ("rt-report", 0));
    assert_eq!(
        (report.kind, report.mode),
        (plant_kind::SIMULATOR, MODE_LOCKSTEP)
    );
    assert_eq!(report.delta_s, DELTA);
    assert_eq!(report.disturbance(), "const:0.1");

    let clock = ManualClock::default();
    let (io, log) = ScriptedIo::new(&clock, answering(ms(2.0), 0..0));
    let robot = FakeRobot {
        clock: clock.clone(),
        lose: Vec::new(),
        holds: HoldLog::default(),
        stops: Rc::default(),
    };
    let runtime =
        Runtime::new(robot, io, clock, model(), settings(3), ClockMode::Realtime).unwrap();
    runtime
        .with_scenario(&scenario(ClockMode::Realtime))
        .run(Duration::ZERO)
        .unwrap();
    let reports = log.borrow().reports.clone();
    assert_eq!(reports.len(), 1);
    let report = reports[0].1;
    assert_eq!(
        (report.kind, report.mode),
        (plant_kind::HARDWARE, MODE_REALTIME)
    );
    assert_eq!(report.disturbance(), "unknown");
    assert_eq!(report.watchdog_timeout_s, 2.0 * DELTA);
}
