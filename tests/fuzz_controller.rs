//! Fuzz-style test of the real controller process: the test process plays
//! a foreign plant and sends a seeded stream of random and adversarial state
//! samples (NaN, ±∞, huge values, subnormals, states outside X, repeated,
//! out-of-order, wrapped and reserved sequence numbers, wrong dimensions,
//! unknown flags, final samples) interleaved with good ones, in bursts.
//!
//! The generator knows, by construction, what the contract says each sample
//! must get (`docs/plant-contract.md`, "Samples are checked by the
//! controller"): a decided command equal to the policy's own decision, or a
//! stop command whose `reason` is the named code plus one event of that
//! code for that sample. At the end the controller must still be alive and
//! answer a good sample with a real command.
//!
//! `FUZZ_SEED` (default 1) and `FUZZ_CASES` (default 4000 samples) widen
//! the search: `FUZZ_SEED=7 FUZZ_CASES=20000 cargo test --release --test
//! fuzz_controller -- --nocapture`. A failure prints its seed.

mod ipc_support;

use controller::policy::{AdversaryKind, Policy, PolicyConfig, PolicyKind};
use ipc_support::fuzz::{
    collect, collect_events, fuzz_settings, KillOnDrop, Rng, SeedReport, Tally, NON_FINITE,
};
use ipc_support::played::PlayedPlant;
use ipc_support::*;
use shared::contract::ports::{create_node, Receiver, Sender};
use shared::contract::{
    command_status, state_flags, Command, Event, EventCode, EventSource, ScenarioAnnouncement,
    ServiceNames, StateSample, STATE_QOS,
};
use shared::scenario::Scenario;
use shared::unicycle::Unicycle;
use std::process::Stdio;
use std::time::Duration;

const WAIT: Duration = Duration::from_secs(10);

/// What the contract says the controller must answer.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Expect {
    /// A decided `APPLY` command.
    Decide,
    /// A `STOP` command with this reason and one event of this code.
    Stop(EventCode),
    /// No command (the number is answered already), one event of this code.
    Note(EventCode),
}

/// One generated sample.
#[derive(Debug, Clone, Copy)]
struct Case {
    kind: &'static str,
    sample: StateSample,
    expect: Expect,
}

/// The generator, with its model of the controller's sequence tracker.
struct Generator {
    rng: Rng,
    radius: f64,
    /// Last sequence number that passed the order check.
    last: Option<u64>,
    /// δ of the scenario: `time_s = k δ` (the handshake's check).
    delta: f64,
    /// The scenario as the controller announces it: the claim rules
    /// (`LEFT_X` possible, `TIME_LIMIT` due) the oracle applies.
    announced: ScenarioAnnouncement,
}

const KINDS: &[&str] = &[
    "good",
    "good",
    "good",
    "good_subnormal",
    "good_unknown_flags",
    "good_huge_theta",
    "nan_or_inf_state",
    "nan_or_inf_time",
    "huge_state",
    "outside_x",
    "repeated",
    "out_of_order",
    "wrapped",
    "reserved_sequence",
    "wrong_dimension",
    "final",
];

impl Generator {
    fn fresh(&mut self) -> u64 {
        let step = if self.rng.chance(0.05) {
            1 + self.rng.below(100)
        } else {
            1
        };
        self.last.map_or(0, |last| last + step)
    }

    fn inside_x(&mut self) -> [f64; 3] {
        let r = self.radius * self.rng.uniform(0.0, 0.99);
        let a = self
            .rng
            .uniform(-std::f64::consts::PI, std::f64::consts::PI);
        let theta = self
            .rng
            .uniform(-std::f64::consts::PI, std::f64::consts::PI);
        [r * a.cos(), r * a.sin(), theta]
    }

    fn sample(&mut self, sequence: u64, state: [f64; 3], flags: u32) -> StateSample {
        let mut s =
            StateSample::new(sequence, sequence as f64 * self.delta, &state, flags).unwrap();
        s.overruns = self.rng.next_u64();
        s
    }

