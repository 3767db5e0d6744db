//! Joins the timeline files of one run by sequence number and says where
//! the time went (`minmax-mpc timeline DIR`).
//!
//! A joined row is a sample with all five loop stages (publish, wake,
//! decide, send, receive); a sample the controller skipped or the plant
//! never saw answered has no row. For each stage-to-stage interval the
//! report gives p50/p99/max, then the slowest samples: which interval their
//! time went to and which marked work (a listing, an event, a flush, in any
//! process) overlapped them, against how often marked work overlaps any
//! sample (a coincidence rate far above that base rate points at the work).

use super::Stage;
use std::collections::HashMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use thiserror::Error;

/// A timeline file cannot be read.
#[derive(Debug, Error)]
pub enum ReportError {
    /// Reading the directory or a file failed.
    #[error("{path}: {source}")]
    Read {
        /// The file or directory.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// A line is not `stage,sequence,monotonic_ns`.
    #[error("{path} line {line}: '{text}' is not stage,sequence,monotonic_ns")]
    Malformed {
        /// The file.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
        /// The line.
        text: String,
    },
}

/// The five loop stages of one answered sample, ns on `CLOCK_MONOTONIC`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Row {
    /// The sample's sequence number.
    pub sequence: u64,
    /// Plant publishes, controller wakes, decides, sends, plant receives.
    pub stages: [u64; 5],
    /// When the recorder took the sample in, if a recorder's file was there.
    pub recorder: Option<u64>,
}

/// The loop stages in order, and the names of the intervals between them.
pub const LOOP_STAGES: [Stage; 5] = [
    Stage::Publish,
    Stage::Wake,
    Stage::Decide,
    Stage::Send,
    Stage::Receive,
];

/// `publish→wake` … `send→receive`.
pub const INTERVALS: [&str; 4] = [
    "publish→wake (state to the controller)",
    "wake→decide (the policy)",
    "decide→send",
    "send→receive (command to the plant)",
];

impl Row {
    /// Publish to receive, ns.
    pub fn total_ns(&self) -> u64 {
        self.stages[4].saturating_sub(self.stages[0])
    }

    /// Each interval between consecutive stages, ns.
    pub fn intervals_ns(&self) -> [u64; 4] {
        std::array::from_fn(|i| self.stages[i + 1].saturating_sub(self.stages[i]))
    }

    /// The stages are in order: publish ≤ wake ≤ decide ≤ send ≤ receive.
    pub fn is_monotone(&self) -> bool {
        self.stages.windows(2).all(|pair| pair[0] <= pair[1])
    }
}

/// Marked work: a span of one process.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Span {
    /// The process's file (its role).
    pub role: String,
    /// `listing`, `event` or `flush`.
    pub kind: &'static str,
    /// Begin and end, ns.
    pub begin: u64,
    /// End, ns.
    pub end: u64,
}

impl Span {
    fn overlaps(&self, from: u64, to: u64) -> bool {
        self.begin <= to && self.end >= from
    }
}

/// The joined timeline of one run.
#[derive(Debug, Default)]
pub struct Timeline {
    /// Every sample with all five stages, by sequence number.
    pub rows: Vec<Row>,
    /// Every marked span of every process, by begin time.
    pub spans: Vec<Span>,
    /// Stamps a process could not store (its capacity was full).
    pub dropped: u64,
}

/// One file's stamps: stage, sequence, time.
type Stamps = Vec<(Stage, u64, u64)>;

fn parse(path: &Path, text: &str) -> Result<Stamps, ReportError> {
    let mut stamps = Vec::new();
    for (i, line) in text.lines().enumerate().skip(1) {
        let malformed = || ReportError::Malformed {
            path: path.to_path_buf(),
            line: i + 1,
            text: line.to_string(),
        };
        let mut fields = line.split(',');
        let stage = fields
            .next()
            .and_then(Stage::from_name)
            .ok_or_else(malformed)?;
        let sequence = fields
            .next()
            .and_then(|f| f.parse().ok())
            .ok_or_else(malformed)?;
        let t = fields
            .next()
            .and_then(|f| f.parse().ok())
            .ok_or_else(malformed)?;
        stamps.push((stage, sequence, t));
    }
    Ok(stamps)
}

