//! Planning a batch: which files, where their outputs go, their job keys, and what is
//! already done. One implementation for every runner: the local runner uses it directly,
//! the Dask runner reads it as JSON (`scenegrammar batch --dry-run --json`).

use std::collections::{BTreeMap, HashMap};
use std::path::{Component, Path, PathBuf};

use serde::{Deserialize, Serialize};
use sha2::Digest;

use super::report::{self, FileRecord, Status};
use super::{glob, hash_file, hex, BatchError};
use crate::guard::{absolute, Protected};
use crate::job::{self, GrammarSource, Method};
use crate::pipeline::is_usd;

/// The `format` of the plan document (`--dry-run --json`).
pub const PLAN_FORMAT: &str = "scenegrammar.batch-plan/1";
/// The default report's file name in the output folder; resume reads every
/// `batch-report*.jsonl` there (chunked runs each write their own).
pub const REPORT_NAME: &str = "batch-report.jsonl";

/// Output stage format.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum OutputFormat {
    /// Text USD.
    Usda,
    /// Binary (crate) USD.
    Usdc,
    /// A zip package holding a usdc layer.
    Usdz,
}

impl OutputFormat {
    /// The file extension, without the dot.
    pub fn ext(self) -> &'static str {
        match self {
            OutputFormat::Usda => "usda",
            OutputFormat::Usdc => "usdc",
            OutputFormat::Usdz => "usdz",
        }
    }
}

/// What a batch does, apart from its inputs.
#[derive(Debug, Clone)]
pub struct BatchOptions {
    /// The output folder; outputs mirror the inputs' relative paths under it.
    pub out_dir: PathBuf,
    /// Output stage format.
    pub format: OutputFormat,
    /// The grammar.
    pub grammar: GrammarSource,
    /// The parsing method.
    pub method: Method,
    /// Keep only files whose relative path matches one of these (all when empty).
    pub include: Vec<String>,
    /// Drop files whose relative path matches one of these.
    pub exclude: Vec<String>,
    /// Inputs larger than this fail without being opened.
    pub max_input_bytes: u64,
    /// The report to append to (default: `out_dir/batch-report.jsonl`).
    pub report: Option<PathBuf>,
    /// Only these 1-based, inclusive positions of the discovered list (render-farm chunks).
    pub items: Option<Vec<(usize, usize)>>,
    /// Outputs name no input layer (`--self-contained`).
    pub self_contained: bool,
    /// Nodes below this confidence are written `unknown` (`--min-confidence`).
    pub min_confidence: Option<f64>,
    /// A file whose conversion failed this many times with the same job key (the same
    /// input bytes and options) is quarantined: not tried again (`--max-attempts`; 0: no
    /// limit).
    pub max_attempts: usize,
}

impl BatchOptions {
    /// The report this batch appends to.
    pub fn report_path(&self) -> PathBuf {
        self.report.clone().unwrap_or_else(|| self.out_dir.join(REPORT_NAME))
    }
}

/// What the batch will do with one file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase", tag = "action", content = "reason")]
pub enum Action {
    /// Convert it.
    Convert,
    /// Skip it: the report has a `done` record with the same key and the output is intact.
    Skip,
    /// Fail it without opening it (the reason says which limit).
    Reject(String),
    /// Leave it: it failed `--max-attempts` times with the same key (the reason holds the
    /// last error). Nothing is recorded for it, so it stays quarantined until its input or
    /// the options change.
    Quarantine(String),
}

/// One file of the plan (the Dask runner hands it back to the Python binding crate as JSON).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Item {
    /// 1-based position in the discovered list (stable for a given set of inputs).
    pub index: usize,
    /// The input stage.
    pub input: PathBuf,
    /// Its path relative to the folder or manifest it came from (`/`-separated).
    pub rel: String,
    /// The output stage.
    pub output: PathBuf,
    /// Size of the input in bytes.
    pub input_bytes: u64,
    /// Job key: hash of the input bytes, input and output paths, options, grammar id and
    /// tool version. Empty for a rejected file.
    pub key: String,
    /// The output exists and is the one an earlier run of this batch wrote (its report
    /// records that file's hash): a failed conversion removes it, as nothing else is
    /// ever removed.
    pub stale_output: bool,
    /// What to do.
    #[serde(flatten)]
    pub action: Action,
}

