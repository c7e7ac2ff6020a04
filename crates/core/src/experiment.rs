//! Evaluation protocols of the paper's Sec. 6: leave-one-out and train/test splits, with a
//! training fraction, term ablations and the three methods side by side.

use std::collections::BTreeMap;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use rand::seq::SliceRandom;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::Serialize;

use crate::baseline;
use crate::calibrate::{ConfidenceSummary, Judged};
use crate::eval::{self, Score};
use crate::grammar::{self, Grammar, GrammarError, LearnOptions, TermMask};
use crate::job::Method;
use crate::parse::select;
use crate::parse::unknown::selection_energy;
use crate::parse::{labeled_tree, mark_unknown, DpOptions};
use crate::scene::Scene;

/// How scenes are split into training and test sets.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Protocol {
    /// Each scene is parsed with a grammar trained on all the others.
    LeaveOneOut,
    /// The first `1 − test_share` of a seeded shuffle trains, the rest is parsed.
    Split {
        /// Share of scenes parsed.
        test_share: f64,
    },
    /// k-fold cross-validation: a seeded shuffle dealt into `folds` folds; each scene is
    /// parsed once, with a grammar trained on the other folds.
    KFold {
        /// Number of folds (at least 2).
        folds: usize,
    },
}

/// Settings of one experiment.
#[derive(Debug, Clone)]
pub struct Experiment {
    /// Protocol.
    pub protocol: Protocol,
    /// Methods compared.
    pub methods: Vec<Method>,
    /// Share of the available training scenes actually used (Sec. 6.4, Figure 11).
    pub train_fraction: f64,
    /// Energy terms in use (Figure 12).
    pub terms: TermMask,
    /// Learning constants.
    pub learn: LearnOptions,
    /// DP settings.
    pub dp: DpOptions,
    /// Seed of splits and training subsets.
    pub seed: u64,
    /// Label mapping applied to parse and truth before scoring (Sec. 6.3: a coarser
    /// vocabulary); labels it does not name are kept.
    pub label_map: BTreeMap<String, String>,
    /// Object labels treated as outside the vocabulary, to measure `unknown` on real
    /// data: their objects are removed from the training scenes (neither the grammar nor
    /// its null model sees them) and annotated `unknown` in the test scenes.
    pub out_of_vocabulary: Vec<String>,
    /// What the parse is given of the test scenes' prim hierarchy.
    pub input_hierarchy: InputHierarchy,
}

/// What a parse in an evaluation is given of a test scene's prim hierarchy (its leaf ids).
/// An annotated stage's hierarchy is its truth, so by default none is given.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum InputHierarchy {
    /// None: a flattened soup.
    #[default]
    Ignore,
    /// The stage's own: on an annotated stage, one Xform per object and group, the best a
    /// DCC export can hold.
    Use,
    /// A meaningless one: the meshes in random groups of 2-6, gathered into outer groups of
    /// 2-4 groups, seeded by the experiment's seed and the scene id. Leaf ids seed the
    /// point sampling, so the samples are drawn anew too.
    Shuffled,
}

/// `scene` with its leaf ids replaced by paths in a random hierarchy ([`InputHierarchy::Shuffled`]).
pub fn shuffled_hierarchy(scene: &Scene, seed: u64) -> Scene {
    use rand::Rng;
    let mut rng = ChaCha8Rng::seed_from_u64(crate::descriptor::samples::stable_hash(seed, &scene.id));
    let mut order: Vec<usize> = (0..scene.leaves.len()).collect();
    order.shuffle(&mut rng);
    let mut out = scene.clone();
    let (mut at, mut group, mut outer, mut left) = (0, 0, 0, 0);
    while at < order.len() {
        if left == 0 {
            outer += 1;
            left = rng.random_range(2..=4);
        }
        let size = rng.random_range(2..=6).min(order.len() - at);
        for (k, &leaf) in order[at..at + size].iter().enumerate() {
            out.leaves[leaf].id = format!("/shuffled/s{outer}/g{group}/m{k}");
        }
        at += size;
        group += 1;
        left -= 1;
    }
    out
}

