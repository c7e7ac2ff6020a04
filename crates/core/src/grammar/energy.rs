//! The energy of a hierarchy under a grammar (Eq. 2-9): E(H) = Σ_x E(x) with
//! E(x) = −T(x) log(P_prod(x) P_g(x) P*_s(x)). The parser minimises exactly this.

use crate::density::Kde1d;
use crate::descriptor::{layout_descriptor, reversed, sample_scene, shape_descriptor, LeafSamples, LAYOUT_DIMS, SHAPE_DIMS};
use crate::mesh::Aabb;
use crate::scene::{Content, Node, Scene};

use super::model::{Grammar, LabelId, LabelKind};
use super::scale::{log_pdf_at_best_scale, Pivot};
use super::terms::{Basis, ByBasis, Term, Terms};
use super::GrammarError;

/// A node of a parse under a grammar: a label, all leaves below it (sorted), and its
/// children. A leaf node has exactly one leaf and no children.
#[derive(Debug, Clone, PartialEq)]
pub struct ParseNode {
    /// The node's label.
    pub label: LabelId,
    /// Indices of all leaves below, ascending.
    pub leaves: Vec<usize>,
    /// Child nodes; empty for a leaf node.
    pub children: Vec<ParseNode>,
}

/// `T(x)` of Eq. 6: 1 for leaves and single-child nodes, `|children| − 1` otherwise.
pub fn t_weight(children: usize) -> f64 {
    if children <= 1 {
        1.0
    } else {
        (children - 1) as f64
    }
}

/// Cardinality bucket of Sec. 4.1: 0, 1, 2, 3, 4+.
pub fn bucket(count: usize) -> usize {
    count.min(4)
}

impl Grammar {
    /// `log P_g(l, x)` (Eq. 3), or 0 with the geometry term off.
    pub fn log_geometry(&self, label: LabelId, descriptor: &[f64; SHAPE_DIMS]) -> f64 {
        if !self.terms.on(Term::Geometry) {
            return 0.0;
        }
        self.log_shape_density(label, descriptor)
    }

    /// The label's shape density at `descriptor`: at the best author scale when the grammar
    /// allows for one (`LearnOptions::author_scale_sigma`, `scale.rs`), else as it is.
    pub fn log_shape_density(&self, label: LabelId, descriptor: &[f64; SHAPE_DIMS]) -> f64 {
        let density = &self.geometry[label];
        match self.options.author_scale_sigma {
            None => density.log_pdf(descriptor),
            Some(sigma) => log_pdf_at_best_scale(density, descriptor, Pivot::of(self.labels[label].kind), sigma),
        }
    }

    /// `log P_s(parent, x, y)` for the layout descriptor of (x, y) (Eq. 4), with the floor for
    /// pairs never seen together. `px`, `py` are right-hand positions in the parent's rule.
    pub fn log_spatial(&self, parent: LabelId, px: usize, py: usize, x: &Aabb, y: &Aabb) -> f64 {
        let rule = self.rules[parent].as_ref().expect("spatial term of a terminal");
        match rule.spatial[px * rule.rhs.len() + py] {
            None => self.log_spatial_floor(),
            Some(m) => self.log_layout_density(m, &layout_descriptor(x, y)),
        }
    }

    /// `log P_s(parent, x, y) + log P_s(parent, y, x)`, both orders of a pair (as every
    /// caller sums them) from one descriptor: the same value as the two calls.
    pub fn log_spatial_both(&self, parent: LabelId, px: usize, py: usize, x: &Aabb, y: &Aabb) -> f64 {
        let rule = self.rules[parent].as_ref().expect("spatial term of a terminal");
        let n = rule.rhs.len();
        let (forward, back) = (rule.spatial[px * n + py], rule.spatial[py * n + px]);
        if forward.is_none() && back.is_none() {
            return self.log_spatial_floor() + self.log_spatial_floor();
        }
        let d = layout_descriptor(x, y);
        let under = |m: Option<usize>, d: &[f64; LAYOUT_DIMS]| {
            m.map_or_else(|| self.log_spatial_floor(), |m| self.log_layout_density(m, d))
        };
        under(forward, &d) + under(back, &reversed(&d))
    }

