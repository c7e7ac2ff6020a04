//! The honest `unknown` (real-scenes issue, item 2): objects annotated `unknown` are the
//! grammar's own `unknown` label and feed its null model; a parse leaves an object
//! unknown where the search gives it that label, or where its label explains its shape
//! worse than the null model by more than the threshold; the energies are the grammar's;
//! scorers count `unknown` as neither right nor wrong.

mod common;

use glam::DVec3;
use scenegrammar::eval;
use scenegrammar::grammar::{file, learn, Grammar, LearnOptions, STRUCTURE, UNKNOWN};
use scenegrammar::interchange::hierarchy;
use scenegrammar::mesh::primitives::cuboid;
use scenegrammar::parse::{labeled_tree, mark_unknown, parse_with_structure, DpOptions, UnknownThreshold};
use scenegrammar::scene::{Content, Leaf, Node, Scene};

/// Adds a box as an object of `label` directly below the root.
fn with_object(mut s: Scene, label: &str, min: DVec3, size: DVec3) -> (Scene, usize) {
    let mesh = cuboid(min, min + size);
    s.leaves.push(Leaf { id: format!("/room/{label}_{}", s.leaves.len()), area_m2: mesh.area_m2(), mesh });
    let leaf = s.leaves.len() - 1;
    if let Some(Node { content: Content::Children(children), .. }) = s.truth.as_mut() {
        children.push(Node { label: label.into(), content: Content::Leaves(vec![leaf]) });
    }
    (s, leaf)
}

/// A flat, wide slab: nothing in these rooms looks like it.
fn slab(s: Scene, label: &str) -> (Scene, usize) {
    with_object(s, label, DVec3::new(4.0, 5.0, 0.0), DVec3::new(2.0, 1.5, 0.03))
}

fn grammar() -> Grammar {
    // Rooms of desks, chairs, shelves and plants; every third one holds a slab annotated
    // `unknown`.
    let train: Vec<Scene> = (0..15)
        .map(|i| common::room(1200 + i, 9))
        .enumerate()
        .map(|(i, s)| if i % 3 == 0 { slab(s, UNKNOWN).0 } else { s })
        .collect();
    learn(&train, None, &LearnOptions::default()).unwrap()
}

#[test]
fn objects_annotated_unknown_are_the_grammars_unknown_label_and_feed_its_null_model() {
    let g = grammar();
    let own = g.unknown_label().expect("a grammar label for what was annotated unknown");
    assert_eq!(g.geometry[own].count(), 5, "the five slabs");
    assert!(g.rules[g.axiom].as_ref().unwrap().position(own).is_some(), "where the slabs stood: below the room");
    assert!(!g.furniture_labels().contains(&own), "not a label the null model is weighed against");
    let null = g.null.as_ref().expect("a null model");
    assert!(null.threshold.is_finite());
    assert!(null.held_out_false_unknown <= LearnOptions::default().unknown_false_rate, "{}", null.held_out_false_unknown);
    let objects: usize = g
        .geometry
        .iter()
        .zip(&g.labels)
        .filter(|(_, l)| l.kind == scenegrammar::grammar::LabelKind::Object)
        .map(|(d, _)| d.count())
        .sum();
    assert_eq!(null.geometry.count, objects, "every object, the five slabs among them, once");
    // The clutter mixture is of the five slabs only, and the null model is the better of
    // it and the broad density: a slab is likelier under it than under the broad density.
    let clutter: usize = null.clutter.components.iter().map(|c| c.1.count).sum();
    assert_eq!((null.clutter.components.len(), clutter), (1, 5));
    let slab = &null.clutter.components[0].1.mean;
    assert!(null.log_pdf(slab) > null.geometry.log_pdf(slab));
    assert_eq!(null.log_pdf(slab), null.clutter.log_pdf(slab));
    // The null model and the learning option survive the file.
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("g.json");
    file::save(&g, &path).unwrap();
    let back = file::load(&path).unwrap();
    assert_eq!(back.null, g.null);
    assert_eq!(back.options, g.options);
}

