//! Per-node confidence (`parse::confidence`, `calibrate`): every object and group of a
//! parse carries a probability; each energy gap behind it is the energy change of the
//! parse with that one change made; `--min-confidence` writes unsure nodes `unknown`
//! without losing a leaf; calibration is learned on held-out scenes and read back.

mod common;

use scenegrammar::descriptor::{sample_scene, shape_descriptor};
use scenegrammar::grammar::{file, Grammar, LabelKind, LearnOptions, ParseNode, UNKNOWN};
use scenegrammar::parse::confidence::{evidence, Evidence};
use scenegrammar::parse::{labeled_tree, mark_confidence, parse_with_structure, DpOptions, Parse};
use scenegrammar::scene::Scene;

fn grammar(calibrate: bool) -> Grammar {
    scenegrammar::job::train(&common::training_set(43), None, false, &LearnOptions::default(), calibrate).unwrap()
}

fn parsed(g: &Grammar, seed: u64) -> (Scene, Parse) {
    let scene = common::hidden(common::room(seed, 12));
    let p = parse_with_structure(g, &scene, &DpOptions::default()).unwrap();
    (scene, p)
}

fn pre_order<'a>(n: &'a ParseNode, out: &mut Vec<&'a ParseNode>) {
    out.push(n);
    n.children.iter().for_each(|c| pre_order(c, out));
}

fn energy(g: &Grammar, scene: &Scene, tree: &ParseNode) -> f64 {
    g.validate(tree, scene.leaves.len()).expect("a valid parse");
    g.tree_energy(&sample_scene(scene, g.options.sample_seed), tree).0.total()
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-6 * a.abs().max(b.abs()).max(1.0)
}

fn with_leaves(label: usize, children: Vec<ParseNode>) -> ParseNode {
    let mut leaves: Vec<usize> = children.iter().flat_map(|c| c.leaves.iter().copied()).collect();
    leaves.sort_unstable();
    ParseNode { label, leaves, children }
}

#[test]
fn every_object_and_group_of_a_parse_carries_a_confidence_in_0_1() {
    let g = grammar(true);
    for seed in 0..12 {
        let (scene, mut p) = parsed(&g, 7100 + seed);
        mark_confidence(&g, &scene, &mut p, None);
        let mut nodes = Vec::new();
        pre_order(&p.tree, &mut nodes);
        assert_eq!(p.confidence.len(), nodes.len());
        for (n, c) in nodes.iter().zip(&p.confidence) {
            let is_part = g.labels[n.label].kind == LabelKind::Part;
            assert_eq!(c.is_none(), is_part, "{}: parts only go without", g.name(n.label));
            let Some(c) = c else { continue };
            assert!((0.0..=1.0).contains(&c.p), "{}: {}", g.name(n.label), c.p);
            assert!(c.alternatives.len() <= 3);
            assert!(c.alternatives.windows(2).all(|w| w[0].1 >= w[1].1), "most likely first");
            assert!(c.alternatives.iter().all(|a| a.0 != n.label && (0.0..=1.0).contains(&a.1)));
            assert!(c.p + c.alternatives.iter().map(|a| a.1).sum::<f64>() <= 1.0 + 1e-9, "{}: {c:?}", g.name(n.label));
        }
    }
}

#[test]
fn each_relabeling_gap_is_the_energy_change_of_the_relabeled_parse() {
    let g = grammar(false);
    let mut checked = 0;
    for seed in 0..8 {
        let (scene, p) = parsed(&g, 7200 + seed);
        let base = energy(&g, &scene, &p.tree);
        let ev = evidence(&g, &sample_scene(&scene, g.options.sample_seed), &p.tree);
        // Relabel each single-leaf object below a group in place, where the group allows it.
        for (gi, group) in p.tree.children.iter().enumerate() {
            for (k, child) in group.children.iter().enumerate() {
                if !child.children.is_empty() || g.labels[child.label].kind != LabelKind::Object {
                    continue;
                }
                for a in g.rules[group.label].as_ref().unwrap().rhs.iter().copied().filter(|&a| a != child.label) {
                    let mut tree = p.tree.clone();
                    tree.children[gi].children[k].label = a;
                    let gap = energy(&g, &scene, &tree) - base;
                    let e = node_evidence(&ev, &p.tree, &tree.children[gi].children[k].leaves, child.label);
                    assert!(e.labels.iter().any(|&(l, d)| l == a && close(d, gap)), "{a}: {gap} not in {:?}", e.labels);
                    checked += 1;
                }
            }
        }
    }
    assert!(checked > 10, "{checked}");
}

