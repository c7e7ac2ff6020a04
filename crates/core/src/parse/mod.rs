//! Scene parsing (paper Sec. 5): propose candidate groups ([`candidates`], with the
//! object-level groupings of [`objects`]), then find the lowest-energy hierarchy over them with the binarized grammar's dynamic programme
//! ([`dp`]); [`exact`] searches every hierarchy of small scenes for comparison.

pub mod candidates;
pub mod confidence;
pub mod dp;
pub mod exact;
pub mod objects;
pub mod part_pairs;
pub mod refine;
pub mod rooms;
pub mod select;
pub mod structure;
pub mod unknown;

use crate::descriptor::LeafSamples;
use crate::grammar::{Grammar, ParseNode, Terms};
use crate::scene::{Node, Scene};

pub use candidates::{CandidateOptions, Candidates};
pub use confidence::NodeConfidence;
pub use dp::{parse_scene, ChildrenBound, DpOptions};
pub use refine::RefineOptions;
pub use structure::parse_with_structure;
pub use unknown::{labeled_tree, mark_unknown, UnknownThreshold};

/// Why a scene could not be parsed.
#[derive(Debug, thiserror::Error)]
pub enum ParseError {
    /// The grammar admits no hierarchy over these leaves and candidates.
    #[error("scene {scene:?}: no valid parse under grammar {grammar}: {why}")]
    NoParse {
        /// Scene id.
        scene: String,
        /// Grammar id.
        grammar: String,
        /// What was missing.
        why: String,
    },
    /// The parse would hold more memory than allowed.
    #[error(
        "scene {scene:?} ({leaves} leaves): the parse needs more than the memory limit of {limit} \
         (it held {held} while grouping sets of {size} leaves); raise it with --max-memory, or split the scene"
    )]
    OverMemory {
        /// Scene id.
        scene: String,
        /// Its leaves.
        leaves: usize,
        /// The limit, for people.
        limit: String,
        /// What the parse held when it stopped, for people.
        held: String,
        /// The candidate size being worked on.
        size: usize,
    },
    /// The scene is too large for the chosen method.
    #[error("scene {scene:?} has {leaves} leaves; {method} is limited to {limit}")]
    TooLarge {
        /// Scene id.
        scene: String,
        /// Its leaves.
        leaves: usize,
        /// The method.
        method: &'static str,
        /// The limit.
        limit: usize,
    },
}

/// What a parse found, with the figures a user or an evaluation wants.
#[derive(Debug, Clone)]
pub struct Parse {
    /// The hierarchy, a valid parse under the grammar.
    pub tree: ParseNode,
    /// Its energy, E(H) of Eq. 9, by term.
    pub energy: Terms,
    /// Each node's own energy, in pre-order.
    pub node_energies: Vec<Terms>,
    /// Search statistics.
    pub stats: ParseStats,
    /// Per node in pre-order, whether it is an object left `unknown` ([`unknown`]); empty
    /// when not decided.
    pub unknown: Vec<bool>,
    /// Per node in pre-order, its confidence ([`confidence`]); `None` for part nodes, and
    /// empty when not computed.
    pub confidence: Vec<Option<NodeConfidence>>,
}

impl Parse {
    /// `tree` with its energy under `g` on the scene's samples, and the search's `stats`;
    /// `unknown` and confidence not yet decided.
    pub fn scored(g: &Grammar, samples: &[LeafSamples], tree: ParseNode, stats: ParseStats) -> Parse {
        let (energy, node_energies) = g.tree_energy(samples, &tree);
        Parse { tree, energy, node_energies, stats, unknown: Vec::new(), confidence: Vec::new() }
    }
}

/// Search statistics of one parse.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ParseStats {
    /// Input leaves.
    pub leaves: usize,
    /// Candidate groups proposed.
    pub candidates: usize,
    /// Two-way partitions recorded over all candidates.
    pub partitions: usize,
    /// DP states kept.
    pub states: usize,
    /// Share of the truth's internal nodes whose leaf set is not a candidate.
    pub missing_true_internal: Option<f64>,
    /// Bytes held by DP states at the end of the search (the peak: states are only added).
    pub peak_state_bytes: usize,
    /// The energy the search itself computed for its result (Q at the root), which must
    /// equal the energy function evaluated on the tree.
    pub search_energy: Option<f64>,
}

/// Share of the internal nodes of `truth` (groups, and objects over several parts) whose
/// leaf set is not among the candidates: the paper's Figure 13 measure.
pub fn missing_true_internal(truth: &Node, candidates: &Candidates) -> f64 {
    let mut internal = 0usize;
    let mut missing = 0usize;
    truth.walk(0, &mut |n, _| {
        let leaves = n.leaf_indices();
        if matches!(n.content, crate::scene::Content::Children(_)) || leaves.len() > 1 {
            internal += 1;
            if candidates.find(&leaves).is_none() {
                missing += 1;
            }
        }
    });
    if internal == 0 {
        0.0
    } else {
        missing as f64 / internal as f64
    }
}

/// Sets `parse.confidence` under `g`'s calibration, and with `min_confidence`, marks every
/// node less sure than it `unknown` (its leaves stay where the parse put them).
pub fn mark_confidence(g: &Grammar, scene: &Scene, parse: &mut Parse, min_confidence: Option<f64>) {
    mark_confidence_sampled(g, &crate::descriptor::sample_scene(scene, g.options.sample_seed), parse, min_confidence);
}

/// [`mark_confidence`] on the scene's samples, already drawn with the grammar's seed.
pub fn mark_confidence_sampled(g: &Grammar, samples: &[LeafSamples], parse: &mut Parse, min_confidence: Option<f64>) {
    parse.confidence = confidence::confidences(g, samples, &parse.tree);
    if let Some(min) = min_confidence {
        parse.unknown.resize(parse.confidence.len(), false);
        for (u, c) in parse.unknown.iter_mut().zip(&parse.confidence) {
            *u |= c.as_ref().is_some_and(|c| c.p < min);
        }
    }
}

/// Energy and node energies of a tree, with the statistics left empty: for baselines and
/// for scoring a given hierarchy.
pub fn score(grammar: &Grammar, scene: &Scene, tree: ParseNode) -> Parse {
    let samples = crate::descriptor::sample_scene(scene, grammar.options.sample_seed);
    Parse::scored(grammar, &samples, tree, ParseStats { leaves: scene.leaves.len(), ..ParseStats::default() })
}