#[test]
fn an_out_of_vocabulary_object_is_left_unknown_and_the_rest_keeps_its_labels() {
    let g = grammar();
    let (mut unknown_area, mut slabs) = (0.0, 0);
    for seed in 0..6 {
        let (scene, leaf) = slab(common::room(1500 + seed, 9), UNKNOWN);
        let hidden = common::hidden(scene.clone());
        let mut p = parse_with_structure(&g, &hidden, &DpOptions::default()).unwrap();
        let energy = p.energy;
        mark_unknown(&g, &hidden, &mut p, UnknownThreshold::Learned);
        assert_eq!(p.unknown.len(), p.node_energies.len(), "one mark per node");
        assert_eq!(p.energy, energy, "the energies are the grammar's");
        let tree = labeled_tree(&g, &p);
        let mut unknown_leaves = Vec::new();
        tree.walk(0, &mut |n, _| {
            if n.label == UNKNOWN {
                unknown_leaves.extend(n.leaf_indices());
            }
        });
        slabs += usize::from(unknown_leaves.contains(&leaf));
        let s = eval::score(&scene, scene.truth.as_ref().unwrap(), &tree);
        assert_eq!(s.unknown.oov, scene.leaves[leaf].area_m2, "seed {seed}: the slab is the out-of-vocabulary area");
        unknown_area += s.unknown.in_vocabulary_unknown / s.unknown.in_vocabulary;
        // Off, only what the search gave the grammar's own `unknown` label is unknown.
        mark_unknown(&g, &hidden, &mut p, UnknownThreshold::Off);
        let own = g.unknown_label();
        let mut labels = Vec::new();
        fn pre_order(n: &scenegrammar::grammar::ParseNode, out: &mut Vec<usize>) {
            out.push(n.label);
            n.children.iter().for_each(|c| pre_order(c, out));
        }
        pre_order(&p.tree, &mut labels);
        assert_eq!(p.unknown, labels.iter().map(|&l| Some(l) == own).collect::<Vec<_>>());
    }
    assert_eq!(slabs, 6, "every slab left unknown");
    assert!(unknown_area / 6.0 < 0.03, "in-vocabulary area wrongly unknown: {}", unknown_area / 6.0);
}

#[test]
fn the_hierarchy_file_writes_unknown_with_the_label_the_grammar_gave() {
    let g = grammar();
    let (scene, _) = slab(common::room(1600, 9), UNKNOWN);
    let hidden = common::hidden(scene);
    let mut p = parse_with_structure(&g, &hidden, &DpOptions::default()).unwrap();
    mark_unknown(&g, &hidden, &mut p, UnknownThreshold::Learned);
    let h = scenegrammar::job::wire::to_wire(&g, &hidden, &p, "hierarchical", None);
    let unknown: Vec<&hierarchy::HNode> = h.root.children.iter().flatten().filter(|n| n.label == UNKNOWN).collect();
    assert!(!unknown.is_empty());
    for n in unknown {
        // A node the null model left unknown names the label the grammar gave it; one of
        // the grammar's own `unknown` label has no other.
        match n.parsed_as.as_deref() {
            Some(parsed_as) => assert!(g.label(parsed_as).is_some_and(|l| Some(l) != g.unknown_label()), "{parsed_as}"),
            None => assert!(g.unknown_label().is_some()),
        }
    }
    // A threshold below every ratio leaves only the grammar's own `unknown` label unknown.
    mark_unknown(&g, &hidden, &mut p, UnknownThreshold::At(-1e9));
    let h = scenegrammar::job::wire::to_wire(&g, &hidden, &p, "hierarchical", None);
    let mut parsed_as = Vec::new();
    fn walk<'a>(n: &'a hierarchy::HNode, out: &mut Vec<&'a hierarchy::HNode>) {
        out.push(n);
        n.children.iter().flatten().for_each(|c| walk(c, out));
    }
    walk(&h.root, &mut parsed_as);
    assert!(parsed_as.iter().all(|n| n.parsed_as.is_none()));
}