impl Timeline {
    /// Reads every `*.csv` of `dir` (one per process, named by role) and
    /// joins them.
    pub fn read_dir(dir: &Path) -> Result<Self, ReportError> {
        let read_error = |path: &Path| {
            let path = path.to_path_buf();
            move |source| ReportError::Read { path, source }
        };
        let mut files = Vec::new();
        for entry in std::fs::read_dir(dir).map_err(read_error(dir))? {
            let path = entry.map_err(read_error(dir))?.path();
            if path.extension().is_some_and(|e| e == "csv") {
                let text = std::fs::read_to_string(&path).map_err(read_error(&path))?;
                let role = path
                    .file_stem()
                    .map(|s| s.to_string_lossy().into_owned())
                    .unwrap_or_default();
                files.push((role, parse(&path, &text)?));
            }
        }
        files.sort_by(|a, b| a.0.cmp(&b.0));
        Ok(Self::join(&files))
    }

    /// Joins the stamps of several processes (role, stamps).
    pub fn join(files: &[(String, Stamps)]) -> Self {
        let mut by_sequence: HashMap<u64, ([Option<u64>; 5], Option<u64>)> = HashMap::new();
        let mut timeline = Timeline::default();
        for (role, stamps) in files {
            let mut open: HashMap<(Stage, u64), u64> = HashMap::new();
            for &(stage, sequence, t) in stamps {
                if let Some(i) = LOOP_STAGES.iter().position(|s| *s == stage) {
                    // The first stamp of a stage counts (a restarted plant
                    // repeats sequence numbers: its later ones are ignored).
                    by_sequence.entry(sequence).or_default().0[i].get_or_insert(t);
                    continue;
                }
                let (begin, kind) = match stage {
                    Stage::RecorderReceive => {
                        by_sequence.entry(sequence).or_default().1.get_or_insert(t);
                        continue;
                    }
                    Stage::Overflow => {
                        timeline.dropped += sequence;
                        continue;
                    }
                    Stage::ListingBegin | Stage::EventBegin | Stage::FlushBegin => {
                        open.insert((stage, sequence), t);
                        continue;
                    }
                    Stage::ListingEnd => (Stage::ListingBegin, "listing"),
                    Stage::EventEnd => (Stage::EventBegin, "event"),
                    Stage::FlushEnd => (Stage::FlushBegin, "flush"),
                    _ => continue,
                };
                if let Some(begin) = open.remove(&(begin, sequence)) {
                    timeline.spans.push(Span {
                        role: role.clone(),
                        kind,
                        begin,
                        end: t,
                    });
                }
            }
        }
        timeline.rows = by_sequence
            .into_iter()
            .filter_map(|(sequence, (stages, recorder))| {
                let stages = [stages[0]?, stages[1]?, stages[2]?, stages[3]?, stages[4]?];
                Some(Row {
                    sequence,
                    stages,
                    recorder,
                })
            })
            .collect();
        timeline.rows.sort_by_key(|row| row.sequence);
        timeline.spans.sort_by_key(|span| span.begin);
        timeline
    }

    /// The spans overlapping `row` (publish to receive).
    pub fn spans_during(&self, row: &Row) -> impl Iterator<Item = &Span> + '_ {
        let (from, to) = (row.stages[0], row.stages[4]);
        // Spans are sorted by begin; none that begins after `to` overlaps.
        let end = self.spans.partition_point(|span| span.begin <= to);
        self.spans[..end]
            .iter()
            .filter(move |span| span.overlaps(from, to))
    }

    /// The report: per-interval percentiles, the slowest `worst` samples
    /// and where their time went.
    pub fn text(&self, worst: usize) -> String {
        let mut out = String::new();
        let n = self.rows.len();
        let _ = writeln!(
            out,
            "{n} answered samples joined; {} marked spans; {} stamps dropped",
            self.spans.len(),
            self.dropped
        );
        if n == 0 {
            return out;
        }
        let _ = writeln!(out, "| interval | p50 µs | p99 µs | max µs |");
        let _ = writeln!(out, "|---|---|---|---|");
        for (i, name) in INTERVALS.iter().enumerate() {
            let mut values: Vec<u64> = self.rows.iter().map(|r| r.intervals_ns()[i]).collect();
            let _ = writeln!(out, "| {name} | {} |", percentiles_text(&mut values));
        }
        let mut totals: Vec<u64> = self.rows.iter().map(Row::total_ns).collect();
        let _ = writeln!(
            out,
            "| publish→receive (round trip) | {} |",
            percentiles_text(&mut totals)
        );
        let mut recorder: Vec<u64> = self
            .rows
            .iter()
            .filter_map(|r| r.recorder.map(|t| t.saturating_sub(r.stages[0])))
            .collect();
        if !recorder.is_empty() {
            let before_send = self
                .rows
                .iter()
                .filter(|r| r.recorder.is_some_and(|t| t < r.stages[3]))
                .count();
            let _ = writeln!(
                out,
                "| publish→recorder receive | {} |",
                percentiles_text(&mut recorder)
            );
            let _ = writeln!(
                out,
                "the recorder took the sample in before the controller sent its command in {before_send} of {} samples",
                recorder.len()
            );
        }
        let mut slowest: Vec<&Row> = self.rows.iter().collect();
        slowest.sort_by_key(|r| std::cmp::Reverse(r.total_ns()));
        let overlapped = |rows: &[&Row]| {
            rows.iter()
                .filter(|r| self.spans_during(r).next().is_some())
                .count()
        };
        let all: Vec<&Row> = self.rows.iter().collect();
        let top = (n / 100).max(1);
        let _ = writeln!(
            out,
            "marked work overlaps {} of the slowest {top} samples (1 %) and {} of all {n}",
            overlapped(&slowest[..top]),
            overlapped(&all)
        );
        let _ = writeln!(out, "slowest samples:");
        for row in slowest.iter().take(worst) {
            let intervals = row.intervals_ns();
            let (i, most) = intervals
                .iter()
                .enumerate()
                .max_by_key(|(_, v)| **v)
                .map(|(i, v)| (i, *v))
                .unwrap_or((0, 0));
            let during: Vec<String> = self
                .spans_during(row)
                .map(|s| {
                    format!(
                        "{} {} {:.0} µs",
                        s.role,
                        s.kind,
                        s.end.saturating_sub(s.begin) as f64 / 1e3
                    )
                })
                .collect();
            let _ = writeln!(
                out,
                "  k = {}: {:.0} µs, {:.0} µs of it in {}; stages µs {}; during: {}",
                row.sequence,
                row.total_ns() as f64 / 1e3,
                most as f64 / 1e3,
                INTERVALS[i],
                intervals
                    .iter()
                    .map(|v| format!("{:.0}", *v as f64 / 1e3))
                    .collect::<Vec<_>>()
                    .join(" / "),
                if during.is_empty() {
                    "no marked work".to_string()
                } else {
                    during.join(", ")
                }
            );
        }
        out
    }
}

