//! One parse job, as the CLI, the Python module and batch runs all do it: choose the
//! grammar (a file, an embedded default, or the default with the lowest energy), run the
//! method, and return the winning grammar with its parse ([`wire`]: as the hierarchy file).

pub mod wire;

use std::path::PathBuf;

use rayon::prelude::*;

use crate::descriptor::{sample_scene, LeafSamples};
use crate::grammar::{self, file, Grammar, GrammarError, LearnOptions, TermMask};
use crate::limits::Limits;
use crate::parse::exact::exact_parse;
use crate::parse::rooms::{annotated_rooms, find_rooms, RoomOptions, HOUSE};
use crate::parse::select;
use crate::parse::structure::parse_with_structure_sampled;
use crate::parse::unknown::{mark_unknown_sampled, selection_energy_sampled};
use crate::parse::{mark_confidence_sampled, parse_with_structure, score, DpOptions, Parse, ParseError};
use crate::scene::{Node, Scene};
use crate::{baseline, defaults};

/// Where the grammar comes from.
#[derive(Debug, Clone, PartialEq)]
pub enum GrammarSource {
    /// A grammar file.
    File(PathBuf),
    /// The embedded grammar of a scene type.
    SceneType(String),
    /// Every embedded grammar; the parse with the lowest energy wins.
    Auto,
}

/// Parsing method (paper Sec. 6.2): the one list of them. The command line's values and
/// help come from it (`clap` feature), the hierarchy file's `method` from [`Method::name`],
/// and every caller runs one through [`Method::parse`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum Method {
    /// The paper's method: hierarchical grammar, candidate groups and DP.
    Hierarchical,
    /// Baseline: DP with the flat grammar.
    Flat,
    /// Baseline: each leaf labeled by its geometry term alone.
    ShapeOnly,
    /// Exhaustive search over every hierarchy (at most 10 leaves): the DP's reference.
    Exact,
}

impl Method {
    /// Every method, in the order of the list.
    pub const ALL: [Method; 4] = [Method::Hierarchical, Method::Flat, Method::ShapeOnly, Method::Exact];

    /// The name written in hierarchy files and taken on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Method::Hierarchical => "hierarchical",
            Method::Flat => "flat",
            Method::ShapeOnly => "shape-only",
            Method::Exact => "exact",
        }
    }

    /// Parses a method name as written in hierarchy files and on the command line.
    pub fn from_name(name: &str) -> Option<Method> {
        Method::ALL.into_iter().find(|m| m.name() == name)
    }

    /// Parses `scene` with `g` (for [`Method::Flat`], a flat grammar), before objects are
    /// left unknown and confidences marked.
    pub fn parse(self, g: &Grammar, scene: &Scene, dp: &DpOptions) -> Result<Parse, ParseError> {
        match self {
            Method::ShapeOnly => Ok(baseline::shape_only(g, scene)),
            Method::Exact => exact_parse(g, scene),
            Method::Hierarchical | Method::Flat => parse_with_structure(g, scene, dp),
        }
    }

    /// [`Method::parse`] on the scene's samples, already drawn with the grammar's seed.
    fn parse_sampled(self, g: &Grammar, scene: &Scene, samples: &[LeafSamples], dp: &DpOptions) -> Result<Parse, ParseError> {
        match self {
            Method::Hierarchical | Method::Flat => parse_with_structure_sampled(g, scene, samples, dp),
            // The baselines draw their own.
            Method::ShapeOnly | Method::Exact => self.parse(g, scene, dp),
        }
    }

    /// Whether several grammars' parses are ranked before parsing ([`select::shortlist`]).
    fn ranks_grammars(self) -> bool {
        matches!(self, Method::Hierarchical | Method::Flat)
    }
}

