//! What a plant run measured: outcome, deadline overruns, watchdog trips and
//! the state→command latency of the answered samples. Written as JSON by
//! `plant --stats FILE` for the launcher's summary and the IPC bench.
//!
//! The latencies are kept as a bounded streaming summary, not as a list:
//! a list of every sample's three timings grew the plant's memory by about
//! 33 bytes a sample (2 kB/s at 60 Hz, 170 MB a day) and was written out
//! whole. Each timing now goes into an HDR histogram ([`hdrhistogram`],
//! nanoseconds from 1 ns to [`LATENCY_HIGHEST_NS`], 3 significant digits),
//! allocated once when the run starts (≈ 270 kB each) and never grown: a
//! percentile is exact below 2.048 µs and within 0.1 % above; the count
//! and the maximum are exact.

use hdrhistogram::Histogram;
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
    /// The IPC latency histogram, `[value µs, count]` for every value
    /// recorded (each value stands for its bucket: within 0.1 %), in
    /// increasing order (only with `--stats-raw`). Bounded by the
    /// histogram's size, however long the run.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub ipc_latency_histogram_us: Vec<[f64; 2]>,
}

impl PlantStats {
    /// The report of a run that has published nothing yet, of a model with
    /// `state_dim` state components: interrupted (until the run ends
    /// otherwise), every count zero, the final state NaN, no latencies.
    /// `x_final` is allocated here, once: the run copies each sample into it.
    pub fn empty(state_dim: usize) -> Self {
        Self {
            outcome: Outcome::Interrupted,
            samples: 0,
            t_final_s: 0.0,
            x_final: vec![f64::NAN; state_dim],
            cost: 0.0,
            overruns: 0,
            max_lateness_us: 0.0,
            watchdog_trips: 0,
            rejected_commands: 0,
            stale_commands: 0,
            stop_commands: 0,
            measurements_lost: 0,
            round_trip_us: None,
            ipc_latency_us: None,
            compute_us: None,
            wall_s: 0.0,
            cpu_s: 0.0,
            ipc_latency_histogram_us: Vec::new(),
        }
    }
}

fn is_zero(value: &u64) -> bool {
    *value == 0
}

/// The largest latency a histogram resolves, nanoseconds (one hour);
/// longer ones count as this (the exact maximum is kept apart).
pub const LATENCY_HIGHEST_NS: u64 = 3_600_000_000_000;

/// Significant decimal digits the histograms keep (relative error 0.1 %).
const SIGNIFICANT_DIGITS: u8 = 3;

/// One timing's streaming summary: an HDR histogram in nanoseconds and the
/// exact maximum.
#[derive(Debug, Clone)]
struct DurationSummary {
    histogram: Histogram<u64>,
    max_us: f64,
}

impl DurationSummary {
    fn new() -> Self {
        Self {
            // The bounds are constants that hdrhistogram accepts (1 ≤ low,
            // high ≥ 2 low, digits ≤ 5): this cannot fail.
            histogram: Histogram::new_with_bounds(1, LATENCY_HIGHEST_NS, SIGNIFICANT_DIGITS)
                .expect("constant histogram bounds are valid"),
            max_us: f64::NEG_INFINITY,
        }
    }

    /// Records one duration; negative ones count as 0, NaN is skipped.
    fn record(&mut self, us: f64) {
        if us.is_nan() {
            return;
        }
        let us = us.max(0.0);
        self.max_us = self.max_us.max(us);
        // `as` saturates: an infinite or huge value becomes u64::MAX, which
        // `saturating_record` counts at the top of the range.
        let ns = (us * 1e3).round() as u64;
        self.histogram.saturating_record(ns.min(LATENCY_HIGHEST_NS));
    }

    /// The value at quantile `q`, microseconds (the highest value its
    /// bucket stands for, capped by the exact maximum).
    fn at(&self, q: f64) -> f64 {
        (self.histogram.value_at_quantile(q) as f64 / 1e3).min(self.max_us)
    }

    fn percentiles(&self) -> Option<Percentiles> {
        let count = self.histogram.len();
        (count > 0).then(|| Percentiles {
            count: count as usize,
            p50: self.at(0.5),
            p99: self.at(0.99),
            max: self.max_us,
        })
    }

    /// `[value µs, count]` of every bucket with a count, increasing; the
    /// value is the middle of the bucket.
    fn buckets(&self) -> Vec<[f64; 2]> {
        self.histogram
            .iter_recorded()
            .map(|v| {
                let middle = self.histogram.median_equivalent(v.value_iterated_to());
                [middle as f64 / 1e3, v.count_at_value() as f64]
            })
            .collect()
    }
}

