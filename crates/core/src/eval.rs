//! Evaluation (paper Sec. 6.1, DESIGN.md Sec. 5): surface-area-weighted precision, recall
//! and F1 per label, for object labels at the leaves and for all labels; instance-level
//! scores (IoU of leaf surface ≥ 0.5, same label) for objects and for groups.

use std::collections::{BTreeMap, BTreeSet};

use serde::Serialize;

use crate::grammar::{STRUCTURE, UNKNOWN};
use crate::scene::{Content, Node, Scene};

/// The annotation guide's look-alike labels per scene type: in `docs/vocabulary.md`, each
/// label marked ⚠ and the labels it is marked with (only context separates them). Read
/// from that file, which the dataset generator reads too: one vocabulary.
pub fn lookalikes(scene_type: &str) -> &'static [&'static str] {
    static BY_TYPE: std::sync::OnceLock<BTreeMap<&'static str, Vec<&'static str>>> = std::sync::OnceLock::new();
    BY_TYPE.get_or_init(|| guide_lookalikes(include_str!("../../../docs/vocabulary.md"))).get(scene_type).map_or(&[], |v| v)
}

/// The look-alikes of every tree (a ```-fenced block whose first line is `<type>/`) of an
/// annotation guide: per scene type, the marked labels and their marks, sorted.
fn guide_lookalikes(guide: &str) -> BTreeMap<&str, Vec<&str>> {
    let mut out = BTreeMap::new();
    for block in guide.split("```").skip(1).step_by(2) {
        let mut lines = block.lines().map(str::trim).filter(|l| !l.is_empty());
        let Some(scene_type) = lines.next().and_then(|l| l.strip_suffix('/')) else { continue };
        let mut labels = BTreeSet::new();
        for line in lines {
            let Some((marked, looks)) = line.split_once('⚠') else { continue };
            let marked = marked.split_whitespace().next().unwrap_or_default().trim_end_matches('/');
            let looks = looks.split('(').next().unwrap_or_default();
            labels.insert(marked);
            labels.extend(looks.split(',').map(str::trim).filter(|l| !l.is_empty()));
        }
        out.insert(scene_type, labels.into_iter().collect());
    }
    out
}

/// A tree with its labels mapped (labels the map does not name are kept).
pub fn map_labels(tree: &Node, map: &BTreeMap<String, String>) -> Node {
    Node {
        label: map.get(&tree.label).cloned().unwrap_or_else(|| tree.label.clone()),
        content: match &tree.content {
            Content::Children(c) => Content::Children(c.iter().map(|n| map_labels(n, map)).collect()),
            Content::Leaves(l) => Content::Leaves(l.clone()),
        },
    }
}

/// Precision, recall and F1 from a correct amount out of what was predicted and what is
/// true (0 where undefined).
fn prf(correct: f64, predicted: f64, truth: f64) -> (f64, f64, f64) {
    let p = if predicted > 0.0 { correct / predicted } else { 0.0 };
    let r = if truth > 0.0 { correct / truth } else { 0.0 };
    let f = if p + r > 0.0 { 2.0 * p * r / (p + r) } else { 0.0 };
    (p, r, f)
}

/// Surface areas behind one label's precision and recall.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct AreaCounts {
    /// Area under nodes predicted with the label.
    pub predicted: f64,
    /// Area under nodes with the label in the truth.
    pub truth: f64,
    /// Area under both.
    pub correct: f64,
}

impl AreaCounts {
    fn add(&mut self, o: &AreaCounts) {
        self.predicted += o.predicted;
        self.truth += o.truth;
        self.correct += o.correct;
    }

    /// Precision, recall and F1 (0 where undefined).
    pub fn prf(&self) -> (f64, f64, f64) {
        prf(self.correct, self.predicted, self.truth)
    }
}

/// Node counts behind instance-level precision and recall.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct InstanceCounts {
    /// Predicted nodes.
    pub predicted: usize,
    /// True nodes.
    pub truth: usize,
    /// Predicted nodes matched to a true node of the same label with IoU ≥ 0.5.
    pub matched: usize,
}

impl InstanceCounts {
    fn add(&mut self, o: &InstanceCounts) {
        self.predicted += o.predicted;
        self.truth += o.truth;
        self.matched += o.matched;
    }

