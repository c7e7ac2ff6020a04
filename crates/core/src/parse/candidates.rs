//! Candidate groups (paper Sec. 5.2.1), with the two-way partitions the DP combines.
//!
//! The paper grows subsets one cardinality at a time and keeps "the c most compact new
//! subsets", compactness being the cost of a minimum spanning tree over box-to-box
//! distances, and bounds the total at O(c·n²). We read that as a beam of width `c` per
//! seed leaf: from every leaf, the `c` most compact sets of each size that contain it,
//! each grown from a set of the size below by one of its `extensions` nearest leaves.
//! Growing by the nearest leaf is Prim's algorithm, so a set's score is the cost of the
//! spanning tree it was grown along (the MST cost when grown in nearest-first order).
//!
//! Every candidate of size k > 1 records the partitions (y, z) into two smaller
//! candidates that the DP may combine: (parent, {leaf}) from its growth, and, for each
//! partition (a, b) of the parent, (a ∪ {leaf}, b) and (a, b ∪ {leaf}) when those are
//! candidates too. See docs/algorithm.md for the choice and its measured effect.

use rayon::prelude::*;
use rustc_hash::FxHashMap as HashMap;

use crate::mesh::Aabb;

use super::objects::Merge;

/// Candidate generation settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CandidateOptions {
    /// Beam width per seed leaf and size (paper: c = 5).
    pub beam: usize,
    /// Nearest outside leaves tried when growing a set.
    pub extensions: usize,
    /// Most partitions kept per candidate.
    pub max_partitions: usize,
    /// Weight of the centre distance added to the box distance, to break the many ties
    /// between touching boxes (distance 0) in favour of tight arrangements.
    pub centre_tiebreak: f64,
    /// Weight of the growth of the set's bounding-box diagonal in a growth step's cost.
    /// Parts of one object touch their neighbours as much as each other; what sets them
    /// apart is that they lie inside the object's box (docs/algorithm.md).
    pub box_growth_weight: f64,
    /// Sets up to this size get a beam `small_set_widening` times wider.
    pub small_set_size: usize,
    /// How much wider the beam is for small sets.
    pub small_set_widening: usize,
    /// Stop when the candidates would hold more than this many bytes.
    pub max_bytes: Option<usize>,
}

impl CandidateOptions {
    /// Beam width for sets of `size` leaves: wider for object-sized sets, where the parts
    /// of an over-segmented object compete with the objects standing on or in it.
    pub fn beam_at(&self, size: usize) -> usize {
        if size <= self.small_set_size {
            self.beam * self.small_set_widening
        } else {
            self.beam
        }
    }
}

impl Default for CandidateOptions {
    fn default() -> Self {
        CandidateOptions {
            beam: 5,
            extensions: 3,
            max_partitions: 48,
            centre_tiebreak: 0.01,
            box_growth_weight: 0.0,
            small_set_size: 12,
            small_set_widening: 4,
            max_bytes: None,
        }
    }
}

/// Index of a candidate.
pub type CandId = u32;

/// The candidate groups of one scene: the leaves, the object proposals, then the sets the
/// beams grow, by increasing size ([`Candidates::by_size`] lists them by size).
#[derive(Debug, Clone)]
pub struct Candidates {
    words: usize,
    bits: Vec<u64>,
    /// Each candidate's leaves, ascending.
    pub leaves: Vec<Vec<u32>>,
    /// Each candidate's two-way partitions into smaller candidates.
    pub partitions: Vec<Vec<(CandId, CandId)>>,
    /// Candidate ids of each size: `by_size[k]` holds the candidates of k leaves.
    pub by_size: Vec<Vec<CandId>>,
    index: HashMap<Vec<u64>, CandId>,
    bytes: usize,
}

/// The candidate generator stopped at its memory ceiling.
#[derive(Debug, Clone, PartialEq)]
pub struct OverBudget {
    /// Bytes held when it stopped.
    pub bytes: usize,
    /// Size of the sets being grown then.
    pub size: usize,
}