#[test]
fn a_membership_gap_is_the_energy_change_of_the_parse_with_the_move_made() {
    let g = grammar(false);
    let plant = g.label("plant").unwrap();
    let mut checked = 0;
    for seed in 0..10 {
        let (scene, p) = parsed(&g, 7300 + seed);
        let base = energy(&g, &scene, &p.tree);
        let ev = evidence(&g, &sample_scene(&scene, g.options.sample_seed), &p.tree);
        // Move one single-leaf object out of a group of several, up to the room as a plant.
        for (gi, group) in p.tree.children.iter().enumerate() {
            if group.children.len() < 2 || g.labels[group.label].kind != LabelKind::Group {
                continue;
            }
            for (k, child) in group.children.iter().enumerate() {
                if !child.children.is_empty() || g.labels[child.label].kind != LabelKind::Object {
                    continue;
                }
                let mut children = p.tree.children.clone();
                let mut kids = group.children.clone();
                let moved = kids.remove(k);
                children[gi] = with_leaves(group.label, kids);
                children.push(ParseNode { label: plant, ..moved.clone() });
                let tree = with_leaves(p.tree.label, children);
                let gap = energy(&g, &scene, &tree) - base;
                let group_ev = node_evidence(&ev, &p.tree, &group.leaves, group.label);
                assert!(
                    group_ev.moves.iter().any(|m| m.changing.iter().any(|&d| close(d, gap))),
                    "{gap} not among the group's moves {:?}",
                    group_ev.moves
                );
                if child.label != plant {
                    let child_ev = node_evidence(&ev, &p.tree, &child.leaves, child.label);
                    assert!(child_ev.labels.iter().any(|&(l, d)| l == plant && close(d, gap)), "{:?}", child_ev.labels);
                }
                checked += 1;
            }
        }
    }
    assert!(checked > 5, "{checked}");
}

#[test]
fn a_regrouping_gap_is_the_energy_change_of_the_parse_with_the_group_taken_apart() {
    let g = grammar(false);
    let mut checked = 0;
    let mut relabeled = 0;
    for seed in 0..10 {
        let (scene, p) = parsed(&g, 7400 + seed);
        let samples = sample_scene(&scene, g.options.sample_seed);
        let base = energy(&g, &scene, &p.tree);
        let ev = evidence(&g, &samples, &p.tree);
        // Each group of single-mesh objects under the room taken apart, its objects moved
        // to the room or into another group, each as the label that place allows that fits
        // its shape best.
        for (gi, group) in p.tree.children.iter().enumerate() {
            let single = group.children.iter().all(|c| c.children.is_empty() && g.labels[c.label].kind == LabelKind::Object);
            if g.labels[group.label].kind != LabelKind::Group || group.children.is_empty() || !single {
                continue;
            }
            let targets = std::iter::once(None).chain((0..p.tree.children.len()).filter(|&h| h != gi).map(Some));
            for target in targets {
                let at = target.map_or(p.tree.label, |h| p.tree.children[h].label);
                if target.is_some_and(|h| p.tree.children[h].children.is_empty() || g.labels[at].kind != LabelKind::Group) {
                    continue;
                }
                let rule = g.rules[at].as_ref().unwrap();
                let best = |c: &ParseNode| {
                    let d = shape_descriptor(&samples, &c.leaves);
                    let energy = |l: usize| g.leaf_energy(l, &d).total();
                    rule.rhs
                        .iter()
                        .copied()
                        .filter(|&l| g.labels[l].kind == LabelKind::Object)
                        .min_by(|&a, &b| energy(a).total_cmp(&energy(b)))
                };
                let Some(kids) =
                    group.children.iter().map(|c| Some(ParseNode { label: best(c)?, ..c.clone() })).collect::<Option<Vec<_>>>()
                else {
                    continue;
                };
                let mut children: Vec<ParseNode> = Vec::new();
                for (h, c) in p.tree.children.iter().enumerate() {
                    match h {
                        _ if h == gi => {}
                        _ if Some(h) == target => {
                            children.push(with_leaves(c.label, c.children.iter().cloned().chain(kids.iter().cloned()).collect()))
                        }
                        _ => children.push(c.clone()),
                    }
                }
                if target.is_none() {
                    children.extend(kids.iter().cloned());
                }
                let gap = energy(&g, &scene, &with_leaves(p.tree.label, children)) - base;
                if !gap.is_finite() {
                    continue;
                }
                let group_ev = node_evidence(&ev, &p.tree, &group.leaves, group.label);
                assert!(
                    group_ev.moves.iter().any(|m| m.changing.iter().any(|&d| close(d, gap))),
                    "{gap} not among the group's changes {:?}",
                    group_ev.moves
                );
                for (c, k) in group.children.iter().zip(&kids).filter(|(c, k)| c.label != k.label) {
                    let child_ev = node_evidence(&ev, &p.tree, &c.leaves, c.label);
                    assert!(child_ev.labels.iter().any(|&(l, d)| l == k.label && close(d, gap)), "{gap}: {:?}", child_ev.labels);
                    relabeled += 1;
                }
                checked += 1;
            }
        }
    }
    assert!(checked > 10 && relabeled > 5, "{checked} changes, {relabeled} relabeled objects");
}

