//! The null model behind the honest `unknown` (real-scenes issue, item 2): one broad
//! shape density over every training object, a mixture over the clutter annotated
//! `unknown` (when there is some), and the threshold on the log-likelihood
//! ratio between an object's label and it, chosen on held-out training scenes so that a
//! known share of in-vocabulary area is wrongly left unknown (`LearnOptions::unknown_false_rate`).
//! Objects annotated `unknown` are outside the vocabulary: they join the null model, never
//! the grammar.

use crate::density::{DiagGaussian, DiagMixture};
use crate::descriptor::SHAPE_DIMS;
use crate::scene::{Content, Node};

use super::model::{LabelId, NullModel};
use super::scale::{scaled, Pivot, AUTHOR_SCALES};
use super::UNKNOWN;

/// One training object: its label (`None` for an object annotated `unknown`), its shape
/// descriptor and its surface area.
#[derive(Debug, Clone)]
pub struct Observed {
    /// The object's label, `None` when annotated `unknown`.
    pub label: Option<LabelId>,
    /// Its shape descriptor.
    pub descriptor: [f64; SHAPE_DIMS],
    /// Its surface area, m².
    pub area: f64,
}

/// The annotation without its `unknown` nodes (and the groups they leave empty), and the
/// leaf sets of the objects annotated `unknown`. `None` when nothing else is left.
pub fn strip_unknown(n: &Node) -> (Option<Node>, Vec<Vec<usize>>) {
    let mut unknown = Vec::new();
    let kept = strip(n, &mut unknown);
    (kept, unknown)
}

/// The annotation with each node annotated `unknown` (an object, or a group of them) made
/// one object of its leaves: what the grammar's own `unknown` label learns from.
pub fn unknown_as_objects(n: &Node) -> Node {
    match &n.content {
        _ if n.label == UNKNOWN => Node { label: UNKNOWN.to_owned(), content: Content::Leaves(n.leaf_indices()) },
        Content::Leaves(_) => n.clone(),
        Content::Children(children) => {
            Node { label: n.label.clone(), content: Content::Children(children.iter().map(unknown_as_objects).collect()) }
        }
    }
}

fn strip(n: &Node, unknown: &mut Vec<Vec<usize>>) -> Option<Node> {
    if n.label == UNKNOWN {
        unknown.push(n.leaf_indices());
        return None;
    }
    match &n.content {
        Content::Leaves(_) => Some(n.clone()),
        Content::Children(children) => {
            let kept: Vec<Node> = children.iter().filter_map(|c| strip(c, unknown)).collect();
            (!kept.is_empty()).then(|| Node { label: n.label.clone(), content: Content::Children(kept) })
        }
    }
}

/// Objects annotated `unknown` per component of the clutter mixture, at most so many
/// components, and at least so many objects for a clutter mixture at all: fewer are too
/// few to say what clutter looks like.
const CLUTTER_PER_COMPONENT: usize = 12;
const CLUTTER_MAX_COMPONENTS: usize = 6;
const CLUTTER_MIN_OBJECTS: usize = 5;

/// The best log-likelihood of the shape under any of the `labels`, at any author scale:
/// a dresser scaled 1.5× by its author is still a dresser, not an unknown object.
pub fn best_log_likelihood<'a>(labels: impl IntoIterator<Item = &'a DiagGaussian>, descriptor: &[f64; SHAPE_DIMS]) -> f64 {
    let at_scales = AUTHOR_SCALES.map(|k| scaled(descriptor, 1.0 / k, Pivot::Base));
    labels.into_iter().flat_map(|l| at_scales.iter().map(move |x| l.log_pdf(x))).fold(f64::NEG_INFINITY, f64::max)
}

/// The log-likelihood ratio of the best of the `labels`, at the best author scale, against
/// the null model: how much better the grammar explains the shape than "some object" or
/// clutter does. The best label, not the one a parse gave: context may rightly pick a
/// label that fits the shape less well, and that does not make the object unknown.
pub fn log_ratio<'a>(
    labels: impl IntoIterator<Item = &'a DiagGaussian>,
    null: &NullModel,
    descriptor: &[f64; SHAPE_DIMS],
) -> f64 {
    best_log_likelihood(labels, descriptor) - null.log_pdf(descriptor)
}