impl Candidates {
    /// Number of candidates.
    pub fn len(&self) -> usize {
        self.leaves.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.leaves.is_empty()
    }

    /// The candidate with exactly these leaves, if proposed.
    pub fn find(&self, leaves: &[usize]) -> Option<CandId> {
        let mut key = vec![0u64; self.words];
        for &l in leaves {
            key[l / 64] |= 1 << (l % 64);
        }
        self.index.get(&key).copied()
    }

    fn set(&self, c: CandId) -> &[u64] {
        &self.bits[c as usize * self.words..(c as usize + 1) * self.words]
    }

    fn insert(&mut self, set: Vec<u64>) -> (CandId, bool) {
        if let Some(&id) = self.index.get(&set) {
            return (id, false);
        }
        let id = self.leaves.len() as CandId;
        let leaves = bits_to_leaves(&set);
        let size = leaves.len();
        if self.by_size.len() <= size {
            self.by_size.resize(size + 1, Vec::new());
        }
        self.by_size[size].push(id);
        self.bits.extend_from_slice(&set);
        self.leaves.push(leaves);
        self.partitions.push(Vec::new());
        self.index.insert(set, id);
        self.bytes += CANDIDATE_OVERHEAD + self.words * 16 + size * 4;
        (id, true)
    }

    fn add_partition(&mut self, x: CandId, a: CandId, b: CandId, cap: usize) {
        let p = if a < b { (a, b) } else { (b, a) };
        let list = &mut self.partitions[x as usize];
        if list.len() < cap && !list.contains(&p) {
            list.push(p);
            self.bytes += std::mem::size_of::<(CandId, CandId)>();
        }
    }

    /// Total partitions recorded.
    pub fn partition_count(&self) -> usize {
        self.partitions.iter().map(Vec::len).sum()
    }

    /// Bytes held: the sets (bit set, index key, leaf list) and partitions, and what the
    /// DP keeps per candidate beside them (its box and shape descriptor).
    pub fn bytes(&self) -> usize {
        self.bytes
    }
}

/// Fixed bytes per candidate: vector headers, the index entry, the box and shape
/// descriptor the DP computes for it.
const CANDIDATE_OVERHEAD: usize = 4 * 24 + 16 + 48 + crate::descriptor::SHAPE_DIMS * 8;

fn bits_to_leaves(set: &[u64]) -> Vec<u32> {
    let mut out = Vec::new();
    for (w, &word) in set.iter().enumerate() {
        let mut x = word;
        while x != 0 {
            out.push((w * 64) as u32 + x.trailing_zeros());
            x &= x - 1;
        }
    }
    out
}

fn has(set: &[u64], l: usize) -> bool {
    set[l / 64] & (1 << (l % 64)) != 0
}

fn with(set: &[u64], l: usize) -> Vec<u64> {
    let mut s = set.to_vec();
    s[l / 64] |= 1 << (l % 64);
    s
}

/// A set proposed for a seed's beam: `parent` plus `leaf`.
struct Proposal {
    cost: f64,
    set: Vec<u64>,
    parent: CandId,
    leaf: usize,
}

/// One set in a seed's beam, with the cost of the spanning tree it was grown along.
struct BeamEntry {
    cand: CandId,
    cost: f64,
}

/// What growing a set needs, the same whichever seed's beam holds it and however it was
/// grown: so it is kept once per set, not once per beam entry (at a few hundred leaves
/// the beams of most seeds hold the same large sets).
struct Frontier {
    aabb: Aabb,
    /// Distance from the set to every leaf (min over members).
    dist_to: Vec<f32>,
}

impl Frontier {
    /// The frontier of `parent ∪ {v}`.
    fn grown(&self, v: usize, boxes: &[Aabb], row: &[f32]) -> Frontier {
        Frontier { aabb: self.aabb.union(&boxes[v]), dist_to: self.dist_to.iter().zip(row).map(|(a, b)| a.min(*b)).collect() }
    }

