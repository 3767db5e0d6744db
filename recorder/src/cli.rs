//! `minmax-mpc recorder record|inspect|verify|recover|layout`.
//!
//! `record` is what the launcher starts; `inspect` and `verify` are tools
//! for people and CI. Bad input (a flag value out of range, a bad run id, an
//! unreadable scenario) prints one error naming the flag and exits 2 before
//! anything is written; an unwritable output path fails at start, before
//! any service is opened.

use crate::layout::{layout_text, SceneKind};
use crate::metadata::{self, SCENARIO_ATTACHMENT, SCENARIO_MEDIA_TYPE};
use crate::model::RecordingModel;
use crate::recording::{RecorderClock, Recording, Service};
use crate::subscribe::{RunError, StopReason, Subscriptions};
use crate::writer::{RecordingOpenError, RecordingWriter, WriterSettings};
use crate::{foxglove::LogLevel, inspect, recover, scan, verify};
use anyhow::Context;
use clap::{Args, Subcommand};
use shared::contract::{EventCode, EventLevel, ServiceNames};
use shared::exit::Exit;
use shared::scenario::Scenario;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::{Duration, Instant};

/// Command-line arguments of the `recorder`.
#[derive(Debug, Clone, Args)]
pub struct RecorderArgs {
    /// What to do.
    #[command(subcommand)]
    pub command: RecorderCommand,
}

/// The recorder's subcommands.
#[derive(Debug, Clone, Subcommand)]
pub enum RecorderCommand {
    /// Record every service of a run into one MCAP file.
    Record(RecordArgs),
    /// Print channels, counts, duration, metadata and completeness of a recording.
    Inspect {
        /// The MCAP file.
        file: PathBuf,
    },
    /// Exit non-zero if a recording is incomplete, has a bad CRC, a chunk or
    /// schema a viewer cannot use (empty chunk, wrong chunk times, a JSON
    /// Schema Foxglove rejects), times that go back, or a sequence gap,
    /// duplicate or restart that the run's own events do not explain.
    Verify {
        /// The MCAP file.
        file: PathBuf,
    },
    /// Write a complete, indexed copy of a truncated recording (a recorder
    /// killed or out of disk): every whole record up to the cut, with
    /// schemas, channels, metadata and attachments; summary, chunk and
    /// message indexes rebuilt (like `mcap recover`).
    Recover {
        /// The truncated MCAP file (read only).
        input: PathBuf,
        /// The file to write (created or truncated; not the input).
        output: PathBuf,
    },
    /// Print a Foxglove layout for the model's recordings (JSON, generated
    /// from the model's description: its frame, scene and plots).
    Layout {
        /// The model (default: the binary's first).
        #[arg(long)]
        model: Option<String>,
    },
}

/// Flags of `recorder record`.
#[derive(Debug, Clone, Args)]
pub struct RecordArgs {
    /// Run id: the service prefix `mmpc/<run-id>/`.
    #[arg(long)]
    pub run_id: String,
    /// CPU affinity and memory locking (a recorder should not get a
    /// real-time priority: it must never delay the control loop).
    #[command(flatten)]
    pub realtime: shared::realtime::RealtimeArgs,
    /// Output file (created or truncated).
    #[arg(long)]
    pub output: PathBuf,
    /// The run's scenario (TOML); attached to the recording and its values
    /// put in the `run` metadata. Default: the built-in scenario.
    #[arg(long)]
    pub scenario: Option<PathBuf>,
    /// Longest time a received sample may stay unwritten, seconds: the
    /// most a SIGKILL can lose.
    // Negative numbers are taken as values, so that the check below names
    // the flag and the value instead of clap's "unexpected argument '-1'".
    #[arg(long, default_value_t = WriterSettings::DEFAULT.flush_interval_s, allow_negative_numbers = true)]
    pub flush_interval_s: f64,
    /// Continue the run in a new segment: if `--output` exists, write the
    /// first free `<stem>.segN.mcap` next to it (metadata `segment_index`,
    /// `previous_segment`, `first_segment` link the segments). What a
    /// restarted recorder uses.
    #[arg(long)]
    pub continue_run: bool,
    /// Finish the file this long (seconds) after the plant's final sample,
    /// leaving time for the last commands and events. Default: record until
    /// SIGINT or SIGTERM (what the launcher sends once the run is over);
    /// either signal finishes the file at any time.
    #[arg(long, allow_negative_numbers = true)]
    pub linger_s: Option<f64>,
    /// Write a timeline (CLOCK_MONOTONIC stamps of each state sample taken
    /// in, marked file writes and listings) as CSV here at the end
    /// (`minmax-mpc timeline DIR` joins it with the plant's and the
    /// controller's).
    #[arg(long, value_name = "FILE")]
    pub timeline: Option<PathBuf>,
}