/// One method's results over a dataset.
#[derive(Debug, Clone, Default, Serialize)]
pub struct MethodResult {
    /// The method's name.
    pub method: String,
    /// Pooled scores.
    pub score: Score,
    /// Per parsed scene: share of true internal nodes not proposed.
    pub missing_true_internal: Vec<f64>,
    /// Per parsed scene whose truth the grammar can score: (parse energy, truth energy).
    pub energies: Vec<(f64, f64)>,
    /// Per parsed scene: (leaves, parse seconds).
    pub timings: Vec<(usize, f64)>,
    /// Scenes that failed, with the reason.
    pub failures: Vec<(String, String)>,
    /// One record per parsed scene, in input order.
    pub per_scene: Vec<SceneRecord>,
    /// With given grammars ([`run_given`]): per parsed scene, (true scene type, the type
    /// of the grammar of lowest energy).
    pub scene_types: Vec<(String, String)>,
    /// With learned grammars: per object label of the test truth (as scored), the most
    /// training scenes holding it that any test scene holding it was parsed with. A label
    /// at F1 0 with a count of 2 or more vanished although it was taught.
    pub trained_on: BTreeMap<String, usize>,
    /// Per parsed scene, its object and group nodes with their confidence evidence, judged
    /// against the truth (hierarchical and flat methods).
    #[serde(skip)]
    pub judged: Vec<Vec<Judged>>,
}

impl MethodResult {
    /// Appends `tag` to every scene name it records (a seed's results, pooled with others').
    pub fn tag_scenes(&mut self, tag: &str) {
        self.per_scene.iter_mut().for_each(|r| r.scene.push_str(tag));
        self.failures.iter_mut().for_each(|(scene, _)| scene.push_str(tag));
    }

    /// Pools another run of the same method into this one: its scores added, its scenes
    /// appended, as if they were more scenes.
    pub fn pool(&mut self, other: MethodResult) {
        debug_assert_eq!(self.method, other.method);
        self.score.add(&other.score);
        self.missing_true_internal.extend(other.missing_true_internal);
        self.energies.extend(other.energies);
        self.timings.extend(other.timings);
        self.failures.extend(other.failures);
        self.per_scene.extend(other.per_scene);
        self.scene_types.extend(other.scene_types);
        for (label, n) in other.trained_on {
            let count = self.trained_on.entry(label).or_default();
            *count = (*count).max(n);
        }
        self.judged.extend(other.judged);
    }
}

/// What one method gave on one scene.
#[derive(Debug, Clone, Serialize)]
pub struct SceneRecord {
    /// Scene id.
    pub scene: String,
    /// Input leaves.
    pub leaves: usize,
    /// Energy of the parse.
    pub energy: f64,
    /// Energy of the truth under the same grammar, when it can score it.
    pub truth_energy: Option<f64>,
    /// Area-weighted object F1 of this scene.
    pub object_f1: f64,
    /// Parse seconds.
    pub secs: f64,
}

/// A summary line of a method's results, the figures of the paper's plots.
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    /// Method.
    pub method: String,
    /// Area-weighted F1 of object labels at the leaves (Figure 7).
    pub object_f1: f64,
    /// Area-weighted F1 over all labels, groups included (Figure 6).
    pub hierarchy_f1: f64,
    /// Mean F1 over the look-alike (⚠) labels.
    pub lookalike_f1: Option<f64>,
    /// Unweighted mean F1 over object labels.
    pub mean_object_f1: Option<f64>,
    /// Instance-level F1 of objects.
    pub object_instance_f1: f64,
    /// Instance-level F1 of groups.
    pub group_instance_f1: f64,
    /// Mean share of true internal nodes not proposed (Figure 13).
    pub missing_true_internal: Option<f64>,
    /// Share of scenes whose parse energy is at most the truth's.
    pub parse_at_most_truth: Option<f64>,
    /// Share of out-of-vocabulary area (truth `unknown`) left unknown.
    pub unknown_recall: Option<f64>,
    /// Share of the area left unknown that is out of vocabulary.
    pub unknown_precision: Option<f64>,
    /// In-vocabulary area wrongly left unknown, as a share of the furniture area.
    pub false_unknown: Option<f64>,
    /// Mean parse seconds.
    pub mean_parse_secs: f64,
    /// With given grammars: share of scenes whose lowest-energy grammar is of their type.
    pub scene_type_accuracy: Option<f64>,
    /// Scenes scored.
    pub scenes: usize,
    /// Scenes that failed.
    pub failures: usize,
    /// How well confidence is calibrated (hierarchical and flat methods).
    pub confidence: Option<ConfidenceSummary>,
}

