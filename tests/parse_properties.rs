//! Property tests of the parser on random small scenes and grammars: every parse is valid
//! (each leaf exactly once, every node's children allowed by its rule), the energy the
//! search computed equals the energy function on its result, and the exact search is never
//! beaten by the DP.

use glam::DVec3;
use proptest::prelude::*;
use scenegrammar::grammar::{learn, LearnOptions};
use scenegrammar::mesh::primitives::cuboid;
use scenegrammar::parse::exact::exact_parse;
use scenegrammar::parse::{parse_scene, DpOptions};
use scenegrammar::scene::{Content, Leaf, Node, Scene, Source};

/// A random room: a few groups ("desk_area" of a desk and 1-2 chairs, "shelf_area" of 1-2
/// shelves, sometimes split into two parts) and loose plants, boxes placed near their group.
fn room(seed: u64, max_leaves: usize) -> Scene {
    let mut rng = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
    let mut next = move || {
        rng ^= rng << 13;
        rng ^= rng >> 7;
        rng ^= rng << 17;
        (rng % 10_000) as f64 / 10_000.0
    };
    let mut leaves = Vec::new();
    let add = |leaves: &mut Vec<Leaf>, min: DVec3, size: DVec3| {
        let mesh = cuboid(min, min + size);
        let id = format!("/room/leaf_{}", leaves.len());
        leaves.push(Leaf { id, area_m2: mesh.area_m2(), mesh });
        leaves.len() - 1
    };
    let mut children = Vec::new();
    let groups = 1 + (next() * 2.0) as usize;
    for g in 0..groups {
        let origin = DVec3::new(g as f64 * 3.0 + next(), next() * 2.0, 0.0);
        if leaves.len() + 3 > max_leaves {
            break;
        }
        if next() < 0.5 {
            let desk = add(&mut leaves, origin, DVec3::new(1.2 + 0.2 * next(), 0.6, 0.75));
            let mut kids = vec![Node { label: "desk".into(), content: Content::Leaves(vec![desk]) }];
            for c in 0..(1 + (next() * 2.0) as usize) {
                let chair = add(&mut leaves, origin + DVec3::new(0.2 + 0.5 * c as f64, 0.7, 0.0), DVec3::new(0.45, 0.45, 0.9));
                kids.push(Node { label: "chair".into(), content: Content::Leaves(vec![chair]) });
            }
            children.push(Node { label: "desk_area".into(), content: Content::Children(kids) });
        } else {
            let mut kids = Vec::new();
            for s in 0..(1 + (next() * 2.0) as usize) {
                let at = origin + DVec3::new(s as f64 * 0.9, 0.0, 0.0);
                let content = if next() < 0.4 {
                    let a = add(&mut leaves, at, DVec3::new(0.8, 0.3, 1.0));
                    let b = add(&mut leaves, at + DVec3::new(0.0, 0.0, 1.0), DVec3::new(0.8, 0.3, 0.8));
                    Content::Leaves(vec![a, b])
                } else {
                    Content::Leaves(vec![add(&mut leaves, at, DVec3::new(0.8, 0.3, 1.8))])
                };
                kids.push(Node { label: "shelf".into(), content });
            }
            children.push(Node { label: "shelf_area".into(), content: Content::Children(kids) });
        }
    }
    while leaves.len() < max_leaves.min(3) || (leaves.len() < max_leaves && next() < 0.3) {
        let plant = add(&mut leaves, DVec3::new(next() * 8.0, 3.0 + next(), 0.0), DVec3::new(0.3, 0.3, 0.6 + 0.4 * next()));
        children.push(Node { label: "plant".into(), content: Content::Leaves(vec![plant]) });
    }
    Scene {
        id: format!("room_{seed}"),
        source: Source::default(),
        leaves,
        truth: Some(Node { label: "room".into(), content: Content::Children(children) }),
    }
}

fn training_set(seed: u64) -> Vec<Scene> {
    // Guarantee every label (and a split shelf) is seen at least once.
    (0..12).map(|i| room(seed * 100 + i, 9)).collect()
}

fn hidden(mut scene: Scene) -> Scene {
    scene.truth = None;
    scene
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, .. ProptestConfig::default() })]

    #[test]
    fn dp_parses_are_valid_and_their_energy_is_the_energy_function(train_seed in 0u64..1000, scene_seed in 1000u64..2000) {
        let g = learn(&training_set(train_seed), None, &LearnOptions::default());
        prop_assume!(g.is_ok());
        let g = g.unwrap();
        let scene = hidden(room(scene_seed, 9));
        let p = parse_scene(&g, &scene, &DpOptions::default()).expect("a parse always exists");
        prop_assert!(g.validate(&p.tree, scene.leaves.len()).is_ok(), "{:?}", g.validate(&p.tree, scene.leaves.len()));
        let mut leaves = p.tree.leaves.clone();
        leaves.dedup();
        prop_assert_eq!(leaves.len(), scene.leaves.len(), "every leaf exactly once");
        let q = p.stats.search_energy.unwrap();
        let e = p.energy.total();
        prop_assert!((q - e).abs() <= 1e-6 * e.abs().max(1.0), "search {} vs energy {}", q, e);
    }

    #[test]
    fn the_dp_never_beats_the_exact_search(train_seed in 0u64..1000, scene_seed in 1000u64..2000) {
        let g = learn(&training_set(train_seed), None, &LearnOptions::default());
        prop_assume!(g.is_ok());
        let g = g.unwrap();
        let scene = hidden(room(scene_seed, 6));
        let dp = parse_scene(&g, &scene, &DpOptions::default()).unwrap();
        let exact = exact_parse(&g, &scene).unwrap();
        prop_assert!(g.validate(&exact.tree, scene.leaves.len()).is_ok());
        let (d, x) = (dp.energy.total(), exact.energy.total());
        prop_assert!(d >= x - 1e-6 * x.abs().max(1.0), "DP {} below exact {}", d, x);
        let q = exact.stats.search_energy.unwrap();
        prop_assert!((q - x).abs() <= 1e-6 * x.abs().max(1.0));
    }
}

#[test]
fn exact_search_refuses_large_scenes() {
    let g = learn(&training_set(1), None, &LearnOptions::default()).unwrap();
    let mut scene = room(5, 9);
    while scene.leaves.len() <= 10 {
        let round = scene.leaves.len();
        let more = room(round as u64 + 77, 9);
        scene.leaves.extend(more.leaves.into_iter().map(|mut l| {
            l.id = format!("{}_{round}", l.id);
            l
        }));
    }
    let e = exact_parse(&g, &hidden(scene)).unwrap_err().to_string();
    assert!(e.contains("limited to 10"), "{e}");
}

#[test]
fn the_dp_finds_the_exact_optimum_on_most_small_scenes() {
    let g = learn(&training_set(3), None, &LearnOptions::default()).unwrap();
    let (mut same, total) = (0, 40);
    for seed in 0..total {
        let scene = hidden(room(5000 + seed, 7));
        let d = parse_scene(&g, &scene, &DpOptions::default()).unwrap().energy.total();
        let x = exact_parse(&g, &scene).unwrap().energy.total();
        if (d - x).abs() <= 1e-6 * x.abs().max(1.0) {
            same += 1;
        }
    }
    println!("DP = exact optimum on {same} of {total} random rooms");
    assert!(same as f64 >= 0.95 * total as f64, "DP = exact on only {same} of {total}");
}
