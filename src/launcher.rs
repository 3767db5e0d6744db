//! `run`: the three-process demo (the default command).
//!
//! Resolves the scenario (defaults < `--config` < flags), writes it into
//! the run directory `<output-dir>/<run-id>/`, then starts this executable
//! three times — recorder first (so it sees every sample), controller,
//! then plant (or waits for an external plant) — watches the run's services
//! for progress, and when the plant publishes its final sample (Θ reached,
//! X left or t-max) shuts down in order: the plant exits after its stop
//! answer, then the controller and the recorder get SIGTERM. The summary
//! names the MCAP file. Exit code: 0 Θ reached, 3 not reached, 4 left X,
//! 1 a process failed, 2 bad input, 6 contract mismatch, 7 not fully
//! recorded ([`recording`]), 130 / 143 interrupted by SIGINT /
//! SIGTERM (the controller is stopped first, so the plant's last command is
//! a stop; then the plant; then the recorder finishes the file). The
//! children run in their own process group, so a terminal's Ctrl-C reaches
//! only the launcher, which stops them in that order.

pub mod args;
pub(crate) mod children;
mod progress;
mod recording;
mod reference;

pub use args::{resolve, resolve_for, RunArgs};

use crate::exit;
use crate::system::System;
use children::ChildProcess;
use progress::{Progress, WarningSummary};
pub use recording::SamplesDropped;
use recording::{
    recording_problem, wait_for_recorder, warn_about_file_size_limit, RecorderStart, RecorderWatch,
};
use reference::{kaux_reference, KauxReference};
use serde::Serialize;
use shared::contract::handshake::{FINAL_ANSWER_TIMEOUT_S, PLANT_GRACE_S};
use shared::contract::liveness::Liveness;
use shared::contract::ports::{
    create_run_node, open_pubsub, subscribers_of, termination_signal, Termination,
};
use shared::contract::stale;
use shared::contract::{state_flags, EventSource, ServiceNames, StateSample, STATE_QOS};
use shared::model::{BangBangDesign, State};
use shared::scenario::{PlantSource, Scenario};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::{Duration, Instant};

/// How often the launcher looks at the run while it watches it.
const WATCH_PERIOD: Duration = Duration::from_millis(100);

/// The files of one run.
#[derive(Debug, Clone, Serialize)]
pub struct RunFiles {
    /// `<output-dir>/<run-id>/`.
    pub dir: PathBuf,
    /// The resolved scenario.
    pub scenario: PathBuf,
    /// The recording.
    pub mcap: PathBuf,
    /// The plant's statistics (simulator only).
    pub plant_stats: PathBuf,
}

impl RunFiles {
    fn new(output_dir: &Path, run_id: &str) -> Self {
        let dir = output_dir.join(run_id);
        Self {
            scenario: dir.join("scenario.toml"),
            mcap: dir.join(format!("{run_id}.mcap")),
            plant_stats: dir.join("plant-stats.json"),
            dir,
        }
    }
}

/// The `--json` summary of a run.
#[derive(Debug, Clone, Serialize)]
pub struct RunSummary {
    /// Run id.
    pub run_id: String,
    /// Θ reached.
    pub reached: bool,
    /// The state left X.
    pub left_x: bool,
    /// Time of the final sample, seconds.
    pub t_final_s: Option<f64>,
    /// Sequence number of the final sample.
    pub final_sequence: Option<u64>,
    /// Final state.
    pub x_final: Option<Vec<f64>>,
    /// Process ids `[recorder, controller, plant]` (plant 0 if external).
    pub pids: [u32; 3],
    /// Exit codes `[recorder, controller, plant]` (None: killed or external).
    pub exit_codes: [Option<i32>; 3],
    /// Warning and error events: total, count per code name, the first
    /// few whole (every event is on `/events` in the MCAP).
    pub warnings: WarningSummary,
    /// The run's files.
    pub files: RunFiles,
    /// The whole run is in the MCAP file: the recorder subscribed before
    /// the run started, exited 0 after the run, and its file is complete
    /// (summary and footer, CRCs valid).
    pub recorded: bool,
    /// Why the run is not (fully) recorded, if it is not.
    pub recording_error: Option<String>,
    /// Samples missing from the recording because the recorder did not
    /// receive them (null if its file has no summary to say).
    pub samples_dropped: Option<SamplesDropped>,
    /// The plant's statistics, if it wrote them.
    pub plant_stats: Option<serde_json::Value>,
    /// `k_aux` from the same start and disturbance, in-process (simulated
    /// plant only): the cost to compare the run's `plant_stats.cost` with.
    pub kaux_reference: Option<KauxReference>,
}

