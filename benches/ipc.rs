//! IPC benchmark of the three-process system (prints numbers, asserts none).
//!
//! `cargo bench --bench ipc` (add `-- --samples N` to change the realtime
//! sample count, default 10 000; the realtime-tail target run is
//! `cargo bench --bench ipc -- --samples 100000`). Options:
//!
//! * `--compare LABEL=BINARY` (repeatable): also run the realtime part with
//!   another build of `minmax-mpc` (say, the commit before a change), back
//!   to back with this one in the same run, so a before/after ratio is not
//!   skewed by the machine's load changing between runs;
//! * `--recorder`: also run the realtime part with a recorder attached (the
//!   RTT with and without a third reader), for this build and for each
//!   `--compare` build;
//! * `--skip-lockstep`: leave out part 3;
//! * `--rt-priority N`: instead of parts 2 and 3, run the realtime part
//!   under two busy-loop CPU hogs (one per core), without and then with
//!   `--realtime-priority N --lock-memory` on plant and controller, and
//!   print the table of overruns and p99 (if the OS refuses SCHED_FIFO,
//!   the plant exits with the OS error and the bench says so); with
//!   `--stress-ng` the load is `stress-ng --cpu 2` instead of the hog
//!   threads (skipped, with the reason printed, if `stress-ng` is not
//!   installed);
//! * `--timeline`: also write each realtime run's per-sample timeline
//!   (`--timeline` of plant, controller and recorder) and print its
//!   joined report (`minmax-mpc timeline DIR`: per-stage p50/p99/max, the
//!   slowest samples and the marked work that overlapped them).
//!
//! It measures, on this machine, in one run:
//!
//! 1. **Baseline**: a minimal iceoryx2 ping-pong between this process and a
//!    copy of itself — a 96-byte sample out, a 72-byte answer back, both
//!    sides sleeping on event services exactly as plant and controller do,
//!    paced at the same δ with absolute deadlines.
//! 2. **Realtime**: `plant` and `controller` processes (k_aux, δ = 5 ms,
//!    `--ignore-target` so the run lasts N samples): the plant's
//!    state→command round trip minus the controller's compute time (the IPC
//!    overhead alone), p50/p99/max; deadline overruns; CPU % per process.
//! 3. **Lockstep**: samples per second for `N_c = 1` and `2` (the MPC if
//!    this build has it, else k_aux) and the real-time factor.
//!
//! The report ends with the overhead ratio to the baseline.

use plant::runtime::realtime::OVERRUN_TOLERANCE;
use shared::contract::ports::{create_node, sleep, IpcNode, Receiver, Sender};
use shared::contract::{Command, ServiceNames, StateSample, COMMAND_QOS, STATE_QOS};
use std::path::{Path, PathBuf};
use std::process::{Child, Command as Process, Stdio};
use std::time::{Duration, Instant};

const BIN: &str = env!("CARGO_BIN_EXE_minmax-mpc");
const DELTA_S: f64 = 0.005;

/// `--timeline`: this build's realtime runs write and report timelines.
static TIMELINE: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

