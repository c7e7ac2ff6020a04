//! Local search after the DP (beyond the paper). The DP keeps a few states per candidate
//! and one child set per partial state, and on realistic rooms that pruning, not the
//! model, loses the objects: on held-out bedrooms the truth scores hundreds of nats below
//! the DP's parse (`docs/algorithm.md`, "Refinement"). So the DP's parse is the start of
//! a descent on the same energy, E(H) of Eq. 9, over moves that the DP's pruning cannot
//! undo: a leaf, a proposed piece (`objects.rs`) or a whole object moved into a
//! neighbouring object, or split out as an object of its own in its group or another,
//! the objects it changes relabeled or not; and two touching objects joined as one in a
//! group that holds neither. A move is kept only when it lowers
//! the energy, so the result is never worse than the DP's (with `unknown` off: with it,
//! an object's geometry is capped by the null model's), and it is always a valid parse.
//!
//! Energies are recomputed only for the nodes a move changes (the objects, and their
//! ancestors up to the lowest common one), and of their layout terms only the pairs of
//! the members that changed.

use std::cell::{Cell, RefCell, RefMut};

use rustc_hash::FxHashMap as HashMap;

use crate::descriptor::{shape_descriptor, LeafSamples, SHAPE_DIMS};
use crate::grammar::energy::{t_weight, union_box};
use crate::grammar::null::best_log_likelihood;
use crate::grammar::{ByBasis, Grammar, LabelId, LabelKind, NullModel, ParseNode, Term};
use crate::mesh::Aabb;

use super::part_pairs::{PartPairs, PART_PAIRS_BUDGET};
use super::unknown::outlier_shape_energy;

/// Settings of the refinement.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RefineOptions {
    /// Objects within this box distance (m) of a piece are where it may move.
    pub reach: f64,
    /// Groups within this box distance (m) of a piece may take it as a new object.
    pub group_reach: f64,
    /// At most this many passes over every piece.
    pub max_sweeps: usize,
}

impl Default for RefineOptions {
    fn default() -> Self {
        RefineOptions { reach: 0.05, group_reach: 1.0, max_sweeps: 8 }
    }
}

/// Moves that lower the energy by less than this are not taken (rounding).
const MIN_GAIN: f64 = 1e-6;
const ROOT: usize = 0;
const NONE: usize = usize::MAX;

/// The DP's `tree` after descent: every move that lowers its energy, pieces being single
/// leaves, the sets of `pieces` (object proposals) and whole objects. With an `unknown`
/// threshold (nats), an object's geometry energy is capped by the null model's
/// (see `Search::outlier_capped`).
pub fn refine(
    g: &Grammar,
    samples: &[LeafSamples],
    tree: &ParseNode,
    pieces: &[Vec<u32>],
    options: &RefineOptions,
    unknown: Option<f64>,
) -> ParseNode {
    let boxes: Vec<Aabb> = samples.iter().map(|s| s.aabb).collect();
    let mut s = Search::new(g, samples, &boxes, tree, unknown);
    for _ in 0..options.max_sweeps {
        let mut improved = false;
        for leaf in 0..samples.len() {
            let a = s.owner[leaf];
            if a != NONE && s.slots[a].alive && s.slots[a].leaves.len() > 1 {
                improved |= s.move_best(&[leaf], options);
            }
        }
        for piece in pieces {
            let leaves: Vec<usize> = piece.iter().map(|&l| l as usize).collect();
            let a = s.owner[leaves[0]];
            if a != NONE && leaves.iter().all(|&l| s.owner[l] == a) && s.slots[a].leaves.len() > leaves.len() {
                improved |= s.move_best(&leaves, options);
            }
        }
        for a in s.objects() {
            if s.slots[a].alive {
                let leaves = s.slots[a].leaves.clone();
                improved |= s.move_best(&leaves, options);
            }
        }
        for a in s.objects() {
            if s.slots[a].alive {
                improved |= s.merge_best(a, options);
            }
        }
        if !improved {
            break;
        }
    }
    s.tree(ROOT)
}

/// A node of the tree under search. Objects hold their leaves (their parts are implicit,
/// one per leaf); other nodes hold children.
#[derive(Debug, Clone)]
struct Slot {
    label: LabelId,
    parent: usize,
    children: Vec<usize>,
    leaves: Vec<usize>,
    object: bool,
    alive: bool,
}