#[test]
fn unknown_is_never_right_or_wrong_in_the_scores() {
    // truth: desk 0, plant 1, unknown 2; parse: desk 0, unknown 1, plant 2
    let (scene, _) = slab(common::room(1700, 3), UNKNOWN);
    let areas: Vec<f64> = scene.leaves.iter().map(|l| l.area_m2).collect();
    let n = scene.leaves.len();
    let obj = |label: &str, leaf: usize| Node { label: label.into(), content: Content::Leaves(vec![leaf]) };
    let truth = Node {
        label: "room".into(),
        content: Content::Children((0..n - 1).map(|l| obj("plant", l)).chain([obj(UNKNOWN, n - 1)]).collect()),
    };
    let predicted = Node {
        label: "room".into(),
        content: Content::Children(
            (0..n - 2).map(|l| obj("plant", l)).chain([obj(UNKNOWN, n - 2), obj("plant", n - 1)]).collect(),
        ),
    };
    let s = eval::score(&scene, &truth, &predicted);
    let plant = s.objects["plant"];
    let in_vocab: f64 = areas[..n - 1].iter().sum();
    assert!(!s.objects.contains_key(UNKNOWN) && !s.all.contains_key(UNKNOWN));
    assert!((plant.truth - in_vocab).abs() < 1e-12, "out-of-vocabulary area is no plant's truth");
    assert!((plant.predicted - (in_vocab - areas[n - 2] + areas[n - 1])).abs() < 1e-12, "the slab called plant costs precision");
    assert!((plant.correct - (in_vocab - areas[n - 2])).abs() < 1e-12, "the plant left unknown costs recall");
    assert_eq!(s.unknown.oov_recall(), Some(0.0));
    assert!((s.unknown.false_unknown().unwrap() - areas[n - 2] / in_vocab).abs() < 1e-12);
    assert_eq!(s.unknown.precision(), Some(0.0));
    // unknown instances are neither predicted nor true instances
    assert_eq!(s.object_instances.truth, n - 1);
    assert_eq!(s.object_instances.predicted, n - 1);
}

#[test]
fn architecture_is_not_in_the_area_that_may_be_wrongly_unknown_but_counts_when_it_is() {
    // truth: a wall (leaf 0) in the structure group, plants; parse: leaf 1 unknown
    let (scene, _) = slab(common::room(1700, 3), UNKNOWN);
    let areas: Vec<f64> = scene.leaves.iter().map(|l| l.area_m2).collect();
    let n = scene.leaves.len();
    let obj = |label: &str, leaf: usize| Node { label: label.into(), content: Content::Leaves(vec![leaf]) };
    let structure = Node { label: STRUCTURE.into(), content: Content::Children(vec![obj("wall", 0)]) };
    let truth = Node {
        label: "room".into(),
        content: Content::Children([structure.clone()].into_iter().chain((1..n).map(|l| obj("plant", l))).collect()),
    };
    let predicted = Node {
        label: "room".into(),
        content: Content::Children([structure, obj(UNKNOWN, 1)].into_iter().chain((2..n).map(|l| obj("plant", l))).collect()),
    };
    let s = eval::score(&scene, &truth, &predicted);
    let furniture: f64 = areas[1..].iter().sum();
    assert!((s.unknown.in_vocabulary - furniture).abs() < 1e-12, "the wall's area is left out");
    assert!((s.unknown.false_unknown().unwrap() - areas[1] / furniture).abs() < 1e-12);
    // a wall left unknown is still wrongly unknown
    let (wall, rest) = (obj(UNKNOWN, 0), (1..n).map(|l| obj("plant", l)));
    let predicted = Node { label: "room".into(), content: Content::Children([wall].into_iter().chain(rest).collect()) };
    let s = eval::score(&scene, &truth, &predicted);
    assert!((s.unknown.false_unknown().unwrap() - areas[0] / furniture).abs() < 1e-12);
}

