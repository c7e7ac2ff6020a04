//! The grammar in memory: labels, one rule per non-terminal, and the attribute models,
//! indexed for the parser's inner loops.

use std::collections::HashMap;
use std::sync::{Arc, OnceLock};

use crate::density::{DiagGaussian, DiagMixture, Kde1d};
use crate::descriptor::LAYOUT_DIMS;

use super::options::LearnOptions;
use super::terms::TermMask;
use super::UNKNOWN;

/// Index of a label in [`Grammar::labels`].
pub type LabelId = usize;

/// What role a label plays.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LabelKind {
    /// The scene type, the root of every parse.
    Axiom,
    /// A functional group of objects or groups.
    Group,
    /// An object: a leaf, or a node over its subparts.
    Object,
    /// A non-semantic subpart of an object (`chair#part`).
    Part,
}

/// One label.
#[derive(Debug, Clone, PartialEq)]
pub struct Label {
    /// The label string, verbatim.
    pub name: String,
    /// Its role.
    pub kind: LabelKind,
    /// For a part label, its object.
    pub part_of: Option<LabelId>,
}

/// The one rule of a non-terminal (Sec. 4.1): its right-hand labels, derivation
/// probability and per-child cardinality distributions.
#[derive(Debug, Clone)]
pub struct Rule {
    /// The left-hand label.
    pub lhs: LabelId,
    /// Right-hand labels, sorted by id.
    pub rhs: Vec<LabelId>,
    /// Training nodes with this label.
    pub instances: usize,
    /// `P_nt`: for objects the probability of being split into subparts; 1 for groups.
    pub p_nt: f64,
    /// `log P_card[lhs, rhs[i]](c)` for c = 0, 1, 2, 3, 4+.
    pub log_card: Vec<[f64; 5]>,
    /// Spatial model index for each ordered pair of right-hand positions, row-major.
    pub spatial: Vec<Option<usize>>,
    /// The most children a training node with this label had; 0 when unknown (grammar
    /// files that predate it). The DP bounds its search by it (`DpOptions::max_children`).
    pub max_children: usize,
}

impl Rule {
    /// Position of `label` in the right-hand side.
    pub fn position(&self, label: LabelId) -> Option<usize> {
        self.rhs.binary_search(&label).ok()
    }
}

/// The pairwise layout model of one (parent, x, y) label triple (Eq. 4).
#[derive(Debug, Clone)]
pub struct SpatialModel {
    /// Parent label.
    pub parent: LabelId,
    /// First child label.
    pub x: LabelId,
    /// Second child label.
    pub y: LabelId,
    /// Exemplar layout descriptors `W[lp, lx, ly]`.
    pub exemplars: Vec<[f64; LAYOUT_DIMS]>,
    /// Kernel bandwidths of each exemplar, per dimension (Sec. 4.2).
    pub bandwidths: Vec<[f64; LAYOUT_DIMS]>,
    /// Per-dimension density floor.
    floor: f64,
    /// The per-dimension KDEs, tabulated on first use: a parse needs only the label
    /// triples its candidates reach, and tabulating all of them would dominate the run
    /// time of small scenes. Shared by clones (the model is never changed once built),
    /// so a batch worker's copy per file reuses what earlier files tabulated: 12 % of a
    /// worker's time on small bedrooms.
    kdes: Arc<OnceLock<Vec<Kde1d>>>,
}

impl SpatialModel {
    /// Builds the model and tabulates its KDEs; `floor` is the per-dimension density floor
    /// (`options.spatial_density_floor`).
    pub fn new(
        parent: LabelId,
        x: LabelId,
        y: LabelId,
        exemplars: Vec<[f64; LAYOUT_DIMS]>,
        bandwidths: Vec<[f64; LAYOUT_DIMS]>,
        floor: f64,
    ) -> Self {
        SpatialModel { parent, x, y, exemplars, bandwidths, floor, kdes: Arc::default() }
    }

    /// The per-dimension KDEs (tabulated now if this is the first call).
    pub fn kdes(&self) -> &[Kde1d] {
        self.kdes.get_or_init(|| {
            (0..LAYOUT_DIMS)
                .map(|d| {
                    let c: Vec<f64> = self.exemplars.iter().map(|e| e[d]).collect();
                    let h: Vec<f64> = self.bandwidths.iter().map(|b| b[d]).collect();
                    Kde1d::tabulate(&c, &h, self.floor)
                })
                .collect()
        })
    }
}

