//! One file's conversion, as a batch worker process runs it: export through the usd-core
//! bridge, parse with the engine, author the labeled stage (which the bridge writes to a
//! temporary file and renames, so the output is complete or absent). A worker converts
//! file after file ([`serve`]), its grammars loaded and its bridge started once.

use std::io::{BufRead, Write};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, PoisonError};
use std::time::Instant;

use serde::{Deserialize, Serialize};

use super::report::PhaseSecs;
use crate::bridge::{Bridge, BridgeError};
use crate::grammar::Grammar;
use crate::guard::{GuardError, Protected};
use crate::interchange::hierarchy::{self, HNode, HierarchyFile};
use crate::interchange::{leaves, InterchangeError};
use crate::job::{self, JobError, ParseJob};

/// What a worker prints on stdout (one JSON line) after a conversion.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WorkerSummary {
    /// The root label.
    pub scene_type: String,
    /// Leaves parsed.
    pub leaves: usize,
    /// Distinct labels below the root, sorted.
    pub labels: Vec<String>,
    /// Total energy.
    pub energy: f64,
    /// Seconds per phase.
    pub phases: PhaseSecs,
    /// The input layer the output names (it sublayers the input by relative path), or
    /// none for a self-contained or usdz output.
    pub depends_on: Vec<PathBuf>,
}

/// One file for a worker: a JSON line on its stdin.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WorkerRequest {
    /// The input stage.
    pub input: PathBuf,
    /// The output stage.
    pub output: PathBuf,
}

/// A worker's answer for one file: a JSON line on its stdout.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WorkerReply {
    /// The conversion, or why it failed (the message names the file).
    pub result: Result<WorkerSummary, String>,
    /// The bridge's warnings about this file, each once.
    pub warnings: Vec<String>,
    /// The largest resident set of the worker and its bridge during this file, where the
    /// kernel lets a process's peak be reset (`/proc/PID/clear_refs`); else since start.
    pub peak_memory_bytes: Option<u64>,
}

/// Why a conversion failed; the message names the file.
#[derive(Debug, thiserror::Error)]
pub enum WorkerError {
    /// The bridge refused or failed.
    #[error(transparent)]
    Bridge(#[from] BridgeError),
    /// A leaves or hierarchy file could not be read or written.
    #[error(transparent)]
    Interchange(#[from] InterchangeError),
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

/// Distinct labels below the root of a hierarchy, sorted.
pub fn labels_below_root(root: &HNode) -> Vec<String> {
    fn walk(n: &HNode, out: &mut std::collections::BTreeSet<String>) {
        for c in n.children.iter().flatten() {
            out.insert(c.label.clone());
            walk(c, out);
        }
    }
    let mut set = std::collections::BTreeSet::new();
    walk(root, &mut set);
    set.into_iter().collect()
}

/// Converts `input` to the labeled stage `output` with already-loaded grammars.
pub fn convert(
    input: &Path,
    output: &Path,
    job: &ParseJob,
    grammars: Vec<Grammar>,
    bridge: &Bridge,
    self_contained: bool,
) -> Result<WorkerSummary, WorkerError> {
    let mut protected = Protected::inputs([input]);
    protected.check(output)?;
    let tmp = tempfile::tempdir().map_err(WorkerError::Temp)?;
    let t0 = Instant::now();
    let stem = input.file_stem().unwrap_or_default().to_string_lossy();
    let exported = bridge.export(&[(input, &stem)], tmp.path(), Some(&job.limits))?.remove(0).map_err(BridgeError::from)?;
    for dep in &exported.depends_on {
        protected.add_dependency(dep, input);
    }
    protected.check(output)?;
    let leaves_file = exported.leaves;
    let mut scene = leaves::read_exported(&leaves_file, input)?;
    if scene.source.path.is_none() {
        scene.source.path = Some(input.display().to_string());
    }
    job.limits.check_scene(&scene).map_err(|error| WorkerError::OverLimit { path: input.display().to_string(), error })?;
    let t1 = Instant::now();
    let parsed = job::run_rooms(job, grammars, &scene)
        .map_err(|error| WorkerError::Engine { path: input.display().to_string(), error })?;
    // No timing in the file: outputs must be byte-identical run to run.
    let h: HierarchyFile = hierarchy::rooms_to_wire(&parsed, &scene, job.method.name(), None);
    let hfile = tmp.path().join("hierarchy.json");
    hierarchy::write(&hfile, &h)?;
    let t2 = Instant::now();
    bridge.author(input, &hfile, Some(&leaves_file), output, self_contained)?;
    let t3 = Instant::now();
    Ok(WorkerSummary {
        scene_type: h.root.label.clone(),
        leaves: h.stats.leaves,
        labels: labels_below_root(&h.root),
        energy: h.energy.total,
        depends_on: if self_contained || output.extension().is_some_and(|e| e.eq_ignore_ascii_case("usdz")) {
            Vec::new()
        } else {
            vec![crate::guard::absolute(input)]
        },
        phases: PhaseSecs {
            export_secs: (t1 - t0).as_secs_f64(),
            engine_secs: (t2 - t1).as_secs_f64(),
            author_secs: (t3 - t2).as_secs_f64(),
        },
    })
}

/// Converts the files of `requests` (JSON lines) one after another, a reply line each on
/// `replies`, until `requests` ends. A failed file is a reply, not the end of the worker.
pub fn serve(
    requests: impl BufRead,
    mut replies: impl Write,
    job: &ParseJob,
    grammars: &[Grammar],
    bridge: &Bridge,
    self_contained: bool,
) -> std::io::Result<()> {
    let sink = Arc::new(Mutex::new(Vec::new()));
    let bridge = bridge.clone().collect_warnings(Arc::clone(&sink));
    for line in requests.lines() {
        let line = line?;
        if line.trim().is_empty() {
            continue;
        }
        let result = match serde_json::from_str::<WorkerRequest>(&line) {
            Ok(r) => {
                let pids = [Some(std::process::id()), bridge.server_pid()];
                pids.iter().flatten().for_each(|&pid| reset_peak(pid));
                let result = convert(&r.input, &r.output, job, grammars.to_vec(), &bridge, self_contained);
                let peak = [Some(std::process::id()), bridge.server_pid()]
                    .into_iter()
                    .flatten()
                    .filter_map(|pid| crate::bridge::resident_bytes(pid).map(|(_, peak)| peak))
                    .max();
                (result.map_err(|e| e.to_string()), peak)
            }
            Err(e) => (Err(format!("batch-worker: bad request {line:?}: {e}")), None),
        };
        let warnings = std::mem::take(&mut *sink.lock().unwrap_or_else(PoisonError::into_inner));
        let reply = WorkerReply { result: result.0, warnings, peak_memory_bytes: result.1 };
        writeln!(replies, "{}", serde_json::to_string(&reply).map_err(std::io::Error::other)?)?;
        replies.flush()?;
    }
    Ok(())
}

/// Starts a process's peak resident set afresh (`VmHWM`), so that the next reading is of
/// one file; a kernel that refuses leaves the peak since the process started.
fn reset_peak(pid: u32) {
    let _ = std::fs::write(format!("/proc/{pid}/clear_refs"), "5");
}