/// Where a piece goes.
#[derive(Debug, Clone, Copy)]
enum Target {
    /// Into this object.
    Object(usize),
    /// Into a new object below this group.
    NewBelow(usize),
}

/// A member of a node in its layout term: a child slot (or, of an object, a leaf), its
/// right-hand position and its box.
type Member = (usize, usize, Aabb);

/// A node's energy and what it was computed from, so the next evaluation can update the
/// layout term for the members that changed.
#[derive(Debug, Clone, Default)]
struct Committed {
    energy: f64,
    label: LabelId,
    /// Sorted by id.
    members: Vec<Member>,
    pair_sum: f64,
    /// Whether `pair_sum` holds the layout term (not a label ranking without it).
    valid: bool,
}

/// What the shape of a set of leaves gives, computed once: the search scores the same
/// objects under many labels and in many trial moves.
#[derive(Debug, Clone, Copy)]
struct Shape {
    descriptor: [f64; SHAPE_DIMS],
    /// `log P_null` of the descriptor, once asked for.
    null_log: Option<f64>,
    /// The best furniture label's log-likelihood at the best author scale, once asked for.
    best: Option<f64>,
}

struct Search<'a> {
    g: &'a Grammar,
    samples: &'a [LeafSamples],
    slots: Vec<Slot>,
    committed: Vec<Committed>,
    /// The object holding each leaf.
    owner: Vec<usize>,
    leaf_descriptors: Vec<[f64; SHAPE_DIMS]>,
    /// The null model and the `unknown` threshold, when objects may be left unknown.
    unknown: Option<(&'a NullModel, f64)>,
    architecture: Vec<LabelId>,
    /// The labels `unknown.rs` weighs against the null model (`Grammar::furniture_labels`).
    furniture: Vec<LabelId>,
    /// By sorted leaf set.
    shapes: RefCell<HashMap<Vec<usize>, Shape>>,
    /// The layout terms of two leaves as parts of one object, once each: an object of a
    /// hundred parts relabeled rescores all its pairs.
    part_pairs: PartPairs<'a>,
    /// Each leaf's energy as a part, by part label and leaf (NaN until asked for): every
    /// evaluation of an object sums its parts'.
    part_energies: Vec<Cell<f64>>,
}

impl<'a> Search<'a> {
    fn new(g: &'a Grammar, samples: &'a [LeafSamples], boxes: &'a [Aabb], tree: &ParseNode, unknown: Option<f64>) -> Search<'a> {
        let leaf_descriptors = (0..samples.len()).map(|l| shape_descriptor(samples, &[l])).collect();
        let mut s = Search {
            g,
            samples,
            slots: Vec::new(),
            committed: Vec::new(),
            owner: vec![NONE; samples.len()],
            leaf_descriptors,
            unknown: g.null.as_ref().zip(unknown),
            architecture: Vec::new(),
            furniture: Vec::new(),
            shapes: RefCell::default(),
            part_pairs: PartPairs::new(g, boxes, PART_PAIRS_BUDGET),
            part_energies: vec![Cell::new(f64::NAN); g.labels.len() * samples.len()],
        };
        s.architecture = g.architecture().map(|(_, labels)| labels).unwrap_or_default();
        s.furniture = g.furniture_labels();
        s.add(tree, NONE);
        s.committed = (0..s.slots.len()).map(|i| s.evaluate(i)).collect();
        s
    }

    fn add(&mut self, n: &ParseNode, parent: usize) -> usize {
        let id = self.slots.len();
        let object = self.g.labels[n.label].kind == LabelKind::Object && self.g.is_object_node(n);
        self.slots.push(Slot { label: n.label, parent, children: Vec::new(), leaves: n.leaves.clone(), object, alive: true });
        if object {
            for &l in &n.leaves {
                self.owner[l] = id;
            }
        } else {
            for c in &n.children {
                let c = self.add(c, id);
                self.slots[id].children.push(c);
            }
        }
        id
    }

    fn tree(&self, i: usize) -> ParseNode {
        let s = &self.slots[i];
        let children = if !s.object {
            s.children.iter().map(|&c| self.tree(c)).collect()
        } else if s.leaves.len() > 1 {
            let part = self.g.part_label(s.label).expect("objects of several leaves have a part label");
            s.leaves.iter().map(|&l| ParseNode { label: part, leaves: vec![l], children: vec![] }).collect()
        } else {
            Vec::new()
        };
        ParseNode { label: s.label, leaves: s.leaves.clone(), children }
    }

    /// Every object, in slot order.
    fn objects(&self) -> Vec<usize> {
        let mut objects: Vec<usize> = self.owner.iter().copied().filter(|&o| o != NONE).collect();
        objects.sort_unstable();
        objects.dedup();
        objects
    }

    fn bbox(&self, leaves: &[usize]) -> Aabb {
        union_box(self.samples, leaves)
    }

    /// The shape of a sorted leaf set, its descriptor computed on first use.
    fn shape(&self, leaves: &[usize]) -> RefMut<'_, Shape> {
        RefMut::map(self.shapes.borrow_mut(), |shapes| {
            if !shapes.contains_key(leaves) {
                let descriptor = shape_descriptor(self.samples, leaves);
                shapes.insert(leaves.to_vec(), Shape { descriptor, null_log: None, best: None });
            }
            shapes.get_mut(leaves).expect("just inserted")
        })
    }