/// The null model of the honest `unknown` (real-scenes issue, item 2): how likely a shape
/// is as *some* object, whatever its label, or as the clutter seen annotated `unknown`. An
/// object node whose label explains its shape worse than this, by more than the
/// threshold, is written `unknown` rather than as the nearest look-alike.
#[derive(Debug, Clone, PartialEq)]
pub struct NullModel {
    /// One diagonal Gaussian over the shape descriptors of every training object, of every
    /// label and of the objects annotated `unknown`.
    pub geometry: DiagGaussian,
    /// A mixture over the shape descriptors of the objects annotated `unknown` only: what
    /// clutter looks like, sharper than "some object". Empty without such annotations.
    pub clutter: DiagMixture,
    /// The default threshold τ on `log P_g(label, x) − log P_null(x)` (nats): below it, the
    /// object is unknown. Chosen on held-out training scenes (`learn.rs`).
    pub threshold: f64,
    /// The share of in-vocabulary object area of the held-out training scenes that τ
    /// leaves unknown (what it was chosen for).
    pub held_out_false_unknown: f64,
}

impl NullModel {
    /// `log P_null(x)`: the better of the broad density and the clutter mixture, so a
    /// shape is unknown when it looks like no label, or like clutter more than like any label.
    pub fn log_pdf(&self, x: &[f64]) -> f64 {
        self.geometry.log_pdf(x).max(self.clutter.log_pdf(x))
    }

    /// `log P_clutter(x)`: the clutter mixture's density, or the broad one's where no
    /// training scene annotated enough clutter for a mixture. What an object nobody labels
    /// costs when grammars compete (`parse::unknown::selection_energy`): the broad density
    /// is fitted on the grammar's own furniture, so it makes any furniture cheap.
    pub fn log_pdf_as_clutter(&self, x: &[f64]) -> f64 {
        if self.clutter.components.is_empty() {
            self.geometry.log_pdf(x)
        } else {
            self.clutter.log_pdf(x)
        }
    }
}

/// How a node's energy gaps become a calibrated confidence (`parse/confidence.rs`), fitted
/// on held-out training scenes (`calibrate.rs`): per kind of node, the temperature of
/// maximum likelihood of whether each node was right, then an isotonic map of the
/// tempered probability onto the share of nodes that were right.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Calibration {
    /// Temperature of object nodes' label gaps, nats.
    pub object_temperature: f64,
    /// Temperature of group nodes' label and membership gaps, nats.
    pub group_temperature: f64,
    /// The isotonic map of object nodes: (tempered probability, calibrated probability)
    /// points, both non-decreasing, interpolated linearly.
    pub object_map: Vec<[f64; 2]>,
    /// The isotonic map of group nodes.
    pub group_map: Vec<[f64; 2]>,
    /// Held-out object nodes it was fitted on.
    pub objects: usize,
    /// Held-out group nodes it was fitted on.
    pub groups: usize,
}

/// A learned grammar, ready to score and parse.
#[derive(Debug, Clone)]
pub struct Grammar {
    /// Content hash of the grammar file.
    pub id: String,
    /// The axiom (scene type).
    pub axiom: LabelId,
    /// All labels; ids are indices.
    pub labels: Vec<Label>,
    /// The rule of each label, `None` for terminals.
    pub rules: Vec<Option<Rule>>,
    /// The geometry attribute of each label: one Gaussian (Eq. 3), or a mixture for a
    /// label seen in several designs (`LearnOptions::geometry_components`).
    pub geometry: Vec<DiagMixture>,
    /// Each label's shape density as one Gaussian, its geometry's mean and variance (the
    /// floored Gaussian of all its training nodes, which `null.rs` also fits for the
    /// held-out threshold): what the null model's test weighs, since it asks whether a
    /// shape is like the label at all, not like which of its designs; a vanity between
    /// two designs is still a vanity. The geometry itself when it is one Gaussian.
    pub coverage: Vec<DiagGaussian>,
    /// All spatial models.
    pub spatial: Vec<SpatialModel>,
    /// The options it was learned with (they also fix how it scores).
    pub options: LearnOptions,
    /// Scenes it was learned from.
    pub trained_on: Vec<String>,
    /// Terms in use; all on unless an ablation turns one off.
    pub terms: TermMask,
    /// The null model of `unknown`; `None` in grammar files that predate it.
    pub null: Option<NullModel>,
    /// How energy gaps become confidences (`parse/confidence.rs`); `None` when not
    /// calibrated (temperature 1).
    pub calibration: Option<Calibration>,
    by_name: HashMap<String, LabelId>,
}