    /// An upper bound of [`Grammar::log_spatial_both`] under `parent` for children at
    /// right-hand positions `px` and `py`, whatever their boxes: for each order, the sum of
    /// its KDEs' largest values (or the floor). The DP skips a combination of children
    /// whose energy cannot beat what it holds even at this bound.
    pub fn log_spatial_both_bound(&self, parent: LabelId, px: usize, py: usize) -> f64 {
        let rule = self.rules[parent].as_ref().expect("spatial term of a terminal");
        let n = rule.rhs.len();
        let one_way = |m: Option<usize>| match m {
            None => self.log_spatial_floor(),
            Some(m) => self.spatial[m].kdes().iter().map(Kde1d::max_log_density).sum(),
        };
        one_way(rule.spatial[px * n + py]) + one_way(rule.spatial[py * n + px])
    }

    /// `log P_s` of a pair never seen together.
    fn log_spatial_floor(&self) -> f64 {
        LAYOUT_DIMS as f64 * self.options.spatial_density_floor.ln()
    }

    /// `log P_s` of a layout descriptor under spatial model `m`.
    fn log_layout_density(&self, m: usize, d: &[f64; LAYOUT_DIMS]) -> f64 {
        self.spatial[m].kdes().iter().zip(d).map(|(k, &v)| k.log_density(v)).sum()
    }

    /// `log P_prod` of a leaf node: for an object that the grammar can split into parts,
    /// the probability of not being split, `1 − P_nt`; 1 otherwise.
    pub fn log_production_leaf(&self, label: LabelId) -> f64 {
        match &self.rules[label] {
            Some(rule) if self.labels[label].kind == LabelKind::Object => (1.0 - rule.p_nt).ln(),
            _ => 0.0,
        }
    }

    /// `log P_prod` (Eq. 2) of an internal node whose children have the given right-hand
    /// positions' counts.
    pub fn log_production<C: Copy + Into<usize>>(&self, label: LabelId, counts: &[C]) -> f64 {
        let rule = self.rules[label].as_ref().expect("production of a terminal");
        let mut lp = rule.p_nt.ln();
        if self.terms.cardinality {
            lp += rule.log_card.iter().zip(counts).map(|(card, &c)| card[bucket(c.into())]).sum::<f64>();
        }
        lp
    }

    /// E(x) of a leaf node, term by term.
    pub fn leaf_energy(&self, label: LabelId, descriptor: &[f64; SHAPE_DIMS]) -> Terms {
        self.node_terms(label, descriptor, &[])
    }

    /// E(x) of a node, term by term, from its label, its shape descriptor and its
    /// children's right-hand positions and boxes (none for a leaf node). Each term is
    /// computed on its own from its [`Basis`] (the terms' table, `terms.rs`).
    fn node_terms(&self, label: LabelId, descriptor: &[f64; SHAPE_DIMS], children: &[(usize, Aabb)]) -> Terms {
        let n = children.len();
        let counts = match &self.rules[label] {
            Some(rule) if n > 0 => {
                let mut counts = vec![0usize; rule.rhs.len()];
                children.iter().for_each(|&(p, _)| counts[p] += 1);
                counts
            }
            _ => Vec::new(),
        };
        Terms::from_fn(|term| match term.basis() {
            Basis::Counts => self.counts_term(term, label, n, &counts),
            Basis::Shape => -t_weight(n) * self.log_shape_term(term, label, descriptor),
            Basis::Pairs if n >= 2 && self.terms.on(term) => {
                let sum = sum_ordered_pairs(children, |(px, x), (py, y)| self.log_pair_term(term, label, *px, *py, x, y));
                -t_weight(n) * sum / (n * (n - 1)) as f64
            }
            Basis::Pairs => 0.0,
        })
    }

    /// −T(x) log of counts term `term` at a node of `label` with `n_children` children,
    /// `counts` of them per right-hand position (a leaf node: none).
    fn counts_term<C: Copy + Into<usize>>(&self, term: Term, label: LabelId, n_children: usize, counts: &[C]) -> f64 {
        match term {
            Term::Production if n_children == 0 => -self.log_production_leaf(label),
            Term::Production => -t_weight(n_children) * self.log_production(label, counts),
            Term::Geometry | Term::Spatial => unreachable!("{} is not a counts term", term.name()),
        }
    }

    /// log of shape term `term`'s factor for a node of `label` with this descriptor.
    fn log_shape_term(&self, term: Term, label: LabelId, descriptor: &[f64; SHAPE_DIMS]) -> f64 {
        match term {
            Term::Geometry => self.log_geometry(label, descriptor),
            Term::Production | Term::Spatial => unreachable!("{} is not a shape term", term.name()),
        }
    }

    /// log of pair term `term`'s factor for children at right-hand positions `px`, `py`
    /// with boxes `x`, `y` under `parent`, in that order.
    fn log_pair_term(&self, term: Term, parent: LabelId, px: usize, py: usize, x: &Aabb, y: &Aabb) -> f64 {
        match term {
            Term::Spatial => self.log_spatial(parent, px, py, x, y),
            Term::Production | Term::Geometry => unreachable!("{} is not a pair term", term.name()),
        }
    }