/// Runs the demo for the unicycle.
pub fn run(args: RunArgs) -> anyhow::Result<ExitCode> {
    run_for(&crate::system::unicycle::UnicycleSystem, args)
}

/// Runs the three processes for `system`: the scenario it writes names the
/// model (and holds the resolved x0), so each child — this executable again
/// as `plant`, `controller`, `recorder` — runs the same system.
pub fn run_for<S, const N: usize, const M: usize, const P: usize>(
    system: &S,
    args: RunArgs,
) -> anyhow::Result<ExitCode>
where
    S: System<N, M, P>,
{
    let (scenario, model) = resolve_for(system, &args)?;
    let names = ServiceNames::new(&scenario.run_id)
        .map_err(|e| exit::bad_input(format!("--run-id: {e}")))?;
    refuse_run_id_in_use(&scenario)?;
    let files = RunFiles::new(&args.output_dir, &scenario.run_id);
    prepare_run_files(&args.output_dir, &files, &scenario)?;
    warn_about_file_size_limit();

    if let Some(dir) = &args.timeline {
        std::fs::create_dir_all(dir)
            .map_err(|e| exit::bad_input(format!("--timeline {}: {e}", dir.display())))?;
    }
    let node = create_run_node(&scenario.run_id, "launcher")?;
    let common = |role: &str| -> Vec<String> {
        let mut v = vec![role.to_string(), "--run-id".into(), scenario.run_id.clone()];
        v.extend(["--scenario".into(), path_arg(&files.scenario)]);
        v.extend(args.realtime_args_of(role));
        v.extend(args.timeline_args_of(role));
        v
    };
    let mut recorder_args = vec!["recorder".to_string(), "record".into()];
    recorder_args.extend(["--run-id".into(), scenario.run_id.clone()]);
    recorder_args.extend(["--output".into(), path_arg(&files.mcap)]);
    recorder_args.extend(["--scenario".into(), path_arg(&files.scenario)]);
    recorder_args.extend(args.realtime_args_of("recorder"));
    recorder_args.extend(args.timeline_args_of("recorder"));
    // The state service stays open while the launcher waits for the
    // recorder (until `progress` holds its own port): opening and dropping
    // it on each poll created and removed the service every 10 ms, and a
    // launcher killed half-way through a removal left it unusable (see
    // `shared::contract::stale`). Subscribers that exist already (tools,
    // tests) must not be mistaken for the recorder.
    let state_service = open_pubsub::<StateSample>(&node, &names.state, &STATE_QOS)?;
    let others = subscribers_of(&state_service);
    let mut recorder = ChildProcess::spawn("recorder", &recorder_args)?;
    let mut late_recorder = None;
    match wait_for_recorder(&node, &state_service, &mut recorder, others)? {
        RecorderStart::Subscribed => {}
        RecorderStart::Interrupted(signal) => {
            // Interrupted during start-up: only the recorder exists yet.
            let _ = recorder.stop(Duration::from_secs(15));
            if !args.json {
                println!("interrupted ({signal:?}) during start-up: the recorder was stopped, no other process had started");
            }
            return Ok(ExitCode::from(signal.exit_code()));
        }
        RecorderStart::Failed(why) => {
            return refuse_unrecordable(&args, &scenario, files, &recorder, why);
        }
        RecorderStart::Late(why) => late_recorder = Some(why),
    }

    let delta_s = model.design.sampling_interval();
    let describe = |x: &[f64]| {
        let state = State::<N>::from_fn(|i, _| x.get(i).copied().unwrap_or(f64::NAN));
        system.progress_text(&model.design, &state)
    };
    let mut progress = Progress::open(&node, &names, &describe, args.quiet || args.json)?;
    drop(state_service);
    let mut controller = ChildProcess::spawn("controller", &common("controller"))?;
    let mut plant = match scenario.plant {
        PlantSource::Sim => {
            let mut plant_args = common("plant");
            plant_args.extend(args.spin_args_of("plant"));
            plant_args.extend(["--stats".into(), path_arg(&files.plant_stats)]);
            Some(ChildProcess::spawn("plant", &plant_args)?)
        }
        PlantSource::External => {
            if !args.json {
                println!(
                    "waiting for an external plant on {} (run id {})",
                    names.state, scenario.run_id
                );
            }
            None
        }
    };
    if !args.json && !args.quiet {
        // The controller's side; what the plant does is printed from its
        // handshake report when it arrives.
        println!(
            "run {}: the controller plans {:?} mode, δ = {} s, policy {:?}, t-max {} s; waiting for the plant's report",
            scenario.run_id,
            scenario.mode,
            delta_s,
            scenario.policy,
            scenario.t_max
        );
    }

    let mut recorder_watch = RecorderWatch::default();
    let outcome = watch(
        &node,
        &scenario,
        &mut progress,
        Children {
            controller: &mut controller,
            plant: plant.as_mut(),
            recorder: &mut recorder,
            recorder_watch: &mut recorder_watch,
        },
    )?;

    let (plant_status, controller_status, recorder_status) = match outcome {
        Watched::Interrupted(_) | Watched::Refused(_) => {
            // Stop the controller first: on SIGTERM it answers the last
            // sample with a stop command, which the plant holds (and the
            // realtime watchdog holds u = 0 anyway once commands stop).
            // Then the plant, then the recorder, so it records all of it.
            let (controller_status, _) = controller.stop(Duration::from_secs(5));
            let plant_status = plant.as_mut().map(|p| p.stop(Duration::from_secs(3)).0);
            let _ = progress.step(Duration::ZERO);
            let recorder_status = recorder.stop(Duration::from_secs(15));
            (plant_status, controller_status, recorder_status)
        }
        _ => {
            // The plant has had its stop answer and exits by itself; then
            // the controller, then the recorder (so it records everything).
            let plant_status = plant.as_mut().map(|p| {
                if p.wait_for_exit(Duration::from_secs(3)).is_none() {
                    p.stop(Duration::from_secs(3)).0
                } else {
                    p.poll()
                }
            });
            let (controller_status, _) = controller.stop(Duration::from_secs(5));
            // Drain what arrived during shutdown.
            let _ = progress.step(Duration::ZERO);
            let recorder_status = recorder.stop(Duration::from_secs(15));
            (plant_status, controller_status, recorder_status)
        }
    };

    // The recorder's `stopping` event (an error says why the recording
    // failed) was published after the last drain.
    let _ = progress.step(Duration::ZERO);
    let recording = recording_problem(
        &files.mcap,
        recorder_status,
        &recorder_watch,
        late_recorder,
        progress.recorder_error.as_deref(),
    );
    let (recorder_status, _) = recorder_status;
    let last = progress.last_sample;
    let summary = RunSummary {
        run_id: scenario.run_id.clone(),
        // A refused run never counts as reached, whatever the plant flagged.
        reached: !matches!(outcome, Watched::Refused(_))
            && last.is_some_and(|s| s.has(state_flags::IN_TARGET)),
        left_x: last.is_some_and(|s| s.has(state_flags::LEFT_X)),
        t_final_s: last.map(|s| s.time_s),
        final_sequence: last.map(|s| s.sequence),
        x_final: last.map(|s| s.state().to_vec()),
        pids: [
            recorder.pid(),
            controller.pid(),
            plant.as_ref().map_or(0, |p| p.pid()),
        ],
        exit_codes: [
            recorder_status.and_then(|s| s.code()),
            controller_status.and_then(|s| s.code()),
            plant_status.flatten().and_then(|s| s.code()),
        ],
        warnings: progress.warnings.clone(),
        recorded: recording.problem.is_none(),
        recording_error: recording.problem,
        samples_dropped: recording.samples_dropped,
        plant_stats: std::fs::read_to_string(&files.plant_stats)
            .ok()
            .and_then(|t| serde_json::from_str(&t).ok()),
        kaux_reference: kaux_reference(&scenario, &model).unwrap_or_else(|e| {
            eprintln!("warning: no k_aux reference: {e:#}");
            None
        }),
        files,
    };
    if args.json {
        println!("{}", serde_json::to_string(&summary)?);
    } else {
        print_summary(&summary, &outcome);
    }
    Ok(ExitCode::from(match outcome {
        Watched::Finished if !summary.recorded => exit::Exit::NotRecorded,
        Watched::Finished if summary.reached => exit::Exit::Success,
        Watched::Finished if summary.left_x => exit::Exit::LeftX,
        Watched::Finished => exit::Exit::NotReached,
        Watched::Interrupted(signal) => signal.exit_code(),
        Watched::Refused(_) => exit::Exit::ContractMismatch,
        Watched::ChildFailed(_) | Watched::TimedOut => exit::Exit::Failure,
    }))
}

