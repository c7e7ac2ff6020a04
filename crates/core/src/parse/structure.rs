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
//! `DpOptions::loose_margin` nats: a realistic cabinet's panels look like wall pieces),
//! and the leaves that continue those walls face to face (`wall_continuations`: the piece
//! below a window looks like a dresser);
//! the leaves whose best label is one the grammar only places directly
//! below its axiom (no group rule holds it), by a margin of `DpOptions::loose_margin`
//! nats over every group member's label, become loose objects; the DP parses the rest.
//! They are joined below the root and the whole tree is scored by the energy function.
//! Measured on ProcTHOR-1k in `docs/algorithm.md`.

use crate::grammar::energy::{best_object, leaf_log_geometry_sampled};
use crate::grammar::{Grammar, LabelKind, ParseNode};
use crate::scene::Scene;

use crate::descriptor::{sample_scene, LeafSamples};
use crate::mesh::Aabb;

use super::dp::parse_sampled;
use super::objects::{merge_sets, propose_objects};
use super::refine::refine;
use super::{DpOptions, Parse, ParseError, ParseStats};

/// Parses `scene`, taking the architecture out first when the grammar models it, then
/// refines the DP's parse by local search (`refine.rs`) unless told not to.
pub fn parse_with_structure(g: &Grammar, scene: &Scene, options: &DpOptions) -> Result<Parse, ParseError> {
    parse_with_structure_sampled(g, scene, &sample_scene(scene, g.options.sample_seed), options)
}

/// [`parse_with_structure`] on the scene's samples, already drawn with the grammar's seed:
/// the architecture test, the search, its scoring and the refinement share them.
pub fn parse_with_structure_sampled(
    g: &Grammar,
    scene: &Scene,
    samples: &[LeafSamples],
    options: &DpOptions,
) -> Result<Parse, ParseError> {
    let parse = structured(g, scene, samples, options)?;
    let Some(refine_options) = options.refine else { return Ok(parse) };
    crate::progress::stage("refining", 0);
    let boxes: Vec<Aabb> = samples.iter().map(|s| s.aabb).collect();
    let pieces = merge_sets(boxes.len(), &propose_objects(&boxes, &options.objects.unwrap_or_default()));
    let tree = refine(g, samples, &parse.tree, &pieces, &refine_options, options.unknown.under(g));
    Ok(Parse::scored(g, samples, tree, ParseStats { search_energy: None, ..parse.stats }))
}