    /// [`Grammar::log_pair_term`] of both orders of a pair, summed.
    fn log_pair_term_both(&self, term: Term, parent: LabelId, px: usize, py: usize, x: &Aabb, y: &Aabb) -> f64 {
        match term {
            Term::Spatial => self.log_spatial_both(parent, px, py, x, y),
            Term::Production | Term::Geometry => unreachable!("{} is not a pair term", term.name()),
        }
    }

    /// An upper bound of [`Grammar::log_pair_term_both`] whatever the boxes.
    fn log_pair_term_bound(&self, term: Term, parent: LabelId, px: usize, py: usize) -> f64 {
        match term {
            Term::Spatial => self.log_spatial_both_bound(parent, px, py),
            Term::Production | Term::Geometry => unreachable!("{} is not a pair term", term.name()),
        }
    }

    /// The pair terms that are on.
    fn pair_terms(&self) -> impl Iterator<Item = Term> + '_ {
        Term::ALL.into_iter().filter(move |&t| t.basis() == Basis::Pairs && self.terms.on(t))
    }

    /// Whether any pair term is on: when none is, the searches need not sum pairs.
    pub fn pair_terms_on(&self) -> bool {
        self.pair_terms().next().is_some()
    }

    /// Σ of the shape terms' log factors of a node of `label` with this descriptor: what
    /// the searches keep per candidate and label.
    pub fn log_shape(&self, label: LabelId, descriptor: &[f64; SHAPE_DIMS]) -> f64 {
        Term::ALL.into_iter().filter(|t| t.basis() == Basis::Shape).map(|t| self.log_shape_term(t, label, descriptor)).sum()
    }

    /// Σ of the pair terms' log factors for both orders of a pair of children (right-hand
    /// positions `px`, `py`, boxes `x`, `y`) under `parent`: what the searches add to a
    /// node's pair sum for each pair of its children.
    pub fn log_pairs_both(&self, parent: LabelId, px: usize, py: usize, x: &Aabb, y: &Aabb) -> f64 {
        self.pair_terms().map(|t| self.log_pair_term_both(t, parent, px, py, x, y)).sum()
    }

    /// [`Grammar::log_pairs_both`] of one order only.
    pub fn log_pairs_one(&self, parent: LabelId, px: usize, py: usize, x: &Aabb, y: &Aabb) -> f64 {
        self.pair_terms().map(|t| self.log_pair_term(t, parent, px, py, x, y)).sum()
    }

    /// An upper bound of [`Grammar::log_pairs_both`] under `parent` for children at
    /// positions `px` and `py`, whatever their boxes. The DP skips a combination of
    /// children whose energy cannot beat what it holds even at this bound.
    pub fn log_pairs_bound(&self, parent: LabelId, px: usize, py: usize) -> f64 {
        self.pair_terms().map(|t| self.log_pair_term_bound(t, parent, px, py)).sum()
    }

    /// Σ over ordered pairs of [`Grammar::log_pairs_one`] for children given as
    /// (right-hand position, box).
    pub fn pairs_sum(&self, label: LabelId, children: &[(usize, Aabb)]) -> f64 {
        sum_ordered_pairs(children, |(px, x), (py, y)| self.log_pairs_one(label, *px, *py, x, y))
    }

    /// E(x) of a node by basis, as the searches score it (a leaf node: no children and
    /// no counts): `log_shape` is
    /// [`Grammar::log_shape`] (kept per candidate and label), `counts` are per right-hand
    /// position, and `pair_sum` is Σ over ordered child pairs of
    /// [`Grammar::log_pairs_one`] (so callers can accumulate it incrementally). The pair
    /// terms' energy is −T(x) times its mean over the pairs.
    pub fn energy_by_basis_given_shape<C: Copy + Into<usize>>(
        &self,
        label: LabelId,
        log_shape: f64,
        n_children: usize,
        counts: &[C],
        pair_sum: f64,
    ) -> ByBasis {
        let t = t_weight(n_children);
        let (mut counts_energy, mut pairs_on) = (0.0, false);
        for term in Term::ALL {
            match term.basis() {
                Basis::Counts => counts_energy += self.counts_term(term, label, n_children, counts),
                Basis::Shape => {}
                Basis::Pairs => pairs_on |= self.terms.on(term),
            }
        }
        let pairs = if n_children >= 2 && pairs_on { -t * pair_sum / (n_children * (n_children - 1)) as f64 } else { 0.0 };
        ByBasis { counts: counts_energy, shape: -t * log_shape, pairs }
    }

    /// [`Grammar::energy_by_basis_given_shape`] from the node's descriptor.
    pub fn energy_by_basis<C: Copy + Into<usize>>(
        &self,
        label: LabelId,
        descriptor: &[f64; SHAPE_DIMS],
        n_children: usize,
        counts: &[C],
        pair_sum: f64,
    ) -> ByBasis {
        self.energy_by_basis_given_shape(label, self.log_shape(label, descriptor), n_children, counts, pair_sum)
    }

    /// Checks that `tree` is a valid parse of a scene with `n_leaves` leaves: the root is
    /// the axiom, every node's children are on its rule's right-hand side, every leaf node
    /// is an object or a part, and every leaf appears exactly once.
    pub fn validate(&self, tree: &ParseNode, n_leaves: usize) -> Result<(), GrammarError> {
        if tree.label != self.axiom {
            return Err(GrammarError::InvalidParse(format!(
                "root is {:?}, not the axiom {:?}",
                self.name(tree.label),
                self.name(self.axiom)
            )));
        }
        let mut seen = vec![false; n_leaves];
        self.validate_node(tree, &mut seen)?;
        if let Some(i) = seen.iter().position(|s| !s) {
            return Err(GrammarError::InvalidParse(format!("leaf {i} is not in the hierarchy")));
        }
        Ok(())
    }

    fn validate_node(&self, node: &ParseNode, seen: &mut [bool]) -> Result<(), GrammarError> {
        let name = self.name(node.label);
        if node.children.is_empty() {
            if !matches!(self.labels[node.label].kind, LabelKind::Object | LabelKind::Part) {
                return Err(GrammarError::InvalidParse(format!("leaf node labeled {name:?}, which is not an object or part")));
            }
            match node.leaves.as_slice() {
                [leaf] if *leaf < seen.len() && !seen[*leaf] => seen[*leaf] = true,
                [leaf] => return Err(GrammarError::InvalidParse(format!("leaf {leaf} appears twice or is out of range"))),
                _ => return Err(GrammarError::InvalidParse(format!("leaf node {name:?} must hold exactly one leaf"))),
            }
            return Ok(());
        }
        let rule = self.rules[node.label]
            .as_ref()
            .ok_or_else(|| GrammarError::InvalidParse(format!("{name:?} has children but no rule")))?;
        let mut below = Vec::new();
        for c in &node.children {
            if rule.position(c.label).is_none() {
                return Err(GrammarError::InvalidParse(format!("{:?} is not allowed under {name:?}", self.name(c.label))));
            }
            self.validate_node(c, seen)?;
            below.extend_from_slice(&c.leaves);
        }
        below.sort_unstable();
        if below != node.leaves {
            return Err(GrammarError::InvalidParse(format!("node {name:?} lists leaves that are not its children's")));
        }
        Ok(())
    }

    /// E(H) of Eq. 9 with its terms, and each node's own terms in pre-order.
    pub fn tree_energy(&self, samples: &[LeafSamples], tree: &ParseNode) -> (Terms, Vec<Terms>) {
        let mut per_node = Vec::new();
        let mut total = Terms::default();
        self.node_energies(samples, tree, &mut per_node, &mut total);
        (total, per_node)
    }

    fn node_energies(&self, samples: &[LeafSamples], node: &ParseNode, out: &mut Vec<Terms>, total: &mut Terms) {
        let descriptor = shape_descriptor(samples, &node.leaves);
        let children: Vec<(LabelId, Aabb)> = node.children.iter().map(|c| (c.label, union_box(samples, &c.leaves))).collect();
        let terms = self.node_energy(node.label, &descriptor, &children).expect("validated parse");
        out.push(terms);
        *total += terms;
        for c in &node.children {
            self.node_energies(samples, c, out, total);
        }
    }

    /// E(x) of one node, term by term, from its label, its shape descriptor and its
    /// children's labels and boxes (none for a leaf node); `None` when a child's label is
    /// not on the label's rule.
    pub fn node_energy(&self, label: LabelId, descriptor: &[f64; SHAPE_DIMS], children: &[(LabelId, Aabb)]) -> Option<Terms> {
        if children.is_empty() {
            return Some(self.leaf_energy(label, descriptor));
        }
        let rule = self.rules[label].as_ref()?;
        let placed: Vec<(usize, Aabb)> = children.iter().map(|&(l, b)| Some((rule.position(l)?, b))).collect::<Option<_>>()?;
        Some(self.node_terms(label, descriptor, &placed))
    }

    /// Turns a labeled tree over leaves (an annotation or a parse read from a file) into a
    /// [`ParseNode`] under this grammar. Fails on labels the grammar does not know.
    pub fn parse_node(&self, node: &Node) -> Result<ParseNode, GrammarError> {
        build_parse_node(node, &|name| self.label(name), &|object| self.part_label(object))
    }

    /// Whether a node is an object node: a leaf, or an object over its parts (which fold
    /// into it in labeled trees and files).
    pub fn is_object_node(&self, node: &ParseNode) -> bool {
        node.children.iter().all(|c| self.labels[c.label].kind == LabelKind::Part)
    }
}

