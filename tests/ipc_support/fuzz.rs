//! Helpers of the fuzz-style tests: a small seeded generator (no extra
//! dependency), the seed and case count from the environment, a guard that
//! prints the seed when a test fails, and event collection.

use shared::contract::ports::Receiver;
use shared::contract::Event;
use shared::rng::SplitMix64;
use std::collections::BTreeMap;
use std::time::Duration;

/// `shared::rng::SplitMix64` with the draws the test cases need.
#[derive(Debug, Clone)]
pub struct Rng(SplitMix64);

impl Rng {
    /// A generator for `seed`.
    pub fn new(seed: u64) -> Self {
        Self(SplitMix64::new(seed))
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0.next_u64()
    }

    /// Uniform in `0..n` (`n > 0`).
    pub fn below(&mut self, n: u64) -> u64 {
        self.next_u64() % n
    }

    /// Uniform in `[lo, hi)`.
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.0.next_unit()
    }

    /// One element of `items`.
    pub fn pick<T: Copy>(&mut self, items: &[T]) -> T {
        items[self.below(items.len() as u64) as usize]
    }

    /// `true` with probability `p`.
    pub fn chance(&mut self, p: f64) -> bool {
        self.uniform(0.0, 1.0) < p
    }
}

/// Values no plant or controller should ever send.
pub const NON_FINITE: [f64; 3] = [f64::NAN, f64::INFINITY, f64::NEG_INFINITY];

/// The seed (`FUZZ_SEED`, default 1) and case count (`FUZZ_CASES`, else
/// `default_cases`) of a fuzz test. Panics naming the variable on a bad value.
pub fn fuzz_settings(default_cases: usize) -> (u64, usize) {
    let read = |name: &str| std::env::var(name).ok().filter(|v| !v.is_empty());
    let seed = read("FUZZ_SEED").map_or(1, |v| {
        v.parse()
            .unwrap_or_else(|_| panic!("FUZZ_SEED '{v}' is not a u64"))
    });
    let cases = read("FUZZ_CASES").map_or(default_cases, |v| {
        v.parse()
            .unwrap_or_else(|_| panic!("FUZZ_CASES '{v}' is not a count"))
    });
    (seed, cases)
}

/// Prints the seed and how to re-run when the test panics (dropped during
/// unwinding).
pub struct SeedReport {
    /// The test's name.
    pub test: &'static str,
    /// Its seed.
    pub seed: u64,
    /// Its case count.
    pub cases: usize,
}

impl Drop for SeedReport {
    fn drop(&mut self) {
        if std::thread::panicking() {
            eprintln!(
                "{} failed with FUZZ_SEED={} FUZZ_CASES={}; re-run: \
                 FUZZ_SEED={} FUZZ_CASES={} cargo test --release --test {} -- --nocapture",
                self.test, self.seed, self.cases, self.seed, self.cases, self.test
            );
        }
    }
}

/// The next `count` events that `keep` accepts (others are dropped);
/// panics if one does not arrive within `timeout`.
pub fn collect_events(
    events: &Receiver<Event>,
    count: usize,
    keep: impl Fn(&Event) -> bool,
    timeout: Duration,
) -> Vec<Event> {
    let mut out = Vec::with_capacity(count);
    while out.len() < count {
        let event = super::next(events, timeout)
            .unwrap_or_else(|| panic!("only {} of {count} events arrived", out.len()));
        if keep(&event) {
            out.push(event);
        }
    }
    out
}

/// The next `count` values of `receiver`; panics if one does not arrive
/// within `timeout`.
pub fn collect<T: std::fmt::Debug + shared::contract::ports::ZeroCopySend + Copy + 'static>(
    receiver: &Receiver<T>,
    count: usize,
    timeout: Duration,
) -> Vec<T> {
    (0..count)
        .map(|i| {
            super::next(receiver, timeout).unwrap_or_else(|| {
                panic!("only {i} of {count} values arrived on {}", receiver.name())
            })
        })
        .collect()
}

/// Counts per name, for the summary a fuzz test prints.
#[derive(Debug, Default)]
pub struct Tally(BTreeMap<&'static str, usize>);

impl Tally {
    /// Counts one `name`.
    pub fn add(&mut self, name: &'static str) {
        *self.0.entry(name).or_default() += 1;
    }

    /// How often `name` was counted.
    pub fn get(&self, name: &str) -> usize {
        self.0.get(name).copied().unwrap_or(0)
    }
}

impl std::fmt::Display for Tally {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let parts: Vec<String> = self.0.iter().map(|(k, v)| format!("{k} {v}")).collect();
        write!(f, "{}", parts.join(", "))
    }
}

/// A child process killed (SIGKILL) when dropped while still running, so a
/// failing test never leaves its peer process behind.
pub struct KillOnDrop(pub std::process::Child);

impl Drop for KillOnDrop {
    fn drop(&mut self) {
        if let Ok(None) = self.0.try_wait() {
            let _ = self.0.kill();
            let _ = self.0.wait();
        }
    }
}

impl std::ops::Deref for KillOnDrop {
    type Target = std::process::Child;
    fn deref(&self) -> &Self::Target {
        &self.0
    }
}

impl std::ops::DerefMut for KillOnDrop {
    fn deref_mut(&mut self) -> &mut Self::Target {
        &mut self.0
    }
}
