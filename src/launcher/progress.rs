//! What the launcher watches while a run is going: the state samples (for
//! progress lines and the end of the run), the diagnostics (value and solve
//! time) and the events (warnings are printed).

use serde::Serialize;
use shared::contract::ports::{IpcNode, PortIoError, PortOpenError, Receiver};
use shared::contract::EventSource;
use shared::contract::{
    state_flags, Command, Diagnostics, Event, EventLevel, PlantReport, ServiceNames, StateSample,
    COMMAND_QOS, DIAGNOSTICS_QOS, EVENTS_QOS, HANDSHAKE_QOS, STATE_QOS,
};
use std::collections::BTreeMap;
use std::time::{Duration, Instant};

/// Warnings printed at most this many times per run (the rest are counted).
const MAX_PRINTED_WARNINGS: usize = 20;

/// Warning and error events kept whole in the summary (the rest are
/// counted by kind; every event is on `/events` in the MCAP).
pub const FIRST_WARNINGS: usize = 5;

/// The warning and error events of a run, summarised for the `--json`
/// summary: a long run can have thousands (one `command_stale` per late
/// command), which as a list buried everything else.
#[derive(Debug, Clone, Default, Serialize)]
pub struct WarningSummary {
    /// Warning and error events seen.
    pub total: u64,
    /// Count per event code name.
    pub by_kind: BTreeMap<&'static str, u64>,
    /// The first [`FIRST_WARNINGS`] events, whole.
    pub first: Vec<WarningEvent>,
}

/// One warning or error event.
#[derive(Debug, Clone, Serialize)]
pub struct WarningEvent {
    /// Event code name.
    pub code: &'static str,
    /// `plant`, `controller`, `recorder` or `launcher`.
    pub source: &'static str,
    /// `warn` or `error`.
    pub level: &'static str,
    /// Plant time the event refers to, seconds (`null` if none).
    pub t_s: Option<f64>,
    /// Sample number the event refers to.
    pub sequence: u64,
    /// The event's text.
    pub text: String,
}

impl WarningSummary {
    fn add(&mut self, event: &Event) {
        self.total += 1;
        *self.by_kind.entry(event.code_name()).or_default() += 1;
        if self.first.len() < FIRST_WARNINGS {
            self.first.push(WarningEvent {
                code: event.code_name(),
                source: EventSource::name_of(event.source),
                level: EventLevel::name_of(event.level),
                t_s: event.time_s.is_finite().then_some(event.time_s),
                sequence: event.sequence,
                text: event.text().to_string(),
            });
        }
    }
}

/// The state part of a progress line (the model's
/// `System::progress_text`).
pub type DescribeState<'a> = dyn Fn(&[f64]) -> String + 'a;

/// The launcher's view of a run.
pub struct Progress<'a> {
    state: Receiver<StateSample>,
    diagnostics: Receiver<Diagnostics>,
    events: Receiver<Event>,
    commands: Receiver<Command>,
    reports: Receiver<PlantReport>,
    describe: &'a DescribeState<'a>,
    quiet: bool,
    last_print: Option<Instant>,
    last_printed_sequence: Option<u64>,
    /// The newest sample.
    pub last_sample: Option<StateSample>,
    /// The newest diagnostics.
    pub last_diagnostics: Option<Diagnostics>,
    /// Warning and error events, by kind.
    pub warnings: WarningSummary,
    /// The recorder's first error event (`recording failed: …`).
    pub recorder_error: Option<String>,
    /// The plant's newest handshake report (what it says it does).
    pub plant_report: Option<PlantReport>,
    /// The highest sample number the controller has answered.
    pub answered: Option<u64>,
    /// The first contract mismatch (`code: text`): the run is refused.
    pub refusal: Option<String>,
}

impl<'a> Progress<'a> {
    /// Subscribes to the run's state, diagnostics and events.
    pub fn open(
        node: &IpcNode,
        names: &ServiceNames,
        describe: &'a DescribeState<'a>,
        quiet: bool,
    ) -> Result<Self, PortOpenError> {
        Ok(Self {
            state: Receiver::open(node, &names.state, &STATE_QOS)?,
            diagnostics: Receiver::open(node, &names.diagnostics, &DIAGNOSTICS_QOS)?,
            events: Receiver::open(node, &names.events, &EVENTS_QOS)?,
            commands: Receiver::open(node, &names.command, &COMMAND_QOS)?,
            reports: Receiver::open(node, &names.plant_report, &HANDSHAKE_QOS)?,
            describe,
            quiet,
            last_print: None,
            last_printed_sequence: None,
            last_sample: None,
            last_diagnostics: None,
            warnings: WarningSummary::default(),
            recorder_error: None,
            plant_report: None,
            answered: None,
            refusal: None,
        })
    }