impl MethodResult {
    /// The summary figures, with look-alikes of `scene_type`.
    pub fn summary(&self, scene_type: &str) -> Summary {
        let mean = |v: &[f64]| (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64);
        let below: Vec<f64> =
            self.energies.iter().map(|(p, t)| if *p <= *t + 1e-9 * t.abs().max(1.0) { 1.0 } else { 0.0 }).collect();
        Summary {
            method: self.method.clone(),
            object_f1: Score::weighted_f1(&self.score.objects),
            hierarchy_f1: Score::weighted_f1(&self.score.all),
            lookalike_f1: Score::mean_f1(&self.score.objects, Some(eval::lookalikes(scene_type))),
            mean_object_f1: Score::mean_f1(&self.score.objects, None),
            object_instance_f1: self.score.object_instances.prf().2,
            group_instance_f1: self.score.group_instances.prf().2,
            missing_true_internal: mean(&self.missing_true_internal),
            parse_at_most_truth: mean(&below),
            unknown_recall: self.score.unknown.oov_recall(),
            unknown_precision: self.score.unknown.precision(),
            false_unknown: self.score.unknown.false_unknown(),
            mean_parse_secs: mean(&self.timings.iter().map(|t| t.1).collect::<Vec<_>>()).unwrap_or(0.0),
            scene_type_accuracy: mean(
                &self.scene_types.iter().map(|(t, chosen)| if t == chosen { 1.0 } else { 0.0 }).collect::<Vec<_>>(),
            ),
            scenes: self.score.scenes,
            failures: self.failures.len(),
            confidence: crate::calibrate::cross_fitted(&self.judged),
        }
    }
}

/// What one method gave on one test scene.
struct MethodOutcome {
    /// The scene type of the grammar that parsed it.
    scene_type: String,
    score: Score,
    missing_true_internal: Option<f64>,
    /// Energy of the parse.
    energy: f64,
    /// The energy grammars compete by (`unknown::selection_energy`).
    selection_energy: f64,
    /// (parse energy, truth energy), when the grammar can score the truth.
    energies: Option<(f64, f64)>,
    secs: f64,
    judged: Option<Vec<Judged>>,
}

/// What one test scene gave for each method.
struct SceneOutcome {
    per_method: Vec<Result<MethodOutcome, String>>,
}

fn learn_for(e: &Experiment, train: &[&Scene], flat: bool) -> Result<Grammar, GrammarError> {
    let (options, terms) = (&e.learn, e.terms);
    let scenes: Vec<Scene> = train
        .iter()
        .map(|s| without_labels(s, &e.out_of_vocabulary))
        .map(|s| if flat { baseline::flatten_scene(&s) } else { s })
        .collect();
    let mut g = grammar::learn(&scenes, None, options)?;
    g.terms = terms;
    Ok(g)
}

/// The hierarchical grammar, and the flat one when the flat method is compared.
type Grammars = (Result<Grammar, GrammarError>, Option<Result<Grammar, GrammarError>>);

fn learn_grammars(e: &Experiment, train: &[&Scene]) -> Grammars {
    let hier = learn_for(e, train, false);
    let flat = e.methods.contains(&Method::Flat).then(|| learn_for(e, train, true));
    (hier, flat)
}

/// The scene without the leaves of objects labeled with any of `labels`.
fn without_labels(scene: &Scene, labels: &[String]) -> Scene {
    let Some(truth) = scene.truth.as_ref().filter(|_| !labels.is_empty()) else { return scene.clone() };
    let mut dropped = vec![false; scene.leaves.len()];
    truth.walk(0, &mut |n, _| {
        if labels.contains(&n.label) {
            for l in n.leaf_indices() {
                if let Some(d) = dropped.get_mut(l) {
                    *d = true;
                }
            }
        }
    });
    let kept: Vec<usize> = (0..scene.leaves.len()).filter(|&l| !dropped[l]).collect();
    scene.subset(&kept)
}

/// The label map of scoring, with the out-of-vocabulary labels mapped to `unknown`.
fn scoring_map(e: &Experiment) -> BTreeMap<String, String> {
    let mut map = e.label_map.clone();
    map.extend(e.out_of_vocabulary.iter().map(|l| (l.clone(), grammar::UNKNOWN.to_owned())));
    map
}

