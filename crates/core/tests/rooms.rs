//! Whole floors (`parse::rooms`, `job::run_rooms`): a stage of several rooms is cut at its
//! floors, each room parsed on its own and the rooms joined below a `house` root; an
//! annotated house trains as its rooms.

mod common;

use glam::DVec3;
use scenegrammar::grammar::{learn, LearnOptions};
use scenegrammar::interchange::hierarchy::HNode;
use scenegrammar::job::wire::{rooms_to_wire, to_wire};
use scenegrammar::job::{run_rooms, run_with, train, GrammarSource, ParseJob};
use scenegrammar::parse::rooms::{find_rooms, found_rooms, RoomOptions, RoomsFound, HOUSE};
use scenegrammar::scene::{Content, Leaf, Node, Scene};

/// Rooms with architecture (`common::with_structure`, 12 × 7 m floors), their meshes
/// named as in a house (`/house/room_i/...`).
fn rooms(seeds: &[u64]) -> Vec<Scene> {
    seeds
        .iter()
        .enumerate()
        .map(|(i, &seed)| {
            let (mut room, _) = common::with_structure(common::room(seed, 9));
            for leaf in &mut room.leaves {
                leaf.id = format!("/house/room_{i}{}", leaf.id.trim_start_matches("/room"));
            }
            room
        })
        .collect()
}

/// The rooms side by side, 14 m apart, annotated `house → room → ...`.
fn house(seeds: &[u64]) -> Scene {
    let mut leaves: Vec<Leaf> = Vec::new();
    let mut truths = Vec::new();
    for (i, room) in rooms(seeds).into_iter().enumerate() {
        let first = leaves.len();
        let shift = DVec3::new(14.0 * i as f64, 0.0, 0.0);
        for mut leaf in room.leaves {
            leaf.mesh.points_world.iter_mut().for_each(|p| *p += shift);
            leaves.push(leaf);
        }
        truths.push(renumbered(room.truth.expect("annotated"), first));
    }
    Scene {
        id: "house".into(),
        source: Default::default(),
        leaves,
        truth: Some(Node { label: HOUSE.into(), content: Content::Children(truths) }),
    }
}

fn renumbered(n: Node, by: usize) -> Node {
    let content = match n.content {
        Content::Leaves(l) => Content::Leaves(l.into_iter().map(|i| i + by).collect()),
        Content::Children(c) => Content::Children(c.into_iter().map(|c| renumbered(c, by)).collect()),
    };
    Node { label: n.label, content }
}

fn sorted_leaves(n: &Node) -> Vec<usize> {
    let mut l = n.leaf_indices();
    l.sort_unstable();
    l
}

fn leaf_ids(n: &HNode, out: &mut Vec<String>) {
    out.extend(n.leaves.iter().flatten().cloned());
    for c in n.children.iter().flatten() {
        leaf_ids(c, out);
    }
}

fn grammar_from_rooms() -> scenegrammar::grammar::Grammar {
    let rooms: Vec<Scene> = (0..12).map(|i| common::with_structure(common::room(700 + i, 9)).0).collect();
    learn(&rooms, None, &LearnOptions::default()).unwrap()
}

