//! Per-node confidence (confidence issue, item 1): how sure the grammar is of each node of
//! a parse, from the energy it minimises. For every object and group node, the parse is
//! changed at that node (or at a group and its objects together), the rest held fixed,
//! and each change's energy gap ΔE (Eq. 9, nats) is recorded ([`Evidence`]):
//! - an object: every other object label its parent's rule allows (an object over parts
//!   takes the new label's part label for its parts);
//! - a group: every other group label its parent allows over the same children, and, for
//!   its membership, each child moved to a sibling group or up to the parent, where their
//!   rules allow it;
//! - a group of objects and its objects at once: the group taken apart, its objects moved
//!   into one place of its level, or the group moved whole to another place under another
//!   label, its objects relabeled as the new rule needs ([`level_regroupings`]): the
//!   changes that reach errors of structure, a teacher's desk and chair parsed as a
//!   student's pair.
//!
//! A node's confidence is then a Boltzmann probability at temperature T: for its label,
//! `1 / (1 + Σ_a exp(−ΔE_a / T))` over the alternatives a; for a group, times each child's
//! probability of staying. T, one per kind of node, is fitted on held-out training scenes
//! ([`fit_temperature`], then an [`isotonic`] map; stored in the grammar as its
//! [`Calibration`]); without one, T = 1.
//! Holding the rest fixed makes each gap an upper bound on the gap to the best parse that
//! changes the node, and the calibration is what turns these gaps into probabilities.

use std::collections::BTreeMap;

use crate::descriptor::{shape_descriptor, LeafSamples, SHAPE_DIMS};
use crate::grammar::energy::union_box;
use crate::grammar::{Calibration, Grammar, LabelId, LabelKind, ParseNode};
use crate::mesh::Aabb;

/// Which temperature a node's confidence is taken at.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    /// The axiom: nothing else could stand in its place under one grammar.
    Root,
    /// A functional group: label and membership.
    Group,
    /// An object: its label.
    Object,
}

/// What the energy says about one node of a parse: the energy gap of each change made at
/// that node alone (positive: the change costs energy).
#[derive(Debug, Clone, PartialEq)]
pub struct Evidence {
    /// Object, group or root.
    pub role: Role,
    /// The node's label in the parse.
    pub label: LabelId,
    /// The other labels the node could take in its place, each with its ΔE.
    pub labels: Vec<(LabelId, f64)>,
    /// For a group, per node whose move would change its membership (a child moving out,
    /// a sibling or a sibling's child moving in), the gaps of those moves.
    pub moves: Vec<Membership>,
}

/// The moves of one node that bear on a group's membership.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Membership {
    /// ΔE of each move that would change the group (out of it, or into it).
    pub changing: Vec<f64>,
    /// ΔE of the node's other moves (between other places).
    pub other: Vec<f64>,
}

impl Membership {
    /// The probability that the node stays in (or out of) the group at temperature `t`.
    fn holds(&self, t: f64) -> f64 {
        let all = self.changing.iter().chain(&self.other);
        let m = all.clone().map(|d| -d / t).fold(0.0_f64, f64::max);
        let w = |gaps: &[f64]| gaps.iter().map(|d| (-d / t - m).exp()).sum::<f64>();
        let keep = (-m).exp() + w(&self.other);
        keep / (keep + w(&self.changing))
    }
}

/// A node's confidence: the probability that its label (and a group's membership) is
/// right, and the most likely other labels.
#[derive(Debug, Clone, PartialEq)]
pub struct NodeConfidence {
    /// Probability in [0, 1].
    pub p: f64,
    /// Up to [`ALTERNATIVES`] other labels, most likely first, with their probabilities.
    pub alternatives: Vec<(LabelId, f64)>,
}

/// How many alternative labels a node's confidence lists.
pub const ALTERNATIVES: usize = 3;

impl Evidence {
    /// The node's confidence at temperature `t`.
    pub fn confidence(&self, t: f64) -> NodeConfidence {
        let (p_label, mut alternatives) = boltzmann(&self.labels, t);
        let p_stay: f64 = self.moves.iter().map(|m| m.holds(t)).product();
        alternatives.truncate(ALTERNATIVES);
        NodeConfidence { p: (p_label * p_stay).clamp(0.0, 1.0), alternatives }
    }
}

/// The probability of the current choice against alternatives with gaps `gaps` at `t`, and
/// each alternative's probability, most likely first.
fn boltzmann(gaps: &[(LabelId, f64)], t: f64) -> (f64, Vec<(LabelId, f64)>) {
    // log-weights: the current choice 0, an alternative −ΔE/T; normalised stably.
    let m = gaps.iter().map(|(_, d)| -d / t).fold(0.0_f64, f64::max);
    let z = (-m).exp() + gaps.iter().map(|(_, d)| (-d / t - m).exp()).sum::<f64>();
    // A label reached by several changes (relabeled in place, or moved) sums them.
    let mut by_label: BTreeMap<LabelId, f64> = BTreeMap::new();
    for &(l, d) in gaps {
        *by_label.entry(l).or_default() += (-d / t - m).exp() / z;
    }
    let mut alternatives: Vec<(LabelId, f64)> = by_label.into_iter().collect();
    alternatives.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
    ((-m).exp() / z, alternatives)
}

