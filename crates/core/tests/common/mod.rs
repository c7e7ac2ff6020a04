//! Random annotated rooms for the property tests: a few groups ("desk_area" of a desk and
//! 1-2 chairs, "shelf_area" of 1-2 shelves, some split into two parts) and loose plants.
#![allow(dead_code)]

use glam::DVec3;
use scenegrammar::mesh::primitives::cuboid;
use scenegrammar::scene::{Content, Leaf, Node, Scene, Source};

/// A random room: a few groups ("desk_area" of a desk and 1-2 chairs, "shelf_area" of 1-2
/// shelves, sometimes split into two parts) and loose plants, boxes placed near their group.
pub fn room(seed: u64, max_leaves: usize) -> Scene {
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

pub fn training_set(seed: u64) -> Vec<Scene> {
    // Guarantee every label (and a split shelf) is seen at least once.
    (0..12).map(|i| room(seed * 100 + i, 9)).collect()
}

pub fn hidden(mut scene: Scene) -> Scene {
    scene.truth = None;
    scene
}

/// A room of the property tests with a floor and four walls in a `structure` group.
pub fn with_structure(mut s: Scene) -> (Scene, Vec<usize>) {
    let mut arch = Vec::new();
    let mut kids = Vec::new();
    let pieces = [
        ("floor", DVec3::new(-1.0, -1.0, -0.02), DVec3::new(12.0, 7.0, 0.02)),
        ("wall", DVec3::new(-1.0, -1.1, 0.0), DVec3::new(12.0, 0.1, 2.6)),
        ("wall", DVec3::new(-1.0, 6.0, 0.0), DVec3::new(12.0, 0.1, 2.6)),
        ("wall", DVec3::new(-1.1, -1.0, 0.0), DVec3::new(0.1, 7.0, 2.6)),
        ("wall", DVec3::new(11.0, -1.0, 0.0), DVec3::new(0.1, 7.0, 2.6)),
    ];
    for (label, min, size) in pieces {
        let mesh = cuboid(min, min + size);
        s.leaves.push(Leaf { id: format!("/room/{label}_{}", s.leaves.len()), area_m2: mesh.area_m2(), mesh });
        arch.push(s.leaves.len() - 1);
        kids.push(Node { label: label.into(), content: Content::Leaves(vec![s.leaves.len() - 1]) });
    }
    if let Some(Node { content: Content::Children(children), .. }) = s.truth.as_mut() {
        children.push(Node { label: "structure".into(), content: Content::Children(kids) });
    }
    (s, arch)
}