/// Creates the run directory, writes the scenario and checks that the
/// recording can be created, before any process starts. Every error names
/// `--output-dir` (or `--run-id`) and the path: bad input, exit 2.
fn prepare_run_files(
    output_dir: &Path,
    files: &RunFiles,
    scenario: &Scenario,
) -> anyhow::Result<()> {
    let flag = |what: &str, path: &Path, error: std::io::Error| {
        exit::bad_input(format!(
            "--output-dir {}: cannot {what} {}: {error}",
            output_dir.display(),
            path.display()
        ))
    };
    if output_dir.exists() && !output_dir.is_dir() {
        return Err(exit::bad_input(format!(
            "--output-dir {}: is a file, not a directory",
            output_dir.display()
        )));
    }
    std::fs::create_dir_all(&files.dir)
        .map_err(|e| flag("create the run directory", &files.dir, e))?;
    std::fs::write(&files.scenario, scenario.to_toml_string())
        .map_err(|e| flag("write", &files.scenario, e))?;
    if files.mcap.is_dir() {
        return Err(exit::bad_input(format!(
            "--run-id '{}': the recording {} is a directory; remove it or choose another id",
            scenario.run_id,
            files.mcap.display()
        )));
    }
    // Opened, not truncated: the recorder truncates it when it starts.
    std::fs::OpenOptions::new()
        .write(true)
        .create(true)
        .truncate(false)
        .open(&files.mcap)
        .map_err(|e| flag("create the recording", &files.mcap, e))?;
    Ok(())
}

