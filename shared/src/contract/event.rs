//! Events and log lines: what every process reports besides its data.
//!
//! An event is a named code plus a short human text. The code is what tests
//! and the recorder match on; the text is for people. Codes are stable
//! numbers (a foreign plant publishes the same numbers), listed in
//! `docs/plant-contract.md`.

use super::payloads::{text_of, truncate_utf8};
use iceoryx2::prelude::ZeroCopySend;

/// Bytes of [`Event::text`].
pub const EVENT_TEXT_CAPACITY: usize = 224;

/// A `u32` enum of the contract: every value, its stable snake_case name
/// (logs, the MCAP, the Python module) and the value of a number read off
/// the wire.
macro_rules! contract_enum {
    ($(#[$meta:meta])* $vis:vis enum $enum:ident { $( $(#[$doc:meta])* $name:ident = $value:literal => $text:literal, )* }) => {
        $(#[$meta])*
        #[repr(u32)]
        $vis enum $enum {
            $( $(#[$doc])* $name = $value, )*
        }

        impl $enum {
            /// Every value, in numeric order.
            pub const ALL: &'static [$enum] = &[$($enum::$name,)*];

            /// The stable snake_case name (used in logs and the MCAP).
            pub fn name(self) -> &'static str {
                match self { $($enum::$name => $text,)* }
            }

            /// The value with this number, if any.
            pub fn from_u32(value: u32) -> Option<Self> {
                match value { $($value => Some($enum::$name),)* _ => None }
            }

            /// The name of a number read off the wire, `unknown` for a
            /// number this build does not know.
            pub fn name_of(value: u32) -> &'static str {
                Self::from_u32(value).map_or("unknown", Self::name)
            }
        }
    };
}

contract_enum! {
    /// Which process published an event.
    #[derive(Debug, Clone, Copy, PartialEq, Eq)]
    pub enum EventSource {
        /// The plant (simulator or real).
        Plant = 1 => "plant",
        /// The controller.
        Controller = 2 => "controller",
        /// The recorder.
        Recorder = 3 => "recorder",
        /// The launcher.
        Launcher = 4 => "launcher",
    }
}

contract_enum! {
    /// Severity of an event.
    #[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
    pub enum EventLevel {
        /// Progress and lifecycle.
        Info = 1 => "info",
        /// Something went wrong and was handled (e.g. a rejected sample).
        Warn = 2 => "warn",
        /// The run cannot continue as intended.
        Error = 3 => "error",
    }
}

contract_enum! {
    /// Named event codes. The numbers are part of the contract.
    #[derive(Debug, Clone, Copy, PartialEq, Eq)]
    pub enum EventCode {
        /// A process started and opened its services.
        Started = 1 => "started",
        /// A process is shutting down normally.
        Stopping = 2 => "stopping",
        /// The plant is waiting for a controller before starting its clock.
        WaitingForController = 3 => "waiting_for_controller",
        /// Controller: the plant's report matches the scenario (the text names
        /// the plant, its δ, mode and x0).
        HandshakeConfirmed = 4 => "handshake_confirmed",
        /// The plant reached `Θ`.
        TargetReached = 10 => "target_reached",
        /// The state left `X`.
        LeftStateConstraint = 11 => "left_state_constraint",
        /// `t_max` reached before `Θ`.
        TimeLimit = 12 => "time_limit",
        /// Controller: a sample had a NaN or infinite component.
        SampleNotFinite = 20 => "sample_not_finite",
        /// Controller: a sample was outside `X`.
        SampleOutsideX = 21 => "sample_outside_x",
        /// Controller: a sample's sequence number was lower than the last one.
        SampleOutOfOrder = 22 => "sample_out_of_order",
        /// Controller: a sample's sequence number equalled the last one.
        SampleRepeated = 23 => "sample_repeated",
        /// Controller: a sample's `state_dim` differs from the model's.
        SampleWrongDimension = 24 => "sample_wrong_dimension",
        /// Controller: the policy failed on a valid-looking sample.
        PolicyFailed = 25 => "policy_failed",
        /// Plant: a command had a NaN/inf component or one outside `U`.
        CommandOutOfBounds = 30 => "command_out_of_bounds",
        /// Plant: a command's `control_dim` differs from the model's.
        CommandWrongDimension = 31 => "command_wrong_dimension",
        /// Plant: a command with an unknown `status`.
        CommandBadStatus = 32 => "command_bad_status",
        /// Plant: the controller sent a stop command; `u = 0` is held.
        CommandStop = 33 => "command_stop",
        /// Plant: a command answered a sample other than a recent one (ignored).
        CommandStale = 34 => "command_stale",
        /// Plant (realtime): no fresh command within the watchdog timeout, `u = 0`.
        WatchdogTripped = 40 => "watchdog_tripped",
        /// Plant (realtime): fresh commands are back after a watchdog trip.
        WatchdogCleared = 41 => "watchdog_cleared",
        /// Plant (realtime): a sampling instant was missed.
        DeadlineOverrun = 42 => "deadline_overrun",
        /// Controller: the sample's sequence number jumped (e.g. 9 → 71): the
        /// plant did not publish the samples between (a stall).
        SampleGap = 43 => "sample_gap",
        /// Controller (realtime): no sample for [`crate::contract::handshake::STALL_INTERVALS`] δ.
        PlantStalled = 44 => "plant_stalled",
        /// A peer process of the run died or left (iceoryx2 node liveness; the
        /// text names the role and pid).
        PeerGone = 50 => "peer_gone",
        /// A peer process of the run appeared (started or restarted; the text
        /// names the role and pid).
        PeerAppeared = 51 => "peer_appeared",
        /// Launcher: the plant has been gone longer than the grace
        /// ([`crate::contract::handshake::PLANT_GRACE_S`]); the run ends.
        PlantLost = 52 => "plant_lost",
        /// Controller: the plant's report contradicts the scenario (contract
        /// version, mode, δ or dimension); the run is refused.
        HandshakeMismatch = 60 => "handshake_mismatch",
        /// Controller: a sample's `time_s` is not `sequence · δ` (the plant
        /// samples with another δ).
        DeltaMismatch = 61 => "delta_mismatch",
        /// Controller: a sample's `LOCKSTEP` flag contradicts the scenario's mode.
        ModeMismatch = 62 => "mode_mismatch",
        /// Controller: a sample is flagged `IN_TARGET` but its state is not in Θ.
        TargetClaimMismatch = 63 => "target_claim_mismatch",
        /// Controller: the plant reports an x0 other than the scenario's (a
        /// real plant starts where it stands; a warning, not a refusal).
        X0Differs = 64 => "x0_differs",
        /// Controller: a sample is flagged `LEFT_X` but its state is farther
        /// inside X than the plant can move in one interval (so the state did
        /// not leave X in the previous interval).
        LeftXClaimMismatch = 65 => "left_x_claim_mismatch",
        /// Controller: a sample is flagged `TIME_LIMIT` before `t_max`.
        TimeLimitClaimMismatch = 66 => "time_limit_claim_mismatch",
        /// Plant driver: no measurement for a sample (e.g. a lost packet); the
        /// sample is not published and the watchdog keeps running.
        MeasurementLost = 70 => "measurement_lost",
        /// Plant driver: the hardware reports that a command sent to it never
        /// arrived (e.g. a lost packet).
        ActuationLost = 71 => "actuation_lost",
        /// Plant (lockstep): the recorder has not taken in the samples of the
        /// backpressure window for [`crate::contract::backpressure::RECORDER_STALL`];
        /// the plant goes on without waiting for it (the file may miss samples).
        RecorderBehind = 72 => "recorder_behind",
        /// Recorder: samples of one topic never reached it (their sequence
        /// numbers jumped: it fell behind and its subscriber buffer
        /// overflowed, in realtime); the text names the topic, the range and
        /// the count, `sequence` is the first missing one.
        SamplesDropped = 73 => "samples_dropped",
    }
}

/// Counters of one controller run, as its `stopping` event reports them
/// (`controller stopping: D decided, R rejected, S skipped`). The text is
/// written and read back here only, so the recorder's count of skipped
/// samples cannot drift from what the controller writes.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ControllerCounters {
    /// Samples answered with a decided command.
    pub decided: u64,
    /// Samples answered with a stop command because they were rejected.
    pub rejected: u64,
    /// Good samples not decided because a newer one was already queued.
    pub skipped: u64,
}

impl ControllerCounters {
    const PREFIX: &'static str = "controller stopping: ";

    /// The text of the controller's `stopping` event.
    pub fn stopping_text(&self) -> String {
        format!(
            "{}{} decided, {} rejected, {} skipped",
            Self::PREFIX,
            self.decided,
            self.rejected,
            self.skipped
        )
    }

    /// The counters of a `stopping` text, if it is one.
    pub fn from_stopping_text(text: &str) -> Option<Self> {
        let rest = text.strip_prefix(Self::PREFIX)?;
        let mut counts = rest.split(", ").map(|part| part.split_once(' '));
        let mut take = |label: &str| match counts.next()?? {
            (count, name) if name == label => count.parse().ok(),
            _ => None,
        };
        Some(Self {
            decided: take("decided")?,
            rejected: take("rejected")?,
            skipped: take("skipped")?,
        })
    }
}

/// One event. Type name `mmpc.Event.v1`, 256 bytes, alignment 8.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("mmpc.Event.v1")]
pub struct Event {
    /// Plant-clock time the event refers to, seconds (`t_k` of the sample
    /// concerned; NaN if none).
    pub time_s: f64,
    /// `k` of the sample concerned (`u64::MAX` if none).
    pub sequence: u64,
    /// [`EventSource`] value.
    pub source: u32,
    /// [`EventLevel`] value.
    pub level: u32,
    /// [`EventCode`] value.
    pub code: u32,
    /// Valid bytes of `text`.
    pub text_len: u32,
    /// UTF-8 text, `text_len` bytes valid, rest zero.
    pub text: [u8; EVENT_TEXT_CAPACITY],
}

impl EventCode {
    /// A contradiction between the plant and the scenario: the run is
    /// refused (the launcher ends it with a non-zero exit code).
    pub fn is_contract_mismatch(self) -> bool {
        matches!(
            self,
            Self::HandshakeMismatch
                | Self::DeltaMismatch
                | Self::ModeMismatch
                | Self::TargetClaimMismatch
                | Self::LeftXClaimMismatch
                | Self::TimeLimitClaimMismatch
        )
    }
}

impl Event {
    /// An event; `text` is truncated to [`EVENT_TEXT_CAPACITY`] bytes at a
    /// char boundary.
    pub fn new(
        source: EventSource,
        level: EventLevel,
        code: EventCode,
        time_s: f64,
        sequence: u64,
        text: &str,
    ) -> Self {
        let mut event = Self {
            time_s,
            sequence,
            source: source as u32,
            level: level as u32,
            code: code as u32,
            text_len: 0,
            text: [0; EVENT_TEXT_CAPACITY],
        };
        let bytes = truncate_utf8(text, EVENT_TEXT_CAPACITY);
        event.text[..bytes.len()].copy_from_slice(bytes);
        event.text_len = bytes.len() as u32;
        event
    }

    /// The text ("" if a peer sent invalid UTF-8).
    pub fn text(&self) -> &str {
        let len = (self.text_len as usize).min(EVENT_TEXT_CAPACITY);
        text_of(&self.text[..len])
    }

    /// The code, if it is a known one.
    pub fn event_code(&self) -> Option<EventCode> {
        EventCode::from_u32(self.code)
    }

    /// The code's name, or `unknown` for a number this build does not know.
    pub fn code_name(&self) -> &'static str {
        EventCode::name_of(self.code)
    }

    /// The source, if it is a known one.
    pub fn event_source(&self) -> Option<EventSource> {
        EventSource::from_u32(self.source)
    }

    /// The level, if it is a known one.
    pub fn event_level(&self) -> Option<EventLevel> {
        EventLevel::from_u32(self.level)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn codes_round_trip_and_names_are_unique() {
        let mut names = std::collections::HashSet::new();
        for &code in EventCode::ALL {
            assert_eq!(EventCode::from_u32(code as u32), Some(code));
            assert!(names.insert(code.name()));
        }
        assert_eq!(EventCode::from_u32(9999), None);
    }

    #[test]
    fn sources_and_levels_round_trip_and_unknown_numbers_are_named_so() {
        for &source in EventSource::ALL {
            assert_eq!(EventSource::from_u32(source as u32), Some(source));
        }
        for &level in EventLevel::ALL {
            assert_eq!(EventLevel::from_u32(level as u32), Some(level));
        }
        let names: Vec<_> = EventSource::ALL.iter().map(|s| s.name()).collect();
        assert_eq!(names, ["plant", "controller", "recorder", "launcher"]);
        let names: Vec<_> = EventLevel::ALL.iter().map(|l| l.name()).collect();
        assert_eq!(names, ["info", "warn", "error"]);
        assert_eq!(EventSource::name_of(0), "unknown");
        assert_eq!(EventLevel::name_of(4), "unknown");
        assert!(EventLevel::Info < EventLevel::Warn && EventLevel::Warn < EventLevel::Error);
    }

    #[test]
    fn stopping_counts_round_trip_through_the_text() {
        let counts = ControllerCounters {
            decided: 17,
            rejected: 2,
            skipped: 5,
        };
        let text = counts.stopping_text();
        assert_eq!(
            text,
            "controller stopping: 17 decided, 2 rejected, 5 skipped"
        );
        assert_eq!(ControllerCounters::from_stopping_text(&text), Some(counts));
        for other in [
            "plant stopping: 1 decided",
            "controller stopping: x decided, 0 rejected, 0 skipped",
            "controller stopping: 1 decided, 0 rejected",
        ] {
            assert_eq!(
                ControllerCounters::from_stopping_text(other),
                None,
                "{other}"
            );
        }
    }

    #[test]
    fn contract_mismatches_are_the_60s() {
        for &code in EventCode::ALL {
            assert_eq!(
                code.is_contract_mismatch(),
                (60..64).contains(&(code as u32)) || (65..67).contains(&(code as u32))
            );
        }
    }

    #[test]
    fn text_is_truncated_and_read_back() {
        let event = Event::new(
            EventSource::Plant,
            EventLevel::Warn,
            EventCode::WatchdogTripped,
            0.5,
            5,
            &"x".repeat(300),
        );
        assert_eq!(event.text().len(), EVENT_TEXT_CAPACITY);
        assert_eq!(event.code_name(), "watchdog_tripped");
    }
}