/// Why a job failed.
#[derive(Debug, thiserror::Error)]
pub enum JobError {
    /// The grammar could not be loaded.
    #[error(transparent)]
    Grammar(#[from] GrammarError),
    /// The scene could not be parsed.
    #[error(transparent)]
    Parse(#[from] ParseError),
    /// The grammar source names nothing usable.
    #[error("{0}")]
    BadGrammarChoice(String),
}

/// A parse job's settings.
#[derive(Debug, Clone)]
pub struct ParseJob {
    /// The grammar.
    pub grammar: GrammarSource,
    /// The method.
    pub method: Method,
    /// DP settings.
    pub dp: DpOptions,
    /// Energy terms in use.
    pub terms: TermMask,
    /// Per-file limits; the parse holds at most `limits.max_memory`.
    pub limits: Limits,
    /// Nodes less confident than this are written `unknown` (`parse/confidence.rs`).
    pub min_confidence: Option<f64>,
    /// With several grammars, which (of the highest shape scores) a room is parsed with
    /// in full (`parse/select.rs`).
    pub shortlist: select::Shortlist,
}

impl Default for ParseJob {
    fn default() -> Self {
        ParseJob {
            grammar: GrammarSource::Auto,
            method: Method::Hierarchical,
            dp: DpOptions::default(),
            terms: TermMask::default(),
            limits: Limits::default(),
            min_confidence: None,
            shortlist: select::Shortlist::default(),
        }
    }
}

/// Loads a grammar file, or the embedded grammar of that name.
pub fn load_grammar(source: &GrammarSource) -> Result<Vec<Grammar>, JobError> {
    let embedded = |t: &str| {
        defaults::grammar(t).ok_or_else(|| {
            JobError::BadGrammarChoice(format!(
                "no embedded grammar for scene type {t:?} (embedded: {})",
                defaults::scene_types().join(", ")
            ))
        })
    };
    Ok(match source {
        GrammarSource::File(p) => vec![file::load(p)?],
        GrammarSource::SceneType(t) => vec![embedded(t)??],
        // Seven JSON documents of 1-4 MB: read side by side, kept in their order.
        GrammarSource::Auto => {
            defaults::scene_types().into_par_iter().map(|t| Ok(embedded(t)??)).collect::<Result<_, JobError>>()?
        }
    })
}

/// Runs the job on a scene with already-loaded grammars: the grammar whose parse has the
/// lowest energy, with that parse.
pub fn run_with(job: &ParseJob, grammars: Vec<Grammar>, scene: &Scene) -> Result<(Grammar, Parse), JobError> {
    let mut grammars = prepared(job, grammars)?;
    let (best, parse) = best_parse(job, &grammars, scene, "")?;
    Ok((grammars.swap_remove(best), parse))
}

/// A parse of a stage cut into rooms (`parse/rooms.rs`): each room's leaves (indices into
/// the whole scene, ascending), the grammar that parsed it and its parse (over the room's
/// leaves, in that order). One room when the stage is not a floor of several.
pub struct RoomsParse {
    /// The grammars the job could choose from.
    pub grammars: Vec<Grammar>,
    /// The rooms, in the order of their first leaf.
    pub rooms: Vec<RoomParse>,
}

/// One room of a [`RoomsParse`].
pub struct RoomParse {
    /// Its leaves in the whole scene, ascending.
    pub leaves: Vec<usize>,
    /// Index of its grammar in [`RoomsParse::grammars`].
    pub grammar: usize,
    /// Its parse, over `scene.subset(&leaves)`.
    pub parse: Parse,
}

/// Runs the job on a stage that may hold several rooms: the rooms are found from its
/// floors (`parse/rooms.rs`) and each parsed on its own, by the grammar of lowest energy
/// on it (the given one, or the embedded of every type). Rooms are parsed in parallel;
/// each room's parse is the one it would get alone, whatever the thread count.
pub fn run_rooms(job: &ParseJob, grammars: Vec<Grammar>, scene: &Scene) -> Result<RoomsParse, JobError> {
    let grammars = prepared(job, grammars)?;
    let rooms = match job.method {
        Method::Exact => vec![(0..scene.leaves.len()).collect()],
        _ => find_rooms(scene, &RoomOptions::default()),
    };
    let n = rooms.len();
    if n == 1 {
        let (grammar, parse) = best_parse(job, &grammars, scene, "")?;
        let leaves = (0..scene.leaves.len()).collect();
        return Ok(RoomsParse { grammars, rooms: vec![RoomParse { leaves, grammar, parse }] });
    }
    let parsed = rooms
        .into_par_iter()
        .enumerate()
        .map(|(i, leaves)| {
            let (grammar, parse) = best_parse(job, &grammars, &scene.subset(&leaves), &format!("room {}/{n}: ", i + 1))?;
            Ok(RoomParse { leaves, grammar, parse })
        })
        .collect::<Result<Vec<_>, JobError>>()?;
    Ok(RoomsParse { grammars, rooms: parsed })
}

/// The grammars with the job's energy terms, checked against its method.
fn prepared(job: &ParseJob, mut grammars: Vec<Grammar>) -> Result<Vec<Grammar>, JobError> {
    if job.method == Method::Flat && !matches!(job.grammar, GrammarSource::File(_)) {
        return Err(JobError::BadGrammarChoice("the flat method needs a flat grammar file (scenegrammar train --flat)".into()));
    }
    if grammars.is_empty() {
        return Err(JobError::BadGrammarChoice("no grammar to parse with".into()));
    }
    for g in &mut grammars {
        g.terms = job.terms;
    }
    Ok(grammars)
}

/// The index of the grammar whose parse of `scene` has the lowest energy (of several, the
/// lowest `selection_energy`: objects left unknown explained by each grammar's null
/// model), with that parse, its unknown objects and (but for shape-only) its confidences
/// marked. `room` prefixes the progress phases.
fn best_parse(job: &ParseJob, grammars: &[Grammar], scene: &Scene, room: &str) -> Result<(usize, Parse), JobError> {
    let dp = DpOptions { max_memory: Some(job.limits.max_memory), ..job.dp };
    let mut best: Option<(usize, Parse, f64)> = None;
    let n = grammars.len();
    let shortlist = if job.method.ranks_grammars() {
        select::shortlist(&grammars.iter().collect::<Vec<_>>(), scene, job.shortlist, room)
    } else {
        (0..n).collect()
    };
    // The scene's samples, drawn once per seed: every step below reads them.
    let mut drawn: Vec<(u64, Vec<LeafSamples>)> = Vec::new();
    for (k, &i) in shortlist.iter().enumerate() {
        let g = &grammars[i];
        crate::progress::phase(&if n > 1 {
            format!("{room}parsing as {} ({}/{})", g.name(g.axiom), k + 1, shortlist.len())
        } else {
            format!("{room}parsing")
        });
        let samples = drawn_once(&mut drawn, scene, g.options.sample_seed);
        let mut p = job.method.parse_sampled(g, scene, samples, &dp)?;
        mark_unknown_sampled(g, samples, &mut p, job.dp.unknown);
        let e = if n > 1 { selection_energy_sampled(g, samples, &p) } else { p.energy.total() };
        if best.as_ref().is_none_or(|(_, _, b)| e < *b) {
            best = Some((i, p, e));
        }
    }
    let (i, mut p, _) = best.expect("at least one grammar");
    let g = &grammars[i];
    // Shape-only labels leaves one by one: its tree is not a parse under the grammar's
    // rules, which the confidence's changes of a parse need.
    if job.method != Method::ShapeOnly {
        crate::progress::stage("confidence", 0);
        mark_confidence_sampled(g, drawn_once(&mut drawn, scene, g.options.sample_seed), &mut p, job.min_confidence);
    }
    Ok((i, p))
}

/// The scene's samples under `seed`, drawn the first time they are asked for.
fn drawn_once<'a>(drawn: &'a mut Vec<(u64, Vec<LeafSamples>)>, scene: &Scene, seed: u64) -> &'a [LeafSamples] {
    let k = match drawn.iter().position(|(s, _)| *s == seed) {
        Some(k) => k,
        None => {
            drawn.push((seed, sample_scene(scene, seed)));
            drawn.len() - 1
        }
    };
    &drawn[k].1
}

