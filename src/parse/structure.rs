//! Architecture first (real-scenes issue, item 3). Walls, floor, ceiling, doors and
//! windows are large planar meshes that the geometry term alone recognises, but inside the
//! furniture's search they cost it dearly: a `structure` group of twenty wall pieces is
//! never a candidate, and its pieces are proposed into furniture groups (measured on
//! ProcTHOR-1k bedrooms, `docs/algorithm.md`). So, when the grammar has a `structure`
//! group below its axiom, the leaves whose best object label by shape alone is one of that
//! group's objects form the `structure` node, and the DP parses the rest; the two are
//! joined below the root and the whole tree is scored by the energy function.

use crate::baseline::shape_only;
use crate::grammar::{Grammar, LabelKind, ParseNode};
use crate::scene::Scene;

use super::{parse_scene, score, DpOptions, Parse, ParseError};

/// The group label that holds the architecture.
pub const STRUCTURE: &str = "structure";

/// Parses `scene`, taking the architecture out first when the grammar models it.
pub fn parse_with_structure(g: &Grammar, scene: &Scene, options: &DpOptions) -> Result<Parse, ParseError> {
    let Some((structure, parts)) = structure_rule(g) else { return parse_scene(g, scene, options) };
    let by_shape = shape_only(g, scene).tree.children;
    let (arch, rest): (Vec<&ParseNode>, Vec<&ParseNode>) = by_shape.iter().partition(|n| parts.contains(&n.label));
    if arch.is_empty() || rest.is_empty() {
        return parse_scene(g, scene, options);
    }
    let kept: Vec<usize> = rest.iter().map(|n| n.leaves[0]).collect();
    let furniture = Scene {
        id: scene.id.clone(),
        source: scene.source.clone(),
        leaves: kept.iter().map(|&i| scene.leaves[i].clone()).collect(),
        truth: None,
    };
    let sub = parse_scene(g, &furniture, options)?;
    let mut root = renumber(sub.tree, &kept);
    let mut arch_leaves: Vec<usize> = arch.iter().map(|n| n.leaves[0]).collect();
    arch_leaves.sort_unstable();
    let children = arch.into_iter().cloned().collect();
    root.children.push(ParseNode { label: structure, leaves: arch_leaves, children });
    root.leaves = (0..scene.leaves.len()).collect();
    let mut parse = score(g, scene, root);
    parse.stats = super::ParseStats { leaves: scene.leaves.len(), search_energy: None, ..sub.stats };
    Ok(parse)
}

/// The `structure` group below the axiom and its object labels, if the grammar has them.
fn structure_rule(g: &Grammar) -> Option<(usize, Vec<usize>)> {
    let s = g.label(STRUCTURE).filter(|&s| g.labels[s].kind == LabelKind::Group)?;
    g.rules[g.axiom].as_ref()?.position(s)?;
    let parts: Vec<usize> = g.rules[s].as_ref()?.rhs.iter().copied().filter(|&l| g.labels[l].kind == LabelKind::Object).collect();
    (!parts.is_empty()).then_some((s, parts))
}

/// A tree over a subset's leaf indices, renumbered to the whole scene's.
fn renumber(mut n: ParseNode, kept: &[usize]) -> ParseNode {
    n.leaves = n.leaves.iter().map(|&i| kept[i]).collect();
    n.leaves.sort_unstable();
    n.children = n.children.into_iter().map(|c| renumber(c, kept)).collect();
    n
}
