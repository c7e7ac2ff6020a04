//! Grammar binarization and the dynamic programme (paper Sec. 5.2.2-5.2.3, Eq. 11-12).
//!
//! Each non-terminal l gets a full label l and a partial label l′ (Eq. 11). A state
//! (x, l) for a candidate x and a full label holds Q(x, l), the lowest energy found of a
//! subtree over x rooted at l, with K(x, l), its children (full-labeled candidates). A
//! partial state (x, l′) holds a set K of at least two full-labeled children of a
//! future l node that together cover x. States combine over the recorded partitions
//! (y, z) of x by the binarized rules: l → j k, l → l′ k, l → l′ l′ and the same for l′;
//! unary rules l → k apply in children-first label order. Partial labels carry no energy
//! of their own: a full node's energy is always E(x) of Eq. 9 on its flattened children,
//! so removing partial nodes (flattening K) gives a parse of the original grammar whose
//! energy is exactly Q. Which K a partial state keeps is chosen by the energy it would
//! give an l node without the shape terms, which depend on the node's final leaves: the
//! production and spatial terms (docs/algorithm.md). The DP names no term: it scores by
//! basis (`grammar/terms.rs`), the shape terms cached per candidate and label, the pair
//! terms summed over the children's pairs. Before the pairs of a combination of children
//! are scored, an upper bound on them tells whether it could replace a state held at all
//! (`Builder::may_beat`); a combination that could not is skipped, which changes no
//! state.

use std::sync::atomic::AtomicU64;

use rayon::prelude::*;

use crate::descriptor::{sample_scene, shape_descriptor, LeafSamples, SHAPE_DIMS};
use crate::grammar::energy::union_box;
use crate::grammar::{Grammar, LabelId, LabelKind, ParseNode};
use crate::limits::format_bytes;
use crate::mesh::Aabb;
use crate::scene::Scene;

use super::candidates::{propose, CandId, CandidateOptions, Candidates};
use super::objects::{hierarchy_merges, propose_objects, ObjectOptions};
use super::part_pairs::{remembered, PartPairs, NOT_YET, PART_PAIRS_BUDGET};
use super::{missing_true_internal, Parse, ParseError, ParseStats};

/// Settings of the DP parser.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DpOptions {
    /// Candidate generation.
    pub candidates: CandidateOptions,
    /// Keep only this many full and this many partial states per candidate (lowest
    /// energy first); `None` keeps all. The axiom's state is never pruned.
    pub label_beam: Option<usize>,
    /// Stop with [`ParseError::OverMemory`] when candidates and states would hold more
    /// than this many bytes.
    pub max_memory: Option<usize>,
    /// How sure shape must be (log-likelihood margin, nats) before a leaf is taken out of
    /// the search as architecture or a loose object (`structure.rs`); infinity takes none
    /// out.
    pub loose_margin: f64,
    /// Which threshold leaves objects `unknown` after the search (`unknown.rs`).
    pub unknown: super::UnknownThreshold,
    /// Object proposals from parts' geometry (`objects.rs`) beside the paper's candidates;
    /// `None` proposes none (the input hierarchy's sets are `input_hierarchy`'s).
    pub objects: Option<ObjectOptions>,
    /// Whether the sets of the input's prim hierarchy (leaf ids that are prim paths) are
    /// candidates too (`objects.rs`). Off when scoring annotated stages, whose hierarchy is
    /// the truth.
    pub input_hierarchy: bool,
    /// Local search after the DP (`refine.rs`, by `parse_with_structure`); `None` keeps the
    /// DP's parse.
    pub refine: Option<super::RefineOptions>,
    /// How many children the search lets a node have, against the most its label had in
    /// training; `None` unbounded.
    pub children: Option<ChildrenBound>,
}

/// A bound on a node's children in the search: at most `factor` times the most children
/// a training node of its label had, plus `extra`. Without it, a label whose parts fit
/// small pieces (a floor lamp's) gathers partial states of a hundred keys or books, each
/// combined with every other at a cost of the product of their sizes: on a study corner
/// of 603 meshes, 690 million of the DP's 1.6 billion layout evaluations were under the
/// floor lamp, whose training objects have at most 4 parts (docs/algorithm.md, "Children
/// bound").
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChildrenBound {
    /// Multiple of the training maximum.
    pub factor: usize,
    /// Added to it.
    pub extra: usize,
}

impl Default for ChildrenBound {
    fn default() -> Self {
        ChildrenBound { factor: 2, extra: 4 }
    }
}

