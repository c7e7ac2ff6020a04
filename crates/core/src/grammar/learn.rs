//! Learning a grammar from consistently annotated scenes (paper Sec. 4.2).

use std::collections::{BTreeMap, BTreeSet};

use crate::density::DiagMixture;
use crate::descriptor::{layout_descriptor, sample_scene, shape_descriptor, LeafSamples, LAYOUT_DIMS, SHAPE_DIMS};
use crate::scene::{Content, Node, Scene};

use super::energy::{bucket, build_parse_node, union_box, ParseNode};
use super::model::{Grammar, Label, LabelId, LabelKind, Rule, SpatialModel};
use super::options::LearnOptions;
use super::{null, GrammarError, UNKNOWN};

/// Observations each component of a label's shape mixture needs at least.
pub const GEOMETRY_MIN_MEMBERS: usize = 8;

/// Part label name of an object label.
pub fn part_name(object: &str) -> String {
    format!("{object}#part")
}

/// Learns a grammar from annotated scenes. With `scene_type`, only scenes of that type
/// are used; otherwise all must share one. Objects annotated `unknown` are learned twice:
/// by the null model (what clutter looks like) and as the grammar's own `unknown` object
/// label (where clutter stands, beside what), so that the search can leave an object
/// unknown where it stands instead of merging it into the furniture under it.
pub fn learn(scenes: &[Scene], scene_type: Option<&str>, options: &LearnOptions) -> Result<Grammar, GrammarError> {
    let unannotated: Vec<&str> = scenes.iter().filter(|s| s.truth.is_none()).map(|s| s.id.as_str()).collect();
    if !unannotated.is_empty() {
        return Err(GrammarError::NoTrainingData(unannotated.join(", ")));
    }
    let scenes: Vec<&Scene> =
        scenes.iter().filter(|s| scene_type.is_none_or(|t| s.truth.as_ref().is_some_and(|r| r.label == t))).collect();
    if scenes.is_empty() {
        return Err(GrammarError::NoTrainingData(match scene_type {
            Some(t) => format!("no scene of type {t:?}"),
            None => "no scenes given".to_owned(),
        }));
    }
    let types: BTreeSet<&str> = scenes.iter().map(|s| root(s).label.as_str()).collect();
    if types.len() > 1 {
        return Err(GrammarError::MixedSceneTypes(types.into_iter().collect::<Vec<_>>().join(", ")));
    }
    // The objects annotated `unknown`, for the null model; a scene with nothing else only
    // feeds it.
    let (truths, unknown): (Vec<Option<Node>>, Vec<Vec<Vec<usize>>>) = scenes
        .iter()
        .map(|s| {
            let (rest, unknown) = null::strip_unknown(root(s));
            (rest.map(|_| null::unknown_as_objects(root(s))), unknown)
        })
        .unzip();
    let annotated: Vec<(&Scene, &Node)> = scenes.iter().zip(&truths).filter_map(|(s, t)| t.as_ref().map(|t| (*s, t))).collect();
    if annotated.is_empty() {
        let ids: Vec<&str> = scenes.iter().map(|s| s.id.as_str()).collect();
        return Err(GrammarError::NoTrainingData(format!("only objects annotated {UNKNOWN:?} in {}", ids.join(", "))));
    }
    let axiom_name = annotated[0].1.label.clone();

    let labels = collect_labels(&annotated, &axiom_name)?;
    let by_name: BTreeMap<&str, LabelId> = labels.iter().enumerate().map(|(i, l)| (l.name.as_str(), i)).collect();

    // Every training node as a ParseNode, with its scene's samples.
    let all_samples: Vec<Vec<LeafSamples>> = scenes.iter().map(|s| sample_scene(s, options.sample_seed)).collect();
    let samples: Vec<&Vec<LeafSamples>> = all_samples.iter().zip(&truths).filter_map(|(s, t)| t.as_ref().map(|_| s)).collect();
    let trees: Vec<ParseNode> = annotated.iter().map(|(_, t)| to_parse_node(t, &by_name)).collect();

    // Geometry: a diagonal Gaussian (or a mixture of them) per label, floored relative to
    // each feature's spread.
    let mut observations: Vec<Vec<Vec<f64>>> = vec![Vec::new(); labels.len()];
    for (tree, samples) in trees.iter().zip(&samples) {
        walk(tree, &mut |n| observations[n.label].push(shape_descriptor(samples, &n.leaves).to_vec()));
    }
    let floor = std_floor(&observations, options);
    let k = options.geometry_components;
    let geometry = observations.iter().map(|o| DiagMixture::fit_selected(o, &floor, k, GEOMETRY_MIN_MEMBERS)).collect();
    // The objects of each scene, for the null model.
    let observed = {
        let mut trees = trees.iter();
        let per_scene: Vec<Vec<null::Observed>> = scenes
            .iter()
            .zip(&all_samples)
            .zip(&truths)
            .zip(&unknown)
            .map(|(((scene, samples), truth), unknown)| {
                let area = |leaves: &[usize]| leaves.iter().map(|&l| scene.leaves[l].area_m2).sum();
                let observe = |label, leaves: &[usize]| null::Observed {
                    label,
                    descriptor: shape_descriptor(samples, leaves),
                    area: area(leaves),
                };
                let mut objects: Vec<null::Observed> = unknown.iter().map(|l| observe(None, l)).collect();
                if truth.is_some() {
                    walk(trees.next().expect("one tree per annotated scene"), &mut |n| {
                        if labels[n.label].kind == LabelKind::Object && labels[n.label].name != UNKNOWN {
                            objects.push(observe(Some(n.label), &n.leaves));
                        }
                    });
                }
                objects
            })
            .collect();
        per_scene
    };

    // Rules: union of children labels, derivation and cardinality statistics.
    let mut rhs: Vec<BTreeSet<LabelId>> = vec![BTreeSet::new(); labels.len()];
    let mut instances = vec![0usize; labels.len()];
    let mut expanded = vec![0usize; labels.len()];
    let mut max_children = vec![0usize; labels.len()];
    for tree in &trees {
        walk(tree, &mut |n| {
            instances[n.label] += 1;
            max_children[n.label] = max_children[n.label].max(n.children.len());
            if !n.children.is_empty() {
                expanded[n.label] += 1;
                rhs[n.label].extend(n.children.iter().map(|c| c.label));
            }
        });
    }
    let mut card_counts: Vec<BTreeMap<LabelId, [usize; 5]>> = vec![BTreeMap::new(); labels.len()];
    // (descriptors, bandwidths) of every exemplar pair, per (parent, x, y) label triple
    type Exemplars = (Vec<[f64; LAYOUT_DIMS]>, Vec<[f64; LAYOUT_DIMS]>);
    let mut exemplars: BTreeMap<(LabelId, LabelId, LabelId), Exemplars> = BTreeMap::new();
    for (tree, samples) in trees.iter().zip(&samples) {
        walk(tree, &mut |n| {
            if n.children.is_empty() {
                return;
            }
            for &r in &rhs[n.label] {
                let c = n.children.iter().filter(|c| c.label == r).count();
                card_counts[n.label].entry(r).or_insert([0; 5])[bucket(c)] += 1;
            }
            let boxes: Vec<_> = n.children.iter().map(|c| union_box(samples, &c.leaves)).collect();
            for (i, a) in n.children.iter().enumerate() {
                for (j, b) in n.children.iter().enumerate() {
                    if i == j {
                        continue;
                    }
                    let e = exemplars.entry((n.label, a.label, b.label)).or_default();
                    e.0.push(layout_descriptor(&boxes[i], &boxes[j]).map(round_micro));
                    e.1.push(bandwidths(&boxes[i], &boxes[j], options));
                }
            }
        });
    }
    let rules = (0..labels.len())
        .map(|l| {
            if rhs[l].is_empty() {
                return None;
            }
            let rhs: Vec<LabelId> = rhs[l].iter().copied().collect();
            let p_nt = match labels[l].kind {
                LabelKind::Object => {
                    (expanded[l] as f64 + options.split_alpha) / (instances[l] as f64 + 2.0 * options.split_alpha)
                }
                _ => 1.0,
            };
            let n = expanded[l] as f64;
            let a = options.cardinality_alpha;
            let log_card = rhs
                .iter()
                .map(|r| {
                    let c = card_counts[l].get(r).copied().unwrap_or_default();
                    std::array::from_fn(|b| ((c[b] as f64 + a) / (n + 5.0 * a)).ln())
                })
                .collect();
            Some(Rule {
                lhs: l,
                rhs,
                instances: instances[l],
                p_nt,
                log_card,
                spatial: Vec::new(),
                max_children: max_children[l],
            })
        })
        .collect();
    let spatial = exemplars
        .into_iter()
        .map(|((p, x, y), (w, h))| {
            let (w, h) = (evenly_spaced(w, options.max_spatial_exemplars), evenly_spaced(h, options.max_spatial_exemplars));
            SpatialModel::new(p, x, y, w, h, options.spatial_density_floor)
        })
        .collect();
    let mut trained_on: Vec<String> = scenes.iter().map(|s| s.id.clone()).collect();
    trained_on.sort();
    let mut grammar = Grammar::assemble(String::new(), 0, labels, rules, geometry, spatial, options.clone(), trained_on);
    // Architecture is never unknown: the null model is one of furniture and clutter.
    let architecture = grammar.architecture().map(|(_, labels)| labels).unwrap_or_default();
    let observed: Vec<Vec<null::Observed>> = observed
        .into_iter()
        .map(|o| o.into_iter().filter(|o| o.label.is_none_or(|l| !architecture.contains(&l))).collect())
        .collect();
    grammar.null = null::learn_null(&observed, grammar.labels.len(), &floor, options.unknown_false_rate);
    grammar.id = super::file::to_wire(&grammar).id;
    Ok(grammar)
}