/// Bounding box of a union of leaves.
pub fn union_box(samples: &[LeafSamples], leaves: &[usize]) -> Aabb {
    leaves.iter().fold(Aabb::EMPTY, |b, &l| b.union(&samples[l].aabb))
}

/// Builds a [`ParseNode`] from a labeled tree: an object with several leaves gets one
/// part child per leaf, labeled with `part_of(object)`.
pub fn build_parse_node(
    node: &Node,
    label_of: &dyn Fn(&str) -> Option<LabelId>,
    part_of: &dyn Fn(LabelId) -> Option<LabelId>,
) -> Result<ParseNode, GrammarError> {
    let label = label_of(&node.label)
        .ok_or_else(|| GrammarError::InvalidParse(format!("label {:?} is not in the grammar", node.label)))?;
    Ok(match &node.content {
        Content::Children(children) => {
            let children: Vec<ParseNode> =
                children.iter().map(|c| build_parse_node(c, label_of, part_of)).collect::<Result<_, _>>()?;
            let mut leaves: Vec<usize> = children.iter().flat_map(|c| c.leaves.iter().copied()).collect();
            leaves.sort_unstable();
            ParseNode { label, leaves, children }
        }
        Content::Leaves(leaves) if leaves.len() == 1 => ParseNode { label, leaves: leaves.clone(), children: vec![] },
        Content::Leaves(leaves) => {
            let part = part_of(label).ok_or_else(|| {
                GrammarError::InvalidParse(format!(
                    "object {:?} has {} subparts, but the grammar never saw it split into parts",
                    node.label,
                    leaves.len()
                ))
            })?;
            let mut sorted = leaves.clone();
            sorted.sort_unstable();
            ParseNode {
                label,
                children: sorted.iter().map(|&l| ParseNode { label: part, leaves: vec![l], children: vec![] }).collect(),
                leaves: sorted,
            }
        }
    })
}

