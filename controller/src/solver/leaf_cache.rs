//! Leaf values shared within one solve.
//!
//! The same leaf state (the state at the start of the tail) is evaluated
//! several times per solve: by `Λ = 0`, the warm start, the stage searches
//! (`Q(n, c)` for every node and control), the full-information lower bound
//! (whose subtrees that follow the incumbent's controls are exactly the
//! upper bound's leaves) and the recording pass. A leaf's value depends on
//! its state only, so it is kept here, keyed by the state's bits, in a
//! direct-mapped table allocated once (a collision simply overwrites).
//!
//! Budgets make an entry one of two kinds: an **exact** value (it was below
//! the budget it was computed with), valid for any budget; or a **lower
//! bound** (the evaluation was cut at budget `b`, so the value is `≥ b`),
//! which answers "`+∞`" for any budget `≤ b` and is recomputed otherwise.
//! Either way the answer equals what a fresh evaluation would return.
//! Entries carry the solve's epoch, so starting a solve clears nothing.
//!
//! With the strong adversary's local search the worst signal is not a
//! function of the block levels, so an exact entry also keeps the whole
//! signal (one level per tail interval, in a side table sized once). The
//! local search's result is a function of the leaf state too: it is a
//! fixed sequence of comparisons between trial values, and a budget only
//! turns the run into "`+∞`" as soon as one trial reaches it — the final
//! value is the largest trial value, so the run is cut iff the value is
//! `≥ budget` (docs/solver.md §4).
//!
//! The table is 2-way set-associative (a new entry pushes the set's older
//! one into the second way), so that a batch of leaves prefetched by the
//! parallel pool ([`super::pool`]) rarely evicts itself.

use super::settings::MAX_TAIL_BLOCKS;
use shared::model::State;

/// Entries in the table (a power of two): 2048 sets of 2 ways.
const ENTRIES: usize = 4096;

/// One cached leaf.
#[derive(Debug, Clone, Copy)]
struct Entry<const N: usize> {
    epoch: u32,
    key: [u64; N],
    /// The exact value, or the budget at which the evaluation was cut.
    value: f64,
    exact: bool,
    /// The worst tail signal's block levels (exact entries).
    blocks: [u8; MAX_TAIL_BLOCKS],
}

/// What a lookup found.
pub(crate) enum Cached {
    /// The value for this budget (`+∞` if `≥ budget`), the worst
    /// signal's block levels when finite, and the entry's index (for
    /// [`LeafCache::signal`]).
    Value(f64, [u8; MAX_TAIL_BLOCKS], usize),
    /// Not known for this budget.
    Miss,
}

/// The table.
#[derive(Debug, Clone)]
pub(crate) struct LeafCache<const N: usize> {
    entries: Vec<Entry<N>>,
    /// `signal_len` levels per entry (empty without the local search).
    signals: Vec<u8>,
    signal_len: usize,
    epoch: u32,
}

fn key_of<const N: usize>(x: &State<N>) -> [u64; N] {
    std::array::from_fn(|i| x[i].to_bits())
}

fn slot_of<const N: usize>(key: &[u64; N]) -> usize {
    // Per component: fold in, then murmur3's 64-bit finaliser, so that a
    // difference in any bit reaches the top bits the slot is taken from.
    let mut hash = 0x9e37_79b9_7f4a_7c15u64;
    for &k in key {
        hash ^= k;
        hash ^= hash >> 33;
        hash = hash.wrapping_mul(0xff51_afd7_ed55_8ccd);
        hash ^= hash >> 33;
        hash = hash.wrapping_mul(0xc4ce_b9fe_1a85_ec53);
        hash ^= hash >> 33;
    }
    // The set's first way; the set has 2 ways.
    ((hash >> (64 - (ENTRIES / 2).trailing_zeros())) as usize) * 2
}

impl<const N: usize> LeafCache<N> {
    /// An empty table whose exact entries keep a worst signal of
    /// `signal_len` levels (0: only the block levels).
    pub fn new(signal_len: usize) -> Self {
        let empty = Entry {
            epoch: 0,
            key: [0; N],
            value: 0.0,
            exact: false,
            blocks: [0; MAX_TAIL_BLOCKS],
        };
        Self {
            entries: vec![empty; ENTRIES],
            signals: vec![0; ENTRIES * signal_len],
            signal_len,
            epoch: 0,
        }
    }

