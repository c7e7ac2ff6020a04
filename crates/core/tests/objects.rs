//! Objects from parts and the input's prim hierarchy as soft evidence (`parse::objects`):
//! the same rooms parsed as a flattened soup, under one Xform per object, and under random
//! Xforms. One Xform per object hands the parse its objects; a random hierarchy must not
//! degrade it; every parse stays a valid tree of every leaf once.

mod common;

use scenegrammar::eval;
use scenegrammar::experiment::shuffled_hierarchy;
use scenegrammar::grammar::{learn, Grammar, LearnOptions};
use scenegrammar::parse::{labeled_tree, parse_with_structure, DpOptions};
use scenegrammar::scene::{Content, Node, Scene};

/// `scene` with each leaf under a prim named after its true object.
fn per_object_xforms(scene: &Scene) -> Scene {
    let mut out = scene.clone();
    let mut object = 0;
    scene.truth.as_ref().unwrap().walk(0, &mut |n: &Node, _| {
        if let Content::Leaves(leaves) = &n.content {
            for &l in leaves {
                out.leaves[l].id = format!("/room/{}_{object}/mesh_{l}", n.label);
            }
            object += 1;
        }
    });
    out
}

/// Object F1 and energy of a parse of `scene` (its leaf ids are its input hierarchy), with
/// or without that hierarchy.
fn parse(g: &Grammar, scene: &Scene, input_hierarchy: bool) -> (f64, f64) {
    let options = DpOptions { input_hierarchy, ..DpOptions::default() };
    let p = parse_with_structure(g, scene, &options).unwrap();
    g.validate(&p.tree, scene.leaves.len()).unwrap();
    let mut leaves = p.tree.leaves.clone();
    leaves.sort_unstable();
    assert_eq!(leaves, (0..scene.leaves.len()).collect::<Vec<_>>(), "every leaf once");
    let score = eval::score(scene, scene.truth.as_ref().unwrap(), &labeled_tree(g, &p));
    (eval::Score::weighted_f1(&score.objects), p.energy.total())
}

#[test]
fn one_xform_per_object_never_hurts_and_a_random_hierarchy_does_not_degrade_the_parse() {
    let g = learn(&common::training_set(31), None, &LearnOptions::default()).unwrap();
    let rooms: Vec<Scene> = (0..16).map(|i| common::room(3100 + i, 12)).collect();
    let (mut flat, mut per_object, mut random) = (0.0, 0.0, 0.0);
    for room in &rooms {
        // common::room's ids are a flat soup: /room/leaf_N
        assert!(room.leaves.iter().all(|l| l.id.matches('/').count() == 2));
        let (f_flat, _) = parse(&g, room, true);
        let objects = per_object_xforms(room);
        let (f_object, e_object) = parse(&g, &objects, true);
        let (_, e_ignored) = parse(&g, &objects, false);
        let (f_random, _) = parse(&g, &shuffled_hierarchy(room, 7), true);
        // Leaf ids seed the point sampling, so only parses of the same ids compare in energy.
        assert!(
            e_object <= e_ignored + 1e-6,
            "{}: the objects are candidates, so no worse a parse ({e_object} > {e_ignored})",
            room.id
        );
        flat += f_flat;
        per_object += f_object;
        random += f_random;
    }
    let n = rooms.len() as f64;
    assert!(per_object >= flat - 1e-9, "one Xform per object: {:.4} against {:.4}", per_object / n, flat / n);
    assert!(random >= flat - 0.005 * n, "random Xforms: {:.4} against {:.4}", random / n, flat / n);
}
