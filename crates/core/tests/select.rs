//! Choosing a grammar among several (`--grammar auto`): the shape ranking keeps the
//! room's own grammar, and a shortlist parses a room as every grammar in full would.

mod common;

use glam::DVec3;
use scenegrammar::grammar::{learn, Grammar, LearnOptions};
use scenegrammar::job::{run_rooms, ParseJob};
use scenegrammar::mesh::primitives::cuboid;
use scenegrammar::parse::select::{shortlist, Shortlist};
use scenegrammar::scene::{Content, Leaf, Node, Scene, Source};

/// A garden: groves of two or three tall thin trees and low wide benches, nothing like
/// the rooms' desks, chairs and shelves.
fn garden(seed: u64) -> Scene {
    let mut leaves = Vec::new();
    let mut groves = Vec::new();
    for g in 0..2 + seed as usize % 2 {
        let origin = DVec3::new(g as f64 * 4.0, (seed % 3) as f64, 0.0);
        let mut kids = Vec::new();
        for t in 0..2 + (seed as usize + g) % 2 {
            let min = origin + DVec3::new(t as f64 * 1.1, 0.0, 0.0);
            let mesh = cuboid(min, min + DVec3::new(0.3, 0.3, 3.0 + 0.2 * t as f64));
            leaves.push(Leaf { id: format!("/garden/tree_{}", leaves.len()), area_m2: mesh.area_m2(), mesh });
            kids.push(Node { label: "tree".into(), content: Content::Leaves(vec![leaves.len() - 1]) });
        }
        let min = origin + DVec3::new(0.0, 1.0, 0.0);
        let mesh = cuboid(min, min + DVec3::new(1.8, 0.5, 0.45));
        leaves.push(Leaf { id: format!("/garden/bench_{}", leaves.len()), area_m2: mesh.area_m2(), mesh });
        kids.push(Node { label: "bench".into(), content: Content::Leaves(vec![leaves.len() - 1]) });
        groves.push(Node { label: "grove".into(), content: Content::Children(kids) });
    }
    Scene {
        id: format!("garden_{seed}"),
        source: Source::default(),
        leaves,
        truth: Some(Node { label: "garden".into(), content: Content::Children(groves) }),
    }
}

/// A shortlist of at most `n` grammars, whatever their scores.
fn keep(n: usize) -> Shortlist {
    Shortlist { keep: n, margin: f64::INFINITY }
}

fn grammars() -> Vec<Grammar> {
    let options = LearnOptions::default();
    let gardens: Vec<Scene> = (0..8).map(garden).collect();
    vec![
        learn(&gardens, None, &options).expect("garden grammar"),
        learn(&common::training_set(7), None, &options).expect("room grammar"),
    ]
}

#[test]
fn the_shape_ranking_keeps_each_scene_s_own_grammar() {
    let grammars = grammars();
    for seed in 100..104 {
        let room = common::hidden(common::room(seed, 9));
        assert_eq!(shortlist(&grammars.iter().collect::<Vec<_>>(), &room, keep(1), ""), vec![1], "{}", room.id);
        let garden = common::hidden(garden(seed));
        assert_eq!(shortlist(&grammars.iter().collect::<Vec<_>>(), &garden, keep(1), ""), vec![0], "{}", garden.id);
    }
}

#[test]
fn a_shortlist_of_none_or_of_every_grammar_keeps_every_grammar() {
    let grammars = grammars();
    let room = common::hidden(common::room(100, 9));
    for n in [0, 2, 5] {
        assert_eq!(shortlist(&grammars.iter().collect::<Vec<_>>(), &room, keep(n), ""), vec![0, 1], "keep {n}");
    }
}

#[test]
fn past_the_first_a_grammar_is_kept_only_while_it_trails_by_less_than_the_margin_a_mesh() {
    use scenegrammar::descriptor::sample_scene;
    use scenegrammar::parse::select::shape_score;
    let grammars = grammars();
    let given: Vec<&Grammar> = grammars.iter().collect();
    let room = common::hidden(common::room(100, 9));
    // The room grammar ranks first (above); the garden grammar trails by `gap` a mesh.
    let score = |g: &Grammar| shape_score(g, &sample_scene(&room, g.options.sample_seed));
    let gap = (score(&grammars[1]) - score(&grammars[0])) / room.leaves.len() as f64;
    assert!(gap > 0.0 && gap.is_finite(), "the room grammar ranks first, by {gap} a mesh");
    let with = |margin| shortlist(&given, &room, Shortlist { keep: 2, margin }, "");
    assert_eq!(with(gap * 1.01), vec![0, 1]);
    assert_eq!(with(gap * 0.99), vec![1]);
    assert_eq!(with(0.0), vec![1], "the first is kept whatever the margin");
    // Every grammar (keep 0) is every grammar, margin or not.
    assert_eq!(shortlist(&given, &room, Shortlist { keep: 0, margin: 0.0 }, ""), vec![0, 1]);
}