/// Learns the null model from the objects of each training scene: the density from all of
/// them, the threshold by cross-validation over scenes (five folds, or in-sample with one
/// scene): each held-out in-vocabulary object is scored under label densities and a null
/// density fitted on the other folds, and τ is the area-weighted `false_rate` quantile of
/// those ratios, never below 0: a shape the null model explains better than every label
/// is unknown whatever a few held-out outliers would buy (three bathtubs of a kind that
/// one fold alone holds, 0.6 % of the area, put a bathroom's quantile at −55 nats).
/// `None` without any held-out in-vocabulary object to choose τ on.
pub fn learn_null(per_scene: &[Vec<Observed>], n_labels: usize, floor: &[f64], false_rate: f64) -> Option<NullModel> {
    let all: Vec<&Observed> = per_scene.iter().flatten().collect();
    if all.is_empty() {
        return None;
    }
    let full = densities(&all, floor);
    let folds = per_scene.len().min(5);
    let mut ratios: Vec<(f64, f64)> = Vec::new();
    for fold in 0..folds {
        let held_out = |s: usize| folds > 1 && s % folds == fold;
        let train: Vec<&Observed> =
            per_scene.iter().enumerate().filter(|(s, _)| !held_out(*s)).flat_map(|(_, o)| o.iter()).collect();
        let null = densities(&train, floor);
        let by_label: Vec<Option<DiagGaussian>> = (0..n_labels)
            .map(|l| {
                let o: Vec<&Observed> = train.iter().copied().filter(|o| o.label == Some(l)).collect();
                (!o.is_empty()).then(|| fit(&o, floor))
            })
            .collect();
        let tested = per_scene.iter().enumerate().filter(|(s, _)| folds == 1 || held_out(*s)).flat_map(|(_, o)| o.iter());
        for o in tested {
            // A label the other folds never saw cannot be parsed right anyway.
            if o.label.is_some_and(|l| by_label[l].is_some()) {
                ratios.push((log_ratio(by_label.iter().flatten(), &null, &o.descriptor), o.area));
            }
        }
    }
    let (quantile, share) = area_quantile(ratios.clone(), false_rate);
    let (threshold, held_out_false_unknown) =
        if quantile < 0.0 { (0.0, area_share_below(&ratios, 0.0)) } else { (quantile, share) };
    threshold.is_finite().then_some(NullModel { threshold, held_out_false_unknown, ..full })
}

/// The share of the area of `values` (value, area) strictly below `threshold`.
fn area_share_below(values: &[(f64, f64)], threshold: f64) -> f64 {
    let total: f64 = values.iter().map(|v| v.1).sum();
    let below: f64 = values.iter().filter(|v| v.0 < threshold).map(|v| v.1).sum();
    if total > 0.0 {
        below / total
    } else {
        0.0
    }
}

/// The null model's densities over these objects (its threshold left at 0).
fn densities(objects: &[&Observed], floor: &[f64]) -> NullModel {
    let clutter: Vec<Vec<f64>> = objects.iter().filter(|o| o.label.is_none()).map(|o| o.descriptor.to_vec()).collect();
    let clutter = if clutter.len() >= CLUTTER_MIN_OBJECTS {
        DiagMixture::fit(&clutter, floor, (clutter.len() / CLUTTER_PER_COMPONENT).clamp(1, CLUTTER_MAX_COMPONENTS))
    } else {
        DiagMixture::default()
    };
    NullModel { geometry: fit(objects, floor), clutter, threshold: 0.0, held_out_false_unknown: 0.0 }
}

fn fit(objects: &[&Observed], floor: &[f64]) -> DiagGaussian {
    let o: Vec<Vec<f64>> = objects.iter().map(|o| o.descriptor.to_vec()).collect();
    DiagGaussian::fit(&o, floor)
}

