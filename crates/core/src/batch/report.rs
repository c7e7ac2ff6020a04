//! The batch report: JSON lines (`schemas/batch-report.schema.json`), one `file` record
//! per conversion attempt and a `summary` record per run. Appended a whole line at a time,
//! so a run killed mid-write leaves at most one torn last line, which readers skip and the
//! next writer terminates.

use std::collections::HashMap;
use std::io::{Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::BatchError;
use crate::guard::absolute;

/// The `format` of every record.
pub const FORMAT: &str = "scenegrammar.batch-report/1";

/// Outcome of one file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Status {
    /// Converted; the output is complete.
    Done,
    /// Not converted; `error` says why, and there is no output.
    Failed,
}

pub use crate::pipeline::PhaseSecs;

/// One conversion attempt.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FileRecord {
    /// Always [`FORMAT`].
    pub format: String,
    /// Always `file`.
    pub record: String,
    /// The job key (see `plan::job_key`); empty for a file rejected before hashing.
    pub key: String,
    /// The input stage.
    pub input: PathBuf,
    /// The output stage.
    pub output: PathBuf,
    /// Outcome.
    pub status: Status,
    /// The scene type chosen (the root label).
    pub scene_type: Option<String>,
    /// Number of leaves parsed.
    pub leaves: Option<usize>,
    /// Distinct labels found below the root, sorted.
    pub labels: Option<Vec<String>>,
    /// Total energy of the parse.
    pub energy: Option<f64>,
    /// Wall-clock seconds of the attempt.
    pub seconds: f64,
    /// Peak resident memory in bytes (local: the worker and its bridge processes; Dask:
    /// the worker process's high-water mark so far).
    pub peak_memory_bytes: Option<u64>,
    /// Why it failed.
    pub error: Option<String>,
    /// Files outside itself the output names: its input stage, which it sublayers by
    /// relative path (empty for a self-contained or usdz output, or a failure).
    #[serde(default)]
    pub output_depends_on: Vec<PathBuf>,
    /// The bridge's warnings about the input (missing layers, skipped meshes, the time
    /// code read), each `warning: <file>: …`.
    #[serde(default)]
    pub warnings: Vec<String>,
    /// Size of the output in bytes.
    pub output_bytes: Option<u64>,
    /// SHA-256 of the output.
    pub output_sha256: Option<String>,
    /// Seconds per phase.
    pub phases: Option<PhaseSecs>,
    /// `local` or `dask`.
    pub runner: String,
    /// Unix time the attempt finished.
    pub finished_unix: f64,
}

/// The end of a run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SummaryRecord {
    /// Always [`FORMAT`].
    pub format: String,
    /// Always `summary`.
    pub record: String,
    /// Files in the plan.
    pub total: usize,
    /// Converted in this run.
    pub done: usize,
    /// Skipped as already done.
    pub skipped: usize,
    /// Failed in this run.
    pub failed: usize,
    /// Not tried: failed `--max-attempts` times in a row with the same job key.
    #[serde(default)]
    pub quarantined: usize,
    /// Wall-clock seconds of the run.
    pub seconds: f64,
    /// Conversions per second.
    pub files_per_sec: f64,
    /// `local` or `dask`.
    pub runner: String,
    /// Parallel workers.
    pub workers: usize,
    /// Unix time the run finished.
    pub finished_unix: f64,
}

/// Unix time now, in seconds.
pub fn now_unix() -> f64 {
    std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map(|d| d.as_secs_f64()).unwrap_or(0.0)
}

/// The latest `file` record per output (absolute path) over these reports; missing files
/// and unreadable lines are skipped.
pub fn latest_records(files: &[PathBuf]) -> Result<HashMap<PathBuf, FileRecord>, BatchError> {
    Ok(history(files)?.latest)
}

/// What the reports say of each output.
#[derive(Debug, Default)]
pub struct History {
    /// The latest `file` record per output (absolute path).
    pub latest: HashMap<PathBuf, FileRecord>,
    /// Per output: how many of its latest records in a row failed with the latest's job
    /// key (0 when the latest is `done`).
    pub failed_in_a_row: HashMap<PathBuf, usize>,
}

/// Reads every `file` record of these reports; missing files and unreadable lines are
/// skipped.
pub fn history(files: &[PathBuf]) -> Result<History, BatchError> {
    let mut per_output: HashMap<PathBuf, Vec<FileRecord>> = HashMap::new();
    for f in files {
        let text = match std::fs::read_to_string(f) {
            Ok(t) => t,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => continue,
            Err(e) => return Err(BatchError::io(f, e)),
        };
        for line in text.lines() {
            let Ok(r) = serde_json::from_str::<FileRecord>(line) else { continue };
            if r.record == "file" {
                per_output.entry(absolute(&r.output)).or_default().push(r);
            }
        }
    }
    let mut h = History::default();
    for (output, mut records) in per_output {
        // Stable: records of equal time keep their report order, the later one last.
        records.sort_by(|a, b| a.finished_unix.total_cmp(&b.finished_unix));
        let latest = records.pop().expect("at least one record");
        let in_a_row = if latest.status == Status::Failed {
            1 + records.iter().rev().take_while(|r| r.status == Status::Failed && r.key == latest.key).count()
        } else {
            0
        };
        h.failed_in_a_row.insert(output.clone(), in_a_row);
        h.latest.insert(output, latest);
    }
    Ok(h)
}

/// Appends records to a report.
#[derive(Debug)]
pub struct ReportWriter {
    path: PathBuf,
    file: std::fs::File,
}

impl ReportWriter {
    /// Opens (creating) a report for appending, ending a torn last line first.
    pub fn open(path: &Path) -> Result<ReportWriter, BatchError> {
        let mut file =
            std::fs::OpenOptions::new().read(true).append(true).create(true).open(path).map_err(|e| BatchError::io(path, e))?;
        let len = file.metadata().map_err(|e| BatchError::io(path, e))?.len();
        if len > 0 {
            let mut last = [0u8; 1];
            file.seek(SeekFrom::Start(len - 1)).and_then(|_| file.read_exact(&mut last)).map_err(|e| BatchError::io(path, e))?;
            if last[0] != b'\n' {
                file.write_all(b"\n").map_err(|e| BatchError::io(path, e))?;
            }
        }
        Ok(ReportWriter { path: path.to_path_buf(), file })
    }

    /// Appends one record as one line, synced to disk (the resume logic trusts it).
    pub fn append<T: Serialize>(&mut self, record: &T) -> Result<(), BatchError> {
        let mut line = serde_json::to_vec(record).map_err(|e| BatchError::Options(e.to_string()))?;
        line.push(b'\n');
        self.file.write_all(&line).and_then(|_| self.file.sync_data()).map_err(|e| BatchError::io(&self.path, e))
    }
}
