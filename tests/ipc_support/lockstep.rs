//! Lockstep runs of the real three processes equal the single-process
//! closed loop bit for bit, for any registered system: every state sample,
//! every command, the final state and the cost.
//!
//! Self-contained (no `BIN`), so a crate with its own system includes it
//! with `#[path = ".../tests/ipc_support/lockstep.rs"] mod lockstep;` and
//! runs the same check on its own binary.
#![allow(dead_code)]

use controller::policy::{PolicyConfig, PolicyKind};
use minmax_mpc::closed_loop::run_traced_for;
use minmax_mpc::system::{resolve_model, System};
use shared::contract::ports::{create_node, Receiver};
use shared::contract::{
    command_status, state_flags, Command, ServiceNames, StateSample, COMMAND_QOS, STATE_QOS,
};
use shared::model::Model;
use shared::scenario::Scenario;
use std::collections::BTreeMap;
use std::process::{Command as Process, Stdio};
use std::time::Duration;

/// One lockstep case.
#[derive(Debug, Clone, Copy)]
pub struct Case<'a> {
    /// `--x0`, comma-separated.
    pub x0: &'a str,
    /// `--disturbance`.
    pub disturbance: &'a str,
    /// `--policy` (`kaux`, `mpc`).
    pub policy: &'a str,
}

/// A run id unique to this case and process.
fn unique_id(test: &str) -> String {
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .subsec_nanos();
    format!("t-{test}-{}-{nanos}", std::process::id())
}

/// The states and controls of the in-process closed loop (the loop of
/// `sim`: the design, x0 and disturbance resolved from the scenario as the
/// processes resolve them).
fn sim_trace<S, const N: usize, const M: usize, const P: usize>(
    system: &S,
    case: &Case<'_>,
    config: PolicyConfig,
) -> (Vec<Vec<f64>>, Vec<Vec<f64>>, f64)
where
    S: System<N, M, P>,
{
    let scenario = Scenario {
        x0: case
            .x0
            .split(',')
            .map(|v| v.trim().parse().unwrap())
            .collect(),
        disturbance: case.disturbance.into(),
        ..Scenario::default()
    };
    let run = resolve_model(system, &scenario).unwrap();
    let start = run.design.normalize_state(&run.x0);
    let trace = run_traced_for(
        run.design.clone(),
        start,
        config,
        run.disturbance,
        scenario.t_max,
        None,
    )
    .unwrap();
    assert!(trace.report.reached, "{case:?}: sim does not reach Θ");
    let mut states: Vec<Vec<f64>> = trace.steps.iter().map(|s| s.x.to_vec()).collect();
    states.push(trace.x_final.to_vec());
    let controls = trace.steps.iter().map(|s| s.u.to_vec()).collect();
    (states, controls, trace.report.cost)
}

fn bits(values: &[f64]) -> Vec<u64> {
    values.iter().map(|v| v.to_bits()).collect()
}

/// Runs `bin run --mode lockstep` for `case` and checks it against the
/// in-process loop of `system`: the same samples and commands bit for bit,
/// the plant's cost, Θ reached, three distinct child processes. `extra`:
/// more flags of `run`.
pub fn lockstep_equals_sim<S, const N: usize, const M: usize, const P: usize>(
    bin: &str,
    system: &S,
    case: Case<'_>,
    extra: &[&str],
) where
    S: System<N, M, P>,
{
    let config = PolicyConfig {
        kind: if case.policy == "mpc" {
            PolicyKind::Mpc
        } else {
            PolicyKind::Kaux
        },
        control_steps: 2,
        ..PolicyConfig::default()
    };
    let id = unique_id(&format!("lockstep-{}", system.name()));
    let dir = std::env::temp_dir().join("mmpc-tests").join(&id);
    std::fs::create_dir_all(&dir).unwrap();
    let names = ServiceNames::new(&id).unwrap();
    let node = create_node("test").unwrap();
    let states = Receiver::<StateSample>::open(&node, &names.state, &STATE_QOS).unwrap();
    let commands = Receiver::<Command>::open(&node, &names.command, &COMMAND_QOS).unwrap();
    let mut args = vec![
        "run",
        "--mode",
        "lockstep",
        "--policy",
        case.policy,
        "--nc",
        "2",
        "--x0",
        case.x0,
        "--disturbance",
        case.disturbance,
        "--run-id",
        &id,
        "--output-dir",
        dir.to_str().unwrap(),
        "--json",
    ];
    args.extend_from_slice(extra);
    let mut child = Process::new(bin)
        .args(&args)
        .env("IOX2_LOG_LEVEL", "Error")
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    let (mut got_states, mut got_commands) = (BTreeMap::new(), BTreeMap::new());
    let drain = |got_states: &mut BTreeMap<u64, StateSample>,
                 got_commands: &mut BTreeMap<u64, Command>| {
        while let Some(s) = states.receive().unwrap() {
            assert!(
                got_states.insert(s.sequence, s).is_none(),
                "sample {} twice",
                s.sequence
            );
        }
        while let Some(c) = commands.receive().unwrap() {
            if c.status == command_status::APPLY {
                got_commands.insert(c.answers_sequence, c);
            }
        }
    };
    while child.try_wait().unwrap().is_none() {
        drain(&mut got_states, &mut got_commands);
        let _ = states.wait(Duration::from_millis(50));
    }
    drain(&mut got_states, &mut got_commands);
    let output = child.wait_with_output().unwrap();
    let summary: serde_json::Value = serde_json::from_slice(&output.stdout).unwrap();
    assert_eq!(output.status.code(), Some(0), "{case:?}: {summary}");

    let (want_states, want_controls, cost) = sim_trace(system, &case, config);
    assert_eq!(got_states.len(), want_states.len(), "{case:?}");
    for (k, want) in want_states.iter().enumerate() {
        let got = &got_states[&(k as u64)];
        assert_eq!(got.state_dim as usize, N, "{case:?}: state_dim");
        assert_eq!(bits(got.state()), bits(want), "state {k} of {case:?}");
    }
    assert_eq!(got_commands.len(), want_controls.len(), "{case:?}");
    for (k, want) in want_controls.iter().enumerate() {
        let got = &got_commands[&(k as u64)];
        assert_eq!(got.control_dim as usize, M, "{case:?}: control_dim");
        assert_eq!(bits(got.control()), bits(want), "command {k} of {case:?}");
    }
    let last = got_states.values().last().unwrap();
    assert!(last.has(state_flags::FINAL | state_flags::IN_TARGET));
    let stats = &summary["plant_stats"];
    assert_eq!(
        stats["cost"].as_f64().unwrap().to_bits(),
        cost.to_bits(),
        "{case:?}: cost"
    );
    let x_final: Vec<f64> = stats["x_final"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    assert_eq!(bits(&x_final), bits(want_states.last().unwrap()));

    let pids: Vec<u64> = summary["pids"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p.as_u64().unwrap())
        .collect();
    assert!(pids
        .iter()
        .all(|&p| p != 0 && p != u64::from(std::process::id())));
    assert!(
        pids[0] != pids[1] && pids[1] != pids[2] && pids[0] != pids[2],
        "{pids:?}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
