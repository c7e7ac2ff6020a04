//! A batch worker process: file after file ([`serve`]), each converted by
//! [`pipeline::convert`] through the usd-core bridge, the grammars loaded and the bridge
//! started once.

use std::io::{BufRead, Write};
use std::path::PathBuf;
use std::sync::{Arc, Mutex, PoisonError};

use serde::{Deserialize, Serialize};

use super::report::PhaseSecs;
use crate::bridge::Bridge;
use crate::grammar::Grammar;
use crate::interchange::hierarchy::HNode;
use crate::job::ParseJob;
use crate::pipeline::{self, Converted, Options};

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

impl WorkerSummary {
    /// The summary of a conversion, as a report record takes it.
    pub fn of(c: Converted) -> WorkerSummary {
        WorkerSummary {
            scene_type: c.hierarchy.root.label.clone(),
            leaves: c.hierarchy.stats.leaves,
            labels: labels_below_root(&c.hierarchy.root),
            energy: c.hierarchy.energy.total,
            phases: c.phases,
            depends_on: c.depends_on,
        }
    }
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
                // This process and its bridge (started by the first file, restarted if it died).
                let pids = || [Some(std::process::id()), bridge.server_pid()].into_iter().flatten();
                pids().for_each(reset_peak);
                let result = pipeline::convert(
                    &r.input,
                    &r.output,
                    job,
                    grammars.to_vec(),
                    &bridge,
                    Options { self_contained, timing: false },
                )
                .map(WorkerSummary::of);
                let peak = pids().filter_map(|pid| crate::bridge::resident_bytes(pid).map(|(_, peak)| peak)).max();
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
