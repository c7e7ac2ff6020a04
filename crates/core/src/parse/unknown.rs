//! The honest `unknown` (real-scenes issue, item 2): an object node of the grammar's own
//! `unknown` label (learned from objects annotated so), and after the search an object node
//! whose shape no object label of the grammar explains better than its null model, by
//! more than the threshold, is written `unknown` instead of as the nearest look-alike; its leaves stay
//! under it, where the search put it. The search and the energies are the grammar's: the
//! parse is what the grammar believes, the mark says where it should not be believed. In a
//! pipeline a wrong label costs more than no label.

use crate::density::DiagGaussian;
use crate::descriptor::{sample_scene, shape_descriptor, LeafSamples};
use crate::grammar::null::log_ratio;
use crate::grammar::{Basis, Grammar, ParseNode, Term, UNKNOWN};
use crate::scene::{Content, Node, Scene};

use super::Parse;

/// Which threshold decides `unknown` by the null model's test (objects of the grammar's
/// own `unknown` label are unknown under any).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum UnknownThreshold {
    /// The grammar's own, chosen on held-out training scenes; nothing is unknown under a
    /// grammar without a null model.
    Learned,
    /// No null model's test.
    Off,
    /// This log-likelihood ratio of label against null model, nats.
    At(f64),
}

impl UnknownThreshold {
    /// The threshold under `g`, if any.
    pub fn under(self, g: &Grammar) -> Option<f64> {
        match self {
            UnknownThreshold::Off => None,
            UnknownThreshold::Learned => g.null.as_ref().map(|n| n.threshold),
            UnknownThreshold::At(t) => g.null.as_ref().map(|_| t),
        }
    }
}

/// Sets `parse.unknown`: in pre-order (the order of `node_energies`), which nodes are
/// objects the grammar explains worse than its null model by more than the threshold.
/// A node of the grammar's own `unknown` label is unknown whatever the threshold.
pub fn mark_unknown(g: &Grammar, scene: &Scene, parse: &mut Parse, threshold: UnknownThreshold) {
    if g.unknown_label().is_none() && threshold.under(g).is_none() {
        parse.unknown.clear();
        return;
    }
    mark_unknown_sampled(g, &sample_scene(scene, g.options.sample_seed), parse, threshold);
}

/// [`mark_unknown`] on the scene's samples, already drawn with the grammar's seed.
pub fn mark_unknown_sampled(g: &Grammar, samples: &[LeafSamples], parse: &mut Parse, threshold: UnknownThreshold) {
    parse.unknown.clear();
    let own = g.unknown_label();
    // The null model's test: its threshold and the null model.
    let test = threshold.under(g).zip(g.null.as_ref());
    if own.is_none() && test.is_none() {
        return;
    }
    // Architecture is never unknown (the null model is of furniture and clutter).
    let furniture_labels = g.furniture_labels();
    let furniture: Vec<&DiagGaussian> = furniture_labels.iter().map(|&l| &g.coverage[l]).collect();
    let is_unknown = |n: &ParseNode| {
        Some(n.label) == own
            || test.is_some_and(|(t, null)| {
                furniture_labels.contains(&n.label)
                    && log_ratio(furniture.iter().copied(), null, &shape_descriptor(samples, &n.leaves)) < t
            })
    };
    pre_order(&parse.tree, &is_unknown, &mut parse.unknown);
}

/// The shape energy of an object the null model explains and no label does (one that
/// will be marked unknown), where the refinement charges it (`refine.rs`): what the null
/// model gives its shape, weighted by `t` (the object's T(x), like any shape term), less
/// the threshold once. Once per object, as the marking weighs an object: granted per part
/// (`t` times), it paid the descent hundreds of nats to cut a plant of 63 leaves into
/// four unknown pieces (`docs/algorithm.md`, "Refinement").
pub fn outlier_shape_energy(t: f64, null_log_pdf: f64, threshold: f64) -> f64 {
    -t * null_log_pdf - threshold
}

/// The energy by which grammars compete for a scene (`--grammar auto`, `job.rs`): the
/// parse's energy with the shape of each object left `unknown` explained as clutter
/// instead of by its label, `−T(x) log P_clutter(x)` in place of `−T(x) log P_g(l, x)`
/// (also on an object of the grammar's own `unknown` label, whose single Gaussian is
/// broader than the mixture: with it, a grammar that knows no desk won rooms of desks by
/// calling them clutter, `tests/unknown.rs`).
/// Raw energies are decided by the few objects a grammar cannot explain: a bathroom's
/// pile of towels forced into a plant of 14 meshes cost the bathroom grammar 18,398 nats,
/// and the bedroom grammar, with a broader plant, won the room. The clutter mixture, not
/// the broad density: the broad one is fitted on the grammar's own furniture, so under an
/// office grammar a bed left unknown is some office object, cheap, and the office grammar
/// won a bedroom by leaving its furniture unknown. Every grammar's clutter model is a
/// density over the same descriptors, so the sums compare.
pub fn selection_energy(g: &Grammar, scene: &Scene, parse: &Parse) -> f64 {
    if !needs_samples(g, parse) {
        return parse.energy.total();
    }
    selection_energy_sampled(g, &sample_scene(scene, g.options.sample_seed), parse)
}