    /// The node's own energy, E(x) (an object's with its parts'), from what it was last
    /// committed with: the layout term is updated for the members that changed, not redone
    /// (an object's parts, a group's children). Infinite where the grammar does not allow
    /// the node (a child label its rule lacks, an object of several leaves never split).
    fn evaluate(&self, i: usize) -> Committed {
        self.evaluate_with(i, true)
    }

    /// [`Search::evaluate`] with or without the layout term (a cheap first ranking of labels).
    fn evaluate_with(&self, i: usize, spatial: bool) -> Committed {
        let g = self.g;
        let slot = &self.slots[i];
        let invalid = Committed { energy: f64::INFINITY, ..Committed::default() };
        let descriptor = self.shape(&slot.leaves).descriptor;
        if slot.object && slot.leaves.len() == 1 {
            let t = g.energy_by_basis::<usize>(slot.label, &descriptor, 0, &[], 0.0);
            let shape = self.outlier_capped(slot.label, &slot.leaves, t.shape, 1.0);
            return Committed { energy: ByBasis { shape, ..t }.total(), ..Committed::default() };
        }
        let mut members: Vec<Member> = Vec::new();
        let mut counts: Vec<usize>;
        let mut own = 0.0;
        if slot.object {
            let Some(part) = g.part_label(slot.label) else { return invalid };
            members.extend(slot.leaves.iter().map(|&l| (l, 0, self.samples[l].aabb)));
            own = slot.leaves.iter().map(|&l| self.part_energy(part, l)).sum();
            counts = vec![members.len()];
        } else {
            let Some(rule) = g.rules[slot.label].as_ref() else { return invalid };
            counts = vec![0; rule.rhs.len()];
            for &c in &slot.children {
                let Some(p) = rule.position(self.slots[c].label) else { return invalid };
                counts[p] += 1;
                members.push((c, p, self.bbox(&self.slots[c].leaves)));
            }
            members.sort_unstable_by_key(|m| m.0);
        }
        let pair_sum = if spatial && g.pair_terms_on() { self.pair_sum(i, &members) } else { 0.0 };
        let t = g.energy_by_basis(slot.label, &descriptor, members.len(), &counts, pair_sum);
        let shape =
            if slot.object { self.outlier_capped(slot.label, &slot.leaves, t.shape, t_weight(members.len())) } else { t.shape };
        let energy = ByBasis { shape, ..t }.total_from(own);
        Committed { energy, label: slot.label, members, pair_sum, valid: spatial }
    }

    /// E(x) of `leaf` as a `part` node.
    fn part_energy(&self, part: LabelId, leaf: usize) -> f64 {
        let cell = &self.part_energies[part * self.samples.len() + leaf];
        if cell.get().is_nan() {
            cell.set(self.g.leaf_energy(part, &self.leaf_descriptors[leaf]).total());
        }
        cell.get()
    }

    /// An object's shape energy, at most [`outlier_shape_energy`] when no furniture label
    /// explains the shape better than the null model by the `unknown` threshold (when it
    /// will be marked unknown): such a shape is left an object of its own rather than
    /// merged into a neighbour whose geometry it spoils less than a wrong label costs. A
    /// shape some label explains keeps its full cost, so a wrong label is not made cheap.
    fn outlier_capped(&self, label: LabelId, leaves: &[usize], geometry: f64, t: f64) -> f64 {
        match self.unknown {
            Some((null, tau)) if self.g.terms.on(Term::Geometry) && !self.architecture.contains(&label) => {
                let cap = outlier_shape_energy(t, self.null_log(leaves, null), tau);
                // The labels are searched only where the cap binds: most objects fit theirs.
                if geometry > cap && self.unexplained(leaves) {
                    cap
                } else {
                    geometry
                }
            }
            _ => geometry,
        }
    }

