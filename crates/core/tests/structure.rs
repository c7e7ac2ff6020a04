//! Architecture first (`parse::structure`): with a grammar that has a `structure` group,
//! floors and walls come out as that one group below the root, never inside furniture,
//! and the parse is still a valid tree of every leaf once with the energy of its tree.

mod common;

use scenegrammar::grammar::{learn, LearnOptions};
use scenegrammar::parse::{parse_with_structure, score, DpOptions};
use scenegrammar::scene::Scene;

#[test]
fn architecture_is_one_structure_group_and_never_inside_furniture() {
    let train: Vec<Scene> = (0..12).map(|i| common::with_structure(common::room(700 + i, 9)).0).collect();
    let g = learn(&train, None, &LearnOptions::default()).unwrap();
    let structure = g.label("structure").unwrap();
    for seed in 0..6 {
        let (scene, arch) = common::with_structure(common::room(900 + seed, 9));
        let p = parse_with_structure(&g, &common::hidden(scene.clone()), &DpOptions::default()).unwrap();
        let groups: Vec<_> = p.tree.children.iter().filter(|c| c.label == structure).collect();
        assert_eq!(groups.len(), 1, "seed {seed}: one structure group");
        assert_eq!(groups[0].leaves, arch, "seed {seed}: exactly the floor and the walls");
        let names: Vec<&str> = groups[0].children.iter().map(|c| g.name(c.label)).collect();
        assert_eq!(names, ["floor", "wall", "wall", "wall", "wall"], "seed {seed}");
        for c in p.tree.children.iter().filter(|c| c.label != structure) {
            assert!(c.leaves.iter().all(|l| !arch.contains(l)), "seed {seed}: architecture inside {}", g.name(c.label));
        }
        let mut all: Vec<usize> = p.tree.children.iter().flat_map(|c| c.leaves.clone()).collect();
        all.sort_unstable();
        assert_eq!(all, (0..scene.leaves.len()).collect::<Vec<_>>(), "seed {seed}: every leaf once");
        let rescored = score(&g, &scene, p.tree.clone());
        assert!((rescored.energy.total() - p.energy.total()).abs() < 1e-9, "seed {seed}: the energy of its tree");
    }
}

/// Loose objects first: a leaf that shape alone labels `plant` (which the grammar only
/// places below the room, in no group and never in parts) by a wide margin skips the
/// search, a direct child of the root; the parse is still a valid tree of every leaf once,
/// with the energy of its tree, and taking the plants out changes no other label.
#[test]
fn sure_loose_objects_skip_the_search_and_the_parse_stays_valid() {
    let train: Vec<Scene> = (0..12).map(|i| common::room(300 + i, 9)).collect();
    let g = learn(&train, None, &LearnOptions::default()).unwrap();
    assert!(g.label("plant").is_some());
    let off = DpOptions { loose_margin: f64::INFINITY, ..DpOptions::default() };
    let mut searched_fewer = 0;
    for seed in 0..8 {
        let scene = common::hidden(common::room(500 + seed, 9));
        let p = parse_with_structure(&g, &scene, &DpOptions::default()).unwrap();
        g.validate(&p.tree, scene.leaves.len()).unwrap_or_else(|e| panic!("seed {seed}: {e}"));
        let rescored = score(&g, &scene, p.tree.clone());
        assert!((rescored.energy.total() - p.energy.total()).abs() < 1e-9, "seed {seed}: the energy of its tree");
        let q = parse_with_structure(&g, &scene, &off).unwrap();
        // Fewer candidates: the DP searched fewer leaves.
        searched_fewer += usize::from(p.stats.candidates < q.stats.candidates);
        let labels = |t: &scenegrammar::grammar::ParseNode| {
            let mut out = vec![usize::MAX; scene.leaves.len()];
            fn walk(n: &scenegrammar::grammar::ParseNode, out: &mut Vec<usize>) {
                if n.children.is_empty() {
                    n.leaves.iter().for_each(|&l| out[l] = n.label);
                }
                n.children.iter().for_each(|c| walk(c, out));
            }
            walk(t, &mut out);
            out
        };
        assert_eq!(labels(&p.tree), labels(&q.tree), "seed {seed}: the same object labels with the search doing it all");
    }
    assert!(searched_fewer > 0, "some plants were taken out of the search");
}