fn main() {
    if std::env::var("MMPC_BENCH_ROLE").as_deref() == Ok("pong") {
        pong(&std::env::var("MMPC_BENCH_RUN").unwrap_or_default());
        return;
    }
    let args: Vec<String> = std::env::args().collect();
    let samples: u64 = args
        .iter()
        .position(|a| a == "--samples")
        .and_then(|i| args.get(i + 1))
        .and_then(|v| v.parse().ok())
        .unwrap_or(10_000);
    let compare: Vec<(String, String)> = args
        .iter()
        .enumerate()
        .filter(|(_, a)| *a == "--compare")
        .filter_map(|(i, _)| args.get(i + 1))
        .filter_map(|v| v.split_once('='))
        .map(|(label, bin)| (label.to_string(), bin.to_string()))
        .collect();
    let with_recorder = args.iter().any(|a| a == "--recorder");
    TIMELINE.store(
        args.iter().any(|a| a == "--timeline"),
        std::sync::atomic::Ordering::Relaxed,
    );
    let dir = std::env::temp_dir().join(format!("mmpc-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();

    println!("IPC bench: {samples} samples at δ = {} ms", DELTA_S * 1e3);
    print_load("start");
    let baseline = ping_pong(samples);
    println!(
        "baseline ping-pong (event-driven, paced):   RTT µs p50 {:8.1} p99 {:8.1} max {:8.1}   CPU % ping {:.1} pong {:.1}",
        baseline.p50, baseline.p99, baseline.max, baseline.cpu_a, baseline.cpu_b
    );
    println!(
        "  baseline wake-ups: {} of {} more than 0.1 δ late (the plant's overrun rule), max lateness {:.0} µs",
        baseline.overruns, baseline.samples, baseline.max_lateness_us
    );
    let rt_priority = args
        .iter()
        .position(|a| a == "--rt-priority")
        .and_then(|i| args.get(i + 1))
        .cloned();
    if let Some(priority) = rt_priority {
        let stress_ng = args.iter().any(|a| a == "--stress-ng");
        rt_comparison(&dir, samples, &priority, &baseline, stress_ng);
        let _ = std::fs::remove_dir_all(&dir);
        return;
    }
    let mut runs = vec![("this build".to_string(), BIN.to_string(), false)];
    if with_recorder {
        runs.push(("this build + recorder".to_string(), BIN.to_string(), true));
    }
    for (label, bin) in compare {
        if with_recorder {
            runs.push((format!("{label} + recorder"), bin.clone(), true));
        }
        runs.push((label, bin, false));
    }
    for (label, bin, recorder) in &runs {
        let ours = realtime(&dir, samples, bin, *recorder);
        print_realtime(label, &ours, &baseline);
    }
    print_load("end of realtime");
    if args.iter().any(|a| a == "--skip-lockstep") {
        let _ = std::fs::remove_dir_all(&dir);
        return;
    }
    for nc in [1usize, 2] {
        match lockstep(&dir, nc) {
            Some((policy, per_s, factor)) => println!(
                "lockstep Nc = {nc} ({policy}): {per_s:.0} samples/s = {factor:.0}× real time (δ = 16.6 ms)"
            ),
            None => println!("lockstep Nc = {nc}: failed"),
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// The CPU load of the RT comparison: the bench's own busy-loop threads,
/// one per core, or `stress-ng --cpu 2`.
enum Load {
    Hogs(
        std::sync::Arc<std::sync::atomic::AtomicBool>,
        Vec<std::thread::JoinHandle<()>>,
    ),
    StressNg(Child),
}

impl Load {
    fn hogs() -> Self {
        use std::sync::atomic::{AtomicBool, Ordering};
        let stop = std::sync::Arc::new(AtomicBool::new(false));
        let hogs = (0..2)
            .map(|_| {
                let stop = std::sync::Arc::clone(&stop);
                std::thread::spawn(move || {
                    let mut x = 0u64;
                    while !stop.load(Ordering::Relaxed) {
                        x = std::hint::black_box(
                            x.wrapping_mul(6364136223846793005).wrapping_add(1),
                        );
                    }
                })
            })
            .collect();
        Load::Hogs(stop, hogs)
    }

    /// `stress-ng --cpu 2`, or why it cannot run.
    fn stress_ng() -> Result<Self, String> {
        Process::new("stress-ng")
            .args(["--cpu", "2", "--quiet"])
            .stdout(Stdio::null())
            .spawn()
            .map(Load::StressNg)
            .map_err(|e| format!("stress-ng --cpu 2 cannot be started: {e}"))
    }

    fn label(&self) -> &'static str {
        match self {
            Load::Hogs(..) => "under two CPU hogs",
            Load::StressNg(_) => "under stress-ng --cpu 2",
        }
    }

    fn stop(self) {
        match self {
            Load::Hogs(stop, hogs) => {
                stop.store(true, std::sync::atomic::Ordering::Relaxed);
                for hog in hogs {
                    let _ = hog.join();
                }
            }
            // SIGTERM to the stress-ng this bench started: its workers
            // end with it.
            Load::StressNg(mut child) => {
                terminate(&mut child);
            }
        }
    }
}

/// Realtime under a CPU load on both cores, without and with real-time
/// scheduling.
fn rt_comparison(dir: &Path, samples: u64, priority: &str, baseline: &Numbers, stress_ng: bool) {
    let load = if stress_ng {
        match Load::stress_ng() {
            Ok(load) => load,
            Err(why) => {
                println!("RT comparison skipped: {why}");
                return;
            }
        }
    } else {
        Load::hogs()
    };
    let label = load.label();
    print_load(label);
    let plain = realtime_with(dir, samples, BIN, false, &[]);
    let rt_args = ["--realtime-priority", priority, "--lock-memory"];
    let scheduled = realtime_with(dir, samples, BIN, false, &rt_args);
    print_load("end of the RT comparison");
    load.stop();
    println!("| {label} | p50 µs | p99 µs | max µs | overruns |");
    println!("|---|---|---|---|---|");
    println!(
        "| baseline ping-pong (no load, default scheduling) | {:.1} | {:.1} | {:.1} | {} of {} wake-ups |",
        baseline.p50, baseline.p99, baseline.max, baseline.overruns, baseline.samples
    );
    for (label, numbers) in [
        ("default scheduling".to_string(), plain),
        (
            format!("--realtime-priority {priority} --lock-memory"),
            scheduled,
        ),
    ] {
        match numbers {
            Some(n) => println!(
                "| {label} | {:.1} | {:.1} | {:.1} | {} of {} |",
                n.p50, n.p99, n.max, n.overruns, n.samples
            ),
            None => println!("| {label} | refused by the OS (see the plant's error above) | | | |"),
        }
    }
}

fn print_load(when: &str) {
    let load = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
    println!("load average ({when}): {}", load.trim());
}

fn print_realtime(label: &str, ours: &Numbers, baseline: &Numbers) {
    println!(
        "plant⇄controller realtime (IPC only) [{label}]: lat µs p50 {:8.1} p99 {:8.1} max {:8.1}   CPU % plant {:.1} controller {:.1}",
        ours.p50, ours.p99, ours.max, ours.cpu_a, ours.cpu_b
    );
    println!(
        "  round trip incl. compute µs: p50 {:.1} p99 {:.1}; deadline overruns {} of {} (>0.1 δ late), max lateness {:.0} µs",
        ours.rtt_p50, ours.rtt_p99, ours.overruns, ours.samples, ours.max_lateness_us
    );
    println!(
        "  overhead ratio to baseline: p50 {:.2}×, p99 {:.2}× (target p99 ≤ 2×)",
        ours.p50 / baseline.p50,
        ours.p99 / baseline.p99
    );
}

struct Numbers {
    p50: f64,
    p99: f64,
    max: f64,
    cpu_a: f64,
    cpu_b: f64,
    rtt_p50: f64,
    rtt_p99: f64,
    overruns: u64,
    samples: u64,
    max_lateness_us: f64,
}

fn percentiles(values: &mut [f64]) -> (f64, f64, f64) {
    values.sort_by(f64::total_cmp);
    let at = |q: f64| values[((values.len() - 1) as f64 * q).round() as usize];
    (at(0.5), at(0.99), at(1.0))
}

fn cpu_seconds(pid: &str) -> f64 {
    plant::stats::cpu_seconds_of(pid)
}

fn terminate(child: &mut Child) -> i32 {
    let _ = Process::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status();
    child.wait().map(|s| s.code().unwrap_or(-1)).unwrap_or(-1)
}

/// The pong side of the baseline: answers each sample at once.
fn pong(run_id: &str) {
    let names = ServiceNames::new(run_id).unwrap();
    let node = create_node("bench-pong").unwrap();
    let samples = Receiver::<StateSample>::open(&node, &names.state, &STATE_QOS).unwrap();
    let answers = Sender::<Command>::open(&node, &names.command, &COMMAND_QOS).unwrap();
    loop {
        while let Some(s) = samples.receive().unwrap() {
            answers
                .send(Command::apply(s.sequence, &[0.0, 0.0]).unwrap())
                .unwrap();
        }
        let _ = samples.wait(Duration::from_millis(100));
        if node.wait(Duration::ZERO).is_err() {
            return;
        }
    }
}

fn ping_pong(samples: u64) -> Numbers {
    let run_id = format!("bench-pp-{}", std::process::id());
    let names = ServiceNames::new(&run_id).unwrap();
    let node = create_node("bench-ping").unwrap();
    let answers = Receiver::<Command>::open(&node, &names.command, &COMMAND_QOS).unwrap();
    let out = Sender::<StateSample>::open(&node, &names.state, &STATE_QOS).unwrap();
    let mut child = Process::new(std::env::current_exe().unwrap())
        .env("MMPC_BENCH_ROLE", "pong")
        .env("MMPC_BENCH_RUN", &run_id)
        .stdout(Stdio::null())
        .spawn()
        .unwrap();
    while answers.publisher_count() == 0 {
        sleep(&node, Duration::from_millis(10));
    }
    sleep(&node, Duration::from_millis(100));
    let cpu_before = (cpu_seconds("self"), cpu_seconds(&child.id().to_string()));
    let mut rtts = Vec::with_capacity(samples as usize);
    let (mut overruns, mut max_lateness_s) = (0, 0.0_f64);
    let start = Instant::now();
    for k in 0..samples {
        let due = start + Duration::from_secs_f64(k as f64 * DELTA_S);
        wait_until(&node, &answers, due);
        let sent = Instant::now();
        // The plant's overrun, measured the same way on the bare loop: how
        // late this process woke for its instant (the machine's own floor).
        let lateness = sent.saturating_duration_since(due).as_secs_f64();
        max_lateness_s = max_lateness_s.max(lateness);
        overruns += u64::from(lateness > OVERRUN_TOLERANCE * DELTA_S);
        out.send(StateSample::new(k, k as f64 * DELTA_S, &[0.0; 3], 0).unwrap())
            .unwrap();
        'answer: loop {
            while let Some(c) = answers.receive().unwrap() {
                if c.answers_sequence == k {
                    rtts.push(sent.elapsed().as_secs_f64() * 1e6);
                    break 'answer;
                }
            }
            let _ = answers.wait(Duration::from_millis(100));
        }
    }
    let wall = start.elapsed().as_secs_f64();
    let cpu_after = (cpu_seconds("self"), cpu_seconds(&child.id().to_string()));
    terminate(&mut child);
    let (p50, p99, max) = percentiles(&mut rtts);
    Numbers {
        p50,
        p99,
        max,
        cpu_a: 100.0 * (cpu_after.0 - cpu_before.0) / wall,
        cpu_b: 100.0 * (cpu_after.1 - cpu_before.1) / wall,
        rtt_p50: p50,
        rtt_p99: p99,
        overruns,
        samples,
        max_lateness_us: max_lateness_s * 1e6,
    }
}

/// Sleeps until `due` the way the plant does: on the event service, then
/// a precise sleep for the last 1 ms.
fn wait_until(node: &IpcNode, receiver: &Receiver<Command>, due: Instant) {
    loop {
        let now = Instant::now();
        if now >= due {
            return;
        }
        let remaining = due - now;
        if remaining > Duration::from_millis(1) {
            let _ = receiver.wait_precise(remaining - Duration::from_millis(1));
            while receiver.receive().ok().flatten().is_some() {}
        } else {
            sleep(node, remaining);
        }
    }
}

fn write_scenario(dir: &Path, name: &str, body: &str) -> PathBuf {
    let path = dir.join(format!("{name}.toml"));
    std::fs::write(&path, body).unwrap();
    path
}

fn spawn(args: &[&str]) -> Child {
    spawn_bin(BIN, args)
}

fn spawn_bin(bin: &str, args: &[&str]) -> Child {
    Process::new(bin)
        .args(args)
        .env("IOX2_LOG_LEVEL", "Error")
        .stdout(Stdio::null())
        .spawn()
        .unwrap()
}

fn realtime(dir: &Path, samples: u64, bin: &str, with_recorder: bool) -> Numbers {
    realtime_with(dir, samples, bin, with_recorder, &[]).expect("the plant wrote no statistics")
}

/// One realtime run; `extra` goes to plant and controller. `None` if the
/// plant wrote no statistics (it failed, e.g. a refused `--realtime-priority`).
fn realtime_with(
    dir: &Path,
    samples: u64,
    bin: &str,
    with_recorder: bool,
    extra: &[&str],
) -> Option<Numbers> {
    static RUNS: std::sync::atomic::AtomicU32 = std::sync::atomic::AtomicU32::new(0);
    let n = RUNS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let run_id = format!("bench-rt-{}-{n}", std::process::id());
    let t_max = samples as f64 * DELTA_S;
    let scenario = write_scenario(
        dir,
        "realtime",
        &format!("policy = \"kaux\"\nmode = \"realtime\"\ndelta = {DELTA_S}\nt_max = {t_max}\nx0 = [0.5, 0.0, 1.0]\n"),
    );
    let stats_path = dir.join("rt-stats.json");
    let _ = std::fs::remove_file(&stats_path);
    let scenario_arg = scenario.to_str().unwrap();
    let mcap = dir.join(format!("{run_id}.mcap"));
    // Only this build has --timeline (a --compare build may not).
    let timeline_dir = (bin == BIN && TIMELINE.load(std::sync::atomic::Ordering::Relaxed))
        .then(|| dir.join(format!("timeline-{run_id}")));
    let timeline_file = |role: &str| -> Vec<String> {
        timeline_dir
            .iter()
            .flat_map(|d| {
                let file = d.join(format!("{role}.csv"));
                ["--timeline".to_string(), file.to_str().unwrap().to_string()]
            })
            .collect()
    };
    if let Some(d) = &timeline_dir {
        std::fs::create_dir_all(d).unwrap();
    }
    let (recorder_timeline, controller_timeline, plant_timeline) = (
        timeline_file("recorder"),
        timeline_file("controller"),
        timeline_file("plant"),
    );
    let mut recorder = with_recorder.then(|| {
        spawn_bin(
            bin,
            &[
                "recorder",
                "record",
                "--run-id",
                &run_id,
                "--output",
                mcap.to_str().unwrap(),
                "--scenario",
                scenario_arg,
            ]
            .into_iter()
            .chain(recorder_timeline.iter().map(String::as_str))
            .collect::<Vec<_>>(),
        )
    });
    if recorder.is_some() {
        std::thread::sleep(Duration::from_millis(500));
    }
    let mut controller_args = vec![
        "controller",
        "--run-id",
        &run_id,
        "--scenario",
        scenario_arg,
    ];
    controller_args.extend_from_slice(extra);
    controller_args.extend(controller_timeline.iter().map(String::as_str));
    let mut controller = spawn_bin(bin, &controller_args);
    let stats_arg = stats_path.to_str().unwrap();
    let mut plant_args = vec![
        "plant",
        "--run-id",
        &run_id,
        "--scenario",
        scenario_arg,
        "--ignore-target",
        "--stats",
        stats_arg,
    ];
    plant_args.extend_from_slice(extra);
    plant_args.extend(plant_timeline.iter().map(String::as_str));
    let mut plant = spawn_bin(bin, &plant_args);
    let started = Instant::now();
    let controller_pid = controller.id().to_string();
    // Sample the controller's CPU just before the plant ends the run.
    let mut controller_cpu = 0.0;
    while plant.try_wait().unwrap().is_none() {
        controller_cpu = cpu_seconds(&controller_pid);
        std::thread::sleep(Duration::from_millis(200));
    }
    let wall = started.elapsed().as_secs_f64();
    terminate(&mut controller);
    if let Some(recorder) = recorder.as_mut() {
        terminate(recorder);
    }
    if let Some(d) = &timeline_dir {
        match shared::timeline::report::Timeline::read_dir(d) {
            Ok(timeline) => print!("  timeline ({}):\n{}", d.display(), timeline.text(5)),
            Err(error) => println!("  timeline: {error}"),
        }
    }
    let stats: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&stats_path).ok()?).ok()?;
    // The plant's bounded summary (HDR histogram: within 0.1 %).
    let ipc = &stats["ipc_latency_us"];
    let at = |key: &str| ipc[key].as_f64().unwrap_or(f64::NAN);
    let (p50, p99, max) = (at("p50"), at("p99"), at("max"));
    let plant_wall = stats["wall_s"].as_f64().unwrap_or(wall);
    Some(Numbers {
        p50,
        p99,
        max,
        cpu_a: 100.0 * stats["cpu_s"].as_f64().unwrap_or(0.0) / plant_wall,
        cpu_b: 100.0 * controller_cpu / wall,
        rtt_p50: stats["round_trip_us"]["p50"].as_f64().unwrap_or(f64::NAN),
        rtt_p99: stats["round_trip_us"]["p99"].as_f64().unwrap_or(f64::NAN),
        overruns: stats["overruns"].as_u64().unwrap_or(0),
        samples: stats["samples"].as_u64().unwrap_or(0),
        max_lateness_us: stats["max_lateness_us"].as_f64().unwrap_or(0.0),
    })
}

/// Samples per second of lockstep runs at the default δ, for `nc`, over
/// several initial states (each run ends in Θ, so every sample is a real
/// solve outside the target).
fn lockstep(dir: &Path, nc: usize) -> Option<(&'static str, f64, f64)> {
    const STARTS: [&str; 4] = [
        "[0.5, 0.3, 2.0]",
        "[-0.7071, 0.7071, -0.7854]",
        "[-0.2, -0.6, 0.3]",
        "[0.0, 0.9, 3.0]",
    ];
    'policy: for policy in ["mpc", "kaux"] {
        let (mut samples, mut wall) = (0.0, 0.0);
        for (i, x0) in STARTS.iter().enumerate() {
            let run_id = format!("bench-ls-{nc}-{policy}-{i}-{}", std::process::id());
            let scenario = write_scenario(
                dir,
                &run_id,
                &format!("policy = \"{policy}\"\nnc = {nc}\nmode = \"lockstep\"\nt_max = 20.0\nx0 = {x0}\ndisturbance = \"random:{i}\"\n"),
            );
            let stats_path = dir.join(format!("{run_id}.json"));
            let scenario_arg = scenario.to_str().unwrap();
            let mut controller = spawn(&[
                "controller",
                "--run-id",
                &run_id,
                "--scenario",
                scenario_arg,
            ]);
            std::thread::sleep(Duration::from_millis(200));
            if controller.try_wait().unwrap().is_some() {
                continue 'policy; // this policy is not available in this build
            }
            let mut plant = spawn(&[
                "plant",
                "--run-id",
                &run_id,
                "--scenario",
                scenario_arg,
                "--stats",
                stats_path.to_str().unwrap(),
            ]);
            let _ = plant.wait();
            terminate(&mut controller);
            let stats: serde_json::Value =
                serde_json::from_str(&std::fs::read_to_string(&stats_path).ok()?).ok()?;
            samples += stats["samples"].as_f64()?;
            wall += stats["wall_s"].as_f64()?;
        }
        let per_s = samples / wall;
        return Some((policy, per_s, per_s * 0.016622183352326948));
    }
    None
}