    /// `log P_null` of the shape of `leaves`, computed once.
    fn null_log(&self, leaves: &[usize], null: &NullModel) -> f64 {
        let mut shape = self.shape(leaves);
        let descriptor = shape.descriptor;
        *shape.null_log.get_or_insert_with(|| null.log_pdf(&descriptor))
    }

    /// Whether no furniture label explains the shape of `leaves` better than the null
    /// model by the `unknown` threshold: an object of them will be marked unknown.
    fn unexplained(&self, leaves: &[usize]) -> bool {
        let Some((null, tau)) = self.unknown else { return false };
        let null_log = self.null_log(leaves, null);
        let mut shape = self.shape(leaves);
        let descriptor = shape.descriptor;
        let furniture = || best_log_likelihood(self.furniture.iter().map(|&l| &self.g.coverage[l]), &descriptor);
        let best = *shape.best.get_or_insert_with(furniture);
        best - null_log < tau
    }

    /// Σ over ordered member pairs of the pair terms' logs below node `i`: the committed
    /// sum with the pairs of changed members taken out and put back, or all pairs when the
    /// label changed.
    fn pair_sum(&self, i: usize, members: &[Member]) -> f64 {
        let label = self.slots[i].label;
        // An object's members are its leaves.
        let leaves = self.slots[i].object && self.part_pairs.covers(label);
        let both = |x: &Member, y: &Member| {
            if leaves {
                self.part_pairs.get(label, x.0, y.0)
            } else {
                self.g.log_pairs_both(label, x.1, y.1, &x.2, &y.2)
            }
        };
        let within = |set: &[&Member]| -> f64 {
            (0..set.len()).flat_map(|a| (a + 1..set.len()).map(move |b| (a, b))).map(|(a, b)| both(set[a], set[b])).sum()
        };
        let across =
            |xs: &[&Member], ys: &[&Member]| -> f64 { xs.iter().map(|x| ys.iter().map(|y| both(x, y)).sum::<f64>()).sum() };
        let old = self.committed.get(i).filter(|c| c.valid && c.label == label);
        let Some(old) = old else {
            return within(&members.iter().collect::<Vec<_>>());
        };
        let same = |m: &Member, set: &[Member]| set.binary_search_by_key(&m.0, |x| x.0).is_ok_and(|k| set[k] == *m);
        let gone: Vec<&Member> = old.members.iter().filter(|m| !same(m, members)).collect();
        let added: Vec<&Member> = members.iter().filter(|m| !same(m, &old.members)).collect();
        if gone.is_empty() && added.is_empty() {
            return old.pair_sum;
        }
        let stable: Vec<&Member> = members.iter().filter(|m| same(m, &old.members)).collect();
        old.pair_sum - across(&gone, &stable) - within(&gone) + across(&added, &stable) + within(&added)
    }

    /// A new slot, with nothing committed.
    fn push(&mut self, slot: Slot) -> usize {
        self.slots.push(slot);
        self.committed.push(Committed::default());
        self.slots.len() - 1
    }

    /// Object labels allowed below `group`.
    fn object_labels(&self, group: usize) -> Vec<LabelId> {
        self.g.rules[self.slots[group].label]
            .as_ref()
            .map(|r| r.rhs.iter().copied().filter(|&l| self.g.labels[l].kind == LabelKind::Object).collect())
            .unwrap_or_default()
    }

    /// `labels` ranked by the energy they give object `i` on its own, without its layout
    /// term (which would be redone in full for each label).
    fn ranked_labels(&mut self, i: usize, labels: &[LabelId]) -> Vec<LabelId> {
        let original = self.slots[i].label;
        let mut ranked: Vec<(f64, LabelId)> = labels
            .iter()
            .map(|&l| {
                self.slots[i].label = l;
                (self.evaluate_with(i, false).energy, l)
            })
            .filter(|(e, _)| e.is_finite())
            .collect();
        self.slots[i].label = original;
        ranked.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        ranked.into_iter().map(|(_, l)| l).collect()
    }

