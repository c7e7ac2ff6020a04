//! Calibrating confidence (confidence issue, item 1): which nodes of a parse were right
//! against the truth, the temperatures fitted on held-out training scenes, and the
//! measures of how well confidence is calibrated (expected calibration error, AUROC,
//! reliability bins).

use std::collections::{BTreeMap, BTreeSet};

use rayon::prelude::*;

use crate::descriptor::sample_scene;
use crate::grammar::{self, Calibration, Grammar, GrammarError, LabelKind, ParseNode};
use crate::parse::confidence::{calibrated, evidence, fit_temperature, isotonic, Evidence, Role};
use crate::parse::{parse_with_structure, DpOptions};
use crate::scene::{Content, Node, Scene};

/// A node of a parse with its evidence and whether it was right.
#[derive(Debug, Clone)]
pub struct Judged {
    /// What the energy says about it.
    pub evidence: Evidence,
    /// Whether its label (an object's) or its label and leaves (a group's) match the truth.
    pub right: bool,
    /// Its confidence under the parsing grammar's own calibration.
    pub own: f64,
}

/// Every object and group node of `tree` with its evidence, judged against `truth`: an
/// object is right when its label is the true object label of most of its surface area
/// (an object over clutter annotated `unknown` is never right); a group when a true group
/// has its label and exactly its leaves.
pub fn judge(g: &Grammar, scene: &Scene, truth: &Node, tree: &ParseNode) -> Vec<Judged> {
    let samples = sample_scene(scene, g.options.sample_seed);
    let mut object_of = vec![None; scene.leaves.len()];
    let mut groups: BTreeSet<(String, Vec<usize>)> = BTreeSet::new();
    truth.walk(0, &mut |n, depth| match &n.content {
        Content::Leaves(leaves) => {
            for &l in leaves {
                if let Some(o) = object_of.get_mut(l) {
                    *o = Some(n.label.clone());
                }
            }
        }
        Content::Children(_) if depth > 0 => {
            let mut leaves = n.leaf_indices();
            leaves.sort_unstable();
            groups.insert((n.label.clone(), leaves));
        }
        Content::Children(_) => {}
    });
    let mut nodes = Vec::new();
    pre_order(tree, &mut nodes);
    nodes
        .into_iter()
        .zip(evidence(g, &samples, tree))
        .filter_map(|(n, e)| {
            let e = e.filter(|e| e.role != Role::Root)?;
            let name = g.name(n.label);
            let right = match g.labels[n.label].kind {
                LabelKind::Group => groups.contains(&(name.to_owned(), n.leaves.clone())),
                _ => {
                    let mut area: BTreeMap<Option<&String>, f64> = BTreeMap::new();
                    for &l in &n.leaves {
                        *area.entry(object_of[l].as_ref()).or_default() += scene.leaves[l].area_m2.max(1e-12);
                    }
                    let majority = area.into_iter().max_by(|a, b| a.1.total_cmp(&b.1)).and_then(|(l, _)| l);
                    majority.is_some_and(|l| l == name)
                }
            };
            Some(Judged { own: calibrated(&e, g.calibration.as_ref()).p, evidence: e, right })
        })
        .collect()
}

fn pre_order<'a>(n: &'a ParseNode, out: &mut Vec<&'a ParseNode>) {
    out.push(n);
    for c in &n.children {
        pre_order(c, out);
    }
}

/// The temperatures that fit these judged nodes best, per kind of node.
pub fn fit(nodes: &[Judged]) -> Calibration {
    let of = |role: Role| -> Vec<(&Evidence, bool)> {
        nodes.iter().filter(|n| n.evidence.role == role).map(|n| (&n.evidence, n.right)).collect()
    };
    let (objects, groups) = (of(Role::Object), of(Role::Group));
    let (object_temperature, group_temperature) = (fit_temperature(&objects), fit_temperature(&groups));
    let map = |nodes: &[(&Evidence, bool)], t: f64| {
        isotonic(&nodes.iter().map(|(e, right)| (e.confidence(t).p, *right)).collect::<Vec<_>>())
    };
    Calibration {
        object_map: map(&objects, object_temperature),
        group_map: map(&groups, group_temperature),
        object_temperature,
        group_temperature,
        objects: objects.len(),
        groups: groups.len(),
    }
}

/// Held-out scenes parsed to calibrate at most: every k-th scene of a larger training set
/// (parsing is the cost of calibration; a few thousand nodes fit two temperatures and two
/// maps well).
pub const MAX_CALIBRATION_SCENES: usize = 60;

/// Held-out scenes of more leaves are not parsed to calibrate (unless no scene is smaller):
/// parse time grows faster than linearly with leaves, and a few very large scenes would
/// cost more than all the others for a few hundred nodes more.
pub const MAX_CALIBRATION_LEAVES: usize = 250;

