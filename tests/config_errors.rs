//! Malformed scenario files and flag values, through the real binary: every
//! error names the key or flag and the value, exits 2 and starts nothing.
//! (`tests/sim_cli.rs` covers the `sim` flags; this file covers the scenario
//! TOML of `run`, `plant` and `controller`, and the flags of `run`.)
//!
//! Every case that is not a parse error would be a valid run with the base
//! flags (lockstep, k_aux, 0.3 s), so a check that went missing shows up
//! as a run that exits 0 or 3 instead of 2.

mod ipc_support;

use ipc_support::*;
use std::process::{Command, Output};

fn minmax(args: &[&str]) -> Output {
    Command::new(BIN)
        .args(args)
        .env("IOX2_LOG_LEVEL", "Error")
        .output()
        .expect("start minmax-mpc")
}

/// Asserts exit 2, every needle in stderr and nothing on stdout.
fn assert_bad_input(what: &str, out: &Output, needles: &[&str]) {
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{what}: {stderr}");
    for needle in needles {
        assert!(
            stderr.contains(needle),
            "{what}: '{}' lacks '{needle}'",
            stderr.trim()
        );
    }
    assert!(out.stdout.is_empty(), "{what} wrote to stdout");
}

/// (TOML text, what the error must contain: the key and the value).
const BAD_SCENARIOS: &[(&str, &[&str])] = &[
    // Unknown keys.
    ("speed = 1.0", &["speed"]),
    ("t_mx = 3.0", &["t_mx"]),
    ("[solver]\nnc = 2", &["solver"]),
    // Wrong types.
    ("t_max = \"fast\"", &["t_max", "fast"]),
    ("nc = 1.5", &["nc", "1.5"]),
    ("nc = -1", &["nc", "-1"]),
    ("x0 = \"0,0,0\"", &["x0", "0,0,0"]),
    ("x0 = [0.1, 0.2]", &["x0"]),
    ("x0 = [0.1, 0.2, 0.3, 0.4]", &["x0"]),
    ("mode = \"fast\"", &["mode", "fast"]),
    ("policy = \"pid\"", &["policy", "pid"]),
    ("adversary = \"weak\"", &["adversary", "weak"]),
    ("plant = \"robot\"", &["plant", "robot"]),
    ("formulas = \"printed\"", &["formulas", "printed"]),
    ("run_id = 7", &["run_id", "7"]),
    ("delta = \"small\"", &["delta", "small"]),
    // Not TOML at all.
    ("x0 = [", &["x0"]),
    // Out of range, for every validated key.
    ("x0 = [2.0, 0.0, 0.0]", &["x0", "2.0", "outside X"]),
    ("x0 = [0.8, 0.8, 0.0]", &["x0", "0.8"]),
    ("x0 = [0.0, 0.0, nan]", &["x0", "NaN"]),
    ("x0 = [inf, 0.0, 0.0]", &["x0", "inf"]),
    ("x0 = [0.0, -inf, 0.0]", &["x0", "inf"]),
    ("nc = 0", &["nc", "0"]),
    ("nc = 99", &["nc", "99"]),
    ("t_max = 0.0", &["t_max", "0"]),
    ("t_max = -1.0", &["t_max", "-1"]),
    ("t_max = nan", &["t_max", "NaN"]),
    ("t_max = inf", &["t_max", "inf"]),
    ("delta = -1.0", &["delta", "-1"]),
    ("delta = 0.0", &["delta", "0"]),
    ("delta = 1.0", &["delta", "1"]),
    ("delta = nan", &["delta", "NaN"]),
    ("watchdog_timeout = 0.0", &["watchdog_timeout", "0"]),
    ("watchdog_timeout = -0.5", &["watchdog_timeout", "-0.5"]),
    ("watchdog_timeout = nan", &["watchdog_timeout", "NaN"]),
    ("watchdog_timeout = inf", &["watchdog_timeout", "inf"]),
    ("disturbance = \"const:5\"", &["disturbance", "const:5"]),
    ("disturbance = \"const:nan\"", &["disturbance", "const:nan"]),
    (
        "disturbance = \"random:abc\"",
        &["disturbance", "random:abc"],
    ),
    ("disturbance = \"wind\"", &["disturbance", "wind"]),
    ("run_id = \"a/b\"", &["run_id", "a/b"]),
    ("run_id = \"a b\"", &["run_id", "a b"]),
];

