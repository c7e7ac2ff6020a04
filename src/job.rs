//! One parse job, as the CLI, the Python module and batch runs all do it: choose the
//! grammar (a file, an embedded default, or the default with the lowest energy), run the
//! method, and return the winning grammar with its parse.

use std::path::PathBuf;

use crate::grammar::{self, file, Grammar, GrammarError, LearnOptions, TermMask};
use crate::limits::Limits;
use crate::parse::exact::exact_parse;
use crate::parse::{mark_confidence, mark_unknown, parse_with_structure, score, DpOptions, Parse, ParseError};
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

/// Parsing method (paper Sec. 6.2).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Method {
    /// Hierarchical grammar, candidate groups and DP: the paper's method.
    Hierarchical,
    /// The DP with a flat grammar (axiom → objects).
    Flat,
    /// Each leaf labeled by its geometry term alone.
    ShapeOnly,
    /// Exhaustive search of every hierarchy (scenes of at most 10 leaves), the reference
    /// the DP is measured against.
    Exact,
}

impl Method {
    /// The name written in hierarchy files.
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
        [Method::Hierarchical, Method::Flat, Method::ShapeOnly, Method::Exact].into_iter().find(|m| m.name() == name)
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
        GrammarSource::Auto => defaults::scene_types().into_iter().map(|t| Ok(embedded(t)??)).collect::<Result<_, JobError>>()?,
    })
}

/// Runs the job on a scene with already-loaded grammars.
pub fn run_with(job: &ParseJob, grammars: Vec<Grammar>, scene: &Scene) -> Result<(Grammar, Parse), JobError> {
    if job.method == Method::Flat && !matches!(job.grammar, GrammarSource::File(_)) {
        return Err(JobError::BadGrammarChoice("the flat method needs a flat grammar file (scenegrammar train --flat)".into()));
    }
    let dp = DpOptions { max_memory: Some(job.limits.max_memory), ..job.dp };
    let mut best: Option<(Grammar, Parse)> = None;
    let n = grammars.len();
    for (i, mut g) in grammars.into_iter().enumerate() {
        crate::progress::phase(&if n > 1 { format!("parsing as {} ({}/{n})", g.name(g.axiom), i + 1) } else { "parsing".into() });
        g.terms = job.terms;
        let p = match job.method {
            Method::ShapeOnly => baseline::shape_only(&g, scene),
            Method::Exact => exact_parse(&g, scene)?,
            Method::Hierarchical | Method::Flat => parse_with_structure(&g, scene, &dp)?,
        };
        if best.as_ref().is_none_or(|(_, b)| p.energy.total() < b.energy.total()) {
            best = Some((g, p));
        }
    }
    let (g, mut p) = best.ok_or_else(|| JobError::BadGrammarChoice("no grammar to parse with".into()))?;
    crate::progress::stage("confidence", 0);
    mark_unknown(&g, scene, &mut p, job.dp.unknown);
    mark_confidence(&g, scene, &mut p, job.min_confidence);
    Ok((g, p))
}

/// Learns a grammar from annotated scenes (the `train` command and `engine.train`): the
/// flat baseline's from the annotations flattened, and with `calibrate` its confidence
/// calibrated on held-out training scenes (`calibrate.rs`) when there are at least two.
pub fn train(
    scenes: &[Scene],
    scene_type: Option<&str>,
    flat: bool,
    options: &LearnOptions,
    calibrate: bool,
) -> Result<Grammar, GrammarError> {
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

/// Loads the grammars and runs the job.
pub fn run(job: &ParseJob, scene: &Scene) -> Result<(Grammar, Parse), JobError> {
    run_with(job, load_grammar(&job.grammar)?, scene)
}

/// The energy of a given hierarchy of `scene` under `g`, term by term (the `energy`
/// command and `engine.energy`): the tree must be a valid parse under the grammar.
pub fn score_hierarchy(g: &Grammar, scene: &Scene, tree: &Node) -> Result<Parse, GrammarError> {
    let tree = g.parse_node(tree)?;
    g.validate(&tree, scene.leaves.len())?;
    Ok(score(g, scene, tree))
}