/// The evidence of the node of `tree` over `leaves` with `label`.
fn node_evidence<'a>(ev: &'a [Option<Evidence>], tree: &ParseNode, leaves: &[usize], label: usize) -> &'a Evidence {
    let mut nodes = Vec::new();
    pre_order(tree, &mut nodes);
    let i = nodes.iter().position(|n| n.leaves == leaves && n.label == label).expect("the node");
    ev[i].as_ref().expect("evidence")
}

#[test]
fn min_confidence_writes_unsure_nodes_unknown_and_keeps_every_leaf() {
    let g = grammar(true);
    let mut unknown_seen = 0;
    for seed in 0..12 {
        let (scene, mut p) = parsed(&g, 7400 + seed);
        mark_confidence(&g, &scene, &mut p, None);
        // The median confidence of the scene's nodes as the bar: some fall below it.
        let mut ps: Vec<f64> = p.confidence.iter().flatten().map(|c| c.p).collect();
        ps.sort_by(f64::total_cmp);
        let bar = ps[ps.len() / 2];
        let confidences = p.confidence.clone();
        mark_confidence(&g, &scene, &mut p, Some(bar));
        for (u, c) in p.unknown.iter().zip(&confidences) {
            assert_eq!(*u, c.as_ref().is_some_and(|c| c.p < bar));
        }
        unknown_seen += p.unknown.iter().filter(|u| **u).count();
        let tree = labeled_tree(&g, &p);
        let mut leaves = tree.leaf_indices();
        leaves.sort_unstable();
        assert_eq!(leaves, (0..scene.leaves.len()).collect::<Vec<_>>(), "every leaf kept once");
        let mut labels = Vec::new();
        tree.walk(0, &mut |n, _| labels.push(n.label.clone()));
        assert_eq!(labels.iter().filter(|l| *l == UNKNOWN).count(), p.unknown.iter().filter(|u| **u).count());
    }
    assert!(unknown_seen > 0);
}

#[test]
fn calibration_is_learned_on_held_out_scenes_and_read_back_from_the_grammar_file() {
    let g = grammar(true);
    let c = g.calibration.as_ref().expect("calibrated");
    assert!(c.objects > 20 && c.groups > 5, "{c:?}");
    assert!(c.object_temperature > 0.0 && c.group_temperature > 0.0);
    for map in [&c.object_map, &c.group_map] {
        assert!(map.windows(2).all(|w| w[0][0] <= w[1][0] && w[0][1] <= w[1][1]), "{map:?}");
    }
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("g.json");
    file::save(&g, &path).unwrap();
    assert_eq!(file::load(&path).unwrap().calibration, g.calibration);
    assert!(grammar(false).calibration.is_none());
    // One scene leaves nothing to hold out: not calibrated, and said so by the caller.
    let one = scenegrammar::job::train(&common::training_set(43)[..1], None, false, &LearnOptions::default(), true).unwrap();
    assert!(one.calibration.is_none());
}