/// Calibrates a grammar learned from `scenes` with `options`: each scene (at most
/// [`MAX_CALIBRATION_SCENES`] of them, of at most [`MAX_CALIBRATION_LEAVES`]) is parsed by a grammar learned from the other folds
/// (five, as the null model's threshold is chosen), and the temperatures and maps are
/// fitted on how right its nodes' confidences were. Fails with fewer than two scenes.
pub fn calibrate(scenes: &[&Scene], options: &grammar::LearnOptions, dp: &DpOptions) -> Result<Calibration, GrammarError> {
    if scenes.len() < 2 {
        return Err(GrammarError::TooFewToCalibrate(scenes.len()));
    }
    // The scenes to hold out: the small enough ones, every k-th of them.
    let mut candidates: Vec<usize> = (0..scenes.len()).filter(|&i| scenes[i].leaves.len() <= MAX_CALIBRATION_LEAVES).collect();
    if candidates.len() < 2 {
        candidates = (0..scenes.len()).collect();
    }
    let stride = candidates.len().div_ceil(MAX_CALIBRATION_SCENES);
    let held_out: Vec<usize> = candidates.into_iter().step_by(stride).collect();
    let folds = held_out.len().min(5);
    let judged: Vec<Vec<Judged>> = (0..folds)
        .into_par_iter()
        .map(|fold| -> Result<Vec<Judged>, GrammarError> {
            let out_of_fold: Vec<usize> = held_out.iter().copied().skip(fold).step_by(folds).collect();
            let train: Vec<Scene> = (0..scenes.len()).filter(|i| !out_of_fold.contains(i)).map(|i| scenes[i].clone()).collect();
            let g = grammar::learn(&train, None, options)?;
            let mut out = Vec::new();
            for s in out_of_fold.iter().map(|&i| scenes[i]) {
                let Some(truth) = s.truth.as_ref() else { continue };
                // A held-out scene the fold's grammar cannot parse teaches nothing here.
                if let Ok(p) = parse_with_structure(&g, s, dp) {
                    out.extend(judge(&g, s, truth, &p.tree));
                }
            }
            Ok(out)
        })
        .collect::<Result<_, _>>()?;
    Ok(fit(&judged.into_iter().flatten().collect::<Vec<_>>()))
}

/// How well confidence is calibrated over a collection's parses (`eval`): temperatures
/// cross-fitted over the scenes (fitted on every other scene, applied to the rest, and the
/// other way round), so no node's confidence was fitted on its own scene.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ConfidenceSummary {
    /// Object nodes judged.
    pub objects: usize,
    /// Group nodes judged.
    pub groups: usize,
    /// Share of object nodes that were right.
    pub object_accuracy: f64,
    /// The two halves' object temperatures.
    pub object_temperatures: [f64; 2],
    /// The two halves' group temperatures.
    pub group_temperatures: [f64; 2],
    /// Expected calibration error of object nodes (10 bins), calibrated.
    pub object_ece: Option<f64>,
    /// The same at temperature 1, uncalibrated.
    pub object_ece_uncalibrated: Option<f64>,
    /// The same under the parsing grammars' own calibration (fitted when they were
    /// trained; uncalibrated grammars give the uncalibrated figure).
    pub object_ece_own: Option<f64>,
    /// AUROC of object nodes' confidence for right against wrong.
    pub object_auroc: Option<f64>,
    /// Expected calibration error of group nodes, calibrated.
    pub group_ece: Option<f64>,
    /// AUROC of group nodes' confidence.
    pub group_auroc: Option<f64>,
    /// The object nodes' reliability diagram, calibrated.
    pub object_reliability: Vec<Bin>,
}

/// Bins of the reliability diagrams and calibration errors.
pub const BINS: usize = 10;

/// The calibration of a collection's judged nodes, one list per parsed scene; `None`
/// with fewer than two scenes.
pub fn cross_fitted(per_scene: &[Vec<Judged>]) -> Option<ConfidenceSummary> {
    if per_scene.len() < 2 {
        return None;
    }
    let half = |h: usize| -> Vec<Judged> { per_scene.iter().skip(h).step_by(2).flatten().cloned().collect() };
    let halves = [half(0), half(1)];
    let fits = [fit(&halves[1]), fit(&halves[0])]; // each half's temperatures, from the other
    let mut judged: [Vec<(f64, bool)>; 2] = Default::default();
    let mut raw = Vec::new();
    let mut own = Vec::new();
    for (nodes, c) in halves.iter().zip(&fits) {
        for n in nodes {
            let k = usize::from(n.evidence.role == Role::Group);
            judged[k].push((calibrated(&n.evidence, Some(c)).p, n.right));
            if k == 0 {
                raw.push((n.evidence.confidence(1.0).p, n.right));
                own.push((n.own, n.right));
            }
        }
    }
    let [objects, groups] = judged;
    Some(ConfidenceSummary {
        objects: objects.len(),
        groups: groups.len(),
        object_accuracy: objects.iter().filter(|n| n.1).count() as f64 / objects.len().max(1) as f64,
        object_temperatures: [fits[0].object_temperature, fits[1].object_temperature],
        group_temperatures: [fits[0].group_temperature, fits[1].group_temperature],
        object_ece: expected_calibration_error(&objects, BINS),
        object_ece_uncalibrated: expected_calibration_error(&raw, BINS),
        object_ece_own: expected_calibration_error(&own, BINS),
        object_auroc: auroc(&objects),
        group_ece: expected_calibration_error(&groups, BINS),
        group_auroc: auroc(&groups),
        object_reliability: reliability(&objects, BINS),
    })
}

