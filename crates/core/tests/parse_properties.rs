//! Property tests of the parser on random small scenes and grammars: every parse is valid
//! (each leaf exactly once, every node's children allowed by its rule), the energy the
//! search computed equals the energy function on its result, and the exact search is never
//! beaten by the DP.

mod common;

use common::{hidden, room, training_set};
use proptest::prelude::*;
use scenegrammar::grammar::{learn, LearnOptions};
use scenegrammar::parse::exact::exact_parse;
use scenegrammar::parse::{parse_scene, DpOptions};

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
