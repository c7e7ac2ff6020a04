//! One file's conversion, the one pipeline behind batch workers, the Python API and Dask
//! tasks: read the stage into a scene, parse it, write the labeled stage. The usd-core
//! side is a [`SceneIo`]: the bridge process in the CLI crate (`bridge.rs`), usd-core
//! itself in a Python process in the binding crate.

use std::path::{Path, PathBuf};
use std::time::Instant;

use serde::{Deserialize, Serialize};

use crate::grammar::Grammar;
use crate::guard::{GuardError, Protected};
use crate::interchange::hierarchy::{self, HierarchyFile};
use crate::job::{self, JobError, ParseJob};
use crate::limits::Limits;
use crate::scene::Scene;

/// Reading a stage into the engine's scene and writing the labeled stage back.
pub trait SceneIo {
    /// What [`SceneIo::author`] needs of the read besides the scene (the bridge's leaves
    /// file, the in-process leaves document), so the stage is not read twice.
    type Read;

    /// Reads `input` for a parse, refusing what is over `limits` where it can tell
    /// before reading all of it.
    fn read(&self, input: &Path, limits: &Limits) -> Result<Opened<Self::Read>, ConvertError>;

    /// Writes `output`, complete or not at all: `stage` with `hierarchy`'s nodes as
    /// labeled prims, sublayering it unless `self_contained`.
    fn author(
        &self,
        stage: &Path,
        read: &Self::Read,
        hierarchy: &HierarchyFile,
        output: &Path,
        self_contained: bool,
    ) -> Result<(), ConvertError>;
}

/// An input, read.
pub struct Opened<R> {
    /// Its scene.
    pub scene: Scene,
    /// The stage a labeled output is authored over: the input itself, or the stage a
    /// leaves file was exported from (none if it records none).
    pub stage: Option<PathBuf>,
    /// The files the stage depends on (its layers), which no output may replace.
    pub depends_on: Vec<PathBuf>,
    /// What authoring needs.
    pub read: R,
}

/// How a conversion writes its output.
#[derive(Debug, Clone, Copy, Default)]
pub struct Options {
    /// A labeled stage that holds the input's prims instead of sublayering the input.
    pub self_contained: bool,
    /// Seconds of reading and parsing in the hierarchy (`timing`), which makes a
    /// hierarchy file differ run to run; a labeled stage never holds them.
    pub timing: bool,
}

/// Why a conversion failed; the message names the file.
#[derive(Debug, thiserror::Error)]
pub enum ConvertError {
    /// Reading or writing the stage failed (the [`SceneIo`]'s own error, kept whole so a
    /// Python caller gets its exception back).
    #[error(transparent)]
    Io(Box<dyn std::error::Error + Send + Sync>),
    /// The engine failed on this scene.
    #[error("{path}: {error}")]
    Engine {
        /// The input.
        path: String,
        /// The engine's error (not a `source`: the message already holds it once).
        error: JobError,
    },
    /// The output would replace the input or a file it depends on.
    #[error(transparent)]
    Guard(#[from] GuardError),
    /// The scene is over a per-file limit.
    #[error("{path}: {error}")]
    OverLimit {
        /// The input.
        path: String,
        /// The limit.
        error: crate::limits::OverLimit,
    },
    /// A temporary folder could not be made.
    #[error("cannot create a temporary folder: {0}")]
    Temp(std::io::Error),
    /// A leaves file to be authored as a stage names no stage it came from.
    #[error("{0}: records no source stage to author from")]
    NoStage(String),
    /// The hierarchy file could not be written.
    #[error(transparent)]
    Write(#[from] crate::interchange::InterchangeError),
}

impl ConvertError {
    /// A [`SceneIo`]'s failure.
    pub fn io(e: impl std::error::Error + Send + Sync + 'static) -> ConvertError {
        ConvertError::Io(Box::new(e))
    }
}

/// Seconds per phase of one conversion.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct PhaseSecs {
    /// usd-core open and export to leaves.
    pub export_secs: f64,
    /// The engine: grammar choice and parse.
    pub engine_secs: f64,
    /// usd-core authoring of the labeled stage.
    pub author_secs: f64,
}

/// What a conversion wrote.
#[derive(Debug, Clone)]
pub struct Converted {
    /// The parse, as the output holds it.
    pub hierarchy: HierarchyFile,
    /// Rooms parsed (1 unless the stage holds several).
    pub rooms: usize,
    /// The input layer a labeled stage names (it sublayers it by relative path); none
    /// for a self-contained or usdz output, or a hierarchy file.
    pub depends_on: Vec<PathBuf>,
    /// Seconds per phase.
    pub phases: PhaseSecs,
}

/// Converts `input` to `output` with already-loaded grammars: a labeled stage, or the
/// hierarchy file for a `.json` output. The output may not replace the input, the stage
/// it is authored over, or any layer they depend on.
pub fn convert<Io: SceneIo>(
    input: &Path,
    output: &Path,
    job: &ParseJob,
    grammars: Vec<Grammar>,
    io: &Io,
    options: Options,
) -> Result<Converted, ConvertError> {
    let mut protected = Protected::inputs([input]);
    protected.check(output)?;
    let t0 = Instant::now();
    crate::progress::phase(&format!("reading {}", input.display()));
    let Opened { mut scene, stage, depends_on, read } = io.read(input, &job.limits)?;
    for dep in depends_on.iter().chain(&stage) {
        protected.add_dependency(dep, input);
    }
    protected.check(output)?;
    let path = || input.display().to_string();
    job.limits.check_scene(&scene).map_err(|error| ConvertError::OverLimit { path: path(), error })?;
    let stage = stage.ok_or_else(|| ConvertError::NoStage(path()));
    if let Ok(s) = &stage {
        scene.source.path.get_or_insert_with(|| s.display().to_string());
    }
    let t1 = Instant::now();
    let parsed = job::run_rooms(job, grammars, &scene).map_err(|error| ConvertError::Engine { path: path(), error })?;
    let t2 = Instant::now();
    let timing = options.timing.then(|| {
        let secs = |name: &str, d: std::time::Duration| (name.to_owned(), d.as_secs_f64());
        std::collections::BTreeMap::from([secs("read_secs", t1 - t0), secs("parse_secs", t2 - t1)])
    });
    let h = job::wire::rooms_to_wire(&parsed, &scene, job.method.name(), timing);
    crate::progress::phase(&format!("writing {}", output.display()));
    let json = output.extension().is_some_and(|e| e.eq_ignore_ascii_case("json"));
    let usdz = output.extension().is_some_and(|e| e.eq_ignore_ascii_case("usdz"));
    let depends_on = if json {
        hierarchy::write(output, &h)?;
        Vec::new()
    } else {
        let stage = stage?;
        io.author(&stage, &read, &h, output, options.self_contained)?;
        if options.self_contained || usdz {
            Vec::new()
        } else {
            vec![crate::guard::absolute(&stage)]
        }
    };
    let t3 = Instant::now();
    Ok(Converted {
        hierarchy: h,
        rooms: parsed.rooms.len(),
        depends_on,
        phases: PhaseSecs {
            export_secs: (t1 - t0).as_secs_f64(),
            engine_secs: (t2 - t1).as_secs_f64(),
            author_secs: (t3 - t2).as_secs_f64(),
        },
    })
}

/// Whether a path names a USD stage by its extension.
pub fn is_usd(path: &Path) -> bool {
    matches!(
        path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase).as_deref(),
        Some("usd" | "usda" | "usdc" | "usdz")
    )
}
