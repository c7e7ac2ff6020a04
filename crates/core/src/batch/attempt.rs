//! One planned file's attempt, whichever runner makes it (a local worker, a Dask task):
//! before, the output folder made and a killed attempt's temporaries removed; after, the
//! report record, and on failure the stale output of an earlier run of this batch removed
//! (never a file this batch did not write).

use std::path::{Path, PathBuf};
use std::time::Instant;

use serde::{Deserialize, Serialize};

use super::plan::Item;
use super::report::{FileRecord, PhaseSecs, Status};
use crate::interchange::hierarchy::HNode;
use crate::pipeline::Converted;

/// An attempt under way.
pub struct Attempt<'a> {
    item: &'a Item,
    runner: &'static str,
    started: Instant,
}

impl<'a> Attempt<'a> {
    /// Readies `item`'s output folder; a folder that cannot be made is the attempt's
    /// failure record.
    pub fn begin(item: &'a Item, runner: &'static str) -> Result<Attempt<'a>, Box<FileRecord>> {
        let attempt = Attempt { item, runner, started: Instant::now() };
        if let Some(dir) = item.output.parent() {
            if let Err(e) = std::fs::create_dir_all(dir) {
                let msg = format!("{}: cannot create the output folder: {e}", dir.display());
                return Err(Box::new(attempt.failed(msg, None, Vec::new())));
            }
        }
        remove_stale_temporaries(&item.output);
        Ok(attempt)
    }

    /// When an attempt given `limit` must end.
    pub fn deadline(&self, limit: std::time::Duration) -> Instant {
        self.started + limit
    }

    /// Seconds since the attempt began.
    pub fn seconds(&self) -> f64 {
        self.started.elapsed().as_secs_f64()
    }

    /// The record of a failure; a stale output from an earlier run of this batch would not
    /// match, so it is removed.
    pub fn failed(&self, error: String, peak: Option<u64>, warnings: Vec<String>) -> FileRecord {
        if self.item.stale_output {
            let _ = std::fs::remove_file(&self.item.output);
        }
        FileRecord {
            error: Some(crate::message::one_line(&error)),
            warnings: bounded(warnings),
            ..self.item.empty_record(self.runner, Status::Failed, self.seconds(), peak)
        }
    }

    /// The record of a conversion that wrote its output, with the output's hash.
    pub fn done(&self, summary: WorkerSummary, peak: Option<u64>, warnings: Vec<String>) -> FileRecord {
        let (sha, bytes) = match super::hash_file(&self.item.output) {
            Ok(x) => x,
            Err(e) => {
                let msg = format!("{}: the output cannot be read back: {e}", self.item.output.display());
                return self.failed(msg, peak, warnings);
            }
        };
        FileRecord {
            scene_type: Some(summary.scene_type),
            leaves: Some(summary.leaves),
            labels: Some(summary.labels),
            energy: Some(summary.energy),
            output_bytes: Some(bytes),
            output_sha256: Some(sha),
            phases: Some(summary.phases),
            output_depends_on: summary.depends_on,
            warnings: bounded(warnings),
            ..self.item.empty_record(self.runner, Status::Done, self.seconds(), peak)
        }
    }
}

/// The record of a file that failed without an attempt: refused by the plan, or whose
/// attempt ended with its worker.
pub fn failure(item: &Item, runner: &str, error: String) -> FileRecord {
    FileRecord { error: Some(crate::message::one_line(&error)), ..item.empty_record(runner, Status::Failed, 0.0, None) }
}

/// Warnings each once, in order, each at most one bounded line.
fn bounded(warnings: Vec<String>) -> Vec<String> {
    let mut seen = std::collections::HashSet::new();
    warnings.iter().map(|w| crate::message::one_line(w)).filter(|w| seen.insert(w.clone())).collect()
}

/// Author's temporary files (`.<stem>.XXXXXXXX<ext>`, or a folder for usdz) left by a
/// worker killed mid-write.
fn remove_stale_temporaries(output: &Path) {
    let (Some(dir), Some(stem)) = (output.parent(), output.file_stem()) else { return };
    let prefix = format!(".{}.", stem.to_string_lossy());
    let Ok(rd) = std::fs::read_dir(dir) else { return };
    for e in rd.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        if let Some(rest) = name.strip_prefix(&prefix) {
            // mkstemp/mkdtemp names: 8 random characters, then the extension if any.
            if rest.len() >= 8 && !rest[..8].contains('.') {
                let p = e.path();
                let _ = if p.is_dir() { std::fs::remove_dir_all(&p) } else { std::fs::remove_file(&p) };
            }
        }
    }
}

/// What a conversion yields for the report (a local worker sends it in its reply line).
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