    /// The `k` outside leaves whose addition costs least, with their step costs: a step is
    /// the distance to the set plus the weighted growth of its box's diagonal. In the
    /// order `select_nth_unstable_by` leaves them, which is deterministic.
    fn extensions(&self, set: &[u64], boxes: &[Aabb], options: &CandidateOptions) -> Vec<(f32, usize)> {
        let diagonal = self.aabb.diagonal();
        let step = |v: usize| {
            let growth = self.aabb.union(&boxes[v]).diagonal() - diagonal;
            self.dist_to[v] + (options.box_growth_weight * growth) as f32
        };
        let mut outside: Vec<(f32, usize)> = (0..boxes.len()).filter(|&v| !has(set, v)).map(|v| (step(v), v)).collect();
        let k = options.extensions.min(outside.len());
        if k == 0 {
            return Vec::new();
        }
        outside.select_nth_unstable_by(k - 1, |a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        outside.truncate(k);
        outside
    }
}

/// Proposes the candidate groups of a scene from its leaves' boxes and the object
/// proposals `objects` (`objects.rs`), or stops as soon as they would hold more than
/// `options.max_bytes`. Each object proposal is a candidate, with its merge as a
/// partition, and seeds a beam of its own (when `seeds`): the sets grown from a whole
/// keyboard are the ones its group needs (docs/algorithm.md, "Objects from parts").
pub fn propose(boxes: &[Aabb], objects: &[Merge], options: &CandidateOptions) -> Result<Candidates, OverBudget> {
    let n = boxes.len();
    let words = n.div_ceil(64).max(1);
    // The distance matrix and the frontiers of the first size come first: check them
    // before allocating.
    let seeds = objects.iter().filter(|m| m.seeds).count();
    let fixed = n * n * 4 + (n + seeds) * n * 4;
    if options.max_bytes.is_some_and(|max| fixed > max) {
        return Err(OverBudget { bytes: fixed, size: 1 });
    }
    let distance: Vec<f32> = (0..n * n)
        .into_par_iter()
        .map(|ij| {
            let (i, j) = (ij / n, ij % n);
            let (a, b) = (&boxes[i], &boxes[j]);
            let centre = ((a.min + a.max) * 0.5).distance((b.min + b.max) * 0.5);
            (a.distance(b) + options.centre_tiebreak * centre) as f32
        })
        .collect();
    let mut c = Candidates {
        words,
        bits: Vec::new(),
        leaves: Vec::new(),
        partitions: Vec::new(),
        by_size: vec![Vec::new()],
        index: HashMap::default(),
        bytes: fixed,
    };
    // The frontiers of the sets the beams hold now, by candidate.
    let mut frontiers: HashMap<CandId, Frontier> = HashMap::default();
    let mut beams: Vec<Vec<BeamEntry>> = (0..n)
        .map(|s| {
            let (id, _) = c.insert(with(&vec![0; words], s));
            frontiers.insert(id, Frontier { aabb: boxes[s], dist_to: distance[s * n..(s + 1) * n].to_vec() });
            vec![BeamEntry { cand: id, cost: 0.0 }]
        })
        .collect();
    // Object proposals, and the beams they seed by size.
    let mut seeded: Vec<Vec<BeamEntry>> = (0..=n).map(|_| Vec::new()).collect();
    let mut seed_frontiers: Vec<HashMap<CandId, Frontier>> = (0..=n).map(|_| HashMap::default()).collect();
    let mut ids: Vec<CandId> = (0..n as CandId).collect();
    let mut seeding = std::collections::HashSet::new();
    for m in objects {
        let (a, b) = (ids[m.a as usize], ids[m.b as usize]);
        let set: Vec<u64> = c.set(a).iter().zip(c.set(b)).map(|(x, y)| x | y).collect();
        let (id, _) = c.insert(set);
        c.add_partition(id, a, b, options.max_partitions);
        ids.push(id);
        if m.seeds && seeding.insert(id) {
            let leaves = &c.leaves[id as usize];
            let aabb = leaves.iter().fold(Aabb::EMPTY, |acc, &l| acc.union(&boxes[l as usize]));
            let dist_to =
                (0..n).map(|v| leaves.iter().map(|&l| distance[l as usize * n + v]).fold(f32::INFINITY, f32::min)).collect();
            seeded[leaves.len()].push(BeamEntry { cand: id, cost: 0.0 });
            seed_frontiers[leaves.len()].insert(id, Frontier { aabb, dist_to });
        }
    }
    for size in 2..=n {
        beams.extend(std::mem::take(&mut seeded[size - 1]).into_iter().map(|entry| vec![entry]));
        for (id, frontier) in std::mem::take(&mut seed_frontiers[size - 1]) {
            frontiers.entry(id).or_insert(frontier);
        }
        // Each set's cheapest extensions, once per set.
        let mut held: Vec<CandId> = beams.iter().flatten().map(|e| e.cand).collect();
        held.sort_unstable();
        held.dedup();
        let extensions: HashMap<CandId, Vec<(f32, usize)>> =
            held.par_iter().map(|&id| (id, frontiers[&id].extensions(c.set(id), boxes, options))).collect();
        let grown: Vec<Vec<Proposal>> = beams
            .par_iter()
            .map(|beam| {
                let mut proposals: Vec<Proposal> = Vec::new();
                for entry in beam {
                    let set = c.set(entry.cand);
                    for &(d, v) in &extensions[&entry.cand] {
                        proposals.push(Proposal {
                            cost: entry.cost + f64::from(d),
                            set: with(set, v),
                            parent: entry.cand,
                            leaf: v,
                        });
                    }
                }
                // The same set grown two ways keeps its cheapest growth.
                proposals.sort_by(|a, b| a.set.cmp(&b.set).then(a.cost.total_cmp(&b.cost)));
                proposals.dedup_by(|later, first| later.set == first.set);
                proposals.sort_by(|a, b| a.cost.total_cmp(&b.cost).then_with(|| a.set.cmp(&b.set)));
                proposals.truncate(options.beam_at(size));
                proposals
            })
            .collect();
        let mut next: Vec<Vec<BeamEntry>> = Vec::with_capacity(n);
        // The sets new to the beams, each with the parent and leaf it was first grown from.
        let mut new_sets: HashMap<CandId, (CandId, usize)> = HashMap::default();
        let mut key = Vec::with_capacity(words);
        for proposals in grown {
            let mut beam = Vec::with_capacity(proposals.len());
            for Proposal { cost, set, parent, leaf: v } in proposals {
                let (id, _) = c.insert(set);
                record_partitions(&mut c, id, parent, v, options.max_partitions, &mut key);
                new_sets.entry(id).or_insert((parent, v));
                beam.push(BeamEntry { cand: id, cost });
            }
            next.push(beam);
        }
        frontiers = new_sets
            .into_par_iter()
            .map(|(id, (parent, v))| (id, frontiers[&parent].grown(v, boxes, &distance[v * n..(v + 1) * n])))
            .collect();
        beams = next;
        if options.max_bytes.is_some_and(|max| c.bytes > max) {
            return Err(OverBudget { bytes: c.bytes, size });
        }
    }
    Ok(c)
}

/// Partitions of `x = parent ∪ {v}`: (parent, {v}), and the parent's partitions with `v`
/// joined to either side when that side plus `v` is itself a candidate. `key` is scratch
/// space for the look-ups.
fn record_partitions(c: &mut Candidates, x: CandId, parent: CandId, v: usize, cap: usize, key: &mut Vec<u64>) {
    // Leaf v is candidate v: the singletons are inserted first.
    c.add_partition(x, parent, v as CandId, cap);
    let mut with_v = |c: &Candidates, side: CandId| {
        key.clear();
        key.extend_from_slice(c.set(side));
        key[v / 64] |= 1 << (v % 64);
        c.index.get(key.as_slice()).copied()
    };
    for i in 0..c.partitions[parent as usize].len() {
        let (a, b) = c.partitions[parent as usize][i];
        if let Some(av) = with_v(c, a) {
            c.add_partition(x, av, b, cap);
        }
        if let Some(bv) = with_v(c, b) {
            c.add_partition(x, a, bv, cap);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DVec3;

    fn unit_at(x: f64) -> Aabb {
        Aabb { min: DVec3::new(x, 0.0, 0.0), max: DVec3::new(x + 1.0, 1.0, 1.0) }
    }

    #[test]
    fn two_clusters_are_both_proposed_with_the_partition_between_them() {
        // leaves 0,1,2 touch each other; 3,4 touch each other, 10 m away
        let boxes = [unit_at(0.0), unit_at(1.0), unit_at(2.0), unit_at(13.0), unit_at(14.0)];
        let c = propose(&boxes, &[], &CandidateOptions::default()).unwrap();
        let left = c.find(&[0, 1, 2]).expect("left cluster");
        let right = c.find(&[3, 4]).expect("right cluster");
        let all = c.find(&[0, 1, 2, 3, 4]).expect("the whole scene");
        let p = if left < right { (left, right) } else { (right, left) };
        assert!(c.partitions[all as usize].contains(&p), "{:?}", c.partitions[all as usize]);
        // every candidate's partitions really split it
        for (x, parts) in c.partitions.iter().enumerate() {
            for &(a, b) in parts {
                let mut u = [c.leaves[a as usize].clone(), c.leaves[b as usize].clone()].concat();
                u.sort_unstable();
                assert_eq!(u, c.leaves[x]);
            }
        }
    }

    #[test]
    fn size_is_bounded_by_c_n_squared() {
        let boxes: Vec<Aabb> = (0..30).map(|i| unit_at((i * 2) as f64 + (i % 3) as f64 * 0.3)).collect();
        let o = CandidateOptions::default();
        let c = propose(&boxes, &[], &o).unwrap();
        assert!(c.len() <= o.beam * 30 * 30 + 30);
        assert!(c.find(&(0..30).collect::<Vec<_>>()).is_some());
    }

    #[test]
    fn object_proposals_are_candidates_with_their_merge_and_seed_growth() {
        use crate::parse::objects::{merge_sets, propose_objects, ObjectOptions};
        let b = |min: [f64; 3], max: [f64; 3]| Aabb { min: DVec3::from(min), max: DVec3::from(max) };
        // a desk top (0), a keyboard base on it (1) with eight keys (2-9), a monitor (10)
        let mut boxes = vec![b([0.0, 0.0, 0.70], [1.2, 0.6, 0.73]), b([0.3, 0.1, 0.73], [0.75, 0.25, 0.74])];
        boxes.extend((0..8).map(|i| {
            let x = 0.31 + 0.055 * i as f64;
            b([x, 0.15, 0.74], [x + 0.05, 0.2, 0.75])
        }));
        boxes.push(b([0.3, 0.35, 0.73], [0.8, 0.45, 1.1]));
        let objects = propose_objects(&boxes, &ObjectOptions::default());
        let sets = merge_sets(boxes.len(), &objects);
        let keyboard: Vec<u32> = (1..10).collect();
        assert!(sets.contains(&keyboard), "{sets:?}");
        let c = propose(&boxes, &objects, &CandidateOptions::default()).unwrap();
        for set in &sets {
            let leaves: Vec<usize> = set.iter().map(|&l| l as usize).collect();
            assert!(c.find(&leaves).is_some(), "proposal {set:?} is a candidate");
        }
        // the keyboard's beam grows it by its nearest neighbours, the desk top among them
        let keyboard_and_top: Vec<usize> = (0..10).collect();
        let x = c.find(&keyboard_and_top).expect("keyboard and desk top");
        let k = c.find(&(1..10).collect::<Vec<_>>()).unwrap();
        let top = c.find(&[0]).unwrap();
        let p = if k < top { (k, top) } else { (top, k) };
        assert!(c.partitions[x as usize].contains(&p), "{:?}", c.partitions[x as usize]);
    }
}