impl Grammar {
    /// Assembles a grammar and its look-up tables.
    #[allow(clippy::too_many_arguments)]
    pub fn assemble(
        id: String,
        axiom: LabelId,
        labels: Vec<Label>,
        mut rules: Vec<Option<Rule>>,
        geometry: Vec<DiagMixture>,
        spatial: Vec<SpatialModel>,
        options: LearnOptions,
        trained_on: Vec<String>,
    ) -> Grammar {
        for rule in rules.iter_mut().flatten() {
            let n = rule.rhs.len();
            rule.spatial = vec![None; n * n];
        }
        for (i, m) in spatial.iter().enumerate() {
            if let Some(rule) = rules[m.parent].as_mut() {
                if let (Some(px), Some(py)) = (rule.position(m.x), rule.position(m.y)) {
                    let n = rule.rhs.len();
                    rule.spatial[px * n + py] = Some(i);
                }
            }
        }
        let by_name = labels.iter().enumerate().map(|(i, l)| (l.name.clone(), i)).collect();
        Grammar {
            id,
            axiom,
            labels,
            rules,
            coverage: geometry.iter().map(DiagMixture::broad).collect(),
            geometry,
            spatial,
            options,
            trained_on,
            terms: TermMask::default(),
            null: None,
            calibration: None,
            by_name,
        }
    }

    /// The id of a label name.
    pub fn label(&self, name: &str) -> Option<LabelId> {
        self.by_name.get(name).copied()
    }

    /// The name of a label id.
    pub fn name(&self, id: LabelId) -> &str {
        &self.labels[id].name
    }

    /// The part label of an object, if the grammar has seen it split into parts.
    pub fn part_label(&self, object: LabelId) -> Option<LabelId> {
        self.rules[object].as_ref().and_then(|r| r.rhs.first().copied())
    }

    /// This grammar drawing each leaf's point samples with another seed (Appendix A's
    /// sampling): the model as it is, the descriptors of a scene another draw. What
    /// `eval --sample-seeds` measures the sampling noise with.
    pub fn with_sample_seed(&self, seed: u64) -> Grammar {
        let mut g = self.clone();
        g.options.sample_seed = seed;
        g
    }

    /// The `structure` group below the axiom and its object labels (floors, walls, doors,
    /// windows), if the grammar models architecture.
    pub fn architecture(&self) -> Option<(LabelId, Vec<LabelId>)> {
        let s = self.label(super::STRUCTURE).filter(|&s| self.labels[s].kind == LabelKind::Group)?;
        self.rules[self.axiom].as_ref()?.position(s)?;
        let parts: Vec<LabelId> =
            self.rules[s].as_ref()?.rhs.iter().copied().filter(|&l| self.labels[l].kind == LabelKind::Object).collect();
        (!parts.is_empty()).then_some((s, parts))
    }

    /// The grammar's own `unknown` object label, learned where training scenes annotate
    /// objects `unknown` (clutter: where it stands, how it sits beside the rest). A node
    /// of this label is always written `unknown`.
    pub fn unknown_label(&self) -> Option<LabelId> {
        self.label(UNKNOWN).filter(|&l| self.labels[l].kind == LabelKind::Object)
    }

    /// The object labels whose shapes the `unknown` test weighs against the null model:
    /// neither architecture (never unknown) nor the grammar's own `unknown`.
    pub fn furniture_labels(&self) -> Vec<LabelId> {
        let architecture = self.architecture().map(|(_, labels)| labels).unwrap_or_default();
        let unknown = self.unknown_label();
        (0..self.labels.len())
            .filter(|&l| self.labels[l].kind == LabelKind::Object && !architecture.contains(&l) && Some(l) != unknown)
            .collect()
    }

    /// Labels a single input leaf may take: objects and parts.
    pub fn terminal_labels(&self) -> impl Iterator<Item = LabelId> + '_ {
        self.labels.iter().enumerate().filter(|(_, l)| matches!(l.kind, LabelKind::Object | LabelKind::Part)).map(|(i, _)| i)
    }

    /// Labels in an order where every label comes after all labels it can derive
    /// (children first), which the DP needs for unary rules (Sec. 5.2.3).
    pub fn children_first_order(&self) -> Vec<LabelId> {
        let mut order = Vec::with_capacity(self.labels.len());
        let mut state = vec![0u8; self.labels.len()];
        fn visit(g: &Grammar, l: LabelId, state: &mut [u8], order: &mut Vec<LabelId>) {
            if state[l] != 0 {
                return;
            }
            state[l] = 1;
            if let Some(rule) = &g.rules[l] {
                for &c in &rule.rhs {
                    visit(g, c, state, order);
                }
            }
            state[l] = 2;
            order.push(l);
        }
        for l in 0..self.labels.len() {
            visit(self, l, &mut state, &mut order);
        }
        order
    }
}