/// Σ of `f` over the ordered pairs of distinct children, in the order the pair terms have
/// always been summed (row by row).
fn sum_ordered_pairs(children: &[(usize, Aabb)], f: impl Fn(&(usize, Aabb), &(usize, Aabb)) -> f64) -> f64 {
    let mut sum = 0.0;
    for (i, a) in children.iter().enumerate() {
        for (j, b) in children.iter().enumerate() {
            if i != j {
                sum += f(a, b);
            }
        }
    }
    sum
}

/// Each leaf's log-likelihood under the geometry term of every object and part label
/// (−∞ for the other labels), indexed `[leaf][label]`.
pub fn leaf_log_geometry(g: &Grammar, scene: &Scene) -> Vec<Vec<f64>> {
    leaf_log_geometry_sampled(g, &sample_scene(scene, g.options.sample_seed))
}

/// [`leaf_log_geometry`] of a scene's samples, already drawn with the grammar's seed.
pub fn leaf_log_geometry_sampled(g: &Grammar, samples: &[LeafSamples]) -> Vec<Vec<f64>> {
    (0..samples.len())
        .map(|leaf| {
            let d = shape_descriptor(samples, &[leaf]);
            (0..g.labels.len())
                .map(|l| match g.labels[l].kind {
                    LabelKind::Object | LabelKind::Part => g.log_shape_density(l, &d),
                    _ => f64::NEG_INFINITY,
                })
                .collect()
        })
        .collect()
}

/// The object label of highest log-likelihood in a row of [`leaf_log_geometry`], with it
/// (the first such label on ties).
pub fn best_object(g: &Grammar, row: &[f64]) -> (usize, f64) {
    let objects: Vec<usize> = (0..g.labels.len()).filter(|&l| g.labels[l].kind == LabelKind::Object).collect();
    objects.iter().fold((objects[0], f64::NEG_INFINITY), |best, &l| if row[l] > best.1 { (l, row[l]) } else { best })
}