    /// Forgets every entry (a new solve).
    pub fn begin_solve(&mut self) {
        self.epoch = self.epoch.wrapping_add(1);
        if self.epoch == 0 {
            self.entries.iter_mut().for_each(|e| e.epoch = 0);
            self.epoch = 1;
        }
    }

    /// The value of leaf `x` under `budget`, if known.
    pub fn lookup(&self, x: &State<N>, budget: f64) -> Cached {
        let key = key_of(x);
        let set = slot_of(&key);
        let Some(index) = (set..set + 2)
            .find(|&i| self.entries[i].epoch == self.epoch && self.entries[i].key == key)
        else {
            return Cached::Miss;
        };
        let entry = &self.entries[index];
        if entry.exact {
            let value = if entry.value < budget {
                entry.value
            } else {
                f64::INFINITY
            };
            Cached::Value(value, entry.blocks, index)
        } else if budget <= entry.value {
            Cached::Value(f64::INFINITY, entry.blocks, index)
        } else {
            Cached::Miss
        }
    }

    /// The worst signal kept with entry `index` (exact entries; empty
    /// without the local search).
    pub fn signal(&self, index: usize) -> &[u8] {
        &self.signals[index * self.signal_len..(index + 1) * self.signal_len]
    }

    /// Stores the result of evaluating leaf `x` under `budget`; `signal`:
    /// the worst signal (its first `signal_len` levels are kept).
    pub fn store(
        &mut self,
        x: &State<N>,
        budget: f64,
        value: f64,
        blocks: &[u8; MAX_TAIL_BLOCKS],
        signal: &[u8],
    ) {
        let key = key_of(x);
        let set = slot_of(&key);
        let current = |e: &Entry<N>| e.epoch == self.epoch;
        // The way holding this key, else a free way, else the older way
        // gives way: the first moves to the second.
        let index = if let Some(i) =
            (set..set + 2).find(|&i| current(&self.entries[i]) && self.entries[i].key == key)
        {
            i
        } else if !current(&self.entries[set]) {
            set
        } else if !current(&self.entries[set + 1]) {
            set + 1
        } else {
            self.entries[set + 1] = self.entries[set];
            let n = self.signal_len;
            self.signals
                .copy_within(set * n..(set + 1) * n, (set + 1) * n);
            set
        };
        let exact = value.is_finite();
        self.entries[index] = Entry {
            epoch: self.epoch,
            key,
            value: if exact { value } else { budget },
            exact,
            blocks: *blocks,
        };
        if exact {
            let n = self.signal_len;
            self.signals[index * n..(index + 1) * n].copy_from_slice(&signal[..n]);
        }
    }

    /// Capacity (for the allocation test).
    pub fn capacity(&self) -> usize {
        self.entries.capacity() + self.signals.capacity()
    }
}

/// Leaves evaluated by a pool worker, to be stored into the solver's cache
/// ([`super::pool`]): state, budget, answer, block levels, and the worst
/// signals in a side buffer. Sized once; entries beyond the capacity are
/// dropped (the sequential code then evaluates those leaves itself).
#[derive(Debug, Clone)]
pub(crate) struct LeafLog<const N: usize> {
    entries: Vec<(State<N>, f64, f64, [u8; MAX_TAIL_BLOCKS])>,
    signals: Vec<u8>,
    signal_len: usize,
}

impl<const N: usize> LeafLog<N> {
    /// Room for `capacity` leaves with signals of `signal_len` levels.
    pub fn new(capacity: usize, signal_len: usize) -> Self {
        Self {
            entries: Vec::with_capacity(capacity),
            signals: Vec::with_capacity(capacity * signal_len),
            signal_len,
        }
    }

    /// Forgets every entry.
    pub fn clear(&mut self) {
        self.entries.clear();
        self.signals.clear();
    }

    /// Entries so far.
    pub fn len(&self) -> usize {
        self.entries.len()
    }