/// Learns a grammar from annotated scenes (the `train` command and `engine.train`), the
/// rooms of an annotated house each a scene of its own: the flat baseline's from the
/// annotations flattened, and with `calibrate` its confidence calibrated on held-out
/// training scenes (`calibrate.rs`) when there are at least two.
pub fn train(
    scenes: &[Scene],
    scene_type: Option<&str>,
    flat: bool,
    options: &LearnOptions,
    calibrate: bool,
) -> Result<Grammar, GrammarError> {
    // A house's rooms are learned from as scenes of their own.
    let rooms: Vec<Scene>;
    let scenes = if scenes.iter().any(|s| s.truth.as_ref().is_some_and(|t| t.label == HOUSE)) {
        rooms = scenes.iter().cloned().flat_map(annotated_rooms).collect();
        &rooms
    } else {
        scenes
    };
    let flattened: Vec<Scene>;
    let scenes = if flat {
        flattened = scenes.iter().map(baseline::flatten_scene).collect();
        &flattened
    } else {
        scenes
    };
    let mut g = grammar::learn(scenes, scene_type, options)?;
    let used: Vec<&Scene> = scenes.iter().filter(|s| g.trained_on.contains(&s.id)).collect();
    if calibrate && used.len() >= 2 {
        g.calibration = Some(crate::calibrate::calibrate(&used, options, &DpOptions::default())?);
    }
    Ok(g)
}