impl ChildrenBound {
    /// The most children a node of `label` may have in the search; unbounded for the
    /// axiom (a room may hold any number of loose objects) and where the grammar does not
    /// know its training maximum.
    pub fn cap(&self, g: &Grammar, label: LabelId) -> usize {
        if label == g.axiom {
            return usize::MAX;
        }
        match g.rules[label].as_ref().map_or(0, |r| r.max_children) {
            0 => usize::MAX,
            most => self.factor * most + self.extra,
        }
    }
}

/// The default [`DpOptions::loose_margin`]: chosen on ProcTHOR-1k's train split
/// (`docs/algorithm.md`, "Loose objects first").
pub const DEFAULT_LOOSE_MARGIN: f64 = 6.0;

/// States kept per candidate by default: on over-segmented bedrooms 12 finds the same
/// energy as keeping all, 40× faster (docs/algorithm.md).
pub const DEFAULT_LABEL_BEAM: usize = 12;

impl Default for DpOptions {
    fn default() -> Self {
        DpOptions {
            candidates: CandidateOptions::default(),
            label_beam: Some(DEFAULT_LABEL_BEAM),
            max_memory: None,
            loose_margin: DEFAULT_LOOSE_MARGIN,
            unknown: super::UnknownThreshold::Learned,
            objects: Some(ObjectOptions::default()),
            input_hierarchy: true,
            refine: Some(super::RefineOptions::default()),
            children: Some(ChildrenBound::default()),
        }
    }
}

/// A child in K: a candidate and its full label.
type Kid = (CandId, LabelId);

#[derive(Debug, Clone)]
struct Full {
    label: LabelId,
    q: f64,
    kids: Vec<Kid>,
}

#[derive(Debug, Clone)]
struct Partial {
    /// The full label this is a partial of.
    label: LabelId,
    /// The energy an l node with these children would have without its shape terms, plus `s`.
    score: f64,
    /// Σ Q over the children.
    s: f64,
    /// Σ over ordered child pairs of the pair terms' logs under `label`.
    pair_sum: f64,
    kids: Vec<Kid>,
    /// Children per right-hand position of `label`'s rule.
    counts: Vec<u16>,
}

#[derive(Debug, Default, Clone)]
struct States {
    full: Vec<Full>,
    partial: Vec<Partial>,
}

impl States {
    fn q(&self, label: LabelId) -> Option<&Full> {
        self.full.iter().find(|f| f.label == label)
    }
    fn bytes(&self) -> usize {
        let kid = std::mem::size_of::<Kid>();
        self.full.iter().map(|f| std::mem::size_of::<Full>() + f.kids.len() * kid).sum::<usize>()
            + self.partial.iter().map(|p| std::mem::size_of::<Partial>() + p.kids.len() * kid + p.counts.len() * 2).sum::<usize>()
    }
}

/// Per-scene tables shared by all candidates.
struct Context<'a> {
    g: &'a Grammar,
    /// The layout terms of leaf pairs as parts of one object, once each.
    part_pairs: PartPairs<'a>,
    /// `pos[l][c]`: position of c in l's right-hand side, or −1.
    pos: Vec<Vec<i16>>,
    /// Non-terminals whose right-hand side holds each label.
    parents: Vec<Vec<LabelId>>,
    /// Each label's right-hand side, ascending (empty without a rule).
    rhs: Vec<Vec<LabelId>>,
    order: Vec<LabelId>,
    /// Most children per label ([`ChildrenBound`]).
    cap: Vec<usize>,
    /// Per label with a rule, [`Grammar::log_pairs_bound`] of each pair of its
    /// right-hand positions (row-major), computed on first use: a bound tabulates the
    /// KDEs of its layout models, and a small room reaches few of a grammar's models.
    pair_bound: Vec<Box<[AtomicU64]>>,
    boxes: Vec<Aabb>,
    descriptors: Vec<[f64; SHAPE_DIMS]>,
}

