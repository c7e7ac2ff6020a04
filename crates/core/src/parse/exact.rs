//! Exact search for small scenes (paper Sec. 6.4, Figure 13): the minimum of the same
//! energy over every valid hierarchy, to measure how often the DP finds the optimum.
//!
//! Q*(S, l), the lowest energy of a subtree labeled l over leaf set S, depends only on S
//! and l, so it is memoised over all subsets; but a node's energy is not a sum over its
//! children (cardinalities, T(x) and the pairwise spatial mean couple them), so for each
//! (S, l) every partition of S into labeled children is enumerated. Exponential: refused
//! above [`EXACT_LEAF_LIMIT`] leaves.

use crate::descriptor::{sample_scene, shape_descriptor, SHAPE_DIMS};
use crate::grammar::energy::union_box;
use crate::grammar::{Grammar, LabelId, LabelKind, ParseNode};
use crate::mesh::Aabb;
use crate::scene::Scene;

use super::{Parse, ParseError, ParseStats};

/// Largest scene the exact search accepts.
pub const EXACT_LEAF_LIMIT: usize = 10;

#[derive(Clone)]
struct Best {
    q: f64,
    kids: Vec<(u16, LabelId)>,
}

struct Search<'a> {
    g: &'a Grammar,
    descriptors: Vec<[f64; SHAPE_DIMS]>,
    boxes: Vec<Aabb>,
    /// `best[mask][label]`
    best: Vec<Vec<Option<Best>>>,
    /// Labels with a state at each mask, for enumeration.
    labeled: Vec<Vec<LabelId>>,
}

/// What the enumeration of one (S, l) accumulates along the current partial partition.
struct Partial {
    kids: Vec<(u16, LabelId)>,
    counts: Vec<usize>,
    pair_sum: f64,
    s: f64,
}

impl Search<'_> {
    fn enumerate(&mut self, whole: u16, rest: u16, l: LabelId, acc: &mut Partial, out: &mut Option<Best>) {
        let g = self.g;
        let rule = g.rules[l].as_ref().expect("non-terminal");
        if rest == 0 {
            if acc.kids.len() >= 2 {
                let e = g.energy_by_basis(l, &self.descriptors[whole as usize], acc.kids.len(), &acc.counts, acc.pair_sum);
                let q = e.total() + acc.s;
                if out.as_ref().is_none_or(|b| q < b.q) {
                    *out = Some(Best { q, kids: acc.kids.clone() });
                }
            }
            return;
        }
        let low = rest & rest.wrapping_neg();
        let others = rest & !low;
        // every block containing the lowest remaining leaf: low ∪ (any subset of others)
        let mut sub = others;
        loop {
            let block = low | sub;
            if block != whole {
                for li in 0..self.labeled[block as usize].len() {
                    let c = self.labeled[block as usize][li];
                    let Some(at) = rule.position(c) else { continue };
                    let q = self.best[block as usize][c].as_ref().expect("labeled").q;
                    let mut added = 0.0;
                    for &(k, kl) in &acc.kids {
                        let (pk, bk, bb) =
                            (rule.position(kl).expect("on the rule"), self.boxes[k as usize], self.boxes[block as usize]);
                        added += g.log_pairs_both(l, at, pk, &bb, &bk);
                    }
                    acc.kids.push((block, c));
                    acc.counts[at] += 1;
                    acc.pair_sum += added;
                    acc.s += q;
                    self.enumerate(whole, rest & !block, l, acc, out);
                    acc.s -= q;
                    acc.pair_sum -= added;
                    acc.counts[at] -= 1;
                    acc.kids.pop();
                }
            }
            if sub == 0 {
                break;
            }
            sub = (sub - 1) & others;
        }
    }
}

