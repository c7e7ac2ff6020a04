//! Architecture and loose objects first (real-scenes issue, item 3). Walls, floor,
//! ceiling, doors and windows are large planar meshes that the geometry term alone
//! recognises, but inside the furniture's search they cost it dearly: a `structure` group
//! of twenty wall pieces is never a candidate, and its pieces are proposed into furniture
//! groups. Loose objects do the same on a smaller scale: the books, phones and plates on a
//! sofa or a table lie between the members of the group they do not belong to, so the
//! nearest-first candidate growth never proposes the group (a living room's sofa, TV stand
//! and TV, 5 m apart). So, when the grammar has a `structure` group below its axiom, the
//! leaves whose best object label by shape alone is one of that group's objects form the
//! `structure` node (when that label beats every furniture object and part label by
//! `DpOptions::loose_margin` nats: a realistic cabinet's panels look like wall pieces);
//! the leaves whose best label is one the grammar only places directly
//! below its axiom (no group rule holds it), by a margin of `DpOptions::loose_margin`
//! nats over every group member's label, become loose objects; the DP parses the rest.
//! They are joined below the root and the whole tree is scored by the energy function.
//! Measured on ProcTHOR-1k in `docs/algorithm.md`.

use crate::baseline::{best_object, leaf_log_geometry};
use crate::grammar::{Grammar, LabelKind, ParseNode};
use crate::scene::Scene;

use crate::descriptor::sample_scene;
use crate::mesh::Aabb;

use super::objects::{merge_sets, propose_objects};
use super::refine::refine;
use super::{parse_scene, score, DpOptions, Parse, ParseError, ParseStats};

/// Parses `scene`, taking the architecture out first when the grammar models it, then
/// refines the DP's parse by local search (`refine.rs`) unless told not to.
pub fn parse_with_structure(g: &Grammar, scene: &Scene, options: &DpOptions) -> Result<Parse, ParseError> {
    let parse = structured(g, scene, options)?;
    let Some(refine_options) = options.refine else { return Ok(parse) };
    let samples = sample_scene(scene, g.options.sample_seed);
    let boxes: Vec<Aabb> = samples.iter().map(|s| s.aabb).collect();
    let pieces = merge_sets(boxes.len(), &propose_objects(&boxes, &options.objects.unwrap_or_default()));
    let tree = refine(g, &samples, &parse.tree, &pieces, &refine_options, options.unknown.under(g));
    // Scored on the samples already drawn, not drawn a third time.
    let (energy, node_energies) = g.tree_energy(&samples, &tree);
    Ok(Parse { tree, energy, node_energies, stats: ParseStats { search_energy: None, ..parse.stats }, unknown: Vec::new() })
}

fn structured(g: &Grammar, scene: &Scene, options: &DpOptions) -> Result<Parse, ParseError> {
    let structure = g.architecture();
    let loose = if options.loose_margin.is_finite() { loose_only(g) } else { Vec::new() };
    if structure.is_none() && loose.is_empty() {
        return parse_scene(g, scene, options);
    }
    let parts = structure.as_ref().map(|(_, p)| p.clone()).unwrap_or_default();
    // A loose object is taken out only when its shape is surely not a group member's, nor
    // a part of an over-segmented object.
    let members: Vec<usize> = (0..g.labels.len())
        .filter(|&l| match g.labels[l].kind {
            LabelKind::Object => !loose.contains(&l),
            LabelKind::Part => true,
            _ => false,
        })
        .collect();
    // Architecture is taken out only when its shape is surely not furniture's: the
    // panels of a realistic cabinet look like wall pieces.
    let furniture: Vec<usize> = (0..g.labels.len())
        .filter(|&l| match g.labels[l].kind {
            LabelKind::Object => !parts.contains(&l),
            LabelKind::Part => g.labels[l].part_of.is_some_and(|o| !parts.contains(&o)),
            _ => false,
        })
        .collect();
    // Leaves in order, so `kept` is ascending.
    let (mut arch, mut loose_nodes, mut kept) = (Vec::new(), Vec::new(), Vec::new());
    for (leaf, row) in leaf_log_geometry(g, scene).iter().enumerate() {
        let (label, lp) = best_object(g, row);
        let node = ParseNode { label, leaves: vec![leaf], children: vec![] };
        let best = |labels: &[usize]| labels.iter().map(|&l| row[l]).fold(f64::NEG_INFINITY, f64::max);
        let best_member = best(&members);
        if parts.contains(&label) && lp - best(&furniture) >= options.loose_margin {
            arch.push(node);
        } else if loose.contains(&label) && lp - best_member >= options.loose_margin {
            loose_nodes.push(node);
        } else {
            kept.push(leaf);
        }
    }
    if (arch.is_empty() && loose_nodes.is_empty()) || kept.is_empty() {
        return parse_scene(g, scene, options);
    }
    // With the truth over the furniture, for the search's missing-candidates statistic.
    let sub = parse_scene(g, &scene.subset(&kept), options)?;
    let mut root = renumber(sub.tree, &kept);
    root.children.extend(loose_nodes);
    if let (Some((structure, _)), false) = (structure, arch.is_empty()) {
        let arch_leaves: Vec<usize> = arch.iter().map(|n| n.leaves[0]).collect();
        root.children.push(ParseNode { label: structure, leaves: arch_leaves, children: arch });
    }
    root.leaves = (0..scene.leaves.len()).collect();
    let mut parse = score(g, scene, root);
    parse.stats = ParseStats { leaves: scene.leaves.len(), search_energy: None, ..sub.stats };
    Ok(parse)
}

/// Object labels the grammar places only directly below its axiom (no group rule holds
/// them: ProcTHOR's clutter on furniture, a room's loose plants) and never splits into
/// parts (a loose object of several meshes must stay one node, which only the DP builds).
fn loose_only(g: &Grammar) -> Vec<usize> {
    let Some(axiom_rule) = &g.rules[g.axiom] else { return Vec::new() };
    axiom_rule
        .rhs
        .iter()
        .copied()
        .filter(|&l| g.labels[l].kind == LabelKind::Object && g.rules[l].is_none())
        .filter(|&l| g.rules.iter().enumerate().all(|(lhs, r)| lhs == g.axiom || r.as_ref().is_none_or(|r| !r.rhs.contains(&l))))
        .collect()
}

/// A tree over a subset's leaf indices, renumbered to the whole scene's.
fn renumber(mut n: ParseNode, kept: &[usize]) -> ParseNode {
    n.leaves = n.leaves.iter().map(|&i| kept[i]).collect();
    n.leaves.sort_unstable();
    n.children = n.children.into_iter().map(|c| renumber(c, kept)).collect();
    n
}