/// `p50 | p99 | max` in µs of nanosecond values (nearest rank).
fn percentiles_text(values: &mut [u64]) -> String {
    values.sort_unstable();
    let at = |q: f64| values[((values.len() - 1) as f64 * q).round() as usize] as f64 / 1e3;
    format!("{:.1} | {:.1} | {:.1}", at(0.5), at(0.99), at(1.0))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn files() -> Vec<(String, Stamps)> {
        let plant = vec![
            (Stage::Publish, 0, 1_000),
            (Stage::Receive, 0, 1_100),
            (Stage::Publish, 1, 6_000),
            (Stage::EventBegin, 1, 6_010),
            (Stage::EventEnd, 1, 6_020),
            (Stage::Receive, 1, 9_000),
            // Never answered: no row.
            (Stage::Publish, 2, 11_000),
        ];
        let controller = vec![
            (Stage::Wake, 0, 1_020),
            (Stage::Decide, 0, 1_050),
            (Stage::Send, 0, 1_060),
            (Stage::ListingBegin, 0, 5_900),
            (Stage::Wake, 1, 6_030),
            (Stage::ListingEnd, 0, 8_000),
            (Stage::Decide, 1, 6_060),
            (Stage::Send, 1, 8_500),
            (Stage::Wake, 2, 11_020),
            (Stage::Overflow, 3, 12_000),
        ];
        vec![("plant".into(), plant), ("controller".into(), controller)]
    }

    #[test]
    fn rows_join_by_sequence_and_spans_pair_up() {
        let timeline = Timeline::join(&files());
        assert_eq!(timeline.rows.len(), 2);
        assert_eq!(timeline.rows[1].stages, [6_000, 6_030, 6_060, 8_500, 9_000]);
        assert!(timeline.rows.iter().all(Row::is_monotone));
        assert_eq!(timeline.dropped, 3);
        let kinds: Vec<_> = timeline.spans.iter().map(|s| s.kind).collect();
        assert_eq!(kinds, ["listing", "event"]);
        // The listing overlaps sample 1, nothing overlaps sample 0.
        assert_eq!(timeline.spans_during(&timeline.rows[0]).count(), 0);
        assert_eq!(timeline.spans_during(&timeline.rows[1]).count(), 2);
        let text = timeline.text(5);
        assert!(text.contains("k = 1: 3 µs"), "{text}");
        assert!(text.contains("decide→send"), "{text}");
        assert!(text.contains("controller listing 2 µs"), "{text}");
    }

    #[test]
    fn a_malformed_line_is_named() {
        let error = parse(
            Path::new("p.csv"),
            "stage,sequence,monotonic_ns\npublish,x,1\n",
        )
        .unwrap_err()
        .to_string();
        assert!(
            error.contains("line 2") && error.contains("publish,x,1"),
            "{error}"
        );
    }
}