/// The largest τ among the values such that the area of values strictly below it is at
/// most `share` of the total, with the share actually below it; −∞ (nothing unknown)
/// without values.
pub fn area_quantile(mut values: Vec<(f64, f64)>, share: f64) -> (f64, f64) {
    values.retain(|(v, a)| v.is_finite() && *a > 0.0);
    if values.is_empty() {
        return (f64::NEG_INFINITY, 0.0);
    }
    values.sort_by(|a, b| a.0.total_cmp(&b.0));
    let total: f64 = values.iter().map(|v| v.1).sum();
    let mut below = 0.0;
    for (i, &(v, a)) in values.iter().enumerate() {
        if below + a > share * total {
            // Values tied with v are not below it either.
            let strictly: f64 = values[..i].iter().filter(|w| w.0 < v).map(|w| w.1).sum();
            return (v, strictly / total);
        }
        below += a;
    }
    (f64::INFINITY, 1.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn obj(label: &str, leaves: &[usize]) -> Node {
        Node { label: label.into(), content: Content::Leaves(leaves.to_vec()) }
    }

    fn group(label: &str, children: Vec<Node>) -> Node {
        Node { label: label.into(), content: Content::Children(children) }
    }

    #[test]
    fn unknown_objects_and_the_groups_they_empty_are_stripped() {
        let truth = group(
            "room",
            vec![
                group("bedside", vec![obj("nightstand", &[0]), obj(UNKNOWN, &[1, 2])]),
                group("shelf", vec![obj(UNKNOWN, &[3])]),
                obj("plant", &[4]),
            ],
        );
        let (kept, unknown) = strip_unknown(&truth);
        assert_eq!(kept, Some(group("room", vec![group("bedside", vec![obj("nightstand", &[0])]), obj("plant", &[4])])));
        assert_eq!(unknown, vec![vec![1, 2], vec![3]]);
        let (kept, unknown) = strip_unknown(&group("room", vec![obj(UNKNOWN, &[0])]));
        assert_eq!((kept, unknown), (None, vec![vec![0]]));
    }

    #[test]
    fn a_node_annotated_unknown_is_one_object_of_its_meshes() {
        let truth = group(
            "room",
            vec![
                group("bedside", vec![obj("nightstand", &[0]), obj(UNKNOWN, &[1, 2])]),
                group(UNKNOWN, vec![obj("vase", &[3]), obj("bowl", &[5])]),
                obj("plant", &[4]),
            ],
        );
        let expected = group(
            "room",
            vec![
                group("bedside", vec![obj("nightstand", &[0]), obj(UNKNOWN, &[1, 2])]),
                obj(UNKNOWN, &[3, 5]),
                obj("plant", &[4]),
            ],
        );
        assert_eq!(unknown_as_objects(&truth), expected);
    }

    #[test]
    fn a_label_explains_its_shape_at_any_author_scale() {
        let mut d = [0.0; SHAPE_DIMS];
        d[..12].copy_from_slice(&[0.5, 1.5, 1.0, 2.0, 1.0, 0.5, 0.5, 1.0, 1.0, 0.25, 0.04, 0.09]);
        d[12..].copy_from_slice(&[0.16, 0.36, 2.25, 0.3, 0.7, 0.1, 0.2, 0.3, 0.4]);
        // A label fitted at scale 1 explains the shape scaled 1.4× by its author as well
        // as the original, and a shape 3× no better than at the largest author scale.
        let floor = vec![0.01; SHAPE_DIMS];
        let label = DiagGaussian::fit(&[d.to_vec()], &floor);
        assert!((best_log_likelihood([&label], &scaled(&d, 1.4, Pivot::Base)) - label.log_pdf(&d)).abs() < 1e-9);
        assert!(best_log_likelihood([&label], &scaled(&d, 3.0, Pivot::Base)) < label.log_pdf(&d) - 100.0);
    }

    #[test]
    fn the_area_quantile_leaves_at_most_the_share_below_it() {
        // values 1..=10, areas 1 each: 20 % may lie strictly below τ, so τ = 3 (1 and 2 below)
        let v: Vec<(f64, f64)> = (1..=10).map(|i| (i as f64, 1.0)).collect();
        assert_eq!(area_quantile(v.clone(), 0.2), (3.0, 0.2));
        // a share smaller than the smallest object: nothing below τ = the smallest value
        assert_eq!(area_quantile(v.clone(), 0.05), (1.0, 0.0));
        // area weights: value 1 holds 90 % of the area, so 5 % leaves nothing below
        let w = vec![(1.0, 9.0), (2.0, 0.5), (3.0, 0.5)];
        assert_eq!(area_quantile(w, 0.05), (1.0, 0.0));
        assert_eq!(area_quantile(Vec::new(), 0.05), (f64::NEG_INFINITY, 0.0));
    }

    #[test]
    fn heavy_outliers_do_not_push_the_threshold_below_zero() {
        // The scenes of the test below, and in one of them a large object of label 0 shaped
        // like neither label: held out, its ratio is far below 0, and it alone is more than
        // the false rate's share of the area.
        let floor = vec![0.01; SHAPE_DIMS];
        let mut per_scene = two_label_scenes();
        per_scene[3].push(Observed { label: Some(0), descriptor: [2.0; SHAPE_DIMS], area: 8.0 });
        let null = learn_null(&per_scene, 2, &floor, 0.05).expect("objects");
        assert_eq!(null.threshold, 0.0);
        // 8 of 48 area units are below 0: the outlier, and nothing else.
        assert!((null.held_out_false_unknown - 8.0 / 48.0).abs() < 1e-12, "{}", null.held_out_false_unknown);
        assert_eq!(area_share_below(&[(-1.0, 1.0), (0.0, 2.0), (3.0, 1.0)], 0.0), 0.25);
        assert_eq!(area_share_below(&[], 0.0), 0.0);
    }

    /// Ten scenes of two labels whose descriptors vary a little around 1.0 and 3.0.
    fn two_label_scenes() -> Vec<Vec<Observed>> {
        (0..10)
            .map(|s| {
                (0..4)
                    .map(|i| Observed {
                        label: Some(if i % 2 == 0 { 0 } else { 1 }),
                        descriptor: std::array::from_fn(|d| {
                            (if i % 2 == 0 { 1.0 } else { 3.0 }) + 0.05 * ((s * 7 + i * 3 + d) % 5) as f64
                        }),
                        area: 1.0,
                    })
                    .collect()
            })
            .collect()
    }

    #[test]
    fn the_threshold_is_a_held_out_quantile_and_an_outlier_shape_falls_below_it() {
        // Ten scenes of two labels whose descriptors vary a little around 1.0 and 3.0; the
        // null model is fitted on both, so the ratio of a typical object is high and that
        // of a shape between them (2.0) far below the threshold.
        let floor = vec![0.01; SHAPE_DIMS];
        let per_scene = two_label_scenes();
        let null = learn_null(&per_scene, 2, &floor, 0.05).expect("objects");
        assert!(null.held_out_false_unknown <= 0.05, "{}", null.held_out_false_unknown);
        let label0 = fit(&per_scene.iter().flatten().filter(|o| o.label == Some(0)).collect::<Vec<_>>(), &floor);
        let typical = [1.1; SHAPE_DIMS];
        let odd = [2.0; SHAPE_DIMS];
        let label1 = fit(&per_scene.iter().flatten().filter(|o| o.label == Some(1)).collect::<Vec<_>>(), &floor);
        assert!(log_ratio([&label0, &label1], &null, &typical) >= null.threshold);
        assert!(log_ratio([&label0, &label1], &null, &odd) < null.threshold);
        // The best label counts: typical of label 0, the ratio is label 0's.
        let ratio0 = label0.log_pdf(&typical) - null.geometry.log_pdf(&typical);
        assert_eq!(log_ratio([&label0, &label1], &null, &typical), ratio0);
    }
}