/// At most `max` of `items`, evenly spaced (all of them when there are no more).
fn evenly_spaced<T>(items: Vec<T>, max: usize) -> Vec<T> {
    let n = items.len();
    if n <= max {
        return items;
    }
    items.into_iter().enumerate().filter(|(i, _)| (i * max) % n < max).map(|(_, t)| t).collect()
}

fn root(scene: &Scene) -> &Node {
    scene.truth.as_ref().expect("checked: annotated")
}

fn walk<'a>(n: &'a ParseNode, f: &mut impl FnMut(&'a ParseNode)) {
    f(n);
    n.children.iter().for_each(|c| walk(c, f));
}

/// Kernel bandwidths of one exemplar pair (Sec. 4.2): constants for the vertical and
/// overlap dimensions, a share of the smaller box diagonal on the ground plane.
fn bandwidths(a: &crate::mesh::Aabb, b: &crate::mesh::Aabb, o: &LearnOptions) -> [f64; LAYOUT_DIMS] {
    let g = (o.ground_bandwidth_factor * a.diagonal().min(b.diagonal())).max(o.ground_bandwidth_floor_m);
    o.bandwidth_row(round_micro(g))
}

/// Rounds to a millionth: micrometres for lengths, far below any bandwidth, and it keeps
/// grammar files a third of the size.
fn round_micro(v: f64) -> f64 {
    (v * 1e6).round() / 1e6
}

