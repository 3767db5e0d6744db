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

use super::settings::MAX_TAIL_BLOCKS;
use shared::model::State;

/// Entries in the table (a power of two).
const ENTRIES: usize = 2048;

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
    /// The value for this budget (`+∞` if `≥ budget`), and the worst
    /// signal's block levels when finite.
    Value(f64, [u8; MAX_TAIL_BLOCKS]),
    /// Not known for this budget.
    Miss,
}

/// The table.
#[derive(Debug, Clone)]
pub(crate) struct LeafCache<const N: usize> {
    entries: Vec<Entry<N>>,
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
    (hash >> (64 - ENTRIES.trailing_zeros())) as usize
}

impl<const N: usize> LeafCache<N> {
    /// An empty table.
    pub fn new() -> Self {
        let empty = Entry {
            epoch: 0,
            key: [0; N],
            value: 0.0,
            exact: false,
            blocks: [0; MAX_TAIL_BLOCKS],
        };
        Self {
            entries: vec![empty; ENTRIES],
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
        let entry = &self.entries[slot_of(&key)];
        if entry.epoch != self.epoch || entry.key != key {
            return Cached::Miss;
        }
        if entry.exact {
            let value = if entry.value < budget {
                entry.value
            } else {
                f64::INFINITY
            };
            Cached::Value(value, entry.blocks)
        } else if budget <= entry.value {
            Cached::Value(f64::INFINITY, entry.blocks)
        } else {
            Cached::Miss
        }
    }

    /// Stores the result of evaluating leaf `x` under `budget`.
    pub fn store(&mut self, x: &State<N>, budget: f64, value: f64, blocks: &[u8; MAX_TAIL_BLOCKS]) {
        let key = key_of(x);
        let exact = value.is_finite();
        self.entries[slot_of(&key)] = Entry {
            epoch: self.epoch,
            key,
            value: if exact { value } else { budget },
            exact,
            blocks: *blocks,
        };
    }

    /// Capacity (for the allocation test).
    pub fn capacity(&self) -> usize {
        self.entries.capacity()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn answers_equal_what_a_fresh_evaluation_under_the_budget_would_return() {
        let mut cache = LeafCache::<3>::new();
        cache.begin_solve();
        let (a, b) = (
            State::<3>::from([0.1, 0.2, 0.3]),
            State::<3>::from([0.1, 0.2, -0.3]),
        );
        let blocks = [1, 0, 0, 0, 0, 0];
        cache.store(&a, 5.0, 2.0, &blocks); // exact value 2
        cache.store(&b, 3.0, f64::INFINITY, &blocks); // cut at 3: value ≥ 3
        let value = |c: &LeafCache<3>, x: &State<3>, budget: f64| match c.lookup(x, budget) {
            Cached::Value(v, _) => Some(v),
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
}