/// Runs the `recorder` for `model`: `scene` says whether its recordings
/// are the unicycle's (its shipped encoder, schemas and heading cone) or a
/// described model's (everything from `model`).
pub fn run_with(
    args: RecorderArgs,
    model: &RecordingModel,
    scene: SceneKind,
) -> anyhow::Result<ExitCode> {
    match args.command {
        RecorderCommand::Record(args) => record(args, model, scene),
        RecorderCommand::Layout { .. } => {
            print!("{}", layout_text(model, scene));
            Ok(ExitCode::SUCCESS)
        }
        RecorderCommand::Inspect { file } => {
            let scan = scan::scan_file(&file)?;
            print!("{}", inspect::report(&file.display().to_string(), &scan));
            Ok(Exit::Success.into())
        }
        RecorderCommand::Verify { file } => {
            let (scan, verdict) = verify::verify_file(&file)?;
            print!(
                "{}",
                verify::report(&file.display().to_string(), &scan, &verdict)
            );
            Ok(if verdict.passed() {
                Exit::Success
            } else {
                Exit::Failure
            }
            .into())
        }
        RecorderCommand::Recover { input, output } => {
            let recovered = recover::recover(&input, &output)?;
            print!("{}", recovered.report(&input, &output));
            Ok(Exit::Success.into())
        }
    }
}

fn bad_input(message: impl std::fmt::Display) -> anyhow::Result<ExitCode> {
    eprintln!("error: {message}");
    Ok(Exit::BadInput.into())
}

