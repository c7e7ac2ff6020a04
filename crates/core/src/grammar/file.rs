//! The grammar file (`schemas/grammar.schema.json`): labels and rules by name, so it can be
//! read and diffed, with provenance. Loading checks its integrity.

use std::collections::{BTreeMap, HashMap};
use std::path::Path;

use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use crate::density::{DiagGaussian, DiagMixture};
use crate::descriptor::{LAYOUT_DIMS, SHAPE_DIMS};
use crate::interchange::{parse_json, read_json, write_json_atomic};

use super::model::{Calibration, Grammar, Label, LabelId, LabelKind, NullModel, Rule, SpatialModel};
use super::options::LearnOptions;
use super::{GrammarError, UNKNOWN};

/// The `format` value this build reads and writes.
pub const FORMAT: &str = "scenegrammar.grammar/2";

/// Wire form of a grammar.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GrammarFile {
    /// Always [`FORMAT`].
    pub format: String,
    /// Content hash of everything else in the file.
    pub id: String,
    /// The [`descriptor_id`](crate::descriptor::descriptor_id) of the build that learned it:
    /// a grammar loads only where the descriptors are the same.
    pub descriptor: String,
    /// The scene type.
    pub axiom: String,
    /// Labels in id order.
    pub labels: Vec<LabelWire>,
    /// One rule per non-terminal.
    pub rules: Vec<RuleWire>,
    /// One geometry attribute per label, in label order.
    pub geometry: Vec<GeometryWire>,
    /// Spatial attributes per (parent, x, y).
    pub spatial: Vec<SpatialWire>,
    /// Learning options.
    pub options: LearnOptions,
    /// Where it came from.
    pub provenance: Provenance,
    /// The null model of `unknown`; absent in files that predate it (nothing is unknown).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub null_model: Option<NullModelWire>,
    /// Confidence temperatures; absent when the grammar was not calibrated.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub calibration: Option<Calibration>,
}

impl crate::interchange::Versioned for GrammarFile {
    fn format(&self) -> &str {
        &self.format
    }
}

/// The null model of `unknown` (`grammar/null.rs`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NullModelWire {
    /// Training objects it was fitted on.
    pub count: usize,
    /// Means of the 21 features.
    pub mean: Vec<f64>,
    /// Floored standard deviations of the 21 features.
    pub std: Vec<f64>,
    /// Default threshold on the log-likelihood ratio of label against null model, nats.
    pub threshold: f64,
    /// Share of held-out in-vocabulary object area below the threshold.
    pub held_out_false_unknown: f64,
    /// The clutter mixture, over the objects annotated `unknown`; empty (and absent in
    /// older files) without enough of them.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub clutter: Vec<ComponentWire>,
}

/// One component of a mixture of shape densities: the null model's clutter, or a label's
/// geometry seen in several designs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ComponentWire {
    /// Mixture weight; the weights sum to one.
    pub weight: f64,
    /// Observations it was fitted on.
    pub count: usize,
    /// Means of the 21 features.
    pub mean: Vec<f64>,
    /// Floored standard deviations of the 21 features.
    pub std: Vec<f64>,
}

/// A label.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LabelWire {
    /// Label string.
    pub name: String,
    /// Role.
    pub kind: LabelKind,
    /// The object of a part label.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub part_of: Option<String>,
}

/// A rule.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RuleWire {
    /// Left-hand label.
    pub lhs: String,
    /// Right-hand labels.
    pub rhs: Vec<String>,
    /// Training instances of the left-hand label.
    pub instances: usize,
    /// Derivation probability.
    pub p_nt: f64,
    /// Per right-hand label, P(count = 0, 1, 2, 3, 4+).
    pub cardinality: Vec<[f64; 5]>,
    /// The most children a training node of the left-hand label had; absent (0) in files
    /// that predate it, whose search is then unbounded.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub max_children: usize,
}

fn is_zero(n: &usize) -> bool {
    *n == 0
}

/// A geometry attribute.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GeometryWire {
    /// Label.
    pub label: String,
    /// Training observations.
    pub count: usize,
    /// Means of the 21 features.
    pub mean: Vec<f64>,
    /// Floored standard deviations of the 21 features.
    pub std: Vec<f64>,
    /// A mixture's components, when the label was fitted with several (then `mean` and
    /// `std` are the whole mixture's, for reading; the density is the components'); absent
    /// for the paper's one Gaussian.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub components: Vec<ComponentWire>,
}