/// The lowest-energy valid hierarchy of a scene of at most [`EXACT_LEAF_LIMIT`] leaves.
pub fn exact_parse(g: &Grammar, scene: &Scene) -> Result<Parse, ParseError> {
    let n = scene.leaves.len();
    if n > EXACT_LEAF_LIMIT {
        return Err(ParseError::TooLarge { scene: scene.id.clone(), leaves: n, method: "exact search", limit: EXACT_LEAF_LIMIT });
    }
    let samples = sample_scene(scene, g.options.sample_seed);
    let masks = 1usize << n;
    let leaves_of = |m: usize| (0..n).filter(|&i| m & (1 << i) != 0).collect::<Vec<_>>();
    let mut search = Search {
        g,
        descriptors: (0..masks)
            .map(|m| if m == 0 { [0.0; SHAPE_DIMS] } else { shape_descriptor(&samples, &leaves_of(m)) })
            .collect(),
        boxes: (0..masks).map(|m| union_box(&samples, &leaves_of(m))).collect(),
        best: vec![vec![None; g.labels.len()]; masks],
        labeled: vec![Vec::new(); masks],
    };
    let order = g.children_first_order();
    let mut by_size: Vec<usize> = (1..masks).collect();
    by_size.sort_by_key(|m| (m.count_ones(), *m));
    for mask in by_size {
        if mask.count_ones() == 1 {
            for l in g.terminal_labels() {
                let q = g.leaf_energy(l, &search.descriptors[mask]).total();
                search.best[mask][l] = Some(Best { q, kids: vec![] });
            }
        }
        for &l in &order {
            let Some(rule) = &g.rules[l] else { continue };
            // two or more children
            let mut out = None;
            let mut acc = Partial { kids: Vec::new(), counts: vec![0; rule.rhs.len()], pair_sum: 0.0, s: 0.0 };
            search.enumerate(mask as u16, mask as u16, l, &mut acc, &mut out);
            // one child: the unary rules l → c over the same leaves (not onto a part)
            for (at, &c) in rule.rhs.iter().enumerate() {
                if g.labels[c].kind == LabelKind::Part {
                    continue;
                }
                let Some(child) = &search.best[mask][c] else { continue };
                let mut counts = vec![0usize; rule.rhs.len()];
                counts[at] = 1;
                let q = g.energy_by_basis(l, &search.descriptors[mask], 1, &counts, 0.0).total() + child.q;
                if out.as_ref().is_none_or(|b| q < b.q) {
                    out = Some(Best { q, kids: vec![(mask as u16, c)] });
                }
            }
            // An object that can be split into parts also has its leaf state: keep the better.
            if let Some(o) = out {
                if search.best[mask][l].as_ref().is_none_or(|b| o.q < b.q) {
                    search.best[mask][l] = Some(o);
                }
            }
        }
        search.labeled[mask] = (0..g.labels.len()).filter(|&c| search.best[mask][c].is_some()).collect();
    }
    let root = masks - 1;
    if search.best[root][g.axiom].is_none() {
        return Err(ParseError::NoParse {
            scene: scene.id.clone(),
            grammar: g.id.clone(),
            why: "no hierarchy of these leaves is valid under the grammar".into(),
        });
    }
    let tree = rebuild(&search.best, root as u16, g.axiom, n);
    let (energy, node_energies) = g.tree_energy(&samples, &tree);
    Ok(Parse {
        tree,
        energy,
        node_energies,
        stats: ParseStats {
            leaves: n,
            candidates: masks - 1,
            states: search.best.iter().flatten().filter(|b| b.is_some()).count(),
            search_energy: search.best[root][g.axiom].as_ref().map(|b| b.q),
            ..ParseStats::default()
        },
        unknown: Vec::new(),
        confidence: Vec::new(),
    })
}

fn rebuild(best: &[Vec<Option<Best>>], mask: u16, label: LabelId, n: usize) -> ParseNode {
    let b = best[mask as usize][label].as_ref().expect("back-pointers name kept states");
    ParseNode {
        label,
        leaves: (0..n).filter(|&i| mask & (1 << i) != 0).collect(),
        children: b.kids.iter().map(|&(m, l)| rebuild(best, m, l, n)).collect(),
    }
}