fn run_scene(e: &Experiment, (hier, flat): &Grammars, test: &Scene) -> SceneOutcome {
    let shuffled;
    let test = if e.input_hierarchy == InputHierarchy::Shuffled {
        shuffled = shuffled_hierarchy(test, e.seed);
        &shuffled
    } else {
        test
    };
    let dp = DpOptions { input_hierarchy: e.input_hierarchy != InputHierarchy::Ignore, ..e.dp };
    let truth = test.truth.as_ref().expect("evaluation scenes are annotated");
    let per_method = e
        .methods
        .iter()
        .map(|&m| {
            let g = match m {
                Method::Flat => flat.as_ref().expect("learned when asked for"),
                _ => hier,
            };
            let g = g.as_ref().map_err(|err| err.to_string())?;
            let started = Instant::now();
            let mut parse = m.parse(g, test, &dp).map_err(|err| err.to_string())?;
            mark_unknown(g, test, &mut parse, dp.unknown);
            let secs = started.elapsed().as_secs_f64();
            let predicted = labeled_tree(g, &parse);
            let true_tree = if m == Method::Flat { baseline::flatten(truth) } else { truth.clone() };
            let map = scoring_map(e);
            let score = eval::score(test, &eval::map_labels(truth, &map), &eval::map_labels(&predicted, &map));
            let energies = (m != Method::ShapeOnly)
                .then(|| g.parse_node(&true_tree).ok())
                .flatten()
                .filter(|t| g.validate(t, test.leaves.len()).is_ok())
                .map(|t| (parse.energy.total(), crate::parse::score(g, test, t).energy.total()));
            Ok(MethodOutcome {
                scene_type: g.name(g.axiom).to_owned(),
                score,
                missing_true_internal: parse.stats.missing_true_internal,
                energy: parse.energy.total(),
                selection_energy: selection_energy(g, test, &parse),
                energies,
                secs,
                judged: matches!(m, Method::Hierarchical | Method::Flat)
                    .then(|| crate::calibrate::judge(g, test, &eval::map_labels(&true_tree, &map), &parse.tree)),
            })
        })
        .collect();
    SceneOutcome { per_method }
}

/// Which scenes are parsed, each with the scenes its grammar is learned from.
fn assignments(n: usize, protocol: Protocol, rng: &mut ChaCha8Rng) -> Vec<(usize, Vec<usize>)> {
    match protocol {
        Protocol::LeaveOneOut => (0..n).map(|i| (i, (0..n).filter(|&j| j != i).collect())).collect(),
        Protocol::Split { test_share } => {
            let mut order: Vec<usize> = (0..n).collect();
            order.shuffle(rng);
            let n_test = ((n as f64 * test_share).round() as usize).clamp(1, n.saturating_sub(1).max(1));
            let (test, train) = order.split_at(n_test);
            test.iter().map(|&i| (i, train.to_vec())).collect()
        }
        Protocol::KFold { folds } => {
            let mut order: Vec<usize> = (0..n).collect();
            order.shuffle(rng);
            let folds = folds.clamp(2, n.max(2));
            let fold_of: Vec<usize> = {
                let mut f = vec![0; n];
                for (position, &i) in order.iter().enumerate() {
                    f[i] = position % folds;
                }
                f
            };
            (0..n).map(|i| (i, (0..n).filter(|&j| fold_of[j] != fold_of[i]).collect())).collect()
        }
    }
}

/// Runs an experiment over annotated scenes; `progress(done, total)` is called as scenes finish.
pub fn run(scenes: &[Scene], e: &Experiment, progress: &(dyn Fn(usize, usize) + Sync)) -> Vec<MethodResult> {
    let mut rng = ChaCha8Rng::seed_from_u64(e.seed);
    let tests = assignments(scenes.len(), e.protocol, &mut rng);
    // Training subsets drawn up front, so results do not depend on thread scheduling.
    let tests: Vec<(usize, Vec<usize>)> = tests
        .into_iter()
        .map(|(i, mut train)| {
            train.shuffle(&mut rng);
            let keep = ((train.len() as f64 * e.train_fraction).round() as usize).clamp(1, train.len().max(1));
            train.truncate(keep);
            train.sort_unstable();
            (i, train)
        })
        .collect();
    let done = AtomicUsize::new(0);
    let outcomes: Vec<(usize, SceneOutcome)> = tests
        .par_iter()
        .map(|(i, train)| {
            let train: Vec<&Scene> = train.iter().map(|&j| &scenes[j]).collect();
            let outcome = run_scene(e, &learn_grammars(e, &train), &scenes[*i]);
            progress(done.fetch_add(1, Ordering::Relaxed) + 1, tests.len());
            (*i, outcome)
        })
        .collect();
    let mut results = collect(e, scenes, outcomes);
    let tests: Vec<(usize, Vec<&Scene>)> =
        tests.iter().map(|(i, train)| (*i, train.iter().map(|&j| &scenes[j]).collect())).collect();
    set_trained_on(&mut results, e, scenes, &tests);
    results
}