/// Files of a plan per action.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Counts {
    /// To convert.
    pub convert: usize,
    /// Already done.
    pub skip: usize,
    /// Refused unopened (over a limit, unreadable).
    pub reject: usize,
    /// Failed too often with the same key.
    pub quarantine: usize,
}

/// A planned batch.
#[derive(Debug, Clone)]
pub struct Plan {
    /// The files, in discovery order.
    pub items: Vec<Item>,
    /// The grammar id(s) in the keys.
    pub grammar_id: String,
    /// The options it was planned with.
    pub options: BatchOptions,
}

impl Plan {
    /// The plan document that the Dask runner reads.
    pub fn to_json(&self) -> serde_json::Value {
        let o = &self.options;
        let (kind, value) = match &o.grammar {
            GrammarSource::File(p) => ("file", Some(p.display().to_string())),
            GrammarSource::SceneType(t) => ("scene_type", Some(t.clone())),
            GrammarSource::Auto => ("auto", None),
        };
        serde_json::json!({
            "format": PLAN_FORMAT,
            "version": crate::VERSION,
            "out_dir": o.out_dir,
            "report": o.report_path(),
            "output_format": o.format,
            "method": o.method.name(),
            "grammar": {"kind": kind, "value": value, "id": self.grammar_id},
            "self_contained": o.self_contained,
            "min_confidence": o.min_confidence,
            "max_input_bytes": o.max_input_bytes,
            "items": self.items,
        })
    }

    /// Refuses the plan (before any work) when an output would replace a protected file:
    /// any input of the batch, or, once the caller has added them, the files the inputs
    /// depend on.
    pub fn check_outputs(&self, protected: &Protected) -> Result<(), BatchError> {
        for it in &self.items {
            protected.check(&it.output)?;
        }
        Ok(())
    }

    /// Number of files per action.
    pub fn counts(&self) -> Counts {
        let n = |f: fn(&Action) -> bool| self.items.iter().filter(|i| f(&i.action)).count();
        Counts {
            convert: n(|a| *a == Action::Convert),
            skip: n(|a| *a == Action::Skip),
            reject: n(|a| matches!(a, Action::Reject(_))),
            quarantine: n(|a| matches!(a, Action::Quarantine(_))),
        }
    }
}

