//! Lockstep runs of the real three-process system equal the single-process
//! `sim` bit for bit: every state sample and every command.

mod ipc_support;

use controller::policy::{Policy, PolicyConfig, PolicyKind};
use ipc_support::*;
use minmax_mpc::sim::{build_model, parse_disturbance, parse_x0, simulate};
use plant::simulator::Simulator;
use shared::contract::ports::{create_node, Receiver};
use shared::contract::{
    command_status, state_flags, Command, ServiceNames, StateSample, COMMAND_QOS, STATE_QOS,
};
use shared::model::BangBangDesign;
use std::collections::BTreeMap;
use std::time::Duration;

/// The per-step trace of `sim`'s loop: the state at each sample and the
/// control decided for it (same code path as `sim::simulate`).
fn sim_trace(x0: &str, disturbance: &str, config: PolicyConfig) -> (Vec<[f64; 3]>, Vec<[f64; 2]>) {
    let model = build_model("corrected", None).unwrap();
    let params = *model.params();
    let x = parse_x0(x0, &params).unwrap();
    let d = parse_disturbance(disturbance, params.d_max).unwrap();
    let mut policy = Policy::new(model, config).unwrap();
    let mut plant = Simulator::new(model, d, x);
    let max_steps = (20.0 / params.delta).ceil() as u64;
    let (mut states, mut controls) = (Vec::new(), Vec::new());
    loop {
        let x = *plant.state();
        states.push([x[0], x[1], x[2]]);
        if model.in_target(&x) || plant.interval() >= max_steps {
            break;
        }
        let u = policy.decide(&x).unwrap().control;
        controls.push([u[0], u[1]]);
        let record = plant.advance(&u);
        if !record.stayed_in_state_constraint {
            states.push({
                let x = plant.state();
                [x[0], x[1], x[2]]
            });
            break;
        }
    }
    (states, controls)
}

fn bits<const N: usize>(values: &[f64]) -> [u64; N] {
    std::array::from_fn(|i| values[i].to_bits())
}

#[test]
fn lockstep_runs_equal_sim_bit_for_bit_from_several_states() {
    let cases = [
        ("-0.7071,0.7071,-0.7854", "none", "kaux"),
        ("0.5,-0.3,2.0", "random:7", "kaux"),
        ("-0.2,-0.6,0.3", "const:0.05", "kaux"),
        ("0.5,-0.3,2.0", "random:7", "mpc"),
    ];
    for (i, (x0, disturbance, policy)) in cases.into_iter().enumerate() {
        let config = PolicyConfig {
            kind: if policy == "mpc" {
                PolicyKind::Mpc
            } else {
                PolicyKind::Kaux
            },
            control_steps: 2,
            ..PolicyConfig::default()
        };
        let id = run_id(&format!("lockstep{i}"));
        let dir = temp_dir(&id);
        let names = ServiceNames::new(&id).unwrap();
        let node = create_node("test").unwrap();
        let states = Receiver::<StateSample>::open(&node, &names.state, &STATE_QOS).unwrap();
        let commands = Receiver::<Command>::open(&node, &names.command, &COMMAND_QOS).unwrap();
        let mut child = spawn(&[
            "run",
            "--mode",
            "lockstep",
            "--policy",
            policy,
            "--nc",
            "2",
            "--x0",
            x0,
            "--disturbance",
            disturbance,
            "--run-id",
            &id,
            "--output-dir",
            dir.to_str().unwrap(),
            "--json",
        ]);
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
        assert_eq!(output.status.code(), Some(0), "{summary}");

        let (want_states, want_controls) = sim_trace(x0, disturbance, config);
        assert_eq!(got_states.len(), want_states.len(), "case {x0}");
        for (k, want) in want_states.iter().enumerate() {
            let got = &got_states[&(k as u64)];
            assert_eq!(bits::<3>(got.state()), bits::<3>(want), "state {k} of {x0}");
        }
        assert_eq!(got_commands.len(), want_controls.len());
        for (k, want) in want_controls.iter().enumerate() {
            assert_eq!(
                bits::<2>(got_commands[&(k as u64)].control()),
                bits::<2>(want),
                "command {k}"
            );
        }
        let last = got_states.values().last().unwrap();
        assert!(last.has(state_flags::FINAL | state_flags::IN_TARGET));

        // And the summary of `sim` itself agrees.
        let model = build_model("corrected", None).unwrap();
        let x = parse_x0(x0, model.params()).unwrap();
        let d = parse_disturbance(disturbance, model.params().d_max).unwrap();
        let report = simulate(model, x, config, d, 20.0).unwrap();
        assert_eq!(report.steps + 1, got_states.len() as u64);
        assert_eq!(bits::<3>(&report.x_final), bits::<3>(last.state()));
        let stats = &summary["plant_stats"];
        assert_eq!(
            stats["cost"].as_f64().unwrap().to_bits(),
            report.cost.to_bits()
        );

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
}