    /// A case of `kind`, updating the tracker model as the contract says.
    fn case(&mut self, kind: &'static str) -> Case {
        // Kinds that need an earlier sample become a reserved number (also
        // a stop that leaves the tracker alone) until there is one.
        let kind = match (kind, self.last) {
            ("repeated", None) => "reserved_sequence",
            ("out_of_order", None | Some(0)) => "reserved_sequence",
            ("wrapped", last) if last.is_none_or(|l| l <= 1 << 62) => "reserved_sequence",
            _ => kind,
        };
        let harmless = self
            .rng
            .pick(&[0, state_flags::STOPPED, state_flags::WATCHDOG]);
        let (sample, expect) = match (kind, self.last) {
            ("repeated", Some(last)) => {
                let x = self.inside_x();
                (
                    self.sample(last, x, 0),
                    Expect::Note(EventCode::SampleRepeated),
                )
            }
            ("out_of_order", Some(last)) if last > 0 => {
                let k = last - 1 - self.rng.below(last.min(50));
                let x = self.inside_x();
                (
                    self.sample(k, x, 0),
                    Expect::Stop(EventCode::SampleOutOfOrder),
                )
            }
            ("wrapped", Some(last)) if last > 1 << 62 => {
                // The counter wrapped past u64::MAX back to small numbers.
                let k = self.rng.below(1000);
                let x = self.inside_x();
                (
                    self.sample(k, x, 0),
                    Expect::Stop(EventCode::SampleOutOfOrder),
                )
            }
            ("reserved_sequence", _) => {
                let x = self.inside_x();
                (
                    self.sample(u64::MAX, x, 0),
                    Expect::Stop(EventCode::SampleOutOfOrder),
                )
            }
            ("wrong_dimension", _) => {
                let k = self.fresh();
                let x = self.inside_x();
                let mut s = self.sample(k, x, 0);
                s.state_dim = self.rng.pick(&[0, 1, 2, 4, 8, 9, 1000, u32::MAX]);
                (s, Expect::Stop(EventCode::SampleWrongDimension))
            }
            (kind, _) => {
                let k = self.fresh();
                self.last = Some(k);
                self.value_case(kind, k, harmless)
            }
        };
        Case {
            kind,
            sample,
            expect,
        }
    }