/// Plans a batch over files, folders (recursive) and manifests.
pub fn plan(inputs: &[PathBuf], options: &BatchOptions) -> Result<Plan, BatchError> {
    let grammars = job::load_grammar(&options.grammar)?;
    let grammar_id = grammars.iter().map(|g| g.id.as_str()).collect::<Vec<_>>().join("+");
    let out_abs = absolute(&options.out_dir);
    let mut found = Vec::new();
    for input in inputs {
        discover(input, &out_abs, &mut found)?;
    }
    for p in options.include.iter().chain(&options.exclude) {
        if p.contains(['[', ']', '{', '}']) {
            return Err(BatchError::Options(format!(
                "pattern {p:?}: only `*`, `?` and `**` are supported, not `[...]` or `{{...}}`"
            )));
        }
    }
    if let Some(p) = options.include.iter().find(|p| !found.iter().any(|(_, rel)| glob::matches(p, rel))) {
        return Err(BatchError::Options(format!("--include {p:?} matches none of the {} files found", found.len())));
    }
    found.retain(|(_, rel)| {
        (options.include.is_empty() || options.include.iter().any(|p| glob::matches(p, rel)))
            && !options.exclude.iter().any(|p| glob::matches(p, rel))
    });
    let inputs_found: Vec<PathBuf> = found.iter().map(|(p, _)| p.clone()).collect();
    let mut outputs: BTreeMap<PathBuf, PathBuf> = BTreeMap::new();
    let mut items = Vec::new();
    for (i, (input, rel)) in found.into_iter().enumerate() {
        let output = options.out_dir.join(Path::new(&rel).with_extension(options.format.ext()));
        if let Some(first) = outputs.insert(output.clone(), input.clone()) {
            return Err(BatchError::OutputClash { first, second: input, output });
        }
        items.push(Item {
            index: i + 1,
            input,
            rel,
            output,
            input_bytes: 0,
            key: String::new(),
            stale_output: false,
            action: Action::Convert,
        });
    }
    if let Some(ranges) = &options.items {
        let n = items.len();
        items.retain(|it| ranges.iter().any(|&(a, b)| (a..=b).contains(&it.index)));
        if items.is_empty() && n > 0 {
            return Err(BatchError::Options(format!("--items selects none of the {n} files found (positions 1-{n})")));
        }
    }
    let mut plan = Plan { items, grammar_id, options: options.clone() };
    plan.check_outputs(&Protected::inputs(&inputs_found))?;
    let history = report::history(&report_files(options))?;
    for it in &mut plan.items {
        let meta = match std::fs::metadata(&it.input) {
            Ok(m) => m,
            Err(e) => {
                it.action = Action::Reject(unreadable(&it.input, &e));
                continue;
            }
        };
        it.input_bytes = meta.len();
        if it.input_bytes > options.max_input_bytes {
            it.action = Action::Reject(format!(
                "input is {} bytes, over the size limit of {} bytes (--max-size)",
                it.input_bytes, options.max_input_bytes
            ));
            continue;
        }
        let input_sha = match hash_file(&it.input) {
            Ok((sha, _)) => sha,
            Err(e) => {
                it.action = Action::Reject(unreadable(&it.input, &e));
                continue;
            }
        };
        it.key = job_key(&input_sha, &it.input, &it.output, options, &plan.grammar_id);
        let record = history.latest.get(&absolute(&it.output));
        it.stale_output = written_by_batch(record);
        // Done: the latest record is `done` with this key and its output is intact.
        if it.stale_output && record.is_some_and(|r| r.key == it.key) {
            it.action = Action::Skip;
        } else if let Some(last) = record.filter(|r| r.key == it.key && r.status == Status::Failed) {
            let n = history.failed_in_a_row.get(&absolute(&it.output)).copied().unwrap_or(0);
            if options.max_attempts > 0 && n >= options.max_attempts {
                let error = last.error.as_deref().unwrap_or("no error recorded");
                it.action = Action::Quarantine(format!(
                    "failed {n} times in a row with this input and these options (--max-attempts {}; 0 tries it again): {error}",
                    options.max_attempts
                ));
            }
        }
    }
    Ok(plan)
}

/// The job key. The input and output paths are in it because an authored stage refers to
/// its input by a path relative to the output.
pub fn job_key(input_sha256: &str, input: &Path, output: &Path, options: &BatchOptions, grammar_id: &str) -> String {
    let text = format!(
        "scenegrammar-batch-key/1\nversion={}\ninput_sha256={input_sha256}\ninput={}\noutput={}\nformat={}\nmethod={}\ngrammar={grammar_id}\nself_contained={}\n",
        crate::VERSION,
        absolute(input).display(),
        absolute(output).display(),
        options.format.ext(),
        options.method.name(),
        options.self_contained,
    );
    // Only when set, so that the keys of batches run before the option existed still match.
    let text = match options.min_confidence {
        Some(p) => format!("{text}min_confidence={p}\n"),
        None => text,
    };
    hex(&sha2::Sha256::digest(text.as_bytes()))[..32].to_owned()
}