    /// Moves `piece` (leaves of one object) where the energy falls most, if anywhere.
    fn move_best(&mut self, piece: &[usize], options: &RefineOptions) -> bool {
        let a = self.owner[piece[0]];
        let whole = piece.len() == self.slots[a].leaves.len();
        let piece_box = self.bbox(piece);
        let mut targets = Vec::new();
        for b in self.objects() {
            if b != a && piece_box.distance(&self.bbox(&self.slots[b].leaves)) <= options.reach {
                targets.push(Target::Object(b));
            }
        }
        // Groups near the piece, its own parent and the root, as homes of a new object.
        let own_parent = self.slots[a].parent;
        let homes = self.homes(&piece_box, &[own_parent], options);
        targets.extend(homes.into_iter().filter(|&i| !(whole && i == own_parent)).map(Target::NewBelow));
        let mut best: Option<(f64, Target, bool)> = None;
        for t in targets {
            for relabel in [false, true] {
                if let Some(gain) = self.try_move(piece, t, relabel, false) {
                    if gain > MIN_GAIN && best.is_none_or(|(g, _, _)| gain > g) {
                        best = Some((gain, t, relabel));
                    }
                }
            }
        }
        match best {
            Some((_, t, relabel)) => {
                self.try_move(piece, t, relabel, true);
                true
            }
            None => false,
        }
    }

    /// The groups that may take a new object at `near`: those allowing objects that are the
    /// root, one of `also`, or within `group_reach` of it.
    fn homes(&self, near: &Aabb, also: &[usize], options: &RefineOptions) -> Vec<usize> {
        (0..self.slots.len())
            .filter(|&i| {
                let slot = &self.slots[i];
                slot.alive
                    && !slot.object
                    && (i == ROOT || also.contains(&i) || near.distance(&self.bbox(&slot.leaves)) <= options.group_reach)
                    && !self.object_labels(i).is_empty()
            })
            .collect()
    }

    /// Joins object `a` to a touching object as one object below a group that holds
    /// neither (the root or a nearby group), relabeled, where the energy falls most, if
    /// anywhere: for when neither step lowers the energy alone. A plant that the DP split
    /// into a pot and its leaves below `storage_area`, where no label fits either, is a
    /// plant only in a group that allows one, and half a plant there is no better.
    fn merge_best(&mut self, a: usize, options: &RefineOptions) -> bool {
        let a_box = self.bbox(&self.slots[a].leaves);
        let partners: Vec<usize> = self
            .objects()
            .into_iter()
            .filter(|&b| b != a && a_box.distance(&self.bbox(&self.slots[b].leaves)) <= options.reach)
            .collect();
        let mut best: Option<(f64, usize, usize)> = None;
        for b in partners {
            let parents = [self.slots[a].parent, self.slots[b].parent];
            let union_box = a_box.union(&self.bbox(&self.slots[b].leaves));
            let homes = self.homes(&union_box, &[], options).into_iter().filter(|i| !parents.contains(i));
            for home in homes.collect::<Vec<_>>() {
                if let Some(gain) = self.try_merge(a, b, home, false) {
                    if gain > MIN_GAIN && best.is_none_or(|(g, _, _)| gain > g) {
                        best = Some((gain, b, home));
                    }
                }
            }
        }
        match best {
            Some((_, b, home)) => self.try_merge(a, b, home, true).is_some(),
            None => false,
        }
    }

    /// The energy gained by moving object `a` below `home` as a new object and object `b`
    /// into it, the union relabeled to its best label there or not; kept with `keep`, else
    /// undone.
    fn try_merge(&mut self, a: usize, b: usize, home: usize, keep: bool) -> Option<f64> {
        let saved = (self.slots.clone(), self.committed.clone(), self.owner.clone());
        let (first, second) = (self.slots[a].leaves.clone(), self.slots[b].leaves.clone());
        let gain = self.try_move(&first, Target::NewBelow(home), false, true).and_then(|moved| {
            let joined = Target::Object(self.owner[first[0]]);
            let relabel = [false, true]
                .into_iter()
                .filter_map(|relabel| Some((self.try_move(&second, joined, relabel, false)?, relabel)))
                .max_by(|x, y| x.0.total_cmp(&y.0))?
                .1;
            Some(moved + self.try_move(&second, joined, relabel, true)?)
        });
        if !keep || gain.is_none() {
            (self.slots, self.committed, self.owner) = saved;
        }
        gain
    }