/// A node's confidence under a calibration (temperature 1 and no map without one): the
/// probability at the role's temperature, through its isotonic map; the alternatives
/// scaled to share what the map leaves to them.
pub fn calibrated(e: &Evidence, calibration: Option<&Calibration>) -> NodeConfidence {
    let (t, map) = match (calibration, e.role) {
        (None, _) | (Some(_), Role::Root) => return e.confidence(1.0),
        (Some(c), Role::Object) => (c.object_temperature, &c.object_map),
        (Some(c), Role::Group) => (c.group_temperature, &c.group_map),
    };
    let mut c = e.confidence(t);
    let p = apply_map(map, c.p);
    let (rest, budget) = ((1.0 - c.p).max(f64::MIN_POSITIVE), 1.0 - p);
    for a in &mut c.alternatives {
        a.1 = (a.1 / rest * budget).clamp(0.0, 1.0);
    }
    // 1 − p of a confident node is inexact in floating point: never list more than it.
    let listed: f64 = c.alternatives.iter().map(|a| a.1).sum();
    if listed > budget {
        c.alternatives.iter_mut().for_each(|a| a.1 *= budget / listed);
    }
    c.p = p;
    c
}

/// Each node's confidence under `g`'s calibration, in pre-order; `None` for part nodes,
/// which fold into their objects.
pub fn confidences(g: &Grammar, samples: &[LeafSamples], tree: &ParseNode) -> Vec<Option<NodeConfidence>> {
    evidence(g, samples, tree).into_iter().map(|e| e.map(|e| calibrated(&e, g.calibration.as_ref()))).collect()
}

/// An isotonic map applied to `p`: linear between its points, and beyond them linear to
/// (0, 0) and to (1, 1), so that it is strictly increasing: a more confident node stays
/// more confident (the review queue's order, AUROC), the least confident most of all;
/// the identity when empty.
pub fn apply_map(map: &[[f64; 2]], p: f64) -> f64 {
    let (Some(&first), Some(&last)) = (map.first(), map.last()) else { return p };
    // Through a and b, or at `at`'s value where they share their first coordinate.
    let line = |a: [f64; 2], b: [f64; 2], at: [f64; 2]| {
        if b[0] - a[0] <= 0.0 {
            at[1]
        } else {
            a[1] + (b[1] - a[1]) * (p - a[0]) / (b[0] - a[0])
        }
    };
    if p <= first[0] {
        return line([0.0, 0.0], first, first);
    }
    if p >= last[0] {
        return line(last, [1.0, 1.0], last);
    }
    let k = map.partition_point(|q| q[0] <= p);
    line(map[k - 1], map[k], map[k])
}

/// Smoothed targets for fitting probabilities to outcomes: a right node counts as
/// (N₊ + ½) / (N₊ + 1) right, a wrong one as ½ / (N₋ + 1) (the posterior mean under
/// Jeffreys' prior, as Platt 1999 smooths with a uniform one). A fit on nodes that were all
/// right then stays short of certainty, instead of driving the temperature to zero and
/// every confidence to exactly 1, which would leave nothing to rank.
fn targets(right: impl Iterator<Item = bool> + Clone) -> (f64, f64) {
    let n_right = right.clone().filter(|&r| r).count() as f64;
    let n_wrong = right.filter(|&r| !r).count() as f64;
    ((n_right + 0.5) / (n_right + 1.0), 0.5 / (n_wrong + 1.0))
}

/// The isotonic regression of `right` (as smoothed [`targets`]) on `p` (pool adjacent
/// violators): one point per block of the fit, at its mean probability and its share right.
pub fn isotonic(nodes: &[(f64, bool)]) -> Vec<[f64; 2]> {
    let (t_right, t_wrong) = targets(nodes.iter().map(|n| n.1));
    let mut sorted: Vec<(f64, bool)> = nodes.to_vec();
    sorted.sort_by(|a, b| a.0.total_cmp(&b.0));
    // Blocks of (Σ p, Σ target, count).
    let mut blocks: Vec<(f64, f64, f64)> = Vec::new();
    for (p, right) in sorted {
        blocks.push((p, if right { t_right } else { t_wrong }, 1.0));
        while blocks.len() >= 2 {
            let (b, a) = (blocks[blocks.len() - 1], blocks[blocks.len() - 2]);
            if a.1 / a.2 < b.1 / b.2 {
                break;
            }
            blocks.pop();
            *blocks.last_mut().expect("two blocks") = (a.0 + b.0, a.1 + b.1, a.2 + b.2);
        }
    }
    blocks.iter().map(|&(p, r, n)| [p / n, r / n]).collect()
}

/// Each node's [`Evidence`] in pre-order; `None` for part nodes.
pub fn evidence(g: &Grammar, samples: &[LeafSamples], tree: &ParseNode) -> Vec<Option<Evidence>> {
    let mut out = Vec::new();
    out.push(Some(Evidence { role: Role::Root, label: tree.label, labels: Vec::new(), moves: Vec::new() }));
    visit_children(g, samples, tree, Vec::new(), &mut out);
    out
}

/// What a change made elsewhere implies for one node below the level being visited, named
/// by its path from there (child indices): a label it would take, or a change of a group's
/// membership.
#[derive(Debug, Clone)]
enum Implied {
    Label(LabelId, f64),
    Membership(Membership),
}