    /// Precision, recall and F1 (0 where undefined).
    pub fn prf(&self) -> (f64, f64, f64) {
        prf(self.matched as f64, self.predicted as f64, self.truth as f64)
    }
}

/// Surface areas behind the `unknown` figures: how much out-of-vocabulary area (truth
/// `unknown`) the parse left unknown, and how much in-vocabulary area it wrongly did.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct UnknownCounts {
    /// Object area annotated `unknown`.
    pub oov: f64,
    /// Of it, area the parse left unknown.
    pub oov_unknown: f64,
    /// Object area annotated with a furniture label: architecture (the truth's
    /// `structure` group) is left out, as most of a room's area it would hide the
    /// furniture wrongly left unknown.
    pub in_vocabulary: f64,
    /// Area annotated with any vocabulary label, architecture included, that the parse
    /// left unknown (a wall parsed as a closet and left unknown counts).
    pub in_vocabulary_unknown: f64,
}

impl UnknownCounts {
    fn add(&mut self, o: &UnknownCounts) {
        self.oov += o.oov;
        self.oov_unknown += o.oov_unknown;
        self.in_vocabulary += o.in_vocabulary;
        self.in_vocabulary_unknown += o.in_vocabulary_unknown;
    }

    /// Share of out-of-vocabulary area left unknown (`None` without any).
    pub fn oov_recall(&self) -> Option<f64> {
        (self.oov > 0.0).then(|| self.oov_unknown / self.oov)
    }

    /// Area wrongly left unknown, as a share of the furniture area.
    pub fn false_unknown(&self) -> Option<f64> {
        (self.in_vocabulary > 0.0).then(|| self.in_vocabulary_unknown / self.in_vocabulary)
    }

    /// Share of the area left unknown that is out of vocabulary.
    pub fn precision(&self) -> Option<f64> {
        let unknown = self.oov_unknown + self.in_vocabulary_unknown;
        (unknown > 0.0).then(|| self.oov_unknown / unknown)
    }
}

/// Scores of one or many parses against their truths; scores add up over scenes. The
/// label `unknown` is never right or wrong: where the truth is `unknown` (out of the
/// vocabulary) a parse's `unknown` costs nothing and any other label costs precision;
/// where the truth has a vocabulary label, `unknown` costs recall ([`UnknownCounts`]).
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct Score {
    /// Per object label, the labels of the leaves' objects.
    pub objects: BTreeMap<String, AreaCounts>,
    /// Per label, over every labeled node but the root (objects and groups).
    pub all: BTreeMap<String, AreaCounts>,
    /// Object instances.
    pub object_instances: InstanceCounts,
    /// Group instances (every group but the root).
    pub group_instances: InstanceCounts,
    /// Out-of-vocabulary area and what was left unknown.
    pub unknown: UnknownCounts,
    /// Scenes scored.
    pub scenes: usize,
}

/// What a node of a tree covers: (label, is object, leaves); `unknown` nodes are left out.
fn nodes(tree: &Node) -> Vec<(&str, bool, BTreeSet<usize>)> {
    let mut out = Vec::new();
    tree.walk(0, &mut |n, depth| {
        if depth > 0 && n.label != UNKNOWN {
            let is_object = matches!(n.content, Content::Leaves(_));
            out.push((n.label.as_str(), is_object, n.leaf_indices().into_iter().collect()));
        }
    });
    out
}

/// The object labels of a tree (`unknown` aside): what a scene teaches a grammar.
pub fn object_labels(tree: &Node) -> BTreeSet<String> {
    nodes(tree).into_iter().filter(|n| n.1).map(|n| n.0.to_owned()).collect()
}

/// Labels on each leaf's path below the root, and the label of the leaf's object.
fn leaf_labels(tree: &Node, n_leaves: usize) -> (Vec<BTreeSet<&str>>, Vec<Option<&str>>) {
    let mut on_path = vec![BTreeSet::new(); n_leaves];
    let mut object = vec![None; n_leaves];
    for (label, is_object, leaves) in nodes(tree) {
        for &l in &leaves {
            if l < n_leaves {
                on_path[l].insert(label);
                if is_object {
                    object[l] = Some(label);
                }
            }
        }
    }
    (on_path, object)
}

