//! `minmax-mpc sim` as a user runs it: JSON output, exit codes, and bad
//! input rejected with an error naming the flag and value (exit 2, nothing
//! on stdout).

use std::process::{Command, Output};

fn sim(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_minmax-mpc"))
        .arg("sim")
        .args(args)
        .output()
        .expect("start minmax-mpc")
}

#[test]
fn sim_json_reports_the_documented_fields() {
    let out = sim(&["--json", "--policy", "kaux", "--disturbance", "const:-0.2"]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for key in [
        "reached",
        "t_reach_s",
        "cost",
        "max_radius",
        "steps",
        "x_final",
        "left_x",
    ] {
        assert!(report.get(key).is_some(), "missing {key} in {report}");
    }
    assert_eq!(report["reached"], true);
    assert_eq!(report["x_final"].as_array().unwrap().len(), 3);
    assert!(report["cost"].as_f64().unwrap() > 0.0);
}

#[test]
fn sim_exit_code_says_target_not_reached() {
    // The literal formulas spin for ever in the first quadrant (D1).
    let out = sim(&[
        "--json",
        "--policy",
        "kaux",
        "--formulas",
        "literal",
        "--x0",
        "0.5,0.5,0",
        "--t-max",
        "2",
    ]);
    assert_eq!(out.status.code(), Some(3));
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(report["reached"], false);
    assert!(report["t_reach_s"].is_null());
}

#[test]
fn sim_rejects_bad_input_naming_the_flag_and_value() {
    let cases: &[(&[&str], &str)] = &[
        (&["--x0", "0.1,0.2"], "--x0 '0.1,0.2'"),
        (&["--x0", "0.1,NaN,0"], "--x0 '0.1,NaN,0'"),
        (&["--x0", "0.9,0.9,0"], "outside X"),
        (&["--x0", "a,b,c"], "'a' is not a number"),
        (&["--disturbance", "const:0.3"], "const:0.3"),
        (&["--disturbance", "gauss"], "'gauss'"),
        (&["--delta", "0.05"], "--delta"),
        (&["--delta", "0.05"], "0.05"),
        (&["--formulas", "printed"], "--formulas"),
        (&["--t-max", "-1"], "--t-max -1"),
        (&["--nc", "0"], "--nc 0"),
    ];
    for (args, needle) in cases {
        let mut all = vec!["--policy", "kaux", "--json"];
        all.extend_from_slice(args);
        let out = sim(&all);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {stderr}");
        assert!(
            stderr.contains(needle),
            "{args:?}: '{stderr}' lacks '{needle}'"
        );
        assert!(out.stdout.is_empty(), "{args:?} wrote to stdout");
    }
    let out = sim(&["--policy", "pid"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("'pid'"));
}

#[test]
fn sim_into_a_closed_pipe_ends_quietly() {
    // `sim … | head -1` once head has gone: every write meets a closed pipe.
    let (reader, writer) = std::io::pipe().unwrap();
    drop(reader);
    let out = Command::new(env!("CARGO_BIN_EXE_minmax-mpc"))
        .args(["sim", "--policy", "kaux"])
        .stdout(writer)
        .output()
        .expect("start minmax-mpc");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert_ne!(out.status.code(), Some(101), "{stderr}");
}