/// Whether the selection energy differs from the parse's: some object left unknown, or a
/// grammar whose geometry term reads shapes at their best author scale.
fn needs_samples(g: &Grammar, parse: &Parse) -> bool {
    (g.null.is_some() && parse.unknown.iter().any(|&u| u)) || reads_author_scale(g)
}

fn reads_author_scale(g: &Grammar) -> bool {
    g.options.author_scale_sigma.is_some() && g.terms.on(Term::Geometry)
}

/// [`selection_energy`] on the scene's samples, already drawn with the grammar's seed.
/// Each node is also charged for the author scale its shape was read at: its label's
/// density as it is replaces the one at the best scale. Within a grammar, an
/// author's scaling of one model must not make it another label; between grammars, the
/// freedom favours the grammar whose furniture is the wrong size (with it, 2 of 8 held-out
/// living rooms went to the bedroom grammar; docs/algorithm.md, "Grammars compete at
/// scale one").
pub fn selection_energy_sampled(g: &Grammar, samples: &[LeafSamples], parse: &Parse) -> f64 {
    let total = parse.energy.total();
    if !needs_samples(g, parse) {
        return total;
    }
    let scaled = reads_author_scale(g);
    let mut nodes = Vec::new();
    fn collect<'a>(n: &'a ParseNode, out: &mut Vec<&'a ParseNode>) {
        out.push(n);
        n.children.iter().for_each(|c| collect(c, out));
    }
    collect(&parse.tree, &mut nodes);
    // Each node whose shape the competition reads otherwise than the parse did: its shape
    // energy replaced by the other density's, −T(x) log p(x).
    let change: f64 = nodes
        .iter()
        .zip(&parse.node_energies)
        .enumerate()
        .map(|(i, (n, own))| {
            // No marks (a parse not yet marked) is nothing unknown.
            let unknown = parse.unknown.get(i).copied().unwrap_or(false);
            let d = || shape_descriptor(samples, &n.leaves);
            let log_pdf = match g.null.as_ref() {
                Some(null) if unknown => null.log_pdf_as_clutter(&d()),
                _ if scaled => g.geometry[n.label].log_pdf(&d()),
                _ => return 0.0,
            };
            -crate::grammar::energy::t_weight(n.children.len()) * log_pdf - own.of_basis(Basis::Shape)
        })
        .sum();
    total + change
}

fn pre_order(n: &ParseNode, is_unknown: &impl Fn(&ParseNode) -> bool, out: &mut Vec<bool>) {
    out.push(is_unknown(n));
    for c in &n.children {
        pre_order(c, is_unknown, out);
    }
}

/// The labeled tree of a parse, parts folded into their objects, with the nodes marked
/// unknown labeled [`UNKNOWN`].
pub fn labeled_tree(g: &Grammar, parse: &Parse) -> Node {
    let mut marks = parse.unknown.iter().copied();
    relabel(g, &parse.tree, &mut marks)
}

fn relabel(g: &Grammar, n: &ParseNode, marks: &mut impl Iterator<Item = bool>) -> Node {
    let unknown = marks.next().unwrap_or(false);
    let label = if unknown { UNKNOWN.to_owned() } else { g.name(n.label).to_owned() };
    if g.is_object_node(n) {
        // Part children fold into their object, and so do their marks.
        for _ in &n.children {
            marks.next();
        }
        Node { label, content: Content::Leaves(n.leaves.clone()) }
    } else {
        Node { label, content: Content::Children(n.children.iter().map(|c| relabel(g, c, marks)).collect()) }
    }
}

#[cfg(test)]
mod tests {
    use super::outlier_shape_energy;

    #[test]
    fn an_outlier_is_charged_its_weighted_null_energy_less_the_threshold_once() {
        // T(x) = 4 (five parts), log P_null = 2.5, τ = 8: −4 · 2.5 − 8
        assert_eq!(outlier_shape_energy(4.0, 2.5, 8.0), -18.0);
        // Cut into pieces of T 1 and 2 (two and three parts) whose shapes the null model
        // gives the same density, the pieces together gain one more τ, not T(x) of them.
        let whole = outlier_shape_energy(4.0, 2.5, 8.0);
        let pieces = outlier_shape_energy(1.0, 2.5, 8.0) + outlier_shape_energy(2.0, 2.5, 8.0);
        assert_eq!(pieces - whole, 2.5 - 8.0);
    }
}