/// The latencies of a run's answered samples, as bounded streaming
/// summaries (allocated once; memory does not grow with the run).
#[derive(Debug, Clone)]
pub struct LatencyLog {
    round_trip: DurationSummary,
    ipc: DurationSummary,
    compute: DurationSummary,
}

impl Default for LatencyLog {
    fn default() -> Self {
        Self::new()
    }
}

impl LatencyLog {
    /// Empty summaries (their whole memory is allocated here).
    pub fn new() -> Self {
        Self {
            round_trip: DurationSummary::new(),
            ipc: DurationSummary::new(),
            compute: DurationSummary::new(),
        }
    }

    /// Records one answered sample.
    pub fn push(&mut self, round_trip_us: f64, compute_us: f64) {
        self.round_trip.record(round_trip_us);
        self.compute.record(compute_us);
        // A NaN compute time (a peer's garbage) leaves out this IPC value;
        // a negative difference counts as 0.
        self.ipc.record(round_trip_us - compute_us);
    }

    /// Writes the percentiles (and optionally the IPC latency histogram)
    /// into `stats`.
    pub fn summarize_into(&self, stats: &mut PlantStats, histogram: bool) {
        stats.round_trip_us = self.round_trip.percentiles();
        stats.compute_us = self.compute.percentiles();
        stats.ipc_latency_us = self.ipc.percentiles();
        if histogram {
            stats.ipc_latency_histogram_us = self.ipc.buckets();
        }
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
    fn latency_log_subtracts_compute_time() {
        let mut log = LatencyLog::new();
        log.push(100.0, 30.0);
        log.push(50.0, 60.0);
        let mut stats = PlantStats::empty(3);
        log.summarize_into(&mut stats, true);
        let ipc = stats.ipc_latency_us.unwrap();
        assert_eq!((ipc.count, ipc.max), (2, 70.0));
        // 0 (clamped) and 70 µs (within the 0.1 % of its bucket), each once.
        let buckets = &stats.ipc_latency_histogram_us;
        assert_eq!(buckets.len(), 2, "{buckets:?}");
        assert_eq!(buckets[0], [0.0, 1.0]);
        assert!((buckets[1][0] - 70.0).abs() <= 0.07, "{buckets:?}");
        assert_eq!(buckets[1][1], 1.0);
        assert_eq!(stats.compute_us.unwrap().max, 60.0);
    }

    #[test]
    fn the_summary_matches_exact_percentiles_within_a_tenth_of_a_percent() {
        // A skewed spread from 1.3 µs to 30 ms, in a scrambled order.
        let values: Vec<f64> = (0..100_000u64)
            .map(|i| {
                let u = ((i * 7919) % 100_000) as f64 / 100_000.0;
                1.3 + 30_000.0 * u.powi(6)
            })
            .collect();
        let mut log = LatencyLog::new();
        for &v in &values {
            log.push(v, 0.0);
        }
        let mut stats = PlantStats::empty(3);
        log.summarize_into(&mut stats, false);
        let summary = stats.ipc_latency_us.unwrap();
        let mut sorted = values.clone();
        let exact = Percentiles::of(&mut sorted).unwrap();
        assert_eq!(summary.count, exact.count);
        assert_eq!(summary.max, exact.max);
        for (got, want) in [(summary.p50, exact.p50), (summary.p99, exact.p99)] {
            let tolerance = want * 1e-3 + 1e-3; // 0.1 %, plus the 1 ns unit
            assert!((got - want).abs() <= tolerance, "{got} vs {want}");
        }
        assert!(stats.ipc_latency_histogram_us.is_empty());
    }

    #[test]
    fn memory_does_not_grow_with_the_samples() {
        let mut log = LatencyLog::new();
        let before = log.ipc.histogram.distinct_values();
        for i in 0..1_000_000u64 {
            log.push((i % 50_000) as f64 * 0.37, 1.0);
        }
        log.push(f64::INFINITY, 0.0); // counted at the top, not grown
        log.push(f64::NAN, 0.0); // left out
        assert_eq!(log.ipc.histogram.distinct_values(), before);
        assert_eq!(log.ipc.histogram.len(), 1_000_001);
        assert_eq!(log.round_trip.histogram.len(), 1_000_001);
        // Each histogram's counts: bounded, well under a megabyte.
        assert!(before * 8 < 400_000, "{before} counters");
    }
}