/// Visits the children of `parent`; `implied` holds what changes made above imply for the
/// nodes below it, each by its path from `parent`.
fn visit_children(
    g: &Grammar,
    samples: &[LeafSamples],
    parent: &ParseNode,
    implied: Vec<(Vec<usize>, Implied)>,
    out: &mut Vec<Option<Evidence>>,
) {
    if parent.children.is_empty() {
        return;
    }
    let ctx = Parent::new(g, samples, parent);
    let level = Level::new(g, samples, parent);
    let moves = level_moves(g, samples, &ctx, &level);
    let mut implied = implied;
    implied.extend(moves.iter().filter_map(|m| {
        let path = match m.from {
            Place::Parent => vec![m.k],
            Place::Group(h) => vec![h, m.k],
        };
        (m.label != level.children_of(m.from)[m.k].label).then_some((path, Implied::Label(m.label, m.gap)))
    }));
    implied.extend(level_regroupings(g, samples, &ctx, &level));
    for (i, c) in parent.children.iter().enumerate() {
        let mut here = Vec::new();
        let mut below = Vec::new();
        for (path, what) in implied.iter().filter(|(path, _)| path[0] == i) {
            if path.len() == 1 {
                here.push(what.clone());
            } else {
                below.push((path[1..].to_vec(), what.clone()));
            }
        }
        let e = match g.labels[c.label].kind {
            LabelKind::Object => {
                let mut e = object_evidence(g, samples, &ctx, i, c);
                e.labels.extend(here.into_iter().filter_map(|w| match w {
                    Implied::Label(l, d) => (l != c.label).then_some((l, d)),
                    Implied::Membership(_) => None,
                }));
                Some(e)
            }
            LabelKind::Group | LabelKind::Axiom => {
                let mut memberships = membership(&moves, i);
                let mut labels = Vec::new();
                for w in here {
                    match w {
                        Implied::Membership(m) => memberships.push(m),
                        Implied::Label(l, d) => labels.push((l, d)),
                    }
                }
                let (mut e, children) = group_evidence(g, samples, &ctx, i, c, memberships);
                e.labels.extend(labels);
                below.extend(children.into_iter().map(|(k, l, d)| (vec![k], Implied::Label(l, d))));
                Some(e)
            }
            LabelKind::Part => None,
        };
        out.push(e);
        visit_children(g, samples, c, below, out);
    }
}

/// A parent node's energy as its children change (a label, a box, one child more or
/// less): its children's right-hand positions and boxes, the pair sum updated by
/// the pairs of the changed children only.
struct Parent<'a> {
    g: &'a Grammar,
    label: LabelId,
    log_shape: f64,
    children: Vec<(LabelId, Aabb)>,
    positions: Vec<usize>,
    counts: Vec<usize>,
    pair_sum: f64,
}