    /// The energy gained by moving `piece` from its object to `target` (relabeling the
    /// objects changed to their best labels of their own with `relabel`); the move is kept
    /// with `keep`, else undone. `None` when the move is not a valid parse.
    fn try_move(&mut self, piece: &[usize], target: Target, relabel: bool, keep: bool) -> Option<f64> {
        let a = self.owner[piece[0]];
        let saved_label_a = self.slots[a].label;
        let saved_len = self.slots.len();
        let b = match target {
            Target::Object(b) => b,
            Target::NewBelow(parent) => {
                let labels = self.object_labels(parent);
                let id = self.push(Slot {
                    label: labels[0],
                    parent,
                    children: Vec::new(),
                    leaves: piece.to_vec(),
                    object: true,
                    alive: true,
                });
                let Some(&label) = self.ranked_labels(id, &labels).first() else {
                    self.slots.truncate(saved_len);
                    self.committed.truncate(saved_len);
                    return None;
                };
                self.slots[id].label = label;
                self.slots[id].leaves.clear();
                id
            }
        };
        // Snapshot what changes: both objects, both chains of ancestors.
        let chain = |s: &Self, mut i: usize| {
            let mut up = Vec::new();
            while i != NONE {
                up.push(i);
                i = s.slots[i].parent;
            }
            up
        };
        let (up_a, up_b) = (chain(self, a), chain(self, b));
        // Above the lowest common ancestor, leaves and boxes stay as they are.
        let lca = *up_a.iter().find(|i| up_b.contains(i)).expect("one root");
        let below_lca = |up: &[usize]| up.iter().position(|&i| i == lca).expect("on the chain");
        let (na, nb) = (below_lca(&up_a), below_lca(&up_b));
        let mut touched: Vec<usize> = up_a[..=na].to_vec();
        touched.extend_from_slice(&up_b[..nb]);
        let saved: Vec<(usize, Slot)> = touched.iter().filter(|&&i| i < saved_len).map(|&i| (i, self.slots[i].clone())).collect();
        let before: f64 = saved.iter().map(|(i, _)| self.committed[*i].energy).sum();

        // Apply.
        if b >= saved_len {
            let group = self.slots[b].parent;
            self.slots[group].children.push(b);
        }
        for &i in &up_a[..na] {
            remove_sorted(&mut self.slots[i].leaves, piece);
        }
        for &i in &up_b[..nb] {
            insert_sorted(&mut self.slots[i].leaves, piece);
        }
        // Nodes left empty leave their parents.
        for &i in &up_a[..na] {
            if !self.slots[i].leaves.is_empty() {
                break;
            }
            self.slots[i].alive = false;
            let p = self.slots[i].parent;
            self.slots[p].children.retain(|&c| c != i);
        }
        let mut relabeled = false;
        if relabel {
            for o in [a, b] {
                if self.slots[o].alive {
                    let labels = self.object_labels(self.slots[o].parent);
                    if let Some(&l) = self.ranked_labels(o, &labels).first() {
                        relabeled |= l != self.slots[o].label;
                        self.slots[o].label = l;
                    }
                }
            }
        }
        // Relabeling to the labels they have is the move without relabeling. A piece of
        // architecture does not leave it to become clutter: as a wall it pays for its shape
        // in full, as an object the `unknown` cap binds on it would not (the piece of wall
        // below a window, cut out as a `rug`).
        let into_clutter = self.architecture.contains(&saved_label_a)
            && self.slots[b].alive
            && !self.architecture.contains(&self.slots[b].label)
            && self.unexplained(&self.slots[b].leaves);
        let skip = (relabel && !relabeled) || into_clutter;
        let evaluated: Vec<Committed> = if skip {
            Vec::new()
        } else {
            touched.iter().map(|&i| if self.slots[i].alive { self.evaluate(i) } else { Committed::default() }).collect()
        };
        let gain = if skip { f64::NAN } else { before - evaluated.iter().map(|c| c.energy).sum::<f64>() };
        if keep && gain.is_finite() {
            for (&i, c) in touched.iter().zip(evaluated) {
                self.committed[i] = c;
            }
            for &l in piece {
                self.owner[l] = b;
            }
        } else {
            for (i, slot) in saved {
                self.slots[i] = slot;
            }
            self.slots.truncate(saved_len);
            self.committed.truncate(saved_len);
        }
        gain.is_finite().then_some(gain)
    }
}

fn remove_sorted(leaves: &mut Vec<usize>, piece: &[usize]) {
    leaves.retain(|l| piece.binary_search(l).is_err());
}

fn insert_sorted(leaves: &mut Vec<usize>, piece: &[usize]) {
    leaves.extend_from_slice(piece);
    leaves.sort_unstable();
}
