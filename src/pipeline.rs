//! One file's conversion, the one pipeline behind batch workers, the Python API and Dask
//! tasks: read the stage into a scene, parse it, write the labeled stage. The usd-core
//! side is a [`SceneIo`]: the bridge process ([`crate::bridge::Bridge`]) in the binary,
//! usd-core itself in a Python process (`python.rs`).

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
    /// before reading all of it: the scene, the files the stage depends on (its layers,
    /// which no output may replace) and what authoring needs.
    fn read(&self, input: &Path, limits: &Limits) -> Result<(Scene, Vec<PathBuf>, Self::Read), ConvertError>;

    /// Writes `output`, complete or not at all: `input` with `hierarchy`'s nodes as
    /// labeled prims, sublayering it unless `self_contained`.
    fn author(
        &self,
        input: &Path,
        read: &Self::Read,
        hierarchy: &HierarchyFile,
        output: &Path,
        self_contained: bool,
    ) -> Result<(), ConvertError>;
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
    /// The input layer the output names (it sublayers the input by relative path), or
    /// none for a self-contained or usdz output.
    pub depends_on: Vec<PathBuf>,
    /// Seconds per phase.
    pub phases: PhaseSecs,
}

/// Converts `input` to the labeled stage `output` with already-loaded grammars. The
/// output may not replace the input or any layer it depends on.
pub fn convert<Io: SceneIo>(
    input: &Path,
    output: &Path,
    job: &ParseJob,
    grammars: Vec<Grammar>,
    io: &Io,
    self_contained: bool,
) -> Result<Converted, ConvertError> {
    let mut protected = Protected::inputs([input]);
    protected.check(output)?;
    let t0 = Instant::now();
    let (mut scene, depends_on, read) = io.read(input, &job.limits)?;
    for dep in &depends_on {
        protected.add_dependency(dep, input);
    }
    protected.check(output)?;
    if scene.source.path.is_none() {
        scene.source.path = Some(input.display().to_string());
    }
    let path = || input.display().to_string();
    job.limits.check_scene(&scene).map_err(|error| ConvertError::OverLimit { path: path(), error })?;
    let t1 = Instant::now();
    let parsed = job::run_rooms(job, grammars, &scene).map_err(|error| ConvertError::Engine { path: path(), error })?;
    // No timing in the output: outputs must be byte-identical run to run.
    let h = hierarchy::rooms_to_wire(&parsed, &scene, job.method.name(), None);
    let t2 = Instant::now();
    io.author(input, &read, &h, output, self_contained)?;
    let t3 = Instant::now();
    let usdz = output.extension().is_some_and(|e| e.eq_ignore_ascii_case("usdz"));
    Ok(Converted {
        hierarchy: h,
        depends_on: if self_contained || usdz { Vec::new() } else { vec![crate::guard::absolute(input)] },
        phases: PhaseSecs {
            export_secs: (t1 - t0).as_secs_f64(),
            engine_secs: (t2 - t1).as_secs_f64(),
            author_secs: (t3 - t2).as_secs_f64(),
        },
    })
}