impl<'a> Parent<'a> {
    fn new(g: &'a Grammar, samples: &[LeafSamples], node: &ParseNode) -> Parent<'a> {
        let rule = g.rules[node.label].as_ref().expect("a node with children has a rule");
        let children: Vec<(LabelId, Aabb)> = node.children.iter().map(|c| (c.label, union_box(samples, &c.leaves))).collect();
        let positions: Vec<usize> = children.iter().map(|(l, _)| rule.position(*l).expect("valid parse")).collect();
        let mut counts = vec![0usize; rule.rhs.len()];
        positions.iter().for_each(|&p| counts[p] += 1);
        let placed: Vec<(usize, Aabb)> = positions.iter().zip(&children).map(|(&p, (_, b))| (p, *b)).collect();
        let descriptor = shape_descriptor(samples, &node.leaves);
        Parent {
            g,
            label: node.label,
            log_shape: g.log_shape(node.label, &descriptor),
            pair_sum: g.pairs_sum(node.label, &placed),
            children,
            positions,
            counts,
        }
    }

    /// Σ of the pair terms' logs over the ordered pairs holding child `i`, were it at position `p`.
    fn pairs_of(&self, i: usize, p: usize) -> f64 {
        let bi = &self.children[i].1;
        let mut sum = 0.0;
        for (j, (_, bj)) in self.children.iter().enumerate() {
            if j != i {
                let pj = self.positions[j];
                sum += self.g.log_pairs_both(self.label, p, pj, bi, bj);
            }
        }
        sum
    }

    /// The parent's energy with child `i` relabeled `label`, or `None` where its rule does
    /// not allow that label.
    fn energy_with(&self, i: usize, label: LabelId) -> Option<f64> {
        let rule = self.g.rules[self.label].as_ref()?;
        let p = rule.position(label)?;
        let old = self.positions[i];
        let mut counts = self.counts.clone();
        counts[old] -= 1;
        counts[p] += 1;
        let pair_sum = self.pair_sum - self.pairs_of(i, old) + self.pairs_of(i, p);
        let n = self.children.len();
        Some(self.g.energy_by_basis_given_shape(self.label, self.log_shape, n, &counts, pair_sum).total())
    }

    /// The parent's energy as it is.
    fn energy(&self) -> f64 {
        let n = self.children.len();
        self.g.energy_by_basis_given_shape(self.label, self.log_shape, n, &self.counts, self.pair_sum).total()
    }

    /// The parent's energy with some children's boxes `changed`, children `removed` gone and
    /// children `added` (label, box), or `None` where its rule does not allow an added label.
    /// Its descriptor is the same (the leaves below it do not change), and only the pairs
    /// holding a changed child are scored again: O(changed × children), so a level of
    /// hundreds of nodes stays cheap.
    fn energy_after(&self, changed: &[(usize, Aabb)], removed: &[usize], added: &[(LabelId, Aabb)]) -> Option<f64> {
        let rule = self.g.rules[self.label].as_ref()?;
        let ls = |a: &(usize, Aabb), b: &(usize, Aabb)| self.g.log_pairs_one(self.label, a.0, b.0, &a.1, &b.1);
        let is_touched = |j: usize| removed.contains(&j) || changed.iter().any(|c| c.0 == j);
        let untouched: Vec<(usize, Aabb)> =
            (0..self.children.len()).filter(|&j| !is_touched(j)).map(|j| (self.positions[j], self.children[j].1)).collect();
        // Σ over ordered pairs holding at least one of `touched`, the rest being `untouched`.
        let pairs = |touched: &[(usize, Aabb)]| -> f64 {
            let mut sum = 0.0;
            for (i, t) in touched.iter().enumerate() {
                sum += untouched.iter().map(|u| ls(t, u) + ls(u, t)).sum::<f64>();
                sum += touched.iter().enumerate().filter(|(j, _)| *j != i).map(|(_, u)| ls(t, u)).sum::<f64>();
            }
            sum
        };
        let before: Vec<(usize, Aabb)> = changed
            .iter()
            .map(|&(i, _)| i)
            .chain(removed.iter().copied())
            .map(|i| (self.positions[i], self.children[i].1))
            .collect();
        let mut after: Vec<(usize, Aabb)> = changed.iter().map(|&(i, b)| (self.positions[i], b)).collect();
        let mut counts = self.counts.clone();
        let mut n = self.children.len();
        for &r in removed {
            counts[self.positions[r]] -= 1;
            n -= 1;
        }
        for &(label, b) in added {
            let p = rule.position(label)?;
            counts[p] += 1;
            n += 1;
            after.push((p, b));
        }
        let pair_sum = self.pair_sum - pairs(&before) + pairs(&after);
        Some(self.g.energy_by_basis_given_shape(self.label, self.log_shape, n, &counts, pair_sum).total())
    }
}

/// The energy of an object node and its parts under `label`; `None` where the object has
/// parts and `label` has no part label.
fn object_energy(
    g: &Grammar,
    samples: &[LeafSamples],
    node: &ParseNode,
    descriptor: &[f64; SHAPE_DIMS],
    label: LabelId,
) -> Option<f64> {
    if node.children.is_empty() {
        return Some(g.leaf_energy(label, descriptor).total());
    }
    let part = g.part_label(label)?;
    let parts: Vec<(LabelId, Aabb)> = node.children.iter().map(|c| (part, union_box(samples, &c.leaves))).collect();
    let own = g.node_energy(label, descriptor, &parts)?.total();
    let below: f64 = node.children.iter().map(|c| g.leaf_energy(part, &shape_descriptor(samples, &c.leaves)).total()).sum();
    Some(own + below)
}

fn object_evidence(g: &Grammar, samples: &[LeafSamples], parent: &Parent, i: usize, node: &ParseNode) -> Evidence {
    let descriptor = shape_descriptor(samples, &node.leaves);
    let here = object_energy(g, samples, node, &descriptor, node.label).unwrap_or(f64::INFINITY)
        + parent.energy_with(i, node.label).unwrap_or(f64::INFINITY);
    let labels = (0..g.labels.len())
        .filter(|&a| a != node.label && g.labels[a].kind == LabelKind::Object)
        .filter_map(|a| {
            let e = object_energy(g, samples, node, &descriptor, a)? + parent.energy_with(i, a)?;
            let gap = e - here;
            gap.is_finite().then_some((a, gap))
        })
        .collect();
    Evidence { role: Role::Object, label: node.label, labels, moves: Vec::new() }
}

/// An object node's energy under each label (`None` for labels that are not objects' and
/// where it has parts and the label has no part label).
fn object_energies(g: &Grammar, samples: &[LeafSamples], node: &ParseNode) -> Vec<Option<f64>> {
    let d = shape_descriptor(samples, &node.leaves);
    (0..g.labels.len())
        .map(|b| (g.labels[b].kind == LabelKind::Object).then(|| object_energy(g, samples, node, &d, b)).flatten())
        .collect()
}

/// Of the labels `allowed`, the one of least energy in `energies`, with its energy change
/// from `current`.
fn best_allowed(energies: &[Option<f64>], current: LabelId, allowed: impl Fn(LabelId) -> bool) -> Option<(LabelId, f64)> {
    let now = energies[current]?;
    (0..energies.len()).filter(|&b| allowed(b)).filter_map(|b| Some((b, energies[b]? - now))).min_by(|x, y| x.1.total_cmp(&y.1))
}

/// A group's evidence, and the relabelings of its children its own alternatives imply
/// (child index, new label, ΔE of the whole change).
fn group_evidence(
    g: &Grammar,
    samples: &[LeafSamples],
    parent: &Parent,
    i: usize,
    node: &ParseNode,
    moves: Vec<Membership>,
) -> (Evidence, Vec<(usize, LabelId, f64)>) {
    let descriptor = shape_descriptor(samples, &node.leaves);
    let boxes: Vec<Aabb> = node.children.iter().map(|c| union_box(samples, &c.leaves)).collect();
    let kids: Vec<(LabelId, Aabb)> = node.children.iter().zip(&boxes).map(|(c, b)| (c.label, *b)).collect();
    let here = g.node_energy(node.label, &descriptor, &kids).map_or(f64::INFINITY, |e| e.total())
        + parent.energy_with(i, node.label).unwrap_or(f64::INFINITY);
    // Each object child's energy under each object label, for alternatives whose rule does
    // not allow its label: it takes the best one the rule allows.
    let object_energies: Vec<Option<Vec<Option<f64>>>> = node
        .children
        .iter()
        .map(|c| (g.labels[c.label].kind == LabelKind::Object).then(|| object_energies(g, samples, c)))
        .collect();
    let mut labels = Vec::new();
    let mut children_relabeled = Vec::new();
    for a in (0..g.labels.len()).filter(|&a| a != node.label && g.labels[a].kind == LabelKind::Group) {
        let Some(rule) = g.rules[a].as_ref() else { continue };
        let mut relabeled = kids.clone();
        let mut change = 0.0;
        let mut changed = Vec::new();
        let mut ok = true;
        for (k, c) in node.children.iter().enumerate() {
            if rule.position(c.label).is_some() {
                continue;
            }
            match object_energies[k].as_ref().and_then(|e| best_allowed(e, c.label, |b| rule.position(b).is_some())) {
                Some((b, d)) => {
                    relabeled[k].0 = b;
                    change += d;
                    changed.push((k, b));
                }
                None => ok = false,
            }
        }
        let energy = ok.then(|| Some(g.node_energy(a, &descriptor, &relabeled)?.total() + parent.energy_with(i, a)?)).flatten();
        let Some(gap) = energy.map(|e| e + change - here).filter(|gap| gap.is_finite()) else { continue };
        labels.push((a, gap));
        children_relabeled.extend(changed.into_iter().map(|(k, b)| (k, b, gap)));
    }
    (Evidence { role: Role::Group, label: node.label, labels, moves }, children_relabeled)
}

/// Where a node sits at one level of the parse: directly under the parent, or under its
/// `h`-th child, a group.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
enum Place {
    Parent,
    Group(usize),
}

/// One node moved at a level: from `from` (the `k`-th child there) to `to`, there
/// labeled `label` (an object may change its label as it moves), with its ΔE.
#[derive(Debug, Clone, Copy)]
struct Move {
    from: Place,
    k: usize,
    to: Place,
    label: LabelId,
    gap: f64,
}

/// The energy of a group node over other children (label and leaves each), so over other
/// leaves, and its box.
fn group_energy(g: &Grammar, samples: &[LeafSamples], label: LabelId, children: &[(LabelId, &[usize])]) -> Option<(f64, Aabb)> {
    let mut leaves: Vec<usize> = children.iter().flat_map(|c| c.1.iter().copied()).collect();
    leaves.sort_unstable();
    let kids: Vec<(LabelId, Aabb)> = children.iter().map(|&(l, ls)| (l, union_box(samples, ls))).collect();
    let e = g.node_energy(label, &shape_descriptor(samples, &leaves), &kids)?.total();
    Some((e, union_box(samples, &leaves)))
}

/// One level of a parse: a parent's children and its groups' children, the places a node
/// may move between, and each group's energy as it is.
struct Level<'a> {
    g: &'a Grammar,
    node: &'a ParseNode,
    /// The parent itself, then each of its groups that has children.
    places: Vec<Place>,
    /// Per child of the parent, its energy where it is a group among `places`.
    group_here: Vec<Option<f64>>,
}