/// A spatial attribute.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpatialWire {
    /// Parent label.
    pub parent: String,
    /// First child label.
    pub x: String,
    /// Second child label.
    pub y: String,
    /// Exemplar layout descriptors.
    pub exemplars: Vec<[f64; LAYOUT_DIMS]>,
    /// Each exemplar's ground-plane bandwidth (dimensions 4-5); the vertical and overlap
    /// bandwidths are the options' constants.
    pub ground_bandwidths: Vec<f64>,
}

/// Provenance of a grammar.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Provenance {
    /// Ids of the training scenes.
    pub scenes: Vec<String>,
    /// The tool and version that learned it.
    pub tool: String,
}

/// The wire form of a grammar; its id is the hash of its content.
pub fn to_wire(g: &Grammar) -> GrammarFile {
    let name = |l: LabelId| g.labels[l].name.clone();
    let mut file = GrammarFile {
        format: FORMAT.into(),
        id: String::new(),
        descriptor: crate::descriptor::descriptor_id().to_owned(),
        axiom: name(g.axiom),
        labels: g.labels.iter().map(|l| LabelWire { name: l.name.clone(), kind: l.kind, part_of: l.part_of.map(name) }).collect(),
        rules: g
            .rules
            .iter()
            .flatten()
            .map(|r| RuleWire {
                lhs: name(r.lhs),
                rhs: r.rhs.iter().map(|&l| name(l)).collect(),
                instances: r.instances,
                p_nt: r.p_nt,
                cardinality: r.log_card.iter().map(|c| c.map(f64::exp)).collect(),
                max_children: r.max_children,
            })
            .collect(),
        geometry: g
            .geometry
            .iter()
            .enumerate()
            .map(|(l, d)| match d.components.as_slice() {
                [(_, g)] => {
                    GeometryWire { label: name(l), count: g.count, mean: g.mean.clone(), std: g.std.clone(), components: vec![] }
                }
                _ => {
                    let b = d.broad();
                    GeometryWire { label: name(l), count: b.count, mean: b.mean, std: b.std, components: components_wire(d) }
                }
            })
            .collect(),
        spatial: g
            .spatial
            .iter()
            .map(|s| SpatialWire {
                parent: name(s.parent),
                x: name(s.x),
                y: name(s.y),
                exemplars: s.exemplars.clone(),
                ground_bandwidths: s.bandwidths.iter().map(|b| b[3]).collect(),
            })
            .collect(),
        options: g.options.clone(),
        provenance: Provenance { scenes: g.trained_on.clone(), tool: format!("scenegrammar {}", crate::VERSION) },
        null_model: g.null.as_ref().map(|n| NullModelWire {
            count: n.geometry.count,
            mean: n.geometry.mean.clone(),
            std: n.geometry.std.clone(),
            threshold: n.threshold,
            held_out_false_unknown: n.held_out_false_unknown,
            clutter: components_wire(&n.clutter),
        }),
        calibration: g.calibration.clone(),
    };
    file.id = content_id(&file);
    file
}

/// A short hash of the file's content with its `id` left empty.
pub fn content_id(file: &GrammarFile) -> String {
    let mut f = file.clone();
    f.id.clear();
    let bytes = serde_json::to_vec(&f).expect("grammar serialises");
    let digest = Sha256::digest(&bytes);
    digest.iter().take(8).map(|b| format!("{b:02x}")).collect()
}

/// Saves a grammar atomically and returns its id.
pub fn save(g: &Grammar, path: &Path) -> Result<String, GrammarError> {
    let wire = to_wire(g);
    write_json_atomic(path, &wire, false)?;
    Ok(wire.id)
}

/// Loads and checks a grammar file.
pub fn load(path: &Path) -> Result<Grammar, GrammarError> {
    let wire: GrammarFile = read_json(path, FORMAT).map_err(before_descriptor_ids)?;
    from_wire(wire, &path.display().to_string())
}