/// The recorder failed before the run started: nothing else was started,
/// the run is refused (exit 7) with the recorder's reason.
fn refuse_unrecordable(
    args: &RunArgs,
    scenario: &Scenario,
    files: RunFiles,
    recorder: &ChildProcess,
    why: String,
) -> anyhow::Result<ExitCode> {
    eprintln!(
        "error: {why}; the run is refused (nothing else was started): exit {}",
        exit::Exit::NotRecorded
    );
    if args.json {
        let summary = RunSummary {
            run_id: scenario.run_id.clone(),
            reached: false,
            left_x: false,
            t_final_s: None,
            final_sequence: None,
            x_final: None,
            pids: [recorder.pid(), 0, 0],
            exit_codes: [None, None, None],
            warnings: WarningSummary::default(),
            files,
            recorded: false,
            recording_error: Some(why),
            samples_dropped: None,
            plant_stats: None,
            kaux_reference: None,
        };
        println!("{}", serde_json::to_string(&summary)?);
    }
    Ok(ExitCode::from(exit::Exit::NotRecorded))
}

fn path_arg(path: &Path) -> String {
    path.display().to_string()
}

/// Refuses a run id that a living run uses (two runs with one id would
/// answer each other's samples and write one file), then removes the
/// half-created services a run with this id killed during start-up left
/// behind ([`shared::contract::stale`]), so the id is usable again.
fn refuse_run_id_in_use(scenario: &Scenario) -> anyhow::Result<()> {
    let run_id = &scenario.run_id;
    let live = stale::live_roles(run_id)?;
    // An external plant of this run may well be up before the launcher.
    let conflicting: Vec<String> = live
        .iter()
        .filter(|(role, _)| role != "plant" || scenario.plant == PlantSource::Sim)
        .map(|(role, pid)| format!("{role} pid {pid}"))
        .collect();
    if !conflicting.is_empty() {
        return Err(exit::bad_input(format!(
            "--run-id '{run_id}': already in use by a running run ({}); choose another id or stop that run",
            conflicting.join(", ")
        )));
    }
    let prefix = format!("{}/{run_id}/", shared::contract::SERVICE_ROOT);
    // Whatever of this run's services is stuck half-created (or
    // half-removed) and older than any creation takes has no living
    // creator. Younger ones are waited for, whether or not a role of the
    // run is alive: an external plant, or any process opening the run's
    // services, may be creating one right now (removing its file then left
    // it publishing on a service nobody else found).
    match stale::remove_stuck_services_once_aged(|name| name.starts_with(&prefix)) {
        Ok(removed) if !removed.is_empty() => eprintln!(
            "note: removed {} half-created or half-removed service(s) of run '{run_id}' left by a process killed during start-up",
            removed.len()
        ),
        Ok(_) => {}
        Err(e) => eprintln!("warning: could not look for half-created services of run '{run_id}': {e}"),
    }
    Ok(())
}