impl<'a> Level<'a> {
    fn new(g: &'a Grammar, samples: &[LeafSamples], node: &'a ParseNode) -> Level<'a> {
        let groups: Vec<usize> = (0..node.children.len())
            .filter(|&h| g.labels[node.children[h].label].kind == LabelKind::Group && !node.children[h].children.is_empty())
            .collect();
        let group_here = (0..node.children.len())
            .map(|h| {
                let c = &node.children[h];
                groups.contains(&h).then(|| group_energy(g, samples, c.label, &kids_of(c)).map(|e| e.0)).flatten()
            })
            .collect();
        let places = std::iter::once(Place::Parent).chain(groups.iter().map(|&h| Place::Group(h))).collect();
        Level { g, node, places, group_here }
    }

    fn children_of(&self, place: Place) -> &'a [ParseNode] {
        match place {
            Place::Parent => &self.node.children,
            Place::Group(h) => &self.node.children[h].children,
        }
    }

    fn allows(&self, place: Place, label: LabelId) -> bool {
        let at = match place {
            Place::Parent => self.node.label,
            Place::Group(h) => self.node.children[h].label,
        };
        self.g.rules[at].as_ref().is_some_and(|r| r.position(label).is_some())
    }
}

/// The children of a node as (label, leaves), as [`group_energy`] takes them.
fn kids_of(node: &ParseNode) -> Vec<(LabelId, &[usize])> {
    node.children.iter().map(|c| (c.label, c.leaves.as_slice())).collect()
}