impl Context<'_> {
    /// An upper bound of [`Context::cross`] between children with these counts per
    /// right-hand position of `l` and children at `others` (position, count).
    fn cross_bound(&self, l: LabelId, counts: &[u16], others: &[(usize, u16)]) -> f64 {
        let n = counts.len();
        let mut sum = 0.0;
        for (a, &ca) in counts.iter().enumerate().filter(|(_, &c)| c > 0) {
            for &(b, cb) in others {
                sum += f64::from(ca) * f64::from(cb) * self.pair_bound(l, a * n + b);
            }
        }
        sum
    }

    /// `pair_bound[l][i]`, computed the first time it is asked for.
    fn pair_bound(&self, l: LabelId, i: usize) -> f64 {
        remembered(&self.pair_bound[l][i], || {
            let n = self.g.rules[l].as_ref().map_or(0, |r| r.rhs.len());
            self.g.log_pairs_bound(l, i / n, i % n)
        })
    }

    /// Σ of the pair terms' logs over ordered pairs across the two child lists.
    fn cross(&self, l: LabelId, a: &[Kid], b: &[Kid]) -> f64 {
        let parts = self.part_pairs.covers(l);
        let leaves = self.part_pairs.leaves();
        let mut sum = 0.0;
        for &(p, pl) in a {
            for &(q, ql) in b {
                let (p, q) = (p as usize, q as usize);
                sum += if parts && p < leaves && q < leaves {
                    self.part_pairs.get(l, p, q)
                } else {
                    let (pp, pq) = (self.pos[l][pl] as usize, self.pos[l][ql] as usize);
                    self.g.log_pairs_both(l, pp, pq, &self.boxes[p], &self.boxes[q])
                };
            }
        }
        sum
    }
}

/// Into `out`, the indices of the states of `full` (ascending by label) whose label is on
/// a rule's right-hand side `rhs` (ascending; `pos` its positions), in their order: by
/// binary search when the rule has few labels (an object over its parts has one), by a
/// scan otherwise.
fn joinable(rhs: &[LabelId], full: &[Full], pos: &[i16], out: &mut Vec<usize>) {
    out.clear();
    if rhs.len() * 4 <= full.len() {
        out.extend(rhs.iter().filter_map(|&c| full.binary_search_by_key(&c, |f| f.label).ok()));
    } else {
        out.extend((0..full.len()).filter(|&i| pos[full[i].label] >= 0));
    }
}

/// The positions with children, and how many.
fn positions(counts: &[u16]) -> Vec<(usize, u16)> {
    counts.iter().enumerate().filter(|(_, &c)| c > 0).map(|(i, &c)| (i, c)).collect()
}

/// A way to cover a candidate with children: the K of Eq. 12 (in two slices, so nothing
/// is copied unless it is kept) with what its energy needs.
struct Cover<'k> {
    kids: [&'k [Kid]; 2],
    /// Children per right-hand position of the parent's rule.
    counts: &'k [u16],
    /// Σ over ordered child pairs of the pair terms' logs.
    pair_sum: f64,
    /// Σ Q over the children.
    s: f64,
}

/// Best states of one candidate under construction.
struct Builder {
    full: Vec<Option<Full>>,
    partial: Vec<Option<Partial>>,
    /// [`Grammar::log_shape`] of `x` per label, computed on first use (NaN until then).
    log_shape: Vec<f64>,
}

impl Builder {
    fn log_shape(&mut self, ctx: &Context, x: CandId, l: LabelId) -> f64 {
        if self.log_shape[l].is_nan() {
            self.log_shape[l] = ctx.g.log_shape(l, &ctx.descriptors[x as usize]);
        }
        self.log_shape[l]
    }

    /// Whether `cover`, whose `pair_sum` is an upper bound of its pairs' sum, could
    /// replace the full or the partial state held for `l` at `x`: when not, its pairs need
    /// not be scored. The pair energy falls as the pair sum grows, so the bound gives
    /// the lowest energy the cover can have; the slack covers the rounding of the sums the
    /// bound stands for.
    fn may_beat(&mut self, ctx: &Context, x: CandId, l: LabelId, cover: &Cover) -> bool {
        const SLACK: f64 = 1e-6;
        let n = cover.kids[0].len() + cover.kids[1].len();
        let shape = self.log_shape(ctx, x, l);
        let e = ctx.g.energy_by_basis_given_shape(l, shape, n, cover.counts, cover.pair_sum);
        self.full[l].as_ref().is_none_or(|f| e.total() + cover.s - SLACK < f.q)
            || self.partial[l].as_ref().is_none_or(|p| e.without_shape_from(cover.s) - SLACK < p.score)
    }