/// How watching a run ended.
#[derive(Debug, Clone, PartialEq)]
enum Watched {
    /// The plant published its final sample.
    Finished,
    /// SIGINT/SIGTERM to the launcher.
    Interrupted(Termination),
    /// A child exited before the end.
    ChildFailed(String),
    /// No final sample within the wall-clock limit.
    TimedOut,
    /// The plant contradicts the scenario (a contract mismatch event).
    Refused(String),
}

/// The children [`watch`] polls.
struct Children<'a> {
    controller: &'a mut ChildProcess,
    plant: Option<&'a mut ChildProcess>,
    recorder: &'a mut ChildProcess,
    recorder_watch: &'a mut RecorderWatch,
}

fn watch(
    node: &shared::contract::ports::IpcNode,
    scenario: &Scenario,
    progress: &mut Progress,
    children: Children<'_>,
) -> anyhow::Result<Watched> {
    let Children {
        controller,
        mut plant,
        recorder,
        recorder_watch,
    } = children;
    let wall_limit = Duration::from_secs_f64(match scenario.mode {
        shared::scenario::ClockMode::Realtime => scenario.t_max + 15.0,
        shared::scenario::ClockMode::Lockstep => (scenario.t_max * 20.0).max(120.0),
    });
    let start = Instant::now();
    let mut liveness = Liveness::new(node, &scenario.run_id);
    let mut plant_gone_since: Option<(Instant, String)> = None;
    let grace = Duration::from_secs_f64(PLANT_GRACE_S);
    loop {
        // Woken by the state listener (at most WATCH_PERIOD apart), so the
        // events are drained as fast as they come: on a 100 ms timer alone
        // a refused lockstep run's per-sample stop events overflowed the
        // launcher's event buffer and took the refusal with them. Taking
        // the launcher off the plant's wake-ups needs its own event source
        // first.
        if progress.step(WATCH_PERIOD)? {
            return finish(progress);
        }
        if let Some(why) = &progress.refusal {
            return Ok(Watched::Refused(why.clone()));
        }
        if liveness.due(Instant::now()) {
            if let Ok(changes) = liveness.check() {
                for change in changes.iter().filter(|c| c.role() == "plant") {
                    if change.is_gone() {
                        let text = change.event(EventSource::Launcher, f64::NAN, 0);
                        plant_gone_since.get_or_insert((Instant::now(), text.text().to_string()));
                    } else {
                        plant_gone_since = None;
                    }
                }
                // A plant can live and die between two listings (a lockstep
                // plant killed within 200 ms of its start), and another
                // process's listing can remove its dead node before this one
                // saw it: no listing then ever shows it. Its report's pid
                // still tells (one host, one pid namespace): gone, and no
                // plant node listed.
                let plant_listed = liveness.alive().any(|(role, _)| role == "plant");
                if let Some(pid) = progress.plant_report.as_ref().map(|r| r.pid) {
                    if !plant_listed && plant_gone_since.is_none() && process_gone(pid) {
                        plant_gone_since = Some((
                            Instant::now(),
                            format!("the plant of the report (pid {pid}) no longer exists"),
                        ));
                    }
                }
            }
        }
        if let Some((since, why)) = &plant_gone_since {
            if since.elapsed() >= grace {
                return Ok(Watched::ChildFailed(format!(
                    "plant_lost: the plant is gone ({why}) and no plant came back within {PLANT_GRACE_S} s"
                )));
            }
        }
        if let Some(signal) = termination_signal(node) {
            return Ok(Watched::Interrupted(signal));
        }
        recorder_watch.check(recorder, progress.last_sample.map(|s| s.time_s));
        if let Some(status) = controller.poll() {
            return Ok(Watched::ChildFailed(format!(
                "controller exited early ({status})"
            )));
        }
        if let Some(plant) = plant.as_deref_mut() {
            if let Some(status) = plant.poll() {
                // The final sample may still be in flight: one last drain.
                if progress.step(Duration::from_millis(50))? {
                    return finish(progress);
                }
                return Ok(Watched::ChildFailed(format!(
                    "plant exited early ({status})"
                )));
            }
        }
        if start.elapsed() > wall_limit {
            return Ok(Watched::TimedOut);
        }
    }
}