/// Flags that make an accidentally valid `run` short and deterministic.
const BASE: &[&str] = &["--mode", "lockstep", "--policy", "kaux", "--t-max", "0.3"];

#[test]
fn run_rejects_each_bad_scenario_file_naming_key_and_value() {
    let id = run_id("cfg-run");
    let dir = temp_dir(&id);
    let output_dir = dir.join("runs");
    for (i, (toml, needles)) in BAD_SCENARIOS.iter().enumerate() {
        let path = dir.join(format!("bad-{i}.toml"));
        std::fs::write(&path, toml).unwrap();
        let mut args = vec!["run", "--config", path.to_str().unwrap()];
        // A flag overrides the file: leave out the ones the file sets.
        for pair in BASE.chunks(2) {
            if !toml.starts_with(&pair[0][2..].replace('-', "_")) {
                args.extend_from_slice(pair);
            }
        }
        args.extend_from_slice(&["--output-dir", output_dir.to_str().unwrap(), "--quiet"]);
        assert_bad_input(toml, &minmax(&args), needles);
    }
    assert!(!output_dir.exists(), "a bad scenario must not start a run");
    let missing = dir.join("missing.toml");
    let out = minmax(&["run", "--config", missing.to_str().unwrap()]);
    assert_bad_input("missing file", &out, &["--config", "missing.toml"]);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn plant_and_controller_reject_bad_scenario_files_naming_key_and_value() {
    let id = run_id("cfg-roles");
    let dir = temp_dir(&id);
    // Every fourth case is enough here: the same parser and validation as
    // `run`, this checks the roles map them to exit 2 too.
    for (i, (toml, needles)) in BAD_SCENARIOS.iter().enumerate().step_by(4) {
        if toml.starts_with("run_id") {
            continue; // The roles take the run id from --run-id.
        }
        let path = dir.join(format!("bad-{i}.toml"));
        std::fs::write(&path, toml).unwrap();
        for role in ["plant", "controller"] {
            let out = minmax(&[role, "--run-id", &id, "--scenario", path.to_str().unwrap()]);
            assert_bad_input(&format!("{role}: {toml}"), &out, needles);
        }
    }
    for (role, run) in [("plant", "a/b"), ("controller", ""), ("controller", "x y")] {
        let out = minmax(&[role, "--run-id", run]);
        assert_bad_input(&format!("{role} --run-id '{run}'"), &out, &["run", run]);
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn run_rejects_bad_flag_values_naming_flag_and_value() {
    let cases: &[(&[&str], &[&str])] = &[
        (&["--x0", "0.1,0.2"], &["--x0", "0.1,0.2"]),
        (&["--x0", "0.1,0.2,0.3,0.4"], &["--x0", "0.1,0.2,0.3,0.4"]),
        (&["--x0", "0.1,NaN,0"], &["--x0", "NaN"]),
        (&["--x0", "inf,0,0"], &["--x0", "inf"]),
        (&["--x0", "0.9,0.9,0"], &["--x0", "0.9,0.9,0", "outside X"]),
        (&["--x0", "a,b,c"], &["--x0", "'a'"]),
        (&["--x0", ""], &["--x0"]),
        (&["--x0", "1e999,0,0"], &["--x0", "1e999"]),
        (
            &["--disturbance", "const:0.3"],
            &["--disturbance", "const:0.3"],
        ),
        (
            &["--disturbance", "const:-inf"],
            &["--disturbance", "const:-inf"],
        ),
        (&["--disturbance", "random:"], &["--disturbance", "random:"]),
        (
            &["--disturbance", "random:-1"],
            &["--disturbance", "random:-1"],
        ),
        (&["--disturbance", "gauss"], &["--disturbance", "gauss"]),
        (&["--nc", "0"], &["--nc", "0"]),
        (&["--nc", "99"], &["--nc", "99"]),
        (&["--nc", "two"], &["--nc", "two"]),
        (&["--nc", "-1"], &["--nc", "-1"]),
        (&["--t-max", "nan"], &["--t-max", "NaN"]),
        (&["--t-max", "inf"], &["--t-max", "inf"]),
        (&["--t-max", "0"], &["--t-max", "0"]),
        (&["--delta", "0.05"], &["--delta", "0.05"]),
        (&["--delta", "-0.01"], &["--delta", "-0.01"]),
        (&["--delta", "nan"], &["--delta", "NaN"]),
        (&["--watchdog-timeout", "0"], &["--watchdog-timeout", "0"]),
        (
            &["--watchdog-timeout", "nan"],
            &["--watchdog-timeout", "NaN"],
        ),
        (&["--formulas", "printed"], &["--formulas", "printed"]),
        (&["--mode", "fast"], &["--mode", "fast"]),
        (&["--plant", "robot"], &["--plant", "robot"]),
        (&["--policy", "pid"], &["--policy", "pid"]),
        (&["--run-id", "a/b"], &["run", "a/b"]),
        (&["--run-id", ".."], &["--run-id", "'..'"]),
        (&["--run-id", "."], &["--run-id", "'.'"]),
        (
            &["--watchdog-timeout", "100"],
            &["--watchdog-timeout", "100"],
        ),
        (&["--run-id", ""], &["--run-id"]),
        (&["--speed", "1"], &["--speed"]),
        (&["--spin-us=-1"], &["--spin-us", "-1"]),
        (&["--spin-us", "100000"], &["--spin-us 100000", "δ"]),
        (
            &["--spin-us", "300", "--plant", "external"],
            &["--spin-us 300", "--plant sim"],
        ),
    ];
    let id = run_id("cfg-flags");
    let dir = temp_dir(&id);
    let output_dir = dir.join("runs");
    for (flags, needles) in cases {
        let mut args = vec!["run"];
        for pair in BASE.chunks(2) {
            if !flags.contains(&pair[0]) {
                args.extend_from_slice(pair);
            }
        }
        args.extend_from_slice(flags);
        args.extend_from_slice(&["--output-dir", output_dir.to_str().unwrap(), "--quiet"]);
        assert_bad_input(&format!("{flags:?}"), &minmax(&args), needles);
    }
    assert!(!output_dir.exists(), "a bad flag must not start a run");
    // `--run-id ..` must not have written next to the output directory.
    let beside: Vec<_> = std::fs::read_dir(&dir).unwrap().flatten().collect();
    assert!(
        beside.is_empty(),
        "files outside the output directory: {beside:?}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// The first `N_c` above the limit is refused before anything starts, by
/// flag and by file, also with the MPC (whose solver has the tighter limit:
/// a limit that only the payload set let `--nc 7` start a run whose
/// controller then exited 2 and the launcher 1).
#[test]
fn the_first_nc_above_the_limit_is_refused_up_front() {
    let limit = shared::scenario::NC_MAX;
    assert!(limit <= shared::model::MAX_CONTROL_STEPS);
    let first_invalid = (limit + 1).to_string();
    let id = run_id("cfg-nc-limit");
    let dir = temp_dir(&id);
    let output_dir = dir.join("runs");
    let out_dir = output_dir.to_str().unwrap();
    for policy in ["kaux", "mpc"] {
        let base = [
            "run", "--mode", "lockstep", "--policy", policy, "--t-max", "0.3",
        ];
        let mut args = base.to_vec();
        args.extend_from_slice(&["--nc", &first_invalid, "--output-dir", out_dir, "--quiet"]);
        assert_bad_input(
            &format!("--nc {first_invalid} --policy {policy}"),
            &minmax(&args),
            &["--nc", &first_invalid, &limit.to_string()],
        );
        let path = dir.join("nc.toml");
        std::fs::write(&path, format!("nc = {first_invalid}")).unwrap();
        let mut args = base.to_vec();
        args.extend_from_slice(&["--config", path.to_str().unwrap(), "--output-dir", out_dir]);
        args.push("--quiet");
        assert_bad_input(
            &format!("nc = {first_invalid} --policy {policy}"),
            &minmax(&args),
            &["nc", &first_invalid],
        );
    }
    assert!(!output_dir.exists(), "a refused N_c must not start a run");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn an_unclosed_toml_value_quotes_the_line_that_opened_it() {
    let id = run_id("cfg-open");
    let dir = temp_dir(&id);
    for (toml, line) in [
        (
            "mode = \"lockstep\"\nx0 = [\nt_max = 3\n",
            "line 2: 'x0 = ['",
        ),
        (
            "mode = \"lockstep\"\nt_max = 3\nx0 = [\n",
            "line 3: 'x0 = ['",
        ),
        // A value that is wrong on its own line is quoted as before.
        (
            "mode = \"lockstep\"\nt_max = \"3\"\n",
            "line 2: 't_max = \"3\"'",
        ),
    ] {
        let path = dir.join("open.toml");
        std::fs::write(&path, toml).unwrap();
        let out = minmax(&["run", "--config", path.to_str().unwrap(), "--quiet"]);
        assert_bad_input(toml, &out, &[line]);
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn an_output_dir_that_is_a_file_or_read_only_is_named() {
    let id = run_id("cfg-outdir");
    let dir = temp_dir(&id);
    let file = dir.join("a-file");
    std::fs::write(&file, "").unwrap();
    let mut args = vec!["run", "--run-id", &id];
    args.extend_from_slice(BASE);
    let file_arg = file.to_str().unwrap();
    let out = minmax(&[&args[..], &["--output-dir", file_arg, "--quiet"]].concat());
    assert_bad_input("--output-dir a file", &out, &["--output-dir", file_arg]);
    // Read-only: a read-only file system (/proc), and (unless root, who
    // may write anyway) a directory without write permission.
    let out = minmax(&[&args[..], &["--output-dir", "/proc/mmpc-runs", "--quiet"]].concat());
    assert_bad_input(
        "--output-dir /proc",
        &out,
        &["--output-dir", "/proc/mmpc-runs"],
    );
    // SAFETY: geteuid has no preconditions.
    if unsafe { libc::geteuid() } != 0 {
        use std::os::unix::fs::PermissionsExt;
        let read_only = dir.join("read-only");
        std::fs::create_dir(&read_only).unwrap();
        std::fs::set_permissions(&read_only, std::fs::Permissions::from_mode(0o555)).unwrap();
        let arg = read_only.to_str().unwrap();
        let out = minmax(&[&args[..], &["--output-dir", arg, "--quiet"]].concat());
        assert_bad_input("--output-dir read-only", &out, &["--output-dir", arg]);
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn recorder_flags_with_negative_values_are_refused_by_name() {
    let id = run_id("cfg-rec");
    let dir = temp_dir(&id);
    let output = dir.join("x.mcap");
    let output = output.to_str().unwrap();
    for (flag, value) in [
        ("--flush-interval-s", "-1"),
        ("--flush-interval-s", "0"),
        ("--linger-s", "-1"),
        ("--linger-s", "-0.5"),
    ] {
        let out = minmax(&[
            "recorder", "record", "--run-id", &id, "--output", output, flag, value,
        ]);
        assert_bad_input(&format!("{flag} {value}"), &out, &[flag, value]);
        assert!(
            !String::from_utf8_lossy(&out.stderr).contains("unexpected argument"),
            "clap took {value} for a flag"
        );
    }
    assert!(!dir.join("x.mcap").exists(), "nothing may be written");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn recorder_verify_of_a_missing_file_prints_the_os_error_once() {
    let out = minmax(&["recorder", "verify", "/nonexistent/run.mcap"]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("/nonexistent/run.mcap"), "{stderr}");
    assert_eq!(
        stderr.matches("No such file or directory").count(),
        1,
        "{stderr}"
    );
}