/// Fills [`MethodResult::trained_on`] from the test scenes and their training sets.
fn set_trained_on(results: &mut [MethodResult], e: &Experiment, scenes: &[Scene], tests: &[(usize, Vec<&Scene>)]) {
    let map = scoring_map(e);
    let labels = |s: &Scene| s.truth.as_ref().map(|t| eval::object_labels(&eval::map_labels(t, &map))).unwrap_or_default();
    let mut trained_on: BTreeMap<String, usize> = BTreeMap::new();
    for (i, train) in tests {
        let taught: Vec<_> = train.iter().map(|s| labels(s)).collect();
        for label in labels(&scenes[*i]) {
            let n = taught.iter().filter(|t| t.contains(&label)).count();
            let best = trained_on.entry(label).or_default();
            *best = (*best).max(n);
        }
    }
    for r in results {
        r.trained_on = trained_on.clone();
    }
}

/// Cross-dataset transfer (Sec. 6.3): grammars learned once from `train` (a
/// `train_fraction` of it), every scene of `test` parsed with them.
pub fn run_cross(train: &[Scene], test: &[Scene], e: &Experiment, progress: &(dyn Fn(usize, usize) + Sync)) -> Vec<MethodResult> {
    let mut order: Vec<&Scene> = train.iter().collect();
    order.shuffle(&mut ChaCha8Rng::seed_from_u64(e.seed));
    order.truncate(((train.len() as f64 * e.train_fraction).round() as usize).clamp(1, train.len().max(1)));
    let grammars = learn_grammars(e, &order);
    let done = AtomicUsize::new(0);
    let outcomes: Vec<(usize, SceneOutcome)> = (0..test.len())
        .into_par_iter()
        .map(|i| {
            let outcome = run_scene(e, &grammars, &test[i]);
            progress(done.fetch_add(1, Ordering::Relaxed) + 1, test.len());
            (i, outcome)
        })
        .collect();
    let mut results = collect(e, test, outcomes);
    let tests: Vec<(usize, Vec<&Scene>)> = (0..test.len()).map(|i| (i, order.clone())).collect();
    set_trained_on(&mut results, e, test, &tests);
    results
}