/// Whether each leaf lies below a node labeled `unknown`.
fn unknown_leaves(tree: &Node, n_leaves: usize) -> Vec<bool> {
    let mut unknown = vec![false; n_leaves];
    tree.walk(0, &mut |n, _| {
        if n.label == UNKNOWN {
            for l in n.leaf_indices() {
                if l < n_leaves {
                    unknown[l] = true;
                }
            }
        }
    });
    unknown
}

fn area_of(leaves: &BTreeSet<usize>, areas: &[f64]) -> f64 {
    leaves.iter().map(|&l| areas[l]).sum()
}

fn instances(
    pred: &[(&str, bool, BTreeSet<usize>)],
    truth: &[(&str, bool, BTreeSet<usize>)],
    objects: bool,
    areas: &[f64],
) -> InstanceCounts {
    let pred: Vec<_> = pred.iter().filter(|n| n.1 == objects).collect();
    let truth: Vec<_> = truth.iter().filter(|n| n.1 == objects).collect();
    let mut used = vec![false; truth.len()];
    let mut matched = 0;
    for p in &pred {
        let best = truth
            .iter()
            .enumerate()
            .filter(|(i, t)| !used[*i] && t.0 == p.0)
            .map(|(i, t)| {
                let inter: BTreeSet<usize> = p.2.intersection(&t.2).copied().collect();
                let union: BTreeSet<usize> = p.2.union(&t.2).copied().collect();
                let u = area_of(&union, areas);
                (i, if u > 0.0 { area_of(&inter, areas) / u } else { 0.0 })
            })
            .filter(|(_, iou)| *iou >= 0.5)
            .max_by(|a, b| a.1.total_cmp(&b.1));
        if let Some((i, _)) = best {
            used[i] = true;
            matched += 1;
        }
    }
    InstanceCounts { predicted: pred.len(), truth: truth.len(), matched }
}

/// Scores a predicted tree against the true tree of the same scene's leaves.
pub fn score(scene: &Scene, truth: &Node, predicted: &Node) -> Score {
    let n = scene.leaves.len();
    let areas: Vec<f64> = scene.leaves.iter().map(|l| l.area_m2).collect();
    let (truth_path, truth_object) = leaf_labels(truth, n);
    let (pred_path, pred_object) = leaf_labels(predicted, n);
    let (truth_unknown, pred_unknown) = (unknown_leaves(truth, n), unknown_leaves(predicted, n));
    let mut s = Score { scenes: 1, ..Score::default() };
    for leaf in 0..n {
        let a = areas[leaf];
        let u = &mut s.unknown;
        match (truth_unknown[leaf], truth_object[leaf].is_some()) {
            (true, _) => {
                u.oov += a;
                u.oov_unknown += if pred_unknown[leaf] { a } else { 0.0 };
            }
            (false, true) => {
                u.in_vocabulary += if truth_path[leaf].contains(STRUCTURE) { 0.0 } else { a };
                u.in_vocabulary_unknown += if pred_unknown[leaf] { a } else { 0.0 };
            }
            (false, false) => {}
        }
        for &l in &pred_path[leaf] {
            s.all.entry(l.to_owned()).or_default().predicted += a;
        }
        for &l in &truth_path[leaf] {
            let c = s.all.entry(l.to_owned()).or_default();
            c.truth += a;
            if pred_path[leaf].contains(l) {
                c.correct += a;
            }
        }
        if let Some(l) = pred_object[leaf] {
            s.objects.entry(l.to_owned()).or_default().predicted += a;
        }
        if let Some(l) = truth_object[leaf] {
            let c = s.objects.entry(l.to_owned()).or_default();
            c.truth += a;
            if pred_object[leaf] == Some(l) {
                c.correct += a;
            }
        }
    }
    let (p, t) = (nodes(predicted), nodes(truth));
    s.object_instances = instances(&p, &t, true, &areas);
    s.group_instances = instances(&p, &t, false, &areas);
    s
}

impl Score {
    /// Adds another score (another scene).
    pub fn add(&mut self, o: &Score) {
        for (l, c) in &o.objects {
            self.objects.entry(l.clone()).or_default().add(c);
        }
        for (l, c) in &o.all {
            self.all.entry(l.clone()).or_default().add(c);
        }
        self.object_instances.add(&o.object_instances);
        self.group_instances.add(&o.group_instances);
        self.unknown.add(&o.unknown);
        self.scenes += o.scenes;
    }

