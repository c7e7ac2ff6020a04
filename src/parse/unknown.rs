//! The honest `unknown` (real-scenes issue, item 2): after the search, an object node
//! whose shape no object label of the grammar explains better than its null model, by
//! more than the threshold, is written `unknown` instead of as the nearest look-alike; its leaves stay
//! under it, where the search put it. The search and the energies are the grammar's: the
//! parse is what the grammar believes, the mark says where it should not be believed. In a
//! pipeline a wrong label costs more than no label.

use crate::density::DiagGaussian;
use crate::descriptor::{sample_scene, shape_descriptor};
use crate::grammar::null::log_ratio;
use crate::grammar::{Grammar, LabelKind, ParseNode, UNKNOWN};
use crate::scene::{Content, Node, Scene};

use super::Parse;

/// Which threshold decides `unknown`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum UnknownThreshold {
    /// The grammar's own, chosen on held-out training scenes; nothing is unknown under a
    /// grammar without a null model.
    Learned,
    /// Nothing is unknown.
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
pub fn mark_unknown(g: &Grammar, scene: &Scene, parse: &mut Parse, threshold: UnknownThreshold) {
    parse.unknown.clear();
    let (Some(t), Some(null)) = (threshold.under(g), g.null.as_ref()) else { return };
    let samples = sample_scene(scene, g.options.sample_seed);
    // Architecture is never unknown (the null model is of furniture and clutter).
    let architecture = g.architecture().map(|(_, labels)| labels).unwrap_or_default();
    let furniture: Vec<&DiagGaussian> = (0..g.labels.len())
        .filter(|l| g.labels[*l].kind == LabelKind::Object && !architecture.contains(l))
        .map(|l| &g.geometry[l])
        .collect();
    let is_unknown = |n: &ParseNode| {
        g.labels[n.label].kind == LabelKind::Object
            && !architecture.contains(&n.label)
            && log_ratio(furniture.iter().copied(), null, &shape_descriptor(&samples, &n.leaves)) < t
    };
    pre_order(&parse.tree, &is_unknown, &mut parse.unknown);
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