/// One bin of a reliability diagram.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Bin {
    /// Lower edge of the bin's confidence range.
    pub from: f64,
    /// Upper edge.
    pub to: f64,
    /// Nodes in it.
    pub count: usize,
    /// Their mean confidence.
    pub confidence: f64,
    /// The share of them that were right.
    pub accuracy: f64,
}

/// The reliability diagram of (confidence, right) pairs in `bins` equal-width bins (a
/// confidence of 1 falls in the last).
pub fn reliability(nodes: &[(f64, bool)], bins: usize) -> Vec<Bin> {
    let mut sums = vec![(0usize, 0.0, 0usize); bins];
    for &(p, right) in nodes {
        let b = ((p * bins as f64) as usize).min(bins - 1);
        sums[b].0 += 1;
        sums[b].1 += p;
        sums[b].2 += right as usize;
    }
    sums.iter()
        .enumerate()
        .map(|(b, &(n, p, r))| Bin {
            from: b as f64 / bins as f64,
            to: (b + 1) as f64 / bins as f64,
            count: n,
            confidence: if n > 0 { p / n as f64 } else { 0.0 },
            accuracy: if n > 0 { r as f64 / n as f64 } else { 0.0 },
        })
        .collect()
}

/// Expected calibration error over `bins` equal-width bins: Σ_b (n_b / N) |accuracy_b −
/// confidence_b|. `None` without nodes.
pub fn expected_calibration_error(nodes: &[(f64, bool)], bins: usize) -> Option<f64> {
    (!nodes.is_empty()).then(|| {
        reliability(nodes, bins).iter().map(|b| b.count as f64 * (b.accuracy - b.confidence).abs()).sum::<f64>()
            / nodes.len() as f64
    })
}

/// The area under the ROC curve of confidence for telling right nodes from wrong ones: the
/// probability that a right node is more confident than a wrong one (ties count half).
/// `None` unless there are both.
pub fn auroc(nodes: &[(f64, bool)]) -> Option<f64> {
    let mut sorted: Vec<(f64, bool)> = nodes.to_vec();
    sorted.sort_by(|a, b| a.0.total_cmp(&b.0));
    let (pos, neg) = (sorted.iter().filter(|n| n.1).count(), sorted.iter().filter(|n| !n.1).count());
    if pos == 0 || neg == 0 {
        return None;
    }
    // Mann-Whitney U over the ranks, ties at their mean rank.
    let mut rank_sum = 0.0;
    let mut i = 0;
    while i < sorted.len() {
        let j = sorted[i..].iter().position(|n| n.0 != sorted[i].0).map_or(sorted.len(), |k| i + k);
        let mean_rank = (i + j + 1) as f64 / 2.0; // ranks i+1..=j
        rank_sum += mean_rank * sorted[i..j].iter().filter(|n| n.1).count() as f64;
        i = j;
    }
    Some((rank_sum - (pos * (pos + 1)) as f64 / 2.0) / (pos * neg) as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn calibration_error_is_the_weighted_gap_between_confidence_and_accuracy() {
        // Bin [0.9, 1]: 0.95, 0.95 both right → gap 0.05. Bin [0.5, 0.6): 0.5, 0.5, one right → 0.
        let nodes = [(0.95, true), (0.95, true), (0.5, true), (0.5, false)];
        assert!((expected_calibration_error(&nodes, 10).unwrap() - 0.5 * 0.05).abs() < 1e-12);
        assert_eq!(expected_calibration_error(&[], 10), None);
        let bins = reliability(&nodes, 10);
        assert_eq!(bins.len(), 10);
        assert_eq!((bins[5].count, bins[9].count), (2, 2));
        assert_eq!(reliability(&[(1.0, true)], 10)[9].count, 1);
    }

    #[test]
    fn auroc_counts_right_nodes_ranked_above_wrong_ones() {
        assert_eq!(auroc(&[(0.9, true), (0.8, true), (0.2, false)]), Some(1.0));
        assert_eq!(auroc(&[(0.1, true), (0.8, false)]), Some(0.0));
        // One right node tied with the wrong one, one above: (1 + 0.5) / 2.
        assert_eq!(auroc(&[(0.5, true), (0.5, false), (0.9, true)]), Some(0.75));
        assert_eq!(auroc(&[(0.5, true)]), None);
    }
}