    /// Cases with a new sequence number `k` (which moves the tracker).
    fn value_case(&mut self, kind: &'static str, k: u64, flags: u32) -> (StateSample, Expect) {
        let mut x = self.inside_x();
        let stop = Expect::Stop;
        match kind {
            "good_subnormal" => {
                let tiny = f64::MIN_POSITIVE / self.rng.uniform(2.0, 1e15);
                for v in &mut x {
                    *v = self.rng.pick(&[tiny, -tiny, 0.0, -0.0, *v]);
                }
                (self.sample(k, x, flags), Expect::Decide)
            }
            "good_unknown_flags" => {
                // Not the flags the handshake checks (mode, the Θ, X and
                // time-limit claims).
                let checked = state_flags::FINAL
                    | state_flags::IN_TARGET
                    | state_flags::LEFT_X
                    | state_flags::TIME_LIMIT
                    | state_flags::LOCKSTEP;
                let bits = (self.rng.next_u64() as u32) & !checked;
                (self.sample(k, x, bits), Expect::Decide)
            }
            "good_huge_theta" => {
                x[2] = self.rng.pick(&[1e300, -1e300, 1e6, -1e6, f64::MAX]);
                (self.sample(k, x, flags), Expect::Decide)
            }
            "nan_or_inf_state" => {
                let i = self.rng.below(3) as usize;
                x[i] = self.rng.pick(&NON_FINITE);
                (self.sample(k, x, flags), stop(EventCode::SampleNotFinite))
            }
            "nan_or_inf_time" => {
                let mut s = self.sample(k, x, flags);
                s.time_s = self.rng.pick(&NON_FINITE);
                (s, stop(EventCode::SampleNotFinite))
            }
            "huge_state" => {
                let i = self.rng.below(2) as usize;
                x[i] = self.rng.pick(&[1e300, -1e300, f64::MAX, f64::MIN, 1e20]);
                (self.sample(k, x, flags), stop(EventCode::SampleOutsideX))
            }
            "outside_x" => {
                let r = self.radius * self.rng.uniform(1.0001, 3.0);
                let a = self.rng.uniform(-3.0, 3.0);
                x[0] = r * a.cos();
                x[1] = r * a.sin();
                (self.sample(k, x, flags), stop(EventCode::SampleOutsideX))
            }
            "final" => {
                let (bits, code) = self.rng.pick(&[
                    (state_flags::IN_TARGET, EventCode::TargetReached),
                    (state_flags::LEFT_X, EventCode::LeftStateConstraint),
                    (state_flags::TIME_LIMIT, EventCode::TimeLimit),
                ]);
                // Only true claims: a false one refuses the whole run (the
                // controller then stops every later sample), which the
                // claim tests in intake.rs and tests/conformance.rs cover.
                let (bits, code) = if bits == state_flags::TIME_LIMIT
                    && !self.announced.time_limit_claim_holds(k)
                {
                    (state_flags::LEFT_X, EventCode::LeftStateConstraint)
                } else {
                    (bits, code)
                };
                if bits == state_flags::IN_TARGET {
                    // The state is in Θ.
                    x = [0.01, -0.02, 0.1];
                } else if bits == state_flags::LEFT_X {
                    // Near the edge of X, where leaving it in the last
                    // interval is possible.
                    let a = self.rng.uniform(-3.0, 3.0);
                    let r = self.radius * 0.9999;
                    x[0] = r * a.cos();
                    x[1] = r * a.sin();
                }
                assert!(
                    bits != state_flags::LEFT_X || self.announced.left_x_claim_possible(&x),
                    "the oracle's LEFT_X state must be a possible claim"
                );
                let s = self.sample(k, x, state_flags::FINAL | bits);
                (s, stop(code))
            }
            // "good", and kinds whose precondition did not hold yet.
            _ => (self.sample(k, x, flags), Expect::Decide),
        }
    }

    /// A burst of 1–4 samples with at most one that must be decided (the
    /// controller decides only the newest good sample of what it drains).
    fn burst(&mut self) -> Vec<Case> {
        let len = 1 + self.rng.below(4) as usize;
        let mut burst = Vec::with_capacity(len);
        let mut has_decide = false;
        while burst.len() < len {
            let kind = self.rng.pick(KINDS);
            if has_decide && kind.starts_with("good") {
                continue;
            }
            let case = self.case(kind);
            has_decide |= case.expect == Expect::Decide;
            burst.push(case);
        }
        burst
    }
}

/// The sample-related codes the controller reports (what this test matches).
fn is_sample_event(event: &Event) -> bool {
    event.source == EventSource::Controller as u32
        && event.event_code().is_some_and(|code| {
            (20..=25).contains(&(code as u32))
                || matches!(
                    code,
                    EventCode::TargetReached
                        | EventCode::LeftStateConstraint
                        | EventCode::TimeLimit
                )
        })
}