/// Every single move at the level below `parent`: each child of the parent and each child
/// of its groups moved to any other of those places whose rule allows its label (a group
/// never into itself, and never emptied), with the ΔE of the nodes it changes: the two
/// places and the parent (whose children's boxes change).
fn level_moves(g: &Grammar, samples: &[LeafSamples], parent: &Parent, level: &Level) -> Vec<Move> {
    if level.places.len() < 2 {
        return Vec::new();
    }
    let p_node = level.node;
    let parent_here = parent.energy();
    let group_here = &level.group_here;
    let children_of = |place: Place| level.children_of(place);
    let allows = |place: Place, label: LabelId| level.allows(place, label);
    let places = &level.places;
    let mut moves = Vec::new();
    for &from in places {
        for (k, moved) in children_of(from).iter().enumerate() {
            if matches!(from, Place::Group(_)) && children_of(from).len() < 2 {
                continue;
            }
            // The labels it may take where it goes, with the change in its own energy: an
            // object any object label, a group its own.
            let relabels: Vec<(LabelId, f64)> = if g.labels[moved.label].kind == LabelKind::Object {
                let d = shape_descriptor(samples, &moved.leaves);
                match object_energy(g, samples, moved, &d, moved.label) {
                    Some(e0) => (0..g.labels.len())
                        .filter(|&a| g.labels[a].kind == LabelKind::Object)
                        .filter_map(|a| Some((a, object_energy(g, samples, moved, &d, a)? - e0)))
                        .collect(),
                    None => Vec::new(),
                }
            } else {
                vec![(moved.label, 0.0)]
            };
            // Group h's energy before and after it loses the moved node (`None`) or gains
            // it under a label, and its new box.
            let resized = |h: usize, gained: Option<LabelId>| -> Option<(f64, f64, (usize, Aabb))> {
                let mut kids: Vec<(LabelId, &[usize])> =
                    p_node.children[h].children.iter().map(|c| (c.label, c.leaves.as_slice())).collect();
                match gained {
                    Some(label) => kids.push((label, &moved.leaves)),
                    None => {
                        kids.remove(k);
                    }
                }
                let (e1, b) = group_energy(g, samples, p_node.children[h].label, &kids)?;
                Some((group_here[h]?, e1, (h, b)))
            };
            // The group it leaves is the same whatever it becomes.
            let left = match from {
                Place::Parent => None,
                Place::Group(h) => match resized(h, None) {
                    Some(r) => Some(r),
                    None => continue,
                },
            };
            for &to in places {
                if to == from || to == Place::Group(k) && from == Place::Parent {
                    continue;
                }
                for &(label, own_gap) in relabels.iter().filter(|(a, _)| allows(to, *a)) {
                    let entered = match to {
                        Place::Parent => None,
                        Place::Group(h) => match resized(h, Some(label)) {
                            Some(r) => Some(r),
                            None => continue,
                        },
                    };
                    let places_changed = left.iter().chain(entered.iter());
                    let before = places_changed.clone().fold(parent_here, |e, r| e + r.0);
                    let after = places_changed.clone().fold(0.0, |e, r| e + r.1);
                    let changed: Vec<(usize, Aabb)> = places_changed.map(|r| r.2).collect();
                    let added: Vec<(LabelId, Aabb)> =
                        (to == Place::Parent).then(|| (label, union_box(samples, &moved.leaves))).into_iter().collect();
                    let removed: Vec<usize> = (from == Place::Parent).then_some(k).into_iter().collect();
                    let Some(parent_after) = parent.energy_after(&changed, &removed, &added) else { continue };
                    let gap = after + parent_after - before + own_gap;
                    if gap.is_finite() {
                        moves.push(Move { from, k, to, label, gap });
                    }
                }
            }
        }
    }
    moves
}

/// What becomes of a group of objects in a [`level_regroupings`] change: taken apart, its
/// objects moved into a place, or moved whole to another place under another label.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Regroup {
    Apart,
    As(LabelId),
}

/// Every group of objects at the level below `parent` changed with its objects at once:
/// taken apart, its objects moved together to one place of the level (the parent, a
/// group, or the place the group was in), or moved whole to another place under another
/// group label; its objects relabeled, each to the label the new rule allows that fits its
/// shape best. Each has the ΔE of the nodes it changes: the group, its objects, the places
/// it leaves and enters, and the parent. This reaches errors no single move can: a
/// teacher's desk and chair parsed as a student's desk pair go to the teacher area as what
/// they are, or become the teacher area where there is none. What each implies, by path
/// from `parent`: the objects' and the group's new labels, and the membership of the group
/// and of the places whose leaves change.
fn level_regroupings(g: &Grammar, samples: &[LeafSamples], parent: &Parent, level: &Level) -> Vec<(Vec<usize>, Implied)> {
    let p_node = level.node;
    let parent_here = parent.energy();
    let mut implied = Vec::new();
    for &from in &level.places {
        for (k, group) in level.children_of(from).iter().enumerate() {
            let objects_only = group.children.iter().all(|c| g.labels[c.label].kind == LabelKind::Object);
            if g.labels[group.label].kind != LabelKind::Group || group.children.is_empty() || !objects_only {
                continue;
            }
            let Some((group_here, _)) = group_energy(g, samples, group.label, &kids_of(group)) else { continue };
            let energies: Vec<Vec<Option<f64>>> = group.children.iter().map(|c| object_energies(g, samples, c)).collect();
            // The change's ΔE and its objects' labels.
            let change = |to: Place, regroup: Regroup| -> Option<(Vec<LabelId>, f64)> {
                let allowed = |l: LabelId| match regroup {
                    Regroup::Apart => level.allows(to, l),
                    Regroup::As(a) => g.rules[a].as_ref().is_some_and(|r| r.position(l).is_some()),
                };
                let mut labels = Vec::new();
                let mut after = 0.0;
                for (c, e) in group.children.iter().zip(&energies) {
                    let (l, d) = best_allowed(e, c.label, allowed)?;
                    labels.push(l);
                    after += d;
                }
                let objects: Vec<(LabelId, &[usize])> =
                    labels.iter().zip(&group.children).map(|(&l, c)| (l, c.leaves.as_slice())).collect();
                // What enters `to`: the objects, or the group under its new label.
                let entering: Vec<(LabelId, &[usize])> = match regroup {
                    Regroup::Apart => objects,
                    Regroup::As(a) => {
                        after += group_energy(g, samples, a, &objects)?.0;
                        vec![(a, group.leaves.as_slice())]
                    }
                };
                let mut before = parent_here + group_here;
                let (mut changed, mut removed, mut added) = (Vec::new(), Vec::new(), Vec::new());
                if from == Place::Parent {
                    removed.push(k);
                }
                // A place among the parent's groups that loses the group or gains what enters.
                let mut resize = |h: usize, kids: Vec<(LabelId, &[usize])>| -> Option<()> {
                    before += level.group_here[h]?;
                    if kids.is_empty() {
                        removed.push(h);
                    } else {
                        let (e, b) = group_energy(g, samples, p_node.children[h].label, &kids)?;
                        after += e;
                        changed.push((h, b));
                    }
                    Some(())
                };
                if let Place::Group(h) = from {
                    let mut kids = kids_of(&p_node.children[h]);
                    kids.remove(k);
                    if to == from {
                        kids.extend(entering.iter().copied());
                    }
                    resize(h, kids)?;
                }
                match to {
                    Place::Parent => added.extend(entering.iter().map(|&(l, leaves)| (l, union_box(samples, leaves)))),
                    Place::Group(h) if to != from => {
                        let mut kids = kids_of(&p_node.children[h]);
                        kids.extend(entering.iter().copied());
                        resize(h, kids)?;
                    }
                    Place::Group(_) => {}
                }
                let gap = after + parent.energy_after(&changed, &removed, &added)? - before;
                gap.is_finite().then_some((labels, gap))
            };
            // Taken apart anywhere but into itself; moved whole under another label
            // anywhere else (in place, a relabeling is the group's own evidence).
            let mut options: Vec<(Place, Regroup)> = level
                .places
                .iter()
                .filter(|&&to| !(from == Place::Parent && to == Place::Group(k)))
                .map(|&to| (to, Regroup::Apart))
                .collect();
            for &to in level.places.iter().filter(|&&to| to != from && !(from == Place::Parent && to == Place::Group(k))) {
                let others = (0..g.labels.len()).filter(|&a| a != group.label && g.labels[a].kind == LabelKind::Group);
                options.extend(others.filter(|&a| level.allows(to, a)).map(|a| (to, Regroup::As(a))));
            }
            let changes: Vec<(Place, Regroup, Vec<LabelId>, f64)> = options
                .into_iter()
                .filter_map(|(to, regroup)| change(to, regroup).map(|(labels, gap)| (to, regroup, labels, gap)))
                .collect();
            if changes.is_empty() {
                continue;
            }
            let at = |rest: &[usize]| -> Vec<usize> {
                let head = match from {
                    Place::Parent => vec![k],
                    Place::Group(h) => vec![h, k],
                };
                head.into_iter().chain(rest.iter().copied()).collect()
            };
            let mut apart = Vec::new();
            for (_, regroup, labels, gap) in &changes {
                for (j, (&l, c)) in labels.iter().zip(&group.children).enumerate() {
                    if l != c.label {
                        implied.push((at(&[j]), Implied::Label(l, *gap)));
                    }
                }
                match regroup {
                    Regroup::As(a) => implied.push((at(&[]), Implied::Label(*a, *gap))),
                    Regroup::Apart => apart.push(*gap),
                }
            }
            if !apart.is_empty() {
                implied.push((at(&[]), Implied::Membership(Membership { changing: apart, other: Vec::new() })));
            }
            // A group of the level holds other leaves when exactly one of leaving and
            // entering is it.
            for &place in &level.places {
                let Place::Group(h) = place else { continue };
                let (changing, other): (Vec<_>, Vec<_>) = changes.iter().partition(|c| (from == place) != (c.0 == place));
                if !changing.is_empty() {
                    let m = Membership {
                        changing: changing.iter().map(|c| c.3).collect(),
                        other: other.iter().map(|c| c.3).collect(),
                    };
                    implied.push((vec![h], Implied::Membership(m)));
                }
            }
        }
    }
    implied
}