    /// Offers a cover of `x` as an `l` node (full state) and as a partial `l′`.
    fn offer(&mut self, ctx: &Context, x: CandId, l: LabelId, cover: Cover) {
        let n = cover.kids[0].len() + cover.kids[1].len();
        let shape = self.log_shape(ctx, x, l);
        let e = ctx.g.energy_by_basis_given_shape(l, shape, n, cover.counts, cover.pair_sum);
        let q = e.total() + cover.s;
        let kids = || [cover.kids[0], cover.kids[1]].concat();
        if self.full[l].as_ref().is_none_or(|f| q < f.q) {
            self.full[l] = Some(Full { label: l, q, kids: kids() });
        }
        let score = e.without_shape_from(cover.s);
        if self.partial[l].as_ref().is_none_or(|p| score < p.score) {
            self.partial[l] = Some(Partial {
                label: l,
                score,
                s: cover.s,
                pair_sum: cover.pair_sum,
                kids: kids(),
                counts: cover.counts.to_vec(),
            });
        }
    }
}

fn compute_states(ctx: &Context, cands: &Candidates, states: &[States], x: CandId, beam: Option<usize>) -> States {
    let g = ctx.g;
    let n_labels = g.labels.len();
    let mut b = Builder { full: vec![None; n_labels], partial: vec![None; n_labels], log_shape: vec![f64::NAN; n_labels] };
    if cands.leaves[x as usize].len() == 1 {
        for l in g.terminal_labels() {
            let q = g.leaf_energy(l, &ctx.descriptors[x as usize]).total();
            b.full[l] = Some(Full { label: l, q, kids: vec![] });
        }
    }
    let mut counts: Vec<u16> = Vec::new();
    let mut matched: Vec<usize> = Vec::new();
    for &(y, z) in &cands.partitions[x as usize] {
        let (sy, sz) = (&states[y as usize], &states[z as usize]);
        // full + full: l → j k and l′ → j k
        for fy in &sy.full {
            for fz in &sz.full {
                for &l in &ctx.parents[fy.label] {
                    if ctx.pos[l][fz.label] < 0 {
                        continue;
                    }
                    let (ky, kz) = ([(y, fy.label)], [(z, fz.label)]);
                    let (at_y, at_z) = (ctx.pos[l][fy.label] as usize, ctx.pos[l][fz.label] as usize);
                    counts.clear();
                    counts.resize(ctx.g.rules[l].as_ref().map_or(0, |r| r.rhs.len()), 0);
                    counts[at_y] += 1;
                    counts[at_z] += 1;
                    let bound = ctx.pair_bound(l, at_y * counts.len() + at_z);
                    let cover = Cover { kids: [&ky, &kz], counts: &counts, pair_sum: bound, s: fy.q + fz.q };
                    if !b.may_beat(ctx, x, l, &cover) {
                        continue;
                    }
                    let pair = ctx.cross(l, &ky, &kz);
                    b.offer(ctx, x, l, Cover { pair_sum: pair, ..cover });
                }
            }
        }
        // partial + full (either side): l → l′ k and l′ → l′ k
        for (ps, fs, fc) in [(sy, sz, z), (sz, sy, y)] {
            for p in &ps.partial {
                let l = p.label;
                if p.kids.len() >= ctx.cap[l] {
                    continue;
                }
                joinable(&ctx.rhs[l], &fs.full, &ctx.pos[l], &mut matched);
                for &i in &matched {
                    let f = &fs.full[i];
                    let at = ctx.pos[l][f.label];
                    let kid = [(fc, f.label)];
                    counts.clear();
                    counts.extend_from_slice(&p.counts);
                    counts[at as usize] += 1;
                    let bound = ctx.cross_bound(l, &p.counts, &[(at as usize, 1)]);
                    let cover = Cover { kids: [&p.kids, &kid], counts: &counts, pair_sum: p.pair_sum + bound, s: p.s + f.q };
                    if !b.may_beat(ctx, x, l, &cover) {
                        continue;
                    }
                    let pair = p.pair_sum + ctx.cross(l, &p.kids, &kid);
                    b.offer(ctx, x, l, Cover { pair_sum: pair, ..cover });
                }
            }
        }
        // partial + partial of the same label: l → l′ l′ and l′ → l′ l′
        for py in &sy.partial {
            for pz in sz.partial.iter().filter(|p| p.label == py.label) {
                let l = py.label;
                if py.kids.len() + pz.kids.len() > ctx.cap[l] {
                    continue;
                }
                counts.clear();
                counts.extend(py.counts.iter().zip(&pz.counts).map(|(a, c)| a + c));
                let known = py.pair_sum + pz.pair_sum;
                let bound = ctx.cross_bound(l, &py.counts, &positions(&pz.counts));
                let cover = Cover { kids: [&py.kids, &pz.kids], counts: &counts, pair_sum: known + bound, s: py.s + pz.s };
                if !b.may_beat(ctx, x, l, &cover) {
                    continue;
                }
                let pair = known + ctx.cross(l, &py.kids, &pz.kids);
                b.offer(ctx, x, l, Cover { pair_sum: pair, ..cover });
            }
        }
    }
    // unary rules l → k, children first; an object over a single part would duplicate
    // the object leaf, so parts take no unary parent.
    for &l in &ctx.order {
        let Some(rule) = &g.rules[l] else { continue };
        for (at, &c) in rule.rhs.iter().enumerate() {
            if g.labels[c].kind == LabelKind::Part {
                continue;
            }
            let Some(child_q) = b.full[c].as_ref().map(|f| f.q) else { continue };
            let mut counts = vec![0usize; rule.rhs.len()];
            counts[at] = 1;
            let shape = b.log_shape(ctx, x, l);
            let q = g.energy_by_basis_given_shape(l, shape, 1, &counts, 0.0).total() + child_q;
            if b.full[l].as_ref().is_none_or(|f| q < f.q) {
                b.full[l] = Some(Full { label: l, q, kids: vec![(x, c)] });
            }
        }
    }
    let mut full: Vec<Full> = b.full.into_iter().flatten().collect();
    let mut partial: Vec<Partial> = b.partial.into_iter().flatten().collect();
    if let Some(k) = beam {
        full.sort_by(|a, b| a.q.total_cmp(&b.q).then(a.label.cmp(&b.label)));
        // A kept unary state names a state of this same candidate: keep that one too.
        let mut keep: Vec<bool> = (0..full.len()).map(|i| i < k || full[i].label == g.axiom).collect();
        loop {
            let needed: Vec<LabelId> = full
                .iter()
                .zip(&keep)
                .filter(|(_, &kept)| kept)
                .flat_map(|(f, _)| f.kids.iter().filter(|kid| kid.0 == x).map(|kid| kid.1))
                .collect();
            let mut changed = false;
            for (i, f) in full.iter().enumerate() {
                if !keep[i] && needed.contains(&f.label) {
                    keep[i] = true;
                    changed = true;
                }
            }
            if !changed {
                break;
            }
        }
        let mut flags = keep.into_iter();
        full.retain(|_| flags.next().unwrap_or(false));
        partial.sort_by(|a, b| a.score.total_cmp(&b.score).then(a.label.cmp(&b.label)));
        partial.truncate(k);
    }
    full.sort_by_key(|f| f.label);
    States { full, partial }
}

