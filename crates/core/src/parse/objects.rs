//! Objects from parts (real-scenes issue, item 1): object-level groupings of meshes
//! proposed from geometric evidence that holds in real exports, for the candidate
//! generator. They are proposals, not a pre-clustering: each becomes a candidate (and a
//! seed of candidate growth) beside the paper's, and the energy decides.
//!
//! Why the paper's candidates miss them: a real export splits an object by material, and
//! its pieces touch the objects around it as much as each other. Growing a set by the
//! nearest leaf takes the desk top under a keyboard (distance 0) before the keyboard's
//! next key (2 mm), and no set of the beam is ever the whole keyboard. What sets a part
//! apart from a neighbour is that it lies inside its object's box: a key adds nothing to
//! the keyboard's box, the desk top doubles it. So the proposals are the clusters of an
//! agglomerative merge of touching meshes, cheapest first, the cost of a merge being how
//! much it grows the larger box (relative to the union's diagonal). Two kinds of evidence
//! come before it:
//! - **repeats**: touching or nearly touching meshes of the same shape (the slats of a
//!   bed, the keys of a keyboard, the books of a shelf) merge before anything else, so the
//!   slats form one piece before they are split between the frame and the blanket that
//!   both contain them;
//! - **alternatives**: at each merge, each side's next-best neighbours are proposed too,
//!   since a tie (slats inside the frame's box and the blanket's) is decided by the energy,
//!   not by the order. The merge's clusters seed candidate growth, the alternatives do not
//!   (seeding them too gained 0.7 points of object instance F1 on five realistic
//!   bedrooms, at 3.3× the parse time).
//!
//! Clusters stop growing at `max_diagonal`: past it they are groups, which the paper's
//! candidates already find.
//!
//! The input's own prim hierarchy is a third, soft source ([`hierarchy_merges`]): the
//! meshes below each prim are proposed the same way, and weighed by the energy like any
//! candidate, so a meaningless hierarchy is never trusted over the geometry.

use std::cmp::Ordering;
use std::collections::{BinaryHeap, HashMap};

use crate::mesh::Aabb;

/// Settings of the object proposals.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ObjectOptions {
    /// Meshes closer than this (box to box, metres) touch.
    pub contact: f64,
    /// Clusters whose box diagonal would exceed this (metres) are not proposed.
    pub max_diagonal: f64,
    /// Next-best neighbours of each side proposed at each merge.
    pub alternatives: usize,
    /// Two meshes are repeats when their sorted box extents agree within this share.
    pub repeat_tolerance: f64,
    /// The meshes below a prim are proposed only if each lies within this gap (metres) of
    /// another: the furthest a chair stands from its desk.
    pub hierarchy_gap: f64,
}

impl Default for ObjectOptions {
    fn default() -> Self {
        ObjectOptions { contact: 0.01, max_diagonal: 3.5, alternatives: 2, repeat_tolerance: 0.02, hierarchy_gap: 0.5 }
    }
}

/// A proposed set: the union of two earlier sets. Set ids below the leaf count are the
/// leaves; the `k`-th merge is set `leaves + k`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Merge {
    /// One half.
    pub a: u32,
    /// The other half.
    pub b: u32,
    /// Whether the set seeds a beam of candidate growth: the clusters of the merge do,
    /// alternatives do not.
    pub seeds: bool,
}

/// Whether two leaves are copies of one piece, moved or turned by a right angle: their
/// boxes have the same sides. Triangle counts and areas are not compared: exports
/// duplicate the faces of some copies and not others (back-faces).
pub fn repeats(a: &Aabb, b: &Aabb, tolerance: f64) -> bool {
    let close = |x: f64, y: f64| (x - y).abs() <= tolerance * x.abs().max(y.abs()) + 1e-6;
    sorted_sides(a).iter().zip(&sorted_sides(b)).all(|(x, y)| close(*x, *y))
}