/// Loads a grammar from JSON text (for grammars embedded in the binary).
pub fn load_str(text: &str, name: &str) -> Result<Grammar, GrammarError> {
    let wire: GrammarFile = parse_json(Path::new(name), text, FORMAT).map_err(before_descriptor_ids)?;
    from_wire(wire, name)
}

/// A grammar of the first format records no descriptor id, so nothing says it can read
/// this build's shapes: it is refused with what to do about it.
fn before_descriptor_ids(e: crate::interchange::InterchangeError) -> GrammarError {
    match e {
        crate::interchange::InterchangeError::Format { file, found, .. } if found == "scenegrammar.grammar/1" => {
            GrammarError::Integrity {
                file,
                problem: format!(
                    "format {found:?} records no descriptor id, so it may have been learned with other shape \
                     descriptors: re-learn it with `scenegrammar train` ({FORMAT:?})"
                ),
            }
        }
        e => e.into(),
    }
}

/// Checks a wire grammar and builds the in-memory one: labels referenced exist,
/// probabilities are in range, dimensions match, and the rules are not recursive.
pub fn from_wire(w: GrammarFile, file: &str) -> Result<Grammar, GrammarError> {
    let bad = |problem: String| GrammarError::Integrity { file: file.to_owned(), problem };
    let ours = crate::descriptor::descriptor_id();
    if w.descriptor != ours {
        return Err(bad(format!(
            "learned with descriptor {:?}, but this build computes descriptor {ours:?} (its shape or layout \
             descriptor differs): re-learn the grammar with `scenegrammar train`",
            w.descriptor
        )));
    }
    let mut ids: HashMap<&str, LabelId> = HashMap::new();
    for (i, l) in w.labels.iter().enumerate() {
        // An empty label names no prim and no class: the USD output could not be authored.
        if l.name.trim().is_empty() {
            return Err(bad(format!("labels[{i}]: empty label")));
        }
        // A control character would reach terminals raw (`grammar show`) and USD values.
        if l.name.chars().any(char::is_control) {
            return Err(bad(format!("labels[{i}]: label {:?} holds a control character", l.name)));
        }
        // `unknown` is what the parser writes for what the grammar cannot explain; a grammar
        // may hold it only as the object label of what its training scenes annotated so.
        if l.name == UNKNOWN && l.kind != LabelKind::Object {
            return Err(bad(format!("labels[{i}]: {UNKNOWN:?} is reserved for objects outside the vocabulary")));
        }
        if ids.insert(l.name.as_str(), i).is_some() {
            return Err(bad(format!("labels[{i}]: duplicate label {:?}", l.name)));
        }
    }
    let id = |name: &str, at: &str| ids.get(name).copied().ok_or_else(|| bad(format!("{at}: unknown label {name:?}")));
    let axiom = id(&w.axiom, "axiom")?;
    if w.labels[axiom].kind != LabelKind::Axiom {
        return Err(bad(format!("axiom {:?} is not of kind axiom", w.axiom)));
    }
    let mut labels = Vec::with_capacity(w.labels.len());
    for (i, l) in w.labels.iter().enumerate() {
        let part_of = match (&l.part_of, l.kind) {
            (Some(o), LabelKind::Part) => Some(id(o, &format!("labels[{i}].part_of"))?),
            (None, LabelKind::Part) => return Err(bad(format!("labels[{i}]: part label {:?} has no part_of", l.name))),
            (Some(_), _) => return Err(bad(format!("labels[{i}]: only part labels have part_of"))),
            (None, _) => None,
        };
        labels.push(Label { name: l.name.clone(), kind: l.kind, part_of });
    }
    let mut rules: Vec<Option<Rule>> = vec![None; labels.len()];
    for (i, r) in w.rules.iter().enumerate() {
        let at = format!("rules[{i}]");
        let lhs = id(&r.lhs, &format!("{at}.lhs"))?;
        if rules[lhs].is_some() {
            return Err(bad(format!("{at}: second rule for {:?}", r.lhs)));
        }
        if labels[lhs].kind == LabelKind::Part {
            return Err(bad(format!("{at}: part label {:?} cannot have a rule", r.lhs)));
        }
        let mut rhs = r.rhs.iter().map(|n| id(n, &format!("{at}.rhs"))).collect::<Result<Vec<_>, _>>()?;
        if r.cardinality.len() != rhs.len() {
            return Err(bad(format!("{at}: {} cardinality rows for {} right-hand labels", r.cardinality.len(), rhs.len())));
        }
        let in_range = |p: f64| p.is_finite() && p > 0.0 && p <= 1.0;
        if !in_range(r.p_nt) || (labels[lhs].kind == LabelKind::Object && r.p_nt >= 1.0) {
            return Err(bad(format!("{at}: p_nt {} out of range", r.p_nt)));
        }
        if let Some(p) = r.cardinality.iter().flatten().find(|p| !in_range(**p)) {
            return Err(bad(format!("{at}: cardinality probability {p} out of range (0, 1]")));
        }
        let mut order: Vec<usize> = (0..rhs.len()).collect();
        order.sort_by_key(|&k| rhs[k]);
        let log_card = order.iter().map(|&k| r.cardinality[k].map(f64::ln)).collect();
        rhs.sort_unstable();
        if rhs.windows(2).any(|p| p[0] == p[1]) {
            return Err(bad(format!("{at}: a right-hand label appears twice")));
        }
        rules[lhs] = Some(Rule {
            lhs,
            rhs,
            instances: r.instances,
            p_nt: r.p_nt,
            log_card,
            spatial: Vec::new(),
            max_children: r.max_children,
        });
    }
    if w.geometry.len() != labels.len() {
        return Err(bad(format!("{} geometry attributes for {} labels", w.geometry.len(), labels.len())));
    }
    let mut geometry = Vec::with_capacity(labels.len());
    for (i, gw) in w.geometry.iter().enumerate() {
        if gw.label != labels[i].name {
            return Err(bad(format!("geometry[{i}] is for {:?}, expected {:?}", gw.label, labels[i].name)));
        }
        let density = if gw.components.is_empty() {
            gaussian(&gw.mean, &gw.std, gw.count).map(DiagMixture::single).map_err(|p| format!(": {p}"))
        } else {
            mixture(&gw.components).map_err(|p| format!(".components{p}"))
        };
        geometry.push(density.map_err(|p| bad(format!("geometry[{i}]{p}")))?);
    }
    let null = match &w.null_model {
        None => None,
        Some(n) => {
            let geometry = gaussian(&n.mean, &n.std, n.count).map_err(|p| bad(format!("null_model: {p}")))?;
            if !n.threshold.is_finite() || !(0.0..=1.0).contains(&n.held_out_false_unknown) {
                return Err(bad("null_model: threshold must be finite and the held-out share in [0, 1]".into()));
            }
            Some(NullModel {
                geometry,
                clutter: mixture(&n.clutter).map_err(|p| bad(format!("null_model.clutter{p}")))?,
                threshold: n.threshold,
                held_out_false_unknown: n.held_out_false_unknown,
            })
        }
    };
    let floor = w.options.spatial_density_floor;
    if !(floor.is_finite() && floor > 0.0) {
        return Err(bad("options.spatial_density_floor must be positive".into()));
    }
    if w.options.author_scale_sigma.is_some_and(|s| !(s.is_finite() && s > 0.0)) {
        return Err(bad("options.author_scale_sigma must be positive".into()));
    }
    let mut spatial = Vec::with_capacity(w.spatial.len());
    for (i, s) in w.spatial.iter().enumerate() {
        let at = format!("spatial[{i}]");
        let (p, x, y) = (id(&s.parent, &at)?, id(&s.x, &at)?, id(&s.y, &at)?);
        let rule = rules[p].as_ref().ok_or_else(|| bad(format!("{at}: parent {:?} has no rule", s.parent)))?;
        if rule.position(x).is_none() || rule.position(y).is_none() {
            return Err(bad(format!("{at}: {:?} and {:?} are not both children of {:?}", s.x, s.y, s.parent)));
        }
        if s.exemplars.is_empty() || s.exemplars.len() != s.ground_bandwidths.len() {
            return Err(bad(format!("{at}: needs one ground bandwidth per exemplar, and at least one exemplar")));
        }
        if s.exemplars.iter().flatten().any(|v| !v.is_finite())
            || s.ground_bandwidths.iter().any(|h| !(h.is_finite() && *h > 0.0))
        {
            return Err(bad(format!("{at}: exemplars must be finite and bandwidths positive")));
        }
        let bandwidths = s.ground_bandwidths.iter().map(|&g| w.options.bandwidth_row(g)).collect();
        spatial.push(SpatialModel::new(p, x, y, s.exemplars.clone(), bandwidths, floor));
    }
    check_not_recursive(&rules, &labels).map_err(bad)?;
    let mut g = Grammar::assemble(w.id, axiom, labels, rules, geometry, spatial, w.options, w.provenance.scenes);
    g.null = null;
    if let Some(c) = &w.calibration {
        let positive = |t: f64| t.is_finite() && t > 0.0;
        let monotone = |m: &[[f64; 2]]| {
            m.iter().all(|q| q.iter().all(|v| (0.0..=1.0).contains(v)))
                && m.windows(2).all(|w| w[0][0] <= w[1][0] && w[0][1] <= w[1][1])
        };
        if !(positive(c.object_temperature) && positive(c.group_temperature)) {
            return Err(bad("calibration: temperatures must be finite and positive".into()));
        }
        if !(monotone(&c.object_map) && monotone(&c.group_map)) {
            return Err(bad("calibration: a map's points must lie in [0, 1] and be non-decreasing".into()));
        }
    }
    g.calibration = w.calibration;
    Ok(g)
}