fn std_floor(observations: &[Vec<Vec<f64>>], o: &LearnOptions) -> Vec<f64> {
    let all: Vec<&Vec<f64>> = observations.iter().flatten().collect();
    let n = all.len().max(1) as f64;
    (0..SHAPE_DIMS)
        .map(|d| {
            let mean = all.iter().map(|x| x[d]).sum::<f64>() / n;
            let var = all.iter().map(|x| (x[d] - mean).powi(2)).sum::<f64>() / n;
            (o.geometry_std_floor * var.sqrt()).max(o.geometry_std_floor_abs)
        })
        .collect()
}

/// The label set: the axiom first, then groups, objects and parts, each sorted by name.
fn collect_labels(scenes: &[(&Scene, &Node)], axiom: &str) -> Result<Vec<Label>, GrammarError> {
    let mut groups: BTreeMap<String, String> = BTreeMap::new();
    let mut objects: BTreeMap<String, String> = BTreeMap::new();
    let mut split: BTreeSet<String> = BTreeSet::new();
    let mut edges: BTreeMap<(String, String), String> = BTreeMap::new();
    for (s, truth) in scenes {
        truth.walk(0, &mut |n, depth| match &n.content {
            Content::Children(children) => {
                if depth > 0 {
                    groups.entry(n.label.clone()).or_insert_with(|| s.id.clone());
                }
                for c in children {
                    edges.entry((n.label.clone(), c.label.clone())).or_insert_with(|| s.id.clone());
                }
            }
            Content::Leaves(leaves) => {
                objects.entry(n.label.clone()).or_insert_with(|| s.id.clone());
                if leaves.len() > 1 {
                    split.insert(n.label.clone());
                }
            }
        });
    }
    for (label, object_scene) in &objects {
        if let Some(group_scene) = groups.get(label).or(if label == axiom { Some(object_scene) } else { None }) {
            return Err(GrammarError::KindConflict {
                label: label.clone(),
                group_scene: group_scene.clone(),
                object_scene: object_scene.clone(),
            });
        }
    }
    check_acyclic(&edges)?;
    let mut labels = vec![Label { name: axiom.to_owned(), kind: LabelKind::Axiom, part_of: None }];
    labels.extend(groups.keys().filter(|g| *g != axiom).map(|g| Label {
        name: g.clone(),
        kind: LabelKind::Group,
        part_of: None,
    }));
    let first_object = labels.len();
    labels.extend(objects.keys().map(|o| Label { name: o.clone(), kind: LabelKind::Object, part_of: None }));
    let objects_end = labels.len();
    for i in first_object..objects_end {
        if split.contains(&labels[i].name) {
            labels.push(Label { name: part_name(&labels[i].name), kind: LabelKind::Part, part_of: Some(i) });
        }
    }
    Ok(labels)
}