/// A box's sides, shortest first.
fn sorted_sides(b: &Aabb) -> [f64; 3] {
    let e = b.extent();
    let mut v = [e.x, e.y, e.z];
    v.sort_by(f64::total_cmp);
    v
}

/// Two repeats are linked when the gap between them is at most the repeat's middle
/// extent: keys and books side by side, slats across a frame, not chairs across a room.
fn repeat_link(a: &Aabb, b: &Aabb, gap: f64, options: &ObjectOptions) -> bool {
    gap <= sorted_sides(a)[1].max(options.contact) && repeats(a, b, options.repeat_tolerance)
}

/// How much joining two boxes grows the larger, relative to the union's diagonal: 0 when
/// one holds the other.
pub fn relative_growth(a: &Aabb, b: &Aabb) -> f64 {
    let union = a.union(b).diagonal();
    (union - a.diagonal().max(b.diagonal())) / union.max(1e-9)
}

struct Cluster {
    aabb: Aabb,
    /// Set id.
    node: u32,
    /// Bumped at each merge, so queued edges of an older state are skipped.
    version: u32,
    alive: bool,
    /// Neighbouring clusters, with the repeat links to each.
    neighbours: HashMap<usize, u32>,
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct Edge {
    cost: f64,
    diagonal: f64,
    a: usize,
    b: usize,
    va: u32,
    vb: u32,
}

impl Eq for Edge {}

impl Ord for Edge {
    fn cmp(&self, o: &Self) -> Ordering {
        // BinaryHeap is a max-heap: the cheapest, then smallest, then lowest ids first.
        o.cost.total_cmp(&self.cost).then(o.diagonal.total_cmp(&self.diagonal)).then((o.a, o.b).cmp(&(self.a, self.b)))
    }
}

impl PartialOrd for Edge {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}

/// The object proposals of a scene's leaves, as merges in order: each merge's halves are
/// leaves or earlier merges.
pub fn propose_objects(leaves: &[Aabb], options: &ObjectOptions) -> Vec<Merge> {
    let n = leaves.len();
    let mut clusters: Vec<Cluster> = leaves
        .iter()
        .enumerate()
        .map(|(i, l)| Cluster { aabb: *l, node: i as u32, version: 0, alive: true, neighbours: HashMap::new() })
        .collect();
    for i in 0..n {
        for j in i + 1..n {
            let gap = leaves[i].distance(&leaves[j]);
            let linked = repeat_link(&leaves[i], &leaves[j], gap, options);
            if gap <= options.contact || linked {
                let r = u32::from(linked);
                clusters[i].neighbours.insert(j, r);
                clusters[j].neighbours.insert(i, r);
            }
        }
    }
    let edge = |clusters: &[Cluster], a: usize, b: usize| -> Option<Edge> {
        let (ca, cb) = (&clusters[a], &clusters[b]);
        let diagonal = ca.aabb.union(&cb.aabb).diagonal();
        if diagonal > options.max_diagonal {
            return None;
        }
        let repeat = ca.neighbours.get(&b).copied().unwrap_or(0) > 0;
        let cost = relative_growth(&ca.aabb, &cb.aabb) - if repeat { 1.0 } else { 0.0 };
        let (a, b) = if a < b { (a, b) } else { (b, a) };
        Some(Edge { cost, diagonal, a, b, va: clusters[a].version, vb: clusters[b].version })
    };
    let mut heap = BinaryHeap::new();
    for a in 0..n {
        for &b in clusters[a].neighbours.keys() {
            if a < b {
                heap.extend(edge(&clusters, a, b));
            }
        }
    }
    let mut merges = Vec::new();
    while let Some(e) = heap.pop() {
        let (ca, cb) = (&clusters[e.a], &clusters[e.b]);
        if !ca.alive || !cb.alive || ca.version != e.va || cb.version != e.vb {
            continue;
        }
        // The next-best neighbours of each side, as alternatives to this merge.
        for (side, other) in [(e.a, e.b), (e.b, e.a)] {
            let mut alternatives: Vec<Edge> =
                clusters[side].neighbours.keys().filter(|&&x| x != other).filter_map(|&x| edge(&clusters, side, x)).collect();
            alternatives.sort_by(|p, q| q.cmp(p));
            for alt in alternatives.into_iter().take(options.alternatives) {
                merges.push(Merge { a: clusters[alt.a].node, b: clusters[alt.b].node, seeds: false });
            }
        }
        merges.push(Merge { a: clusters[e.a].node, b: clusters[e.b].node, seeds: true });
        let node = (n + merges.len() - 1) as u32;
        // The merged cluster lives on in slot `a`.
        let absorbed = std::mem::take(&mut clusters[e.b].neighbours);
        clusters[e.b].alive = false;
        let aabb = clusters[e.a].aabb.union(&clusters[e.b].aabb);
        let mut neighbours = std::mem::take(&mut clusters[e.a].neighbours);
        for (x, r) in absorbed {
            *neighbours.entry(x).or_insert(0) += r;
        }
        neighbours.remove(&e.a);
        neighbours.remove(&e.b);
        for (&x, &r) in &neighbours {
            let back = &mut clusters[x].neighbours;
            back.remove(&e.b);
            back.insert(e.a, r);
        }
        let merged = &mut clusters[e.a];
        merged.aabb = aabb;
        merged.node = node;
        merged.version += 1;
        merged.neighbours = neighbours;
        let keys: Vec<usize> = clusters[e.a].neighbours.keys().copied().collect();
        for x in keys {
            heap.extend(edge(&clusters, e.a, x));
        }
    }
    merges
}

/// The sets the input's own prim hierarchy proposes: the meshes below each prim with two
/// or more of them, from leaf ids that are prim paths (`/room/chair_1/seat`; a point
/// instance `/room/chairs[3]`, and what is below it, is below its instancer). Each prim's set is built by joining
/// its children one at a time, and seeds candidate growth. Set ids continue from `first`.
///
/// Soft evidence: these sets are candidates like any other, so a hierarchy of one Xform per
/// model hands the parse its objects and a meaningless one (random groupings) never costs
/// the parse. Nor much time: a prim whose meshes are not one piece (each within
/// `hierarchy_gap` of another) is no object or group, and hands its children to its parent.
pub fn hierarchy_merges(ids: &[&str], boxes: &[Aabb], first: u32, options: &ObjectOptions) -> Vec<Merge> {
    use std::collections::{BTreeMap, BTreeSet};
    // Children of each prim path: leaves and child prims.
    let mut leaves_below: BTreeMap<String, Vec<u32>> = BTreeMap::new();
    let mut prims_below: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for (i, id) in ids.iter().enumerate() {
        // An instance index is a level of its own: `/room/chairs/[3]`.
        let path = id.replace('[', "/[");
        let parts: Vec<&str> = path.split('/').filter(|p| !p.is_empty()).collect();
        if parts.len() < 2 {
            continue;
        }
        let depth = parts.len() - 1;
        let prefix = |k: usize| format!("/{}", parts[..k].join("/"));
        leaves_below.entry(prefix(depth)).or_default().push(i as u32);
        for k in 1..depth {
            prims_below.entry(prefix(k)).or_default().insert(prefix(k + 1));
        }
    }
    // Deepest first, each prim once.
    let mut prims: Vec<String> =
        leaves_below.keys().chain(prims_below.keys()).cloned().collect::<BTreeSet<_>>().into_iter().collect();
    prims.sort_by_key(|p| std::cmp::Reverse(p.matches('/').count()));
    let mut merges: Vec<Merge> = Vec::new();
    // What each prim hands its parent: its own set, or its children's when not proposed.
    let mut pieces_of: HashMap<String, Vec<(u32, Vec<u32>)>> = HashMap::new();
    for prim in prims {
        let mut children: Vec<(u32, Vec<u32>)> = leaves_below.get(&prim).into_iter().flatten().map(|&l| (l, vec![l])).collect();
        for child in prims_below.get(&prim).into_iter().flatten() {
            children.extend(pieces_of.remove(child).unwrap_or_default());
        }
        let leaves: Vec<u32> = children.iter().flat_map(|c| c.1.iter().copied()).collect();
        // The whole scene is every parse's root, grown by the paper's beams anyway.
        if children.len() < 2 || leaves.len() == ids.len() || !one_piece(&leaves, boxes, options.hierarchy_gap) {
            pieces_of.insert(prim, children);
            continue;
        }
        let mut acc = children[0].0;
        for (k, child) in children[1..].iter().enumerate() {
            merges.push(Merge { a: acc, b: child.0, seeds: k + 2 == children.len() });
            acc = first + merges.len() as u32 - 1;
        }
        pieces_of.insert(prim, vec![(acc, leaves)]);
    }
    merges
}

/// Whether the boxes of `leaves` form one piece, each within `gap` of another.
fn one_piece(leaves: &[u32], boxes: &[Aabb], gap: f64) -> bool {
    let mut reached = vec![false; leaves.len()];
    let mut stack = vec![0];
    reached[0] = true;
    while let Some(i) = stack.pop() {
        for j in 0..leaves.len() {
            if !reached[j] && boxes[leaves[i] as usize].distance(&boxes[leaves[j] as usize]) <= gap {
                reached[j] = true;
                stack.push(j);
            }
        }
    }
    reached.into_iter().all(|r| r)
}

/// The leaf sets of `merges` over `n` leaves, ascending, one per merge.
pub fn merge_sets(n: usize, merges: &[Merge]) -> Vec<Vec<u32>> {
    let mut sets: Vec<Vec<u32>> = Vec::with_capacity(merges.len());
    for m in merges {
        let half = |id: u32| if (id as usize) < n { vec![id] } else { sets[id as usize - n].clone() };
        let mut s = [half(m.a), half(m.b)].concat();
        s.sort_unstable();
        sets.push(s);
    }
    sets
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DVec3;

    fn leaf(min: [f64; 3], max: [f64; 3]) -> Aabb {
        Aabb { min: DVec3::from(min), max: DVec3::from(max) }
    }

    fn proposed(leaves: &[Aabb], options: &ObjectOptions) -> Vec<Vec<u32>> {
        merge_sets(leaves.len(), &propose_objects(leaves, options))
    }

    #[test]
    fn growth_is_zero_inside_and_the_share_of_the_union_outside() {
        let big = leaf([0.0; 3], [2.0, 2.0, 2.0]);
        let inside = leaf([0.5; 3], [1.0; 3]);
        assert_eq!(relative_growth(&big, &inside), 0.0);
        // a unit cube beside another: union diagonal √6, larger √3
        let (a, b) = (leaf([0.0; 3], [1.0; 3]), leaf([1.0, 0.0, 0.0], [2.0, 1.0, 1.0]));
        let expected = (6f64.sqrt() - 3f64.sqrt()) / 6f64.sqrt();
        assert!((relative_growth(&a, &b) - expected).abs() < 1e-12);
    }

    #[test]
    fn two_touching_boxes_are_proposed_and_two_apart_are_not() {
        let touching = [leaf([0.0; 3], [1.0; 3]), leaf([1.0, 0.0, 0.0], [1.5, 1.0, 1.0])];
        assert_eq!(proposed(&touching, &ObjectOptions::default()), vec![vec![0, 1]]);
        let apart = [leaf([0.0; 3], [1.0; 3]), leaf([1.5, 0.0, 0.0], [2.0, 1.0, 1.0])];
        assert!(proposed(&apart, &ObjectOptions::default()).is_empty());
    }

    #[test]
    fn a_box_inside_a_box_joins_it_before_a_touching_neighbour() {
        // a drawer (1) inside a cabinet (0), a lamp (2) standing on the cabinet
        let leaves = [leaf([0.0; 3], [1.0; 3]), leaf([0.1, 0.1, 0.1], [0.9, 0.9, 0.4]), leaf([0.4, 0.4, 1.0], [0.6, 0.6, 1.5])];
        let sets = proposed(&leaves, &ObjectOptions { alternatives: 0, ..ObjectOptions::default() });
        assert_eq!(sets, vec![vec![0, 1], vec![0, 1, 2]]);
    }

    #[test]
    fn repeats_merge_first_and_both_containers_are_proposed() {
        // slats (1-3) inside a bed frame's box (0) and a blanket's (4), which contain
        // each other nearly: the slats must form one piece, proposed with either
        let mut leaves = vec![leaf([0.0; 3], [2.0, 1.6, 1.0])];
        leaves.extend((0..3).map(|i| leaf([0.1, 0.1 + 0.35 * i as f64, 0.3], [1.9, 0.3 + 0.35 * i as f64, 0.32])));
        leaves.push(leaf([0.05, 0.05, 0.31], [1.95, 1.55, 0.6]));
        assert!(repeats(&leaves[1], &leaves[3], 0.02) && !repeats(&leaves[0], &leaves[4], 0.02));
        let sets = proposed(&leaves, &ObjectOptions::default());
        assert!(sets.contains(&vec![1, 2, 3]), "{sets:?}");
        assert!(sets.contains(&vec![0, 1, 2, 3]), "{sets:?}");
        assert!(sets.contains(&vec![1, 2, 3, 4]), "{sets:?}");
    }

    #[test]
    fn clusters_stop_at_the_largest_object() {
        let row: Vec<Aabb> = (0..10).map(|i| leaf([i as f64, 0.0, 0.0], [i as f64 + 1.0, 0.5, 0.5])).collect();
        let sets = proposed(&row, &ObjectOptions { max_diagonal: 3.5, ..ObjectOptions::default() });
        assert!(!sets.is_empty());
        assert!(sets.iter().all(|s| s.len() <= 3), "{sets:?}");
    }

    #[test]
    fn every_merge_joins_two_disjoint_earlier_sets() {
        let leaves: Vec<Aabb> = (0..12)
            .map(|i| {
                leaf(
                    [(i % 4) as f64 * 0.3, (i / 4) as f64 * 0.3, 0.0],
                    [(i % 4) as f64 * 0.3 + 0.3, (i / 4) as f64 * 0.3 + 0.3, 0.2],
                )
            })
            .collect();
        let merges = propose_objects(&leaves, &ObjectOptions::default());
        let sets = merge_sets(leaves.len(), &merges);
        for (k, m) in merges.iter().enumerate() {
            assert!((m.a as usize) < leaves.len() + k && (m.b as usize) < leaves.len() + k);
            let size = |id: u32| if (id as usize) < leaves.len() { 1 } else { sets[id as usize - leaves.len()].len() };
            assert_eq!(sets[k].len(), size(m.a) + size(m.b), "halves overlap in merge {k}");
        }
    }

    /// Hierarchy merges of `paths` over unit boxes side by side (all one piece).
    fn hierarchy(paths: &[&str]) -> Vec<Merge> {
        let boxes: Vec<Aabb> = (0..paths.len()).map(|i| leaf([i as f64, 0.0, 0.0], [i as f64 + 1.0, 1.0, 1.0])).collect();
        hierarchy_merges(paths, &boxes, paths.len() as u32, &ObjectOptions::default())
    }

    #[test]
    fn a_flattened_soup_proposes_nothing_and_per_object_xforms_propose_their_objects() {
        let flat = ["/room/m0", "/room/m1", "/room/m2", "/room/m3"];
        assert!(hierarchy(&flat).is_empty(), "the root holds the whole scene");
        let per_object = ["/room/chair/seat", "/room/chair/legs", "/room/desk/top", "/room/desk/legs"];
        let sets = merge_sets(4, &hierarchy(&per_object));
        assert_eq!(sets, vec![vec![0, 1], vec![2, 3]]);
        let merges = hierarchy(&per_object);
        assert!(merges.iter().all(|m| m.seeds), "each prim's set seeds growth");
    }

    #[test]
    fn point_instances_are_below_their_instancer_and_single_children_add_nothing() {
        let paths = ["/room/chairs[0]", "/room/chairs[1]", "/room/lamp/shade/mesh", "/room/lamp/base"];
        let sets = merge_sets(4, &hierarchy(&paths));
        assert!(sets.contains(&vec![0, 1]), "{sets:?}");
        assert!(sets.contains(&vec![2, 3]), "{sets:?}");
        assert!(!sets.iter().any(|s| s == &vec![2]), "a prim of one mesh is that mesh");
        // ids that are not paths propose nothing
        assert!(hierarchy(&["leaf_0", "leaf_1"]).is_empty());
    }

    #[test]
    fn hierarchy_merges_join_disjoint_earlier_sets_after_the_geometric_ones() {
        let paths = ["/r/a/x", "/r/a/y", "/r/a/z", "/r/b/x", "/r/b/c/y", "/r/b/c/z", "/r/w"];
        let first = 7 + 5;
        let boxes: Vec<Aabb> = (0..7).map(|i| leaf([i as f64, 0.0, 0.0], [i as f64 + 1.0, 1.0, 1.0])).collect();
        let merges = hierarchy_merges(&paths, &boxes, first, &ObjectOptions::default());
        assert!(!merges.is_empty());
        for (k, m) in merges.iter().enumerate() {
            for half in [m.a, m.b] {
                assert!(half < 7 || (first..first + k as u32).contains(&half), "merge {k} names {half}");
            }
        }
    }

    #[test]
    fn a_prim_of_scattered_meshes_is_not_proposed_and_hands_its_children_up() {
        // /r/a holds two meshes 5 m apart, each with a touching neighbour under /r/a/b, /r/a/c
        let boxes = [
            leaf([0.0; 3], [1.0; 3]),
            leaf([1.0, 0.0, 0.0], [2.0, 1.0, 1.0]),
            leaf([7.0, 0.0, 0.0], [8.0, 1.0, 1.0]),
            leaf([8.0, 0.0, 0.0], [9.0, 1.0, 1.0]),
            leaf([20.0, 0.0, 0.0], [21.0, 1.0, 1.0]),
        ];
        let paths = ["/r/a/b/x", "/r/a/b/y", "/r/a/c/x", "/r/a/c/y", "/r/w"];
        let merges = hierarchy_merges(&paths, &boxes, 5, &ObjectOptions::default());
        let sets = merge_sets(5, &merges);
        assert_eq!(sets, vec![vec![0, 1], vec![2, 3]], "b and c, not a");
    }

    #[test]
    fn a_prim_with_meshes_and_child_prims_is_one_set() {
        // /r/a holds a mesh and a prim; /r/b, as deep as /r/a, sorts between them
        let paths = ["/r/a/x", "/r/a/c/y", "/r/a/c/z", "/r/b/x", "/r/b/y"];
        let sets = merge_sets(5, &hierarchy(&paths));
        assert!(sets.contains(&vec![0, 1, 2]), "{sets:?}");
        assert!(sets.iter().all(|s| s.len() < 5), "the whole scene is not proposed: {sets:?}");
        assert!(!sets.contains(&vec![0, 3, 4]), "{sets:?}");
    }

    #[test]
    fn the_parts_of_each_point_instance_are_its_own_set() {
        let paths = ["/r/chairs[0]/seat", "/r/chairs[0]/legs", "/r/chairs[1]/seat", "/r/chairs[1]/legs", "/r/lamp"];
        let sets = merge_sets(5, &hierarchy(&paths));
        assert!(sets.contains(&vec![0, 1]) && sets.contains(&vec![2, 3]) && sets.contains(&vec![0, 1, 2, 3]), "{sets:?}");
    }
}
