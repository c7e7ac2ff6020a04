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

/// How well `g`'s shapes explain `scene` without parsing it: Σ over leaves of the best
/// log-likelihood of the leaf's shape under any object or part label of the grammar, or
/// under its clutter mixture where that is higher (as the selection energy counts an
/// object left unknown, so one out-of-vocabulary mesh cannot decide the ranking). Part
/// labels count because real exports are split into parts: by object labels alone a
/// kitchen's cabinet doors look like nothing in the kitchen grammar.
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

/// The indices (ascending) of the `keep` grammars of highest [`shape_score`] on `scene`
/// (the first on ties); every grammar when `keep` is 0 or at least their number. `room`
/// prefixes the progress phase.
pub fn shortlist(grammars: &[&Grammar], scene: &Scene, keep: usize, room: &str) -> Vec<usize> {
    if keep == 0 || keep >= grammars.len() {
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
    let mut kept: Vec<usize> = ranked.into_iter().take(keep).map(|(_, i)| i).collect();
    kept.sort_unstable();
    kept
}
