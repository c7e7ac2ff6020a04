//! The energy of Eq. 9 on training scenes: finite for the truth, and raised by most
//! plausible mistakes (a label swapped between two objects, an object moved to another
//! group of the same kind).

mod common;

use common::training_set;
use scenegrammar::grammar::{learn, LearnOptions};
use scenegrammar::parse::score;
use scenegrammar::scene::{Content, Node};

/// Paths (child indices from the root) of every object node.
fn objects(n: &Node, path: &mut Vec<usize>, out: &mut Vec<Vec<usize>>) {
    match &n.content {
        Content::Leaves(_) => out.push(path.clone()),
        Content::Children(c) => {
            for (i, child) in c.iter().enumerate() {
                path.push(i);
                objects(child, path, out);
                path.pop();
            }
        }
    }
}

fn at<'a>(n: &'a mut Node, path: &[usize]) -> &'a mut Node {
    match path.split_first() {
        None => n,
        Some((&i, rest)) => match &mut n.content {
            Content::Children(c) => at(&mut c[i], rest),
            Content::Leaves(_) => unreachable!("paths lead through groups"),
        },
    }
}

#[test]
fn mistakes_raise_the_energy_in_most_cases() {
    let (mut raised, mut tried) = (0, 0);
    for seed in 11..19 {
        let scenes = training_set(seed);
        let g = learn(&scenes, None, &LearnOptions::default()).unwrap();
        for scene in &scenes {
            let truth = scene.truth.clone().unwrap();
            let e_truth = score(&g, scene, g.parse_node(&truth).unwrap()).energy.total();
            assert!(e_truth.is_finite(), "{}: truth energy {e_truth}", scene.id);
            let mut paths = Vec::new();
            objects(&truth, &mut Vec::new(), &mut paths);
            let mut variants = Vec::new();
            for (i, a) in paths.iter().enumerate() {
                for b in &paths[i + 1..] {
                    // swap the labels of two objects with different labels
                    let mut t = truth.clone();
                    let (la, lb) = (at(&mut t, a).label.clone(), at(&mut t, b).label.clone());
                    if la != lb {
                        at(&mut t, a).label = lb;
                        at(&mut t, b).label = la;
                        variants.push(t);
                    }
                    // move object a into b's group, when both groups have the same label
                    if a.len() == 2 && b.len() == 2 && a[0] != b[0] {
                        let mut t = truth.clone();
                        let (ga, gb) = (at(&mut t, &a[..1]).label.clone(), at(&mut t, &b[..1]).label.clone());
                        let only_child = matches!(&at(&mut t, &a[..1]).content, Content::Children(c) if c.len() == 1);
                        if ga == gb && !only_child {
                            let moved = match &mut at(&mut t, &a[..1]).content {
                                Content::Children(c) => c.remove(a[1]),
                                Content::Leaves(_) => unreachable!(),
                            };
                            if let Content::Children(c) = &mut at(&mut t, &b[..1]).content {
                                c.push(moved);
                            }
                            variants.push(t);
                        }
                    }
                }
            }
            for v in variants {
                let Ok(tree) = g.parse_node(&v) else { continue };
                if g.validate(&tree, scene.leaves.len()).is_err() {
                    continue; // not a parse of the grammar at all
                }
                tried += 1;
                if score(&g, scene, tree).energy.total() > e_truth {
                    raised += 1;
                }
            }
        }
    }
    let share = raised as f64 / tried as f64;
    println!("{raised} of {tried} valid mistakes raise the energy ({:.1} %)", 100.0 * share);
    assert!(tried >= 100 && share >= 0.9, "{raised} of {tried}");
}

/// The DP skips a combination of children when even the bound on their pair terms
/// cannot beat what it holds: no pair of boxes may score above it, under any rule. Both
/// orders at once are the two orders one by one (the searches use either).
#[test]
fn no_pair_of_boxes_scores_above_the_pair_bound() {
    use glam::DVec3;
    use scenegrammar::mesh::Aabb;
    let g = learn(&training_set(11), None, &LearnOptions::default()).unwrap();
    let mut rng = 0x9e3779b97f4a7c15u64;
    let mut next = move || {
        rng ^= rng << 13;
        rng ^= rng >> 7;
        rng ^= rng << 17;
        (rng % 100_000) as f64 / 100_000.0
    };
    let mut checked = 0;
    for (l, rule) in g.rules.iter().enumerate() {
        let Some(rule) = rule else { continue };
        let n = rule.rhs.len();
        for _ in 0..2000 {
            let mut b = || {
                let min = DVec3::new(4.0 * next(), 4.0 * next(), next());
                Aabb { min, max: min + DVec3::new(0.05 + 2.0 * next(), 0.05 + 2.0 * next(), 0.05 + 2.0 * next()) }
            };
            let (x, y) = (b(), b());
            let (px, py) = ((next() * n as f64) as usize % n, (next() * n as f64) as usize % n);
            let (v, bound) = (g.log_pairs_both(l, px, py, &x, &y), g.log_pairs_bound(l, px, py));
            assert!(v <= bound + 1e-9, "{}: {v} above the bound {bound}", g.name(l));
            let one_by_one = g.log_pairs_one(l, px, py, &x, &y) + g.log_pairs_one(l, py, px, &y, &x);
            assert!((one_by_one - v).abs() < 1e-9, "{}: both orders {v}, one by one {one_by_one}", g.name(l));
            checked += 1;
        }
    }
    assert!(checked >= 6000, "{checked}");
}

/// The parts' pair table gives the layout term bit for bit, computed or remembered, and
/// the same with no room for a table.
#[test]
fn remembered_part_pairs_are_the_computed_ones() {
    use scenegrammar::mesh::Aabb;
    use scenegrammar::parse::part_pairs::PartPairs;
    let scenes = training_set(12);
    let g = learn(&scenes, None, &LearnOptions::default()).unwrap();
    let shelf = g.label("shelf").unwrap();
    assert!(g.part_label(shelf).is_some(), "the training set splits a shelf");
    let boxes: Vec<Aabb> = scenes[0].leaves.iter().map(|l| l.mesh.aabb()).collect();
    let (memo, none) = (PartPairs::new(&g, &boxes, usize::MAX), PartPairs::new(&g, &boxes, 0));
    assert!(memo.covers(shelf));
    for _ in 0..2 {
        for a in 0..boxes.len() {
            for b in 0..boxes.len() {
                let direct = g.log_pairs_both(shelf, 0, 0, &boxes[a], &boxes[b]);
                assert_eq!(memo.get(shelf, a, b).to_bits(), direct.to_bits());
                assert_eq!(none.get(shelf, a, b).to_bits(), direct.to_bits());
            }
        }
    }
    assert_eq!(memo.bytes(), boxes.len() * boxes.len() * 8);
    assert_eq!(none.bytes(), 0);
}
