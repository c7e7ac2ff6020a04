//! The local search after the DP (`parse::refine`): it never raises the energy, always
//! leaves a valid parse of every leaf once, and mends what the DP's pruning typically
//! leaves: an object split in two, a piece in the wrong group, the pieces of an object in
//! a group that cannot hold it.

mod common;

use scenegrammar::descriptor::sample_scene;
use scenegrammar::grammar::{learn, Grammar, LearnOptions, ParseNode};
use scenegrammar::parse::refine::refine;
use scenegrammar::parse::{parse_with_structure, score, DpOptions, RefineOptions, UnknownThreshold};
use scenegrammar::scene::Scene;

fn grammar() -> Grammar {
    learn(&common::training_set(41), None, &LearnOptions::default()).unwrap()
}

fn valid(g: &Grammar, scene: &Scene, tree: &ParseNode) {
    g.validate(tree, scene.leaves.len()).unwrap();
    let mut leaves = tree.leaves.clone();
    leaves.sort_unstable();
    assert_eq!(leaves, (0..scene.leaves.len()).collect::<Vec<_>>(), "every leaf once");
}

fn refined(g: &Grammar, scene: &Scene, tree: &ParseNode) -> ParseNode {
    let samples = sample_scene(scene, g.options.sample_seed);
    refine(g, &samples, tree, &[], &RefineOptions::default(), None)
}

#[test]
fn refinement_never_raises_the_dp_energy_and_keeps_a_valid_parse() {
    let g = grammar();
    for i in 0..16 {
        let scene = common::hidden(common::room(4100 + i, 14));
        // With `unknown` off the refinement descends the energy itself (with it, geometry
        // is capped by the null model's).
        let options = DpOptions { unknown: UnknownThreshold::Off, ..DpOptions::default() };
        let dp = parse_with_structure(&g, &scene, &DpOptions { refine: None, ..options }).unwrap();
        let after = parse_with_structure(&g, &scene, &options).unwrap();
        valid(&g, &scene, &after.tree);
        assert!(
            after.energy.total() <= dp.energy.total() + 1e-6,
            "{}: refined {} > DP {}",
            scene.id,
            after.energy.total(),
            dp.energy.total()
        );
    }
}

/// The truth with the upper part of its first split shelf taken out as a shelf of its own.
fn split_shelf(g: &Grammar, scene: &Scene) -> Option<ParseNode> {
    let mut tree = g.parse_node(scene.truth.as_ref().unwrap()).unwrap();
    let shelf = g.label("shelf").unwrap();
    for area in &mut tree.children {
        let Some(k) = area.children.iter().position(|c| c.label == shelf && c.children.len() == 2) else { continue };
        let top = area.children[k].children.pop().unwrap();
        let split = &mut area.children[k];
        split.leaves = split.children[0].leaves.clone();
        *split = ParseNode { label: shelf, leaves: split.leaves.clone(), children: vec![] };
        area.children.push(ParseNode { label: shelf, leaves: top.leaves, children: vec![] });
        return Some(tree);
    }
    None
}

#[test]
fn refinement_joins_an_object_split_in_two() {
    let g = grammar();
    let mut mended = 0;
    for i in 0..40 {
        let scene = common::room(4200 + i, 14);
        let Some(damaged) = split_shelf(&g, &scene) else { continue };
        let truth = score(&g, &scene, g.parse_node(scene.truth.as_ref().unwrap()).unwrap()).energy.total();
        let before = score(&g, &scene, damaged.clone()).energy.total();
        let tree = refined(&g, &scene, &damaged);
        valid(&g, &scene, &tree);
        let after = score(&g, &scene, tree).energy.total();
        assert!(after <= before + 1e-6, "{}: {after} > {before}", scene.id);
        if truth < before {
            assert!(after <= truth + 1e-6, "{}: the split shelf is not mended ({after} > truth {truth})", scene.id);
            mended += 1;
        }
    }
    assert!(mended >= 3, "only {mended} rooms to check");
}

/// The truth with its first desk's chair moved into another group.
fn chair_elsewhere(g: &Grammar, scene: &Scene) -> Option<ParseNode> {
    let mut tree = g.parse_node(scene.truth.as_ref().unwrap()).unwrap();
    let (desk_area, chair) = (g.label("desk_area").unwrap(), g.label("chair").unwrap());
    let from = tree.children.iter().position(|c| c.label == desk_area && c.children.len() >= 3)?;
    let to = tree.children.iter().position(|c| c.label == desk_area && !std::ptr::eq(c, &tree.children[from]))?;
    let k = tree.children[from].children.iter().position(|c| c.label == chair)?;
    let moved = tree.children[from].children.remove(k);
    tree.children[from].leaves.retain(|l| !moved.leaves.contains(l));
    tree.children[to].leaves.extend_from_slice(&moved.leaves);
    tree.children[to].leaves.sort_unstable();
    tree.children[to].children.push(moved);
    Some(tree)
}