fn record(args: RecordArgs, model: &RecordingModel, scene: SceneKind) -> anyhow::Result<ExitCode> {
    // A description the recorder cannot record fails before any file exists.
    if scene == SceneKind::Described {
        if let Err(error) = model.schemas() {
            return bad_input(error);
        }
    }
    args.realtime.apply()?;
    let names = match ServiceNames::new(&args.run_id) {
        Ok(names) => names,
        Err(error) => return bad_input(format_args!("--run-id: {error}")),
    };
    let settings = WriterSettings {
        flush_interval_s: args.flush_interval_s,
        ..WriterSettings::DEFAULT
    };
    if let Err(error) = settings.validate() {
        return bad_input(format_args!("--{error}"));
    }
    if let Some(linger_s) = args.linger_s {
        if !(linger_s.is_finite() && linger_s >= 0.0) {
            return bad_input(format_args!(
                "--linger-s = {linger_s} must be a finite number of seconds >= 0"
            ));
        }
    }
    let (scenario, scenario_text, source) = match &args.scenario {
        None => (Scenario::default(), None, "built-in defaults".to_string()),
        Some(path) => {
            let text = match std::fs::read_to_string(path) {
                Ok(text) => text,
                Err(error) => {
                    return bad_input(format_args!("--scenario {}: {error}", path.display()))
                }
            };
            match Scenario::from_toml_str(&text) {
                Ok(scenario) => (scenario, Some(text), path.display().to_string()),
                Err(error) => {
                    return bad_input(format_args!("--scenario {}: {error}", path.display()))
                }
            }
        }
    };

    if let Some(path) = &args.timeline {
        // δ is the model's when the scenario gives none: assume 1 ms.
        let samples = (scenario.t_max / scenario.delta.unwrap_or(1e-3)).ceil() as u64;
        shared::timeline::enable(path, shared::timeline::capacity_for(samples))?;
    }
    let (segment, output) = if args.continue_run {
        metadata::next_segment(&args.output)
    } else {
        (0, args.output.clone())
    };
    let clock = RecorderClock::new();
    let writer = match RecordingWriter::create(&output, settings) {
        Ok(writer) => writer,
        Err(error @ RecordingOpenError::Create { .. }) => {
            return bad_input(format_args!("--output: {error}"))
        }
        Err(error) => return Err(error.into()),
    };
    let (mut recording, described) = match scene {
        SceneKind::Unicycle => (
            Recording::start(writer, scenario.params(), clock, scenario.mode)?,
            None,
        ),
        SceneKind::Described => (
            Recording::start_model(writer, model, clock, scenario.mode)?,
            Some(model),
        ),
    };
    let started_ns = clock.unix_ns(Instant::now());
    let writer = recording.writer_mut();
    let mut run_metadata = metadata::run_metadata(
        &args.run_id,
        &scenario,
        &source,
        args.flush_interval_s,
        described,
    );
    run_metadata.extend(metadata::segment_metadata(&args.output, segment));
    writer.write_metadata(metadata::RUN_METADATA, run_metadata)?;
    if let Some(text) = &scenario_text {
        writer.attach(
            SCENARIO_ATTACHMENT,
            SCENARIO_MEDIA_TYPE,
            started_ns,
            text.as_bytes(),
        )?;
    }
    if !scenario.run_id.is_empty() && scenario.run_id != args.run_id {
        recording.log(
            LogLevel::Warning,
            &format!(
                "the scenario's run_id '{}' differs from --run-id '{}'; recording '{}'",
                scenario.run_id, args.run_id, args.run_id
            ),
        )?;
    }

    let subscriptions = Subscriptions::open(&names)
        .with_context(|| format!("recorder for run '{}'", args.run_id))?;
    let started = format!(
        "recording run '{}' to {} (segment {segment}, flush every {} s)",
        args.run_id,
        output.display(),
        args.flush_interval_s
    );
    recording.log(LogLevel::Info, &started)?;
    subscriptions.publish_event(EventLevel::Info, EventCode::Started, &started);

    let linger = args.linger_s.map(Duration::from_secs_f64);
    let outcome = subscriptions.run(&mut recording, linger);
    if let Err(error) = shared::timeline::finish() {
        eprintln!("warning: {error}");
    }
    let counts = *recording.service_counts();
    // The file is finished before the `stopping` event goes out, so that
    // the event says whether the recording is whole: the launcher reports
    // a run as recorded only after a successful `stopping` (and exit 0).
    let finished = match outcome {
        Ok(reason) => {
            let stop_text = match reason {
                StopReason::Signal => "recorder stopping: signal received",
                StopReason::RunEnded => "recorder stopping: the run ended",
                StopReason::LauncherGone => "recorder stopping: the launcher is gone",
            };
            recording
                .log(LogLevel::Info, stop_text)
                .and_then(|()| recording.finish())
                .map(|writes| (stop_text, writes))
                .map_err(RunError::from)
        }
        Err(error) => {
            // After a write error the writer writes nothing more (the file
            // stays readable up to the last flush); after an IPC error it
            // can still finish the file.
            let _ = recording.log(
                LogLevel::Error,
                &format!("recording failed: {}", with_causes(&error)),
            );
            let _ = recording.finish();
            Err(error)
        }
    };
    let writes = match finished {
        Ok((stop_text, writes)) => {
            subscriptions.publish_event(EventLevel::Info, EventCode::Stopping, stop_text);
            writes
        }
        Err(error) => {
            let text = format!("recording failed: {}", with_causes(&error));
            subscriptions.publish_event(EventLevel::Error, EventCode::Stopping, &text);
            // Handled here, not by `main`: after a SIGTERM `main` would
            // take any error for one caused by the signal and exit 143,
            // while this is a failure of the recording (exit 1).
            eprintln!("error: recorder for run '{}': {text}", args.run_id);
            return Ok(Exit::Failure.into());
        }
    };
    let mut summary = format!("recorder: wrote {}", output.display());
    for service in Service::ALL {
        let c = counts[service as usize];
        summary.push_str(&format!(
            "; {} {} received, {} rejected",
            service.label(),
            c.received,
            c.rejected
        ));
    }
    summary.push_str(&format!("; {} flushes", writes.flushes));
    eprintln!("{summary}");
    Ok(Exit::Success.into())
}

/// `error: its source: …`, the whole chain on one line (iceoryx2's error
/// is the source of the recorder's own).
fn with_causes(error: &dyn std::error::Error) -> String {
    let mut text = error.to_string();
    let mut cause = error.source();
    while let Some(source) = cause {
        text.push_str(": ");
        text.push_str(&source.to_string());
        cause = source.source();
    }
    text
}
