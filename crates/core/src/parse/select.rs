//! Which grammar a room gets when several compete (`--grammar auto`): the one whose parse
//! of it has the lowest [`selection_energy`]. A full parse under each of seven embedded
//! grammars costs seven parses a room; with a shortlist, every grammar first gets a quick
//! parse (the DP with narrower beams) and only those of the lowest quick selection
//! energies are parsed in full (`docs/algorithm.md`, "Rooms", "A shortlist of grammars").

use crate::grammar::Grammar;
use crate::scene::Scene;

use super::unknown::selection_energy;
use super::{mark_unknown, parse_with_structure, CandidateOptions, DpOptions};

/// Grammars parsed in full after the quick ranking, by default: all of them. A shortlist
/// of 2 gives every measured room the same parse, but the quick parse, refinement and
/// all, costs nearly a full one where a grammar fits badly: a held-out office took 248 s
/// with it against 232 s without (living rooms and kitchens 10-15 % less).
pub const DEFAULT_SHORTLIST: usize = 0;

/// The quick parse that ranks grammars: candidate beam 2 and label beam 4, the refinement
/// kept. Without the refinement a grammar whose objects come in many parts (a kitchen's
/// cabinets) is ranked by a DP parse that has not yet put its parts together: 2 of 8
/// held-out kitchens kept their own grammar first, against 7 of 8 with it.
pub fn quick_options(dp: &DpOptions) -> DpOptions {
    DpOptions {
        candidates: CandidateOptions { beam: dp.candidates.beam.min(2), ..dp.candidates },
        label_beam: Some(dp.label_beam.map_or(4, |k| k.min(4))),
        ..*dp
    }
}

/// The indices (ascending) of the `keep` grammars whose quick parse of `scene` has the
/// lowest selection energy; every grammar when `keep` is 0 or at least their number. A
/// grammar whose quick parse fails ranks last (its full parse reports why, if it comes
/// to that). `room` prefixes the progress phases.
pub fn shortlist(grammars: &[&Grammar], scene: &Scene, dp: &DpOptions, keep: usize, room: &str) -> Vec<usize> {
    if keep == 0 || keep >= grammars.len() {
        return (0..grammars.len()).collect();
    }
    let quick = quick_options(dp);
    let mut ranked: Vec<(f64, usize)> = grammars
        .iter()
        .enumerate()
        .map(|(i, g)| {
            crate::progress::phase(&format!("{room}ranking as {} ({}/{})", g.name(g.axiom), i + 1, grammars.len()));
            let energy = parse_with_structure(g, scene, &quick).map_or(f64::INFINITY, |mut p| {
                mark_unknown(g, scene, &mut p, dp.unknown);
                selection_energy(g, scene, &p)
            });
            (energy, i)
        })
        .collect();
    ranked.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    let mut kept: Vec<usize> = ranked.into_iter().take(keep).map(|(_, i)| i).collect();
    kept.sort_unstable();
    kept
}
