//! A batch worker process: file after file ([`serve`]), each converted by
//! [`pipeline::convert`] through the usd-core bridge, the grammars loaded and the bridge
//! started once.

use std::io::{BufRead, Write};
use std::path::PathBuf;
use std::sync::{Arc, Mutex, PoisonError};

use serde::{Deserialize, Serialize};

use crate::bridge::Bridge;
use scenegrammar::batch::attempt::WorkerSummary;
use scenegrammar::grammar::Grammar;
use scenegrammar::job::ParseJob;
use scenegrammar::pipeline::{self, Options};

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
