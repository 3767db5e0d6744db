//! What a plant run measured: outcome, deadline overruns, watchdog trips and
//! the state→command latency of every answered sample. Written as JSON by
//! `plant --stats FILE` for the launcher's summary and the IPC bench.

use serde::Serialize;
use shared::exit::Exit;

/// Percentiles of a set of durations, microseconds.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Percentiles {
    /// Number of values.
    pub count: usize,
    /// Median.
    pub p50: f64,
    /// 99th percentile.
    pub p99: f64,
    /// Maximum.
    pub max: f64,
}

impl Percentiles {
    /// Percentiles of `values` (sorted in place); `None` if empty.
    pub fn of(values: &mut [f64]) -> Option<Self> {
        if values.is_empty() {
            return None;
        }
        values.sort_by(f64::total_cmp);
        let at = |q: f64| values[((values.len() - 1) as f64 * q).round() as usize];
        Some(Self {
            count: values.len(),
            p50: at(0.5),
            p99: at(0.99),
            max: at(1.0),
        })
    }
}

/// How the run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Outcome {
    /// A sample was in Θ.
    Reached,
    /// The state left X.
    LeftX,
    /// `t_max` reached first.
    TimeLimit,
    /// Stopped by a termination signal.
    Interrupted,
}

impl Outcome {
    /// The plant process's exit code: 0 Θ reached, 4 left X, 3 time limit
    /// or stopped by a signal.
    pub fn exit_code(self) -> Exit {
        match self {
            Outcome::Reached => Exit::Success,
            Outcome::LeftX => Exit::LeftX,
            Outcome::TimeLimit | Outcome::Interrupted => Exit::NotReached,
        }
    }
}

/// The plant's report.
#[derive(Debug, Clone, Serialize)]
pub struct PlantStats {
    /// How the run ended.
    pub outcome: Outcome,
    /// Samples published.
    pub samples: u64,
    /// Plant time of the last sample, seconds.
    pub t_final_s: f64,
    /// Last sampled state, one number per state component.
    pub x_final: Vec<f64>,
    /// `∫ L` over the simulated intervals.
    pub cost: f64,
    /// Samples published later than their instant by more than the
    /// tolerance (realtime).
    pub overruns: u64,
    /// Largest lateness of a sample behind its instant, microseconds.
    pub max_lateness_us: f64,
    /// Watchdog trips (realtime).
    pub watchdog_trips: u64,
    /// Commands rejected (out of bounds, wrong dimension, bad status).
    pub rejected_commands: u64,
    /// Commands that answered an older sample than the current one.
    pub stale_commands: u64,
    /// Stop commands received.
    pub stop_commands: u64,
    /// Samples the driver could not measure (not published; a simulator
    /// never loses one, so the field is left out when zero).
    #[serde(skip_serializing_if = "is_zero")]
    pub measurements_lost: u64,
    /// Sample published → its command received, microseconds.
    pub round_trip_us: Option<Percentiles>,
    /// Round trip minus the controller's compute time: the IPC overhead.
    pub ipc_latency_us: Option<Percentiles>,
    /// The controller's compute time per answered sample, microseconds.
    pub compute_us: Option<Percentiles>,
    /// Wall time from the first sample to the end of the run, seconds.
    pub wall_s: f64,
    /// CPU time (user + system) of the plant process, seconds (Linux
    /// `/proc/self/stat`; 0 where unavailable).
    pub cpu_s: f64,
    /// Raw IPC latencies, microseconds (only with `--stats-raw`).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub ipc_latency_raw_us: Vec<f64>,
}

fn is_zero(value: &u64) -> bool {
    *value == 0
}

/// Latency samples collected during a run (allocated once).
#[derive(Debug, Clone)]
pub struct LatencyLog {
    round_trip_us: Vec<f64>,
    ipc_us: Vec<f64>,
    compute_us: Vec<f64>,
}

impl LatencyLog {
    /// Room for `capacity` samples; never reallocates beyond it (further
    /// samples are dropped).
    pub fn with_capacity(capacity: usize) -> Self {
        Self {
            round_trip_us: Vec::with_capacity(capacity),
            ipc_us: Vec::with_capacity(capacity),
            compute_us: Vec::with_capacity(capacity),
        }
    }

    /// Records one answered sample.
    pub fn push(&mut self, round_trip_us: f64, compute_us: f64) {
        if self.round_trip_us.len() < self.round_trip_us.capacity() {
            self.round_trip_us.push(round_trip_us);
            self.compute_us.push(compute_us);
            self.ipc_us.push((round_trip_us - compute_us).max(0.0));
        }
    }

    /// Writes the percentiles (and optionally the raw IPC latencies) into
    /// `stats`.
    pub fn summarize_into(&mut self, stats: &mut PlantStats, raw: bool) {
        stats.round_trip_us = Percentiles::of(&mut self.round_trip_us);
        stats.compute_us = Percentiles::of(&mut self.compute_us);
        if raw {
            stats.ipc_latency_raw_us = self.ipc_us.clone();
        }
        stats.ipc_latency_us = Percentiles::of(&mut self.ipc_us);
    }
}

/// CPU time (user + system) of this process, seconds, from
/// `/proc/self/stat` (fields 14 and 15, in clock ticks of 1/100 s, the
/// Linux default); 0 if unavailable.
pub fn process_cpu_seconds() -> f64 {
    cpu_seconds_of("self")
}

/// CPU time of process `pid` (or `"self"`), seconds; 0 if unavailable.
pub fn cpu_seconds_of(pid: &str) -> f64 {
    let Ok(text) = std::fs::read_to_string(format!("/proc/{pid}/stat")) else {
        return 0.0;
    };
    // The command name (field 2) may contain spaces; fields after it start
    // after the last ')'.
    let Some(rest) = text.rfind(')').map(|i| &text[i + 1..]) else {
        return 0.0;
    };
    let fields: Vec<&str> = rest.split_whitespace().collect();
    let ticks = |i: usize| {
        fields
            .get(i)
            .and_then(|v| v.parse::<f64>().ok())
            .unwrap_or(0.0)
    };
    // After ')': state is field 3, so utime (14) is index 11, stime (15) 12.
    (ticks(11) + ticks(12)) / 100.0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_of_a_known_set() {
        let mut values: Vec<f64> = (1..=100).rev().map(f64::from).collect();
        let p = Percentiles::of(&mut values).unwrap();
        assert_eq!((p.count, p.p50, p.p99, p.max), (100, 51.0, 99.0, 100.0));
        assert!(Percentiles::of(&mut []).is_none());
    }

    #[test]
    fn latency_log_subtracts_compute_time_and_stops_at_capacity() {
        let mut log = LatencyLog::with_capacity(2);
        log.push(100.0, 30.0);
        log.push(50.0, 60.0);
        log.push(1.0, 0.0);
        assert_eq!(log.ipc_us, vec![70.0, 0.0]);
    }
}