fn check_acyclic(edges: &BTreeMap<(String, String), String>) -> Result<(), GrammarError> {
    let mut graph: BTreeMap<&str, Vec<&str>> = BTreeMap::new();
    for (a, b) in edges.keys() {
        graph.entry(a).or_default().push(b);
    }
    fn dfs<'a>(
        n: &'a str,
        graph: &BTreeMap<&'a str, Vec<&'a str>>,
        state: &mut BTreeMap<&'a str, u8>,
        stack: &mut Vec<&'a str>,
    ) -> Option<Vec<&'a str>> {
        match state.get(n) {
            Some(2) => return None,
            Some(1) => {
                let start = stack.iter().position(|s| *s == n).unwrap_or(0);
                let mut cycle = stack[start..].to_vec();
                cycle.push(n);
                return Some(cycle);
            }
            _ => {}
        }
        state.insert(n, 1);
        stack.push(n);
        for &c in graph.get(n).map(Vec::as_slice).unwrap_or(&[]) {
            if let Some(cycle) = dfs(c, graph, state, stack) {
                return Some(cycle);
            }
        }
        stack.pop();
        state.insert(n, 2);
        None
    }
    let mut state = BTreeMap::new();
    for &n in graph.keys() {
        if let Some(cycle) = dfs(n, &graph, &mut state, &mut Vec::new()) {
            let scenes: BTreeSet<&str> =
                cycle.windows(2).filter_map(|w| edges.get(&(w[0].to_owned(), w[1].to_owned())).map(String::as_str)).collect();
            return Err(GrammarError::Recursive {
                cycle: cycle.join(" → "),
                scenes: scenes.into_iter().collect::<Vec<_>>().join(", "),
            });
        }
    }
    Ok(())
}