/// Parses a scene with the DP: the lowest-energy hierarchy found, always a valid parse.
/// Where the children bound leaves no parse (leaves that only groups may hold, more of
/// them than the bound lets its groups take), the search runs again without it.
pub fn parse_scene(g: &Grammar, scene: &Scene, options: &DpOptions) -> Result<Parse, ParseError> {
    parse_sampled(g, scene, &sample_scene(scene, g.options.sample_seed), options)
}

/// [`parse_scene`] on the scene's samples, already drawn with the grammar's seed.
pub fn parse_sampled(g: &Grammar, scene: &Scene, samples: &[LeafSamples], options: &DpOptions) -> Result<Parse, ParseError> {
    match search(g, scene, samples, options) {
        Err(ParseError::NoParse { .. }) if options.children.is_some() => {
            search(g, scene, samples, &DpOptions { children: None, ..*options })
        }
        found => found,
    }
}

fn search(g: &Grammar, scene: &Scene, samples: &[LeafSamples], options: &DpOptions) -> Result<Parse, ParseError> {
    let leaf_boxes: Vec<Aabb> = samples.iter().map(|s| s.aabb).collect();
    let over = |held: usize, size: usize| ParseError::OverMemory {
        scene: scene.id.clone(),
        leaves: scene.leaves.len(),
        limit: format_bytes(options.max_memory.unwrap_or(usize::MAX)),
        held: format_bytes(held),
        size,
    };
    let candidate_options = CandidateOptions { max_bytes: options.max_memory, ..options.candidates };
    let mut objects = options.objects.map(|o| propose_objects(&leaf_boxes, &o)).unwrap_or_default();
    if options.input_hierarchy {
        let ids: Vec<&str> = scene.leaves.iter().map(|l| l.id.as_str()).collect();
        let first = (ids.len() + objects.len()) as u32;
        objects.extend(hierarchy_merges(&ids, &leaf_boxes, first, &options.objects.unwrap_or_default()));
    }
    crate::progress::stage("proposing candidate groups", 0);
    let cands = propose(&leaf_boxes, &objects, &candidate_options).map_err(|e| over(e.bytes, e.size))?;
    // Each candidate's shape descriptor and box, its leaves widened one candidate at a time:
    // a copy of every leaf list would hold more than the candidates themselves.
    let (descriptors, boxes): (Vec<[f64; SHAPE_DIMS]>, Vec<Aabb>) = cands
        .leaves
        .par_iter()
        .map(|l| {
            let l: Vec<usize> = l.iter().map(|&i| i as usize).collect();
            (shape_descriptor(samples, &l), union_box(samples, &l))
        })
        .unzip();
    let n_labels = g.labels.len();
    let mut pos = vec![vec![-1i16; n_labels]; n_labels];
    let mut parents = vec![Vec::new(); n_labels];
    for rule in g.rules.iter().flatten() {
        for (i, &c) in rule.rhs.iter().enumerate() {
            pos[rule.lhs][c] = i as i16;
            parents[c].push(rule.lhs);
        }
    }
    let cap = (0..n_labels).map(|l| options.children.map_or(usize::MAX, |b| b.cap(g, l))).collect();
    let pair_bound = (0..n_labels)
        .map(|l| {
            let n = g.rules[l].as_ref().map_or(0, |r| r.rhs.len());
            (0..n * n).map(|_| AtomicU64::new(NOT_YET)).collect()
        })
        .collect();
    // Leaf i is candidate i: the singletons come first. The tables take at most a quarter
    // of a memory ceiling.
    let budget = PART_PAIRS_BUDGET.min(options.max_memory.map_or(usize::MAX, |max| max / 4));
    let part_pairs = PartPairs::new(g, &leaf_boxes, budget);
    let rhs = (0..n_labels)
        .map(|l| {
            let mut labels = g.rules[l].as_ref().map_or_else(Vec::new, |r| r.rhs.clone());
            labels.sort_unstable();
            labels
        })
        .collect();
    let ctx = Context { g, part_pairs, pos, parents, rhs, order: g.children_first_order(), cap, pair_bound, boxes, descriptors };
    let mut states: Vec<States> = vec![States::default(); cands.len()];
    let mut held = cands.bytes() + cands.len() * std::mem::size_of::<States>();
    crate::progress::stage("grouping candidates", cands.len() as u64);
    let mut done = 0;
    for size in 1..cands.by_size.len() {
        let computed: Vec<(CandId, States)> =
            cands.by_size[size].par_iter().map(|&x| (x, compute_states(&ctx, &cands, &states, x, options.label_beam))).collect();
        done += computed.len() as u64;
        crate::progress::advance(done);
        for (x, s) in computed {
            held += s.bytes();
            states[x as usize] = s;
        }
        let total = held + ctx.part_pairs.bytes();
        if options.max_memory.is_some_and(|max| total > max) {
            return Err(over(total, size));
        }
    }
    let all: Vec<usize> = (0..scene.leaves.len()).collect();
    let no_parse = |why: String| ParseError::NoParse { scene: scene.id.clone(), grammar: g.id.clone(), why };
    let root = cands.find(&all).ok_or_else(|| no_parse("the whole scene is not a candidate".into()))?;
    if states[root as usize].q(g.axiom).is_none() {
        return Err(no_parse(format!("no state labels the whole scene {:?}", g.name(g.axiom))));
    }
    let tree = rebuild(&states, &cands.leaves, root, g.axiom);
    let stats = ParseStats {
        leaves: scene.leaves.len(),
        candidates: cands.len(),
        partitions: cands.partition_count(),
        states: states.iter().map(|s| s.full.len() + s.partial.len()).sum(),
        missing_true_internal: scene.truth.as_ref().map(|t| missing_true_internal(t, &cands)),
        peak_state_bytes: states.iter().map(States::bytes).sum(),
        search_energy: states[root as usize].q(g.axiom).map(|f| f.q),
    };
    Ok(Parse::scored(g, samples, tree, stats))
}

fn rebuild(states: &[States], leaves: &[Vec<u32>], x: CandId, label: LabelId) -> ParseNode {
    let state = states[x as usize].q(label).expect("back-pointers name kept states");
    ParseNode {
        label,
        leaves: leaves[x as usize].iter().map(|&i| i as usize).collect(),
        children: state.kids.iter().map(|&(c, l)| rebuild(states, leaves, c, l)).collect(),
    }
}
