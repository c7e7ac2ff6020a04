//! The layout term of two leaves as parts of one object, computed once per pair.
//!
//! An over-segmented object's parts are single leaves under a rule of one right-hand
//! position (`keyboard → keyboard_part`), and the search scores the same two keys of a
//! keyboard again in every way it joins two sets of keys: on a study corner of 615
//! meshes, 55 of the DP's 80 million pair evaluations between two partial states were
//! under the keyboard and bookshelf labels, for a few hundred thousand distinct pairs. A
//! dense table per such label, indexed by the two leaves, holds each pair's value the
//! first time it is computed, so the sums are the same, bit for bit, as without it.
//!
//! The tables are filled by the DP's threads at once: each entry is an atomic holding the
//! value's bits, NaN until computed; two threads computing one entry store the same bits.

use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
use std::sync::OnceLock;

use crate::grammar::{Grammar, LabelId};
use crate::mesh::Aabb;

/// Bytes the tables of one scene may hold together; labels past it are computed directly.
pub const PART_PAIRS_BUDGET: usize = 256 << 20;

/// Bits of a NaN that no computed value has: an entry of a table filled on first use
/// ([`remembered`]) that is not computed yet.
pub(super) const NOT_YET: u64 = u64::MAX;

/// The value `entry` holds, computed and stored the first time: a table that threads
/// fill at once, where two threads computing one entry store the same bits.
pub(super) fn remembered(entry: &AtomicU64, compute: impl FnOnce() -> f64) -> f64 {
    match entry.load(Ordering::Relaxed) {
        NOT_YET => {
            let value = compute();
            entry.store(value.to_bits(), Ordering::Relaxed);
            value
        }
        bits => f64::from_bits(bits),
    }
}

/// Memoised `log_pairs_both` of leaf pairs under the labels of one right-hand position.
pub struct PartPairs<'a> {
    g: &'a Grammar,
    boxes: &'a [Aabb],
    /// Per label: its table, once a pair under it is asked for (labels of other rules
    /// never get one).
    tables: Vec<OnceLock<Option<Box<[AtomicU64]>>>>,
    /// Whether the label's rule has one right-hand position.
    single: Vec<bool>,
    bytes: AtomicUsize,
    budget: usize,
}

impl<'a> PartPairs<'a> {
    /// Tables over the leaves with these boxes (leaf `i` is `boxes[i]`), within `budget`
    /// bytes.
    pub fn new(g: &'a Grammar, boxes: &'a [Aabb], budget: usize) -> PartPairs<'a> {
        let single = (0..g.labels.len()).map(|l| g.rules[l].as_ref().is_some_and(|r| r.rhs.len() == 1)).collect();
        PartPairs {
            g,
            boxes,
            tables: (0..g.labels.len()).map(|_| OnceLock::new()).collect(),
            single,
            bytes: AtomicUsize::new(0),
            budget,
        }
    }

    /// Whether pairs of leaves under `parent` are memoised (when the budget allows).
    pub fn covers(&self, parent: LabelId) -> bool {
        self.single[parent]
    }

    /// `log_pairs_both(parent, 0, 0, boxes[a], boxes[b])` for leaves `a` and `b` under
    /// a label that [`PartPairs::covers`].
    pub fn get(&self, parent: LabelId, a: usize, b: usize) -> f64 {
        let n = self.boxes.len();
        let compute = || self.g.log_pairs_both(parent, 0, 0, &self.boxes[a], &self.boxes[b]);
        let table = self.tables[parent].get_or_init(|| {
            let bytes = n * n * std::mem::size_of::<AtomicU64>();
            let fits = self
                .bytes
                .fetch_update(Ordering::Relaxed, Ordering::Relaxed, |held| (held + bytes <= self.budget).then_some(held + bytes));
            fits.is_ok().then(|| (0..n * n).map(|_| AtomicU64::new(NOT_YET)).collect())
        });
        match table {
            Some(table) => remembered(&table[a * n + b], compute),
            None => compute(),
        }
    }

    /// How many leaves the tables cover.
    pub fn leaves(&self) -> usize {
        self.boxes.len()
    }

    /// Bytes the tables hold.
    pub fn bytes(&self) -> usize {
        self.bytes.load(Ordering::Relaxed)
    }
}