#[test]
fn controller_survives_a_seeded_stream_of_bad_samples() {
    let (seed, cases) = fuzz_settings(4000);
    let _report = SeedReport {
        test: "fuzz_controller",
        seed,
        cases,
    };
    let id = run_id("fuzzctl");
    let dir = temp_dir(&id);
    let scenario_path = scenario_file(&dir, "policy = \"kaux\"\n");
    let scenario = Scenario::load(&scenario_path).unwrap();
    let model = Unicycle::new(scenario.params()).unwrap();
    let mut reference = Policy::new(
        model,
        PolicyConfig {
            kind: PolicyKind::Kaux,
            control_steps: 1,
            adversary: AdversaryKind::Default,
            threads: 1,
        },
    )
    .unwrap();

    let plant = PlayedPlant::open(&id, "fuzz-plant");
    let mut controller = KillOnDrop(plant.spawn_controller(&scenario_path, WAIT));
    let PlayedPlant {
        commands,
        events,
        states,
        ..
    } = plant;

    let mut gen = Generator {
        rng: Rng::new(seed),
        radius: scenario.params().radius,
        last: None,
        delta: scenario.params().delta,
        announced: ScenarioAnnouncement::from_scenario(&scenario),
    };
    let mut sent = 0;
    let mut tally = Tally::default();
    let mut rejections = Tally::default();
    while sent < cases {
        if sent >= cases / 2 && gen.last.is_some_and(|l| l < 1 << 62) {
            // Jump close to the top of the counter once, so that "wrapped"
            // samples (small numbers after huge ones) are generated.
            let case = gen.case("good");
            let k = u64::MAX - 1_000_000_000;
            gen.last = Some(k);
            let mut sample = case.sample;
            sample.sequence = k;
            sample.time_s = k as f64 * gen.delta;
            tally.add("good_near_u64_max");
            exchange(
                &states,
                &commands,
                &events,
                &mut reference,
                &[Case { sample, ..case }],
            );
            sent += 1;
        }
        let burst = gen.burst();
        for case in &burst {
            tally.add(case.kind);
            if let Expect::Stop(code) = case.expect {
                rejections.add(code.name());
            }
        }
        exchange(&states, &commands, &events, &mut reference, &burst);
        sent += burst.len();
    }
    // Still alive, and a good sample gets a real command.
    let last = Case {
        kind: "good",
        sample: {
            let k = gen.fresh();
            StateSample::new(k, k as f64 * gen.delta, &[0.5, 0.0, 1.0], 0).unwrap()
        },
        expect: Expect::Decide,
    };
    exchange(&states, &commands, &events, &mut reference, &[last]);
    assert!(
        controller.try_wait().unwrap().is_none(),
        "the controller must keep running"
    );
    println!("fuzz_controller seed {seed}: {sent} samples; kinds: {tally}");
    println!("fuzz_controller rejections by reason: {rejections}");
    for kind in ["good", "nan_or_inf_state", "outside_x", "wrong_dimension"] {
        assert!(
            tally.get(kind) > 0,
            "no {kind} case generated: raise FUZZ_CASES"
        );
    }
    terminate(&controller);
    assert_eq!(wait_exit(&mut controller, WAIT), 0);
    let _ = std::fs::remove_dir_all(&dir);
}

/// Sends a burst and checks every answer and event against the cases.
fn exchange(
    states: &Sender<StateSample>,
    commands: &Receiver<Command>,
    events: &Receiver<Event>,
    reference: &mut Policy<Unicycle>,
    burst: &[Case],
) {
    for case in burst {
        states.send(case.sample).unwrap();
    }
    // Commands may come in another order than the samples (the decided one
    // after the rejections of its drain), so match them by sequence number.
    let answered = burst
        .iter()
        .filter(|c| !matches!(c.expect, Expect::Note(_)))
        .count();
    let mut answers = collect(commands, answered, WAIT);
    for case in burst {
        if matches!(case.expect, Expect::Note(_)) {
            continue;
        }
        let s = &case.sample;
        let position = answers
            .iter()
            .position(|c| c.answers_sequence == s.sequence && matches_expectation(c, case))
            .unwrap_or_else(|| {
                panic!(
                    "no answer fits {} {s:?} ({:?}); answers {answers:?}",
                    case.kind, case.expect
                )
            });
        let command = answers.swap_remove(position);
        assert_eq!(command.control_dim, 2, "{command:?}");
        if case.expect == Expect::Decide {
            let x = Unicycle::state(s.state[0], s.state[1], s.state[2]);
            let decision = reference.decide(&x).unwrap();
            assert_eq!(command.control(), decision.control.as_slice(), "{s:?}");
        } else {
            assert_eq!(command.control(), &[0.0, 0.0], "a stop holds u = 0");
        }
    }
    let mut expected: Vec<(u64, u32)> = burst
        .iter()
        .filter_map(|case| match case.expect {
            Expect::Stop(code) | Expect::Note(code) => Some((case.sample.sequence, code as u32)),
            Expect::Decide => None,
        })
        .collect();
    let mut got: Vec<(u64, u32)> = collect_events(events, expected.len(), is_sample_event, WAIT)
        .iter()
        .map(|e| {
            assert!(e.text().contains(e.code_name()), "{}", e.text());
            (e.sequence, e.code)
        })
        .collect();
    expected.sort_unstable();
    got.sort_unstable();
    assert_eq!(got, expected, "events of burst {burst:?}");
}