/// Why an input cannot be read, in words (a dangling link says so).
fn unreadable(input: &Path, e: &std::io::Error) -> String {
    let dangling = std::fs::symlink_metadata(input).is_ok_and(|m| m.file_type().is_symlink());
    match e.kind() {
        std::io::ErrorKind::NotFound if dangling => "a symbolic link to a file that does not exist".into(),
        std::io::ErrorKind::PermissionDenied => "permission denied: cannot read the input".into(),
        _ => format!("cannot read the input: {e}"),
    }
}

/// Whether the file at a record's output is the one that record's run wrote.
fn written_by_batch(record: Option<&FileRecord>) -> bool {
    let Some(r) = record else { return false };
    let (Some(bytes), Some(sha)) = (r.output_bytes, r.output_sha256.as_deref()) else { return false };
    r.status == Status::Done
        && std::fs::symlink_metadata(&r.output).is_ok_and(|m| m.is_file() && m.len() == bytes)
        && hash_file(&r.output).is_ok_and(|(h, _)| h == sha)
}

/// Every report of this output folder, and the chosen one.
pub fn report_files(options: &BatchOptions) -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(&options.out_dir)
        .map(|rd| {
            rd.filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| {
                    p.file_name().and_then(|n| n.to_str()).is_some_and(|n| n.starts_with("batch-report") && n.ends_with(".jsonl"))
                })
                .collect()
        })
        .unwrap_or_default();
    let chosen = options.report_path();
    if !files.contains(&chosen) {
        files.push(chosen);
    }
    files.sort();
    files
}

fn discover(input: &Path, out_abs: &Path, found: &mut Vec<(PathBuf, String)>) -> Result<(), BatchError> {
    if input.is_dir() {
        let manifest = input.join("manifest.json");
        if manifest.is_file() {
            return from_manifest(&manifest, found);
        }
        let mut files = Vec::new();
        walk(input, out_abs, &mut files)?;
        files.sort();
        for f in files {
            let rel = f.strip_prefix(input).unwrap_or(&f).to_string_lossy().replace('\\', "/");
            found.push((f, rel));
        }
        Ok(())
    } else if input.is_file() {
        let name = input.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        let ext = input.extension().and_then(|e| e.to_str()).unwrap_or_default().to_ascii_lowercase();
        if name == "manifest.json" || ext == "json" || ext == "txt" || ext == "list" {
            from_manifest(input, found)
        } else {
            found.push((input.to_path_buf(), name));
            Ok(())
        }
    } else {
        Err(BatchError::Missing(input.to_path_buf()))
    }
}

/// USD files below `dir`, hidden entries and the output folder skipped. Symbolic links are
/// followed, each real folder visited once (a link back up the tree is no loop), and a
/// dangling link to a USD name is kept, so that it fails alone with its reason.
fn walk(dir: &Path, out_abs: &Path, files: &mut Vec<PathBuf>) -> Result<(), BatchError> {
    let mut visited = std::collections::HashSet::new();
    walk_from(dir, out_abs, files, &mut visited)
}

fn walk_from(
    dir: &Path,
    out_abs: &Path,
    files: &mut Vec<PathBuf>,
    visited: &mut std::collections::HashSet<PathBuf>,
) -> Result<(), BatchError> {
    if !visited.insert(std::fs::canonicalize(dir).unwrap_or_else(|_| absolute(dir))) {
        return Ok(());
    }
    let rd = std::fs::read_dir(dir).map_err(|e| BatchError::io(dir, e))?;
    for entry in rd {
        let path = entry.map_err(|e| BatchError::io(dir, e))?.path();
        let hidden = path.file_name().is_some_and(|n| n.to_string_lossy().starts_with('.'));
        if hidden || absolute(&path) == out_abs {
            continue;
        }
        if path.is_dir() {
            walk_from(&path, out_abs, files, visited)?;
        } else if is_usd(&path) {
            files.push(path);
        }
    }
    Ok(())
}

