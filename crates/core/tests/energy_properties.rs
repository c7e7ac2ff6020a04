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