/// The energy of a given hierarchy of `scene` under `g`, term by term (the `energy`
/// command and `engine.energy`): the tree must be a valid parse under the grammar.
pub fn score_hierarchy(g: &Grammar, scene: &Scene, tree: &Node) -> Result<Parse, GrammarError> {
    let tree = g.parse_node(tree)?;
    g.validate(&tree, scene.leaves.len())?;
    Ok(score(g, scene, tree))
}

#[cfg(test)]
mod tests {
    use super::Method;

    /// Every `"method": {"enum": [...]}` of a JSON schema.
    fn method_enums(schema: &serde_json::Value, out: &mut Vec<Vec<String>>) {
        match schema {
            serde_json::Value::Object(map) => {
                if let Some(values) = map.get("method").and_then(|m| m.get("enum")).and_then(|e| e.as_array()) {
                    out.push(values.iter().filter_map(|v| v.as_str().map(str::to_owned)).collect());
                }
                map.values().for_each(|v| method_enums(v, out));
            }
            serde_json::Value::Array(items) => items.iter().for_each(|v| method_enums(v, out)),
            _ => {}
        }
    }

    /// The schemas list the methods of [`Method::ALL`], so a method added there and not to
    /// them (or the other way round) fails here rather than in a user's validator.
    #[test]
    fn the_schemas_name_every_method_and_no_other() {
        let ours: Vec<String> = Method::ALL.iter().map(|m| m.name().to_owned()).collect();
        let schemas = [
            (include_str!("../../../../schemas/hierarchy.schema.json"), vec!["truth"]),
            (include_str!("../../../../schemas/cli-result.schema.json"), vec![]),
        ];
        for (text, extra) in schemas {
            let mut found = Vec::new();
            method_enums(&serde_json::from_str(text).unwrap(), &mut found);
            assert_eq!(found.len(), 1, "one method enum a schema");
            let expected: Vec<String> = ours.iter().cloned().chain(extra.iter().map(|s| s.to_string())).collect();
            assert_eq!(found[0], expected);
        }
        for m in Method::ALL {
            assert_eq!(Method::from_name(m.name()), Some(m));
        }
    }
}
