//! Which grammar a room gets when several compete (`--grammar auto`): the one whose parse
//! of it has the lowest [`selection_energy`](super::unknown::selection_energy). A full parse
//! under each of seven embedded grammars costs seven parses a room; a shortlist first ranks
//! the grammars by how well their shapes alone explain the room's meshes
//! ([`shape_score`], no parse), and only the best few are parsed in full
//! (`docs/algorithm.md`, "Rooms", "A shortlist of grammars").

use rayon::prelude::*;

use crate::descriptor::{sample_scene, shape_descriptor, LeafSamples};
use crate::grammar::{Grammar, LabelKind};
use crate::scene::Scene;

/// Grammars parsed in full after the shape ranking, by default. On 24 held-out realistic
/// rooms of six types, the grammar that full parses under all seven choose ranked first
/// in 23 and second in one (a living room): two give each of them, and the 20 rooms of 5
/// held-out houses, the parse all seven give, for two full parses instead of seven.
pub const DEFAULT_SHORTLIST: usize = 2;

/// A grammar ranked below the first is parsed in full, by default, only while its shape
/// score is within this many nats a mesh of the first's. Of 68 held-out realistic rooms
/// parsed under their three best-ranked grammars, the second won 8, trailing by at most
/// 2.15 nats a mesh, and the third none; most bedrooms, kitchens, bathrooms, classrooms
/// and libraries lead by more (`docs/algorithm.md`, "A shortlist of grammars").
pub const DEFAULT_SHORTLIST_MARGIN: f64 = 4.0;

/// Which grammars, of those the shape ranking orders, are parsed in full.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Shortlist {
    /// At most this many, of the highest shape scores; 0 parses every grammar, whatever
    /// the margin.
    pub keep: usize,
    /// Past the first, only those whose score trails the first's by less than this many
    /// nats a mesh; infinite keeps `keep` whatever the scores.
    pub margin: f64,
}

impl Default for Shortlist {
    fn default() -> Self {
        Shortlist { keep: DEFAULT_SHORTLIST, margin: DEFAULT_SHORTLIST_MARGIN }
    }
}

/// How well `g`'s shapes explain `scene` without parsing it: Σ over leaves of the best
/// log-likelihood of the leaf's shape under any object or part label of the grammar, or
/// under its clutter mixture where that is higher (as the selection energy counts an
/// object left unknown, so one out-of-vocabulary mesh cannot decide the ranking). Part
/// labels count because real exports are split into parts: by object labels alone a
/// kitchen's cabinet doors look like nothing in the kitchen grammar. Each shape as it
/// is, at no author scale (as the selection energy charges it, `unknown.rs`): read at
/// its best scale, a living room's leaves ranked the bedroom and library grammars first.
pub fn shape_score(g: &Grammar, samples: &[LeafSamples]) -> f64 {
    let labels: Vec<usize> =
        (0..g.labels.len()).filter(|&l| matches!(g.labels[l].kind, LabelKind::Object | LabelKind::Part)).collect();
    let per_leaf: Vec<f64> = (0..samples.len())
        .into_par_iter()
        .map(|leaf| {
            let d = shape_descriptor(samples, &[leaf]);
            let best = labels.iter().map(|&l| g.geometry[l].log_pdf(&d)).fold(f64::NEG_INFINITY, f64::max);
            g.null.as_ref().map_or(best, |null| best.max(null.log_pdf_as_clutter(&d)))
        })
        .collect();
    // Summed in leaf order, so the score is the same whatever the thread count.
    per_leaf.iter().sum()
}

/// The indices (ascending) of the grammars `list` keeps on `scene`: the `keep` of highest
/// [`shape_score`] (the first on ties), of them past the first only those within the
/// margin; every grammar when `keep` is 0, or at least their number with no margin.
/// `room` prefixes the progress phase.
pub fn shortlist(grammars: &[&Grammar], scene: &Scene, list: Shortlist, room: &str) -> Vec<usize> {
    if grammars.len() <= 1 || list.keep == 0 || (list.keep >= grammars.len() && list.margin == f64::INFINITY) {
        return (0..grammars.len()).collect();
    }
    crate::progress::phase(&format!("{room}ranking {} grammars", grammars.len()));
    // Grammars learned with one sampling seed (the embedded ones) share the samples.
    let mut sampled: Vec<(u64, Vec<LeafSamples>)> = Vec::new();
    let mut ranked: Vec<(f64, usize)> = grammars
        .iter()
        .enumerate()
        .map(|(i, g)| {
            let seed = g.options.sample_seed;
            let at = sampled.iter().position(|(s, _)| *s == seed).unwrap_or_else(|| {
                sampled.push((seed, sample_scene(scene, seed)));
                sampled.len() - 1
            });
            (shape_score(g, &sampled[at].1), i)
        })
        .collect();
    ranked.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
    let best = ranked[0].0;
    let meshes = scene.leaves.len().max(1) as f64;
    let mut kept: Vec<usize> = ranked
        .into_iter()
        .take(list.keep)
        .enumerate()
        .take_while(|&(k, (score, _))| k == 0 || list.margin == f64::INFINITY || (best - score) / meshes < list.margin)
        .map(|(_, (_, i))| i)
        .collect();
    kept.sort_unstable();
    kept
}
