//! The real-viewer harness shared by the viewer tests of the root crate
//! and of example crates (included with `#[path]`): opens recordings in
//! Foxglove Studio 1.48's web build in headless Chromium
//! (`tests/foxglove/view-recording.mjs`) with a layout imported through the
//! app's own button, and compares what the app shows with the file's own
//! records, counted by the Python `mcap` package
//! (`tests/foxglove/mcap_facts.py`). See `tests/foxglove_viewer.rs`.

use serde_json::Value;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const VIEWER_SETUP: &str = ".ci/setup.d/20-foxglove-viewer.sh";
/// The whole viewer run (both recordings) is killed after this.
const VIEWER_LIMIT: Duration = Duration::from_secs(600);

/// The repository: the nearest ancestor of the test's crate that holds
/// the harness (the root crate, or an example crate under it).
pub fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .ancestors()
        .find(|dir| dir.join("tests/foxglove/view-recording.mjs").exists())
        .expect("the repository with tests/foxglove/")
        .to_path_buf()
}

/// Fails with the setup script's name when a tool is missing.
pub fn require_tools() {
    let chromium = std::env::var("CHROMIUM").unwrap_or_else(|_| "/usr/bin/chromium".into());
    assert!(
        Path::new(&chromium).exists(),
        "{chromium} missing: run bash {VIEWER_SETUP}"
    );
    let node = Command::new("node").arg("--version").output();
    assert!(
        node.is_ok_and(|o| o.status.success()),
        "node (Node.js) missing: run bash {VIEWER_SETUP}"
    );
    let studio = root().join("tests/foxglove/node_modules/@foxglove/studio-base/assets/index.js");
    assert!(
        studio.exists(),
        "{} missing: run bash {VIEWER_SETUP}",
        studio.display()
    );
    assert!(
        root().join(".venv/bin/python").exists(),
        ".venv/bin/python missing: run bash .ci/setup.d/10-python-venv.sh"
    );
}

pub fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("foxglove-viewer-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir
}

/// The file's topics, counts and first/last log time, counted by the Python
/// `mcap` package from the records.
pub fn file_facts(file: &Path) -> Value {
    let output = Command::new(root().join(".venv/bin/python"))
        .arg(root().join("tests/foxglove/mcap_facts.py"))
        .arg(file)
        .output()
        .expect("run mcap_facts.py");
    assert!(
        output.status.success(),
        "mcap_facts.py {}: {}",
        file.display(),
        String::from_utf8_lossy(&output.stderr)
    );
    serde_json::from_slice(&output.stdout).expect("mcap_facts.py JSON")
}

/// Runs `bin run --mode MODE --json` (plant, controller and recorder over
/// iceoryx2, under a run id of this test process) with its run directory
/// under `dir`; returns the recording's path.
pub fn run_three_processes(bin: &str, mode: &str, dir: &Path) -> PathBuf {
    let run_id = format!("fv-{mode}-{}", std::process::id());
    let output = Command::new(bin)
        .args(["run", "--mode", mode, "--run-id", &run_id, "--json"])
        .arg("--output-dir")
        .arg(dir)
        .env("IOX2_LOG_LEVEL", "Error")
        .stderr(Stdio::inherit())
        .output()
        .expect("run the three processes");
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert!(
        output.status.success(),
        "the {mode} run failed ({}): {stdout}",
        output.status
    );
    let summary: Value = serde_json::from_str(stdout.trim()).expect("the run's JSON summary");
    PathBuf::from(summary["files"]["mcap"].as_str().expect("files.mcap"))
}