/// The moves that bear on the membership of group `i`: per moved node, the moves that
/// change the group (out of it, into it) against its other moves.
fn membership(moves: &[Move], i: usize) -> Vec<Membership> {
    let mut by_node: BTreeMap<(Place, usize), Membership> = BTreeMap::new();
    let group = Place::Group(i);
    for m in moves {
        // The group itself moving into a sibling changes where it is, not what it holds.
        if m.from == Place::Parent && m.k == i {
            continue;
        }
        let entry = by_node.entry((m.from, m.k)).or_default();
        if m.from == group || m.to == group {
            entry.changing.push(m.gap);
        } else {
            entry.other.push(m.gap);
        }
    }
    by_node.into_values().filter(|m| !m.changing.is_empty()).collect()
}

/// The temperature that maximises the likelihood of `right` (as smoothed [`targets`]) under the
/// confidences the evidence gives at it (a search over log T, 10⁻² to 10⁴ nats); 1 with
/// nothing to fit.
pub fn fit_temperature(nodes: &[(&Evidence, bool)]) -> f64 {
    if nodes.is_empty() {
        return 1.0;
    }
    let (t_right, t_wrong) = targets(nodes.iter().map(|n| n.1));
    let nll = |log_t: f64| {
        let t = log_t.exp();
        nodes
            .iter()
            .map(|(e, right)| {
                let p = e.confidence(t).p.clamp(1e-12, 1.0 - 1e-12);
                let y = if *right { t_right } else { t_wrong };
                -(y * p.ln() + (1.0 - y) * (1.0 - p).ln())
            })
            .sum::<f64>()
    };
    // A grid, then golden-section search around its best point.
    let (lo, hi, steps) = (-2.0 * std::f64::consts::LN_10, 4.0 * std::f64::consts::LN_10, 60);
    let step = (hi - lo) / steps as f64;
    let best = (0..=steps).map(|k| lo + k as f64 * step).min_by(|a, b| nll(*a).total_cmp(&nll(*b))).expect("a grid");
    let (mut a, mut b) = ((best - step).max(lo), (best + step).min(hi));
    let phi = (5.0_f64.sqrt() - 1.0) / 2.0;
    for _ in 0..40 {
        let (c, d) = (b - phi * (b - a), a + phi * (b - a));
        if nll(c) < nll(d) {
            b = d;
        } else {
            a = c;
        }
    }
    ((a + b) / 2.0).exp()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_isotonic_map_pools_violators_and_interpolates() {
        // Three right, one wrong: smoothed targets 7/8 and 1/4. 0.2 right, 0.4 wrong: they
        // pool to (7/8 + 1/4) / 2 = 9/16 at 0.3; 0.6 and 0.8 right: equal, they pool to 7/8
        // at 0.7 (a map stays short where many nodes agree).
        let map = isotonic(&[(0.4, false), (0.2, true), (0.6, true), (0.8, true)]);
        assert_eq!(map.len(), 2);
        let near = |a: f64, b: f64| (a - b).abs() < 1e-12;
        assert!(near(map[0][0], 0.3) && near(map[0][1], 9.0 / 16.0) && near(map[1][0], 0.7) && near(map[1][1], 0.875));
        // Between the points, linear; beyond them, linear to (0, 0) and to (1, 1).
        assert!(near(apply_map(&map, 0.45), 9.0 / 16.0 + (0.875 - 9.0 / 16.0) * 0.15 / 0.4));
        assert!(near(apply_map(&map, 0.1), 9.0 / 16.0 / 3.0));
        assert!(near(apply_map(&map, 0.95), 0.875 + 0.125 * 0.25 / 0.3));
        assert_eq!(apply_map(&map, 1.0), 1.0);
        assert_eq!(apply_map(&[], 0.3), 0.3);
        // A map whose last point is at 1 ends there: a saturated node gets that point's share.
        assert_eq!(apply_map(&[[0.5, 0.4], [1.0, 0.99]], 1.0), 0.99);
    }

    #[test]
    fn a_map_fitted_on_right_nodes_only_keeps_their_order_short_of_certainty() {
        // Ten right nodes: one block at their mean, 10.5/11 right; more confident stays
        // more confident, and none but p = 1 is certain.
        let nodes: Vec<(f64, bool)> = (0..10).map(|k| (0.9 + 0.01 * k as f64, true)).collect();
        let map = isotonic(&nodes);
        assert_eq!(map.len(), 1);
        assert!((map[0][1] - 10.5 / 11.0).abs() < 1e-12);
        let mapped: Vec<f64> = nodes.iter().map(|n| apply_map(&map, n.0)).collect();
        assert!(mapped.windows(2).all(|w| w[0] < w[1] && w[1] < 1.0), "{mapped:?}");
    }

    fn object(labels: Vec<(LabelId, f64)>) -> Evidence {
        Evidence { role: Role::Object, label: 0, labels, moves: Vec::new() }
    }

    #[test]
    fn confidence_is_the_boltzmann_probability_of_the_gaps() {
        // Gaps 1 and 2 nats at T = 1: p = 1 / (1 + e⁻¹ + e⁻²).
        let c = object(vec![(1, 1.0), (2, 2.0)]).confidence(1.0);
        let z = 1.0 + (-1.0f64).exp() + (-2.0f64).exp();
        assert!((c.p - 1.0 / z).abs() < 1e-12);
        assert_eq!(c.alternatives.iter().map(|a| a.0).collect::<Vec<_>>(), vec![1, 2]);
        assert!((c.alternatives[0].1 - (-1.0f64).exp() / z).abs() < 1e-12);
        // At T = 2 the same gaps count half as much.
        let z2 = 1.0 + (-0.5f64).exp() + (-1.0f64).exp();
        assert!((object(vec![(1, 1.0), (2, 2.0)]).confidence(2.0).p - 1.0 / z2).abs() < 1e-12);
        // No alternative: certain. A much better alternative: near zero, without overflow.
        assert_eq!(object(vec![]).confidence(1.0).p, 1.0);
        let c = object(vec![(1, -2000.0)]).confidence(1.0);
        assert!(c.p < 1e-300 && (c.alternatives[0].1 - 1.0).abs() < 1e-12);
    }

    #[test]
    fn a_group_is_as_sure_as_its_label_times_each_child_staying() {
        // Label: one alternative at gap 0 (1/2). A child that may move out at gap 0 (1/2);
        // an outsider that may move in at gap 1, or elsewhere at gap 1 (stays out with
        // (1 + e⁻¹) / (1 + 2e⁻¹)).
        let moves = vec![Membership { changing: vec![0.0], other: vec![] }, Membership { changing: vec![1.0], other: vec![1.0] }];
        let e = Evidence { role: Role::Group, label: 0, labels: vec![(1, 0.0)], moves };
        let w = (-1.0f64).exp();
        let expected = 0.5 * 0.5 * ((1.0 + w) / (1.0 + 2.0 * w));
        assert!((e.confidence(1.0).p - expected).abs() < 1e-12);
    }

    #[test]
    fn at_most_three_alternatives_are_listed() {
        let c = object((1..8).map(|l| (l, l as f64)).collect()).confidence(1.0);
        assert_eq!(c.alternatives.len(), ALTERNATIVES);
    }

    #[test]
    fn the_fitted_temperature_recovers_the_one_that_made_the_outcomes() {
        // Nodes with one alternative at gap d, right with probability σ(d / 4): the fit
        // must find T ≈ 4.
        let gaps: Vec<f64> = (0..400).map(|k| 0.05 * k as f64 - 2.0).collect();
        let evidence: Vec<Evidence> = gaps.iter().map(|&d| object(vec![(1, d)])).collect();
        let mut nodes = Vec::new();
        for (e, &d) in evidence.iter().zip(&gaps) {
            let p = 1.0 / (1.0 + (-d / 4.0).exp());
            // Deterministic outcomes in the right proportion: 20 copies, round(20 p) right.
            let right = (20.0 * p).round() as usize;
            for k in 0..20 {
                nodes.push((e, k < right));
            }
        }
        let t = fit_temperature(&nodes);
        assert!((t - 4.0).abs() < 0.2, "fitted T = {t}");
        assert_eq!(fit_temperature(&[]), 1.0);
    }
}