#[test]
fn a_room_parsed_from_a_shortlist_of_one_is_the_room_parsed_with_every_grammar() {
    let grammars = grammars();
    for seed in 200..203 {
        let scene = common::hidden(common::room(seed, 9));
        let parse = |shortlist| {
            let job = ParseJob { shortlist: keep(shortlist), ..ParseJob::default() };
            let parsed = run_rooms(&job, grammars.clone(), &scene).expect("parses");
            let room = parsed.rooms.into_iter().next().expect("one room");
            (room.grammar, room.parse.tree, room.parse.energy.total())
        };
        assert_eq!(parse(1), parse(0), "{}", scene.id);
    }
}

#[test]
fn the_shape_score_is_each_leaf_s_best_object_or_part_log_likelihood_or_its_clutter_log_likelihood() {
    use scenegrammar::descriptor::{sample_scene, shape_descriptor};
    use scenegrammar::grammar::energy::leaf_log_geometry;
    use scenegrammar::parse::select::shape_score;
    let grammars = grammars();
    // Rooms with shelves split into two parts, whose leaves the part label explains best.
    for (seed, g) in (300..312).flat_map(|seed| grammars.iter().map(move |g| (seed, g))) {
        let room = common::hidden(common::room(seed, 9));
        let samples = sample_scene(&room, g.options.sample_seed);
        // By hand: every leaf's row of log-likelihoods (objects and parts; −∞ for the
        // other labels), its maximum, and the clutter model's where that is higher.
        let expected: f64 = leaf_log_geometry(g, &room)
            .iter()
            .enumerate()
            .map(|(leaf, row)| {
                let best = row.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                let clutter =
                    g.null.as_ref().map_or(f64::NEG_INFINITY, |n| n.log_pdf_as_clutter(&shape_descriptor(&samples, &[leaf])));
                best.max(clutter)
            })
            .sum();
        let got = shape_score(g, &samples);
        assert!(got.is_finite(), "{got}");
        assert!((got - expected).abs() <= 1e-9 * expected.abs().max(1.0), "{}: {got} against {expected}", room.id);
    }
}

#[test]
fn a_grammar_that_allows_for_author_scale_competes_with_its_parse_s_energy_at_scale_one() {
    use scenegrammar::job::Method;
    use scenegrammar::parse::score;
    use scenegrammar::parse::unknown::selection_energy;
    use scenegrammar::parse::DpOptions;
    let options = LearnOptions { author_scale_sigma: Some(0.2), ..LearnOptions::default() };
    let g = learn(&common::training_set(7), None, &options).expect("room grammar");
    let mut as_modelled = g.clone();
    as_modelled.options.author_scale_sigma = None;
    let mut allowed_for_some_scale = false;
    for seed in 400..406 {
        let scene = common::hidden(common::room(seed, 9));
        let p = Method::Hierarchical.parse(&g, &scene, &DpOptions::default()).expect("parses");
        assert!(!p.unknown.iter().any(|&u| u), "{}: nothing here is unknown", scene.id);
        // The parse's energy reads each shape at its best scale, never worse than as it is;
        // the competition charges every shape as it is: the same tree under the paper's term.
        let at_scale_one = score(&as_modelled, &scene, p.tree.clone()).energy.total();
        let selection = selection_energy(&g, &scene, &p);
        assert!(p.energy.total() <= at_scale_one + 1e-9, "{}", scene.id);
        assert!(
            (selection - at_scale_one).abs() <= 1e-9 * at_scale_one.abs().max(1.0),
            "{}: {selection} against {at_scale_one}",
            scene.id
        );
        allowed_for_some_scale |= p.energy.total() < at_scale_one - 1e-6;
    }
    assert!(allowed_for_some_scale, "some shape of the rooms is read at a scale other than 1");
}