/// Opens the recordings in the viewer with `layout`, checks what it shows
/// of each against the file's own facts ([`check_recording`]) and prints a
/// line per recording; returns the report and every disagreement.
pub fn view_and_check(
    dir: &Path,
    layout: &Path,
    recordings: &[(&str, &Path)],
) -> (Value, Vec<String>) {
    let facts: Vec<Value> = recordings.iter().map(|(_, f)| file_facts(f)).collect();
    let report = view(dir, layout, recordings, &facts);
    println!(
        "{}: report {}, screenshots in {}",
        report["viewer"].as_str().unwrap_or("viewer"),
        dir.join("viewer-report.json").display(),
        dir.join("viewer").display()
    );
    let mut failures = Vec::new();
    for ((name, _), facts) in recordings.iter().zip(&facts) {
        let shown = &report["recordings"][name];
        println!(
            "{name}: {} .. {} ({}), {} topics, {} problems, plots settled: {} after {} reads and {} reload(s) for a hole {}, viewed in {} s",
            shown["startTime"],
            shown["endTime"],
            shown["duration"],
            shown["topics"].as_array().map_or(0, Vec::len),
            shown["problems"]["badge"],
            shown["plotsSettled"],
            shown["plotReads"].as_array().map_or(0, Vec::len),
            shown["plotHoles"].as_array().map_or(0, Vec::len),
            shown["plotHoles"],
            shown["viewSeconds"]
        );
        failures.extend(check_recording(name, shown, facts, layout));
    }
    (report, failures)
}

/// Opens the recordings in the viewer with `layout` imported; returns its
/// report. `facts` ([`file_facts`], one per recording) give the state
/// count the viewer waits for before it reads the plots for good.
pub fn view(dir: &Path, layout: &Path, recordings: &[(&str, &Path)], facts: &[Value]) -> Value {
    let report_path = dir.join("viewer-report.json");
    let mut command = Command::new("node");
    command
        .arg(root().join("tests/foxglove/view-recording.mjs"))
        .arg("--layout")
        .arg(layout)
        .arg("--out")
        .arg(dir.join("viewer"));
    for ((name, _), facts) in recordings.iter().zip(facts) {
        let states = facts["topics"]["/plant/state"]["count"]
            .as_u64()
            .unwrap_or(0);
        command
            .arg("--expect-states")
            .arg(format!("{name}={states}"));
    }
    for (name, file) in recordings {
        command.arg(format!("{name}={}", file.display()));
    }
    let mut child = command
        .stdout(std::fs::File::create(&report_path).expect("report file"))
        .stderr(Stdio::inherit())
        .spawn()
        .expect("start node");
    let start = Instant::now();
    let status = loop {
        if let Some(status) = child.try_wait().expect("poll node") {
            break status;
        }
        if start.elapsed() > VIEWER_LIMIT {
            let _ = child.kill();
            panic!("the viewer did not finish within {VIEWER_LIMIT:?}");
        }
        std::thread::sleep(Duration::from_millis(200));
    };
    assert!(status.success(), "view-recording.mjs failed ({status})");
    let text = std::fs::read_to_string(&report_path).expect("viewer report");
    serde_json::from_str(&text).expect("viewer report JSON")
}

/// `(panel id, series label, path)` of every Plot series in `layout`.
fn layout_plot_series(layout: &Path) -> Vec<(String, String, String)> {
    let text = std::fs::read_to_string(layout).expect("layout");
    let layout: Value = serde_json::from_str(&text).expect("layout JSON");
    let mut series = Vec::new();
    for (id, config) in layout["configById"].as_object().expect("configById") {
        if !id.starts_with("Plot!") {
            continue;
        }
        for path in config["paths"].as_array().into_iter().flatten() {
            let value = path["value"].as_str().unwrap_or_default().to_string();
            let label = path["label"].as_str().unwrap_or(&value).to_string();
            series.push((id.clone(), label, value));
        }
    }
    series
}

/// Shown (ms, as the sidebar displays it) against the true time (ns).
fn within_display_precision(shown_ms: &Value, true_ns: i128) -> bool {
    shown_ms
        .as_f64()
        .is_some_and(|ms| (ms as i128 * 1_000_000 - true_ns).abs() < 1_000_000)
}