#[test]
fn a_house_is_cut_into_its_true_rooms_and_parsed_as_house_of_rooms() {
    let h = house(&[901, 902, 903]);
    let Some(Node { content: Content::Children(true_rooms), .. }) = &h.truth else { unreachable!() };
    let truth: Vec<Vec<usize>> = true_rooms.iter().map(sorted_leaves).collect();
    assert_eq!(find_rooms(&h, &RoomOptions::default()), truth);

    let g = grammar_from_rooms();
    let job = ParseJob { grammar: GrammarSource::File("given".into()), ..ParseJob::default() };
    let parsed = run_rooms(&job, vec![g.clone()], &common::hidden(h.clone())).unwrap();
    assert_eq!(parsed.rooms.iter().map(|r| r.leaves.clone()).collect::<Vec<_>>(), truth);
    let file = rooms_to_wire(&parsed, &h, "hierarchical", None);
    assert_eq!(file.root.label, HOUSE);
    let rooms = file.root.children.as_ref().unwrap();
    assert_eq!(rooms.iter().map(|r| r.label.as_str()).collect::<Vec<_>>(), ["room", "room", "room"]);
    // Every mesh once; the energy is the rooms' sum, each room's the parse of it alone.
    let mut ids = Vec::new();
    leaf_ids(&file.root, &mut ids);
    ids.sort();
    let mut all: Vec<String> = h.leaves.iter().map(|l| l.id.clone()).collect();
    all.sort();
    assert_eq!(ids, all);
    let alone: f64 = truth
        .iter()
        .map(|leaves| run_with(&job, vec![g.clone()], &common::hidden(h.subset(leaves))).unwrap().1.energy.total())
        .sum();
    assert!((file.energy.total - alone).abs() < 1e-6, "{} against {alone}", file.energy.total);
    let shares: f64 = rooms.iter().map(|r| r.area_share.unwrap()).sum();
    assert!((shares - 1.0).abs() < 1e-9, "the rooms' area shares sum to the house: {shares}");
    // Rooms parse in parallel: one thread gives the same file.
    let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    let alone = one.install(|| run_rooms(&job, vec![g.clone()], &common::hidden(h.clone())).unwrap());
    let a = serde_json::to_string(&rooms_to_wire(&alone, &h, "hierarchical", None)).unwrap();
    assert_eq!(a, serde_json::to_string(&file).unwrap(), "the same on one thread");
}

#[test]
fn one_room_is_written_as_before_with_no_house_root() {
    let (room, _) = common::with_structure(common::room(905, 9));
    let room = common::hidden(room);
    let g = grammar_from_rooms();
    let job = ParseJob { grammar: GrammarSource::File("given".into()), ..ParseJob::default() };
    let parsed = run_rooms(&job, vec![g.clone()], &room).unwrap();
    assert_eq!(parsed.rooms.len(), 1);
    let (g1, p) = run_with(&job, vec![g], &room).unwrap();
    let a = serde_json::to_value(rooms_to_wire(&parsed, &room, "hierarchical", None)).unwrap();
    let b = serde_json::to_value(to_wire(&g1, &room, &p, "hierarchical", None)).unwrap();
    assert_eq!(a, b);
}

#[test]
fn an_annotated_house_trains_as_its_rooms() {
    let seeds = [700, 701, 702, 703, 704, 705];
    let from_house = train(&[house(&seeds)], None, false, &LearnOptions::default(), false).unwrap();
    let from_rooms = train(&rooms(&seeds), None, false, &LearnOptions::default(), false).unwrap();
    assert_eq!(from_house.name(from_house.axiom), "room");
    let names = |g: &scenegrammar::grammar::Grammar| g.labels.iter().map(|l| l.name.clone()).collect::<Vec<_>>();
    assert_eq!(names(&from_house), names(&from_rooms));
    assert_eq!(from_house.trained_on, ["house#0", "house#1", "house#2", "house#3", "house#4", "house#5"]);
    // The same rooms, moved 14 m apart: the same shapes (to rounding) and layouts.
    for (a, b) in from_house.coverage.iter().zip(&from_rooms.coverage) {
        let close = a.mean.iter().zip(&b.mean).all(|(x, y)| (x - y).abs() <= 1e-6 * y.abs().max(1.0));
        assert!(close, "{:?} against {:?}", a.mean, b.mean);
    }
    assert_eq!(from_house.spatial.len(), from_rooms.spatial.len());
}

#[test]
fn evaluation_scores_the_rooms_the_parser_finds() {
    let h = house(&[901, 902]);
    let mut tally = RoomsFound::default();
    let rooms = found_rooms(h, &RoomOptions::default(), &mut tally);
    assert_eq!(tally, RoomsFound { houses: 1, true_rooms: 2, found: 2, exact: 2 });
    assert_eq!(rooms.iter().map(|r| r.id.as_str()).collect::<Vec<_>>(), ["house#0", "house#1"]);
    // Each found room's truth is its own room's tree, not the house's.
    assert!(rooms.iter().all(|r| r.truth.as_ref().unwrap().label == "room"));
    // A scene that is not a house passes through untouched.
    let (one, _) = common::with_structure(common::room(903, 9));
    let mut tally = RoomsFound::default();
    assert_eq!(found_rooms(one.clone(), &RoomOptions::default(), &mut tally), vec![one]);
    assert_eq!(tally, RoomsFound::default());
}