fn matches_expectation(command: &Command, case: &Case) -> bool {
    match case.expect {
        Expect::Decide => command.status == command_status::APPLY,
        Expect::Stop(code) => {
            command.status == command_status::STOP && command.reason == code as u32
        }
        Expect::Note(_) => false,
    }
}

/// A foreign plant whose state payload has another size: iceoryx2 refuses
/// the service at open (`IncompatibleTypes`), and the controller exits 1
/// with an error naming the service — it never reads a misaligned byte.
#[test]
fn a_foreign_state_payload_of_the_wrong_size_is_refused_at_open() {
    let id = run_id("wrongsize");
    let state = ServiceNames::new(&id).unwrap().state;
    let mut foreign = std::process::Command::new(python())
        .args(["-c", WRONG_SIZE_OPENER, &state])
        .env("IOX2_LOG_LEVEL", "Error")
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    let mut line = String::new();
    std::io::BufRead::read_line(
        &mut std::io::BufReader::new(foreign.stdout.as_mut().unwrap()),
        &mut line,
    )
    .unwrap();
    assert_eq!(line.trim(), "created", "the foreign opener failed: {line}");
    let out = std::process::Command::new(BIN)
        .args(["controller", "--run-id", &id])
        .env("IOX2_LOG_LEVEL", "Error")
        .output()
        .unwrap();
    drop(foreign.stdin.take());
    let _ = foreign.wait();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("IncompatibleTypes"), "{stderr}");
    assert!(
        stderr.contains(&state),
        "the error must name the service: {stderr}"
    );

    // The other way round: the service exists with our layout, the foreign
    // opener with 104 bytes is refused.
    let node = create_node("fuzz-owner").unwrap();
    let _states = Sender::<StateSample>::open(&node, &state, &STATE_QOS).unwrap();
    let out = std::process::Command::new(python())
        .args(["-c", WRONG_SIZE_OPENER, &state])
        .env("IOX2_LOG_LEVEL", "Error")
        .stdin(Stdio::null())
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(3), "{stdout}");
    assert!(stdout.contains("IncompatibleTypes"), "{stdout}");
}

/// Opens `argv[1]` as `mmpc.StateSample.v1` with 104 bytes instead of 96.
const WRONG_SIZE_OPENER: &str = r#"
import ctypes, sys, iceoryx2 as iox2
class Big(ctypes.Structure):
    _fields_ = [("data", ctypes.c_uint64 * 13)]
    @staticmethod
    def type_name():
        return "mmpc.StateSample.v1"
iox2.set_log_level_from_env_or(iox2.LogLevel.Error)
node = iox2.NodeBuilder.new().name(iox2.NodeName.new("foreign")).create(iox2.ServiceType.Ipc)
try:
    service = (node.service_builder(iox2.ServiceName.new(sys.argv[1])).publish_subscribe(Big)
        .history_size(1).subscriber_max_buffer_size(1024).max_publishers(2)
        .max_subscribers(8).max_nodes(12).enable_safe_overflow(True).open_or_create())
except Exception as error:
    print("refused", type(error).__name__, error, flush=True)
    sys.exit(3)
print("created", flush=True)
sys.stdin.read()
"#;