fn components_wire(m: &DiagMixture) -> Vec<ComponentWire> {
    m.components
        .iter()
        .map(|(weight, g)| ComponentWire { weight: *weight, count: g.count, mean: g.mean.clone(), std: g.std.clone() })
        .collect()
}

/// A mixture from its wire components, checked; errors start with the bad component's
/// index (`[2]: …`) or `: ` for the whole.
fn mixture(wire: &[ComponentWire]) -> Result<DiagMixture, String> {
    let mut components = Vec::with_capacity(wire.len());
    for (i, c) in wire.iter().enumerate() {
        let g = gaussian(&c.mean, &c.std, c.count).map_err(|p| format!("[{i}]: {p}"))?;
        if !(c.weight.is_finite() && c.weight > 0.0 && c.weight <= 1.0) {
            return Err(format!("[{i}]: weight must be in (0, 1]"));
        }
        components.push((c.weight, g));
    }
    let total: f64 = components.iter().map(|c| c.0).sum();
    if !components.is_empty() && (total - 1.0).abs() > 1e-6 {
        return Err(format!(": weights sum to {total}, not 1"));
    }
    Ok(DiagMixture { components })
}

/// A shape density from its wire values, checked.
fn gaussian(mean: &[f64], std: &[f64], count: usize) -> Result<DiagGaussian, String> {
    if mean.len() != SHAPE_DIMS || std.len() != SHAPE_DIMS {
        return Err(format!("mean and std need {SHAPE_DIMS} values"));
    }
    if mean.iter().any(|v| !v.is_finite()) || std.iter().any(|s| !(s.is_finite() && *s > 0.0)) {
        return Err("means must be finite and deviations positive".into());
    }
    Ok(DiagGaussian::new(mean.to_vec(), std.to_vec(), count))
}