    /// Logs one answer of the leaf `x` under `budget`.
    pub fn push(
        &mut self,
        x: &State<N>,
        budget: f64,
        value: f64,
        blocks: &[u8; MAX_TAIL_BLOCKS],
        signal: &[u8],
    ) {
        if self.entries.len() < self.entries.capacity() {
            self.entries.push((*x, budget, value, *blocks));
            self.signals.extend_from_slice(&signal[..self.signal_len]);
        }
    }

    /// Stores entry `i` into `cache`.
    pub fn store_into(&self, i: usize, cache: &mut LeafCache<N>) {
        let (x, budget, value, blocks) = &self.entries[i];
        let n = self.signal_len;
        cache.store(
            x,
            *budget,
            *value,
            blocks,
            &self.signals[i * n..(i + 1) * n],
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn answers_equal_what_a_fresh_evaluation_under_the_budget_would_return() {
        let mut cache = LeafCache::<3>::new(0);
        cache.begin_solve();
        let (a, b) = (
            State::<3>::from([0.1, 0.2, 0.3]),
            State::<3>::from([0.1, 0.2, -0.3]),
        );
        let blocks = [1, 0, 0, 0, 0, 0];
        cache.store(&a, 5.0, 2.0, &blocks, &[]); // exact value 2
        cache.store(&b, 3.0, f64::INFINITY, &blocks, &[]); // cut at 3: value ≥ 3
        let value = |c: &LeafCache<3>, x: &State<3>, budget: f64| match c.lookup(x, budget) {
            Cached::Value(v, ..) => Some(v),
            Cached::Miss => None,
        };
        assert_eq!(value(&cache, &a, 10.0), Some(2.0));
        assert_eq!(value(&cache, &a, 2.0), Some(f64::INFINITY));
        assert_eq!(value(&cache, &b, 3.0), Some(f64::INFINITY));
        assert_eq!(value(&cache, &b, 1.0), Some(f64::INFINITY));
        assert_eq!(
            value(&cache, &b, 3.5),
            None,
            "a larger budget needs a new evaluation"
        );
        // The key is the state's bits: the next float is another leaf.
        let next = State::<3>::from([0.1, 0.2, f64::from_bits(0.3f64.to_bits() + 1)]);
        assert_eq!(value(&cache, &next, 10.0), None);
        cache.begin_solve();
        assert_eq!(value(&cache, &a, 10.0), None, "a new solve forgets");
    }

    #[test]
    fn exact_entries_keep_the_whole_signal_and_a_log_replays_into_the_cache() {
        let mut cache = LeafCache::<3>::new(4);
        cache.begin_solve();
        let x = State::<3>::from([0.5, -0.1, 1.0]);
        let blocks = [0; MAX_TAIL_BLOCKS];
        let mut log = LeafLog::<3>::new(8, 4);
        log.push(&x, 7.0, 3.5, &blocks, &[4, 3, 2, 1, 9]);
        log.push(
            &State::<3>::from([0.0, 0.0, 2.0]),
            1.0,
            f64::INFINITY,
            &blocks,
            &[0; 4],
        );
        assert_eq!(log.len(), 2);
        for i in 0..log.len() {
            log.store_into(i, &mut cache);
        }
        let Cached::Value(value, _, index) = cache.lookup(&x, 10.0) else {
            panic!("the logged exact leaf is cached");
        };
        assert_eq!(value, 3.5);
        assert_eq!(cache.signal(index), &[4, 3, 2, 1]);
        assert!(matches!(
            cache.lookup(&State::<3>::from([0.0, 0.0, 2.0]), 0.5),
            Cached::Value(v, ..) if v == f64::INFINITY
        ));
        // Many more leaves than one set holds: the newest two of a set stay.
        for k in 0..10_000u64 {
            let y = State::<3>::from([k as f64, 0.0, 0.0]);
            cache.store(&y, 9.0, 1.0, &blocks, &[1, 1, 1, 1]);
            assert!(matches!(cache.lookup(&y, 9.0), Cached::Value(v, ..) if v == 1.0));
        }
    }
}