fn to_parse_node(node: &Node, by_name: &BTreeMap<&str, LabelId>) -> ParseNode {
    let label_of = |name: &str| by_name.get(name).copied();
    let part_of = |object: LabelId| {
        by_name.iter().find(|(_, &o)| o == object).and_then(|(n, _)| by_name.get(part_name(n).as_str()).copied())
    };
    build_parse_node(node, &label_of, &part_of).expect("labels collected from these trees")
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::mesh::primitives::cuboid;
    use crate::scene::{Leaf, Source};
    use glam::DVec3;

    /// A scene of boxes: (id, min, max) per leaf, and a tree built by `truth`.
    pub(crate) fn boxes_scene(id: &str, boxes: &[(&str, [f64; 3], [f64; 3])], truth: Node) -> Scene {
        Scene {
            id: id.into(),
            source: Source::default(),
            leaves: boxes
                .iter()
                .map(|(lid, a, b)| {
                    let mesh = cuboid(DVec3::from(*a), DVec3::from(*b));
                    Leaf { id: (*lid).into(), area_m2: mesh.area_m2(), mesh }
                })
                .collect(),
            truth: Some(truth),
        }
    }

    pub(crate) fn obj(label: &str, leaves: &[usize]) -> Node {
        Node { label: label.into(), content: Content::Leaves(leaves.to_vec()) }
    }

    pub(crate) fn group(label: &str, children: Vec<Node>) -> Node {
        Node { label: label.into(), content: Content::Children(children) }
    }

    /// Two tiny bedrooms:
    /// A: room → bedside{nightstand 0, lamp 1}, bedside{nightstand 2}, plant 3
    /// B: room → bedside{nightstand 0, lamp 1 (two parts: 1, 2)}, plant 3, plant 4
    pub(crate) fn tiny_collection() -> Vec<Scene> {
        let a = boxes_scene(
            "a",
            &[
                ("/a/n1", [0.0, 0.0, 0.0], [0.5, 0.4, 0.5]),
                ("/a/l1", [0.1, 0.1, 0.5], [0.3, 0.3, 0.9]),
                ("/a/n2", [3.0, 0.0, 0.0], [3.5, 0.4, 0.6]),
                ("/a/p", [5.0, 5.0, 0.0], [5.3, 5.3, 1.0]),
            ],
            group(
                "room",
                vec![
                    group("bedside", vec![obj("nightstand", &[0]), obj("lamp", &[1])]),
                    group("bedside", vec![obj("nightstand", &[2])]),
                    obj("plant", &[3]),
                ],
            ),
        );
        let b = boxes_scene(
            "b",
            &[
                ("/b/n1", [0.0, 0.0, 0.0], [0.5, 0.4, 0.55]),
                ("/b/l1base", [0.1, 0.1, 0.55], [0.3, 0.3, 0.6]),
                ("/b/l1shade", [0.1, 0.1, 0.6], [0.3, 0.3, 0.95]),
                ("/b/p1", [5.0, 5.0, 0.0], [5.3, 5.3, 1.0]),
                ("/b/p2", [6.0, 5.0, 0.0], [6.3, 5.3, 1.2]),
            ],
            group(
                "room",
                vec![
                    group("bedside", vec![obj("nightstand", &[0]), obj("lamp", &[1, 2])]),
                    obj("plant", &[3]),
                    obj("plant", &[4]),
                ],
            ),
        );
        vec![a, b]
    }

    fn p(g: &Grammar, lhs: &str, rhs: &str, count: usize) -> f64 {
        let rule = g.rules[g.label(lhs).unwrap()].as_ref().unwrap();
        rule.log_card[rule.position(g.label(rhs).unwrap()).unwrap()][count].exp()
    }

    #[test]
    fn labels_rules_and_kinds() {
        let g = learn(&tiny_collection(), None, &LearnOptions::default()).unwrap();
        let names: Vec<&str> = g.labels.iter().map(|l| l.name.as_str()).collect();
        assert_eq!(names, ["room", "bedside", "lamp", "nightstand", "plant", "lamp#part"]);
        let rhs =
            |l: &str| -> Vec<&str> { g.rules[g.label(l).unwrap()].as_ref().unwrap().rhs.iter().map(|&r| g.name(r)).collect() };
        assert_eq!(rhs("room"), ["bedside", "plant"]);
        assert_eq!(rhs("bedside"), ["lamp", "nightstand"]);
        assert_eq!(rhs("lamp"), ["lamp#part"]);
        assert!(g.rules[g.label("nightstand").unwrap()].is_none(), "never split: terminal");
    }

    #[test]
    fn cardinalities_by_hand_including_zero_counts() {
        let g = learn(&tiny_collection(), None, &LearnOptions::default()).unwrap();
        // bedside instances: 3; lamps per bedside 1, 0, 1 → c0 = 1, c1 = 2; α = 0.5, 5 buckets
        assert!((p(&g, "bedside", "lamp", 0) - 1.5 / 5.5).abs() < 1e-12);
        assert!((p(&g, "bedside", "lamp", 1) - 2.5 / 5.5).abs() < 1e-12);
        assert!((p(&g, "bedside", "lamp", 4) - 0.5 / 5.5).abs() < 1e-12, "unseen 4+ keeps a small probability");
        // rooms: bedsides 2, 1; plants 1, 2
        assert!((p(&g, "room", "bedside", 2) - 1.5 / 4.5).abs() < 1e-12);
        assert!((p(&g, "room", "plant", 0) - 0.5 / 4.5).abs() < 1e-12);
        // lamp split into 2 parts once (of the one split instance)
        assert!((p(&g, "lamp", "lamp#part", 2) - 1.5 / 3.5).abs() < 1e-12);
    }

    #[test]
    fn most_children_by_hand() {
        let g = learn(&tiny_collection(), None, &LearnOptions::default()).unwrap();
        let most = |l: &str| g.rules[g.label(l).unwrap()].as_ref().unwrap().max_children;
        // rooms: 3 and 3 children; bedsides 2, 1, 2; the lamp split once into 2 parts
        assert_eq!((most("room"), most("bedside"), most("lamp")), (3, 2, 2));
        let bound = crate::parse::ChildrenBound::default();
        assert_eq!(bound.cap(&g, g.label("bedside").unwrap()), 2 * 2 + 4);
        assert_eq!(bound.cap(&g, g.axiom), usize::MAX, "the axiom is never bounded");
        // A grammar file that predates the field leaves the search unbounded.
        let mut old = g.clone();
        old.rules.iter_mut().flatten().for_each(|r| r.max_children = 0);
        assert_eq!(bound.cap(&old, old.label("bedside").unwrap()), usize::MAX);
    }

    #[test]
    fn derivation_probability_by_hand() {
        let g = learn(&tiny_collection(), None, &LearnOptions::default()).unwrap();
        // lamp: 2 instances, 1 split: (1 + 0.5) / (2 + 1)
        let lamp = g.rules[g.label("lamp").unwrap()].as_ref().unwrap();
        assert!((lamp.p_nt - 0.5).abs() < 1e-12);
        assert!((g.log_production_leaf(g.label("lamp").unwrap()) - 0.5f64.ln()).abs() < 1e-12);
        assert_eq!(g.rules[g.label("bedside").unwrap()].as_ref().unwrap().p_nt, 1.0);
    }

    #[test]
    fn geometry_means_and_variances_by_hand() {
        let g = learn(&tiny_collection(), None, &LearnOptions::default()).unwrap();
        let n = &g.geometry[g.label("nightstand").unwrap()].components[0].1;
        assert_eq!(n.count, 3);
        // zmax (feature 1) of the nightstands: 0.5, 0.6, 0.55
        assert!((n.mean[1] - 0.55).abs() < 1e-12);
        let var = (0.05f64.powi(2) * 2.0) / 3.0;
        // the floor adds (0.05 × spread of zmax over all nodes)², so the std is a bit above √var
        assert!(n.std[1] >= var.sqrt() && n.std[1] < var.sqrt() * 1.5, "std {}", n.std[1]);
        // l1 (feature 3) is 0.5 for all three: only the floor remains
        assert!(n.std[3] > 0.0 && n.std[3] < 0.1);
    }

    #[test]
    fn spatial_exemplars_and_bandwidths() {
        let g = learn(&tiny_collection(), None, &LearnOptions::default()).unwrap();
        let (lamp, stand, bedside) = (g.label("lamp").unwrap(), g.label("nightstand").unwrap(), g.label("bedside").unwrap());
        let m = g.spatial.iter().find(|s| s.parent == bedside && s.x == lamp && s.y == stand).unwrap();
        assert_eq!(m.exemplars.len(), 2, "one pair in each scene");
        // scene a: lamp bottom at 0.5 on a 0.5 m nightstand: support offset 0
        assert!(m.exemplars.iter().any(|e| e[1].abs() < 1e-12));
        let lamp_diag = (0.2f64 * 0.2 + 0.2 * 0.2 + 0.4 * 0.4).sqrt();
        let h = m.bandwidths[0];
        assert_eq!(&h[0..3], &[0.075; 3]);
        assert!((h[3] - 0.2 * lamp_diag).abs() < 1e-6, "0.2 × the smaller diagonal (stored to the micrometre)");
        assert_eq!(&h[5..7], &[0.05, 0.05]);
    }

    #[test]
    fn at_most_max_exemplars_evenly_spaced() {
        assert_eq!(evenly_spaced((0..10).collect(), 3), vec![0, 4, 7]);
        assert_eq!(evenly_spaced((0..4).collect(), 8), vec![0, 1, 2, 3]);
        let kept = evenly_spaced((0..1000).collect::<Vec<usize>>(), 7);
        assert_eq!(kept.len(), 7);
        assert!(kept.windows(2).all(|w| (142..=143).contains(&(w[1] - w[0]))), "{kept:?}");
    }

    #[test]
    fn t_weights() {
        use crate::grammar::energy::t_weight;
        assert_eq!((t_weight(0), t_weight(1), t_weight(2), t_weight(5)), (1.0, 1.0, 1.0, 4.0));
    }

    #[test]
    fn recursive_annotations_are_rejected_naming_labels_and_scenes() {
        let s = boxes_scene(
            "loop",
            &[("/x", [0.0; 3], [1.0; 3])],
            group("room", vec![group("a", vec![group("b", vec![group("a", vec![obj("chair", &[0])])])])]),
        );
        let e = learn(&[s], None, &LearnOptions::default()).unwrap_err().to_string();
        assert!(e.contains("a → b → a") && e.contains("loop"), "{e}");
    }

    #[test]
    fn mixed_scene_types_need_a_choice() {
        let mut scenes = tiny_collection();
        scenes[1].truth.as_mut().unwrap().label = "office".into();
        assert!(matches!(learn(&scenes, None, &LearnOptions::default()), Err(GrammarError::MixedSceneTypes(_))));
        let g = learn(&scenes, Some("office"), &LearnOptions::default()).unwrap();
        assert_eq!(g.trained_on, ["b"]);
    }
}