    /// F1 averaged over labels, weighted by each label's true surface area (the paper's
    /// average), over the given per-label counts.
    pub fn weighted_f1(per_label: &BTreeMap<String, AreaCounts>) -> f64 {
        let total: f64 = per_label.values().map(|c| c.truth).sum();
        if total <= 0.0 {
            return 0.0;
        }
        per_label.values().map(|c| c.truth / total * c.prf().2).sum()
    }

    /// F1 averaged over the labels present in the truth, unweighted.
    pub fn mean_f1(per_label: &BTreeMap<String, AreaCounts>, only: Option<&[&str]>) -> Option<f64> {
        let f: Vec<f64> = per_label
            .iter()
            .filter(|(l, c)| c.truth > 0.0 && only.is_none_or(|o| o.contains(&l.as_str())))
            .map(|(_, c)| c.prf().2)
            .collect();
        (!f.is_empty()).then(|| f.iter().sum::<f64>() / f.len() as f64)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grammar::learn::tests::{group, obj, tiny_collection};

    #[test]
    fn lookalikes_are_the_guides_marks_both_ways() {
        let guide = "text\n```\nbedroom/\n  sleeping_area/ [1]\n    bed_frame [1]   ⚠ sofa, mattress\n    \
                     table_lamp [0-1] ⚠ desk_lamp (same shapes)\n    pillow [1-4]\n```\nmore\n```\nkitchen/\n  \
                     stove [1] ⚠ dishwasher\n```\n";
        let found = guide_lookalikes(guide);
        assert_eq!(found["bedroom"], ["bed_frame", "desk_lamp", "mattress", "sofa", "table_lamp"]);
        assert_eq!(found["kitchen"], ["dishwasher", "stove"]);
        // The project's guide: the bedroom's as the paper's look-alikes, mattress included.
        assert!(lookalikes("bedroom").contains(&"mattress") && lookalikes("bedroom").contains(&"coffee_table"));
        assert_eq!(lookalikes("classroom"), ["student_chair", "student_desk", "teacher_chair", "teacher_desk"]);
        assert!(lookalikes("no_such_type").is_empty());
    }

    #[test]
    fn a_perfect_parse_scores_one() {
        let scene = &tiny_collection()[0];
        let truth = scene.truth.clone().unwrap();
        let s = score(scene, &truth, &truth);
        assert_eq!(Score::weighted_f1(&s.objects), 1.0);
        assert_eq!(Score::weighted_f1(&s.all), 1.0);
        assert_eq!(s.object_instances.prf().2, 1.0);
        assert_eq!(s.group_instances.prf().2, 1.0);
    }

    #[test]
    fn known_mistakes_give_the_expected_fractions() {
        // scene a: n1 (area 1.62), l1 (0.4), n2 (1.78), plant (1.38)
        let scene = &tiny_collection()[0];
        let area: Vec<f64> = scene.leaves.iter().map(|l| l.area_m2).collect();
        let truth = scene.truth.clone().unwrap();
        // the lamp called a plant, and the second bedside's group missing
        let pred = group(
            "room",
            vec![
                group("bedside", vec![obj("nightstand", &[0]), obj("plant", &[1])]),
                obj("nightstand", &[2]),
                obj("plant", &[3]),
            ],
        );
        let s = score(scene, &truth, &pred);
        let plant = s.objects["plant"];
        assert!((plant.prf().0 - area[3] / (area[1] + area[3])).abs() < 1e-12, "precision of plant");
        assert_eq!(plant.prf().1, 1.0);
        assert_eq!(s.objects["lamp"].prf(), (0.0, 0.0, 0.0));
        let bedside = s.all["bedside"];
        // predicted bedside covers leaves 0, 1; truth bedsides cover 0, 1, 2
        assert!((bedside.prf().0 - 1.0).abs() < 1e-12);
        assert!((bedside.prf().1 - (area[0] + area[1]) / (area[0] + area[1] + area[2])).abs() < 1e-12);
        // instances: 4 predicted objects, 3 match (nightstands and the plant); groups 1 of 2
        assert_eq!(s.object_instances, InstanceCounts { predicted: 4, truth: 4, matched: 3 });
        assert_eq!(s.group_instances, InstanceCounts { predicted: 1, truth: 2, matched: 1 });
    }
}