#[test]
fn refinement_moves_an_object_back_to_its_group() {
    let g = grammar();
    let mut checked = 0;
    for i in 0..60 {
        let scene = common::room(4300 + i, 14);
        let Some(damaged) = chair_elsewhere(&g, &scene) else { continue };
        let truth = score(&g, &scene, g.parse_node(scene.truth.as_ref().unwrap()).unwrap()).energy.total();
        let before = score(&g, &scene, damaged.clone()).energy.total();
        let tree = refined(&g, &scene, &damaged);
        valid(&g, &scene, &tree);
        let after = score(&g, &scene, tree).energy.total();
        assert!(after <= before + 1e-6);
        if truth < before {
            assert!(after <= truth + 1e-6, "{}: the chair stays away ({after} > truth {truth})", scene.id);
            checked += 1;
        }
    }
    assert!(checked >= 2, "only {checked} rooms to check");
}

/// The truth with a split shelf taken out of its `shelf_area` (which keeps another shelf)
/// as two loose plants of the room, which holds no shelves: neither piece is a shelf where
/// it is.
fn shelf_in_pieces_elsewhere(g: &Grammar, scene: &Scene) -> Option<(ParseNode, Vec<usize>)> {
    let mut tree = g.parse_node(scene.truth.as_ref().unwrap()).unwrap();
    let (shelf, plant) = (g.label("shelf").unwrap(), g.label("plant").unwrap());
    let is_split = |s: &ParseNode| s.label == shelf && s.children.len() == 2;
    let from = tree.children.iter().position(|c| c.children.len() >= 2 && c.children.iter().any(is_split))?;
    let k = tree.children[from].children.iter().position(is_split)?;
    let split = tree.children[from].children.remove(k);
    tree.children[from].leaves.retain(|l| !split.leaves.contains(l));
    for part in &split.children {
        tree.children.push(ParseNode { label: plant, leaves: part.leaves.clone(), children: vec![] });
    }
    Some((tree, split.leaves))
}

#[test]
fn refinement_joins_pieces_into_an_object_their_group_cannot_hold() {
    let g = grammar();
    let shelf = g.label("shelf").unwrap();
    let mut mended = 0;
    for i in 0..80 {
        let scene = common::room(4400 + i, 14);
        let Some((damaged, leaves)) = shelf_in_pieces_elsewhere(&g, &scene) else { continue };
        let truth = score(&g, &scene, g.parse_node(scene.truth.as_ref().unwrap()).unwrap()).energy.total();
        let before = score(&g, &scene, damaged.clone()).energy.total();
        let tree = refined(&g, &scene, &damaged);
        valid(&g, &scene, &tree);
        let after = score(&g, &scene, tree.clone()).energy.total();
        assert!(after <= before + 1e-6);
        if truth < before {
            assert!(after <= truth + 1e-6, "{}: the pieces stay apart ({after} > truth {truth})", scene.id);
            let objects = tree.children.iter().flat_map(|c| &c.children);
            assert!(objects.clone().any(|o| o.label == shelf && o.leaves == leaves), "{}: no shelf of both pieces", scene.id);
            mended += 1;
        }
    }
    assert!(mended >= 2, "only {mended} rooms to check");
}

/// With an `unknown` threshold so high that it binds on every object, an object cut out of
/// anything is cheap; a piece of architecture must still stay in the structure group (it is
/// never clutter), whatever else the descent does.
#[test]
fn no_piece_of_architecture_is_cut_out_as_clutter() {
    let train: Vec<Scene> = (0..12).map(|i| common::with_structure(common::room(4500 + i, 9)).0).collect();
    let g = learn(&train, None, &LearnOptions::default()).unwrap();
    assert!(g.null.is_some() && g.architecture().is_some());
    let mut checked = 0;
    for i in 0..6 {
        let (scene, arch) = common::with_structure(common::room(4600 + i, 9));
        let truth = g.parse_node(scene.truth.as_ref().unwrap()).unwrap();
        let samples = sample_scene(&scene, g.options.sample_seed);
        let tree = refine(&g, &samples, &truth, &[], &RefineOptions::default(), Some(1e4));
        valid(&g, &scene, &tree);
        let (structure, _) = g.architecture().unwrap();
        let kept: Vec<usize> = tree.children.iter().filter(|c| c.label == structure).flat_map(|c| c.leaves.clone()).collect();
        assert!(arch.iter().all(|l| kept.contains(l)), "{}: architecture {arch:?} left the structure group {kept:?}", scene.id);
        checked += 1;
    }
    assert_eq!(checked, 6);
}