/// Everything the viewer shows of recording `name` opened with `layout`
/// that disagrees with the file.
pub fn check_recording(name: &str, shown: &Value, facts: &Value, layout: &Path) -> Vec<String> {
    let mut failures = Vec::new();
    let mut fail = |what: String| failures.push(format!("{name}: {what}"));

    let problems = &shown["problems"];
    if problems["badge"] != 0 || !problems["listed"].as_array().is_some_and(Vec::is_empty) {
        fail(format!(
            "Data source sidebar lists {} problems: {}",
            problems["badge"], problems["listed"]
        ));
    }

    // Topics: the same set, each with its schema and count.
    let in_file: BTreeMap<String, (String, u64)> = facts["topics"]
        .as_object()
        .expect("topics")
        .iter()
        .map(|(topic, t)| {
            let schema = t["schema"].as_str().unwrap_or_default().to_string();
            (topic.clone(), (schema, t["count"].as_u64().unwrap_or(0)))
        })
        .collect();
    let listed: BTreeMap<String, (String, u64)> = shown["topics"]
        .as_array()
        .into_iter()
        .flatten()
        .map(|t| {
            let schema = t["schema"].as_str().unwrap_or_default().to_string();
            let topic = t["topic"].as_str().unwrap_or_default().to_string();
            (topic, (schema, t["count"].as_u64().unwrap_or(0)))
        })
        .collect();
    if listed != in_file {
        fail(format!(
            "topics (schema, count) listed {listed:?}, in the file {in_file:?}"
        ));
    }

    // Times: the first and last message of the run.
    let first = facts["first_log_time_ns"].as_i64().unwrap_or(0) as i128;
    let last = facts["last_log_time_ns"].as_i64().unwrap_or(0) as i128;
    for (label, key, true_ns) in [
        ("START TIME", "startTimeMs", first),
        ("END TIME", "endTimeMs", last),
        ("DURATION", "durationMs", last - first),
    ] {
        if !within_display_precision(&shown[key], true_ns) {
            let text_key = key.trim_end_matches("Ms");
            fail(format!(
                "{label} shows '{}', the file's is {:.3} ms",
                shown[text_key].as_str().unwrap_or("?"),
                true_ns as f64 / 1e6
            ));
        }
    }

    // Plots: every panel has data; /plant/state fields have every sample.
    let plots: BTreeMap<String, &Value> = shown["plots"]
        .as_array()
        .into_iter()
        .flatten()
        .map(|p| {
            (
                p["panel"].as_str().unwrap_or_default().to_string(),
                &p["series"],
            )
        })
        .collect();
    let states = in_file.get("/plant/state").map_or(0, |s| s.1);
    let mut panels_with_data = BTreeMap::new();
    for (panel, label, path) in layout_plot_series(layout) {
        let Some(series) = plots.get(&panel) else {
            fail(format!(
                "Plot panel {panel} of the layout is not on the page"
            ));
            continue;
        };
        let points = series[&label]["points"].as_u64().unwrap_or(0);
        let finite = series[&label]["finite"].as_u64().unwrap_or(0);
        *panels_with_data.entry(panel.clone()).or_insert(0) += finite;
        let simple_state_field = path
            .strip_prefix("/plant/state.")
            .is_some_and(|field| field.chars().all(|c| c.is_alphanumeric() || c == '_'));
        if simple_state_field && (points != states || finite != states) {
            fail(format!(
                "{panel} '{label}' ({path}) plots {points} points ({finite} finite), the file has {states} state samples"
            ));
        }
    }
    for (panel, finite) in panels_with_data {
        if finite < 2 {
            fail(format!("{panel} shows no data ({finite} finite points)"));
        }
    }

    for key in ["threeDErrorsAtOpen", "threeDErrorsMidRun"] {
        if !shown[key].as_array().is_some_and(Vec::is_empty) {
            fail(format!("the 3D panel lists errors ({key}): {}", shown[key]));
        }
    }
    failures
}
