//! The learning constants, stored in every grammar file: several also fix how the grammar
//! scores (floors, bandwidths, the sampling seed), so the model and its file read them.

use serde::{Deserialize, Serialize};

use crate::descriptor::LAYOUT_DIMS;

/// Every learning constant; stored in the grammar file, since several also fix how the
/// grammar scores (floors, bandwidths, the sampling seed).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LearnOptions {
    /// Seed of the per-leaf point sampling (Appendix A); parsing uses the same seed.
    pub sample_seed: u64,
    /// Additive smoothing of each cardinality distribution over 0, 1, 2, 3, 4+.
    pub cardinality_alpha: f64,
    /// Additive smoothing of an object's probability of being split into parts.
    pub split_alpha: f64,
    /// Geometry variance floor: each standard deviation is at least this share of the
    /// feature's standard deviation over all training nodes.
    pub geometry_std_floor: f64,
    /// Geometry variance floor in the features' own units, for features constant in training.
    pub geometry_std_floor_abs: f64,
    /// Kernel bandwidth of the vertical layout dimensions (Sec. 4.2: 7.5 cm).
    pub vertical_bandwidth_m: f64,
    /// Ground-plane bandwidth as a share of the smaller box diagonal (Sec. 4.2: 0.2).
    pub ground_bandwidth_factor: f64,
    /// Smallest ground-plane bandwidth, for tiny parts.
    pub ground_bandwidth_floor_m: f64,
    /// Bandwidth of the overlap-ratio dimensions (see docs/algorithm.md on the paper's "0.05cm").
    pub overlap_bandwidth: f64,
    /// Floor on each per-dimension layout density, which also scores pairs never seen together.
    pub spatial_density_floor: f64,
    /// Share of in-vocabulary object area of held-out training scenes that the default
    /// `unknown` threshold may leave unknown (`null.rs`).
    #[serde(default = "default_unknown_false_rate")]
    pub unknown_false_rate: f64,
    /// Most exemplar pairs kept per spatial attribute (an evenly spaced subsample): the
    /// parts of a realistic keyboard, a hundred keys, give ten thousand pairs each.
    #[serde(default = "default_max_spatial_exemplars")]
    pub max_spatial_exemplars: usize,
    /// Most components of a label's shape density, chosen by BIC (4; docs/algorithm.md,
    /// "Shape mixtures"); 1 is the paper's one Gaussian per label, absent from the file.
    #[serde(default = "one", skip_serializing_if = "is_one")]
    pub geometry_components: usize,
    /// σ of the prior on the log of the scale an author gave a model: the geometry term
    /// takes each label's shape density at the best author scale 0.7-1.5, less
    /// ½ (ln k / σ)² (docs/algorithm.md, "A geometry term that allows for author scale").
    /// `None` (the default, and absent from the file): the paper's density over absolute
    /// sizes, which tells labels apart by size alone (a service desk from a study desk).
    /// The embedded grammars, made for real files, are learned with
    /// [`DEFAULT_AUTHOR_SCALE_SIGMA`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub author_scale_sigma: Option<f64>,
}

fn one() -> usize {
    1
}

fn is_one(k: &usize) -> bool {
    *k == 1
}

fn default_max_spatial_exemplars() -> usize {
    500
}

/// 0.5 %: on the generated sets, which have nothing out of vocabulary, 2 % cost up to 1.6
/// points of object F1 and 0.5 % at most 0.1 (docs/algorithm.md).
fn default_unknown_false_rate() -> f64 {
    0.005
}

/// The σ of [`LearnOptions::author_scale_sigma`] the embedded grammars are learned with:
/// an author scale of 1.5 costs 2.1 nats, one of 0.7 1.6 (chosen on held-out realistic
/// rooms, docs/algorithm.md).
pub const DEFAULT_AUTHOR_SCALE_SIGMA: f64 = 0.2;

impl Default for LearnOptions {
    fn default() -> Self {
        LearnOptions {
            sample_seed: 0,
            cardinality_alpha: 0.5,
            split_alpha: 0.5,
            geometry_std_floor: 0.05,
            geometry_std_floor_abs: 1e-3,
            vertical_bandwidth_m: 0.075,
            ground_bandwidth_factor: 0.2,
            ground_bandwidth_floor_m: 0.01,
            overlap_bandwidth: 0.05,
            spatial_density_floor: 1e-3,
            unknown_false_rate: default_unknown_false_rate(),
            max_spatial_exemplars: default_max_spatial_exemplars(),
            geometry_components: 4,
            author_scale_sigma: None,
        }
    }
}

impl LearnOptions {
    /// The bandwidths of a layout exemplar with ground-plane bandwidth `ground`.
    pub fn bandwidth_row(&self, ground: f64) -> [f64; LAYOUT_DIMS] {
        let (v, r) = (self.vertical_bandwidth_m, self.overlap_bandwidth);
        [v, v, v, ground, ground, r, r]
    }
}