    /// Sleeps until a sample arrives or `timeout`; drains everything and
    /// prints at most two progress lines per second. Returns `true` once
    /// the final sample has been seen.
    pub fn step(&mut self, timeout: Duration) -> Result<bool, PortIoError> {
        let _ = self.state.wait(timeout);
        let mut finished = false;
        while let Some(sample) = self.state.receive()? {
            finished |= sample.has(state_flags::FINAL);
            self.last_sample = Some(sample);
        }
        while let Some(diagnostics) = self.diagnostics.receive()? {
            self.last_diagnostics = Some(diagnostics);
        }
        while let Some(command) = self.commands.receive()? {
            let k = command.answers_sequence;
            self.answered = Some(self.answered.map_or(k, |a| a.max(k)));
        }
        while let Some(report) = self.reports.receive()? {
            if !self.quiet {
                println!("{}", report.describe());
            }
            self.plant_report = Some(report);
        }
        while let Some(event) = self.events.receive()? {
            self.note_event(&event);
        }
        let due = self
            .last_print
            .is_none_or(|t| t.elapsed() >= Duration::from_millis(500));
        let fresh = self
            .last_sample
            .is_some_and(|s| Some(s.sequence) != self.last_printed_sequence);
        if (due || finished) && fresh {
            self.last_printed_sequence = self.last_sample.map(|s| s.sequence);
            self.print_line();
            self.last_print = Some(Instant::now());
        }
        Ok(finished)
    }

    fn note_event(&mut self, event: &Event) {
        if event.level < EventLevel::Warn as u32 {
            return;
        }
        let mismatch = event.event_code().is_some_and(|c| c.is_contract_mismatch());
        if mismatch && event.level >= EventLevel::Error as u32 && self.refusal.is_none() {
            self.refusal = Some(format!("{}: {}", event.code_name(), event.text()));
        }
        if event.source == EventSource::Recorder as u32
            && event.level >= EventLevel::Error as u32
            && self.recorder_error.is_none()
        {
            self.recorder_error = Some(event.text().to_string());
        }
        self.warnings.add(event);
        if !self.quiet && self.warnings.total <= MAX_PRINTED_WARNINGS as u64 {
            let source = EventSource::name_of(event.source);
            eprintln!("  [{source}] {}: {}", event.code_name(), event.text());
        }
    }

    fn print_line(&self) {
        if self.quiet {
            return;
        }
        let Some(sample) = &self.last_sample else {
            return;
        };
        let state = (self.describe)(sample.state());
        let (value, solve) = match &self.last_diagnostics {
            Some(d) if d.value.is_finite() => (
                format!("{:.4}", d.value),
                format!("{:.0} µs", d.solve_time_us),
            ),
            Some(_) => ("k_aux".to_string(), "-".to_string()),
            None => ("-".to_string(), "-".to_string()),
        };
        println!(
            "t = {:7.3} s  k = {:6}  {state}  V = {value}  solve = {solve}",
            sample.time_s, sample.sequence
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use shared::contract::EventCode;

    fn event(code: EventCode, k: u64) -> Event {
        Event::new(
            EventSource::Controller,
            EventLevel::Warn,
            code,
            k as f64 * 0.1,
            k,
            "late",
        )
    }

    #[test]
    fn warnings_are_counted_by_kind_and_only_the_first_kept_whole() {
        let mut summary = WarningSummary::default();
        for k in 0..700 {
            summary.add(&event(EventCode::CommandStale, k));
        }
        for k in 0..3 {
            summary.add(&event(EventCode::DeadlineOverrun, k));
        }
        assert_eq!(summary.total, 703);
        assert_eq!(summary.by_kind["command_stale"], 700);
        assert_eq!(summary.by_kind["deadline_overrun"], 3);
        assert_eq!(summary.first.len(), FIRST_WARNINGS);
        assert_eq!(summary.first[0].sequence, 0);
        assert_eq!(summary.first[0].source, "controller");
        assert_eq!(summary.first[0].text, "late");
        let json = serde_json::to_value(&summary).expect("serialises");
        assert_eq!(json["by_kind"]["command_stale"], 700);
        assert_eq!(json["first"].as_array().map(Vec::len), Some(FIRST_WARNINGS));
    }
}