#[test]
fn the_out_of_vocabulary_protocol_hides_a_label_from_training_and_scores_it_as_unknown() {
    use scenegrammar::experiment::{self, Experiment, Protocol};
    let scenes: Vec<Scene> = (0..8).map(|i| slab(common::room(1800 + i, 9), "slab").0).collect();
    let e = Experiment {
        protocol: Protocol::KFold { folds: 4 },
        methods: vec![scenegrammar::job::Method::Hierarchical],
        train_fraction: 1.0,
        terms: Default::default(),
        learn: LearnOptions::default(),
        dp: DpOptions::default(),
        seed: 0,
        label_map: Default::default(),
        out_of_vocabulary: vec!["slab".into()],
        input_hierarchy: Default::default(),
    };
    let s = &experiment::run(&scenes, &e, &|_, _| {})[0].score;
    assert_eq!(s.scenes, 8);
    assert!(!s.objects.contains_key("slab"), "the grammar never learned slabs, and no truth carries them");
    let slabs: f64 = scenes.iter().map(|s| s.leaves.last().unwrap().area_m2).sum();
    assert!((s.unknown.oov - slabs).abs() < 1e-9, "every slab is out-of-vocabulary area");
    assert_eq!(s.unknown.oov_recall(), Some(1.0), "and left unknown: nothing in training looks like one");
}

#[test]
fn a_grammar_does_not_win_a_room_by_leaving_its_furniture_unknown() {
    use scenegrammar::parse::unknown::selection_energy;
    // The same rooms and the same clutter, with and without their desk areas: a grammar
    // that knows no desk leaves the desks unknown, and must pay for them.
    let without_desks = |s: Scene| {
        let mut desks = Vec::new();
        s.truth.as_ref().unwrap().walk(0, &mut |n, _| {
            if n.label == "desk_area" {
                desks.extend(n.leaf_indices());
            }
        });
        let kept: Vec<usize> = (0..s.leaves.len()).filter(|l| !desks.contains(l)).collect();
        s.subset(&kept)
    };
    // Clutter of many sizes, two boxes a room, annotated `unknown`.
    let clutter = |mut s: Scene, i: usize| {
        for j in 0..2 {
            let k = (2 * i + j) as f64;
            let size = DVec3::new(0.15 + 0.03 * (k % 5.0), 0.12 + 0.02 * (k % 4.0), 0.08 + 0.05 * (k % 3.0));
            s = with_object(s, UNKNOWN, DVec3::new(6.0 + 0.8 * j as f64, 4.5, 0.0), size).0;
        }
        s
    };
    let train = |keep_desks: bool| {
        let scenes: Vec<Scene> = (0..15)
            .map(|i| common::room(1200 + i, 9))
            .map(|s| if keep_desks { s } else { without_desks(s) })
            .filter(|s| s.truth.is_some())
            .enumerate()
            .map(|(i, s)| clutter(s, i))
            .collect();
        learn(&scenes, None, &LearnOptions::default()).unwrap()
    };
    let (full, shelves) = (train(true), train(false));
    assert!(shelves.label("desk").is_none());
    let mut rooms = 0;
    for seed in 0..40 {
        let annotated = common::room(1900 + seed, 9);
        if without_desks(annotated.clone()).leaves.len() == annotated.leaves.len() {
            continue; // no desk to leave unknown
        }
        let scene = common::hidden(annotated);
        let energy = |g: &Grammar| {
            let mut p = parse_with_structure(g, &scene, &DpOptions::default()).unwrap();
            mark_unknown(g, &scene, &mut p, UnknownThreshold::Learned);
            selection_energy(g, &scene, &p)
        };
        let (e_full, e_shelves) = (energy(&full), energy(&shelves));
        assert!(e_full < e_shelves, "seed {seed}: {e_full} against {e_shelves}");
        rooms += 1;
        if rooms == 4 {
            break;
        }
    }
    assert_eq!(rooms, 4);
}