/// No process `pid` exists (`kill(pid, 0)` answers `ESRCH`; a process of
/// another user, `EPERM`, exists). Pid 0 is no process.
fn process_gone(pid: u32) -> bool {
    let Ok(pid) = libc::pid_t::try_from(pid) else {
        return false;
    };
    if pid <= 0 {
        return false;
    }
    // SAFETY: signal 0 only checks that the process exists; no memory.
    let rc = unsafe { libc::kill(pid, 0) };
    rc != 0 && std::io::Error::last_os_error().raw_os_error() == Some(libc::ESRCH)
}

/// After the final sample: waits (up to [`FINAL_ANSWER_TIMEOUT_S`]) for the
/// controller's answer to it, so the controller is never stopped before it
/// has answered the final sample, then looks for a refusal (a
/// false `IN_TARGET` claim is found on the final sample itself).
fn finish(progress: &mut Progress) -> anyhow::Result<Watched> {
    let deadline = Instant::now() + Duration::from_secs_f64(FINAL_ANSWER_TIMEOUT_S);
    let last = progress.last_sample.map(|s| s.sequence);
    while last.is_some_and(|k| progress.answered.is_none_or(|a| a < k)) && Instant::now() < deadline
    {
        progress.step(Duration::from_millis(10))?;
    }
    progress.step(Duration::ZERO)?;
    Ok(match &progress.refusal {
        Some(why) => Watched::Refused(why.clone()),
        None => Watched::Finished,
    })
}

fn print_summary(summary: &RunSummary, outcome: &Watched) {
    println!();
    match outcome {
        Watched::Finished if summary.reached => println!(
            "reached Θ at t = {:.3} s (sample {})",
            summary.t_final_s.unwrap_or(f64::NAN),
            summary.final_sequence.unwrap_or(0)
        ),
        Watched::Finished if summary.left_x => println!("the state LEFT X"),
        Watched::Finished => println!("did not reach Θ by t-max"),
        Watched::Interrupted(signal) => println!(
            "interrupted ({signal:?}): controller, plant and recorder stopped in that order; exit code {}",
            signal.exit_code()
        ),
        Watched::ChildFailed(why) => println!("failed: {why}"),
        Watched::TimedOut => println!("failed: no final sample within the wall-clock limit"),
        Watched::Refused(why) => println!("refused: {why}; every sample was answered with a stop"),
    }
    if let Some(x) = &summary.x_final {
        println!("final state = {x:.4?}");
    }
    if let Some(stats) = &summary.plant_stats {
        let get = |k: &str| stats.get(k).cloned().unwrap_or_default();
        println!(
            "plant: {} samples, overruns {}, watchdog trips {}, rejected commands {}, cost ∫L = {}",
            get("samples"),
            get("overruns"),
            get("watchdog_trips"),
            get("rejected_commands"),
            get("cost")
        );
        if let (Some(cost), Some(reference)) = (
            stats.get("cost").and_then(serde_json::Value::as_f64),
            &summary.kaux_reference,
        ) {
            let at = |t: Option<f64>| t.map_or("not reached".into(), |t| format!("Θ at {t:.3} s"));
            println!(
                "cost ∫L: this run {cost:.4} ({}); k_aux from the same start and disturbance {:.4} ({}, in-process)",
                at(summary.reached.then_some(summary.t_final_s).flatten()),
                reference.cost,
                at(reference.t_reach_s)
            );
        }
        if let Some(ipc) = stats.get("ipc_latency_us").filter(|v| !v.is_null()) {
            let us = |key: &str| ipc[key].as_f64().map_or("—".into(), |v| format!("{v:.1}"));
            println!(
                "state→command latency without compute, µs: p50 {} p99 {} max {}",
                us("p50"),
                us("p99"),
                us("max")
            );
        }
    }
    println!(
        "processes: recorder {} controller {} plant {}; warnings {}",
        summary.pids[0], summary.pids[1], summary.pids[2], summary.warnings.total
    );
    for (kind, count) in &summary.warnings.by_kind {
        println!("  {count:>6} × {kind}");
    }
    match &summary.recording_error {
        None => println!("recording: {}", summary.files.mcap.display()),
        Some(why) => println!(
            "NOT FULLY RECORDED: {why} (file {}); exit code {} unless the run failed otherwise",
            summary.files.mcap.display(),
            exit::Exit::NotRecorded
        ),
    }
}