/// The entries of a manifest: a dataset manifest (`{"scenes": [{"path": ...}]}`, paths
/// relative to it) or a text file with one path per line (`#` comments, blank lines
/// ignored). Each entry: the resolved input, the entry as written, and where it stands
/// (`scenes[3].path`, `line 4`) for messages. Every input must be an existing file.
pub fn manifest_entries(manifest: &Path) -> Result<Vec<(PathBuf, String, String)>, BatchError> {
    let text = std::fs::read_to_string(manifest).map_err(|e| BatchError::io(manifest, e))?;
    let bad = |why: String| BatchError::Manifest { path: manifest.to_path_buf(), why };
    let dir = manifest.parent().unwrap_or(Path::new("."));
    let entries: Vec<(String, String)> = if manifest.extension().is_some_and(|e| e == "json") {
        let value: serde_json::Value = serde_json::from_str(&text).map_err(|e| bad(format!("not valid JSON: {e}")))?;
        let scenes =
            value.get("scenes").and_then(|s| s.as_array()).ok_or_else(|| bad("at scenes: missing list of scenes".into()))?;
        scenes
            .iter()
            .enumerate()
            .map(|(i, s)| {
                s.get("path")
                    .and_then(|p| p.as_str())
                    .map(|p| (p.to_owned(), format!("scenes[{i}].path")))
                    .ok_or_else(|| bad(format!("at scenes[{i}].path: missing")))
            })
            .collect::<Result<_, _>>()?
    } else {
        text.lines()
            .enumerate()
            .map(|(n, l)| (l.trim().to_owned(), format!("line {}", n + 1)))
            .filter(|(l, _)| !l.is_empty() && !l.starts_with('#'))
            .collect()
    };
    entries
        .into_iter()
        .map(|(entry, at)| {
            let p = Path::new(&entry);
            let input = if p.is_absolute() { p.to_path_buf() } else { dir.join(p) };
            if !input.is_file() {
                return Err(bad(format!("at {at}: {} is not a file", input.display())));
            }
            Ok((input, entry, at))
        })
        .collect()
}

/// A manifest's inputs, each with its output path relative to the output folder.
fn from_manifest(manifest: &Path, found: &mut Vec<(PathBuf, String)>) -> Result<(), BatchError> {
    let mut seen = HashMap::new();
    for (input, entry, at) in manifest_entries(manifest)? {
        let p = Path::new(&entry);
        let plain = p.is_relative() && p.components().all(|c| matches!(c, Component::Normal(_)));
        let rel = if plain {
            entry.replace('\\', "/")
        } else {
            p.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default()
        };
        if seen.insert(input.clone(), at).is_none() {
            found.push((input, rel));
        }
    }
    Ok(())
}

/// Parses `--items 1-10,12` into 1-based inclusive ranges.
pub fn parse_items(spec: &str) -> Result<Vec<(usize, usize)>, BatchError> {
    let bad = || BatchError::Options(format!("--items {spec:?}: expected 1-based positions like 1-10,12"));
    spec.split(',')
        .map(|part| {
            let part = part.trim();
            let (a, b) = part.split_once('-').unwrap_or((part, part));
            let (a, b): (usize, usize) = (a.trim().parse().map_err(|_| bad())?, b.trim().parse().map_err(|_| bad())?);
            if a == 0 || b < a {
                return Err(bad());
            }
            Ok((a, b))
        })
        .collect()
}
impl Item {
    /// A record of an attempt at this file by `runner`, with every outcome field empty.
    pub fn empty_record(&self, runner: &str, status: Status, seconds: f64, peak_memory_bytes: Option<u64>) -> FileRecord {
        FileRecord {
            format: report::FORMAT.into(),
            record: "file".into(),
            key: self.key.clone(),
            input: self.input.clone(),
            output: self.output.clone(),
            status,
            scene_type: None,
            leaves: None,
            labels: None,
            energy: None,
            seconds,
            peak_memory_bytes,
            error: None,
            warnings: Vec::new(),
            output_depends_on: Vec::new(),
            output_bytes: None,
            output_sha256: None,
            phases: None,
            runner: runner.into(),
            finished_unix: report::now_unix(),
        }
    }
}