fn structured(g: &Grammar, scene: &Scene, samples: &[LeafSamples], options: &DpOptions) -> Result<Parse, ParseError> {
    let structure = g.architecture();
    let loose = if options.loose_margin.is_finite() { loose_only(g) } else { Vec::new() };
    if structure.is_none() && loose.is_empty() {
        return parse_sampled(g, scene, samples, options);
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
    let rows = leaf_log_geometry_sampled(g, samples);
    for (leaf, row) in rows.iter().enumerate() {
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
    let boxes: Vec<Aabb> = scene.leaves.iter().map(|l| l.mesh.aabb()).collect();
    for leaf in wall_continuations(&arch, &mut kept, &boxes) {
        let label = parts.iter().copied().max_by(|&a, &b| rows[leaf][a].total_cmp(&rows[leaf][b])).expect("architecture");
        arch.push(ParseNode { label, leaves: vec![leaf], children: vec![] });
    }
    arch.sort_by_key(|n| n.leaves[0]);
    if (arch.is_empty() && loose_nodes.is_empty()) || kept.is_empty() {
        return parse_sampled(g, scene, samples, options);
    }
    // With the truth over the furniture, for the search's missing-candidates statistic.
    let kept_samples: Vec<LeafSamples> = kept.iter().map(|&l| samples[l].clone()).collect();
    let sub = parse_sampled(g, &scene.subset(&kept), &kept_samples, options)?;
    let mut root = renumber(sub.tree, &kept);
    root.children.extend(loose_nodes);
    if let (Some((structure, _)), false) = (structure, arch.is_empty()) {
        let arch_leaves: Vec<usize> = arch.iter().map(|n| n.leaves[0]).collect();
        root.children.push(ParseNode { label: structure, leaves: arch_leaves, children: arch });
    }
    root.leaves = (0..scene.leaves.len()).collect();
    let stats = ParseStats { leaves: scene.leaves.len(), search_energy: None, ..sub.stats };
    Ok(Parse::scored(g, samples, root, stats))
}

/// Faces of one wall are this close (m), and its pieces touch within this distance.
const WALL_FACE_TOLERANCE: f64 = 0.01;
/// A wall is at most this thick (m).
const WALL_MAX_THICKNESS: f64 = 0.5;

/// The `kept` leaves that continue a piece of architecture's wall, taken out of `kept`:
/// a leaf that touches an architecture leaf thin in x or y and has both its faces in that
/// axis on the two faces of that wall, or lies inside its box. The piece of wall below a
/// window or beside a door is a box the size of a dresser or a closet and its shape alone
/// says so, and a door's leaf in its frame looks like a shower's; but no furniture spans a
/// wall's thickness face to face or stands inside it: against a wall it meets one face
/// only.
/// Repeated until nothing changes, so a wall of several pieces is followed along.
fn wall_continuations(arch: &[ParseNode], kept: &mut Vec<usize>, boxes: &[Aabb]) -> Vec<usize> {
    let thin_axis = |b: &Aabb| {
        let size = b.max - b.min;
        let axis = if size.x <= size.y { 0 } else { 1 };
        (size[axis] <= WALL_MAX_THICKNESS && size[axis] < size[1 - axis]).then_some(axis)
    };
    // Each wall with its thin axis.
    let mut walls: Vec<(usize, usize)> =
        arch.iter().filter_map(|n| thin_axis(&boxes[n.leaves[0]]).map(|k| (n.leaves[0], k))).collect();
    let mut found = Vec::new();
    loop {
        let continues = |leaf: usize| {
            walls.iter().any(|&(w, k)| {
                let (a, b) = (&boxes[w], &boxes[leaf]);
                let face_to_face = (a.min[k] - b.min[k]).abs() <= WALL_FACE_TOLERANCE
                    && (a.max[k] - b.max[k]).abs() <= WALL_FACE_TOLERANCE
                    && a.distance(b) <= WALL_FACE_TOLERANCE;
                let inside =
                    (0..3).all(|i| b.min[i] >= a.min[i] - WALL_FACE_TOLERANCE && b.max[i] <= a.max[i] + WALL_FACE_TOLERANCE);
                face_to_face || inside
            })
        };
        let (new, rest): (Vec<usize>, Vec<usize>) = kept.iter().partition(|&&l| continues(l));
        if new.is_empty() {
            return found;
        }
        *kept = rest;
        walls.extend(new.iter().filter_map(|&l| thin_axis(&boxes[l]).map(|k| (l, k))));
        found.extend(new);
    }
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

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DVec3;

    fn cuboid(min: [f64; 3], max: [f64; 3]) -> Aabb {
        Aabb { min: DVec3::from(min), max: DVec3::from(max) }
    }

    fn wall(leaf: usize) -> ParseNode {
        ParseNode { label: 0, leaves: vec![leaf], children: vec![] }
    }

    #[test]
    fn a_wall_is_followed_through_its_pieces_and_furniture_against_it_is_not() {
        let boxes = [
            cuboid([0.0, 0.0, 0.0], [0.2, 3.0, 2.5]),   // 0: a wall, recognised
            cuboid([0.0, 3.0, 0.0], [0.2, 4.0, 0.9]),   // 1: the piece below a window beside it
            cuboid([0.2, 3.0, 0.0], [0.7, 4.0, 0.9]),   // 2: a dresser against the wall
            cuboid([0.0, 4.0, 0.0], [0.2, 5.0, 2.5]),   // 3: the wall beyond the window, off piece 1
            cuboid([0.0, 6.0, 0.0], [0.2, 7.0, 0.9]),   // 4: wall-thick, but touching no wall
            cuboid([0.03, 0.5, 2.5], [0.17, 1.5, 2.6]), // 5: a box on top, thinner than the wall
            cuboid([0.08, 1.0, 0.0], [0.12, 1.9, 2.0]), // 6: a door's leaf inside the wall's box
            cuboid([0.2, 1.0, 1.0], [0.3, 1.1, 1.1]),   // 7: its handle, outside the wall's face
        ];
        let mut kept = vec![1, 2, 3, 4, 5, 6, 7];
        let mut found = wall_continuations(&[wall(0)], &mut kept, &boxes);
        found.sort_unstable();
        assert_eq!(found, vec![1, 3, 6]);
        assert_eq!(kept, vec![2, 4, 5, 7]);
        // Nothing is architecture: nothing is followed.
        let mut kept = vec![0, 1, 2];
        assert!(wall_continuations(&[], &mut kept, &boxes).is_empty());
        assert_eq!(kept, vec![0, 1, 2]);
    }
}