fn check_not_recursive(rules: &[Option<Rule>], labels: &[Label]) -> Result<(), String> {
    // Kahn's algorithm: any label left over lies on a cycle.
    let mut indegree: BTreeMap<LabelId, usize> = (0..labels.len()).map(|l| (l, 0)).collect();
    for r in rules.iter().flatten() {
        for &c in &r.rhs {
            *indegree.get_mut(&c).expect("label ids checked") += 1;
        }
    }
    let mut ready: Vec<LabelId> = indegree.iter().filter(|(_, &d)| d == 0).map(|(&l, _)| l).collect();
    let mut done = 0;
    while let Some(l) = ready.pop() {
        done += 1;
        for &c in rules[l].as_ref().map(|r| r.rhs.as_slice()).unwrap_or(&[]) {
            let d = indegree.get_mut(&c).expect("label ids checked");
            *d -= 1;
            if *d == 0 {
                ready.push(c);
            }
        }
    }
    if done < labels.len() {
        let on_cycle: Vec<&str> = indegree.iter().filter(|(_, &d)| d > 0).map(|(&l, _)| labels[l].name.as_str()).collect();
        return Err(format!("recursive rules through {on_cycle:?}"));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grammar::learn::{learn, tests::tiny_collection};

    #[test]
    fn grammar_files_round_trip() {
        let g = learn(&tiny_collection(), None, &LearnOptions::default()).unwrap();
        let wire = to_wire(&g);
        let text = serde_json::to_string(&wire).unwrap();
        let back = load_str(&text, "test").unwrap();
        assert_eq!(to_wire(&back), wire, "load(save(g)) == g");
        assert_eq!(back.id, g.id);
    }

    #[test]
    fn a_mixture_geometry_round_trips_and_one_gaussian_is_written_as_before() {
        let mut g = learn(&tiny_collection(), None, &LearnOptions { geometry_components: 1, ..LearnOptions::default() }).unwrap();
        let wire = to_wire(&g);
        assert!(wire.geometry.iter().all(|w| w.components.is_empty()));
        let text = serde_json::to_string(&wire).unwrap();
        assert!(!text.contains("\"components\"") && !text.contains("geometry_components"), "the paper's files unchanged");
        // Two designs of nightstand, as a learned mixture would hold them.
        let n = g.label("nightstand").unwrap();
        let design = |shift: f64| {
            let base = &g.geometry[n].components[0].1;
            DiagGaussian::new(base.mean.iter().map(|m| m + shift).collect(), base.std.clone(), 4)
        };
        g.geometry[n] = DiagMixture { components: vec![(0.25, design(0.0)), (0.75, design(0.3))] };
        let wire = to_wire(&g);
        assert_eq!(wire.geometry[n].components.len(), 2);
        assert_eq!(wire.geometry[n].count, 8);
        let back = from_wire(wire.clone(), "test").unwrap();
        assert_eq!(back.geometry[n], g.geometry[n]);
        assert_eq!(back.coverage[n], g.geometry[n].broad(), "the null test's density, from the mixture");
        let mut bad = wire;
        bad.geometry[n].components[1].weight = 0.5;
        let e = from_wire(bad, "g.json").unwrap_err().to_string();
        assert!(e.contains("geometry[") && e.contains(".components: weights sum to 0.75, not 1"), "{e}");
    }

    #[test]
    fn integrity_errors_are_clear() {
        let g = learn(&tiny_collection(), None, &LearnOptions::default()).unwrap();
        let wire = to_wire(&g);
        type Breaker = Box<dyn Fn(&mut GrammarFile)>;
        let cases: Vec<(Breaker, &str)> = vec![
            (Box::new(|w| w.rules[0].rhs.push("ghost".into())), "unknown label \"ghost\""),
            (Box::new(|w| w.rules[1].p_nt = 1.5), "p_nt 1.5 out of range"),
            (Box::new(|w| w.rules[0].cardinality[0][2] = 0.0), "out of range"),
            (Box::new(|w| w.geometry[0].std[3] = 0.0), "deviations positive"),
            (Box::new(|w| w.options.author_scale_sigma = Some(-0.2)), "options.author_scale_sigma must be positive"),
            (Box::new(|w| w.labels[1].name = "room".into()), "duplicate label"),
            (Box::new(|w| w.labels[1].name = String::new()), "labels[1]: empty label"),
            (
                Box::new(|w| w.labels[1].name = "bed\u{1b}[31m".into()),
                r#"labels[1]: label "bed\u{1b}[31m" holds a control character"#,
            ),
            (
                Box::new(|w| {
                    // bedside → room makes the rules recursive
                    let i = w.rules.iter().position(|r| r.lhs == "bedside").unwrap();
                    w.rules[i].rhs.push("room".into());
                    w.rules[i].cardinality.push([0.2; 5]);
                }),
                "recursive",
            ),
        ];
        for (break_it, expected) in cases {
            let mut w = wire.clone();
            break_it(&mut w);
            let e = from_wire(w, "g.json").unwrap_err().to_string();
            assert!(e.starts_with("g.json: ") && e.contains(expected), "{e}");
        }
        let e = load_str("{\"format\": \"scenegrammar.grammar/9\"}", "old.json").unwrap_err().to_string();
        assert!(e.contains("scenegrammar.grammar/9"), "{e}");
    }
}