/// Every scene parsed with given grammars (a grammar file, or the embedded defaults),
/// without training: per method, the grammar of lowest energy parses it, as `parse`
/// chooses its scene type.
pub fn run_given(
    scenes: &[Scene],
    grammars: &[Grammar],
    e: &Experiment,
    shortlist: select::Shortlist,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Vec<MethodResult> {
    let grammars: Vec<Grammars> = grammars
        .iter()
        .map(|g| {
            let mut g = g.clone();
            g.terms = e.terms;
            (Ok(g), None)
        })
        .collect();
    let given: Vec<&Grammar> = grammars.iter().filter_map(|(g, _)| g.as_ref().ok()).collect();
    let done = AtomicUsize::new(0);
    let outcomes: Vec<(usize, SceneOutcome)> = (0..scenes.len())
        .into_par_iter()
        .map(|i| {
            let mut best: Option<SceneOutcome> = None;
            for k in select::shortlist(&given, &scenes[i], shortlist, "") {
                let o = run_scene(e, &grammars[k], &scenes[i]);
                best = Some(match best {
                    None => o,
                    Some(b) => SceneOutcome {
                        per_method: b
                            .per_method
                            .into_iter()
                            .zip(o.per_method)
                            .map(|(b, o)| match (b, o) {
                                (Ok(b), Ok(o)) => Ok(if o.selection_energy < b.selection_energy { o } else { b }),
                                (Err(_), o) => o,
                                (b, Err(_)) => b,
                            })
                            .collect(),
                    },
                });
            }
            progress(done.fetch_add(1, Ordering::Relaxed) + 1, scenes.len());
            (i, best.expect("at least one grammar"))
        })
        .collect();
    let chosen: Vec<(String, Vec<Option<String>>)> = outcomes
        .iter()
        .map(|(i, o)| {
            let truth = scenes[*i].truth.as_ref().map(|t| t.label.clone()).unwrap_or_default();
            (truth, o.per_method.iter().map(|m| m.as_ref().ok().map(|m| m.scene_type.clone())).collect())
        })
        .collect();
    let mut results = collect(e, scenes, outcomes);
    for (truth, per_method) in chosen {
        for (r, m) in results.iter_mut().zip(per_method) {
            r.scene_types.extend(m.map(|m| (truth.clone(), m)));
        }
    }
    results
}

fn collect(e: &Experiment, scenes: &[Scene], outcomes: Vec<(usize, SceneOutcome)>) -> Vec<MethodResult> {
    let mut results: Vec<MethodResult> =
        e.methods.iter().map(|m| MethodResult { method: m.name().to_owned(), ..MethodResult::default() }).collect();
    for (i, outcome) in outcomes {
        for (r, o) in results.iter_mut().zip(outcome.per_method) {
            match o {
                Ok(o) => {
                    r.per_scene.push(SceneRecord {
                        scene: scenes[i].id.clone(),
                        leaves: scenes[i].leaves.len(),
                        energy: o.energy,
                        truth_energy: o.energies.map(|e| e.1),
                        object_f1: Score::weighted_f1(&o.score.objects),
                        secs: o.secs,
                    });
                    r.score.add(&o.score);
                    r.missing_true_internal.extend(o.missing_true_internal);
                    r.energies.extend(o.energies);
                    r.timings.push((scenes[i].leaves.len(), o.secs));
                    r.judged.extend(o.judged);
                }
                Err(why) => r.failures.push((scenes[i].id.clone(), why)),
            }
        }
    }
    results
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::scene::{Content, Node};

    /// A scene of one object per label, under the root `room`.
    fn labeled(id: &str, labels: &[&str]) -> Scene {
        let objects = labels.iter().enumerate().map(|(i, l)| Node { label: (*l).into(), content: Content::Leaves(vec![i]) });
        let truth = Node { label: "room".into(), content: Content::Children(objects.collect()) };
        Scene { id: id.into(), source: Default::default(), leaves: Vec::new(), truth: Some(truth) }
    }

    #[test]
    fn trained_on_counts_the_best_taught_test_scene_and_skips_out_of_vocabulary_labels() {
        let scenes = [
            labeled("a", &["bed", "clock"]),
            labeled("b", &["bed", "desk"]),
            labeled("c", &["bed", "desk"]),
            labeled("d", &["desk"]),
        ];
        let e = Experiment {
            protocol: Protocol::LeaveOneOut,
            methods: vec![Method::Hierarchical],
            train_fraction: 1.0,
            terms: TermMask::default(),
            learn: LearnOptions::default(),
            dp: DpOptions::default(),
            seed: 0,
            label_map: BTreeMap::new(),
            out_of_vocabulary: vec!["clock".into()],
            input_hierarchy: InputHierarchy::Ignore,
        };
        let leave_one_out: Vec<(usize, Vec<&Scene>)> =
            (0..4).map(|i| (i, scenes.iter().enumerate().filter(|(j, _)| *j != i).map(|(_, s)| s).collect())).collect();
        let mut results = vec![MethodResult::default()];
        set_trained_on(&mut results, &e, &scenes, &leave_one_out);
        // bed: scenes a-c, each parsed with the other two; desk: b-d, likewise; the clock
        // is scored as unknown, so never taught.
        let expected: BTreeMap<String, usize> = [("bed".to_owned(), 2), ("desk".to_owned(), 2)].into();
        assert_eq!(results[0].trained_on, expected);
        // Split so that one test scene holds desk with no training scene holding it.
        let split = vec![(3, vec![&scenes[0]]), (1, vec![&scenes[0], &scenes[2]])];
        set_trained_on(&mut results, &e, &scenes, &split);
        assert_eq!(results[0].trained_on, [("bed".to_owned(), 2), ("desk".to_owned(), 1)].into());
    }

    #[test]
    fn k_fold_parses_every_scene_once_never_with_itself_and_with_the_other_folds() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let tests = assignments(23, Protocol::KFold { folds: 5 }, &mut rng);
        let parsed: Vec<usize> = tests.iter().map(|(i, _)| *i).collect();
        assert_eq!(parsed, (0..23).collect::<Vec<_>>(), "each scene once");
        for (i, train) in &tests {
            assert!(!train.contains(i));
            // 23 scenes in 5 folds: folds of 5 and 4, so 18 or 19 training scenes.
            assert!(train.len() == 18 || train.len() == 19, "{}", train.len());
            // A scene's fold-mates are the scenes missing from its training set, and they
            // have the same training set.
            for j in (0..23).filter(|j| j != i && !train.contains(j)) {
                assert_eq!(&tests[j].1, train);
            }
        }
    }
}
